"""Executors: serial, a local process pool and dask.distributed, all ``concurrent.futures``.

Every simulation is one task ``run_task(objective, point, seed)``. Results are keyed by
simulation index, never by completion order, so the executor cannot change a campaign's
result. A task whose worker dies (``BrokenProcessPool``, dask's ``KilledWorker``, a lost
connection) is retried once; if it fails again it is reported as a failed simulation
(robustness NaN) and the campaign goes on. An exception raised by the objective itself is
deterministic, so it is reported at once, not retried.

dask is optional and imported only here, only when ``--executor tcp://...`` asks for it. A
dask cluster that has had no worker for :data:`NO_WORKER_GRACE_S` seconds (its nannies gave
up restarting crashed workers, or every worker was stopped) stops the campaign with
:class:`ClusterLost`: the tasks would wait for a worker for ever.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import signal
import threading
import time
import traceback
from collections.abc import Callable, Collection, Iterator, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Executor,
    Future,
    ProcessPoolExecutor,
    as_completed,
    wait,
)
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from edsr.progress import seconds_from_env
from edsr.workers import too_many_workers

from .errors import ClusterLost, InvalidCampaign
from .objectives import as_robustness, worst


@dataclass(frozen=True, slots=True, kw_only=True)
class Outcome:
    """One simulation's result: ``status`` is ``ok``, ``error`` (objective raised) or
    ``failed`` (the worker died twice). ``parts`` are the robustness of each conjunct of the
    requirement when the objective exposes them (``objective.parts``), else empty;
    ``robustness`` is their minimum."""

    robustness: float
    status: str = "ok"
    error: str = ""
    parts: tuple[float, ...] = ()


def run_task(objective: Any, point: tuple[float, ...], seed: int) -> Outcome:
    """Evaluate one point (runs in the worker)."""
    try:
        if hasattr(objective, "parts"):
            parts = tuple(as_robustness(v) for v in objective.parts(point, seed=seed))
            value = worst(parts)  # a NaN part makes the minimum NaN
            return Outcome(robustness=value, parts=parts)
        value = as_robustness(objective(point, seed=seed))
    except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure, no verdict
        return Outcome(robustness=math.nan, status="error",
                       error=f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}")
    return Outcome(robustness=value)


Task = tuple[Any, tuple[float, ...], int]


def evaluate_all(executor: Executor, tasks: Sequence[Task],
                 on_done: Callable[[int, Outcome], None]) -> list[Outcome]:
    """Run ``tasks``; call ``on_done(i, outcome)`` as each finishes; return outcomes in order.

    Raises :class:`ClusterLost` when ``executor`` (a dask cluster's) has had no worker for
    its grace period; the outcomes given to ``on_done`` until then are final."""
    results: list[Outcome | None] = [None] * len(tasks)
    retry: list[int] = []
    futures = {executor.submit(run_task, *t): i for i, t in enumerate(tasks)}
    for fut in _completed(executor, futures):
        i = futures[fut]
        try:
            results[i] = fut.result()
        except Exception:
            retry.append(i)
            continue
        on_done(i, results[i])  # type: ignore[arg-type]
    # One at a time, in a worker no other task shares (the pool's isolated one when it has
    # one): a task that kills its worker again then takes no innocent task with it. On the
    # shared pool a retry that crashed broke the tasks other runs' threads had in flight, and
    # theirs broke it: healthy points were recorded failed (20 of 33 "failed" in a probe of
    # 2026-12-24, --workers 2), and --resume kept them.
    isolated = getattr(executor, "submit_isolated", None)
    for i in sorted(retry):
        try:
            if isolated is not None:
                results[i] = isolated(run_task, *tasks[i])
            else:
                fut = executor.submit(run_task, *tasks[i])
                for _ in _completed(executor, [fut]):
                    results[i] = fut.result()
        except ClusterLost:
            raise  # no worker to retry on: not a failure of this task
        except Exception as exc:
            results[i] = Outcome(robustness=math.nan, status="failed",
                                 error=f"worker died twice: {type(exc).__name__}: {exc}")
        on_done(i, results[i])  # type: ignore[arg-type]
    return results  # type: ignore[return-value]


#: How often, in seconds, a wait for tasks on a dask cluster looks whether it has workers.
_WAKE_S = 0.5


def _completed(executor: Executor, futures: Collection[Future[Any]]) -> Iterator[Future[Any]]:
    """``as_completed(futures)``; on an executor with ``check_cluster`` (:class:`DaskExecutor`)
    it is called every :data:`_WAKE_S` while tasks are pending, and raises
    :class:`ClusterLost` out of the wait (an untimed as_completed waited for ever on a cluster
    that had lost every worker)."""
    check = getattr(executor, "check_cluster", None)
    if check is None:
        yield from as_completed(futures)
        return
    pending = set(futures)
    while pending:
        done, pending = wait(pending, timeout=_WAKE_S, return_when=FIRST_COMPLETED)
        yield from done
        if pending:
            check()


class SerialExecutor(Executor):
    """Runs each task at submit time, in the calling thread."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        fut: Future[Any] = Future()
        try:
            result = fn(*args, **kwargs)
        except Exception as exc:
            fut.set_exception(exc)
        else:
            fut.set_result(result)
        # KeyboardInterrupt and SystemExit propagate from here: inside a future that a signal
        # left half-set, they would make as_completed() wait for ever instead of exiting 130.
        return fut


def _exit_with_parent(parent_pid: int) -> None:
    """Worker initializer: leave when the campaign process dies (say, SIGKILLed), instead of
    lingering as an orphan; ignore SIGINT, which a terminal's Ctrl-C sends to the whole process
    group: the campaign process stops the search and shuts the pool down (a worker's own
    KeyboardInterrupt came back to a driver thread as the task's exception)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, name="falsify-parent-watch", daemon=True).start()


class ResilientProcessPool(Executor):
    """A spawn-context ``ProcessPoolExecutor`` that replaces itself when a worker dies.

    A dead worker breaks every pending future of a ``ProcessPoolExecutor``; those tasks come
    back to :func:`evaluate_all` as failures and are retried on the fresh pool.
    """

    def __init__(self, workers: int) -> None:
        self._workers = workers
        self._lock = threading.Lock()
        self._pool = self._new(workers)
        # retries: one task at a time, in a worker of their own (made on the first retry)
        self._iso_lock = threading.Lock()
        self._iso: ProcessPoolExecutor | None = None
        self._closed = False

    @staticmethod
    def _new(workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_exit_with_parent, initargs=(os.getpid(),))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        # A worker is spawned inside submit, in this thread: with SIGINT blocked here it
        # starts with SIGINT blocked (the mask survives fork and exec), so a Ctrl-C to the
        # process group cannot interrupt its start-up imports (a KeyboardInterrupt traceback
        # before _exit_with_parent ran). The main thread, which handles SIGINT, still gets it.
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            with self._lock:
                try:
                    return self._pool.submit(fn, *args, **kwargs)
                except BrokenProcessPool:
                    self._pool.shutdown(wait=False, cancel_futures=True)
                    self._pool = self._new(self._workers)
                    return self._pool.submit(fn, *args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)

    def submit_isolated(self, fn: Callable[..., Any], /, *args: Any) -> Any:
        """Run one task to its result in a one-worker pool that no other task shares, one
        such task at a time across every calling thread (:func:`evaluate_all`'s retries).
        A task that kills that worker takes nothing else with it; the pool is replaced."""
        with self._iso_lock:
            if self._closed:
                raise BrokenProcessPool("the pool was shut down")
            blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})   # as submit
            try:
                if self._iso is None:
                    self._iso = self._new(1)
                fut = self._iso.submit(fn, *args)
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            try:
                return fut.result()
            except BrokenProcessPool:
                self._iso.shutdown(wait=False, cancel_futures=True)
                self._iso = None
                raise

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)
        self._closed = True
        iso = self._iso
        if iso is not None:   # not under _iso_lock: a retry may hold it, waiting on its task
            iso.shutdown(wait=wait, cancel_futures=cancel_futures)


#: Seconds a dask cluster may have no worker before a campaign on it stops (exit 3): long
#: enough for a nanny to restart a crashed worker or a cluster manager to replace one, short
#: beside a CI job's limit. ``EDSR_NO_WORKER_GRACE_S`` overrides it (a number > 0): tests, and
#: clusters that start workers on demand from a batch queue, which can take longer.
NO_WORKER_GRACE_S = 60.0
#: How often, in seconds, :class:`DaskExecutor` asks the scheduler how many workers it has.
_POLL_S = 1.0


def no_worker_grace_s() -> float:
    """``EDSR_NO_WORKER_GRACE_S`` when it is a finite number > 0, else
    :data:`NO_WORKER_GRACE_S` (as ``EDSR_PROGRESS_S`` is read)."""
    return seconds_from_env("EDSR_NO_WORKER_GRACE_S", NO_WORKER_GRACE_S, zero=False)


class WorkerWatch:
    """When a cluster last had a worker, from ``count()`` (its worker count) at each
    :meth:`poll`; :meth:`check` raises :class:`ClusterLost` once it has had none for more
    than ``grace_s`` seconds. A count that drops to 0 and comes back within the grace stops
    nothing. A ``count`` that raises (a scheduler that cannot be asked) counts as no worker.

    Example
    -------
    >>> workers, now = [2], [0.0]
    >>> watch = WorkerWatch(lambda: workers[0], grace_s=60.0, clock=lambda: now[0],
    ...                     where="tcp://h:8786")
    >>> workers[0], now[0] = 0, 50.0   # none at 50 s (the last one seen at 0 s) ...
    >>> watch.poll()
    >>> workers[0], now[0] = 1, 59.0   # ... and one again before the grace is over
    >>> watch.poll(); watch.check()
    >>> workers[0], now[0] = 0, 130.0
    >>> watch.poll(); watch.check()  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    falsification.errors.ClusterLost: the dask cluster at tcp://h:8786 has had no worker for 71...
    """

    def __init__(self, count: Callable[[], int], *, grace_s: float, where: str,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._count, self.grace_s, self.where, self._clock = count, grace_s, where, clock
        self._lock = threading.Lock()
        self._seen = clock()   # the start counts as a worker seen: a cluster gets the grace
        self._unanswered = False

    def poll(self) -> None:
        try:
            alive = self._count() > 0
            unanswered = False
        except Exception:   # the scheduler cannot say (gone, or the client is closing)
            alive, unanswered = False, True
        with self._lock:
            self._unanswered = unanswered
            if alive:
                self._seen = self._clock()

    def check(self) -> None:
        with self._lock:
            seen, unanswered = self._seen, self._unanswered
        gone = self._clock() - seen
        if gone > self.grace_s:
            why = ", its scheduler does not answer" if unanswered else ""
            raise ClusterLost(
                f"the dask cluster at {self.where} has had no worker for {gone:.1f} s (more "
                f"than the {self.grace_s:g} s grace, EDSR_NO_WORKER_GRACE_S{why})",
                seconds=gone)


class DaskExecutor(Executor):
    """dask.distributed's ``ClientExecutor`` that knows whether its cluster has workers.

    A thread asks the scheduler for its worker count every :data:`_POLL_S` seconds (a
    scheduler that does not answer counts as no worker); :func:`evaluate_all` calls
    :meth:`check_cluster` while it waits, which raises :class:`ClusterLost` after
    ``grace_s`` seconds without a worker.
    """

    def __init__(self, client: Any, address: str, *, grace_s: float) -> None:
        self._client = client   # executor_slots reads the cluster's threads from it
        self._executor = client.get_executor(pure=False)
        self._watch = WorkerWatch(lambda: len(client.nthreads()), grace_s=grace_s,
                                  where=address)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, name="falsify-dask-watch",
                                        daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        while not self._stop.wait(_POLL_S):
            self._watch.poll()

    def check_cluster(self) -> None:
        self._watch.check()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        return self._executor.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._stop.set()
        # wait=False cancels the pending tasks; on a scheduler that is gone that may fail,
        # and must not replace the error the campaign is ending with (the client's closing
        # releases them anyway)
        with contextlib.suppress(Exception):
            self._executor.shutdown(wait=False)


def _check_address(address: str) -> None:
    """Refuse (exit 2, naming ``--executor``) an address ``distributed.Client`` cannot use:
    an unknown scheme, no port or one that is not a number (it raised ValueError, which was an
    internal error, exit 3, after a 20 s wait for the half-made client to close), and an
    ``inproc://`` address of another process (only the process that made it can reach it)."""
    from distributed.comm.addressing import get_address_host_port, parse_address
    from distributed.comm.registry import get_backend

    scheme, _, where = address.partition("://")
    try:
        if scheme == "inproc":   # inproc://HOST/PID/N
            if where.split("/")[1:2] != [str(os.getpid())]:
                raise ValueError("an inproc:// address is reachable only from the process "
                                 "whose cluster made it (LocalCluster(processes=False)); "
                                 "start the cluster with protocol='tcp'")
            return
        get_backend(parse_address(address)[0])
        get_address_host_port(address)
    except ValueError as exc:
        raise InvalidCampaign(f"--executor {address!r}: {exc}; give the scheduler's address, "
                              "such as tcp://host:8786", field="--executor") from None


@contextlib.contextmanager
def _dask_executor(address: str) -> Iterator[Executor]:
    try:
        from distributed import Client
    except ImportError:
        raise InvalidCampaign(f"--executor {address!r} needs dask.distributed, which is not "
                              "installed; pip install 'edsr-suite[dask]' or use --workers"
                              ) from None
    _check_address(address)
    try:
        client = Client(address, timeout="10s", set_as_default=False)
    except ValueError as exc:   # what _check_address did not foresee
        raise InvalidCampaign(f"--executor {address!r}: {exc}; give the scheduler's address, "
                              "such as tcp://host:8786", field="--executor") from None
    except (OSError, TimeoutError) as exc:
        raise InvalidCampaign(f"--executor {address!r}: cannot reach a dask scheduler ({exc}); "
                              "check the address (tcp://host:8786) and that it is running"
                              ) from None
    executor = DaskExecutor(client, address, grace_s=no_worker_grace_s())
    try:
        yield executor
    finally:
        executor.shutdown()
        client.close()


def check_workers(workers: int, *, dask_hint: bool = False) -> None:
    """Refuse ``--workers`` below 1 or above :func:`edsr.workers.worker_limit` (exit 2);
    ``dask_hint``: the command also takes ``--executor``, and the message says so."""
    if workers < 1:
        raise InvalidCampaign(f"--workers must be >= 1, got --workers={workers}",
                              field="--workers")
    why = too_many_workers(workers, "--workers")
    if why:
        raise InvalidCampaign(why + (", or --executor for a dask cluster" if dask_hint else ""),
                              field="--workers")


@contextlib.contextmanager
def open_executor(*, workers: int = 1, address: str | None = None) -> Iterator[Executor]:
    """The executor for ``--workers W`` / ``--executor URL`` (serial when ``W == 1``)."""
    if address:
        if "://" not in address:
            raise InvalidCampaign(f"--executor {address!r} must be a dask scheduler URL such as "
                                  "tcp://host:8786")
        with _dask_executor(address) as dask_ex:
            yield dask_ex
        return
    check_workers(workers, dask_hint=True)
    ex: Executor = SerialExecutor() if workers == 1 else ResilientProcessPool(workers)
    try:
        yield ex
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def executor_slots(executor: Executor, workers: int) -> int:
    """How many simulations ``executor`` runs at once: ``workers`` for the local executors, the
    connected worker threads for a dask cluster's (``--workers`` is refused beside
    ``--executor``, so it is 1 there, and a campaign drove 2 runs a window of 1 at a time on a
    cluster of any size). Results do not depend on it (docs/FALSIFICATION.md, executors)."""
    client = getattr(executor, "_client", None)   # DaskExecutor's (or a ClientExecutor's)
    if client is None:
        return workers
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:   # a cluster that cannot say: as before
        return workers


def concurrency(executor: Executor, workers: int) -> int:
    """How many runs a campaign should drive at once on ``executor``."""
    return 1 if isinstance(executor, SerialExecutor) else max(2, 2 * workers)
