"""Run case jobs on dask.distributed: a LocalCluster of worker processes, or a running scheduler.

Processes, not threads: FMUs built with pythonfmu share one Python interpreter per process, so each worker
process gets one thread and runs one case at a time. Results come back to this process, which hands each
to `on_result` as soon as it arrives (the store writes it), so a kill loses only the cases in flight.
"""
from __future__ import annotations

import logging
import os
import uuid
from typing import Callable, Iterable

from .worker import CaseJob, execute

#: How long to wait for a scheduler to answer, and for a running cluster to have a worker.
CONNECT_TIMEOUT_S = 5.0
WORKER_WAIT_S = 60.0


class SchedulerUnreachable(OSError):
    """No Dask scheduler answers at the address given."""


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def connect(scheduler: str | None, workers: int | None):
    """(client, cluster or None): a new LocalCluster of `workers` processes, or a client of `scheduler`."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        import dask
        n = workers or default_workers()
        # Dask's statistical profiler samples the running case's stack every 10 ms (3-9 % CPU per case
        # measured); nobody reads it here.
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR)
        return Client(cluster), cluster
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnreachable(f"no Dask scheduler answers at {scheduler} (waited {CONNECT_TIMEOUT_S:g} s): "
                                   f"{exc}") from None
    except ValueError as exc:  # an address that is not one
        raise SchedulerUnreachable(f"--scheduler {scheduler!r}: {exc}") from None
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except (TimeoutError, OSError):
        client.close()
        raise SchedulerUnreachable(f"the Dask scheduler at {scheduler} has had no worker for {WORKER_WAIT_S:g} s; "
                                   "start some with: dask worker " + scheduler + " --nthreads 1") from None
    return client, None


def run_jobs(client, jobs: Iterable[CaseJob], on_result: Callable[[CaseJob, dict], None], *, progress=None) -> None:
    """Run `jobs` on the cluster of `client` (from `connect`), calling `on_result(job, {"row": ..., "series": ...})` as each finishes (any order).

    A job whose worker died (SIGKILL, out of memory) is retried on another worker by Dask; one that kills
    its workers repeatedly comes back as a failed row saying so. `progress(done_row, running)` is called
    after each result when given.
    """
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    jobs = list(jobs)
    pending = iter(jobs)
    by_future = {}
    try:
        threads = max(1, sum(client.nthreads().values()))
        window = 2 * threads  # enough to keep every worker busy, few enough to stop quickly
        tag = uuid.uuid4().hex[:8]

        def submit(job):
            fut = client.submit(execute, job, key=f"ambex-case-{job.case_id}-{tag}", pure=False, retries=0)
            by_future[fut] = job
            return fut

        queue = as_completed([submit(j) for _, j in zip(range(window), pending)])
        for fut in queue:
            job = by_future.pop(fut)
            try:
                result = fut.result()
            except KilledWorker as exc:
                result = {"row": {"case_id": job.case_id, "status": "failed",
                                  "error": f"the worker running this case died each time it was tried ({exc})"},
                          "series": None}
            except FutureCancelledError as exc:
                result = {"row": {"case_id": job.case_id, "status": "failed", "error": f"cancelled: {exc}"},
                          "series": None}
            except Exception as exc:  # noqa: BLE001 - e.g. the job could not be unpickled on the worker
                result = {"row": {"case_id": job.case_id, "status": "failed",
                                  "error": f"{type(exc).__name__}: {exc}"}, "series": None}
            fut.release()
            on_result(job, result)
            nxt = next(pending, None)
            if nxt is not None:
                queue.add(submit(nxt))
            if progress is not None:
                # Submitted and not finished, at most one per worker thread: the cases running now.
                running = min(len(by_future), threads)
                progress(result["row"], running)
    finally:
        for fut in list(by_future):
            fut.cancel()


def close(client, cluster) -> None:
    client.close()
    if cluster is not None:
        cluster.close()
