"""A griffe extension for the docs site: robcal's Sphinx roles as cross-references, and its
``#:`` comments as the docstrings of the constants and fields they stand above.

robcal's numpydoc docstrings name other objects with Sphinx roles (``:func:`calibrate```,
``:class:`~robcal.robot.Robot```, ``:mod:`~.chain```). mkdocstrings renders Markdown, where such
a role would stay literal text; this extension (``mkdocs.yml``, the python handler's
``extensions``) rewrites each role, before the docstrings are rendered, into an optional autorefs
cross-reference: a link when the object is rendered in the API reference, plain code otherwise
(no warning either way). A target is resolved as Sphinx would: ``~`` shows the last name only, a
leading ``.`` is relative to the object's module, an unqualified name is looked up in the
object's class and module, then in the package.

A constant or dataclass field documented the Sphinx way, by ``#:`` comment lines right above it,
gets those lines as its docstring, so the reference shows it (griffe reads only a string below
an assignment).
"""

from __future__ import annotations

import html
import re
from typing import Any

from griffe import Attribute, Docstring, Extension, Module, Object

_ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|data|attr|exc|obj|const):`([^`]+)`")
_TITLED = re.compile(r"^(.*?)\s*<([^<>]+)>$")


def _lookup(root: Module, path: str) -> Object | None:
    """The object at ``path`` (dotted, starting at ``root``'s name), aliases followed, or None."""
    names = path.split(".")
    if names[0] != root.name:
        return None
    obj: Any = root
    try:
        for name in names[1:]:
            obj = obj.members[name]
            if obj.is_alias:
                obj = obj.final_target
    except Exception:  # an unknown name or an alias that leads outside what griffe loaded
        return None
    return obj if isinstance(obj, Object) else None


def _resolve(root: Module, obj: Object, target: str) -> str:
    """The identifier ``target`` names as seen from ``obj``'s docstring (as written if unknown)."""
    module = obj if obj.is_module else obj.module
    candidates: list[str] = []
    if target.startswith("."):
        stripped = target.lstrip(".")
        up = len(target) - len(stripped) - 1
        base: Object = module
        for _ in range(up):
            base = base.parent or base
        candidates += [f"{base.path}.{stripped}"]
        if base.parent is not None:
            candidates += [f"{base.parent.path}.{stripped}"]
    else:
        scope: Object | None = obj
        while scope is not None:
            candidates.append(f"{scope.path}.{target}")
            scope = scope.parent
        candidates.append(target)
    for path in candidates:
        found = _lookup(root, path)
        if found is not None:
            return found.path
    return target.lstrip(".")


def _rewrite(root: Module, obj: Object, text: str) -> str:
    def repl(match: re.Match[str]) -> str:
        inner = match.group(1).strip()
        titled = _TITLED.match(inner)
        if titled:
            title, target = titled.group(1), titled.group(2).strip()
        else:
            target = inner
            title = inner.lstrip("~").rsplit(".", 1)[-1] if inner.startswith("~") else inner
        identifier = _resolve(root, obj, target.lstrip("~"))
        return (
            f'<autoref identifier="{html.escape(identifier)}" optional>'
            f"<code>{html.escape(title.lstrip('.'))}</code></autoref>"
        )

    return _ROLE.sub(repl, text)


def _comment_docstring(attr: Attribute) -> Docstring | None:
    """The ``#:`` lines right above ``attr``'s assignment as its docstring, or None."""
    if attr.lineno is None:
        return None
    try:
        lines = attr.module.lines
    except Exception:  # no source (a compiled module)
        return None
    found: list[str] = []
    index = attr.lineno - 2
    while 0 <= index < len(lines) and lines[index].strip().startswith("#:"):
        found.append(lines[index].strip()[2:].strip())
        index -= 1
    if not found:
        return None
    return Docstring("\n".join(reversed(found)), lineno=index + 2, parent=attr)


class SphinxRoles(Extension):
    """Rewrite the Sphinx roles of every docstring in a loaded package (aliases left alone)."""

    def on_package(self, *, pkg: Module, **kwargs: Any) -> None:
        stack: list[Object] = [pkg]
        while stack:
            obj = stack.pop()
            if obj.docstring is None and isinstance(obj, Attribute):
                obj.docstring = _comment_docstring(obj)
            if obj.docstring is not None and ":" in obj.docstring.value:
                obj.docstring.value = _rewrite(pkg, obj, obj.docstring.value)
            stack.extend(m for m in obj.members.values() if isinstance(m, Object))
