"""Time the UR10 closed loop (10 s at 1 kHz, 10 001 communication points) under the fmpy
master of robofmu.master (python/robofmu/master.py), over our FMUs and over no-op FMUs with the same
modelDescriptions: the importer's own floor (goal: ours ≤ 1.3× the floor).

    .venv/bin/python scripts/bench_fmpy_master.py [--law smc_erl] [--runs 5] \
        [--fmus fmus] [--noop fmus/noop]

The no-op FMUs are produced by the Rust side: `robofmu build --noop --out fmus/noop`
must write, for every FMU of fmus/, an .fmu with a byte-identical modelDescription.xml
(same GUID, variables, value references) whose model does nothing: fmi2DoStep only checks
its arguments and advances time, fmi2GetReal returns start values (or zeros), fmi2SetReal
stores (src/fmu/noop.rs). Without them this script fails rather than invent a floor.

Prints a table of the median (and min) wall time and the median CPU time of N runs of
each, interleaved, µs per communication step (median wall), and the ratios to the floor.
"""

from __future__ import annotations

import argparse
import statistics
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
from robofmu.master import LAWS, ClosedLoop  # noqa: E402


def time_one_run(fmu_dir: Path, law: str, duration: float) -> tuple[float, float]:
    """(wall, CPU) seconds of `ClosedLoop.run` only: fresh instances (fmpy frees the library
    with the instance), extraction and library loading outside the timed region. CPU time
    (this process only) is what to compare on a machine shared with other jobs: time spent
    waiting for a core is in the wall time, not in the CPU time."""
    loop = ClosedLoop("ur10", law, fmu_dir)
    try:
        wall, cpu = time.perf_counter(), time.process_time()
        loop.run(duration)
        return time.perf_counter() - wall, time.process_time() - cpu
    finally:
        loop.close()


def time_runs(directories: dict[str, Path], law: str, runs: int, duration: float) -> dict[str, list[tuple[float, float]]]:
    """`runs` runs of each set of FMUs, interleaved (and in alternating order), so that a
    drift in the machine's speed hits both sets alike."""
    times: dict[str, list[tuple[float, float]]] = {label: [] for label in directories}
    labels = list(directories)
    for i in range(runs):
        for label in labels if i % 2 == 0 else reversed(labels):
            times[label].append(time_one_run(directories[label], law, duration))
    return times


def same_model_descriptions(ours: Path, noop: Path, names: list[str]) -> None:
    for name in names:
        a, b = ours / f"{name}.fmu", noop / f"{name}.fmu"
        if not b.is_file():
            raise SystemExit(
                f"no no-op FMU {b}: the floor needs `cargo run --release --bin robofmu -- build "
                f"--noop --out {noop}` (same modelDescription, a model that does nothing)"
            )
        with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
            if za.read("modelDescription.xml") != zb.read("modelDescription.xml"):
                raise SystemExit(f"{b} does not have the modelDescription of {a}: not a fair floor")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--law", default="smc_erl", choices=LAWS)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--fmus", type=Path, default=REPO / "fmus")
    p.add_argument("--noop", type=Path, default=REPO / "fmus/noop")
    args = p.parse_args()
    names = ["ur10_plant", "ur10_trajectory", f"ur10_{args.law}"]
    for name in names:
        if not (args.fmus / f"{name}.fmu").is_file():
            raise SystemExit(f"no FMU {args.fmus / name}.fmu: run `cargo run --release --bin robofmu -- build`")
    same_model_descriptions(args.fmus, args.noop, names)

    steps = round(args.duration / 1e-3) + 1
    directories = {"robofmu FMUs": args.fmus, "no-op FMUs (floor)": args.noop}
    times = time_runs(directories, args.law, args.runs, args.duration)
    rows = []
    for label, runs in times.items():
        wall = [w for w, _ in runs]
        cpu = [c for _, c in runs]
        rows.append((label, statistics.median(wall), min(wall), statistics.median(cpu)))
    floor_wall, floor_cpu = rows[1][1], rows[1][3]
    print(
        f"UR10 + {args.law}, {args.duration:g} s at 1 kHz ({steps} communication points), "
        f"median of {args.runs} interleaved runs"
    )
    print(f"{'FMUs':<20}{'wall s':>9}{'min s':>9}{'CPU s':>9}{'µs/step':>9}{'× floor':>9}{'CPU × floor':>13}")
    for label, wall, best, cpu in rows:
        print(
            f"{label:<20}{wall:>9.3f}{best:>9.3f}{cpu:>9.3f}{wall / steps * 1e6:>9.1f}"
            f"{wall / floor_wall:>9.2f}{cpu / floor_cpu:>13.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
