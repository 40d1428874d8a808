"""Benchmark of the study runner (python -m robofmu.study) on UR10 SMC-ERL loops of 10 s
at 1 kHz with table 5.10's time-varying plant (examples/studies/table_5_10.toml's start
values), plant seeds 5000, 5001, ...:

    .venv/bin/python scripts/bench_study.py [--runs 1000] [--small 100] [--rounds 5] [--big-rounds 1] [--blocks 10]

Prints one table:

1. bare closed loop: ``run_closed_loop`` + ``metrics`` in this process, one run after
   the other (`--small` runs); its median is the "single-run time" below;
2. study runner, serial (``--workers 0``), the same runs: per-run wall against (1);
3. study runner on a local Dask cluster of 1 worker and of 2 workers, the same runs, twice
   each in the order 1, 2, 2, 1 (cluster start-up outside the timing): throughput 2
   workers ÷ 1 worker;
   the machine's own reference beside it: the bare loop of (1) in 2 processes at once
   (each half of the runs), throughput ÷ (1): what two busy processes get on this VM in
   that minute, whoever drives them;
   rows 1–3 are measured in ``--rounds`` rounds, each ratio within its round (the
   machine's speed drifts; the rows compared run as A B B A within the round, the bare
   loop's runs in two halves around the serial runner and the two-process reference),
   and the median round is shown with the range;
4. a `--runs`-run Monte Carlo on 2 workers, wall against N × single-run time / 2, the
   single-run time measured right before and after it (`--small` / 5 bare runs each),
   and against the Σ of its runs' own wall times / 2 (the same minutes' speed); then the
   same Monte Carlo grown in `--blocks` steps (the runner's resume), each step against
   the single-run time measured right before and after it;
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


def _bare_half(study_data: dict, indices: list[int], barrier, queue) -> None:
    """One process of the two-process reference: build the study, wait for the other
    process, run its share of the bare loops, report (start, end) on the monotonic clock."""
    from robofmu.study import study_from_dict

    study = study_from_dict(study_data, REPO / "bench_small.toml")
    runs = [study.runs()[i] for i in indices]
    bare_runs(study, runs[:1])  # load and warm the FMUs as the one-process row did
    barrier.wait()
    t0 = time.monotonic()
    bare_runs(study, runs)
    queue.put((t0, time.monotonic()))


def bare_two_processes(study_data: dict, runs: int) -> float:
    """Wall time of ``runs`` bare loops split over two processes started together (process
    start-up and imports outside the timing)."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    barrier = context.Barrier(2)
    queue = context.Queue()
    halves = [list(range(0, runs, 2)), list(range(1, runs, 2))]
    processes = [context.Process(target=_bare_half, args=(study_data, half, barrier, queue)) for half in halves]
    for process in processes:
        process.start()
    spans = [queue.get() for _ in processes]
    for process in processes:
        process.join()
        if process.exitcode != 0:
            raise RuntimeError(f"a reference process ended with exit code {process.exitcode}")
    return max(end for _, end in spans) - min(start for start, _ in spans)


def parameter_variation_way(specs: list[dict], paths: dict, processes: int, chunks: int) -> tuple[float, list]:
    """fmpy's parameter_variation pattern: a dask.bag over chunks of runs, processes
    scheduler, results in memory: (wall, [(run, rmse, the run's own seconds)])."""
    import dask
    from dask import bag

    def simulate_chunk(chunk):
        from robofmu.master import run_closed_loop

        out = []
        for spec in chunk:
            s = spec["start"]
            t0 = time.perf_counter()
            res = run_closed_loop(spec["robot"], spec["law"], spec["stop_time"], spec["step"], s["plant"], s["controller"], s["trajectory"], fmu_dir=paths)
            out.append((spec["run"], res.metrics["rmse"], time.perf_counter() - t0))
        return out

    size = max(1, len(specs) // chunks)
    pieces = [specs[i : i + size] for i in range(0, len(specs), size)]
    t0 = time.perf_counter()
    with dask.config.set(scheduler="processes", num_workers=processes):
        results = bag.from_sequence(pieces, npartitions=len(pieces)).map(simulate_chunk).compute()
    return time.perf_counter() - t0, [r for chunk in results for r in chunk]


@contextmanager
def local_client(workers: int):
    """A Dask client of a fresh local cluster of ``workers`` single-threaded processes, the
    one ``python -m robofmu.study run`` starts (robofmu.study.local_cluster)."""
    from distributed import Client
    from robofmu.study import local_cluster

    cluster = local_cluster(workers)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def median_index(values: list[float]) -> int:
    """Index of the median of ``values`` (the upper one of an even count)."""
    return sorted(range(len(values)), key=values.__getitem__)[len(values) // 2]


def median_round(ratios: list[float]) -> tuple[int, str]:
    """(index of the median round, "rounds a–b" when there was more than one round)."""
    span = f"rounds {min(ratios):.2f}–{max(ratios):.2f}" if len(ratios) > 1 else ""
    return median_index(ratios), span


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=1000, help="runs of the big Monte Carlo (default 1000)")
    parser.add_argument("--small", type=int, default=100, help="runs of the overhead and throughput rows (default 100)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of those rows; the median round is shown (default 5)")
    parser.add_argument("--big-rounds", type=int, default=1, help="rounds of the two long rows; the median round is shown (default 1)")
    parser.add_argument("--blocks", type=int, default=10, help="steps of the grown Monte Carlo (default 10)")
    parser.add_argument("--fmus", type=Path, default=REPO / "fmus")
    args = parser.parse_args()

    from robofmu.study import run_study, study_from_dict

    load_before = os.getloadavg()
    small_data = study_dict(args.small, args.fmus.resolve())
    small = study_from_dict(small_data, REPO / "bench_small.toml")
    big = study_from_dict(study_dict(args.runs, args.fmus.resolve()), REPO / "bench_big.toml")
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="robofmu_bench_"))

    # The machine's speed drifts (a shared VM: the same loop took 1.8x as long ten minutes
    # later), so each round measures the four small rows back to back and every ratio is
    # formed within its round; the table shows the median round and the range over rounds.
    # Within a round the compared rows run in the order A B B A (the bare runs in two
    # halves around the two-process reference and the serial runner; the 1-worker and
    # 2-worker studies as 1, 2, 2, 1), so that a drift of the machine's speed that is linear
    # over the round cancels in each ratio.
    rounds = []
    half = args.small // 2
    for k in range(args.rounds):
        bare = bare_runs(small, small.runs()[:half])
        walls = {"bare2": bare_two_processes(small_data, args.small)}
        t0 = time.perf_counter()
        run_study(small, tmp / f"serial{k}", workers=0, show_progress=False)
        walls["serial"] = time.perf_counter() - t0
        bare += bare_runs(small, small.runs()[half:])
        single = statistics.median(bare)
        walls["bare"] = sum(bare)
        walls["dask1"] = walls["dask2"] = 0.0
        for i, n in enumerate((1, 2, 2, 1)):
            with local_client(n) as client:
                # Cluster start-up outside the timing; the FMUs' upload to the workers inside.
                t0 = time.perf_counter()
                run_study(small, tmp / f"dask{n}_{k}_{i}", client=client, show_progress=False)
                # The mean of the two studies of each size.
                walls[f"dask{n}"] += (time.perf_counter() - t0) / 2
        rounds.append((single, walls))
    ratios = {
        "serial": [w["serial"] / args.small / single for single, w in rounds],
        "dask1": [w["dask1"] / args.small / single for single, w in rounds],
        "dask2": [w["dask1"] / w["dask2"] for _, w in rounds],
        "bare2": [args.small * single / w["bare2"] for single, w in rounds],
    }

    def median_of(key):
        k, span = median_round(ratios[key])
        return k, ratios[key][k], f" ({span})" if span else ""

    single = statistics.median(single for single, _ in rounds)
    k = median_index([single for single, _ in rounds])
    rows.append(("bare closed loop, in-process", args.small, rounds[k][1]["bare"], rounds[k][0], 1.0, "(the single-run time)"))
    k, ratio, span = median_of("serial")
    rows.append(("study runner, serial (--workers 0)", args.small, rounds[k][1]["serial"], rounds[k][1]["serial"] / args.small, ratio, f"× bare per run; goal ≤ 1.1{span}"))
    k, ratio, span = median_of("dask1")
    rows.append(("study runner, Dask, 1 worker", args.small, rounds[k][1]["dask1"], rounds[k][1]["dask1"] / args.small, ratio, f"× bare per run{span}"))
    k, ratio, span = median_of("dask2")
    rows.append(("study runner, Dask, 2 workers", args.small, rounds[k][1]["dask2"], rounds[k][1]["dask2"] / args.small, ratio, f"throughput ÷ 1 worker; goal ≥ 1.8{span}"))
    k, ratio, span = median_of("bare2")
    rows.append(("reference: bare closed loop, 2 processes at once", args.small, rounds[k][1]["bare2"], rounds[k][1]["bare2"] / args.small, ratio, f"throughput ÷ 1/single: the VM's own 2-process scaling{span}"))

    # The long rows are judged against the single-run time measured right before and right
    # after each of them (the median of both sets), not the one of the rounds minutes ago.
    reference = small.runs()[: max(1, args.small // 5)]

    def single_around(measure):
        before = bare_runs(small, reference)
        value = measure()
        after = bare_runs(small, reference)
        return value, statistics.median(before + after)

    # Besides the goal's ratio, each long row is set against the time its runs took inside
    # their processes (Σ of each run's own wall time / 2): the same minutes' speed, so
    # that second ratio is the share of scheduling, start-up, idle cores and the client,
    # whatever the VM's speed did meanwhile.
    def big_study():
        from robofmu.study import read_results

        out = tmp / f"big{len(big_rows)}"
        with local_client(2) as client:
            t0 = time.perf_counter()
            run_study(big, out, client=client, show_progress=False)
            wall = time.perf_counter() - t0
        return wall, sum(read_results(out).column("wall_s").to_pylist())

    specs = [r.spec(big) for r in big.runs()]

    def variation_way():
        wall, results = parameter_variation_way(specs, args.fmus.resolve(), processes=2, chunks=10)
        return wall, sum(seconds for _, _, seconds in results)

    big_rows = []
    for _ in range(args.big_rounds):
        (wall, inside), around = single_around(big_study)
        big_rows.append((wall, around, inside))
    # The same Monte Carlo grown in `--blocks` steps into one output folder (the runner's
    # resume: each step runs only the new samples) on one cluster, the single-run time
    # measured (`--small` / 20 bare runs) before every step and after the last: each step's
    # ideal uses the speed of its own minute, so the VM's drift over the study cancels.
    # Each step's start (reading the results, the FMUs' plugin) and its tail (one worker
    # idle while the other ends the step's last run) are counted against the runner.
    block_rows = []
    probe = reference[: max(1, args.small // 20)]
    for round_ in range(args.big_rounds):
        block_out = tmp / f"blocks{round_}"
        speeds, walls = [statistics.median(bare_runs(small, probe))], []
        with local_client(2) as client:
            for step in range(1, args.blocks + 1):
                grown = study_from_dict(study_dict(args.runs * step // args.blocks, args.fmus.resolve()), REPO / "bench_big.toml")
                t0 = time.perf_counter()
                run_study(grown, block_out, client=client, show_progress=False)
                walls.append(time.perf_counter() - t0)
                speeds.append(statistics.median(bare_runs(small, probe)))
        counts = [args.runs * step // args.blocks - args.runs * (step - 1) // args.blocks for step in range(1, args.blocks + 1)]
        ideal = sum(n * (speeds[i] + speeds[i + 1]) / 2 / 2 for i, n in enumerate(counts))
        block_rows.append((sum(walls), ideal, min(speeds), max(speeds)))
    variation_rows = []
    for _ in range(args.big_rounds):
        (wall, inside), around = single_around(variation_way)
        variation_rows.append((wall, around, inside))

    def big_row(what, measured, goal):
        ratios = [wall / (args.runs * around / 2) for wall, around, _ in measured]
        k, span = median_round(ratios)
        wall, around, inside = measured[k]
        span = f"; {span}" if span else ""
        note = f"× N·single/2 = {args.runs * around / 2:.1f} s (single {around:.3f} s around it{span}); {wall / (inside / 2):.2f} × its runs' own Σ/2 = {inside / 2:.1f} s; {goal}"
        rows.append((what, args.runs, wall, wall / args.runs, ratios[k], note))

    big_row(f"{args.runs}-run Monte Carlo, Dask, 2 workers", big_rows, "goal ≤ 1.15")
    ratios = [wall / ideal for wall, ideal, _, _ in block_rows]
    k, span = median_round(ratios)
    wall, ideal, fastest, slowest = block_rows[k]
    span = f"; {span}" if span else ""
    rows.append((
        f"same {args.runs}-run Monte Carlo grown in {args.blocks} steps, Dask, 2 workers",
        args.runs, wall, wall / args.runs, ratios[k],
        f"× Σ per step of its runs · single/2 = {ideal:.1f} s (single {fastest:.3f}–{slowest:.3f} s between the steps{span}); goal ≤ 1.15",
    ))
    big_row(f"same {args.runs} runs, parameter_variation way (dask.bag, 2 processes)", variation_rows, "in memory, no resume")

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
