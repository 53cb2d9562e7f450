"""Where a sweep's jobs run: Dask distributed (the `cluster` extra), or this process one by one.

- Local (the default): a `distributed.LocalCluster` on 127.0.0.1 with one worker process per core
  (never more workers than jobs), one thread per worker, each worker process holding its own Taichi
  runtime with cores // workers CPU threads. Worker processes are started by Dask's nanny with the
  spawn method, so no Taichi state is ever inherited through fork.
- Remote (`--cluster ADDRESS`): the same jobs sent to an existing scheduler, e.g. one started with
  `dask scheduler` and `dask worker tcp://HOST:8786` on machines that have fx installed.
- Inline (`--workers 0`, or the extra is not installed): the jobs run one after another here.

Either way, a process re-tunes the effect of its last job when the next differs from it only in
values (jobs.warm_effect), so jobs are handed out grouped by their layout parameters.

Jobs are submitted as futures; each result (or a worker's crash, as an exception on its future)
comes back on its own, in completion order, so one failure never stops the others.
"""

import contextlib
import dataclasses
import logging
import os

from fx.errors import ClusterError, ParameterError
from fx.sweep.jobs import Job, Result, finish_worker, release_warm_effect, render_job, run_on_worker

INSTALL = "pip install 'fx[cluster]'"
CONNECT_TIMEOUT_S = 10
# The worker's statistical profiler samples the stack of the thread that runs a job every 10 ms
# (holding the GIL); a render is Python driving many small kernels, and nobody reads those profiles.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


def available() -> bool:
    """Whether the distributed engine (the `cluster` extra) can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


@dataclasses.dataclass(frozen=True)
class Plan:
    """How to run (parameters): kind "local" (workers), "remote" (address) or "inline"; note: a
    line for the user when the plan is not what they would expect (the extra is missing)."""

    kind: str
    workers: int = 0
    address: str | None = None
    note: str | None = None

    def describe(self) -> str:
        if self.kind == "local":
            return f"a local Dask cluster of {self.workers} worker{'s' if self.workers != 1 else ''}"
        if self.kind == "remote":
            return f"the Dask cluster at {self.address}"
        return "this process, one after another"


def check(workers: int | None = None, address: str | None = None) -> None:
    """Refuse bad engine options before any work: a negative or non-integer --workers, an empty
    --cluster, or --cluster without the extra (ClusterError)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise ParameterError(f"--workers {workers!r} is not allowed; use 0 (this process) or a positive count")
    if address is not None:
        if not address.strip():
            raise ParameterError("--cluster '' is not allowed; give a scheduler address such as tcp://HOST:8786")
        if not available():
            raise ClusterError(f"--cluster needs the cluster extra (Dask distributed): {INSTALL}")


def plan(jobs: int, workers: int | None = None, address: str | None = None) -> Plan:
    """Choose where `jobs` jobs run. workers=None: one per core; 0: inline. Raises ClusterError when
    a cluster address is given but the extra is missing."""
    check(workers, address)
    if address is not None:
        return Plan("remote", address=address.strip())
    if workers == 0 or jobs == 0:
        return Plan("inline")
    if not available():
        jobs_text = "the job runs" if jobs == 1 else f"the {jobs} jobs run one after another"
        return Plan(
            "inline",
            note=f"the cluster extra is not installed, so {jobs_text} in this process; "
            f"{INSTALL} to run them in parallel",
        )
    return Plan("local", workers=min(workers or os.cpu_count() or 1, jobs))


@contextlib.contextmanager
def local_cluster(workers: int):
    """A LocalCluster of `workers` single-threaded worker processes on 127.0.0.1; yields its address."""
    import dask
    from distributed import LocalCluster

    # the scheduler serves its HTTP routes even without a dashboard, by default on port 8787: ':0'
    # puts them on a free port of 127.0.0.1, so a second sweep (or a user's own cluster) never collides
    with dask.config.set(WORKER_CONFIG):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _connect(address: str):
    from distributed import Client

    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, ValueError, TypeError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ClusterError(
            f"--cluster {address!r} cannot be reached ({reason}); give the address of a "
            f"running Dask scheduler, e.g. tcp://HOST:8786"
        ) from None


def _run_on(address: str, jobs: list[Job], on_result, finish: bool = False) -> None:
    """Run the jobs on the cluster at address; finish: end the workers' Taichi runtimes afterwards,
    writing their compiled kernels to the offline cache (for a local cluster about to close)."""
    from distributed import as_completed

    client = _connect(address)
    try:
        futures = {client.submit(run_on_worker, job, key=f"fx-sweep-{job.key}", retries=0): job for job in jobs}
        for future in as_completed(futures, loop=client.loop):
            job = futures[future]
            try:
                result = future.result()
            except Exception as error:  # the worker died (KilledWorker) or the job could not be run there
                result = Result(job.key, None, f"the worker failed: {type(error).__name__}: {error}", 0.0, "")
            on_result(result)
            future.release()
        if finish:
            client.run(finish_worker)
    finally:
        client.close()


def run(how: Plan, jobs: list[Job], on_result) -> None:
    """Run every job as planned, calling on_result(Result) as each one finishes."""
    if not jobs:
        return
    if how.kind == "inline":
        try:
            for job in jobs:
                on_result(render_job(job))
        finally:
            release_warm_effect()  # this process goes on: its pools back to their arenas
        return
    if how.kind == "remote":
        _run_on(how.address, jobs, on_result)
        return
    threads = max(1, (os.cpu_count() or 1) // how.workers)
    jobs = [dataclasses.replace(job, threads=threads) for job in jobs]
    with local_cluster(how.workers) as address:
        _run_on(address, jobs, on_result, finish=True)
