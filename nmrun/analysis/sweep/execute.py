"""Running a plan: batches in-process, on local worker processes or a dask cluster.

:func:`run_plan` samples, validates every sample's inputs, runs the batches not done
yet (:func:`execute`), writes each to ``<out>.partial`` as it completes
(:class:`nmrun.io.sweeps.SweepStore`), analyses and renames the file into place.
Ctrl-C leaves the finished batches in the partial file (:class:`Interrupted`).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from nmrun import limits
from nmrun.analysis.sweep.evaluate import BatchOutput, ModelEvaluator
from nmrun.analysis.sweep.plan import (
    METHODS,
    AnalysisError,
    MetricIndices,
    Plan,
    analyze,
    make_samples,
)
from nmrun.errors import InputError
from nmrun.io.sweeps import SweepStore, partial_path
from nmrun.limits import clip, short

ProgressFn = Callable[[int, int], None]


def batches_of(done: np.ndarray, batch_size: int) -> list[np.ndarray]:
    """Fixed batches ``[k*bs, (k+1)*bs)`` restricted to the samples not yet done."""
    out = []
    n = done.size
    for k0 in range(0, n, batch_size):
        idx = np.arange(k0, min(n, k0 + batch_size))
        idx = idx[~done[idx]]
        if idx.size:
            out.append(idx)
    return out


def available_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class WorkerLost(RuntimeError):
    """A worker died (killed, out of memory) or a dask cluster has no live worker: the
    finished batches are kept in the .partial file for ``--resume``."""


def _watch_parent(parent: int, period_s: float = 0.5) -> None:
    """End this worker process as soon as the process that started it is gone (kill -9 of
    the sweep would otherwise leave its workers running)."""
    import threading
    import time

    def watch() -> None:
        while True:
            time.sleep(period_s)
            if os.getppid() != parent:
                os._exit(70)

    threading.Thread(target=watch, name="nmrun-watch-parent", daemon=True).start()


def _init_worker(threads: int, parent: int | None = None, engine: bool = False) -> None:
    """Set up a spawned worker: Ctrl-C left to the parent, ended with its parent, numba's
    thread count; with ``engine`` (its batches run nmrun), numba and the kernels loaded
    with the collector paused, as the command line loads them (a 32-run sweep grid on
    two workers: ~0.6 s less)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    if parent is not None:
        _watch_parent(parent)
    if engine:
        from nmrun.engine import load_engine

        load_engine()
    with contextlib.suppress(Exception):
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


def runs_nmrun(evaluate: Callable[[np.ndarray], BatchOutput]) -> bool:
    """Whether the evaluator runs nmrun simulations: a :class:`ModelEvaluator` or another
    dataclass with a ``parallel`` field (the evaluators of nmrun runs)."""
    return isinstance(evaluate, ModelEvaluator) or (
        is_dataclass(evaluate) and "parallel" in {f.name for f in fields(evaluate)}
    )


def _with_parallel(evaluate: Callable[[np.ndarray], BatchOutput], parallel: bool) -> Any:
    """The evaluator with its ``parallel`` field set, if it runs nmrun (:func:`runs_nmrun`)."""
    if runs_nmrun(evaluate):
        return replace(evaluate, parallel=parallel)
    return evaluate


def execute(
    evaluate: Callable[[np.ndarray], BatchOutput],
    X: np.ndarray,
    batches: list[np.ndarray],
    workers: int = 1,
    scheduler: str | None = None,
) -> Iterator[tuple[np.ndarray, BatchOutput]]:
    """Yield ``(indices, output)`` per batch as they complete (any order)."""
    if not batches:
        return
    if scheduler:
        yield from _execute_dask(_with_parallel(evaluate, False), X, batches, scheduler)
        return
    workers = max(1, min(workers, len(batches)))
    if workers == 1:
        for idx in batches:
            yield idx, evaluate(X[idx])
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    threads = max(1, available_cores() // workers)
    ev = _with_parallel(evaluate, threads > 1)
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp.get_context("spawn"),  # numba's OpenMP layer is not fork-safe
        initializer=_init_worker,
        initargs=(threads, os.getpid(), runs_nmrun(evaluate)),
    )
    from concurrent.futures.process import BrokenProcessPool

    try:
        futs = {pool.submit(ev, X[idx]): idx for idx in batches}
        for fut in as_completed(futs):
            yield futs[fut], fut.result()
    except BaseException as exc:
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                proc.terminate()
        if isinstance(exc, BrokenProcessPool):
            raise WorkerLost(
                "a worker process died while running a batch (killed, or out of memory)"
            ) from None
        raise
    pool.shutdown(wait=True)


#: address schemes of dask.distributed's communication layer
DASK_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def _no_worker_timeout_s() -> float:
    try:
        return float(os.environ.get("NMRUN_DASK_NO_WORKER_TIMEOUT_S", ""))
    except ValueError:
        return limits.DASK_NO_WORKER_TIMEOUT_S


def _execute_dask(
    evaluate: Callable[[np.ndarray], BatchOutput],
    X: np.ndarray,
    batches: list[np.ndarray],
    scheduler: str,
) -> Iterator[tuple[np.ndarray, BatchOutput]]:
    import time

    scheme = scheduler.split("://", 1)[0].lower() if "://" in scheduler else ""
    if scheme not in DASK_SCHEMES:
        raise InputError(
            f"--scheduler {short(scheduler)}: unknown address scheme {scheme or '(none)'!r} "
            f"(dask.distributed knows {', '.join(DASK_SCHEMES)}; e.g. tcp://HOST:8786)"
        )
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - optional extra
        raise InputError("--scheduler needs dask.distributed (pip install 'nmrun[dask]')") from None
    try:
        client = Client(scheduler, timeout="15s", set_as_default=False)
    except Exception as exc:  # any failure to connect is the address's, not a bug
        why = clip(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 160)
        raise InputError(f"--scheduler {short(scheduler)}: cannot connect ({why})") from None
    wait_s = _no_worker_timeout_s()
    try:
        futures, idx_of = [], {}
        for idx in batches:
            fut = client.submit(evaluate, X[idx], pure=False)
            futures.append(fut)
            idx_of[fut.key] = idx
        pending = futures
        idle_since: float | None = None
        next_check = 0.0
        while pending:
            still = []
            for fut in pending:
                if fut.done():
                    yield idx_of[fut.key], fut.result()
                else:
                    still.append(fut)
            pending = still
            if not pending:
                break
            now = time.monotonic()
            if now >= next_check:  # a cluster without workers would be waited on forever
                next_check = now + 1.0
                if client.nthreads():
                    idle_since = None
                elif idle_since is None:
                    idle_since = now
                elif now - idle_since > wait_s:
                    raise WorkerLost(
                        f"the dask scheduler {short(scheduler)} has had no live worker for "
                        f"{wait_s:g} s (DASK_NO_WORKER_TIMEOUT_S; start workers with "
                        f"'dask worker {short(scheduler)}')"
                    )
            time.sleep(0.05)
    finally:
        client.close()


@dataclass
class SweepOutcome:
    plan: Plan
    out: Path
    X: np.ndarray
    Y: dict[str, np.ndarray]
    failed: np.ndarray
    messages: dict[int, str]
    indices: dict[str, MetricIndices]
    analysis_errors: dict[str, str]
    n_run: int  # samples computed by this invocation
    wall_s: float

    @property
    def failed_samples(self) -> list[int]:
        return [int(i) for i in np.flatnonzero(self.failed)]


class Interrupted(RuntimeError):
    """Ctrl-C (or SIGTERM / SIGHUP: ``signum``) during a sweep: the .partial file holds
    every finished batch."""

    def __init__(self, out: Path, done: int, total: int, signum: int | None = None):
        how = "interrupted"
        if signum is not None:
            import signal

            how = f"terminated by {signal.Signals(signum).name}"
        super().__init__(
            f"{how}: {done}/{total} samples done and kept in {partial_path(out)}; "
            "rerun with --resume to continue"
        )
        self.done, self.total, self.signum = done, total, signum


def run_plan(
    plan: Plan,
    evaluate: Callable[[np.ndarray], BatchOutput],
    out: Path,
    *,
    command: str = "",
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: ProgressFn | None = None,
    check: Callable[[np.ndarray], None] | None = None,
    samples: np.ndarray | None = None,
    before_finish: Callable[[SweepStore, np.ndarray, dict[str, np.ndarray]], None] | None = None,
) -> SweepOutcome:
    """Sample, run what is not done yet, analyse, and write ``out`` (see module doc).

    ``samples``: the sample matrix drawn by the caller (a virtual cohort) instead of
    :func:`make_samples`; it must be deterministic like the plan's, for ``--resume``.
    ``before_finish(store, X, Y)`` writes derived groups into the file before it is
    renamed into place.
    """
    import time

    t0 = time.perf_counter()
    X = make_samples(plan) if samples is None else np.ascontiguousarray(samples, dtype=np.float64)
    if check is not None:
        check(X)  # every sample's inputs validated before any simulation runs
    store = SweepStore.open(Path(out), plan, X, command, resume=resume, force=force)
    messages: dict[int, str] = {}
    n_run = 0
    try:
        done = store.done
        total = done.size
        n_done = int(done.sum())
        if progress is not None:
            progress(n_done, total)
        for idx, res in execute(evaluate, X, batches_of(done, plan.batch_size), workers, scheduler):
            store.write_batch(idx, res)
            for j, msg in res.messages.items():
                messages[int(idx[j])] = msg
            n_done += idx.size
            n_run += idx.size
            if progress is not None:
                progress(n_done, total)
        Y = store.outputs()
        failed = store.failed
        stored = store.failure_messages()
        for i in np.flatnonzero(failed):
            messages.setdefault(int(i), stored.get(int(i), "failed in an earlier (resumed) run"))
        indices: dict[str, MetricIndices] = {}
        errors: dict[str, str] = {}
        if plan.method in METHODS:
            for m in plan.metrics:
                try:
                    indices.update(analyze(replace(plan, metrics=(m,)), X, {m: Y[m]}))
                except AnalysisError as exc:
                    errors[m] = str(exc)
            store.write_indices(indices)
        if before_finish is not None:
            before_finish(store, X, Y)
    except KeyboardInterrupt as exc:
        n = int(store.done.sum())
        store.close()
        raise Interrupted(Path(out), n, X.shape[0], getattr(exc, "signum", None)) from None
    except WorkerLost as exc:
        n = int(store.done.sum())
        store.close()
        raise WorkerLost(
            f"{exc}: {n}/{X.shape[0]} samples done and kept in {partial_path(Path(out))}; "
            "rerun with --resume to continue"
        ) from None
    except BaseException:
        nothing_done = not store.done.any()
        store.close()
        if store.created and nothing_done:  # e.g. no connection to the scheduler
            with contextlib.suppress(FileNotFoundError):
                partial_path(Path(out)).unlink()
        raise
    path = store.finish()
    return SweepOutcome(
        plan, path, X, Y, failed, messages, indices, errors, n_run, time.perf_counter() - t0
    )
