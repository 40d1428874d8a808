"""Pinocchio's side of ``scripts/bench_pinocchio.sh``: each arm's model and state, and the
Python-package route.

The arms (``ARMS``): the UR10 that ``tests/python/pinocchio_arms.py`` builds from the DH
table of docs/conventions.md (ours: the built-in ``ur10()``), and the UR5 and the Panda of
``example-robot-data``, which Pinocchio's URDF parser and ours each read from the same file
(``tests/python/urdf_arms.py``: the chain to the tip, everything beyond it locked at 0;
the Panda's hand and fingers).

``export ARM DIR`` saves the model with Pinocchio's own serialization (``model.txt``) for
``forward_dynamics.cpp`` and the ``time`` command to load, and writes ``state.env``: q, q̇
and q̈ of ``benches/dynamics.rs`` (``0.3 + 0.2 i``, ``0.5 − 0.1 i``, ``1 − 0.3 i``), τ =
ID(q, q̇, q̈) by Pinocchio's RNEA, so that every route must give back that q̈, and our
side's arguments (the URDF and tip; our τ adds the URDF's viscous damping F q̇, which our
dynamics include and Pinocchio's ignore).

``time MODEL.txt --q .. --qd .. --tau .. [--iterations N] [--repeats R]`` times ``pin.aba``
called from Python, with the protocol of ``forward_dynamics.cpp`` (the loop's own overhead
included).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "python"))
import pinocchio_arms as P  # noqa: E402
import urdf_arms  # noqa: E402

ROUTE = "pinocchio_python_aba"


@dataclass(frozen=True)
class BenchArm:
    label: str
    urdf: str | None = None  # under example-robot-data's robots/; None: the DH UR10
    tip: str | None = None


ARMS = {
    "ur10": BenchArm("UR10, DH table (built-in)"),
    "ur5": BenchArm("UR5, URDF", "ur_description/urdf/ur5_robot.urdf"),
    "panda": BenchArm("Panda, URDF, 7 joints", "panda_description/urdf/panda.urdf", "panda_link8"),
}


def model_of(arm: BenchArm) -> pin.Model:
    if arm.urdf is None:
        return P.arm("ur10").model
    return urdf_arms.reduced_model(arm.urdf, urdf_arms.chain_joints(arm.urdf, arm.tip))


def benchmark_state(dof: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ of benches/dynamics.rs."""
    i = np.arange(dof, dtype=float)
    return 0.3 + 0.2 * i, 0.5 - 0.1 * i, 1.0 - 0.3 * i


def joined(values: np.ndarray) -> str:
    return ",".join(repr(float(v)) for v in values)


def export(name: str, directory: Path) -> None:
    arm = ARMS[name]
    model = model_of(arm)
    directory.mkdir(parents=True, exist_ok=True)
    model_path = directory / "model.txt"
    model.saveToText(str(model_path))
    reloaded = pin.Model()
    reloaded.loadFromText(str(model_path))
    if reloaded != model:
        raise SystemExit(f"{model_path}: the reloaded model differs from the one saved")

    q, qd, qdd = benchmark_state(model.nv)
    config = urdf_arms.pin_configuration(model, q)
    tau = pin.rnea(model, model.createData(), config, qd, qdd)
    ours = ["--arm", str(urdf_arms.urdf_path(arm.urdf))] if arm.urdf is not None else []
    if arm.tip is not None:
        ours += ["--tip", arm.tip]
    state = {
        "CONFIG": joined(config),  # Pinocchio's configuration of q
        "Q": joined(q),
        "QD": joined(qd),
        "TAU": joined(tau),
        "TAU_ROBOFMU": joined(tau + model.damping * qd),
        "QDD": joined(qdd),
    }
    lines = [f"{k}={shlex.quote(v)}" for k, v in state.items()]
    lines.append(f"ROBOFMU_ARM=({' '.join(shlex.quote(a) for a in ours)})")  # a Bash array
    (directory / "state.env").write_text("\n".join(lines) + "\n")


def vector(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split(",")])


def time_python_aba(model_path: Path, q, qd, tau, iterations: int, repeats: int) -> None:
    model = pin.Model()
    model.loadFromText(str(model_path))
    if (q.size, qd.size, tau.size) != (model.nq, model.nv, model.nv):
        raise SystemExit(f"{model_path}: --q needs {model.nq} values, --qd and --tau {model.nv}")
    data, aba = model.createData(), pin.aba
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
    export_parser = commands.add_parser("export", help="write model.txt and state.env into DIR")
    export_parser.add_argument("arm", choices=ARMS)
    export_parser.add_argument("directory", type=Path)
    time_parser = commands.add_parser("time", help="time pin.aba called from Python")
    time_parser.add_argument("model", type=Path)
    for flag in ("--q", "--qd", "--tau"):
        time_parser.add_argument(flag, type=vector, required=True)
    time_parser.add_argument("--iterations", type=int, default=1000)
    time_parser.add_argument("--repeats", type=int, default=201)
    args = parser.parse_args()
    if args.command == "export":
        export(args.arm, args.directory)
    else:
        if args.iterations < 1 or args.repeats < 1:
            parser.error("--iterations and --repeats must be positive")
        time_python_aba(args.model, args.q, args.qd, args.tau, args.iterations, args.repeats)


if __name__ == "__main__":
    main()
