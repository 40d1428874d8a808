"""What batching runs into Dask tasks buys: the same UR10 SMC-ERL study (scripts/bench_study.py's
10 s loops on table 5.10's time-varying plant) on one local cluster of `--workers` workers,
once per batch size given, alternating so that the VM's drift hits each alike:

    .venv/bin/python scripts/bench_batch.py [--runs 200] [--workers 2] [--batches 1,auto,1,auto]

Prints one row per study: wall time, CPU time of the client's process (which runs the
scheduler, the nannies and the client, and takes that time from the runs when every core
runs a worker) per run, the runs' own mean wall time, wall ÷ (Σ runs' own wall / workers) and wall
per run (÷ workers). ``auto`` is the runner's default (``robofmu.study.batch_size``).

    .venv/bin/python scripts/bench_batch.py --bare 15

prints instead the bare loop's mean wall time over that many runs in this process (the
same runs; e.g. with and without ``MALLOC_TRIM_THRESHOLD_=65536``, the value Dask's
nannies give their workers).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))


def main():
    import psutil
    from bench_study import bare_runs, study_dict
    from distributed import Client
    from robofmu import study as study_module
    from robofmu.master import FMU_DIR

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--batches", default="1,auto,1,auto")
    parser.add_argument("--bare", type=int, help="only the bare loop, this many runs")
    args = parser.parse_args()
    study = study_module.study_from_dict(study_dict(args.runs, FMU_DIR), REPO / "bench_batch.toml")
    if args.bare:
        import resource

        bare_runs(study, study.runs()[:1])  # libraries loaded, FMUs unpacked
        before = resource.getrusage(resource.RUSAGE_SELF)
        times = bare_runs(study, study.runs()[: args.bare])
        after = resource.getrusage(resource.RUSAGE_SELF)
        n = len(times)
        trim = os.environ.get("MALLOC_TRIM_THRESHOLD_", "unset")
        print(
            f"bare loop, {n} runs, MALLOC_TRIM_THRESHOLD_ {trim}: {sum(times) / n:.4f} s per run, "
            f"{(after.ru_minflt - before.ru_minflt) / n:.0f} page faults and "
            f"{(after.ru_stime - before.ru_stime) / n * 1e3:.1f} ms system time per run"
        )
        return
    me = psutil.Process()

    def cpu() -> float:
        times = me.cpu_times()
        return times.user + times.system

    print(f"load average before: {' '.join(f'{x:.2f}' for x in psutil.getloadavg())}")
    print("| batch | runs per task | wall s | client CPU ms per run | run's own wall s | wall ÷ (Σ own / workers) | wall s per run |")
    print("|---|---|---|---|---|---|---|")
    with study_module.local_cluster(args.workers) as cluster, Client(cluster) as client:
        for label in args.batches.split(","):
            batch = None if label == "auto" else int(label)
            size = batch or study_module.batch_size([run.spec(study) for run in study.runs()], args.workers)
            cpu0, wall0 = cpu(), time.perf_counter()
            with tempfile.TemporaryDirectory() as out:
                study_module.run_study(study, Path(out), client=client, show_progress=False, batch=batch)
                rows = study_module.read_results(Path(out)).to_pylist()
            wall = time.perf_counter() - wall0
            failed = [r["message"] for r in rows if r["status"] != "ok"]
            if len(rows) != args.runs or failed:
                raise SystemExit(f"batch {label}: {len(rows)} rows, failed: {failed[:3]}")
            own = sum(r["wall_s"] for r in rows)
            print(
                f"| {label} | {size} | {wall:.2f} | {(cpu() - cpu0) / args.runs * 1e3:.1f} | {own / args.runs:.4f} "
                f"| {wall / (own / args.workers):.3f} | {wall / args.runs:.4f} |",
                flush=True,
            )
    print(f"load average after: {' '.join(f'{x:.2f}' for x in psutil.getloadavg())}")


if __name__ == "__main__":
    main()
