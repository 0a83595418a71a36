"""robcal.fanout: outcomes in item order, errors per task, identical results whatever the
workers, and a real dask cluster (``dask scheduler`` and ``dask worker`` processes) driven
through ``robcal study --scheduler``."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import pytest

import robcal
from robcal import fanout
from robcal.errors import ClusterLostError, InputError, TaskError
from robcal.robot import Robot
from robcal.study import noise_study

#: The venv's ``dask`` command, beside the interpreter.
DASK = Path(sys.executable).parent / "dask"
#: Where this robcal is imported from: the cluster's processes must import the same code.
ROBCAL_PATH = str(Path(robcal.__file__).resolve().parents[1])
#: Longest wait for a process of the cluster to come up or to end (s).
PROCESS_TIMEOUT_S = 60.0


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH")
    return dict(os.environ, PYTHONPATH=ROBCAL_PATH + (os.pathsep + path if path else ""))


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def _start_cluster(folder: Path) -> tuple[str, list[subprocess.Popen[bytes]]]:
    """``dask scheduler`` on a free port of 127.0.0.1 and one ``dask worker`` of one thread;
    the scheduler's address once the worker has joined, and both processes."""
    if not DASK.exists():
        pytest.skip(f"no dask command at {DASK}")
    info = folder / "scheduler.json"
    log = (folder / "cluster.log").open("wb")
    scheduler = [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                 "--no-dashboard", "--scheduler-file", str(info)]  # fmt: skip
    # no nanny: the worker is this one process, so that killing it leaves no orphan
    worker = [str(DASK), "worker", "--scheduler-file", str(info), "--nworkers", "1",
              "--nthreads", "1", "--no-dashboard", "--no-nanny"]  # fmt: skip
    procs = [subprocess.Popen(scheduler, env=_env(), stdout=log, stderr=log)]
    try:
        deadline = time.monotonic() + PROCESS_TIMEOUT_S
        while not info.exists() or not info.read_text().strip().endswith("}"):
            assert procs[0].poll() is None, (folder / "cluster.log").read_text()
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        procs.append(subprocess.Popen(worker, env=_env(), stdout=log, stderr=log))
        from distributed import Client

        with Client(scheduler_file=str(info), timeout=PROCESS_TIMEOUT_S) as client:
            client.wait_for_workers(1, timeout=PROCESS_TIMEOUT_S)
            address = str(client.scheduler.address)
    except BaseException:
        for p in reversed(procs):
            _stop(p)
        raise
    return address, procs


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A real dask cluster on localhost: its scheduler's ``tcp://`` address."""
    address, procs = _start_cluster(tmp_path_factory.mktemp("cluster"))
    try:
        yield address
    finally:
        for p in reversed(procs):
            _stop(p)


def test_outcomes_in_item_order_with_one_line_errors_in_process() -> None:
    seen = []
    out = fanout.run(math.sqrt, [4.0, -1.0, 9.0], workers=1,
                     progress=lambda done, total: seen.append((done, total)))  # fmt: skip
    assert [o.index for o in out] == [0, 1, 2]
    assert [o.value for o in out] == [2.0, None, 3.0]
    assert [o.error for o in out] == [None, "ValueError: math domain error", None]
    assert seen == [(1, 3), (2, 3), (3, 3)]


@pytest.mark.slow  # a real dask cluster
def test_outcomes_in_item_order_on_a_real_cluster(cluster: str) -> None:
    seen = []
    items = [16.0, -1.0, 1.0, 0.25, -2.0, 81.0]
    out = fanout.run(math.sqrt, items, scheduler=cluster,
                     progress=lambda done, total: seen.append((done, total)))  # fmt: skip
    assert [o.index for o in out] == list(range(6))
    assert [o.value for o in out] == [4.0, None, 1.0, 0.5, None, 9.0]
    assert [o.ok for o in out] == [True, False, True, True, False, True]
    assert out[1].error == out[4].error == "ValueError: math domain error"
    assert seen == [(k, 6) for k in range(1, 7)]


def test_one_line_keeps_the_type_and_the_first_line() -> None:
    assert fanout.one_line(KeyError("x")) == "KeyError: 'x'"
    assert fanout.one_line(ValueError("first\nsecond")) == "ValueError: first"
    assert fanout.one_line(RuntimeError()) == "RuntimeError"


@pytest.mark.slow
def test_an_unreachable_scheduler_is_a_robcal_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(fanout, "CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(InputError, match=f"--scheduler tcp://127.0.0.1:{port}: cannot connect"):
        fanout.run(math.sqrt, [1.0, 4.0], scheduler=f"tcp://127.0.0.1:{port}")
    with pytest.raises(InputError, match="--workers must be at least 1"):
        fanout.run(math.sqrt, [1.0], workers=0)


def _without_walls(rows: list) -> list:  # type: ignore[type-arg]
    return [replace(r, wall_s=0.0) for r in rows]


@pytest.mark.slow  # a real dask cluster
def test_noise_study_is_the_same_on_one_and_two_workers(er20: Robot) -> None:
    """Two seeds, two noise models, LS and LM: in this process and on an embedded cluster of
    two worker processes, every row but the wall times is identical."""
    kw = dict(noise_kinds=("gaussian", "uniform"), methods=("ls", "lm"), n_identify=30)
    here = noise_study(er20, [3, 4], workers=1, **kw)  # type: ignore[arg-type]
    there = noise_study(er20, [3, 4], workers=2, **kw)  # type: ignore[arg-type]
    assert len(here) == 2 * 2 * 3
    assert _without_walls(here) == _without_walls(there)
    # ...and the data sets really differ, so that the comparison could fail
    assert len({r.rms_true for r in here if r.method == "lm"}) == 4


@pytest.mark.slow  # a real dask cluster
def test_a_failed_data_set_names_its_noise_and_seed(er20: Robot, cluster: str) -> None:
    first = "noise gaussian seed 0: InputError: fitting an anchor needs at least 4 poses, got 0"
    with pytest.raises(TaskError, match=f"^2 of 2 data sets failed; the first, {first}$"):
        noise_study(er20, [0, 1], noise_kinds=("gaussian",), methods=("lm",), n_identify=0,
                    scheduler=cluster)  # fmt: skip


@pytest.mark.slow  # a real dask cluster
def test_study_command_on_a_real_cluster(cluster: str, tmp_path: Path, er20: Robot) -> None:
    """``robcal study --scheduler``: the rows it writes are the ones computed here."""
    out = tmp_path / "study"
    args = ["study", "--scheduler", cluster, "--seeds", "2", "--noise", "gaussian",
            "--methods", "lm", "--poses", "30", "--out", str(out)]  # fmt: skip
    done = subprocess.run([sys.executable, "-m", "robcal.cli", *args], env=_env(),
                          capture_output=True, text=True, timeout=180)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "gaussian: best median is LM (iterated)" in done.stdout
    assert "wrote" in done.stdout
    assert "Traceback" not in done.stderr and "WARNING" not in done.stderr, done.stderr
    with (out / "study.csv").open() as fh:
        written = list(csv.DictReader(fh))
    here = noise_study(er20, [0, 1], noise_kinds=("gaussian",), methods=("lm",), n_identify=30)
    assert [(r["seed"], r["method"]) for r in written] == [(str(r.seed), r.method) for r in here]
    for w, h in zip(written, here, strict=True):
        assert float(w["rms_true"]) == pytest.approx(h.rms_true, rel=1e-9, abs=1e-12)


@pytest.mark.slow  # a real dask cluster
def test_a_lost_cluster_raises_with_what_finished(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The scheduler killed while tasks run: a robcal error saying how many had finished,
    carrying their outcomes."""
    address, procs = _start_cluster(tmp_path)
    monkeypatch.setattr(fanout, "LOST_AFTER_S", 3.0)

    def kill_scheduler(done: int, total: int) -> None:
        if done == 2:
            procs[0].kill()

    try:
        started = time.monotonic()
        with pytest.raises(ClusterLostError, match=r"after 2 of 4 tasks finished") as info:
            fanout.run(time.sleep, [0.0, 0.0, 60.0, 60.0], scheduler=address,
                       progress=kill_scheduler)  # fmt: skip
        assert time.monotonic() - started < 30.0
        assert [(o.index, o.error) for o in info.value.outcomes] == [(0, None), (1, None)]
    finally:
        procs[1].kill()  # its scheduler is gone: a graceful stop would wait for it
        for p in reversed(procs):
            _stop(p)


@pytest.mark.slow  # a real dask cluster
def test_plan_curve_is_the_same_on_a_cluster(er20: Robot, cluster: str) -> None:
    """``robcal plan --scheduler``: the curve's planned designs run on the cluster, the random
    ones here, and the plan is the one computed here alone."""
    import numpy as np

    from robcal.planning.candidates import Constraints
    from robcal.planning.plan import make_setup, plan_campaign

    cons = Constraints(joint_box=np.stack([er20.q_min, er20.q_max], axis=1))
    setup = make_setup(er20, "drawwire")
    kw = dict(n_candidates=2000, curve=(10, 20, 30))
    here = plan_campaign(er20, setup, 20, cons, np.random.default_rng(5), **kw)  # type: ignore[arg-type]
    there = plan_campaign(er20, setup, 20, cons, np.random.default_rng(5), scheduler=cluster,
                          **kw)  # type: ignore[arg-type]  # fmt: skip
    assert [c.n_poses for c in here.curve] == [10, 20, 30]
    assert here.curve == there.curve
    assert here.curve[0].planned > here.curve[2].planned  # more poses, better: not all equal
    assert np.array_equal(here.q, there.q)
