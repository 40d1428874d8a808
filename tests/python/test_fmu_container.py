"""A whole closed loop as one FMU: Renault's fmu_manipulation_toolbox (PyPI
`fmu-manipulation-toolbox`, pinned in requirements.txt; its own C container runtime) packs a
project `.ssp` into one co-simulation FMU with

    fmucontainer -container <arm>_<law>.ssp:0.001 -auto-local

(README.md, "A whole loop as one FMU"). For a sample of loops (one per arm, three law
families) each container is built, validated by fmpy and run by fmpy for the default 10 s;
it equals our master replaying the container's exchange (`replay_container`) to ≤ 1e-9
relative, and OMSimulator, where it is found, imports it as one FMU and gives the same.

The container's exchange (as its runtime behaves, "parallel" mode, the default): it
initializes the FMUs one after the other in its initialization order (SSD order here), each
with the inputs its buffers hold then (0 for the controller's q, q̇: the plant comes after
it); at each internal step of
0.001 s (t_k = k·0.001, counted, not accumulated) it sets every FMU's inputs from the values
read after the previous step, steps every FMU (SSD order: trajectory, controller, plant)
and then reads every output. So the controller sees the plant's q(t_k), but the plant
integrates [t_k, t_k+1] with the τ the controller gave after its previous step, from
q(t_k−1): τ is one step late, like fmpy's and libcosim's SSP masters. The container applies
no SSP parameter set: every FMU runs on its start values (the packages' `nominal` set is
those start values).
"""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import SUMMARIES, find_omsimulator
from fmpy.validation import validate_fmu
from robofmu.master import ARMS, ClosedLoop, metrics, run_closed_loop
from ssp_replay import extract_fmus, ssp_path

STOP = 10.0
STEP = 1e-3
TOL = 1e-9
# One loop per arm, from three law families (plain, robust adaptive, sliding mode).
SAMPLE = [("rr", "fbl"), ("scara", "asmc"), ("ur10", "marfbl")]
OMSIMULATOR = find_omsimulator()
FMUCONTAINER = Path(sys.executable).with_name("fmucontainer")


def signals(n: int, arm: str, law: str) -> dict[str, list[str]]:
    """The container's variables of each signal: the links it exposes (`-auto-local`)."""
    joints = lambda model, base: [f"{model}.{base}[{i}]" for i in range(1, n + 1)]  # noqa: E731
    return {
        "q": joints(f"{arm}_plant", "q"),
        "qd": joints(f"{arm}_plant", "qd"),
        "q_ref": joints(f"{arm}_trajectory", "q_ref"),
        "tau": joints(f"{arm}_{law}", "tau"),
    }


@cache
def container(arm: str, law: str, folder: Path) -> Path:
    """`fmucontainer -container <arm>_<law>.ssp:0.001 -auto-local`, run in `folder`."""
    work = folder / f"{arm}_{law}"
    work.mkdir(parents=True, exist_ok=True)
    shutil.copy(ssp_path(arm, law), work / f"{arm}_{law}.ssp")
    proc = subprocess.run(
        [str(FMUCONTAINER), "-container", f"{arm}_{law}.ssp:{STEP}", "-auto-local"],
        capture_output=True, text=True, timeout=600, cwd=work,
    )
    out = work / f"{arm}_{law}.fmu"
    assert proc.returncode == 0 and out.is_file(), f"fmucontainer failed:\n{proc.stdout}\n{proc.stderr}"
    return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("containers")


@cache
def replay_container(arm: str, law: str, steps: int) -> dict:
    """Our master making the container's calls on the package's own FMUs (module docs)."""
    loop = ClosedLoop(arm, law, extract_fmus(ssp_path(arm, law)))
    n = loop.n
    try:
        for role in ("trajectory", "controller", "plant"):
            getattr(loop, role).instantiate(None, stop_time=None)
        units = (loop.trajectory, loop.controller, loop.plant)
        read = lambda port: port.get().copy()  # noqa: E731 (a port's buffer is reused)
        for unit in units:
            unit.enter_initialization()
        # In its initialization order (SSD order here), each FMU gets its inputs from the
        # container's buffers (0 where nothing was read yet: the plant's q, q̇ for the
        # controller, "initialized without the values its inputs get from the loop") and
        # then gives its outputs.
        y = np.zeros(2 * n)
        r = read(loop.traj_out)
        loop.ctrl_in.set(np.concatenate([y, r]))
        u = read(loop.ctrl_out)
        loop.plant_in.set(u[:n])
        y = read(loop.plant_out)
        for unit in units:
            unit.exit_initialization()
        rows: dict[str, list] = {"q": [], "qd": [], "q_ref": [], "tau": []}

        def record():
            for key, value in (("q", y[:n]), ("qd", y[n:]), ("q_ref", r[:n]), ("tau", u[:n])):
                rows[key].append(value)

        record()
        for k in range(steps):
            t = k * STEP
            loop.ctrl_in.set(np.concatenate([y, r]))
            loop.plant_in.set(u[:n])
            for unit in units:
                unit.slave.doStep(t, STEP)
            r, u, y = read(loop.traj_out), read(loop.ctrl_out), read(loop.plant_out)
            record()
        return {key: np.array(value) for key, value in rows.items()}
    finally:
        loop.close()


def compare(name: str, got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> float:
    worst = 0.0
    for signal, values in got.items():
        assert values.shape == want[signal].shape, f"{name} {signal}: {values.shape} vs {want[signal].shape}"
        scale = max(float(np.max(np.abs(want[signal]))), 1e-300)
        difference = float(np.max(np.abs(values - want[signal]))) / scale
        assert difference <= TOL, f"{name} {signal}: worst relative difference {difference:.2e} > {TOL:.0e}"
        worst = max(worst, difference)
    return worst


@pytest.mark.parametrize("arm,law", SAMPLE)
def test_fmpy_runs_the_container_as_our_master_replays_it(arm, law, folder):
    fmu = container(arm, law, folder)
    assert validate_fmu(str(fmu)) == [], validate_fmu(str(fmu))
    description = fmpy.read_model_description(str(fmu))
    n = ARMS[arm]
    names = signals(n, arm, law)
    declared = {v.name for v in description.modelVariables}
    assert all(name in declared for group in names.values() for name in group), sorted(declared)
    result = fmpy.simulate_fmu(
        str(fmu), stop_time=STOP, step_size=STEP, output_interval=STEP,
        output=[name for group in names.values() for name in group],
    )
    got = {signal: np.column_stack([result[name] for name in group]) for signal, group in names.items()}
    steps = len(result) - 1
    assert steps >= round(STOP / STEP)
    want = replay_container(arm, law, steps)
    worst = compare(f"{arm}_{law} container under fmpy", got, want)
    spec = run_closed_loop(arm, law, STOP, fmu_dir=extract_fmus(ssp_path(arm, law)))
    k = round(STOP / STEP) + 1
    rmse = metrics(got["q_ref"][:k], got["q"][:k], got["tau"][:k])["rmse"]
    SUMMARIES.setdefault("One FMU of a loop (fmu_manipulation_toolbox container), 10 s, FMU defaults: RMSE vs our Gauss–Seidel; worst relative difference from our replay", {})[
        (arm, law)
    ] = f"{rmse:.6g} vs {spec.metrics['rmse']:.6g}; {worst:.1e}"


@pytest.mark.parametrize("arm,law", SAMPLE)
def test_omsimulator_imports_the_container_as_one_fmu(arm, law, folder, tmp_path):
    if OMSIMULATOR is None:
        pytest.skip("skipped: no OMSimulator (not in OMSIMULATOR, on PATH, /opt/oms or /tmp/oms/install; README.md, 'OMSimulator')")
    fmu = container(arm, law, folder)
    result = tmp_path / "container.csv"
    proc = subprocess.run(
        [OMSIMULATOR, f"--stopTime={STOP}", f"--stepSize={STEP}", f"--intervals={round(STOP / STEP)}", f"--resultFile={result}", str(fmu)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )
    assert proc.returncode == 0, f"OMSimulator failed:\n{proc.stdout}\n{proc.stderr}"
    with open(result, newline="") as f:
        rows = list(csv.reader(f))
    header = [name.strip() for name in rows[0]]
    data = np.array([[float(x) for x in row] for row in rows[1:]])
    # Rows of one time written twice: keep the last of each. OMSimulator's last step is a
    # remainder of 1.7e-13 s, less than a container step: the container does nothing then.
    times = data[:, 0]
    data = data[np.append(times[1:] != times[:-1], True)]
    names = signals(ARMS[arm], arm, law)
    want = replay_container(arm, law, round(STOP / STEP))
    got = {signal: np.column_stack([data[:, header.index(name)] for name in group]) for signal, group in names.items()}
    got = {signal: values[: len(want[signal])] for signal, values in got.items()}
    compare(f"{arm}_{law} container under OMSimulator", got, want)
