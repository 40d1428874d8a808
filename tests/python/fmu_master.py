"""A small FMI 2.0 co-simulation master over fmpy's ``FMU2Slave`` (SPEC.md §3, §4).

``run_closed_loop`` couples ``<arm>_trajectory`` → ``<arm>_<law>`` → ``<arm>_plant`` by
variable *name* (value references are read from each modelDescription, never assumed)
and records every communication point t_k = k·h, k = 0 … n, t = 0 and t = T included.

Two schedules:

``"spec"`` (SPEC.md §4, what the native simulator does), at each t_k:
    read plant q, qd and trajectory q_ref, qd_ref, qdd_ref → set the controller inputs →
    read the controller's tau (direct feedthrough) and diagnostics → record → set plant
    tau → fmi2DoStep(t_k, h) on every FMU (for k < n).

``"libcosim"``: the call sequence of OSP libcosim's fixed-step algorithm, reproduced call
for call so that ``test_fmu_libcosim.py`` compares like with like: every FMU caches its
outputs after each call phase and connections are transferred *after* all FMUs stepped.
So the plant's tau over [t_k, t_k+1] is the controller output read after the controller's
own step to t_k, i.e. evaluated with the inputs the controller held during [t_k-1, t_k]
(one step of measurement delay). Initialization: enter initialization mode, then N
iterations (N = 3 FMUs) of set-inputs / get-outputs / transfer, then exit initialization,
get outputs, transfer. Times are libcosim's: integer nanoseconds, t_k = k·h_ns / 1e9 and
the step size (t_k+1 − t_k) in double, as its ``to_double_duration`` computes them.

Speed: each FMU gets one fmi2GetReal and at most one fmi2SetReal per step on preallocated
ctypes arrays (fmpy's checked function pointers, so any status above warning raises).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

REPO_ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = REPO_ROOT / "fmus"
ARMS = {"rr": 2, "scara": 4, "ur10": 6}
LAWS = (
    "inverse_dynamics",
    "fbl",
    "rfbl",
    "arfbl",
    "marfbl",
    "smc",
    "smc_erl",
    "smc_merl",
    "asmc",
)
BUILD_HINT = "run `cargo run --release --bin robofmu -- build` to build the FMUs into fmus/"

_EXTRACT_ROOT = Path(tempfile.mkdtemp(prefix="robofmu_fmus_"))
_EXTRACTED: dict[tuple[str, str], tuple[Path, object]] = {}


def fmu_path(model_identifier: str, fmu_dir: Path = FMU_DIR) -> Path:
    """The .fmu of ``model_identifier``; a missing FMU is a failure with the build hint."""
    path = Path(fmu_dir) / f"{model_identifier}.fmu"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: {BUILD_HINT}")
    return path


def unpacked(path: Path) -> tuple[Path, object]:
    """(unzip directory, model description) of ``path``, extracted once per content hash."""
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    key = (str(path), digest)
    if key not in _EXTRACTED:
        target = _EXTRACT_ROOT / f"{Path(path).stem}-{digest}"
        if target.exists():
            shutil.rmtree(target)
        extract(str(path), unzipdir=str(target))
        _EXTRACTED[key] = (target, read_model_description(str(path)))
    return _EXTRACTED[key]


class Unit:
    """One FMU instance with name-based access to its variables."""

    def __init__(self, path: Path, instance_name: str):
        self.path = Path(path)
        self.unzipdir, self.md = unpacked(self.path)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=str(self.unzipdir),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.instantiated = False

    def vr(self, name: str) -> int:
        try:
            return self.variables[name].valueReference
        except KeyError:
            raise KeyError(f"{self.md.modelName} declares no variable {name!r}") from None

    def vector_names(self, base: str, n: int) -> list[str]:
        return [f"{base}[{i}]" for i in range(1, n + 1)]

    def outputs(self) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    def instantiate(self, start_values: dict[str, float] | None = None, stop_time: float | None = None):
        """Instantiate, set start values (by declared type), setupExperiment; the caller
        then enters and exits initialization mode."""
        self.slave.instantiate()
        self.instantiated = True
        for name, value in (start_values or {}).items():
            var = self.vr_var(name)
            if var.type == "Real":
                self.slave.setReal([var.valueReference], [float(value)])
            elif var.type in ("Integer", "Enumeration"):
                self.slave.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean([var.valueReference], [bool(value)])
            else:
                self.slave.setString([var.valueReference], [str(value)])
        self.slave.setupExperiment(startTime=0.0, stopTime=stop_time)

    def vr_var(self, name: str):
        if name not in self.variables:
            raise KeyError(f"{self.md.modelName} declares no variable {name!r} (start value)")
        return self.variables[name]

    def close(self):
        if self.instantiated:
            try:
                self.slave.terminate()
            finally:
                self.slave.freeInstance()
            self.instantiated = False


SCENARIO_PARAMS = REPO_ROOT / "target/release/examples/scenario_params"
# The disturbance table of each arm (src/scenarios.rs) and its rows by disturbance_kind.
TABLES = {"rr": "5_3", "scara": "5_6", "ur10": "5_10"}
# A law of each table (any: every cell of a row has the same plant).
TABLE_LAW = {"rr": "fbl", "scara": "fbl", "ur10": "rfbl"}
ROWS = {0: "none", 1: "constant", 2: "sinusoidal"}


def scenario(name: str, seed: int | None = None) -> dict:
    """A scenario of src/scenarios.rs by its stable name (`rr.5_3.constant.fbl`), as
    `{"plant": start values, "controller": overrides}`, from `examples/scenario_params.rs`
    (built on first use): the one source of the scenario definitions."""
    if not SCENARIO_PARAMS.is_file():
        subprocess.run(
            [os.environ.get("CARGO", "cargo"), "build", "--quiet", "--release", "--example", "scenario_params"],
            cwd=REPO_ROOT,
            check=True,
        )
    args = [str(SCENARIO_PARAMS), name] + ([str(seed)] if seed is not None else [])
    out = subprocess.run(args, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def plant_params(arm: str, disturbance_kind: int, seed: int | None = None) -> dict:
    """The plant start values of the tables' uncertain plant of `arm` (src/scenarios.rs:
    seeded perturbation, payload, friction, per-joint scaled disturbance) with the
    disturbance of `disturbance_kind` (0 none, 1 constant, 2 sinusoidal)."""
    name = f"{arm}.{TABLES[arm]}.{ROWS[disturbance_kind]}.{TABLE_LAW[arm]}"
    return scenario(name, seed)["plant"]


class RealPort:
    """A fixed block of Real value references with a preallocated value buffer."""

    def __init__(self, unit: Unit, names: list[str]):
        self.unit = unit
        self.names = names
        self.n = len(names)
        self.vrs = (ctypes.c_uint * self.n)(*[unit.vr(name) for name in names])
        self.buffer = (ctypes.c_double * self.n)()
        self.array = np.ctypeslib.as_array(self.buffer)

    def get(self) -> np.ndarray:
        s = self.unit.slave
        s.fmi2GetReal(s.component, self.vrs, self.n, self.buffer)
        return self.array

    def set(self, values) -> None:
        self.array[:] = values
        s = self.unit.slave
        s.fmi2SetReal(s.component, self.vrs, self.n, self.buffer)


@dataclass
class ClosedLoopResult:
    arm: str
    law: str
    schedule: str
    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    tau: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def metrics(self) -> dict:
        return metrics(self.q_ref, self.q, self.tau)


def metrics(q_ref: np.ndarray, q: np.ndarray, tau: np.ndarray) -> dict:
    """SPEC.md §3 over all communication points, summed in increasing k like the native
    MetricsAccumulator: per-joint and aggregate RMSE, max |tau|, chattering = mean |Δτ|."""
    e = q_ref - q
    samples = len(e)
    squared = np.zeros(e.shape[1])
    for row in e:  # sequential sums: same order (and bits) as the native accumulator
        squared += row * row
    rmse_joint = np.sqrt(squared / samples)
    mean_square = 0.0
    for s in squared:
        mean_square += s / samples
    change = np.zeros(e.shape[1])
    for k in range(1, len(tau)):
        change += np.abs(tau[k] - tau[k - 1])
    chattering_joint = change / max(samples - 1, 1)
    chattering = 0.0
    for c in chattering_joint:
        chattering += c
    return {
        "rmse": math.sqrt(mean_square / e.shape[1]),
        "rmse_joint": rmse_joint,
        "max_abs_tau_joint": np.max(np.abs(tau), axis=0),
        "max_abs_tau": float(np.max(np.abs(tau))),
        "chattering_joint": chattering_joint,
        "chattering": chattering / e.shape[1],
    }


class ClosedLoop:
    """Trajectory, controller and plant FMUs of one arm × law, wired by name."""

    def __init__(self, arm: str, law: str, fmu_dir: Path = FMU_DIR, suffix: str = ""):
        self.arm, self.law, self.n = arm, law, ARMS[arm]
        n = self.n
        self.trajectory = Unit(fmu_path(f"{arm}_trajectory", fmu_dir), f"trajectory{suffix}")
        self.controller = Unit(fmu_path(f"{arm}_{law}", fmu_dir), f"controller{suffix}")
        self.plant = Unit(fmu_path(f"{arm}_plant", fmu_dir), f"plant{suffix}")
        names = lambda base: [f"{base}[{i}]" for i in range(1, n + 1)]  # noqa: E731
        self.plant_out = RealPort(self.plant, names("q") + names("qd"))
        self.plant_in = RealPort(self.plant, names("tau"))
        self.traj_out = RealPort(self.trajectory, names("q_ref") + names("qd_ref") + names("qdd_ref"))
        self.ctrl_in = RealPort(
            self.controller,
            names("q") + names("qd") + names("q_ref") + names("qd_ref") + names("qdd_ref"),
        )
        # tau first, then every other output the controller declares (diagnostics).
        self.diagnostic_names = [o for o in self.controller.outputs() if o not in names("tau")]
        self.ctrl_out = RealPort(
            self.controller,
            names("tau") + [o for o in self.diagnostic_names if self.controller.variables[o].type == "Real"],
        )
        self.diagnostic_names = self.ctrl_out.names[n:]
        self.units = (self.plant, self.trajectory, self.controller)

    def close(self):
        for unit in self.units:
            unit.close()

    def run(
        self,
        duration: float,
        step: float = 1e-3,
        plant_params: dict | None = None,
        controller_params: dict | None = None,
        trajectory_params: dict | None = None,
        schedule: str = "spec",
    ) -> ClosedLoopResult:
        steps = round(duration / step)
        if abs(steps * step - duration) > 1e-9 * duration:
            raise ValueError("duration must be an integer multiple of step")
        self.plant.instantiate(plant_params, stop_time=None)
        self.trajectory.instantiate(trajectory_params, stop_time=None)
        self.controller.instantiate(controller_params, stop_time=None)
        if schedule == "spec":
            return self._run_spec(steps, step)
        if schedule == "libcosim":
            return self._run_libcosim(steps, step)
        raise ValueError(f"unknown schedule {schedule!r}")

    def _record_arrays(self, steps: int):
        n, m = self.n, steps + 1
        return (
            np.empty(m),
            np.empty((m, n)),
            np.empty((m, n)),
            np.empty((m, n)),
            np.empty((m, n)),
            np.empty((m, len(self.diagnostic_names))),
        )

    def _result(self, schedule, time, q, qd, q_ref, tau, diag) -> ClosedLoopResult:
        return ClosedLoopResult(
            self.arm,
            self.law,
            schedule,
            time,
            q,
            qd,
            q_ref,
            tau,
            {name: diag[:, j].copy() for j, name in enumerate(self.diagnostic_names)},
        )

    def _run_spec(self, steps: int, h: float) -> ClosedLoopResult:
        n = self.n
        for unit in self.units:
            unit.slave.enterInitializationMode()
        for unit in self.units:
            unit.slave.exitInitializationMode()
        time, q, qd, q_ref, tau, diag = self._record_arrays(steps)
        ctrl_inputs = np.empty(5 * n)
        plant, traj, ctrl = self.plant.slave, self.trajectory.slave, self.controller.slave
        for k in range(steps + 1):
            t = k * h  # never accumulated: the native simulator's times, bit for bit
            y = self.plant_out.get()
            r = self.traj_out.get()
            ctrl_inputs[: 2 * n] = y
            ctrl_inputs[2 * n :] = r
            time[k] = t
            q[k] = y[:n]
            qd[k] = y[n:]
            q_ref[k] = r[:n]
            self.ctrl_in.set(ctrl_inputs)
            u = self.ctrl_out.get()
            tau[k] = u[:n]
            diag[k] = u[n:]
            if k < steps:
                self.plant_in.set(u[:n])
                plant.doStep(t, h)
                traj.doStep(t, h)
                ctrl.doStep(t, h)
        return self._result("spec", time, q, qd, q_ref, tau, diag)

    def _run_libcosim(self, steps: int, h: float) -> ClosedLoopResult:
        n = self.n
        h_ns = round(h * 1e9)
        # Output caches as libcosim keeps them; pending inputs are set before each phase.
        cache_plant = np.zeros(2 * n)
        cache_traj = np.zeros(3 * n)
        cache_ctrl = np.zeros(n + len(self.diagnostic_names))
        # Connected inputs start at their start values (the modelDescription's).
        pending_ctrl = np.array([self.controller.variables[v].start or 0.0 for v in self.ctrl_in.names], float)
        pending_plant = np.array([self.plant.variables[v].start or 0.0 for v in self.plant_in.names], float)

        def get_all():
            cache_plant[:] = self.plant_out.get()
            cache_traj[:] = self.traj_out.get()
            cache_ctrl[:] = self.ctrl_out.get()

        def set_all():
            self.plant_in.set(pending_plant)
            self.ctrl_in.set(pending_ctrl)

        def transfer():
            pending_ctrl[: 2 * n] = cache_plant
            pending_ctrl[2 * n :] = cache_traj
            pending_plant[:] = cache_ctrl[:n]

        for unit in self.units:
            unit.slave.enterInitializationMode()
        get_all()  # slave_simulator::setup reads the outputs after entering init mode
        for _ in range(len(self.units)):
            set_all()
            get_all()
            transfer()
        set_all()
        for unit in self.units:
            unit.slave.exitInitializationMode()
        get_all()
        transfer()
        time, q, qd, q_ref, tau, diag = self._record_arrays(steps)

        def record(k, t):
            time[k] = t
            q[k] = cache_plant[:n]
            qd[k] = cache_plant[n:]
            q_ref[k] = cache_traj[:n]
            tau[k] = cache_ctrl[:n]  # what the plant gets for [t_k, t_k+1] (after transfer)
            diag[k] = cache_ctrl[n:]

        record(0, 0.0)
        for k in range(steps):
            t = (k * h_ns) / 1e9
            dt = ((k + 1) * h_ns) / 1e9 - t
            set_all()
            for unit in self.units:
                unit.slave.doStep(t, dt)
            get_all()
            transfer()
            record(k + 1, ((k + 1) * h_ns) / 1e9)
        return self._result("libcosim", time, q, qd, q_ref, tau, diag)


def run_closed_loop(
    arm: str,
    law: str,
    duration: float,
    step: float = 1e-3,
    plant_params: dict | None = None,
    controller_params: dict | None = None,
    trajectory_params: dict | None = None,
    schedule: str = "spec",
    fmu_dir: Path = FMU_DIR,
) -> ClosedLoopResult:
    """One closed loop from fresh instances; they are freed before returning."""
    loop = ClosedLoop(arm, law, fmu_dir)
    try:
        return loop.run(duration, step, plant_params, controller_params, trajectory_params, schedule)
    finally:
        loop.close()
