"""Time the UR10 closed loop (10 s at 1 kHz, 10 001 communication points) under the fmpy
master of tests/python/fmu_master.py, over our FMUs and over no-op FMUs with the same
modelDescriptions: the importer's own floor (issue 4 item 8, goal ours ≤ 1.3× floor).

    .venv/bin/python scripts/bench_fmpy_master.py [--law smc_erl] [--runs 5] \
        [--fmus fmus] [--noop fmus/noop]

The no-op FMUs are produced by the Rust side: `robofmu build --noop --out fmus/noop`
must write, for every FMU of fmus/, an .fmu with a byte-identical modelDescription.xml
(same GUID, variables, value references) whose model does nothing: fmi2DoStep only checks
its arguments and advances time, fmi2GetReal returns start values (or zeros), fmi2SetReal
stores. Without them this script fails rather than invent a floor.

Prints a table of the median (and min) wall time of N runs, µs per communication step,
and the ratio to the floor.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests/python"))
from fmu_master import LAWS, ClosedLoop  # noqa: E402


def time_runs(fmu_dir: Path, law: str, runs: int, duration: float) -> list[float]:
    """Wall time of `ClosedLoop.run` only: fresh instances each run (fmpy frees the library
    with the instance), extraction and library loading outside the timed region."""
    times = []
    for _ in range(runs):
        loop = ClosedLoop("ur10", law, fmu_dir)
        try:
            start = time.perf_counter()
            loop.run(duration)
            times.append(time.perf_counter() - start)
        finally:
            loop.close()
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
    rows = []
    for label, directory in (("robofmu FMUs", args.fmus), ("no-op FMUs (floor)", args.noop)):
        t = time_runs(directory, args.law, args.runs, args.duration)
        rows.append((label, statistics.median(t), min(t)))
    floor = rows[1][1]
    print(f"UR10 + {args.law}, {args.duration:g} s at 1 kHz ({steps} communication points), median of {args.runs} runs")
    print(f"{'FMUs':<22}{'median s':>10}{'min s':>10}{'µs/step':>10}{'× floor':>9}")
    for label, median, best in rows:
        print(f"{label:<22}{median:>10.3f}{best:>10.3f}{median / steps * 1e6:>10.1f}{median / floor:>9.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
