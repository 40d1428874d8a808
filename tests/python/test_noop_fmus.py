"""The no-op FMUs of `robofmu build --noop` (fmus/noop/), the floor of
scripts/bench_fmpy_master.py: for every FMU of the catalogue a no-op FMU with a
byte-identical modelDescription.xml and the same library, plus resources/noop; under fmpy
it runs, keeps its outputs at their start values and returns what was set. No timing here.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from robofmu.master import ARMS, FMU_DIR, LAWS, ClosedLoop

NOOP_DIR = FMU_DIR / "noop"
NOOP_HINT = "run `cargo run --release --bin robofmu -- build --noop` to build the no-op FMUs into fmus/noop/"
CATALOGUE = sorted(
    [f"{a}_plant" for a in ARMS] + [f"{a}_trajectory" for a in ARMS] + [f"{a}_{law}" for a in ARMS for law in LAWS]
)


def pair(name: str):
    real, noop = FMU_DIR / f"{name}.fmu", NOOP_DIR / f"{name}.fmu"
    for path, hint in ((real, "run `cargo run --release --bin robofmu -- build`"), (noop, NOOP_HINT)):
        if not path.is_file():
            pytest.fail(f"{path} does not exist: {hint}")
    return real, noop


@pytest.mark.parametrize("name", CATALOGUE)
def test_noop_fmu_shares_description_and_library_and_carries_the_marker(name):
    real, noop = pair(name)
    with zipfile.ZipFile(real) as a, zipfile.ZipFile(noop) as b:
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
        library = f"binaries/linux64/{name}.so"
        assert a.read(library) == b.read(library), "the same library: only the marker differs"
        assert "resources/noop" in b.namelist()
        assert "resources/noop" not in a.namelist()
        assert b"robofmu build --noop" in b.read("resources/noop")


@pytest.mark.parametrize("name", CATALOGUE)
def test_noop_fmu_runs_under_fmpy_with_outputs_at_their_start_values(name):
    _, noop = pair(name)
    md = read_model_description(str(noop))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    # A Real parameter (an input for a law without parameters, such as inverse dynamics).
    settable = [v for v in md.modelVariables if v.causality in ("parameter", "input") and v.type == "Real"]
    parameter = sorted(settable, key=lambda v: v.causality != "parameter")[0]
    changed = float(parameter.start) + 0.25
    result = simulate_fmu(
        str(noop),
        stop_time=0.05,
        output_interval=1e-3,
        start_values={parameter.name: changed},
        output=[v.name for v in outputs] + [parameter.name],
    )
    assert len(result) == 51
    for v in outputs:
        start = float(v.start) if v.start is not None else 0.0
        assert np.all(result[v.name] == start), f"{name}: {v.name} moved in a no-op FMU"
    assert np.all(result[parameter.name] == changed), f"{name}: {parameter.name} is not what was set"


def test_noop_closed_loop_under_the_benchmark_master():
    """The benchmark's loop over no-op FMUs: it runs, and nothing in it moves (the real
    loop over the same master moves, so the floor really skips the models)."""
    noop = ClosedLoop("ur10", "smc_erl", NOOP_DIR)
    try:
        floor = noop.run(0.2)
    finally:
        noop.close()
    assert np.all(floor.q == 0.0) and np.all(floor.tau == 0.0) and np.all(floor.q_ref == 0.0)
    real = ClosedLoop("ur10", "smc_erl", FMU_DIR)
    try:
        ours = real.run(0.2)
    finally:
        real.close()
    assert np.any(ours.q != 0.0) and np.any(ours.tau != 0.0)
