"""Benchmark of the study runner (python -m robofmu.study) on UR10 SMC-ERL loops of 10 s
at 1 kHz with table 5.10's time-varying plant (examples/studies/table_5_10.toml's start
values), plant seeds 5000, 5001, ...:

    .venv/bin/python scripts/bench_study.py [--runs 1000] [--small 40]

Prints one table:

1. bare closed loop: ``run_closed_loop`` + ``metrics`` in this process, one run after
   the other (`--small` runs); its median is the "single-run time" below;
2. study runner, serial (``--workers 0``), the same runs: per-run wall against (1);
3. study runner on a local Dask cluster of 1 worker, then 2 workers, the same runs
   (cluster start-up outside the timing, shown apart): throughput 2 workers ÷ 1 worker;
4. a `--runs`-run Monte Carlo on 2 workers, wall against N × single-run time / 2;
5. the same runs "the parameter_variation way" (fmpy's examples/parameter_variation.py:
   a dask.bag of chunks over the multiprocessing scheduler, 2 processes, results kept in
   memory, nothing written, no resume).

Every timing is wall time on this machine with whatever else runs on it; the script
prints the load average before and after.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LAW = "smc_erl"


def study_dict(runs: int, fmus: Path) -> dict:
    import tomllib

    table = tomllib.loads((REPO / "examples/studies/table_5_10.toml").read_text())
    plant = dict(table["plant"])
    plant["disturbance_kind"] = 2
    return {
        "name": f"bench_{runs}",
        "robot": "ur10",
        "law": LAW,
        "fmus": str(fmus),
        "stop_time": 10.0,
        "step": 0.001,
        "plant": plant,
        "controller": table.get("controller", {}).get(LAW, {}),
        "trajectory": table["trajectory"],
        "monte_carlo": {"samples": runs, "seed0": 5000},
    }


def bare_runs(study, runs) -> list[float]:
    from robofmu.master import run_closed_loop

    times = []
    for run in runs:
        t0 = time.perf_counter()
        res = run_closed_loop(
            study.robot, run.law, study.stop_time, study.step, run.start["plant"], run.start["controller"], run.start["trajectory"]
        )
        res.metrics  # noqa: B018 — the row's numbers are part of a run
        times.append(time.perf_counter() - t0)
    return times


def parameter_variation_way(specs: list[dict], paths: dict, processes: int, chunks: int) -> tuple[float, list]:
    """fmpy's parameter_variation pattern: a dask.bag over chunks of runs, processes
    scheduler, results in memory."""
    import dask
    from dask import bag

    def simulate_chunk(chunk):
        from robofmu.master import run_closed_loop

        out = []
        for spec in chunk:
            s = spec["start"]
            res = run_closed_loop(spec["robot"], spec["law"], spec["stop_time"], spec["step"], s["plant"], s["controller"], s["trajectory"], fmu_dir=paths)
            out.append((spec["run"], res.metrics["rmse"]))
        return out

    size = max(1, len(specs) // chunks)
    pieces = [specs[i : i + size] for i in range(0, len(specs), size)]
    t0 = time.perf_counter()
    with dask.config.set(scheduler="processes", num_workers=processes):
        results = bag.from_sequence(pieces, npartitions=len(pieces)).map(simulate_chunk).compute()
    return time.perf_counter() - t0, [r for chunk in results for r in chunk]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=1000, help="runs of the big Monte Carlo (default 1000)")
    parser.add_argument("--small", type=int, default=40, help="runs of the overhead and throughput rows (default 40)")
    parser.add_argument("--fmus", type=Path, default=REPO / "fmus")
    args = parser.parse_args()

    from distributed import Client, LocalCluster

    from robofmu.study import run_study, study_from_dict

    load_before = os.getloadavg()
    small = study_from_dict(study_dict(args.small, args.fmus.resolve()), REPO / "bench_small.toml")
    big = study_from_dict(study_dict(args.runs, args.fmus.resolve()), REPO / "bench_big.toml")
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="robofmu_bench_"))

    bare = bare_runs(small, small.runs())
    single = statistics.median(bare)
    rows.append(("bare closed loop, in-process", args.small, sum(bare), single, 1.0, "(the single-run time)"))

    t0 = time.perf_counter()
    run_study(small, tmp / "serial", workers=0, show_progress=False)
    wall = time.perf_counter() - t0
    rows.append(("study runner, serial (--workers 0)", args.small, wall, wall / args.small, wall / args.small / single, "× bare per run; goal ≤ 1.1"))

    throughput = {}
    for n in (1, 2):
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
        client = Client(cluster)
        startup = time.perf_counter() - t0
        try:
            t0 = time.perf_counter()
            run_study(small, tmp / f"dask{n}", client=client, show_progress=False)
            wall = time.perf_counter() - t0
            throughput[n] = args.small / wall
            if n == 1:
                note = f"× bare per run (cluster start {startup:.1f} s apart)"
                ratio = wall / args.small / single
            else:
                ratio = throughput[2] / throughput[1]
                note = f"throughput ÷ 1 worker; goal ≥ 1.8 (start {startup:.1f} s apart)"
            rows.append((f"study runner, Dask, {n} worker{'s' if n > 1 else ''}", args.small, wall, wall / args.small, ratio, note))
            if n == 2:
                t0 = time.perf_counter()
                run_study(big, tmp / "big", client=client, show_progress=False)
                wall = time.perf_counter() - t0
                ideal = args.runs * single / 2
                rows.append((f"{args.runs}-run Monte Carlo, Dask, 2 workers", args.runs, wall, wall / args.runs, wall / ideal, f"× N·single/2 = {ideal:.1f} s; goal ≤ 1.15"))
        finally:
            client.close()
            cluster.close()

    specs = [r.spec(big) for r in big.runs()]
    wall, _ = parameter_variation_way(specs, args.fmus.resolve(), processes=2, chunks=10)
    ideal = args.runs * single / 2
    rows.append((f"same {args.runs} runs, parameter_variation way (dask.bag, 2 processes)", args.runs, wall, wall / args.runs, wall / ideal, "× N·single/2; in memory, no resume"))

    load_after = os.getloadavg()
    print(f"UR10 {LAW}, 10 s at h = 1 ms per run; load average before {load_before[0]:.2f}, after {load_after[0]:.2f}; {os.cpu_count()} CPUs")
    print()
    print("| what | runs | wall s | s per run | ratio | ratio means |")
    print("|---|---|---|---|---|---|")
    for what, n, wall, per, ratio, note in rows:
        print(f"| {what} | {n} | {wall:.1f} | {per:.3f} | {ratio:.2f} | {note} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
