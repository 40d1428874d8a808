"""Reading robofmu's SSP packages (fmus/ssp/<arm>_<law>.ssp) and replaying, with our own
fmpy-based master, the exchange of each SSP importer, so that the importer's run can be
compared like with like (tests/python/test_ssp_packages.py).

fmpy 0.3.32 `fmpy.ssp.simulate_ssp` (fmpy/ssp/simulation.py), replayed by
`replay_fmpy_ssp`:
* components in SSD order (trajectory, controller, plant): instantiate, setupExperiment,
  set the parameter set's values, enter and exit initialization, each in turn; no input
  is set during initialization;
* every connector value starts at 0.0; at each step, for each component in order: set
  its inputs from the connector values, fmi2DoStep(time, h), read its outputs; only after
  all components stepped are the connections applied (a Jacobi exchange: the plant
  integrates [t_k, t_k+1] with the τ the controller computed after its step to t_k, from
  the plant state of t_k-1; the first step has τ = 0 and the controller's first output
  comes from all-zero inputs);
* time is accumulated, `time += h`, and the loop runs `while time < stop_time`: 10 s at
  1 ms accumulate to 9.99999999999983 s, so it takes 10 001 steps;
* a result row holds the time at the *start* of the step and the values *after* it.

libcosim's exchange (also Jacobi, with initialization iterations and integer-nanosecond
time) is `robofmu.master.ClosedLoop(..., schedule="libcosim")`, unchanged.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from lxml import etree
from robofmu.master import BUILD_HINT, FMU_DIR, ClosedLoop, content_digest, extract_root

SSP_DIR = FMU_DIR / "ssp"
SETS = ("nominal", "perturbed", "constant_disturbance", "time_varying_disturbance")
COMPONENTS = ("trajectory", "controller", "plant")
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
}


def ssp_path(arm: str, law: str, ssp_dir: Path = SSP_DIR) -> Path:
    path = Path(ssp_dir) / f"{arm}_{law}.ssp"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: {BUILD_HINT}")
    return path


def ssd_file(parameter_set: str) -> str:
    """The variant SSD that binds `parameter_set` (the nominal one is the default SSD)."""
    return "SystemStructure.ssd" if parameter_set == "nominal" else f"{parameter_set}.ssd"


def read_parameter_values(root) -> dict:
    """{name: value} of an ssv:ParameterSet element (Real → float, Integer → int)."""
    values = {}
    for parameter in root.findall("ssv:Parameters/ssv:Parameter", NS):
        (value,) = list(parameter)
        kind = etree.QName(value).localname
        text = value.get("value")
        values[parameter.get("name")] = float(text) if kind == "Real" else int(text) if kind == "Integer" else text
    return values


def component_parameters(ssp: Path, parameter_set: str) -> dict[str, dict]:
    """{component: {name: value}} as the SSD of `parameter_set` binds them."""
    with zipfile.ZipFile(ssp) as archive:
        ssd = etree.fromstring(archive.read(ssd_file(parameter_set)))
        out = {}
        for component in ssd.findall("ssd:System/ssd:Elements/ssd:Component", NS):
            values = {}
            for binding in component.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                values.update(read_parameter_values(etree.fromstring(archive.read(binding.get("source")))))
            out[component.get("name")] = values
    return out


def fmpy_parameter_set(ssp: Path, parameter_set: str):
    """The whole-system set `resources/<set>.ssv` as fmpy reads it (names component.variable)."""
    from fmpy.ssp.ssd import read_ssv

    return read_ssv(str(ssp), resource=f"resources/{parameter_set}.ssv")


# The packages unpacked by this process, most recent last; only the last KEEP_UNPACKED stay
# on disk. A fresh folder per call, never removed, had cost ~40 MB each and gigabytes per
# test run; one per package kept to the end would still be ~1 GB per test process.
_UNPACKED: list[Path] = []
KEEP_UNPACKED = 2


def unpack_ssp(ssp: Path) -> Path:
    """The whole package `ssp` unzipped into robofmu.master's extract root (removed when the
    process ends), reused while it is one of the last KEEP_UNPACKED packages asked for."""
    target = extract_root() / "ssp_replay" / f"{Path(ssp).stem}-{content_digest(Path(ssp))}"
    if target in _UNPACKED:
        _UNPACKED.remove(target)
    elif not target.is_dir():
        target.parent.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(dir=target.parent))  # complete before it is named
        with zipfile.ZipFile(ssp) as archive:
            archive.extractall(scratch)
        scratch.rename(target)
    _UNPACKED.append(target)
    while len(_UNPACKED) > KEEP_UNPACKED:
        shutil.rmtree(_UNPACKED.pop(0), ignore_errors=True)
    return target


def extract_fmus(ssp: Path) -> Path:
    """A folder with the FMUs of `ssp` under their own file names (the package unpacked)."""
    return unpack_ssp(ssp) / "resources"


def replay_fmpy_ssp(arm: str, law: str, ssp: Path, parameter_set: str, stop_time: float, step: float = 1e-3) -> dict:
    """Our master over the package's FMUs, making fmpy.ssp.simulate_ssp's calls in its order
    (see the module docs). Returns time, q, q_ref, tau rows as fmpy records them."""
    params = component_parameters(ssp, parameter_set)
    loop = ClosedLoop(arm, law, extract_fmus(ssp))
    n = loop.n
    try:
        for role in COMPONENTS:
            unit = getattr(loop, role)
            unit.instantiate(params[role], stop_time=None)
            unit.enter_initialization()
            unit.exit_initialization()
        ctrl_inputs = np.zeros(5 * n)
        plant_inputs = np.zeros(n)
        traj, ctrl, plant = loop.trajectory.slave, loop.controller.slave, loop.plant.slave
        time_rows, q_rows, q_ref_rows, tau_rows = [], [], [], []
        time = 0.0
        while time < stop_time:
            traj.doStep(time, step)
            r = loop.traj_out.get().copy()
            loop.ctrl_in.set(ctrl_inputs)
            ctrl.doStep(time, step)
            u = loop.ctrl_out.get().copy()
            loop.plant_in.set(plant_inputs)
            plant.doStep(time, step)
            y = loop.plant_out.get().copy()
            ctrl_inputs[: 2 * n] = y
            ctrl_inputs[2 * n :] = r
            plant_inputs[:] = u[:n]
            time_rows.append(time)
            q_rows.append(y[:n])
            q_ref_rows.append(r[:n])
            tau_rows.append(u[:n])
            time += step
        return {
            "time": np.array(time_rows),
            "q": np.array(q_rows),
            "q_ref": np.array(q_ref_rows),
            "tau": np.array(tau_rows),
        }
    finally:
        loop.close()


def replay_points(arm: str, law: str, ssp: Path, parameter_set: str, steps: list[tuple[float, float]]) -> dict:
    """Our master over the package's FMUs with the Gauss–Seidel exchange of docs/interface.md
    (read plant and trajectory, set the controller, read τ, set the plant's τ, step every
    FMU) at exactly the communication steps `steps` [(t, h), …] that an importer made.

    OMSimulator's fixed-step master ("oms-ma") exchanges this way: every component steps to
    t + h with its inputs held, then its dependency-sorted `updateInputs` sets the
    controller's inputs from the plant and trajectory at t + h and the plant's τ from the
    controller. Returns, per point (t_0 = start, then each t + h), time, q, qd, q_ref, τ."""
    params = component_parameters(ssp, parameter_set)
    loop = ClosedLoop(arm, law, extract_fmus(ssp))
    n = loop.n
    try:
        for role in ("plant", "trajectory", "controller"):
            getattr(loop, role).instantiate(params[role], stop_time=None)
        for unit in loop.units:
            unit.enter_initialization()
        for unit in loop.units:
            unit.exit_initialization()
        units = (loop.plant.slave, loop.trajectory.slave, loop.controller.slave)
        rows: dict[str, list] = {"time": [], "q": [], "qd": [], "q_ref": [], "tau": []}
        ctrl_inputs = np.empty(5 * n)

        def exchange(t: float) -> None:
            # Copies: a port's get() returns its own buffer, refilled at the next call.
            y = loop.plant_out.get().copy()
            r = loop.traj_out.get().copy()
            ctrl_inputs[: 2 * n] = y
            ctrl_inputs[2 * n :] = r
            loop.ctrl_in.set(ctrl_inputs)
            u = loop.ctrl_out.get().copy()
            loop.plant_in.set(u[:n])
            for key, value in (("time", t), ("q", y[:n]), ("qd", y[n:]), ("q_ref", r[:n]), ("tau", u[:n])):
                rows[key].append(value)

        exchange(steps[0][0] if steps else 0.0)
        for t, h in steps:
            for unit in units:
                unit.doStep(t, h)
            exchange(t + h)
        return {key: np.array(value) for key, value in rows.items()}
    finally:
        loop.close()
