"""Every .fmu in fmus/ against FMI 2.0 and docs/interface.md.

For each FMU: `fmpy.validate_fmu` finds no problem; `fmpy.simulate_fmu` runs it standalone
on its DefaultExperiment (0–10 s, step 1e-3: the full default, each FMU takes well under a
second at 1 kHz) with finite outputs; the modelDescription has structured names, the
capability flags declared explicitly, units on every physical variable, and a
ModelStructure whose dependencies are true (plant and trajectory outputs
`dependencies=""`, a controller's tau on its inputs).

The set of FMUs must be exactly what the catalogue implements (`robofmu list`), all 33 of
docs/interface.md once it is complete; an empty fmus/ fails with the build command to run.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import robofmu_cli, run_checked
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from robofmu.master import ARMS, BUILD_HINT, FMU_DIR, LAWS
from thesis_scenarios import REPO_ROOT

CATALOGUE = sorted(
    [f"{a}_plant" for a in ARMS] + [f"{a}_trajectory" for a in ARMS] + [f"{a}_{law}" for a in ARMS for law in LAWS]
)
FOUND = sorted(p.stem for p in FMU_DIR.glob("*.fmu"))
# Collected even when fmus/ is empty, so that the run fails instead of collecting nothing.
PARAMS = FOUND or ["<no .fmu in fmus/>"]

CAPABILITIES = {
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
    "maxOutputDerivativeOrder": "0",
}
REQUIRED_UNITS = {"rad", "m", "rad/s", "m/s", "rad/s2", "N.m", "N", "kg", "kg.m2", "s"}
# Units of controller gains: K_P (1/s2), K_D and lambda (1/s), adaptation rates of rho
# (rad/s3; N.m/s for ASMC's per-joint rho) and the inverse-inertia bound D_M of eq. 4.22.
GAIN_UNITS = {"1/s", "1/s2", "rad/s3", "N.m/s", "1/(kg.m2)"}
# FMI 2.0 structured names (§2.2.9): B-names joined by "." (e.g. design.bandwidth), the
# last one optionally indexed (design.disturbance[2]).
B_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
STRUCTURED = rf"{B_NAME}(?:\.{B_NAME})*"


def arm_of(name: str) -> str:
    return name.split("_", 1)[0]


def kind_of(name: str) -> str:
    rest = name.split("_", 1)[1]
    return rest if rest in ("plant", "trajectory") else "controller"


def prismatic(arm: str, joint: int) -> bool:
    """1-based joint; SCARA's joint 3 slides (docs/conventions.md)."""
    return arm == "scara" and joint == 3


def path_of(name: str) -> Path:
    path = FMU_DIR / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"no FMU {path}: {BUILD_HINT}")
    return path


def raw_xml(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def catalogue_listing() -> list[tuple[str, bool]]:
    """(modelIdentifier, implemented) from `robofmu list`."""
    if not (REPO_ROOT / "src/bin/robofmu.rs").is_file():
        pytest.fail("src/bin/robofmu.rs does not exist: there is no catalogue to compare fmus/ with")
    listing = run_checked([robofmu_cli(), "list"], timeout=120)
    rows = []
    for line in listing.splitlines():
        if line.strip():
            name = line.split()[0]
            rows.append((name, "not implemented" not in line))
    return rows


def test_fmus_match_the_catalogue():
    assert FOUND, f"fmus/ holds no .fmu: {BUILD_HINT}"
    listing = catalogue_listing()
    assert sorted(name for name, _ in listing) == CATALOGUE, "robofmu list differs from docs/interface.md's 33 FMUs"
    implemented = sorted(name for name, done in listing if done)
    # Until the catalogue is complete, fmus/ must hold exactly what it implements; then all 33.
    assert FOUND == implemented, f"fmus/ has {len(FOUND)} FMUs, the catalogue implements {len(implemented)}"
    if len(implemented) == len(CATALOGUE):
        assert len(FOUND) == len(CATALOGUE)


@pytest.mark.parametrize("name", PARAMS)
def test_validate_fmu_reports_no_problem(name):
    problems = validate_fmu(str(path_of(name)))
    assert problems == [], "\n".join(problems)


@pytest.mark.parametrize("name", PARAMS)
def test_model_description_follows_spec(name):
    path = path_of(name)
    assert name in CATALOGUE, f"{name} is not an FMU of docs/interface.md"
    md = read_model_description(str(path))
    root = raw_xml(path)
    assert md.fmiVersion == "2.0"
    assert root.get("variableNamingConvention") == "structured"
    assert root.get("numberOfEventIndicators") == "0"
    assert md.modelExchange is None and md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == name
    with zipfile.ZipFile(path) as z:
        files = set(z.namelist())
    assert f"binaries/linux64/{name}.so" in files
    assert f"binaries/win64/{name}.dll" in files
    assert "documentation/index.html" in files
    # As tools show the package: an icon, a real date, who made it.
    with zipfile.ZipFile(path) as z:
        assert z.read("model.png").startswith(b"\x89PNG\r\n\x1a\n")
    assert md.generationDateAndTime and not md.generationDateAndTime.startswith("1970")
    assert md.version and md.author and md.license == "MIT"
    assert md.copyright and md.copyright.startswith("Copyright")

    # Every capability flag declared explicitly and truthfully.
    cs = root.find("CoSimulation")
    for flag, value in CAPABILITIES.items():
        assert cs.get(flag) == value, f"CoSimulation {flag}={cs.get(flag)!r}, expected {value!r}"

    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 10.0, 1e-3)

    # Units: every unit used is defined (an FMU defines only what it uses, from the
    # catalogue rad, m, rad/s, m/s, rad/s2, m/s2, N.m, N, kg, kg.m2, s); angles display in deg.
    units = {u.name: u for u in md.unitDefinitions}
    assert set(units) <= REQUIRED_UNITS | GAIN_UNITS | {"m/s2", "N.m.s/rad", "N.s/m", "1"}, f"unexpected units {set(units)}"
    for unit, display in (("rad", "deg"), ("rad/s", "deg/s")):
        if unit in units:
            assert display in {d.name for d in units[unit].displayUnits}, f"{unit} lacks display unit {display}"
    types = {t.name: t for t in md.typeDefinitions}

    def unit_of(v):
        if v.unit:
            return v.unit
        return types[v.declaredType.name].unit if v.declaredType is not None else None

    for v in md.modelVariables:
        assert v.description, f"{v.name} has no description"
        u = unit_of(v)
        if u:
            assert u in units, f"{v.name}: unit {u} is not in UnitDefinitions"

    # Structured names: name[i] blocks are 1-based and contiguous.
    blocks: dict[str, list[int]] = {}
    for v in md.modelVariables:
        m = re.fullmatch(rf"({STRUCTURED})\[(\d+)\]", v.name)
        if m:
            blocks.setdefault(m.group(1), []).append(int(m.group(2)))
        else:
            assert re.fullmatch(STRUCTURED, v.name), f"{v.name} is not a structured name"
    for base, idx in blocks.items():
        assert sorted(idx) == list(range(1, len(idx) + 1)), f"{base}[...] indices {sorted(idx)}"

    arm, kind, n = arm_of(name), kind_of(name), ARMS[arm_of(name)]
    by_name = {v.name: v for v in md.modelVariables}
    vec = lambda base: [f"{base}[{i}]" for i in range(1, n + 1)]  # noqa: E731
    inputs = sorted(v.name for v in md.modelVariables if v.causality == "input")
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]

    def expect_units(base, revolute, linear):
        for i, var in enumerate(vec(base), start=1):
            assert var in by_name, f"{name} lacks {var}"
            want = linear if prismatic(arm, i) else revolute
            assert unit_of(by_name[var]) == want, f"{var}: unit {unit_of(by_name[var])}, expected {want}"

    if kind == "plant":
        assert inputs == sorted(vec("tau"))
        expect_units("tau", "N.m", "N")
        expect_units("q", "rad", "m")
        expect_units("qd", "rad/s", "m/s")
        for var in vec("q") + vec("qd"):
            assert by_name[var].causality == "output"
        for var in vec("q0") + vec("qd0"):
            assert by_name[var].causality == "parameter", f"{var} must be a parameter"
    elif kind == "trajectory":
        assert inputs == []
        expect_units("q_ref", "rad", "m")
        expect_units("qd_ref", "rad/s", "m/s")
        expect_units("qdd_ref", "rad/s2", "m/s2")
    else:
        want = sorted(vec("q") + vec("qd") + vec("q_ref") + vec("qd_ref") + vec("qdd_ref"))
        assert inputs == want
        expect_units("tau", "N.m", "N")
        for var in vec("tau"):
            assert by_name[var].causality == "output"
    for v in md.modelVariables:
        if v.causality == "parameter":
            assert v.variability in ("fixed", "tunable"), f"{v.name}: variability {v.variability}"

    # ModelStructure: Outputs are exactly the outputs; dependencies as docs/interface.md says.
    ms = root.find("ModelStructure")
    listed = ms.findall("Outputs/Unknown")
    variables = list(md.modelVariables)
    assert [variables[int(u.get("index")) - 1].name for u in listed] == outputs
    input_indices = {str(i + 1) for i, v in enumerate(variables) if v.causality == "input"}
    for u in listed:
        var = variables[int(u.get("index")) - 1].name
        deps = u.get("dependencies")
        assert deps is not None, f"{var}: dependencies must be declared"
        if kind in ("plant", "trajectory"):
            assert deps.strip() == "", f"{var} must not depend on inputs, declares {deps!r}"
        elif var in vec("tau"):
            dep_names = {variables[int(d) - 1].name for d in deps.split()}
            assert dep_names, f"{var} is a direct feedthrough: it must list its inputs"
            assert set(deps.split()) <= input_indices, f"{var} depends on a non-input: {deps}"
            needed = vec("q_ref") if name.endswith("inverse_dynamics") else vec("q") + vec("qd")
            assert set(needed) <= dep_names, f"{var} must depend on {needed}, declares {sorted(dep_names)}"
    assert ms.find("InitialUnknowns") is not None or not outputs


@pytest.mark.parametrize("name", PARAMS)
def test_simulate_fmu_standalone_on_defaults(name):
    path = path_of(name)
    md = read_model_description(str(path))
    # Start, stop and step from the DefaultExperiment (0-10 s, 1 ms); fmpy would otherwise
    # record only ~500 points, so ask for every communication point.
    step = float(md.defaultExperiment.stepSize)
    result = simulate_fmu(str(path), fmi_type="CoSimulation", output_interval=step)
    t = result["time"]
    assert t[0] == 0.0 and abs(t[-1] - 10.0) < 1e-9, f"ran over [{t[0]}, {t[-1]}]"
    assert len(t) == 10001
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    assert outputs
    for out in outputs:
        values = result[out]
        assert np.all(np.isfinite(values)), f"{out} is not finite"
