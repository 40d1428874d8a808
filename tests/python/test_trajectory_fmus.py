"""The trajectory FMUs under fmpy: validation, standalone simulation against the closed form,
start values, FMU-state rollback, error reporting, and resource folders with awkward names.

Needs the FMUs in fmus/ (`cargo run --release --bin robofmu -- build`, which
scripts/test.sh runs before pytest).
"""

from __future__ import annotations

import math
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2StepFinishedTYPE,
)
from fmpy.validation import validate_fmu

REPO_ROOT = Path(__file__).resolve().parents[2]
FMUS = REPO_ROOT / "fmus"
TRAJECTORIES = {"rr_trajectory": 2, "scara_trajectory": 4, "ur10_trajectory": 6}


def fmu_path(model: str) -> Path:
    path = FMUS / f"{model}.fmu"
    if not path.exists():
        pytest.fail(f"{path} missing: run `cargo run --release --bin robofmu -- build`")
    return path


def start_values(model: str) -> dict[str, float]:
    description = read_model_description(str(fmu_path(model)))
    return {v.name: float(v.start) for v in description.modelVariables if v.start is not None}


def closed_form(params: dict[str, float], n: int, t: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for i in range(1, n + 1):
        a, w = params[f"amplitude[{i}]"], params[f"omega[{i}]"]
        p, o = params[f"phase[{i}]"], params[f"offset[{i}]"]
        out[f"q_ref[{i}]"] = o + a * np.cos(w * t + p)
        out[f"qd_ref[{i}]"] = -a * w * np.sin(w * t + p)
        out[f"qdd_ref[{i}]"] = -a * w * w * np.cos(w * t + p)
    return out


@pytest.mark.parametrize("model", TRAJECTORIES)
def test_validate_fmu_finds_no_problem(model):
    assert validate_fmu(str(fmu_path(model))) == []


@pytest.mark.parametrize("model", TRAJECTORIES)
def test_simulate_fmu_equals_the_closed_form(model):
    messages = []
    result = simulate_fmu(
        str(fmu_path(model)),
        stop_time=10.0,
        output_interval=1e-3,
        logger=lambda *args: messages.append(args),
    )
    t = result["time"]
    assert len(t) == 10001 and t[-1] == 10.0
    expected = closed_form(start_values(model), TRAJECTORIES[model], t)
    for name, values in expected.items():
        np.testing.assert_allclose(result[name], values, rtol=0, atol=1e-14, err_msg=name)
    assert messages == [], "a clean run logs nothing"


def test_start_values_reach_the_fmu():
    model = "scara_trajectory"
    changed = {"amplitude[3]": 0.05, "omega[3]": 3.0, "phase[3]": 0.2, "offset[3]": -0.1}
    result = simulate_fmu(str(fmu_path(model)), stop_time=2.0, output_interval=1e-2, start_values=changed)
    params = start_values(model) | changed
    expected = closed_form(params, 4, result["time"])
    np.testing.assert_allclose(result["q_ref[3]"], expected["q_ref[3]"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(result["qdd_ref[1]"], expected["qdd_ref[1]"], rtol=0, atol=1e-14)


def slave(unzip_dir: Path, messages: list, logging_on: bool = False) -> FMU2Slave:
    """An instantiated FMU2Slave whose logger appends (status, category, message)."""
    description = read_model_description(str(unzip_dir / "modelDescription.xml"))
    fmu = FMU2Slave(
        guid=description.guid,
        unzipDirectory=str(unzip_dir),
        modelIdentifier=description.coSimulation.modelIdentifier,
        instanceName="pytest",
    )

    def log(env, instance, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.stepFinished = fmi2StepFinishedTYPE()
    fmu.test_callbacks = callbacks  # keep the ctypes callbacks alive as long as the FMU
    fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
    return fmu


def unzip(model: str, target: Path) -> Path:
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    with zipfile.ZipFile(fmu_path(model)) as archive:
        archive.extractall(target)
    return target


def test_fmu_state_rollback_and_serialization_are_bit_identical(tmp_path):
    model = "ur10_trajectory"
    messages: list = []
    fmu = slave(unzip(model, tmp_path / "fmu"), messages)
    vrs = list(range(18))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    h = 1e-3
    for k in range(100):
        fmu.doStep(k * h, h)
    state = fmu.getFMUState()
    first = []
    for k in range(100, 400):
        fmu.doStep(k * h, h)
        first.append(fmu.getReal(vrs))
    fmu.setFMUState(state)
    again = []
    for k in range(100, 400):
        fmu.doStep(k * h, h)
        again.append(fmu.getReal(vrs))
    assert first == again
    serialized = fmu.serializeFMUstate(state)
    fmu.setFMUState(fmu.deSerializeFMUstate(serialized))
    fmu.doStep(100 * h, h)
    assert fmu.getReal(vrs) == first[0]
    fmu.freeFMUState(state)
    fmu.terminate()
    fmu.freeInstance()


def test_errors_reach_the_logger_and_raise(tmp_path):
    model = "rr_trajectory"
    messages: list = []
    fmu = slave(unzip(model, tmp_path / "fmu"), messages)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 3"):
        fmu.doStep(0.0, 1e-3)
    assert any("fmi2DoStep is not allowed in initialization mode" in text for _, _, text in messages), messages
    fmu.reset()
    with pytest.raises(FMICallException, match="fmi2SetReal failed with status 3"):
        fmu.setReal([6], [math.nan])
    assert any("amplitude[1]" in text and "not finite" in text for _, _, text in messages), messages
    fmu.freeInstance()


@pytest.mark.parametrize("folder", ["with space", "umlaut_ü", "hash#pct%41"])
def test_runs_unpacked_under_awkward_folder_names(tmp_path, folder):
    model = "rr_trajectory"
    messages: list = []
    unzip_dir = unzip(model, tmp_path / folder / "fmu")
    fmu = slave(unzip_dir, messages, logging_on=True)
    # The decoded resource path, as traced (the logger escapes '%' and '#' by doubling).
    escaped = str(unzip_dir / "resources").replace("%", "%%").replace("#", "##")
    assert any(escaped in text for _, category, text in messages if category == "logCalls"), messages
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.5)
    q1 = fmu.getReal([0])[0]
    assert q1 == pytest.approx(math.pi / 4 * math.cos(0.5 + math.pi / 2), abs=1e-15)
    fmu.terminate()
    fmu.freeInstance()
    assert not [m for m in messages if m[0] >= 2], messages
