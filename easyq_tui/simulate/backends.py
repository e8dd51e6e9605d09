"""Running a plan: local worker processes (default), in this process, or a Dask cluster.

Work is handed out user by user, so a batch cut short has about the same users in every
condition; Ctrl-C (or SIGTERM, as the command maps it) keeps the finished runs. Results do not
depend on the backend or the worker count (the streams are keyed by the run, see `spec`).
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from easyq_tui.simulate.results import AnyRecord, Key, in_plan_order
from easyq_tui.simulate.run import run_one
from easyq_tui.simulate.spec import RunSpec

SINGLE_THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
"""Set in every local worker process (and to be set on Dask workers): one process per core."""

Finish = Callable[[AnyRecord], None]


def _init_worker() -> None:
    # Ctrl-C goes to the whole process group; only the parent decides what to keep.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_one_single_threaded(spec: RunSpec) -> AnyRecord:
    """`run_one` with numba's kernels on the calling thread only (a Dask task: one per core)."""
    import numba

    numba.set_num_threads(1)  # per thread, so it holds however the worker was started
    return run_one(spec)


def worker_threads() -> int:
    """The number of threads numba's parallel kernels use in this process."""
    import numba

    return int(numba.get_num_threads())


@dataclass
class Outcome:
    """What a batch of runs produced.

    Attributes:
        runs: finished run records, in plan order.
        interrupted: True when Ctrl-C stopped the batch early.
        failed: one-line errors of runs that raised.
    """

    runs: list[AnyRecord]
    interrupted: bool = False
    failed: list[str] = field(default_factory=list)


def execute(specs: Sequence[RunSpec], *, workers: int | None = None, scheduler: str | None = None,
            progress: Callable[[int, int], None] | None = None,
            checkpoint: Callable[[list[AnyRecord]], object] | None = None,
            checkpoint_seconds: float = 300.0) -> Outcome:
    """Run every spec on local processes (default) or a Dask cluster; Ctrl-C keeps finished runs.

    Work is handed out user by user (all conditions of user 0, then user 1, ...), so a batch cut
    short has about the same users in every condition.

    Args:
        specs: the runs.
        workers: local worker processes (default: the number of cores); 0 runs in this process.
        scheduler: a Dask scheduler address (tcp://host:port) or a `distributed.Client`-compatible
            object (e.g. a LocalCluster); overrides `workers`.
        progress: called with (finished, total) after each run.
        checkpoint: called with the finished runs (plan order) every `checkpoint_seconds`.
        checkpoint_seconds: the checkpoint interval.

    Returns:
        The outcome, with runs in the order of `specs`.
    """
    import time

    done: dict[Key, AnyRecord] = {}
    failed: list[str] = []
    total = len(specs)
    last = [time.monotonic()]
    order = sorted(specs, key=lambda s: (s.user, s.scene, s.method, s.query_type, s.variant))

    def finish(result: AnyRecord) -> None:
        done[result.key] = result
        if progress:
            progress(len(done) + len(failed), total)
        if checkpoint and time.monotonic() - last[0] > checkpoint_seconds:
            last[0] = time.monotonic()
            checkpoint(in_plan_order(specs, done))

    try:
        if scheduler is not None:
            _execute_dask(order, scheduler, finish, failed)
        elif workers == 0 or total <= 1:
            for s in order:
                finish(run_one(s))
        else:
            _execute_local(order, workers or os.cpu_count() or 1, finish, failed)
    except KeyboardInterrupt:
        return Outcome(in_plan_order(specs, done), interrupted=True, failed=failed)
    return Outcome(in_plan_order(specs, done), failed=failed)


@contextlib.contextmanager
def local_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A spawn-context process pool whose workers run one thread each and ignore Ctrl-C."""
    import multiprocessing as mp

    # One thread per worker process: numba's and OpenBLAS's own threads would oversubscribe
    # the cores the processes share (measured: each worker ran 2 OpenMP threads that spun at
    # every barrier). The variables must stay set until the last process has been spawned, and
    # ProcessPoolExecutor spawns them lazily, on submit.
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                 initializer=_init_worker)
        try:
            yield ex
        except BaseException:
            procs = list((getattr(ex, "_processes", None) or {}).values())
            ex.shutdown(wait=False, cancel_futures=True)
            for p in procs:  # the runs in flight are lost; the finished ones are kept
                p.terminate()
            raise
        ex.shutdown(wait=True)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _execute_local(specs: Sequence[RunSpec], workers: int, finish: Finish, failed: list[str]
                   ) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait

    with local_pool(workers) as ex:
        # bounded in-flight work keeps Ctrl-C responsive and memory flat
        pending: set[Future[AnyRecord]] = set()
        it = iter(specs)
        for s in it:
            pending.add(ex.submit(run_one, s))
            if len(pending) >= 4 * workers:
                break
        while pending:
            ready, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in ready:
                _collect(fut, finish, failed)
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(ex.submit(run_one, nxt))


def _collect(fut: Any, finish: Finish, failed: list[str]) -> None:
    try:
        result = fut.result()
    except Exception as exc:  # a failed run is reported, the others are kept
        failed.append(f"{type(exc).__name__}: {exc}")
        return
    finish(result)


def _execute_dask(specs: Sequence[RunSpec], scheduler: Any, finish: Finish, failed: list[str]
                  ) -> None:
    try:
        import distributed
    except ImportError as exc:  # optional extra
        from easyq_tui.errors import EasyqError

        raise EasyqError("--scheduler needs the 'distributed' package (pip install easyq[dask])") from exc
    dask: Any = distributed  # an untyped package
    client = dask.Client(scheduler)
    try:
        futures = client.map(run_one_single_threaded, list(specs), pure=False)
        try:
            for fut in dask.as_completed(futures):
                _collect(fut, finish, failed)
        except KeyboardInterrupt:
            client.cancel(futures)
            raise
    finally:
        client.close()
