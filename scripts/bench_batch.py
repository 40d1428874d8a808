"""What batching runs into Dask tasks buys: the same UR10 SMC-ERL study (scripts/bench_study.py's
10 s loops on table 5.10's time-varying plant) on one local cluster of 2 workers, once per
batch size given, alternating so that the VM's drift hits each alike:

    .venv/bin/python scripts/bench_batch.py [--runs 200] [--batches 1,auto,1,auto]

Prints one row per study: wall time, CPU time of the client's process (which runs the
scheduler, the nannies and the client, and takes that time from the runs when every core
runs a worker) per run, the runs' own mean wall time, wall ÷ (Σ runs' own wall / 2) and wall
per run. ``auto`` is the runner's default (``robofmu.study.batch_size``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))


def main():
    import psutil
    from distributed import Client

    from bench_study import study_dict
    from robofmu import study as study_module
    from robofmu.master import FMU_DIR

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--batches", default="1,auto,1,auto")
    args = parser.parse_args()
    study = study_module.study_from_dict(study_dict(args.runs, FMU_DIR), REPO / "bench_batch.toml")
    me = psutil.Process()

    def cpu() -> float:
        times = me.cpu_times()
        return times.user + times.system

    print(f"load average before: {' '.join(f'{x:.2f}' for x in psutil.getloadavg())}")
    print("| batch | runs per task | wall s | client CPU ms per run | run's own wall s | wall ÷ (Σ own / 2) | wall s per run |")
    print("|---|---|---|---|---|---|---|")
    with study_module.local_cluster(2) as cluster, Client(cluster) as client:
        for label in args.batches.split(","):
            batch = None if label == "auto" else int(label)
            size = batch or study_module.batch_size([run.spec(study) for run in study.runs()], 2)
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
                f"| {wall / (own / 2):.3f} | {wall / args.runs:.4f} |",
                flush=True,
            )
    print(f"load average after: {' '.join(f'{x:.2f}' for x in psutil.getloadavg())}")


if __name__ == "__main__":
    main()
