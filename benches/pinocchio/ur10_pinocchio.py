"""Pinocchio's side of ``scripts/bench_pinocchio.sh``: the UR10 model and state, and the
Python-package route.

``export DIR`` builds the UR10 with ``tests/python/pinocchio_arms.py`` (the DH table of docs/conventions.md,
independent of our Rust code), saves it with Pinocchio's own serialization for
``ur10_fd.cpp`` to load, and writes the benchmark state: ``benches/dynamics.rs``' q and q̇,
and τ = ID(q, q̇, q̈) by Pinocchio's RNEA, so every route must give back that q̈.

``time --q .. --qd .. --tau .. [--iterations N] [--repeats R]`` times ``pin.aba`` called
from Python, with the protocol of ``ur10_fd.cpp`` (the loop's own overhead included).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "python"))
import pinocchio_arms as P  # noqa: E402

ROUTE = "pinocchio_python_aba"
DOF = 6


def benchmark_state() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ of benches/dynamics.rs."""
    i = np.arange(DOF, dtype=float)
    return 0.3 + 0.2 * i, 0.5 - 0.1 * i, 1.0 - 0.3 * i


def joined(values: np.ndarray) -> str:
    return ",".join(repr(float(v)) for v in values)


def export(directory: Path) -> None:
    arm = P.arm("ur10")
    directory.mkdir(parents=True, exist_ok=True)
    model_path = directory / "ur10_model.txt"
    arm.model.saveToText(str(model_path))
    reloaded = pin.Model()
    reloaded.loadFromText(str(model_path))
    if reloaded != arm.model:
        raise SystemExit(f"{model_path}: the reloaded model differs from the one saved")

    q, qd, qdd = benchmark_state()
    tau = P.rnea(arm, q, qd, qdd)  # the nominal UR10 has no friction
    state = f"Q={joined(q)}\nQD={joined(qd)}\nTAU={joined(tau)}\nQDD={joined(qdd)}\n"
    (directory / "state.env").write_text(state)


def vector(text: str) -> np.ndarray:
    values = np.array([float(v) for v in text.split(",")])
    if values.shape != (DOF,):
        raise argparse.ArgumentTypeError(f"needs {DOF} comma-separated values")
    return values


def time_python_aba(q, qd, tau, iterations: int, repeats: int) -> None:
    arm = P.arm("ur10")
    model, data, aba = arm.model, arm.data, pin.aba
    qdd = aba(model, data, q, qd, tau)
    print(f"qdd {ROUTE} " + " ".join(repr(float(v)) for v in qdd))

    def batch() -> None:
        for _ in range(iterations):
            aba(model, data, q, qd, tau)

    batch()  # warm up
    per_call_ns = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        batch()
        per_call_ns.append((time.perf_counter_ns() - start) / iterations)
    per_call_ns.sort()
    print(f"time {ROUTE} {per_call_ns[0]:.1f} {per_call_ns[len(per_call_ns) // 2]:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    export_parser = commands.add_parser("export", help="write ur10_model.txt and state.env into DIR")
    export_parser.add_argument("directory", type=Path)
    time_parser = commands.add_parser("time", help="time pin.aba called from Python")
    for flag in ("--q", "--qd", "--tau"):
        time_parser.add_argument(flag, type=vector, required=True)
    time_parser.add_argument("--iterations", type=int, default=1000)
    time_parser.add_argument("--repeats", type=int, default=201)
    args = parser.parse_args()
    if args.command == "export":
        export(args.directory)
    else:
        if args.iterations < 1 or args.repeats < 1:
            parser.error("--iterations and --repeats must be positive")
        time_python_aba(args.q, args.qd, args.tau, args.iterations, args.repeats)


if __name__ == "__main__":
    main()
