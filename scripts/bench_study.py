"""Benchmark of the study runner (python -m robofmu.study) on UR10 SMC-ERL loops of 10 s
at 1 kHz with table 5.10's time-varying plant (examples/studies/table_5_10.toml's start
values), plant seeds 5000, 5001, ...:

    .venv/bin/python scripts/bench_study.py [--runs 1000] [--small 100] [--rounds 3]

Prints one table:

1. bare closed loop: ``run_closed_loop`` + ``metrics`` in this process, one run after
   the other (`--small` runs); its median is the "single-run time" below;
2. study runner, serial (``--workers 0``), the same runs: per-run wall against (1);
3. study runner on a local Dask cluster of 1 worker, then 2 workers, the same runs
   (cluster start-up outside the timing): throughput 2 workers ÷ 1 worker;
   rows 1–3 are measured in ``--rounds`` rounds, each ratio within its round (the
   machine's speed drifts), and the median round is shown with the range;
4. a `--runs`-run Monte Carlo on 2 workers, wall against N × single-run time / 2, the
   single-run time measured right before and after it (`--small` / 5 bare runs each);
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
from contextlib import contextmanager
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


@contextmanager
def local_client(workers: int):
    """A Dask client of a fresh local cluster of ``workers`` single-threaded processes."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def median_index(values: list[float]) -> int:
    """Index of the median of ``values`` (the upper one of an even count)."""
    return sorted(range(len(values)), key=values.__getitem__)[len(values) // 2]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=1000, help="runs of the big Monte Carlo (default 1000)")
    parser.add_argument("--small", type=int, default=100, help="runs of the overhead and throughput rows (default 100)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of those rows; the median round is shown (default 3)")
    parser.add_argument("--fmus", type=Path, default=REPO / "fmus")
    args = parser.parse_args()

    from robofmu.study import run_study, study_from_dict

    load_before = os.getloadavg()
    small = study_from_dict(study_dict(args.small, args.fmus.resolve()), REPO / "bench_small.toml")
    big = study_from_dict(study_dict(args.runs, args.fmus.resolve()), REPO / "bench_big.toml")
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="robofmu_bench_"))

    # The machine's speed drifts (a shared VM: the same loop took 1.8x as long ten minutes
    # later), so each round measures the four small rows back to back and every ratio is
    # formed within its round; the table shows the median round and the range over rounds.
    rounds = []
    for k in range(args.rounds):
        bare = bare_runs(small, small.runs())
        single = statistics.median(bare)
        walls = {"bare": sum(bare)}
        t0 = time.perf_counter()
        run_study(small, tmp / f"serial{k}", workers=0, show_progress=False)
        walls["serial"] = time.perf_counter() - t0
        for n in (1, 2):
            with local_client(n) as client:
                # Cluster start-up outside the timing; the FMUs' upload to the workers inside.
                t0 = time.perf_counter()
                run_study(small, tmp / f"dask{n}_{k}", client=client, show_progress=False)
                walls[f"dask{n}"] = time.perf_counter() - t0
        rounds.append((single, walls))
    ratios = {
        "serial": [w["serial"] / args.small / single for single, w in rounds],
        "dask1": [w["dask1"] / args.small / single for single, w in rounds],
        "dask2": [w["dask1"] / w["dask2"] for _, w in rounds],
    }

    def median_round(key):
        values = ratios[key]
        k = median_index(values)
        span = f" (rounds {min(values):.2f}–{max(values):.2f})" if len(values) > 1 else ""
        return k, values[k], span

    single = statistics.median(single for single, _ in rounds)
    k = median_index([single for single, _ in rounds])
    rows.append(("bare closed loop, in-process", args.small, rounds[k][1]["bare"], rounds[k][0], 1.0, "(the single-run time)"))
    k, ratio, span = median_round("serial")
    rows.append(("study runner, serial (--workers 0)", args.small, rounds[k][1]["serial"], rounds[k][1]["serial"] / args.small, ratio, f"× bare per run; goal ≤ 1.1{span}"))
    k, ratio, span = median_round("dask1")
    rows.append(("study runner, Dask, 1 worker", args.small, rounds[k][1]["dask1"], rounds[k][1]["dask1"] / args.small, ratio, f"× bare per run{span}"))
    k, ratio, span = median_round("dask2")
    rows.append(("study runner, Dask, 2 workers", args.small, rounds[k][1]["dask2"], rounds[k][1]["dask2"] / args.small, ratio, f"throughput ÷ 1 worker; goal ≥ 1.8{span}"))

    # The long rows are judged against the single-run time measured right before and right
    # after each of them (the median of both sets), not the one of the rounds minutes ago.
    reference = small.runs()[: max(1, args.small // 5)]

    def single_around(measure):
        before = bare_runs(small, reference)
        value = measure()
        after = bare_runs(small, reference)
        return value, statistics.median(before + after)

    def big_study():
        with local_client(2) as client:
            t0 = time.perf_counter()
            run_study(big, tmp / "big", client=client, show_progress=False)
            return time.perf_counter() - t0

    wall, around = single_around(big_study)
    ideal = args.runs * around / 2
    rows.append((f"{args.runs}-run Monte Carlo, Dask, 2 workers", args.runs, wall, wall / args.runs, wall / ideal, f"× N·single/2 = {ideal:.1f} s (single {around:.3f} s around it); goal ≤ 1.15"))

    specs = [r.spec(big) for r in big.runs()]
    wall, around = single_around(lambda: parameter_variation_way(specs, args.fmus.resolve(), processes=2, chunks=10)[0])
    ideal = args.runs * around / 2
    rows.append((f"same {args.runs} runs, parameter_variation way (dask.bag, 2 processes)", args.runs, wall, wall / args.runs, wall / ideal, f"× N·single/2 (single {around:.3f} s around it); in memory, no resume"))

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
