"""Ctrl-C, for real: a SIGINT to the process group of a running ``robcal`` command.

The command runs as the console script does (``robcal._entry.main``) in a new session, so that
``os.killpg`` reaches its worker processes too, as a terminal's Ctrl-C does. Each test checks
that it ends within a few seconds with exit status 130, the one line ``robcal: interrupted`` and
no traceback, that no process of its session survives it (workers included), and that nothing
was written: no output folder, no temporary folder, no lock.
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

from robcal.io import load_robot
from robcal.io.dataset import write_dataset
from robcal.simulation import random_errors, simulate_stations

pytestmark = [
    pytest.mark.skipif(
        sys.platform == "win32" or not Path("/proc/self/stat").exists(),
        reason="needs POSIX process groups and /proc",
    ),
    pytest.mark.slow,  # each starts a robcal process and interrupts it mid-run
]

#: How long a command may take to end after Ctrl-C (s); the issue asks for a second or two.
STOP_WITHIN_S = 5.0


def _start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    code = "from robcal._entry import main; main()"  # what the console script runs
    return subprocess.Popen(
        [sys.executable, "-c", code, *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _session(sid: int) -> dict[int, str]:
    """Live processes of session ``sid``: pid -> command line (from /proc; zombies left out)."""
    found = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()  # state, ppid, pgrp, session, ...
        if int(fields[3]) == sid and fields[0] not in ("Z", "X"):
            found[int(entry)] = cmdline.replace(b"\0", b" ").decode(errors="replace")
    return found


def _wait_for(condition, timeout_s: float) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


def _interrupt_and_check(proc: subprocess.Popen[str], twice: bool = False) -> str:
    """Ctrl-C to the whole group (``twice``: again 0.1 s later, as impatient users do); the
    command's stderr once it has ended as it should."""
    assert proc.poll() is None, "the command ended before it could be interrupted"
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    if twice:
        time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)
    try:
        _, stderr = proc.communicate(timeout=STOP_WITHIN_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"still running {STOP_WITHIN_S} s after Ctrl-C")
    took = time.monotonic() - sent
    # Orphaned workers would keep the session alive after the parent is gone.
    survivors = {}
    if not _wait_for(lambda: not _session(proc.pid), 3.0):
        survivors = _session(proc.pid)
        for pid in survivors:
            os.kill(pid, signal.SIGKILL)
    assert not survivors, f"processes outlived the command: {survivors}"
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert "Traceback" not in stderr, stderr
    assert stderr.strip().splitlines()[-1] == "robcal: interrupted", stderr
    assert took < STOP_WITHIN_S
    return stderr


def _maps_numpy(pid: int) -> bool:
    """Whether process ``pid`` has numpy's compiled core mapped (it is importing numpy)."""
    try:
        return "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if "robcal-" in p.name)


def test_ctrl_c_stops_a_study_and_its_workers_at_once(tmp_path: Path) -> None:
    """The study's embedded dask cluster: its worker processes (spawned by its nannies, in the
    command's process group) end with it, and a second Ctrl-C does not break the stopping."""
    out = tmp_path / "study"
    proc = _start(["study", "--seeds", "50", "--workers", "2", "--out", str(out)], tmp_path)
    try:
        started = _wait_for(
            lambda: sum("spawn_main" in c for c in _session(proc.pid).values()) >= 2, 20.0
        )
        assert started, "the workers never started"
        time.sleep(1.0)  # the workers are now inside their first data sets
        _interrupt_and_check(proc, twice=True)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert not out.exists()
    assert _leftovers(tmp_path) == []


def test_ctrl_c_stops_a_calibration_without_partial_output(tmp_path: Path) -> None:
    er20 = load_robot("er20_c10")
    rng = np.random.default_rng(3)
    sim = simulate_stations(er20, random_errors(er20, rng), 30000, rng)
    data = write_dataset(tmp_path / "big.csv", sim.q, sim.measured)
    out = tmp_path / "calibration"
    # The dense solver: the streamed one calibrates these poses in about a second.
    args = ["calibrate", "--robot", "er20_c10", "--data", str(data), "--out", str(out),
            "--solver", "dense"]  # fmt: skip
    proc = _start(args, tmp_path)
    try:
        time.sleep(3.5)  # imports take about 1 s; the dense calibration of 30000 poses 7 s+
        _interrupt_and_check(proc)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert not out.exists()
    assert _leftovers(tmp_path) == []


def test_ctrl_c_leaves_earlier_results_as_they_were(tmp_path: Path) -> None:
    """``--force`` over earlier results, interrupted: the earlier files are still all there."""
    out = tmp_path / "study"
    out.mkdir()
    (out / "study.csv").write_text("earlier\n")
    (out / "notes.txt").write_text("the user's own file\n")
    args = ["study", "--seeds", "50", "--workers", "1", "--force", "--out", str(out)]
    proc = _start(args, tmp_path)
    try:
        time.sleep(3.0)
        _interrupt_and_check(proc)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert (out / "study.csv").read_text() == "earlier\n"
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "study.csv"]
    assert _leftovers(tmp_path) == []


def test_ctrl_c_while_robcal_is_still_loading(tmp_path: Path) -> None:
    """The first second goes to importing numpy, scipy and numba: a Ctrl-C then still ends
    with status 130 and one line, no traceback."""
    proc = _start(["demo"], tmp_path)
    try:
        # Not a fixed sleep: on a slow or busy machine the interpreter may not even have reached
        # robcal._entry after 0.15 s, and a Ctrl-C before robcal's first line is Python's own.
        # numpy's extension mapped into the process means robcal.cli is importing, which
        # robcal._entry.main starts only after its handler is in place.
        loading = _wait_for(lambda: _maps_numpy(proc.pid), 30.0)
        assert loading, "numpy was never loaded"
        stderr = _interrupt_and_check(proc)
        assert stderr.strip() == "robcal: interrupted", stderr
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
