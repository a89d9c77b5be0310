"""Where grid jobs run: a local pool of worker processes, or a Dask cluster.

Both take a job function by its import path ("module:function") and a list
of picklable jobs (with a `deadline_s`, as an attribute or a key, or none),
and yield (job index, result) as jobs finish. A job that cannot finish (it
raised, its worker died, or it ran past its deadline) yields `JobFailed`
instead, so the grid records it and goes on.
"""

from __future__ import annotations

import importlib
import multiprocessing as mp
import os
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

# One solver process per core: keep numeric libraries single-threaded in workers.
THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")}


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class JobFailed:
    """The result of a job that gave none, and why."""

    reason: str


def _deadline(job: Any) -> float:
    value = job.get("deadline_s") if isinstance(job, Mapping) else getattr(job, "deadline_s", None)
    return float("inf") if value is None else float(value)


def resolve(path: str) -> Callable[[dict], dict]:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def _failure(error: BaseException) -> JobFailed:
    last = traceback.format_exception_only(type(error), error)[-1].strip()
    return JobFailed(f"job raised {last}")


def _worker_main(conn: Connection, warm: tuple[str, ...]) -> None:
    """Loop of one worker process: receive (index, function path, job), send (index, result).

    A reader thread drains the pipe into a local queue, so the driver's send of
    the next job never blocks on a busy worker (the job waits here instead).
    """
    import queue
    import threading

    inbox: queue.SimpleQueue = queue.SimpleQueue()

    def reader() -> None:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                message = None
            inbox.put(message)
            if message is None:
                return

    threading.Thread(target=reader, daemon=True).start()
    # Thread counts come from THREAD_ENV (torch reads OMP_NUM_THREADS too);
    # importing torch here would cost every worker seconds it may not need.
    for module in warm:
        try:
            importlib.import_module(module)
        except Exception:
            pass  # the job itself reports an import failure where it matters
    while True:
        try:
            message = inbox.get()
        except KeyboardInterrupt:
            return
        if message is None:
            return
        index, path, job = message
        try:
            result = resolve(path)(job)
        except Exception as error:
            result = _failure(error)
        conn.send((index, result))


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
    """

    workers: int = 1
    warm: tuple[str, ...] = ("olistvrp.evaluation.grid",)
    depth: int = 2
    name: str = "local"
    _pool: list[_Worker] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f"--workers must be at least 1, got {self.workers}")
        if self.depth < 1:
            raise ValueError(f"depth must be at least 1, got {self.depth}")

    def _start(self) -> _Worker:
        ctx = mp.get_context("spawn")
        parent, child = ctx.Pipe()
        saved = {k: os.environ.get(k) for k in THREAD_ENV}
        os.environ.update(THREAD_ENV)
        try:
            process = ctx.Process(target=_worker_main, args=(child, self.warm), daemon=True)
            process.start()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        child.close()
        return _Worker(process, parent)

    def _stop(self, worker: _Worker, kill: bool = False) -> None:
        if kill:
            worker.process.kill()
        else:
            try:
                worker.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        worker.process.join(timeout=10)
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()
        worker.conn.close()

    def imap_unordered(self, path: str, jobs: list[Any]) -> Iterator[tuple[int, Any]]:
        pending = deque(range(len(jobs)))
        while len(self._pool) < min(self.workers, len(jobs)):
            self._pool.append(self._start())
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
            finished: list[tuple[int, dict]] = []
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
                try:
                    worker.conn.send((index, path, jobs[index]))
                except (BrokenPipeError, OSError):
                    pass  # its sentinel fires on the next wait and the head job is marked failed

    def close(self) -> None:
        for worker in self._pool:
            self._stop(worker)
        self._pool.clear()

    def __enter__(self) -> LocalBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class DaskBackend:
    """An existing dask.distributed cluster at `scheduler` (e.g. tcp://127.0.0.1:8786).

    Each job is one task; give workers one thread each (`--nthreads 1`) for
    fair timing. Deadlines are not enforced here: Dask cannot kill one task.
    """

    scheduler: str
    connect_timeout_s: float = 20.0
    name: str = "dask"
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

    def imap_unordered(self, path: str, jobs: list[Any]) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        fn = resolve(path)
        futures = {self._client.submit(fn, job, pure=False): index for index, job in enumerate(jobs)}
        for future in as_completed(futures):
            index = futures[future]
            try:
                result = future.result()
            except Exception as error:
                result = _failure(error)
            yield index, result
            future.release()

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
