"""OpenModelica's OMSimulator runs every SSP package (fmus/ssp/<arm>_<law>.ssp) from its SSD
alone, for the default experiment's 10 s, with the package's default parameter set and with
a scenario set, every 1 ms in the result file (`--intervals=10000`); one package per arm
also under `--intervals` 3333 and 7 (result-file points). `--intervals` changes what
OMSimulator writes, not the steps it makes, so more packages under it test OMSimulator's
writer and not our FMUs: those runs took two thirds of the file's ~3 min.

OMSimulator's fixed-step master ("oms-ma", from the SSD's org.openmodelica annotation;
SystemWC::doStep of v3.0.0.post114) accumulates its time, t ← t + h, caps the last step at
the stop time and so hands every FMU a remainder step of ~1.7e-13 s at the end; it steps
every component to t + h with its inputs held and then sets the inputs in dependency order
(plant and trajectory → controller → τ → plant): the Gauss–Seidel exchange of
docs/interface.md. `--intervals` sets only how often the result file is written, not the
steps. `omsimulator_steps` rebuilds that step sequence, and our master
(ssp_replay.replay_points) makes the same exchange at exactly those steps; every signal of
the result file at every point it holds equals the replay to ≤ 1e-9 relative (the CSV holds
12 significant digits). The uniform run of `robofmu.master` (t_k = k·h, no remainder) is
printed beside it.

OMSimulator is on no package registry: the tests run when it is found (conftest's
`find_omsimulator`) and are skipped otherwise; README.md says how to build it.
"""

from __future__ import annotations

import csv
import subprocess
import zipfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import SUMMARIES, find_omsimulator
from robofmu.master import ARMS, LAWS, metrics, run_closed_loop
from ssp_replay import component_parameters, extract_fmus, replay_points, ssd_file, ssp_path

OMSIMULATOR = find_omsimulator()
pytestmark = pytest.mark.skipif(
    OMSIMULATOR is None,
    reason="skipped: no OMSimulator (not in OMSIMULATOR, on PATH, /opt/oms or /tmp/oms/install; README.md, 'OMSimulator')",
)

STOP = 10.0
STEP = 1e-3
TOL = 1e-9
INTERVALS = (10000, 3333, 7)
SETS = ("nominal", "time_varying_disturbance")
LOOPS = [(arm, law) for arm in ARMS for law in LAWS]
# Every package with every 1 ms written; the first law of each arm with the other intervals.
RUNS = [(arm, law, parameter_set, INTERVALS[0]) for arm, law in LOOPS for parameter_set in SETS] + [
    (arm, law, parameter_set, intervals)
    for arm in ARMS
    for law in LAWS[:1]
    for parameter_set in SETS
    for intervals in INTERVALS[1:]
]


def omsimulator_steps(stop: float, step: float) -> list[tuple[float, float]]:
    """The (t, h) of every fmi2DoStep OMSimulator's fixed-step master makes."""
    steps, time = [], 0.0
    while time < stop:
        t_next = min(time + step, stop)
        steps.append((time, t_next - time))
        time = t_next
    return steps


def package_for(arm: str, law: str, parameter_set: str, folder: Path) -> Path:
    """The package as it is for its default set; for another set, a copy whose
    SystemStructure.ssd is the package's `<set>.ssd` (OMSimulator reads only that SSD)."""
    ssp = ssp_path(arm, law)
    if parameter_set == "nominal":
        return ssp
    out = folder / f"{arm}_{law}_{parameter_set}.ssp"
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "SystemStructure.ssd":
                data = source.read(ssd_file(parameter_set))
            target.writestr(info, data)
    return out


@cache
def replay(arm: str, law: str, parameter_set: str) -> dict:
    return replay_points(arm, law, ssp_path(arm, law), parameter_set, omsimulator_steps(STOP, STEP))


def read_result(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [name.strip() for name in rows[0]]
    return header, np.array([[float(x) for x in row] for row in rows[1:]])


def test_the_step_sequence_ends_on_a_remainder():
    """What the tests replay: 10 000 steps of 1 ms accumulate to 9.99999999999983 s, and a
    last step of 1.7e-13 s reaches the stop time (where the sampled-loop check once failed)."""
    steps = omsimulator_steps(STOP, STEP)
    assert len(steps) == 10_001
    assert steps[-1][1] < 1e-12 and steps[-1][0] + steps[-1][1] == STOP


@pytest.mark.parametrize("arm,law,parameter_set,intervals", RUNS)
def test_omsimulator_runs_the_package_as_our_master_does(arm, law, parameter_set, intervals, tmp_path):
    ssp = package_for(arm, law, parameter_set, tmp_path)
    result = tmp_path / "result.csv"
    proc = subprocess.run(
        [OMSIMULATOR, f"--stopTime={STOP}", f"--stepSize={STEP}", f"--intervals={intervals}", f"--resultFile={result}", str(ssp)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "error" not in output.lower(), f"OMSimulator failed (exit {proc.returncode}):\n{output}"
    assert "warning" not in output.lower(), f"OMSimulator warned:\n{output}"
    header, data = read_result(result)
    want = replay(arm, law, parameter_set)
    n = want["q"].shape[1]
    # Each point is written twice (before and after the exchange): keep the last row of
    # each time, and find the replay's point of that time (1 ms apart, CSV to 12 digits).
    times = data[:, header.index("time")]
    last = np.append(times[1:] != times[:-1], True)
    rows, times = data[last], times[last]
    k = np.searchsorted(want["time"], times - 1e-9)
    assert np.all(np.abs(want["time"][k] - times) <= 1e-9 * np.maximum(1.0, times)), "result times off the steps"
    # Every point of the run when every 1 ms is asked for; a few when 7 intervals are.
    assert len(times) >= (10_000 if intervals == 10_000 else intervals), f"{len(times)} points"

    def column(suffix: str) -> np.ndarray:
        (index,) = [i for i, name in enumerate(header) if name.endswith(suffix)]
        return rows[:, index]

    worst = 0.0
    for signal, component in (("q", "plant"), ("qd", "plant"), ("q_ref", "trajectory"), ("tau", "plant")):
        got = np.column_stack([column(f".{component}.{signal}[{i}]") for i in range(1, n + 1)])
        expected = want[signal][k]
        scale = max(float(np.max(np.abs(want[signal]))), 1e-300)
        difference = float(np.max(np.abs(got - expected))) / scale
        assert difference <= TOL, f"{signal}: worst relative difference {difference:.2e} > {TOL:.0e}"
        worst = max(worst, difference)
    if intervals == INTERVALS[0]:
        params = component_parameters(ssp_path(arm, law), parameter_set)
        uniform = run_closed_loop(
            arm, law, STOP, plant_params=params["plant"], controller_params=params["controller"],
            trajectory_params=params["trajectory"], fmu_dir=extract_fmus(ssp_path(arm, law)),
        )
        rmse = metrics(want["q_ref"], want["q"], want["tau"])["rmse"]
        SUMMARIES.setdefault(f"OMSimulator, 10 s, {parameter_set}: RMSE (its steps) vs uniform 1 ms; worst relative difference from our replay", {})[
            (arm, law)
        ] = f"{rmse:.6g} vs {uniform.metrics['rmse']:.6g}; {worst:.1e}"
