"""Absurd sizes end in one line before anything is allocated; a long candidate pool reports its
progress and stops on Ctrl-C.

The issue's rows: ``robcal simulate --poses 1000000000`` (also ``identifiability --poses``,
``simulate --path trajectory``) ended in a MemoryError traceback, ``robcal plan --candidates
1000000000`` ran silently for minutes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.io import load_robot
from robcal.planning.candidates import default_constraints, sample_pool
from robcal.sizes import (
    SHARE,
    SizeError,
    available_bytes,
    candidate_bytes,
    pose_bytes,
    require,
)

runner = CliRunner()
GIB = 2**30


def _one_line_error(code: int, output: str) -> str:
    assert code == 2, output
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("robcal: error: "), output
    assert "Traceback" not in output
    return lines[0]


def test_available_memory_is_read_from_meminfo(tmp_path: Path) -> None:
    info = tmp_path / "meminfo"
    info.write_text("MemTotal:       16000000 kB\nMemFree: 100 kB\nMemAvailable:    8000000 kB\n")
    assert available_bytes(info) == 8_000_000 * 1024
    # without the file: the free pages, or None; never an error
    missing = available_bytes(tmp_path / "none")
    assert missing is None or missing > 0


def test_require_refuses_exactly_above_the_share_and_names_the_largest_size() -> None:
    per, have = 1000, 10 * GIB
    most = int(SHARE * have) // per
    require(most, per, "--poses", "poses", available=have)  # the largest that fits passes
    with pytest.raises(SizeError) as err:
        require(most + 1, per, "--poses", "poses", available=have)
    msg = str(err.value)
    assert f"--poses {most + 1:,} needs about" in msg
    assert f"at most {most:,} poses fit" in msg and "ask for fewer with --poses" in msg
    assert "10 GiB is available" in msg


def test_estimates_grow_with_the_robot_and_the_rows() -> None:
    assert pose_bytes(7) > pose_bytes(6) > 0
    assert candidate_bytes(6, n_rows=3) > candidate_bytes(6, n_rows=1) > pose_bytes(6)
    # the figure: 1e9 poses of six joints, the first array alone 44.7 GiB
    assert 1e9 * pose_bytes(6) > 44.7 * GIB


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["simulate", "--poses", "1000000000"], "--poses"),
        (["simulate", "--poses", "1000000000", "--path", "trajectory"], "--poses"),
        (["identifiability", "--poses", "1000000000"], "--poses"),
        (["plan", "--candidates", "1000000000"], "--candidates"),
        (["study", "--poses", "1000000000"], "--poses"),
    ],
)
def test_absurd_sizes_end_in_one_line(args: list[str], option: str, tmp_path: Path) -> None:
    if available_bytes() is None:
        pytest.skip("this system does not say how much memory is available")
    started = time.monotonic()
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "out")] if args[0] != "identifiability"
                        else args)  # fmt: skip
    # (the study's progress bar starts before the study checks its size: the CLI's order)
    output = "\n".join(ln for ln in res.output.splitlines() if "noise models x" not in ln)
    line = _one_line_error(res.exit_code, output)
    assert f"{option} 1,000,000,000 needs about" in line and "fit on this machine" in line
    most = int(line.split("at most ")[1].split()[0].replace(",", ""))
    assert 1000 < most < 1_000_000_000
    assert time.monotonic() - started < 30.0  # refused before drawing anything
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_the_pool_reports_progress_and_the_size_check_comes_first() -> None:
    robot = load_robot("er20_c10")
    cons = default_constraints(robot)
    seen: list[tuple[int, int]] = []
    pool = sample_pool(robot, cons, 200_000, np.random.default_rng(0),
                       progress=lambda a, n: seen.append((a, n)))  # fmt: skip
    assert pool.q.shape[0] == 200_000
    assert len(seen) >= 2  # more than one batch of draws
    assert all(n == 200_000 for _, n in seen)
    assert [a for a, _ in seen] == sorted(a for a, _ in seen) and seen[-1][0] == 200_000
    if available_bytes() is not None:
        with pytest.raises(SizeError, match="--candidates"):
            sample_pool(robot, cons, 10**12, np.random.default_rng(0),
                        progress=lambda a, n: pytest.fail("drew first"))  # fmt: skip


@pytest.mark.slow
def test_a_ctrl_c_in_the_pool_propagates() -> None:
    robot = load_robot("er20_c10")
    calls = []

    def stop(accepted: int, wanted: int) -> None:
        calls.append(accepted)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sample_pool(robot, default_constraints(robot), 500_000, np.random.default_rng(0),
                    progress=stop)  # fmt: skip
    assert calls and calls[0] < 500_000


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="needs POSIX process groups")
def test_ctrl_c_during_a_long_plan_exits_130(tmp_path: Path) -> None:
    code = "from robcal._entry import main; main()"
    args = ["plan", "--candidates", "2000000", "--out", str(tmp_path / "plan"), "--no-curve"]
    proc = subprocess.Popen([sys.executable, "-c", code, *args], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        time.sleep(12.0)  # started, drawing or planning the pool of two million
        assert proc.poll() is None, "the plan ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=10.0)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert "robcal: interrupted" in err and "Traceback" not in err
    assert not (tmp_path / "plan").exists()
