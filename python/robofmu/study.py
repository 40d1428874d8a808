"""Batch studies of robofmu closed loops: Monte Carlo over plant seeds and sweeps of start
values, serial in-process or on a Dask cluster, resumable, one Parquet row per run.

    python -m robofmu.study run STUDY.toml --out DIR [--scheduler ADDRESS] [--workers N]
    python -m robofmu.study report DIR
    python -m robofmu.study check STUDY.toml          # validate and count the runs only

A study file (TOML)::

    robot = "rr"            # <robot>_trajectory, <robot>_<law>, <robot>_plant from `fmus`
    law = "fbl"             # or a list of laws, e.g. ["fbl", "rfbl"]: one run set per law
    fmus = "fmus"           # folder of the .fmu files (relative to the study file)
    stop_time = 2.0
    step = 0.001
    schedule = "spec"       # optional: "spec" (default) or "libcosim"
    max_error = 10.0        # optional: a run with max |q_ref - q| above this is "failed"
    [plant]                 # start values for every run; keys are variable names
    uncertainty = 0.2
    [controller]
    kd = 15.0               # kd[1] … kd[n] = 15
    [controller.rfbl]       # with a list of laws: start values of that law only
    epsilon = 1e-3
    [trajectory]
    [sweep]                 # one run per combination: "plant." / "controller." /
    "controller.kp" = [60.0, 120.0, 240.0]   # "trajectory." + name, or "law"
    [monte_carlo]           # `samples` runs per sweep point, plant seed = seed0, seed0 + 1, ...
    samples = 5
    seed0 = 100

An SSP study names a package instead of robot/law/fmus (see robofmu.ssp)::

    ssp = "fmus/ssp/rr_fbl.ssp"     # relative to the study file; or a list ("ssp" column)
    parameter_set = "perturbed"     # optional; default: the SSD's own bindings
    [plant]                         # tables by the SSD's component names, over the set

The package's components are coupled by ``robofmu.master.System`` ("spec" schedule only),
its SSD's connections checked to be the by-name ones; the set's values are the start
values the study's tables override.

A key that is the base name of a vector parameter (``kd`` for ``kd[1]`` … ``kd[n]``)
sets every element to the value. Everything is checked against the FMUs'
modelDescriptions before anything runs: a key that names no parameter, a value of the wrong type, an empty sweep or an unknown key is a
``StudyError`` naming the culprit.

Results: ``DIR/results.parquet``, rewritten atomically (temporary file + rename) with the
new rows every ``FLUSH_SECONDS`` (or 20 × the last rewrite's time, whichever is longer) and
at the end, so it is always a valid file; a run is
one row, its ``run`` column a hash of everything that defines the run (robot, law, times,
schedule, every start value). A run that fails (FMI error, discarded step, divergence,
a worker that died under it ``allowed-failures`` times) is a row with status "failed" and
its message. Started again with the same ``--out``, a study runs only the runs whose id is
not in the file yet. ``DIR`` also holds ``study.json`` (the resolved study) and
``fmus/`` (copies of the FMUs used, what ``report`` reruns the worst run with); a study
may grow into its DIR (more samples, more sweep values), and a DIR made of another study
(``FOLDER_IDENTITY``: other FMUs, start values, swept keys, …) is refused. One ``run`` at a
time in a DIR (``folder_lock``).

``robot`` may also name an arm of ``robofmu build --arm FILE --name NAME``, with ``fmus``
its folder: its joint count is its plant FMU's.

On Dask, the FMUs travel to the workers through a worker plugin (no shared file
system); every worker needs this package and fmpy installed (asked before the first
task: ``_workers_without_robofmu``). A run on a worker executes
``execute_run`` exactly as the serial path does, so rows are bit-identical whatever the
number of workers. A Dask task carries a batch of runs (``--batch``, the largest; default
``batch_size``: about 40 000 closed-loop steps, at most 8 runs, at least 4 tasks per
worker thread; the last batches shrink to single runs, ``batch_sizes``), its rows recorded
when it ends; a batch whose workers died is run again one run per task, so that a run that
crashes its worker fails alone.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

# The parts of the study runner, by what they do; this module is their front (the command
# line, ``run_study``) and keeps every name importable from here.
from .cluster import (  # noqa: F401
    BATCH_STEPS,
    GLIBC_DEFAULT_MALLOC,
    MAX_BATCH,
    MIN_TASKS_PER_THREAD,
    QUIET_DASK,
    Batch,
    FmuPlugin,
    _run_dask,
    batch_size,
    batch_sizes,
    execute_on_worker,
    local_cluster,
    quiet_shutdown,
)
from .results import (  # noqa: F401
    FLUSH_COST_FACTOR,
    FLUSH_SECONDS,
    FOLDER_IDENTITY,
    LOCK,
    RESULTS,
    ResultsFile,
    folder_lock,
    prepare_out,
    progress,
    read_results,
)
from .runs import execute_run, failed_row, result_columns, run_serial, run_system  # noqa: F401
from .studyfile import (  # noqa: F401
    SCHEDULES,
    SECTIONS,
    SSP_KEYS,
    TOP_KEYS,
    Run,
    Study,
    StudyError,
    coerce,
    load_study,
    run_identifier,
    start_values,
    study_from_dict,
)


def run_study(
    study: Study,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    show_progress: bool = True,
    client=None,
    batch: int | None = None,
) -> dict:
    """Run every missing run of ``study`` into ``out``; returns a tally. ``workers = 0``
    runs them serially in this process (no Dask). On Dask, ``batch`` runs make one task
    (default: ``batch_size``); rows are recorded run by run either way."""
    if batch is not None and batch < 1:
        raise StudyError("--batch must be ≥ 1")
    out = Path(out)
    with folder_lock(out):
        return _run_study_locked(study, out, scheduler, workers, show_progress, client, batch)


def _run_study_locked(study: Study, out: Path, scheduler, workers, show_progress, client, batch) -> dict:
    prepare_out(study, out)
    runs = study.runs()
    results = ResultsFile(out, result_columns(study.joints, study.swept_keys))
    todo = [r for r in runs if r.run not in results.done]
    tally = {"runs": len(runs), "already": len(runs) - len(todo), "ok": 0, "failed": 0}
    bar = progress(len(runs), tally["already"], show_progress)

    def record(row):
        if results.add(row):
            tally["ok" if row["status"] == "ok" else "failed"] += 1
            bar.update(1)
            bar.set_postfix(failed=tally["failed"], refresh=False)

    try:
        if not todo:
            pass
        elif workers == 0 and scheduler is None and client is None:
            for run in todo:
                spec = run.spec(study)
                paths = {role: study.fmu_file(model) for role, model in study.models(run.law).items()}
                record(execute_run(spec, paths))
        else:
            _run_dask(study, todo, record, scheduler, workers, client, show_progress, batch)
    finally:
        results.flush()
        bar.close()
    return tally


# --- Command line ---------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="robofmu-study", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run_p = sub.add_parser("run", help="run the missing runs of a study into DIR")
    run_p.add_argument("study", type=Path)
    run_p.add_argument("--out", type=Path, required=True, help="output folder (resumed if it exists)")
    run_p.add_argument("--scheduler", help="address of a running `dask scheduler` (default: a local cluster)")
    run_p.add_argument("--workers", type=int, help="local worker processes (default: CPU count; 0: serial in this process)")
    run_p.add_argument("--fmus", type=Path, help="FMU folder (overrides the study's `fmus`)")
    run_p.add_argument("--batch", type=int, help="most runs per Dask task (default: about 40 000 steps' worth, at most 8, ≥ 4 tasks per worker thread); the last tasks shrink to single runs")
    run_p.add_argument("--no-progress", action="store_true")
    check_p = sub.add_parser("check", help="validate a study file and list its runs' count")
    check_p.add_argument("study", type=Path)
    check_p.add_argument("--fmus", type=Path)
    report_p = sub.add_parser("report", help="summary (Markdown, CSV) and PNG plots of DIR")
    report_p.add_argument("dir", type=Path)
    report_p.add_argument("--no-replay", action="store_true", help="skip rerunning the worst run for its tracking plot")
    args = parser.parse_args(argv)

    def stop(signum, _frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, stop)  # like Ctrl-C: flush the finished rows, then exit
    try:
        if args.command == "report":
            from .report import report

            for line in report(args.dir, replay=not args.no_replay):
                print(line)
            return 0
        study = load_study(args.study, args.fmus)
        runs = study.runs()
        if args.command == "check":
            print(f"{args.study}: {len(runs)} runs of {study.robot} × {study.laws}, swept {study.swept_keys or 'nothing'}, seeds {study.samples or 1}")
            return 0
        if args.workers is not None and args.workers < 0:
            raise StudyError("--workers must be ≥ 0")
        if args.scheduler and args.workers:
            raise StudyError("--workers starts a local cluster; with --scheduler the cluster's workers run the study")
        t0 = time.perf_counter()
        tally = run_study(study, args.out, args.scheduler, args.workers, show_progress=not args.no_progress, batch=args.batch)
        print(
            f"{args.out / RESULTS}: {tally['runs']} runs, {tally['already']} already there, "
            f"{tally['ok']} ok and {tally['failed']} failed now, {time.perf_counter() - t0:.1f} s"
        )
        return 0
    except StudyError as e:
        print(f"robofmu.study: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("robofmu.study: interrupted; the finished runs are in the results, run again to continue", file=sys.stderr)
        return 130


if __name__ == "__main__":
    # Run the imported module's main, not this __main__ copy: Dask pickles functions of
    # __main__ by value, and the workers' FMU table must be robofmu.study's.
    from robofmu.study import main as _main

    raise SystemExit(_main())
