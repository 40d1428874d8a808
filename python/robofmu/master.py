"""A small FMI 2.0 co-simulation master over fmpy's ``FMU2Slave``.

``run_closed_loop`` couples ``<arm>_trajectory`` → ``<arm>_<law>`` → ``<arm>_plant`` by
variable *name* (value references are read from each modelDescription, never assumed)
and records every communication point t_k = k·h, k = 0 … n, t = 0 and t = T included.
``System`` does the same for any set of FMUs that connect by name (ours or others').

Two schedules:

``"spec"`` (the master of docs/interface.md, what the native simulator does), at each t_k:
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

Where the FMUs are: ``fmu_dir`` arguments, else ``$ROBOFMU_FMU_DIR``, else ``fmus/`` of the
current directory (what ``robofmu build`` writes). Which arms and laws there are is read
from the FMUs (``catalogue``); nothing here runs cargo or any other program.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import hashlib
import json
import math
import os
import shutil
import socket
import tempfile
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy import platform as fmpy_platform
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import ModelDescription

# Where the FMUs are when no ``fmu_dir`` is given: ``$ROBOFMU_FMU_DIR``, else ``fmus`` in
# the current directory (what ``robofmu build`` writes in a checkout of the repository).
FMU_DIR = Path(os.environ.get("ROBOFMU_FMU_DIR", "fmus"))
# What each FMU of robofmu carries in resources/ about itself (src/fmu/package.rs).
CATALOGUE_RESOURCE = "resources/robofmu.json"


@dataclass(frozen=True)
class Catalogue:
    """The arms (name → joint count) and laws (in the registry's order) of the FMUs in a
    folder, read from the FMUs themselves (their ``resources/robofmu.json``)."""

    arms: dict[str, int]
    laws: tuple[str, ...]


def fmu_entry(path: Path) -> dict | None:
    """What a robofmu FMU says about itself (kind, arm, joints, law, the laws), or None for
    an FMU that is not one of ours."""
    try:
        with zipfile.ZipFile(path) as archive:
            return json.loads(archive.read(CATALOGUE_RESOURCE))
    except (KeyError, OSError, ValueError, zipfile.BadZipFile):
        return None


@functools.cache
def _catalogue(folder: Path) -> Catalogue:
    arms: dict[str, int] = {}
    laws: tuple[str, ...] = ()
    for path in sorted(folder.glob("*_plant.fmu")):
        entry = fmu_entry(path)
        if entry is None or entry.get("kind") != "plant":
            continue
        arms[entry["arm"]] = int(entry["joints"])
        laws = laws or tuple(entry["laws"])
    # In the order of the file names: the built-in arms' is the registry's (rr, scara, ur10).
    return Catalogue(arms, laws)


def catalogue(fmu_dir: Path | None = None) -> Catalogue:
    """The arms and laws of the FMUs in ``fmu_dir`` (default ``FMU_DIR``); empty when the
    folder holds none of ours. Read once per folder and process."""
    return _catalogue(Path(fmu_dir or FMU_DIR).resolve())


def __getattr__(name: str):
    """``ARMS`` (arm → joint count) and ``LAWS`` of the FMUs in ``FMU_DIR``, read from them
    when first asked for (importing this module reads nothing)."""
    if name == "ARMS":
        return catalogue().arms
    if name == "LAWS":
        return catalogue().laws
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


BUILD_HINT = "run `cargo run --release --bin robofmu -- build` to build the FMUs into fmus/"

_EXTRACTED: dict[tuple[str, str], tuple[Path, ModelDescription]] = {}
_EXTRACT_ROOT: Path | None = None


EXTRACT_PREFIX = "robofmu_fmus_"
# A temp folder may be shared by machines or containers (PID namespaces): a folder is only
# judged by the processes of the host that made it.
_HOST_TAG = hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def remove_stale_extract_roots(parent: Path | None = None) -> list[Path]:
    """Remove this host's extract folders (``robofmu_fmus_<pid>.<host tag>_*``) whose
    process is gone.

    A process ended by a signal (a Dask worker closed by its nanny or killed, a timed-out
    test) skips ``atexit``, so its folder stays behind: tens of megabytes per FMU set, and a
    long study's workers can leave gigabytes. Every new extract root sweeps them. Returns
    the folders removed."""
    parent = Path(parent or tempfile.gettempdir())
    removed = []
    for folder in parent.glob(f"{EXTRACT_PREFIX}*.{_HOST_TAG}_*"):
        pid_text = folder.name[len(EXTRACT_PREFIX) :].split(".", 1)[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid() or _process_alive(int(pid_text)):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        removed.append(folder)
    return removed


def extract_root() -> Path:
    """This process' folder of unzipped FMUs (made on first use, removed at exit; folders of
    processes that died without their exit handlers are swept when a new one is made)."""
    global _EXTRACT_ROOT
    if _EXTRACT_ROOT is None:
        remove_stale_extract_roots()
        _EXTRACT_ROOT = Path(tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}.{_HOST_TAG}_"))
        atexit.register(shutil.rmtree, _EXTRACT_ROOT, True)
    return _EXTRACT_ROOT


def step_count(duration: float, step: float) -> int:
    """The number of communication steps of ``step`` in ``duration``, or a ValueError saying
    which of the two is wrong (both finite and > 0, ``duration`` a whole number of steps)."""
    for name, value in (("step", step), ("duration", duration)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    steps = round(duration / step)
    if steps < 1 or abs(steps * step - duration) > 1e-9 * duration:
        raise ValueError(f"duration {duration!r} must be a positive whole number of steps of {step!r}")
    return steps


def fmu_path(model_identifier: str, fmu_dir: Path = FMU_DIR) -> Path:
    """The .fmu of ``model_identifier``; a missing FMU is a failure with the build hint."""
    path = Path(fmu_dir) / f"{model_identifier}.fmu"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: {BUILD_HINT}")
    return path


_DIGESTS: dict[tuple[str, int, int], str] = {}


def content_digest(path: Path) -> str:
    """The first 16 hex digits of the SHA-256 of ``path``, hashed again only when its
    size or modification time changed (an FMU of two libraries is megabytes: hashing it
    on every run of a study cost milliseconds per FMU)."""
    stat = os.stat(path)
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    return _DIGESTS[key]


def _this_platform_only(member: str) -> bool:
    """Unzip every member but other platforms' binaries (an FMU of ours is 12 MB of win64
    DLL beside a 7 MB linux64 library: 63 % of the disk an unzipped FMU took)."""
    return not member.startswith("binaries/") or member.startswith(f"binaries/{fmpy_platform}/")


def unpacked(path: Path) -> tuple[Path, ModelDescription]:
    """(unzip directory, model description) of ``path``, extracted once per content hash."""
    digest = content_digest(path)
    key = (str(path), digest)
    if key not in _EXTRACTED:
        target = extract_root() / f"{Path(path).stem}-{digest}"
        if target.exists():
            shutil.rmtree(target)
        extract(str(path), unzipdir=str(target), include=_this_platform_only)
        _EXTRACTED[key] = (target, read_model_description(str(path)))
    return _EXTRACTED[key]


LOG_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")


def _log_line(instance_name: bytes, status: int, message: bytes) -> str:
    label = LOG_LABELS[status] if 0 <= status < len(LOG_LABELS) else str(status)
    # robofmu's FMUs hand the logger a printf-ready string, every `%` doubled (docs/interface.md,
    # "Messages"); no C proxy formats it here, so undo the doubling.
    text = message.decode("utf-8", "replace").replace("%%", "%")
    return f"[{label}] {instance_name.decode('utf-8', 'replace')}: {text}"


def collecting_callbacks(log: list[str] | None) -> fmi2CallbackFunctions:
    """FMI callbacks of this instance's own: the logger appends "[STATUS] instance: message"
    to ``log``, or prints that line when ``log`` is None.

    Never fmpy's default callbacks: their logger goes through fmpy's native proxy, which
    keeps the Python logger of the latest proxied callbacks in one process-wide pointer
    (FMPy 0.3.32, `fmpy/logging`). After any `simulate_fmu(..., logger=f)` has returned,
    that pointer names a freed ctypes thunk, and the next message of an FMU instantiated
    with the defaults crashes the process (tests/python/test_fmu_closed_loop.py reproduces
    it). The callbacks made here hold their logger for the Unit's lifetime."""

    def logger(_component, instance_name, status, _category, message):
        line = _log_line(instance_name, status, message)
        if log is None:
            print(line, flush=True)
        else:
            log.append(line)

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


class Unit:
    """One FMU instance with name-based access to its variables. With ``log``, the FMU's
    logger messages go into that list (see ``collecting_callbacks``); otherwise they are
    printed."""

    def __init__(self, path: Path, instance_name: str, log: list[str] | None = None):
        self.callbacks = collecting_callbacks(log)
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
        # fmi2Terminate is allowed only after initialization (FMI 2.0 §4.2.4's state
        # machine): close() calls it only then, so that a start value or an
        # exitInitializationMode that failed is the error the caller sees.
        self.initialized = False

    def enter_initialization(self):
        self.slave.enterInitializationMode()

    def exit_initialization(self):
        self.slave.exitInitializationMode()
        self.initialized = True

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
        self.slave.instantiate(callbacks=self.callbacks)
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
        """fmi2Terminate (when initialized) and fmi2FreeInstance. An instance that an
        earlier call left in the error state refuses fmi2Terminate: that refusal is a
        warning, not an exception, so that it neither keeps the instance from being freed
        nor masks the error that made the caller close it."""
        if not self.instantiated:
            return
        try:
            if self.initialized:
                self.slave.terminate()
        except Exception as error:  # noqa: BLE001 - reported, and the instance is freed
            warnings.warn(f"{self.md.modelName}: fmi2Terminate refused while closing: {error}", stacklevel=2)
        finally:
            self.slave.freeInstance()
            self.instantiated = False
            self.initialized = False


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
    """RMSE of docs/conventions.md over all communication points, summed in increasing k
    like the native MetricsAccumulator: per-joint and aggregate RMSE, max |tau|,
    chattering = mean |Δτ| per joint, averaged over joints (``chattering``, the tables'
    measure) and on the worst joint (``chattering_worst_joint``, the bar's). ``np.cumsum`` adds strictly in order (unlike ``np.sum``'s
    pairwise sums), so these are the native accumulator's bits."""
    e = q_ref - q
    samples = len(e)
    squared = np.cumsum(e * e, axis=0)[-1]
    rmse_joint = np.sqrt(squared / samples)
    mean_square = float(np.cumsum(squared / samples)[-1])
    if len(tau) > 1:
        change = np.cumsum(np.abs(np.diff(tau, axis=0)), axis=0)[-1]
    else:
        change = np.zeros(e.shape[1])
    chattering_joint = change / max(samples - 1, 1)
    chattering = float(np.cumsum(chattering_joint)[-1])
    return {
        "rmse": math.sqrt(mean_square / e.shape[1]),
        "rmse_joint": rmse_joint,
        "max_abs_tau_joint": np.max(np.abs(tau), axis=0),
        "max_abs_tau": float(np.max(np.abs(tau))),
        "chattering_joint": chattering_joint,
        "chattering": chattering / e.shape[1],
        "chattering_worst_joint": float(np.max(chattering_joint)),
    }


class ClosedLoop:
    """Trajectory, controller and plant FMUs of one arm × law, wired by name."""

    def __init__(
        self,
        arm: str,
        law: str,
        fmu_dir: Path = FMU_DIR,
        suffix: str = "",
        paths: dict[str, Path] | None = None,
        log: list[str] | None = None,
    ):
        """``paths`` ({"trajectory": …, "controller": …, "plant": …}) overrides
        ``fmu_dir``/<model identifier>.fmu; ``log`` collects the FMUs' logger messages."""
        self.arm, self.law = arm, law
        paths = paths or {
            "trajectory": fmu_path(f"{arm}_trajectory", fmu_dir),
            "controller": fmu_path(f"{arm}_{law}", fmu_dir),
            "plant": fmu_path(f"{arm}_plant", fmu_dir),
        }
        self.trajectory = Unit(paths["trajectory"], f"trajectory{suffix}", log)
        self.controller = Unit(paths["controller"], f"controller{suffix}", log)
        self.plant = Unit(paths["plant"], f"plant{suffix}", log)
        # The joint count as the plant declares it: one input tau[i] per joint.
        self.n = n = sum(name.startswith("tau[") for name in self.plant.variables)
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
        steps = step_count(duration, step)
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
            unit.enter_initialization()
        for unit in self.units:
            unit.exit_initialization()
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
            unit.enter_initialization()
        get_all()  # slave_simulator::setup reads the outputs after entering init mode
        for _ in range(len(self.units)):
            set_all()
            get_all()
            transfer()
        set_all()
        for unit in self.units:
            unit.exit_initialization()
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


def connections_by_name(descriptions: dict[str, ModelDescription]) -> set[tuple[str, str, str, str]]:
    """(producer, output, consumer, input) of every connection ``System`` makes among FMUs
    with these model descriptions (instance name → description), without loading them:
    each Real input to the one other FMU's Real output of the same name."""
    producers: dict[str, str] = {}
    for name, md in descriptions.items():
        for v in md.modelVariables:
            if v.causality == "output" and v.type == "Real":
                if v.name in producers:
                    raise ValueError(f"output {v.name!r} is declared by both {producers[v.name]} and {name}: connect by name is ambiguous")
                producers[v.name] = name
    return {
        (producers[v.name], v.name, name, v.name)
        for name, md in descriptions.items()
        for v in md.modelVariables
        if v.causality == "input" and v.type == "Real" and producers.get(v.name, name) != name
    }


class System:
    """Any FMUs that connect by name, run under the ``"spec"`` schedule.

    An output connects to every input of another FMU that has the same name (``tau[1]``
    of a controller to ``tau[1]`` of a plant); an input nobody feeds keeps its start value.
    At each t_k the FMUs are visited in an order where every FMU whose outputs depend on
    its inputs (direct feedthrough, from ``<ModelStructure>``) comes after the FMUs that
    feed it: each one gets its connected inputs set, then its outputs read. FMUs without
    feedthrough get their inputs after that pass, then every FMU steps from t_k to t_k+1.
    For trajectory → controller → plant this is exactly ``ClosedLoop``'s ``"spec"``
    schedule (same calls, same order, same bits). An algebraic loop (a cycle through
    direct-feedthrough FMUs) is refused.

    ``units`` maps an instance name to a ``.fmu`` path; ``run`` takes start values per
    instance name and returns every output of every FMU at every communication point.
    """

    def __init__(self, units: dict[str, Path], log: list[str] | None = None):
        """``log`` collects the FMUs' logger messages (see ``collecting_callbacks``)."""
        if not units:
            raise ValueError("System needs at least one FMU")
        self.units = {name: Unit(path, name, log) for name, path in units.items()}
        producers: dict[str, str] = {}
        for name, unit in self.units.items():
            for out in unit.outputs():
                if unit.variables[out].type != "Real":
                    continue
                if out in producers:
                    raise ValueError(f"output {out!r} is declared by both {producers[out]} and {name}: connect by name is ambiguous")
                producers[out] = name
        self.output_ports = {
            name: RealPort(unit, [o for o in unit.outputs() if unit.variables[o].type == "Real"]) for name, unit in self.units.items()
        }
        # Connections: (consumer, [input names], [(producer, output index)]).
        self.input_ports: dict[str, RealPort] = {}
        self.sources: dict[str, list[tuple[str, int]]] = {}
        for name, unit in self.units.items():
            inputs = [
                v.name
                for v in unit.md.modelVariables
                if v.causality == "input" and v.type == "Real" and producers.get(v.name, name) != name
            ]
            if inputs:
                self.input_ports[name] = RealPort(unit, inputs)
                self.sources[name] = [
                    (producers[i], self.output_ports[producers[i]].names.index(i)) for i in inputs
                ]
        self.feedthrough = {name: self._has_feedthrough(unit) for name, unit in self.units.items()}
        self.order = self._evaluation_order()

    def connections(self) -> set[tuple[str, str, str, str]]:
        """(producer, output, consumer, input) of every connection made by name."""
        return {
            (producer, self.output_ports[producer].names[j], consumer, name)
            for consumer, port in self.input_ports.items()
            for name, (producer, j) in zip(port.names, self.sources[consumer])
        }

    @staticmethod
    def _has_feedthrough(unit: Unit) -> bool:
        inputs = {v.name for v in unit.md.modelVariables if v.causality == "input"}
        if not inputs:
            return False
        for out in unit.md.outputs:
            if out.dependencies is None:  # not declared: depends on everything
                return True
            if any(dep.name in inputs for dep in out.dependencies):
                return True
        return False

    def _evaluation_order(self) -> list[str]:
        order, visiting, done = [], set(), set()

        def visit(name: str):
            if name in done:
                return
            if name in visiting:
                raise ValueError(f"algebraic loop through {name}: direct-feedthrough FMUs feed each other")
            visiting.add(name)
            if self.feedthrough[name]:
                for producer, _ in self.sources.get(name, []):
                    visit(producer)
            visiting.discard(name)
            done.add(name)
            order.append(name)

        # Without feedthrough first, in declaration order, so that a loop of
        # plant, trajectory, controller visits them as ClosedLoop does.
        for name in sorted(self.units, key=lambda n: self.feedthrough[n]):
            visit(name)
        return order

    def close(self):
        for unit in self.units.values():
            unit.close()

    def _set_inputs(self, name: str, values: dict[str, np.ndarray]):
        port = self.input_ports.get(name)
        if port is not None:
            port.set([values[p][j] for p, j in self.sources[name]])

    def run(self, duration: float, step: float = 1e-3, start_values: dict[str, dict] | None = None) -> dict:
        """``{"time": t, instance: {output: array over t}}`` for every Real output."""
        steps = step_count(duration, step)
        start_values = start_values or {}
        unknown = set(start_values) - set(self.units)
        if unknown:
            raise KeyError(f"start values for unknown FMU instance(s) {sorted(unknown)}")
        for name, unit in self.units.items():
            unit.instantiate(start_values.get(name), stop_time=None)
        for unit in self.units.values():
            unit.enter_initialization()
        for unit in self.units.values():
            unit.exit_initialization()
        records = {name: np.empty((steps + 1, port.n)) for name, port in self.output_ports.items()}
        time = np.empty(steps + 1)
        values: dict[str, np.ndarray] = {}
        passive = [name for name in self.units if not self.feedthrough[name]]
        slaves = [unit.slave for unit in self.units.values()]
        for k in range(steps + 1):
            t = k * step
            time[k] = t
            for name in self.order:
                if self.feedthrough[name]:
                    self._set_inputs(name, values)
                values[name] = self.output_ports[name].get()
                records[name][k] = values[name]
            if k < steps:
                for name in passive:
                    self._set_inputs(name, values)
                for slave in slaves:
                    slave.doStep(t, step)
        result: dict = {"time": time}
        for name, port in self.output_ports.items():
            result[name] = {out: records[name][:, j].copy() for j, out in enumerate(port.names)}
        return result
