"""Where grid jobs run: a local pool of worker processes, or a Dask cluster.

Both take a job function by its import path ("module:function") and a list
of picklable jobs (with a `deadline_s`, as an attribute or a key, or none),
and yield (job index, result) as jobs finish. A job that cannot finish (it
raised, its worker died, or it ran past its deadline) yields `JobFailed`
instead, so the grid records it and goes on.

`prepare(calls, jobs)` starts the workers before the first job and runs
`calls` (("module:function", kwargs) pairs, e.g. imports and model loads)
once in each, so a job's clock never pays a worker's start-up.

Processes and signals (local pool): workers ignore SIGINT and SIGTERM (Ctrl-C
and `timeout` signal the whole process group; the driver stops them, so a run
in flight is dropped, not stored as failed) and exit at once, even mid-job,
when their pipe to the driver closes: when the driver closes the pool, and
when it dies (on Linux the kernel also kills them when it does).
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import math
import multiprocessing as mp
import os
import signal
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from olistvrp.core.machine import WORKER_THREAD_ENV, machine_facts, usable_cores, worker_env

# Kept for callers of the old names (the values live with the other machine facts).
THREAD_ENV = WORKER_THREAD_ENV
__all__ = ["DaskBackend", "JobFailed", "LocalBackend", "WarmCall", "make_backend", "usable_cores"]

WarmCall = tuple[str, Mapping[str, Any]]  # ("module:function", keyword arguments)
_MASKS = hasattr(signal, "pthread_sigmask")  # POSIX


@dataclass(frozen=True)
class JobFailed:
    """The result of a job that gave none, and why."""

    reason: str


def _deadline(job: Any) -> float:
    value = job.get("deadline_s") if isinstance(job, Mapping) else getattr(job, "deadline_s", None)
    return float("inf") if value is None else float(value)


def resolve(path: str) -> Callable[..., Any]:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def _failure(error: BaseException) -> JobFailed:
    last = traceback.format_exception_only(type(error), error)[-1].strip()
    return JobFailed(f"job raised {last}")


def run_calls(calls: Sequence[WarmCall]) -> list[str]:
    """Run the warm-up `calls` here, in order; returns what failed (each job reports its own failure)."""
    failed = []
    for path, kwargs in calls:
        try:
            resolve(path)(**dict(kwargs))
        except Exception as error:
            failed.append(f"{path}: {type(error).__name__}: {error}")
    return failed


def run_batch(path: str, jobs: Sequence[Any]) -> tuple[list[Any], float]:
    """Run `jobs` one after the other with the job function at `path` (one Dask task per batch);
    returns their results and the seconds they took together (what sizes the next batches)."""
    fn = resolve(path)
    started = time.perf_counter()
    results = []
    for job in jobs:
        try:
            results.append(fn(job))
        except Exception as error:
            results.append(_failure(error))
    return results, time.perf_counter() - started


# -- the local pool ------------------------------------------------------------------


@dataclass(frozen=True)
class _Warm:
    """A message to a running worker: run these calls before the next job."""

    calls: tuple[WarmCall, ...]


def _die_with_parent(parent: int) -> None:
    """Ask the kernel (Linux) to SIGKILL this process when the driver dies: a job stuck in C code that holds
    the GIL cannot notice the closed pipe. Elsewhere the pipe alone ends the worker."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError, TypeError):
        return
    if os.getppid() != parent:  # the driver died before the request was made
        os._exit(0)


def _worker_main(conn: Connection, calls: tuple[WarmCall, ...], parent: int) -> None:
    """Loop of one worker process: receive (index, function path, job), send (index, result).

    A reader thread drains the pipe into a local queue, so the driver's send of
    the next job never blocks on a busy worker (the job waits here instead).
    When the pipe closes (the driver closed the pool, or died) the reader ends
    the process at once if a job is running or waiting (nobody would read its
    result); an idle worker exits normally.
    """
    import queue

    # Ctrl-C and `timeout` signal the whole process group: the driver handles both and closes the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if _MASKS:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked by the driver around the start
    _die_with_parent(parent)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    state = threading.Lock()
    busy = [False]  # a job is running (under `state`)
    closed = [False]  # the pipe is closed (under `state`)

    def reader() -> None:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                with state:
                    closed[0] = True
                    if busy[0] or not inbox.empty():
                        os._exit(0)  # no traceback, and no waiting for the job
                inbox.put(None)
                return
            inbox.put(message)
            if message is None:
                return

    inbox.put(_Warm(calls))  # first, as a job: a pipe closed meanwhile ends the warm-up at once
    threading.Thread(target=reader, daemon=True).start()
    # Thread counts come from WORKER_THREAD_ENV (torch reads OMP_NUM_THREADS too).
    while True:
        message = inbox.get()
        if message is None:
            return
        with state:
            if closed[0]:
                os._exit(0)
            busy[0] = True
        if isinstance(message, _Warm):
            run_calls(message.calls)
        else:
            _answer(conn, *message)
        with state:
            busy[0] = False


def _answer(conn: Connection, index: int, path: str, job: Any) -> None:
    try:
        result = resolve(path)(job)
    except Exception as error:
        result = _failure(error)
    _send_result(conn, index, result)


def _send_result(conn: Connection, index: int, result: Any) -> None:
    try:
        conn.send((index, result))
    except OSError:  # a broken or closed pipe: the driver is gone
        os._exit(0)
    except Exception as error:  # a result that cannot be pickled: the job fails, the worker lives
        _send_result(conn, index, JobFailed(f"job result cannot be sent: {type(error).__name__}: {error}"))


@dataclass
class _Worker:
    process: Any
    conn: Connection
    jobs: deque = field(default_factory=deque)  # sent, not answered; the head is running
    deadline: float = float("inf")  # of the head job


@dataclass
class LocalBackend:
    """`workers` persistent worker processes (spawned, so no state leaks from the parent).

    Each job runs alone in one worker; a worker that dies or overruns its
    job's `deadline_s` is replaced, and only that job is marked failed (jobs
    queued behind it go back to the pending list). Each worker holds up to
    `depth` jobs, so it starts the next one without waiting for the driver.
    `warm` modules are imported by every worker as it starts; `prepare` adds
    warm-up calls. `stop_timeout_s`: how long `close` waits for a worker to
    exit once its pipe is closed before killing it.
    """

    workers: int = 1
    warm: tuple[str, ...] = ("olistvrp.evaluation.grid",)
    depth: int = 2
    name: str = "local"
    stop_timeout_s: float = 2.0
    _pool: list[_Worker] = field(default_factory=list, repr=False)
    _calls: tuple[WarmCall, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f"--workers must be at least 1, got {self.workers}")
        if self.depth < 1:
            raise ValueError(f"depth must be at least 1, got {self.depth}")
        self._calls = tuple(("importlib:import_module", {"name": m}) for m in self.warm)

    def machine_facts(self) -> dict[str, Any]:
        """The machine and the thread settings the workers run with."""
        return machine_facts(worker_env())

    def prepare(self, calls: Sequence[WarmCall] = (), jobs: int | None = None) -> None:
        """Start the workers now (no more than `jobs`) and have each run `calls` before its first job.

        The driver does not wait: the workers start and warm up while it goes on."""
        calls = tuple(calls)
        for worker in self._pool:
            self._send(worker, _Warm(calls))
        self._calls += calls
        self._grow(self.workers if jobs is None else jobs)

    def _grow(self, jobs: int) -> None:
        while len(self._pool) < min(self.workers, max(1, jobs)):
            self._pool.append(self._start())

    def _start(self) -> _Worker:
        ctx = mp.get_context("spawn")
        parent, child = ctx.Pipe()
        saved = {k: os.environ.get(k) for k in WORKER_THREAD_ENV}
        os.environ.update(WORKER_THREAD_ENV)
        # SIGINT blocked while the child starts: it inherits the mask, so a Ctrl-C during its
        # start-up (before it ignores SIGINT) prints no traceback; the driver gets it once unblocked.
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if _MASKS else None
        try:
            process = ctx.Process(target=_worker_main, args=(child, self._calls, os.getpid()), daemon=True)
            process.start()
        finally:
            if blocked is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        child.close()
        return _Worker(process, parent)

    @staticmethod
    def _send(worker: _Worker, message: Any) -> None:
        # A dead worker's sentinel fires on the next wait and its head job is marked failed.
        with contextlib.suppress(BrokenPipeError, OSError):
            worker.conn.send(message)

    def _stop(self, worker: _Worker, kill: bool = False) -> None:
        """End one worker: closing its pipe ends it at once (even mid-job); killed if it has not exited."""
        if kill:
            worker.process.kill()
        worker.conn.close()
        worker.process.join(timeout=self.stop_timeout_s)
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()

    def imap_unordered(self, path: str, jobs: list[Any]) -> Iterator[tuple[int, Any]]:
        pending = deque(range(len(jobs)))
        self._grow(len(jobs))
        outstanding = len(jobs)
        deaths_in_a_row = 0
        while outstanding:
            if deaths_in_a_row > 2 * self.workers + 2:
                raise RuntimeError(
                    f"worker processes keep dying ({deaths_in_a_row} in a row without finishing a job); "
                    "a script that starts the grid needs `if __name__ == '__main__':` (spawned workers import it)"
                )
            self._dispatch(path, jobs, pending)
            busy = [w for w in self._pool if w.jobs]
            timeout = max(0.0, min(w.deadline for w in busy) - time.monotonic())
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=min(timeout, 3600))
            finished: list[tuple[int, Any]] = []
            for i, worker in enumerate(self._pool):
                if not worker.jobs:
                    continue
                failure = None
                if worker.conn in ready or worker.process.sentinel in ready:
                    try:
                        while worker.jobs and worker.conn.poll():
                            got, result = worker.conn.recv()
                            head = worker.jobs.popleft()
                            assert got == head, (got, head)
                            finished.append((head, result))
                            outstanding -= 1
                            deaths_in_a_row = 0
                            if worker.jobs:
                                worker.deadline = time.monotonic() + _deadline(jobs[worker.jobs[0]])
                    except (EOFError, OSError):
                        pass
                    if worker.jobs and not worker.process.is_alive():
                        deaths_in_a_row += 1
                        worker.process.join(timeout=5)
                        failure = f"worker process died (exit code {worker.process.exitcode})"
                elif time.monotonic() > worker.deadline:
                    failure = f"job ran past its deadline of {_deadline(jobs[worker.jobs[0]]):g} s and was killed"
                if failure is not None:
                    head = worker.jobs.popleft()
                    finished.append((head, JobFailed(failure)))
                    outstanding -= 1
                    pending.extendleft(reversed(worker.jobs))  # queued behind it: run them elsewhere
                    self._stop(worker, kill=True)
                    self._pool[i] = self._start()
            # Hand out the next jobs before the caller stores these results:
            # workers should not wait on the driver's disk writes.
            self._dispatch(path, jobs, pending)
            yield from finished

    def _dispatch(self, path: str, jobs: list[Any], pending: deque) -> None:
        # Idle workers first; queue behind running jobs only while there is
        # enough left for everyone, so the last jobs go to whoever is free.
        for depth in range(1, self.depth + 1):
            for worker in self._pool:
                if len(worker.jobs) >= depth or not pending:
                    continue
                if depth > 1 and len(pending) < len(self._pool):
                    return
                index = pending.popleft()
                if not worker.jobs:
                    worker.deadline = time.monotonic() + _deadline(jobs[index])
                worker.jobs.append(index)
                self._send(worker, (index, path, jobs[index]))

    def close(self) -> None:
        # Every pipe first, then the waits: the workers exit together, not one after the other.
        for worker in self._pool:
            worker.conn.close()
        for worker in self._pool:
            self._stop(worker)
        self._pool.clear()

    def __enter__(self) -> LocalBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- Dask ----------------------------------------------------------------------------


MIN_TASK_S = 0.25  # a Dask task's scheduling round trip is some milliseconds: tasks of jobs this long or longer


def batch_size(remaining: int, slots: int, job_s: float | None = None, share: int = 2) -> int:
    """Jobs in the next Dask task: a `share`-th of each slot's part of what is left (guided
    self-scheduling: early tasks long, the last ones single jobs, so the slots finish together),
    and, once the mean job time `job_s` is known, enough jobs for `MIN_TASK_S` of work (short
    jobs, e.g. nearest-neighbour starts, would otherwise pay a round trip each)."""
    size = math.ceil(remaining / (share * max(1, slots)))
    if job_s is not None and job_s > 0:
        size = max(size, math.ceil(MIN_TASK_S / job_s))
    return max(1, min(size, remaining))


@dataclass
class DaskBackend:
    """An existing dask.distributed cluster at `scheduler` (e.g. tcp://127.0.0.1:8786).

    Jobs go in batches, one task each (`batch_size`: shrinking as the grid
    ends, and at least `MIN_TASK_S` of work once job times are known), with
    two tasks per worker thread in flight, so a worker starts its next task
    without waiting for the scheduler. `prepare` runs the warm-up calls in
    every worker of the cluster. Give workers one thread each (`--nthreads 1`)
    for fair timing. Deadlines are not enforced here: Dask cannot kill one
    task; a task that fails (its worker died) fails each job of its batch.
    """

    scheduler: str
    connect_timeout_s: float = 20.0
    name: str = "dask"
    in_flight_per_slot: int = 2
    _client: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        try:
            from distributed import Client
        except ImportError as error:
            raise ValueError(f"--backend dask needs the 'dask' extra (pip install olistvrp[dask]): {error}") from None
        try:
            self._client = Client(self.scheduler, timeout=f"{self.connect_timeout_s}s")
        except (OSError, TimeoutError) as error:
            raise ValueError(f"cannot reach the Dask scheduler at {self.scheduler}: {error}") from None

    @property
    def workers(self) -> int:
        info = self._client.scheduler_info()
        return sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values())

    def machine_facts(self) -> dict[str, Any]:
        """The machine of one of the cluster's workers, and the thread settings it runs with."""
        facts = self._client.run(machine_facts)
        return next(iter(facts.values())) if facts else machine_facts()

    def prepare(self, calls: Sequence[WarmCall] = (), jobs: int | None = None) -> None:
        """Run `calls` once in every worker of the cluster now (workers that join later do not). The driver
        waits for them: Dask runs a plain function on every worker only that way."""
        if calls:
            self._client.run(run_calls, list(calls))

    def imap_unordered(self, path: str, jobs: list[Any]) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        remaining = deque(range(len(jobs)))
        slots = max(1, self.workers)
        batches: dict[Any, list[int]] = {}
        done = as_completed()
        timed = [0, 0.0]  # jobs finished, their seconds

        def submit() -> None:
            job_s = timed[1] / timed[0] if timed[0] else None
            indices = [remaining.popleft() for _ in range(batch_size(len(remaining), slots, job_s))]
            future = self._client.submit(run_batch, path, [jobs[i] for i in indices], pure=False)
            batches[future] = indices
            done.add(future)

        for _ in range(self.in_flight_per_slot * slots):
            if remaining:
                submit()
        for future in done:
            indices = batches.pop(future)
            try:
                results, seconds = future.result()
                timed[0] += len(indices)
                timed[1] += seconds
            except Exception as error:
                results = [_failure(error)] * len(indices)
            future.release()
            if remaining:
                submit()
            yield from zip(indices, results, strict=True)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> DaskBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_backend(kind: str, workers: int, scheduler: str | None) -> LocalBackend | DaskBackend:
    if kind == "local":
        return LocalBackend(workers=workers)
    if kind == "dask":
        if not scheduler:
            raise ValueError("--backend dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
        return DaskBackend(scheduler)
    raise ValueError(f"unknown backend {kind!r}; choose local or dask")
