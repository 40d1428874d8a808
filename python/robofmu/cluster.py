"""Studies on Dask: the worker plugin that carries the FMUs, batches of runs per task, a
local cluster with quiet housekeeping, and the runner that submits, retries and records
(``local_cluster``, ``batch_size``, ``run_dask``)."""

from __future__ import annotations

import hashlib
import itertools
import logging
import os
import socket
import sys
from contextlib import contextmanager
from pathlib import Path

from distributed import WorkerPlugin

from .runs import execute_run, failed_row
from .studyfile import Run, Study, StudyError

# --- On Dask workers ------------------------------------------------------------------

_WORKER_FMUS: dict[str, Path] = {}


class FmuPlugin(WorkerPlugin):
    """A Dask worker plugin carrying the study's FMU files: each worker (also one that
    joins later or replaces a killed one) writes them into its own local directory."""

    name = "robofmu-fmus"
    # Registered under a name derived from the files' digests: the same name carries the
    # same files, so the scheduler need not broadcast them again (Dask's `idempotent`).
    idempotent = True

    def __init__(self, files: dict[str, bytes]):
        self.files = files  # sha256 → bytes

    def setup(self, worker):
        folder = Path(worker.local_directory) / "robofmu-fmus"
        for digest, data in self.files.items():
            target = folder / digest
            if not (target / "done").exists():
                target.mkdir(parents=True, exist_ok=True)
                (target / "model.fmu").write_bytes(data)
                (target / "done").touch()
            _WORKER_FMUS[digest] = target / "model.fmu"

    def teardown(self, worker):  # noqa: ARG002
        pass


def _scheduler_has_plugin(client, name: str) -> bool:
    """Whether the scheduler already holds the worker plugin ``name`` (an earlier study, or
    an earlier part of this one, with the same FMUs): it has handed it to every worker and
    hands it to every worker that joins, so the FMUs need not travel again (~0.3 s for
    the 22 MB of a UR10 loop's three FMUs to two local workers, at every resume or step of a
    grown study). A lambda, sent by value: the scheduler needs no robofmu to run it."""
    try:
        return bool(client.run_on_scheduler(lambda dask_scheduler: name in dask_scheduler.worker_plugins))
    except Exception:  # noqa: BLE001 - an older or restricted scheduler: send the FMUs
        return False


def _workers_without_robofmu(client) -> dict[str, str]:
    """The workers that cannot import robofmu.study and fmpy, with the error of each. A
    worker without them cannot unpickle the study's tasks, and Dask then ends that worker
    (its stream handler fails), so a study would wait for workers forever; asked first.
    The probe is a closure, sent by value: its imports run on the worker."""

    def probe() -> str:
        import importlib

        try:
            for module in ("fmpy", "robofmu.study"):
                importlib.import_module(module)
        except Exception as e:  # noqa: BLE001 - whatever the worker's environment raises
            return f"{type(e).__name__}: {e}"
        return ""

    return {worker: error for worker, error in client.run(probe).items() if error}


class Batch:
    """The specs of one Dask task: an opaque object, so that Dask does not walk the nested
    start values of every spec looking for keys when the task is submitted."""

    def __init__(self, specs: list[dict]):
        self.specs = specs

    def __len__(self):
        return len(self.specs)


def execute_on_worker(batch: Batch) -> list[dict]:
    rows = []
    for spec in batch.specs:
        missing = [d for d in spec["fmus"].values() if d not in _WORKER_FMUS]
        if missing:
            raise RuntimeError(f"worker {socket.gethostname()}:{os.getpid()} has no FMU {missing[0][:12]}… (plugin not set up)")
        rows.append(execute_run(spec, {role: _WORKER_FMUS[d] for role, d in spec["fmus"].items()}))
    return rows



# Dask's housekeeping intervals for the local cluster of a study. The defaults (event-loop
# tick check every 20 ms, system monitor every 0.5 s, memory monitor every 0.1 s, the
# statistical profiler sampling every 10 ms) cost ~5 % of a core in the client's process
# (which runs the scheduler and the nannies of a LocalCluster) and ~4 % in each idle worker;
# on a machine with one worker per core that time is taken from the runs. With these: ~0.9 %
# and ~0.3 % (scripts/bench_dask_idle.py; scripts/bench_study.py measures the study). A study's
# tasks are seconds long: one-second ticks lose nothing a user sees.
QUIET_DASK = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.worker.profile.enabled": False,
}


# Dask's nannies start workers with MALLOC_TRIM_THRESHOLD_=65536 (glibc then hands freed
# memory back to the system at every large free, against the fragmentation of long-lived
# dataframe workers). A closed loop allocates and frees its arrays at every run: with it a
# 10 s UR10 loop took 10× the page faults and ~5 ms more system time (scripts/bench_batch.py --bare).
# glibc's own dynamic threshold for the runner's own workers; an exported
# MALLOC_TRIM_THRESHOLD_ still reaches them (they inherit the environment).
GLIBC_DEFAULT_MALLOC = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}


def local_cluster(workers: int):
    """A Dask LocalCluster of ``workers`` single-threaded worker processes with the quieter
    housekeeping of QUIET_DASK (the nannies hand the configuration to their workers) and
    glibc's own malloc trimming (GLIBC_DEFAULT_MALLOC)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({**QUIET_DASK, **GLIBC_DEFAULT_MALLOC}):
        # ":0": the dashboard on a free port (8787 may be taken), its link printed.
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")


# Runs per Dask task. Each task costs the client's process (scheduler, nannies, client)
# ~6–10 ms of CPU here, taken from the runs when every core runs a worker; a batch of runs
# shares it (measured with 10 s UR10 loops on 2 workers: 11 → 5 ms per run with 4 per task).
# A task of about BATCH_STEPS closed-loop steps (~1 s here) amortizes it; MAX_BATCH and
# MIN_TASKS_PER_THREAD keep the progress bar, the tail and a lost worker's redo short.
BATCH_STEPS = 40_000
MAX_BATCH = 8
MIN_TASKS_PER_THREAD = 4


def _spread_cap(runs: int, threads: int) -> int:
    """The largest batch that still leaves MIN_TASKS_PER_THREAD tasks per thread for ``runs``."""
    return max(1, -(-runs // (MIN_TASKS_PER_THREAD * max(1, threads))))


def batch_size(specs: list[dict], threads: int) -> int:
    """Runs per task: ~BATCH_STEPS steps, at most MAX_BATCH runs, and at least
    MIN_TASKS_PER_THREAD tasks for each of the cluster's ``threads``."""
    if not specs:
        return 1
    steps = max(1, max(round(s["stop_time"] / s["step"]) for s in specs))
    return min(MAX_BATCH, max(1, BATCH_STEPS // steps), _spread_cap(len(specs), threads))


def batch_sizes(runs: int, largest: int, threads: int) -> list[int]:
    """The sizes of the batches of ``runs`` runs in queue order: ``largest`` while the queue
    is long, then shrinking (a batch is at most 1/(MIN_TASKS_PER_THREAD × threads) of the
    runs still to hand out) down to single runs, so that the workers finish together instead
    of one waiting for another's last large batch."""
    sizes = []
    left = runs
    while left > 0:
        size = max(1, min(largest, _spread_cap(left, threads)))
        sizes.append(size)
        left -= size
    return sizes


def _run_dask(study: Study, todo: list[Run], record, scheduler, workers, client, show_progress=False, batch=None):
    from distributed import Client, as_completed
    from distributed.scheduler import KilledWorker

    own_cluster = own_client = None
    if client is None:
        if scheduler is None:
            n = workers or os.cpu_count() or 1
            own_cluster = local_cluster(n)
            client = own_client = Client(own_cluster)
            if show_progress:
                print(f"robofmu.study: {n} local workers, dashboard {client.dashboard_link}", file=sys.stderr)
        else:
            # Dask's connect timeout (distributed.comm.timeouts.connect, 30 s unless set, e.g.
            # DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s); a wrong or silent address is the
            # user's error, not a traceback: Dask raises ValueError for a malformed address
            # and OSError once nothing answered in time.
            try:
                client = own_client = Client(scheduler)
            except (OSError, ValueError) as e:
                raise StudyError(f"--scheduler {scheduler}: no Dask scheduler to connect to ({e}); the results so far are kept") from None
            if not client.nthreads():
                print(f"robofmu.study: the scheduler at {scheduler} has no workers yet; the runs start when one joins", file=sys.stderr)
    try:
        unable = _workers_without_robofmu(client)
        if unable:
            worker, error = next(iter(unable.items()))
            raise StudyError(
                f"{len(unable)} of the cluster's workers cannot run the study ({worker}: {error}); each worker needs "
                "robofmu and fmpy installed, as in this environment. The results so far are kept"
            )
        digests = sorted(set(study.digests.values()))
        plugin_name = f"robofmu-fmus-{hashlib.sha256(''.join(digests).encode()).hexdigest()[:12]}"
        if not _scheduler_has_plugin(client, plugin_name):
            files = {study.digests[m]: study.fmu_file(m).read_bytes() for m in study.digests}
            try:
                client.register_plugin(FmuPlugin(files), name=plugin_name)
            except Exception as e:  # noqa: BLE001 - raised on a worker, re-raised here as Dask got it
                raise StudyError(
                    f"the cluster's workers could not take the FMUs: {e} (each worker needs robofmu and fmpy installed, "
                    "as in this environment); the results so far are kept"
                ) from None
        specs = [run.spec(study) for run in todo]
        threads = max(1, sum(client.nthreads().values()))
        sizes = batch_sizes(len(specs), batch or batch_size(specs, threads), threads)
        starts = [0, *itertools.accumulate(sizes)][:-1]
        batches: dict[str, Batch] = {}

        def submit(group: list[dict], suffix: str = "", priority: int = 0):
            key = f"robofmu-runs-{group[0]['run']}-{len(group)}{suffix}"
            batches[key] = Batch(group)
            return client.submit(execute_on_worker, batches[key], key=key, pure=False, retries=0, priority=priority)

        completed = as_completed([submit(specs[i : i + n]) for i, n in zip(starts, sizes)], with_results=True, raise_errors=False)
        for future, result in completed:
            batch_of = batches.pop(future.key)
            if future.status == "finished":
                rows = result
            else:  # the task raised, or every worker that ran it died: rows, not a stop
                error = result[1] if isinstance(result, tuple) else result
                if isinstance(error, KilledWorker) and len(batch_of) > 1:
                    # One run may have killed its workers: each run of the batch alone
                    # (first, while the queue is long), so that only that one becomes a
                    # failed row.
                    for spec in batch_of.specs:
                        completed.add(submit([spec], "-alone", priority=1))
                    future.release()
                    continue
                if isinstance(error, KilledWorker):
                    message = f"KilledWorker: every worker that ran it died ({error})"
                else:
                    message = f"{type(error).__name__}: {error}"
                rows = [failed_row(spec, message) for spec in batch_of.specs]
            for row in rows:
                record(row)
            future.release()
    finally:
        with quiet_shutdown():
            if own_client is not None:
                own_client.close()
            if own_cluster is not None:
                own_cluster.close()


@contextmanager
def quiet_shutdown():
    """Dask's own loggers silenced while the study's client and local cluster close: the
    study is over, and a connection that closes while a heartbeat is in flight is logged by
    distributed and tornado as a CommClosedError with a traceback, which tells a user
    nothing (it was seen at the end of a local study)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)
