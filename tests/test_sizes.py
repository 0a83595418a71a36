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


def _message(count: int, per_item: int, have: int, option: str = "--poses") -> str:
    with pytest.raises(SizeError) as err:
        require(count, per_item, option, "poses", available=have)
    return str(err.value)


def test_require_passes_a_request_that_fills_the_share_exactly() -> None:
    have = 10 * GIB  # SHARE of it is a whole number of 1 KiB items
    budget = int(SHARE * have)
    assert budget % 1024 == 0
    require(budget // 1024, 1024, "--poses", "poses", available=have)
    msg = _message(budget // 1024 + 1, 1024, have)
    assert f"at most {budget // 1024:,} poses fit" in msg


@pytest.mark.parametrize("count", [0, -5])
def test_require_passes_no_items_whatever_the_memory(count: int) -> None:
    require(count, 10**15, "--poses", "poses", available=1)


def test_require_with_one_item_too_many_for_the_machine_refuses_it() -> None:
    msg = _message(1, 10**15, 1024)
    assert msg.startswith("--poses 1 needs about") and "at most 0 poses fit" in msg


def test_require_without_an_option_names_the_count_and_the_items() -> None:
    with pytest.raises(SizeError) as err:
        require(12_345, GIB, "", "readings", available=GIB, fix="use fewer poses")
    msg = str(err.value)
    assert msg.startswith("12,345 readings needs about 12.1 TiB of memory")
    assert msg.endswith("at most 0 readings fit on this machine; use fewer poses")


@pytest.mark.parametrize(
    ("have", "shown"),
    [
        (2**40, "1 TiB"),
        (3 * 2**40 // 2, "1.5 TiB"),
        (2**40 - 2**30, "1.02e+03 GiB"),
        (2**30, "1 GiB"),
        (2**30 - 2**20, "1.02e+03 MiB"),
        (2**20, "1 MiB"),
        (2**20 - 2**10, "1.02e+03 KiB"),
        (512 * 2**10, "512 KiB"),
        (2**10, "1 KiB"),
    ],
)
def test_memory_is_shown_in_the_largest_binary_unit_it_fills(have: int, shown: str) -> None:
    assert f"and {shown} is available" in _message(10**15, 1, have)


def test_without_meminfo_the_free_pages_are_the_available_memory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pages = {"SC_AVPHYS_PAGES": 1000, "SC_PAGE_SIZE": 4096}
    monkeypatch.setattr(os, "sysconf", lambda name: pages[name])
    assert available_bytes(tmp_path / "none") == 4096 * 1000
    info = tmp_path / "meminfo"
    info.write_text("MemTotal: 16000000 kB\nMemFree: 100 kB\n")  # an old kernel's
    assert available_bytes(info) == 4096 * 1000


def test_available_memory_is_none_when_nothing_says(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def unknown(name: str) -> int:
        raise ValueError(name)

    monkeypatch.setattr(os, "sysconf", unknown)
    assert available_bytes(tmp_path / "none") is None
    if Path("/proc/meminfo").is_file():  # the default reads the kernel's file, not the pages
        assert available_bytes() is not None


def test_pose_bytes_counts_the_arrays_its_docstring_lists() -> None:
    # per pose: the joints and a copy, two 4 x 4 frames of each joint plus base and flange, the
    # tool point, three copies of each reading (float64), and 24 bytes of text per written value
    for n, k in ((6, 1), (7, 1), (6, 3), (1, 0)):
        floats = 2 * n + 2 * 16 * (n + 2) + 3 + 3 * k
        assert pose_bytes(n, k) == 8 * floats + 24 * (n + k)
    assert pose_bytes(6) == pose_bytes(6, 1)


def test_candidate_and_jacobian_bytes_count_their_rows() -> None:
    from robcal.sizes import jacobian_bytes

    # a Jacobian of r rows and p columns: itself, its scaled copy and the SVD's workspace
    assert jacobian_bytes(3, 30) == 3 * 8 * 3 * 30
    assert jacobian_bytes(2, 0) == jacobian_bytes(2, 1) == 3 * 8 * 2
    # a candidate: its joints and tool point, a pose of the draw batch, and whitened rows and
    # their Jacobian of every geometric parameter (4 per joint, base 6, tool 3, anchor 3)
    for n, r, p in ((6, 3, 40), (7, 1, 5)):
        expect = 8 * (n + 3) + pose_bytes(n, r) + 2 * 8 * r * p
        assert candidate_bytes(n, r, p) == expect
    assert candidate_bytes(6, 3) == candidate_bytes(6, 3, 4 * 6 + 12)
    assert candidate_bytes(6) == candidate_bytes(6, 3)


def test_the_pose_estimate_bounds_what_a_simulation_allocates() -> None:
    import tracemalloc

    from robcal.simulation import seed_scenario, simulate

    robot = load_robot("er20_c10")
    simulate(seed_scenario(robot, n_identify=5, n_validate=5), np.random.default_rng(0))
    n = 20_000
    scenario = seed_scenario(robot, n_identify=n // 2, n_validate=n // 2)
    tracemalloc.start()
    try:
        simulate(scenario, np.random.default_rng(0))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= n * pose_bytes(robot.n_joints)


def test_nothing_is_refused_where_the_memory_is_unknown(monkeypatch: pytest.MonkeyPatch) -> None:
    import robcal.sizes as sizes

    monkeypatch.setattr(sizes, "available_bytes", lambda: None)
    require(10**12, 10**15, "--poses", "poses")  # no figure to compare with: allowed
