"""Progress on stderr (``robcal.cli.progress``): shown on a terminal, nothing when piped or with
``--quiet``, and never a byte on stdout.

The commands run in a subprocess whose stderr is a pseudo-terminal (or a pipe) and whose stdout
is a file, as a user's ``robcal plan ... > plan.txt`` in a terminal has it.
"""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
from pathlib import Path

import pytest

from robcal.cli.progress import shown

#: What rich's live display writes on a terminal: cursor hidden, a line erased and redrawn.
ESCAPES = ("\x1b[?25l", "\x1b[2K")


def _run(args: list[str], cwd: Path, tty: bool) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of ``python -m robcal.cli ARGS``; stderr a terminal
    when ``tty``."""
    env = {**os.environ, "COLUMNS": "80", "TERM": "xterm"}
    env.pop("FORCE_COLOR", None)
    out_file = cwd / f"stdout-{len(list(cwd.iterdir()))}.txt"
    with out_file.open("wb") as out:
        if not tty:
            done = subprocess.run([sys.executable, "-m", "robcal.cli", *args], cwd=cwd, env=env,
                                  stdout=out, stderr=subprocess.PIPE, timeout=300)  # fmt: skip
            return done.returncode, out_file.read_text(), done.stderr.decode()
        master, slave = pty.openpty()
        proc = subprocess.Popen([sys.executable, "-m", "robcal.cli", *args], cwd=cwd, env=env,
                                stdout=out, stderr=slave)  # fmt: skip
        os.close(slave)
        err = b""
        while True:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the child closed its end
                    chunk = b""
                if not chunk:
                    break
                err += chunk
            elif proc.poll() is not None:
                break
        os.close(master)
        code = proc.wait(timeout=300)
    return code, out_file.read_text(), err.decode(errors="replace")


#: A small plan, written to ./p again and again (``--force``), so every run prints the same.
PLAN = ["plan", "--poses", "12", "--candidates", "1500", "--no-curve", "--seed", "2", "--out",
        "p", "--force"]  # fmt: skip


@pytest.mark.slow
def test_plan_shows_progress_on_a_terminal_and_nothing_when_piped(tmp_path: Path) -> None:
    code, tty_out, tty_err = _run(PLAN, tmp_path, tty=True)
    assert code == 0, tty_err
    assert "drawing candidates" in tty_err or "planning" in tty_err, tty_err
    assert all(e in tty_err for e in ESCAPES), repr(tty_err)
    code, piped_out, piped_err = _run(PLAN, tmp_path, tty=False)
    assert code == 0, piped_err
    assert piped_err == "", repr(piped_err)  # the kernels are compiled: nothing at all
    code, quiet_out, quiet_err = _run([*PLAN, "--quiet"], tmp_path, tty=True)
    assert code == 0, quiet_err
    assert quiet_err == "", repr(quiet_err)
    assert "Campaign plan" in tty_out  # stdout: the same whether progress was shown or not
    assert tty_out == piped_out == quiet_out
    assert "\x1b" not in tty_out and "\x1b" not in piped_out


@pytest.mark.slow
def test_study_shows_its_bar_on_a_terminal_and_nothing_when_piped(tmp_path: Path) -> None:
    args = ["study", "--seeds", "2", "--poses", "20", "--noise", "uniform", "--methods",
            "ls,lm", "--workers", "1"]  # fmt: skip
    code, tty_out, tty_err = _run([*args, "--out", "a"], tmp_path, tty=True)
    assert code == 0, tty_err
    assert "1 noise models x 2 seeds" in tty_err and all(e in tty_err for e in ESCAPES), tty_err
    code, piped_out, piped_err = _run([*args, "--out", "b"], tmp_path, tty=False)
    assert code == 0 and piped_err == "", repr(piped_err)
    code, quiet_out, quiet_err = _run([*args, "--out", "c", "--quiet"], tmp_path, tty=True)
    assert code == 0 and quiet_err == "", repr(quiet_err)

    def table(text: str) -> list[str]:  # the wall-time column varies from run to run
        return [line.rsplit("│", 2)[0] for line in text.splitlines() if "│" in line]

    assert table(tty_out) == table(piped_out) == table(quiet_out) != []
    assert "\x1b" not in tty_out


def test_progress_is_off_when_quiet_or_on_a_dumb_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    class Terminal:
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr(sys, "stderr", Terminal())
    monkeypatch.setenv("TERM", "xterm")
    assert shown() and not shown(quiet=True)
    monkeypatch.setenv("TERM", "dumb")
    assert not shown()


@pytest.mark.slow  # compiles the kernels into an empty cache
def test_a_mistyped_option_is_reported_before_the_first_run_compile(tmp_path: Path) -> None:
    """On a cold cache the compile runs before the command, but only once its options parse:
    a typo is reported at once, with no compile notice; a command that parses compiles."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "COLUMNS": "100"}

    def robcal(*args: str) -> subprocess.CompletedProcess[str]:
        code = "import sys; from robcal.cli import main; sys.argv = sys.argv[1:]; main()"
        return subprocess.run([sys.executable, "-c", code, "robcal", *args], cwd=tmp_path,
                              env=env, capture_output=True, text=True, timeout=600)  # fmt: skip

    typo = robcal("calibrate", "--robott", "er20_c10", "--data", "missing.csv")
    assert typo.returncode == 2 and "No such option: --robott" in typo.stderr, typo.stderr
    assert "compiling" not in typo.stderr
    parsed = robcal("calibrate", "--robot", "er20_c10", "--data", "missing.csv")
    assert parsed.returncode == 2, parsed.stderr
    assert "compiling robcal's kernels" in parsed.stderr and "no such file" in parsed.stderr
