"""Independent tasks fanned out on dask.distributed: the one place robcal runs work in parallel.

:func:`run` maps a function over items and returns one :class:`Outcome` per item, in item
order. Without a scheduler address it starts an embedded ``LocalCluster`` (worker processes,
one thread and one BLAS thread each, no dashboard, quiet logs) and closes it before returning;
with ``"tcp://HOST:PORT"`` it connects to a cluster the user runs (``dask scheduler`` and
``dask worker``). One worker and no scheduler run the items here, in this process: a cluster
of one would only add its start (about a second) and the shipping of every task.

A task gets everything it needs (its seed included) in its item, so the results do not depend
on the number of workers, on which worker runs a task or on the order they finish in.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager, suppress
from dataclasses import dataclass
from typing import Any, TypeVar

from robcal.errors import ClusterLostError, InputError

T = TypeVar("T")

#: Environment of the embedded cluster's workers: one BLAS thread each (the workers already
#: fill the cores, and the estimators' small matrix products only lose to thread hand-offs).
BLAS_THREAD_VARS: tuple[str, ...] = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

#: Loggers of dask.distributed and its transport, silenced while :func:`run` works: what goes
#: wrong reaches the caller as an outcome's error or an exception.
_NOISY_LOGGERS = ("distributed", "tornado", "bokeh")

#: How long a cluster may have no worker, or a lost scheduler be retried, before :func:`run`
#: gives up (s).
LOST_AFTER_S = 30.0

#: How long :func:`run` waits for each completion before it checks the cluster (s).
_POLL_S = 0.2

#: Time to connect to a scheduler (s).
CONNECT_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class Outcome:
    """What one task of :func:`run` gave.

    Attributes
    ----------
    index : int
        Position of the task's item in ``items``.
    value : object or None
        ``fn(item)`` when it succeeded.
    error : str or None
        One-line reason (``"ValueError: ..."``) when ``fn`` raised; ``value`` is None then.
    """

    index: int
    value: Any | None
    error: str | None

    @property
    def ok(self) -> bool:
        """The task succeeded."""
        return self.error is None


def run(
    fn: Callable[[T], Any],
    items: Sequence[T],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Outcome]:
    """``fn`` over ``items``; one :class:`Outcome` per item, in item order.

    Parameters
    ----------
    fn : callable ``item -> value``
        Shipped to the workers by (cloud)pickle, as are the items: a module-level function or
        a ``functools.partial`` of one. Should it pickle to more than a few hundred kB (shared
        arrays), it is sent to each worker once, not with every task.
    items : sequence
        One task each; an item carries everything its task needs (its seed included).
    scheduler : str, optional
        ``"tcp://HOST:PORT"`` of a running dask scheduler. None: an embedded ``LocalCluster``
        with ``workers`` worker processes, one thread each, closed before returning.
    workers : int, optional
        Worker processes of the embedded cluster (default: one per core, ``os.cpu_count()``,
        never more than the items). 1 without ``scheduler``: the items run in this process, one
        after the other, and no cluster is started. Ignored with ``scheduler``.
    progress : callable ``(done, total)``, optional
        Called in this thread each time a task finishes.

    Returns
    -------
    list of Outcome
        ``outcomes[i].index == i``. A task that raised has its ``error``; the others ran.

    Raises
    ------
    robcal.errors.ClusterLostError
        The scheduler went away, or no worker was left for :data:`LOST_AFTER_S`; its
        ``outcomes`` holds the tasks that had finished. A worker that dies is not an error:
        distributed runs its tasks again elsewhere (a task that kills three workers ends with a
        ``KilledWorker`` error in its outcome).
    robcal.errors.InputError
        ``workers`` below 1, or a scheduler address dask cannot reach.

    Notes
    -----
    Ctrl-C (``KeyboardInterrupt``) cancels the tasks, closes the client and the embedded
    cluster, its worker processes included, and propagates.
    """
    items = list(items)
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    n = workers or os.cpu_count() or 1
    if scheduler is None and (n == 1 or len(items) <= 1):
        return _run_here(fn, items, progress)
    with ExitStack() as stack:
        stack.enter_context(_quiet())
        if scheduler is None:
            scheduler = stack.enter_context(local_cluster(min(n, len(items))))
        client = stack.enter_context(_connect(scheduler))
        return _run_on(client, fn, items, progress)
    raise AssertionError("unreachable")  # pragma: no cover  (mypy: ExitStack may swallow)


def _run_here(
    fn: Callable[[T], Any], items: list[T], progress: Callable[[int, int], None] | None
) -> list[Outcome]:
    out = []
    for i, item in enumerate(items):
        try:
            out.append(Outcome(i, fn(item), None))
        except Exception as exc:
            out.append(Outcome(i, None, one_line(exc)))
        if progress:
            progress(i + 1, len(items))
    return out


def one_line(exc: BaseException) -> str:
    """``"TypeName: first line of the message"``: how an :class:`Outcome` states an error."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


@contextmanager
def local_cluster(workers: int) -> Iterator[str]:
    """An embedded ``LocalCluster`` of ``workers`` processes, one thread and one BLAS thread
    each, no dashboard, quiet; yields its scheduler address and closes it, workers included.

    The workers may still be starting when the address is yielded: tasks wait for them.
    """
    blas = dict.fromkeys(BLAS_THREAD_VARS, "1")
    cluster = _distributed().LocalCluster(
        n_workers=0,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        # None would still bind the scheduler's HTTP server to 8787 (and warn if it is taken)
        dashboard_address="127.0.0.1:0",
        worker_dashboard_address=None,
        silence_logs=logging.CRITICAL,  # a task's error is the caller's, not a log line
        env=blas,
    )
    try:
        _spawn_workers(cluster, workers, blas)
        yield str(cluster.scheduler_address)
    except BaseException:
        # Ctrl-C or an error: the workers' tasks are of no use any more, and a graceful close
        # waits seconds for each of them; stop them at once.
        with _sigint_ignored():  # a second Ctrl-C cannot break the stopping
            _stop_workers(cluster)
            cluster.close(timeout=5)
        raise
    with _sigint_ignored():
        cluster.close(timeout=5)


def _spawn_workers(cluster: Any, workers: int, env: dict[str, str]) -> None:
    """Start the worker processes, each with ``env`` and ignoring Ctrl-C from birth.

    A terminal's Ctrl-C reaches the whole process group; the workers are spawned while this
    process ignores it (an ignored signal survives exec, and Python then installs no handler of
    its own), so that only this process acts on it, by stopping the cluster. The spell lasts
    until the processes exist (milliseconds), not until they have started (a second or more).
    """
    import dask

    before = {p.pid for p in multiprocessing.active_children()}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # spawned processes inherit it; the nannies' env says it again
    # dask starts its workers with MALLOC_TRIM_THRESHOLD_ set, to hand freed memory back to the
    # system; that also pins glibc's mmap threshold at 128 kB, so that every temporary array of
    # the filters (2,000 particles x 19 parameters: 300 kB) is mapped and unmapped afresh, and
    # a study's data set took 3.4 s in a worker against 2.7 s without it (measured).
    spawn_env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    spawn_env.pop("MALLOC_TRIM_THRESHOLD_", None)
    try:
        with _sigint_ignored(), dask.config.set({"distributed.nanny.pre-spawn-environ": spawn_env}):
            cluster.scale(workers)
            deadline = time.monotonic() + LOST_AFTER_S
            while time.monotonic() < deadline:
                born = {p.pid for p in multiprocessing.active_children()} - before
                if len(born) >= workers:
                    break
                time.sleep(0.01)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _stop_workers(cluster: Any) -> None:
    """Close every nanny of a ``LocalCluster`` with a short grace (no restart of its worker),
    then SIGKILL any worker process still alive."""
    import asyncio

    nannies = list(cluster.workers.values())

    async def close_all() -> None:
        await asyncio.gather(
            *(n.close(timeout=0.5, reason="robcal: stopped") for n in nannies),
            return_exceptions=True,
        )

    with suppress(Exception):
        cluster.sync(close_all)
    for p in multiprocessing.active_children():
        with suppress(OSError):
            p.kill()


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore Ctrl-C for the block (in the main thread; elsewhere signals never arrive)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler if previous is None else previous)


@contextmanager
def _connect(address: str) -> Iterator[Any]:
    try:
        client = _distributed().Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--scheduler {address}: cannot connect ({one_line(exc)})") from None
    try:
        yield client
    finally:
        client.close(timeout=5)


def _distributed() -> Any:
    """The ``distributed`` package, imported on first use (it takes a second), untyped: its
    annotations are partial, and robcal uses a handful of its calls."""
    import distributed

    return distributed


@contextmanager
def _quiet() -> Iterator[None]:
    """Silence dask.distributed's loggers (CRITICAL only), for good: a client's background
    tasks may still log after :func:`run` has returned (a lost scheduler's reconnection)."""
    _distributed()  # its import configures its loggers, some with levels of their own
    names = [n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] in _NOISY_LOGGERS]
    for name in {*_NOISY_LOGGERS, *names}:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    yield


#: Above this pickled size (bytes) ``fn`` is sent to every worker once instead of in each task.
_SCATTER_BYTES = 256_000


def _run_on(
    client: Any,
    fn: Callable[[T], Any],
    items: list[T],
    progress: Callable[[int, int], None] | None,
) -> list[Outcome]:
    """Submit every item, then store each result as soon as its task finishes."""
    import cloudpickle  # type: ignore[import-untyped]

    futures: dict[Any, int] = {}  # distributed.Future -> item index
    try:
        task_fn: Any = fn
        if len(cloudpickle.dumps(fn)) > _SCATTER_BYTES:
            task_fn = client.scatter(fn, broadcast=True, hash=False)
        for i, item in enumerate(items):
            futures[client.submit(_apply, task_fn, item, pure=False)] = i
        with client.as_current():  # the client ``distributed.wait`` uses
            outcomes = _collect(client, futures, progress)
    except BaseException:
        if client.status == "running":
            client.cancel(list(futures), force=True)
        raise
    return [outcomes[i] for i in range(len(items))]


def _collect(
    client: Any, futures: dict[Any, int], progress: Callable[[int, int], None] | None
) -> dict[int, Outcome]:
    wait = _distributed().wait

    total = len(futures)
    outcomes: dict[int, Outcome] = {}
    pending = list(futures)
    no_worker_since: float | None = None
    while pending:
        try:
            done, not_done = wait(pending, timeout=_POLL_S, return_when="FIRST_COMPLETED")
        except TimeoutError:  # distributed's way of saying "none yet"
            done, not_done = set(), set(pending)
        except Exception:  # FuturesCancelledError: the client lost the scheduler
            if any(f.status in ("cancelled", "lost") for f in pending):
                raise _lost(outcomes, total, "the scheduler is gone") from None
            raise
        pending = list(not_done)
        for fut in done:
            i = futures[fut]
            if fut.status == "finished":
                outcomes[i] = Outcome(i, fut.result(), None)
            elif fut.status == "error":
                outcomes[i] = Outcome(i, None, one_line(fut.exception()))
            else:  # cancelled or lost: the scheduler is gone
                raise _lost(outcomes, total, f"a task was {fut.status}")
            if progress:
                progress(len(outcomes), total)
        if pending and not done:
            no_worker_since = _check_cluster(client, outcomes, total, no_worker_since)
    return outcomes


def _apply(fn: Callable[[Any], Any], item: Any) -> Any:
    return fn(item)


def _check_cluster(
    client: Any, outcomes: dict[int, Outcome], total: int, no_worker_since: float | None
) -> float | None:
    """Raise :class:`ClusterLostError` once the scheduler or every worker is gone for good;
    the time since when no worker was seen (None: some are there)."""
    if client.status not in ("running", "connecting"):
        raise _lost(outcomes, total, "the scheduler is gone")
    try:
        n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
    except Exception:  # a scheduler that does not answer is retried until LOST_AFTER_S
        n_workers = 0
    now = time.monotonic()
    if n_workers:
        return None
    if no_worker_since is None:
        return now
    if now - no_worker_since > LOST_AFTER_S:
        raise _lost(outcomes, total, f"no worker for {LOST_AFTER_S:g} s")
    return no_worker_since


def _lost(outcomes: dict[int, Outcome], total: int, why: str) -> ClusterLostError:
    done = [outcomes[i] for i in sorted(outcomes)]
    return ClusterLostError(
        f"the dask cluster was lost ({why}) after {len(done)} of {total} tasks finished", done
    )
