"""YAML as robcal reads it: safe, and a key written twice is an error, not the last value.

PyYAML keeps the last of two equal keys without a word, so a robot file with ``d:`` twice (or
a column map with ``distance:`` twice) would load whichever came last.
"""

from __future__ import annotations

from typing import Any

import yaml


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader whose mappings refuse repeated keys."""


def _mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} appears twice in one mapping (line "
                f"{key_node.start_mark.line + 1}); keep one", None,
            )  # fmt: skip
        seen.add(key)
    return loader.construct_mapping(node, deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def load(text: str) -> Any:
    """Parse ``text`` like ``yaml.safe_load``, refusing a key repeated within one mapping.

    Raises
    ------
    yaml.YAMLError
        Invalid YAML or a repeated key (line named).
    """
    return yaml.load(text, Loader=_UniqueKeyLoader)
