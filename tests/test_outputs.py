"""Safe outputs: ``--out`` checked before computing, written all or nothing, one run at a time."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import textwrap
from collections.abc import Callable
from fnmatch import fnmatchcase
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import robcal.outputs as outputs
from robcal.calibration import CalibrationOptions, calibrate
from robcal.cli import app
from robcal.errors import InputError
from robcal.io import load_robot, read_dataset, write_dataset
from robcal.outputs import check_output_dir, check_output_file, output_dir, output_file
from robcal.report.calibration_report import CALIBRATION_FILES, write_outputs
from robcal.report.simulation_files import SIMULATION_FILES
from robcal.report.study_report import STUDY_FILES
from robcal.simulation import random_errors, simulate_stations

runner = CliRunner()

MARKERS = ("result.json", "data.*")


def _leftovers(folder: Path) -> list[str]:
    """Temporary folders, set-aside folders and locks of robcal in ``folder`` and one level down."""
    found = [p for p in folder.iterdir() if "robcal-" in p.name]
    found += [c for p in folder.iterdir() if p.is_dir() for c in p.iterdir() if "robcal-" in c.name]
    return sorted(str(p.relative_to(folder)) for p in found)


def _one_line(exc: pytest.ExceptionInfo[InputError]) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


# --- check_output_dir ------------------------------------------------------------------------


def test_a_file_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "results.csv"
    f.write_text("x")
    with pytest.raises(InputError) as exc:
        check_output_dir(f)
    assert "is a file, not a folder" in _one_line(exc)
    with pytest.raises(InputError, match="is a file"):
        check_output_dir(f / "below")  # the nearest existing parent is that file


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0, reason="root ignores modes")
def test_a_folder_without_write_permission_is_refused(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(0o500)
    try:
        with pytest.raises(InputError) as exc:
            check_output_dir(locked)
        assert "cannot write --out" in _one_line(exc)
        with pytest.raises(InputError, match=r"locked is not writable"):
            check_output_dir(locked / "new" / "deeper")
    finally:
        locked.chmod(0o700)


def test_a_folder_the_permissions_forbid_is_refused_for_anyone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The permission check itself, also when the tests run as root (who passes any mode)."""
    monkeypatch.setattr(outputs.os, "access", lambda path, mode: False)
    with pytest.raises(InputError) as exc:
        check_output_dir(tmp_path / "new")
    assert _one_line(exc) == (
        f"cannot write --out {tmp_path / 'new'} ({tmp_path} is not writable): permission denied"
    )


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")
def test_a_place_nobody_can_write_is_refused_even_for_root() -> None:
    """``os.access`` says yes to root everywhere; the real test (a file made there) says no."""
    with pytest.raises(InputError) as exc:
        check_output_dir("/proc/robcal-out")
    assert _one_line(exc).startswith("cannot write --out /proc/robcal-out (/proc is not writable")


def test_earlier_results_are_refused_unless_forced(tmp_path: Path) -> None:
    (tmp_path / "data.xlsx").write_text("old")
    (tmp_path / "result.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("the user's")
    with pytest.raises(InputError) as exc:
        check_output_dir(tmp_path, marker_files=MARKERS)
    assert _one_line(exc) == (
        f"{tmp_path} already holds earlier robcal results (data.xlsx, result.json); "
        "use --force to replace them or choose another --out"
    )
    check_output_dir(tmp_path, force=True, marker_files=MARKERS)
    check_output_dir(tmp_path, marker_files=("study.csv",))  # other commands' files do not count
    check_output_dir(tmp_path / "new" / "deeper", marker_files=MARKERS)
    assert not (tmp_path / "new").exists()  # checking creates nothing
    assert _leftovers(tmp_path) == []


# --- output_dir ------------------------------------------------------------------------------


def test_a_new_folder_appears_complete_with_the_usual_permissions(tmp_path: Path) -> None:
    dest = tmp_path / "a" / "out"
    with output_dir(dest, marker_files=MARKERS) as tmp:
        assert tmp.parent == dest.parent and tmp.name.startswith(".out.robcal-tmp-")
        assert (tmp_path / "a" / ".out.robcal-lock").exists()
        (tmp / "data.csv").write_text("1,2\n")
        (tmp / "result.json").write_text("{}")
        assert not dest.exists()  # nothing at the destination until the set is complete
    assert sorted(p.name for p in dest.iterdir()) == ["data.csv", "result.json"]
    umask = os.umask(0)
    os.umask(umask)
    assert dest.stat().st_mode & 0o777 == 0o777 & ~umask
    assert _leftovers(tmp_path / "a") == []


def test_forced_results_replace_the_earlier_set_and_keep_other_files(tmp_path: Path) -> None:
    (tmp_path / "data.xlsx").write_text("old")  # an earlier run in another format
    (tmp_path / "result.json").write_text("old")
    (tmp_path / "notes.txt").write_text("the user's")
    with output_dir(tmp_path, force=True, marker_files=MARKERS) as tmp:
        assert tmp.parent == tmp_path  # inside an existing folder: its parent may be read-only
        (tmp / "data.csv").write_text("new")
        (tmp / "result.json").write_text("new")
        assert (tmp_path / "result.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.csv", "notes.txt", "result.json"]
    assert (tmp_path / "result.json").read_text() == "new"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
def test_an_error_or_ctrl_c_while_writing_leaves_a_new_destination_absent(
    tmp_path: Path, error: BaseException
) -> None:
    dest = tmp_path / "a" / "b" / "out"
    with pytest.raises(type(error)), output_dir(dest) as tmp:
        (tmp / "result.json").write_text("{}")
        raise error
    assert not (tmp_path / "a").exists()  # the parents it made are gone again
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
def test_an_error_or_ctrl_c_while_writing_keeps_the_earlier_results(
    tmp_path: Path, error: BaseException
) -> None:
    (tmp_path / "result.json").write_text("old")
    with pytest.raises(type(error)), output_dir(tmp_path, True, MARKERS) as tmp:
        (tmp / "result.json").write_text("new")
        (tmp / "data.csv").write_text("new")
        raise error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]
    assert (tmp_path / "result.json").read_text() == "old"


def _enospc(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "somewhere")


def test_a_full_disk_is_one_line_and_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    dest = tmp_path / "out"
    with pytest.raises(InputError) as exc, output_dir(dest) as tmp:
        (tmp / "calibrated_robot.yaml").write_text("written")
        monkeypatch.setattr(Path, "write_text", _enospc)
        (tmp / "report.html").write_text("never")
    assert (
        _one_line(exc)
        == f"could not write {dest}: No space left on device; {dest} was left as it was"
    )
    assert not dest.exists()
    assert _leftovers(tmp_path) == []


def test_a_full_disk_seen_only_when_flushing_is_caught_too(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With delayed allocation (ext4, XFS) or NFS, ENOSPC may only come from fsync."""
    (tmp_path / "result.json").write_text("old")
    monkeypatch.setattr(outputs.os, "fsync", _enospc)
    with pytest.raises(InputError, match="No space left on device"):
        with output_dir(tmp_path, True, MARKERS) as tmp:
            (tmp / "result.json").write_text("new")
    assert (tmp_path / "result.json").read_text() == "old"
    assert _leftovers(tmp_path) == []


def test_a_failed_rename_puts_the_earlier_results_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "data.csv").write_text("old")
    (tmp_path / "result.json").write_text("old")
    real = os.rename
    calls = []

    def flaky(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        calls.append((src, dst))
        if len(calls) == 4:  # two moved aside, one new placed, then the disk goes away
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real(src, dst)

    monkeypatch.setattr(outputs.os, "rename", flaky)
    with pytest.raises(InputError, match="Input/output error"):
        with output_dir(tmp_path, True, MARKERS) as tmp:
            (tmp / "data.csv").write_text("new")
            (tmp / "result.json").write_text("new")
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == {
        "data.csv": "old",
        "result.json": "old",
    }


def test_what_a_killed_run_left_is_cleared_by_the_next(tmp_path: Path) -> None:
    dest = tmp_path / "out"
    dest.mkdir()
    (dest / "result.json").write_text("old")
    (tmp_path / ".out.robcal-tmp-dead1").mkdir()  # killed while writing a new folder
    (tmp_path / ".other.robcal-tmp-live1").mkdir()  # another destination's: not ours to touch
    (dest / ".robcal-tmp-dead2").mkdir()  # killed while writing into the folder
    (dest / ".robcal-tmp-dead2" / "data.csv").write_text("half")
    (dest / ".robcal-old-dead3").mkdir()  # killed amid the renames: earlier data.csv set aside
    (dest / ".robcal-old-dead3" / "data.csv").write_text("old")
    (dest / ".robcal-old-dead3" / "result.json").write_text("older")
    with output_dir(dest, marker_files=("notes.txt",)) as tmp:
        (tmp / "notes.txt").write_text("new")
    assert {p.name: p.read_text() for p in dest.iterdir()} == {
        "data.csv": "old",
        "result.json": "old",
        "notes.txt": "new",
    }
    assert _leftovers(tmp_path) == [".other.robcal-tmp-live1"]


# --- the lock --------------------------------------------------------------------------------


def test_a_held_lock_stops_a_second_run_at_once(tmp_path: Path) -> None:
    dest = tmp_path / "out"
    with output_dir(dest) as tmp:
        (tmp / "a.txt").write_text("first")
        with pytest.raises(InputError) as exc:
            check_output_dir(dest)
        assert _one_line(exc) == (
            f"another robcal run (pid {os.getpid()}) is writing {dest}; "
            "wait for it to finish or choose another --out"
        )
        with pytest.raises(InputError, match="another robcal run"), output_dir(dest):
            pass
    assert sorted(p.name for p in dest.iterdir()) == ["a.txt"]
    assert _leftovers(tmp_path) == []


def test_a_lock_held_by_another_process_is_seen(tmp_path: Path) -> None:
    dest = tmp_path / "out"
    holder = textwrap.dedent(
        f"""
        import sys, time
        from robcal.outputs import output_dir
        with output_dir({str(dest)!r}):
            print("holding", flush=True)
            sys.stdin.readline()
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", holder], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "holding"
        with pytest.raises(InputError, match=f"another robcal run \\(pid {proc.pid}\\)"):
            check_output_dir(dest)
    finally:
        proc.communicate("done\n", timeout=30)
    assert proc.returncode == 0 and dest.is_dir()
    check_output_dir(dest)  # released


def test_a_stale_lock_of_a_dead_run_is_taken_over(tmp_path: Path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock = tmp_path / ".out.robcal-lock"
    lock.write_text(f"{dead.pid} host\n")  # left by a run that was killed
    with output_dir(tmp_path / "out") as tmp:
        assert lock.read_text().split()[0] == str(os.getpid())
        (tmp / "a.txt").write_text("x")
    assert (tmp_path / "out" / "a.txt").exists() and not lock.exists()


# --- output_file -----------------------------------------------------------------------------


def test_output_file_replaces_the_file_whole_or_not_at_all(tmp_path: Path) -> None:
    dest = tmp_path / "compensated.csv"
    dest.write_text("old")
    with pytest.raises(RuntimeError), output_file(dest) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".csv"
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert dest.read_text() == "old" and sorted(tmp_path.iterdir()) == [dest]
    with output_file(dest) as tmp:
        tmp.write_text("new")
    assert dest.read_text() == "new" and sorted(tmp_path.iterdir()) == [dest]
    with pytest.raises(InputError, match="is a folder"):
        check_output_file(tmp_path)
    with pytest.raises(InputError, match="does not exist"):
        check_output_file(tmp_path / "missing" / "x.csv")


# --- the commands ----------------------------------------------------------------------------


def _never(*args: object, **kwargs: object) -> None:
    raise AssertionError("computed although --out was refused")


def test_simulate_refuses_earlier_results_before_computing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "sim"
    first = runner.invoke(app, ["simulate", "--poses", "5", "--out", str(out)])
    assert first.exit_code == 0, first.output
    truth = (out / "truth.json").read_text()
    monkeypatch.setattr("robcal.simulation.simulate_stations", _never)
    again = runner.invoke(app, ["simulate", "--poses", "5", "--seed", "1", "--out", str(out)])
    assert again.exit_code == 2
    assert again.stderr == (
        f"robcal: error: {out} already holds earlier robcal results (data.csv, true_robot.yaml, "
        "truth.json); use --force to replace them or choose another --out\n"
    )
    assert (out / "truth.json").read_text() == truth
    monkeypatch.undo()
    args = ["simulate", "--poses", "5", "--seed", "1", "--format", "parquet", "--force"]
    forced = runner.invoke(app, [*args, "--out", str(out)])
    assert forced.exit_code == 0, forced.output
    assert sorted(p.name for p in out.iterdir()) == [
        "data.parquet",
        "true_robot.yaml",
        "truth.json",
    ]
    assert (out / "truth.json").read_text() != truth
    assert _leftovers(tmp_path) == []


def test_out_at_a_file_fails_before_computing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    f = tmp_path / "taken.txt"
    f.write_text("x")
    monkeypatch.setattr("robcal.simulation.simulate_stations", _never)
    monkeypatch.setattr("robcal.cli.study.noise_study_with_progress", _never)
    for command in (["simulate"], ["study", "--seeds", "1"]):
        res = runner.invoke(app, [*command, "--out", str(f)])
        assert res.exit_code == 2, res.output
        assert res.stderr == f"robcal: error: --out {f} is a file, not a folder; choose a folder\n"


def test_study_refuses_earlier_results_before_computing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "study.png").write_bytes(b"old")
    monkeypatch.setattr("robcal.cli.study.noise_study_with_progress", _never)
    res = runner.invoke(app, ["study", "--seeds", "1", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "already holds earlier robcal results (study.png)" in res.stderr


def test_simulate_on_a_full_disk_says_so_in_one_line_and_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "sim"
    monkeypatch.setattr(Path, "write_text", _enospc)  # data.csv is written, true_robot.yaml not
    res = runner.invoke(app, ["simulate", "--poses", "5", "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert res.stderr == (
        f"robcal: error: could not write {out}: No space left on device; {out} was left as it was\n"
    )
    assert not out.exists() and _leftovers(tmp_path) == []


@pytest.mark.slow
def test_each_writer_names_all_its_files_as_markers(tmp_path: Path) -> None:
    """A folder holding any file a command writes is refused: the marker lists must be whole."""

    def written(folder: Path, markers: tuple[str, ...]) -> set[str]:
        names = {p.name for p in folder.iterdir()}
        assert all(any(fnmatchcase(n, m) for m in markers) for n in names), (names, markers)
        return names

    res = runner.invoke(app, ["simulate", "--poses", "5", "--out", str(tmp_path / "sim")])
    assert res.exit_code == 0, res.output
    assert written(tmp_path / "sim", SIMULATION_FILES) == {"data.csv", "true_robot.yaml",
                                                           "truth.json"}  # fmt: skip
    args = ["study", "--seeds", "1", "--noise", "uniform", "--methods", "lm", "--workers", "1"]
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "study")])
    assert res.exit_code == 0, res.output
    assert written(tmp_path / "study", STUDY_FILES) == set(STUDY_FILES)
    files = _calibrated(tmp_path, lambda res, out: write_outputs(res, out))
    assert written(tmp_path / "cal", CALIBRATION_FILES) == set(CALIBRATION_FILES)
    assert all(p.parent == tmp_path / "cal" and p.exists() for p in files.values())


def _calibrated(tmp_path: Path, write: Callable[..., dict[str, Path]]) -> dict[str, Path]:
    er20 = load_robot("er20_c10")
    rng = np.random.default_rng(1)
    sim = simulate_stations(er20, random_errors(er20, rng), 80, rng)
    data = read_dataset(write_dataset(tmp_path / "data.csv", sim.q, sim.measured), 6)
    result = calibrate(er20, data, CalibrationOptions(curve=False))
    return write(result, tmp_path / "cal")


@pytest.mark.slow
def test_calibration_outputs_are_refused_over_earlier_ones_unless_forced(tmp_path: Path) -> None:
    cal = tmp_path / "cal"
    cal.mkdir()
    (cal / "report.html").write_text("old")
    with pytest.raises(InputError, match=r"already holds earlier robcal results \(report.html\)"):
        _calibrated(tmp_path, lambda res, out: write_outputs(res, out))
    assert (cal / "report.html").read_text() == "old"
    files = _calibrated(tmp_path, lambda res, out: write_outputs(res, out, force=True))
    assert json.loads(files["result"].read_text())
    assert files["report"].read_text() != "old"
    assert _leftovers(tmp_path) == []
