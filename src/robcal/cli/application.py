"""The ``robcal`` Typer application, its top-level ``--version`` option, the first-run compile
(with its notice), and :func:`main`, the console script's entry point (Ctrl-C ends any command
with exit status 130). The commands register themselves on :data:`app` from their own modules
(:mod:`robcal.cli` imports them in the order ``robcal --help`` lists them)."""

from __future__ import annotations

import signal
import sys
from types import FrameType
from typing import Annotated, NoReturn

import typer
from rich.console import Console

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Kinematic calibration of serial robots from distance measurements.",
)

#: About how long the first run of an installation compiles robcal's kernels (s, two cores).
COMPILE_SECONDS = 10
#: Commands that compute nothing, so compile nothing.
_NO_KERNELS = ("robots",)
#: Exit status of a run stopped by Ctrl-C (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 130


def _versions() -> str:
    """``robcal X`` and the versions of numpy, scipy and numba, on one line."""
    from importlib.metadata import PackageNotFoundError, version

    def of(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    from robcal._version import __version__

    try:
        robcal_version = version("robcal")
    except PackageNotFoundError:  # run from a source tree
        robcal_version = __version__
    deps = ", ".join(f"{name} {of(name)}" for name in ("numpy", "scipy", "numba"))
    return f"robcal {robcal_version} ({deps}; Python {sys.version.split()[0]})"


def _print_version(value: bool) -> None:
    if value:
        sys.stdout.write(_versions() + "\n")
        raise typer.Exit()


@app.callback()
def _main(
    ctx: typer.Context,
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            is_eager=True,
            callback=_print_version,
            help="Print robcal's version and numpy's, scipy's and numba's, then exit.",
        ),
    ] = False,
) -> None:
    """Kinematic calibration of serial robots from distance measurements."""
    if ctx.invoked_subcommand in _NO_KERNELS or ctx.resilient_parsing:
        return
    if "--help" in ctx.args or "--help" in sys.argv[1:]:
        return
    from robcal._jit import cold_kernels

    if cold_kernels() and _options_parse(ctx):
        _compile("--quiet" in ctx.args or "--quiet" in sys.argv[1:])


def _options_parse(ctx: typer.Context) -> bool:
    """Whether the subcommand's options parse, so that a mistyped one is reported at once and
    not after the compile: typer parses them only after this callback, which does not see
    them, so they are read from the command line (``sys.argv``); True when it does not hold
    the subcommand (a caller of :data:`app` with its own arguments)."""
    name = ctx.invoked_subcommand
    command = ctx.command.get_command(ctx, name) if name else None  # type: ignore[attr-defined]
    argv = sys.argv[1:]
    if command is None or name not in argv:
        return True
    try:
        command.make_context(name, argv[argv.index(name) + 1 :], parent=ctx)
    except Exception:  # a usage error: typer reports it when it parses them next
        return False
    return True


def _compile(quiet: bool) -> None:
    """Compile the kernels every command calls, under one notice on stderr: on a terminal a
    spinner while it compiles, then the line saying how long it took; else (or ``--quiet``)
    the line saying it compiles, before it does."""
    from robcal._jit import warm_kernels
    from robcal.cli.progress import shown, status

    err = Console(emoji=False, stderr=True, highlight=False)
    notice = f"robcal: compiling robcal's kernels (first run only, about {COMPILE_SECONDS} s)"
    if not shown(quiet):
        err.print(notice + "...", markup=False, soft_wrap=True)
        warm_kernels()
        return
    with status(notice):
        seconds = warm_kernels()
    err.print(f"robcal: compiled robcal's kernels in {seconds:.0f} s (first run only)",
              markup=False, soft_wrap=True)  # fmt: skip


def main() -> None:
    """Entry point of the ``robcal`` console script.

    Ctrl-C ends any command with exit status 130 and the one line ``robcal: interrupted`` on
    stderr, no traceback; the commands' writers leave no partial output (:mod:`robcal.outputs`).
    Typer turns ``KeyboardInterrupt`` into exit status 130 itself; one that escapes it (raised
    while Typer sets up or winds down) is caught here. Further Ctrl-C while the first one stops
    the command are ignored, so they cannot break the stopping (which is bounded: workers get a
    second to end before they are killed).
    """
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        app()
    except SystemExit as exc:
        if exc.code == EXIT_INTERRUPTED:
            _interrupted()
        raise
    except KeyboardInterrupt:
        _interrupted()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def _interrupted() -> NoReturn:
    # On a terminal the line follows the echoed ^C; start it afresh.
    sys.stderr.write(("\n" if sys.stderr.isatty() else "") + "robcal: interrupted\n")
    sys.stderr.flush()
    raise SystemExit(EXIT_INTERRUPTED)
