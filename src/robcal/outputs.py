"""Writing a command's output folder safely: checked before computing, then complete or untouched.

A command calls :func:`check_output_dir` before it computes anything, so that an ``--out`` that
is a file, cannot be written or already holds earlier results fails at once, in one line. It then
writes through :func:`output_dir`: every file goes into a fresh temporary folder, which is flushed
to disk and moved into place only when the set is complete. A crash, a full disk or Ctrl-C leaves
the destination as it was; a lock keeps two runs on one folder from interleaving.
:func:`check_output_file` and :func:`output_file` do the same for a command that writes one file.

Where things go, for a destination ``out`` in ``parent``:

- ``out`` does not exist: the temporary folder is ``parent/.out.robcal-tmp-XXXX`` and is renamed
  to ``out`` (one atomic rename).
- ``out`` is an existing folder (perhaps holding the user's other files, e.g. ``--out .``): the
  temporary folder is ``out/.robcal-tmp-XXXX`` (same file system, and ``parent`` need not be
  writable); earlier results are moved aside into ``out/.robcal-old-XXXX``, the new files renamed
  in, then the old ones deleted. Nothing but the named results is touched.
- the lock is ``parent/.out.robcal-lock`` (or ``out/.robcal-lock`` if ``parent`` is not
  writable), held for the writing and the renames: an exclusive ``flock`` (``msvcrt.locking`` on
  Windows) that the system releases when the process dies, however it dies, so a lock file left
  by a killed run is stale and simply taken over. The file names the owner's PID and host for
  the "another run" message.
"""

from __future__ import annotations

import errno
import fnmatch
import glob
import os
import secrets
import shutil
import signal
import socket
import sys
import tempfile
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from robcal.errors import InputError

if sys.platform != "win32":
    import fcntl

_TMP = "robcal-tmp-"
_OLD = "robcal-old-"


def check_output_dir(
    path: str | os.PathLike[str], force: bool = False, marker_files: Iterable[str] = ()
) -> None:
    """Refuse, before any computing, an output folder that robcal could not or should not fill.

    Parameters
    ----------
    path : path of the output folder (``--out``); it need not exist yet.
    force : bool
        Accept a folder that holds earlier results (``--force``): they will be replaced.
    marker_files : iterable of str
        Names (``fnmatch`` patterns, e.g. ``data.*``) of every file the command writes. A folder
        holding any of them holds earlier results.

    Raises
    ------
    InputError
        One line: ``path`` (or the nearest existing folder above it) is a file or cannot be
        written (by permission and by a real test: a file created and removed in it), ``path``
        holds earlier results and ``force`` is false, or another robcal run is writing there.
    """
    _check(Path(path), force, tuple(marker_files), probe_lock=True)


@contextmanager
def output_dir(
    path: str | os.PathLike[str], force: bool = False, marker_files: Iterable[str] = ()
) -> Iterator[Path]:
    """A temporary folder to write a command's outputs into, moved into place when complete.

    Parameters
    ----------
    path : path of the output folder; created (with its parents) if missing.
    force, marker_files
        As in :func:`check_output_dir`, which is checked again under the lock. With ``force``,
        every earlier file matching ``marker_files`` is replaced, so the folder holds one
        consistent set (a ``data.csv`` of an earlier run does not stay beside a new
        ``data.xlsx``).

    Yields
    ------
    Path
        An empty folder on the same file system as ``path``. Write every output there, under
        its final name; paths to report are ``Path(path) / name``.

    Raises
    ------
    InputError
        As :func:`check_output_dir`; or, when writing fails with an ``OSError`` (a full disk),
        one line naming ``path`` and the system's reason.

    Notes
    -----
    On any exception inside the ``with`` block (``KeyboardInterrupt`` included) the temporary
    folder is removed, the parents this call created are removed again, and ``path`` is left
    exactly as it was. Ctrl-C during the final renames is held back until they are done. What a
    killed run left behind (its temporary folder) is removed by the next run on ``path``.
    """
    shown = Path(path)
    markers = tuple(marker_files)
    _check(shown, force, markers, probe_lock=True)
    dest = _absolute(shown)
    created = _make_parents(dest.parent)
    try:
        with _locked(dest, shown):
            _check(shown, force, markers, probe_lock=False)
            _sweep(dest)
            tmp = _make_dir(dest if dest.is_dir() else dest.parent, _stage_prefix(dest))
            try:
                yield tmp
                _fsync_files(tmp)
                with _sigint_deferred():
                    _commit(tmp, dest, markers)
            except BaseException as exc:
                with _sigint_deferred():
                    shutil.rmtree(tmp, ignore_errors=True)
                if isinstance(exc, OSError):
                    raise _write_error(shown, exc) from exc
                raise
    except BaseException:
        _remove_empty(created)
        raise


def check_output_file(path: str | os.PathLike[str]) -> None:
    """Refuse, before any computing, an output file that cannot be written.

    Raises
    ------
    InputError
        One line: ``path`` is a folder, the folder it goes in is missing or a file, or that
        folder cannot be written.
    """
    shown = Path(path)
    dest = _absolute(shown)
    if dest.is_dir():
        raise InputError(f"--out {shown} is a folder; give the name of a file to write")
    if not dest.parent.is_dir():
        raise InputError(f"--out {shown}: the folder {dest.parent} does not exist")
    _check_writable(dest.parent, shown)


@contextmanager
def output_file(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary file beside ``path`` to write into, renamed over ``path`` when complete.

    The temporary name keeps ``path``'s suffix (libraries that choose a format by it still do).
    On any exception the temporary file is removed and ``path`` is untouched; an ``OSError``
    becomes a one-line :class:`InputError` naming ``path``.
    """
    shown = Path(path)
    check_output_file(shown)
    dest = _absolute(shown)
    tmp = dest.with_name(f".{dest.stem}.{_TMP}{secrets.token_hex(4)}{dest.suffix}")
    try:
        yield tmp
        _fsync(tmp)
        with _sigint_deferred():
            os.replace(tmp, dest)
    except BaseException as exc:
        with _sigint_deferred():
            tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise _write_error(shown, exc) from exc
        raise


# --- checks ----------------------------------------------------------------------------------


def _absolute(path: Path) -> Path:
    return Path(os.path.abspath(os.fspath(path)))


def _check(shown: Path, force: bool, markers: tuple[str, ...], probe_lock: bool) -> None:
    dest = _absolute(shown)
    if dest.exists() and not dest.is_dir():
        raise InputError(f"--out {shown} is a file, not a folder; choose a folder")
    target = dest
    while not target.exists() and target != target.parent:
        target = target.parent
    if not target.is_dir():
        raise InputError(f"--out {shown}: {target} is a file, not a folder")
    _check_writable(target, shown)
    found = _earlier(dest, markers)
    if found and not force:
        raise InputError(
            f"{shown} already holds earlier robcal results ({', '.join(found)}); "
            "use --force to replace them or choose another --out"
        )
    lock = _lock_path(dest)
    if probe_lock and lock.exists():
        with _locked(dest, shown):
            pass


def _check_writable(folder: Path, shown: Path) -> None:
    where = "" if folder == _absolute(shown) else f" ({folder} is not writable)"
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"cannot write --out {shown}{where}: permission denied")
    try:
        fd, probe = tempfile.mkstemp(prefix=".robcal-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"cannot write --out {shown}{where}: {_reason(exc)}") from None


def _earlier(dest: Path, markers: tuple[str, ...]) -> list[str]:
    if not markers or not dest.is_dir():
        return []
    return sorted(n for n in os.listdir(dest) if _matches(n, markers))


def _matches(name: str, markers: tuple[str, ...]) -> bool:
    return any(fnmatch.fnmatchcase(name, m) for m in markers)


def _reason(exc: OSError) -> str:
    return " ".join(str(exc.strerror or exc).split())


def _write_error(shown: Path, exc: OSError) -> InputError:
    return InputError(f"could not write {shown}: {_reason(exc)}; {shown} was left as it was")


# --- folders ---------------------------------------------------------------------------------


def _stage_prefix(dest: Path) -> str:
    return f".{_TMP}" if dest.is_dir() else f".{dest.name}.{_TMP}"


def _make_dir(parent: Path, prefix: str) -> Path:
    """A new folder ``parent/prefixXXXXXXXX`` with the usual (umask) permissions."""
    while True:
        path = parent / f"{prefix}{secrets.token_hex(4)}"
        try:
            path.mkdir(0o777)
        except FileExistsError:
            continue
        return path


def _make_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; the ones created, outermost first."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    missing.reverse()
    for p in missing:
        p.mkdir(exist_ok=True)
    return missing


def _remove_empty(created: list[Path]) -> None:
    for p in reversed(created):
        try:
            p.rmdir()
        except OSError:
            return


def _sweep(dest: Path) -> None:
    """Remove what a killed run (SIGKILL, power loss) left of its writing to ``dest``.

    Called under the lock: every run creates and removes its temporary folder while it holds
    the lock, so any such folder found now is a dead run's. Its half-written set is deleted; a
    set-aside folder of earlier results (a run killed amid its final renames) gives back the
    files missing from ``dest``, then goes.
    """
    stale = list(dest.parent.glob(f".{glob.escape(dest.name)}.{_TMP}*")) if dest.name else []
    if dest.is_dir():
        stale += dest.glob(f".{_TMP}*")
        for aside in dest.glob(f".{_OLD}*"):
            for entry in aside.iterdir():
                if not (dest / entry.name).exists():
                    os.rename(entry, dest / entry.name)
            stale.append(aside)
    for folder in stale:
        shutil.rmtree(folder, ignore_errors=True)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDWR if os.name == "nt" else os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_files(folder: Path) -> None:
    """Flush every file to disk: a full disk may only show here (delayed allocation, NFS)."""
    for root, _, files in os.walk(folder):
        for name in files:
            _fsync(Path(root) / name)


def _fsync_dir(folder: Path) -> None:
    try:
        _fsync(folder)
    except OSError:  # folders cannot be opened on Windows; the rename stands anyway
        pass


def _commit(tmp: Path, dest: Path, markers: tuple[str, ...]) -> None:
    """Put the complete set in ``tmp`` at ``dest``."""
    if not dest.is_dir():
        try:
            os.rename(tmp, dest)
        except OSError as exc:
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
        else:
            _fsync_dir(dest.parent)
            return
    new = sorted(os.listdir(tmp))
    old = sorted(
        n
        for n in os.listdir(dest)
        if not n.startswith(".robcal-") and (n in new or _matches(n, markers))
    )
    aside = _make_dir(dest, f".{_OLD}")
    moved: list[str] = []
    placed: list[str] = []
    try:
        for name in old:
            os.rename(dest / name, aside / name)
            moved.append(name)
        for name in new:
            os.rename(tmp / name, dest / name)
            placed.append(name)
    except OSError:
        for name in reversed(placed):
            os.rename(dest / name, tmp / name)
        for name in reversed(moved):
            os.rename(aside / name, dest / name)
        aside.rmdir()
        raise
    _fsync_dir(dest)
    tmp.rmdir()
    shutil.rmtree(aside, ignore_errors=True)


# --- interrupts ------------------------------------------------------------------------------


@contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold Ctrl-C back until the block is done, then raise ``KeyboardInterrupt``."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler if previous is None else previous)
    if caught:
        raise KeyboardInterrupt


# --- the lock --------------------------------------------------------------------------------


def _lock_path(dest: Path) -> Path:
    if dest.name and os.access(dest.parent, os.W_OK | os.X_OK):
        return dest.parent / f".{dest.name}.robcal-lock"
    return dest / ".robcal-lock"


def _busy(shown: Path, owner: str) -> InputError:
    pid = owner.split()[0] if owner.split() else ""
    who = f" (pid {pid})" if pid else ""
    return InputError(
        f"another robcal run{who} is writing {shown}; wait for it to finish or choose another --out"
    )


@contextmanager
def _locked(dest: Path, shown: Path) -> Iterator[None]:
    """Hold the lock of ``dest`` for the block, or raise the one-line "another run" error."""
    lock = _lock_path(dest)
    fd = _acquire(lock, shown)
    try:
        yield
    finally:
        if sys.platform == "win32":  # an open file cannot be removed there
            os.close(fd)
            with suppress(OSError):
                lock.unlink(missing_ok=True)
        else:  # removed while still held: a run that opened it meanwhile sees and retries
            lock.unlink(missing_ok=True)
            os.close(fd)


def _acquire(lock: Path, shown: Path) -> int:
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        if not _try_lock(fd):
            owner = _read_owner(fd)
            os.close(fd)
            raise _busy(shown, owner)
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if not same:  # its holder removed it between our open and our lock: take a fresh one
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        return fd


def _try_lock(fd: int) -> bool:
    """Lock ``fd`` exclusively without waiting; the system releases it when the process dies."""
    if sys.platform == "win32":
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _read_owner(fd: int) -> str:
    try:
        return os.read(fd, 200).decode(errors="replace")
    except OSError:
        return ""
