"""What a closed-loop run pays before its first step, through fmpy, for the UR10 loop's FMUs
of a folder (default fmus/):

    .venv/bin/python scripts/bench_instantiate.py [FMU_DIR] [--repeat 7]

Prints, per FMU, the median time of fmi2Instantiate → fmi2SetupExperiment →
fmi2EnterInitializationMode → fmi2ExitInitializationMode in a freshly loaded library
(fmpy's ``freeInstance`` unloads the library, so every run of a batch study loads it
again), and the median wall time of a whole 1 s and 10 s UR10 SMC-ERL loop under
``robofmu.master.run_closed_loop`` (construction, instantiation, 1 000 or 10 000 steps).
Wall times on whatever else runs on the machine; the load average is printed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

from fmpy.fmi2 import FMU2Slave
from robofmu import master

REPO = Path(__file__).resolve().parents[1]


def first_instantiation_ms(path: Path, repeat: int) -> float:
    unzipdir, md = master.unpacked(path)
    times = []
    for _ in range(repeat):
        slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        t0 = time.perf_counter()
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        times.append(time.perf_counter() - t0)
        slave.terminate()
        slave.freeInstance()  # fmpy unloads the library here
    return statistics.median(times) * 1e3


def loop_ms(fmu_dir: Path, seconds: float, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        master.run_closed_loop("ur10", "smc_erl", seconds, 1e-3, fmu_dir=fmu_dir)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("fmus", nargs="?", type=Path, default=REPO / "fmus")
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    print(f"FMUs of {args.fmus}; load average {load:.2f}; medians of {args.repeat}")
    print()
    print("| what | ms |")
    print("|---|---|")
    for model in ("ur10_plant", "ur10_trajectory", "ur10_smc_erl"):
        print(f"| {model}: instantiate to initialized, library just loaded | {first_instantiation_ms(args.fmus / f'{model}.fmu', args.repeat):.2f} |")
    for seconds in (1.0, 10.0):
        print(f"| UR10 SMC-ERL closed loop of {seconds:g} s, whole run | {loop_ms(args.fmus, seconds, args.repeat):.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
