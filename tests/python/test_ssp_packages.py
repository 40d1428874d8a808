"""SSP 1.0 packages of every closed loop: `fmus/ssp/<arm>_<law>.ssp`, written by
`robofmu build` (src/ssp).

* Structure and validity: 27 packages; every `.ssd` and `.ssv` validates against the SSP 1.0
  schemas fmpy ships (fmpy/ssp/schema, lxml); every FMU inside is byte-identical to
  `fmus/<id>.fmu`.
* Runs elsewhere: each package under `fmpy.ssp.simulate_ssp` and under libcosim
  (`CosimExecution.from_ssp_file`), with the default (nominal) and a scenario parameter set,
  equals our master replaying that importer's exchange (ssp_replay.py, robofmu.master) to
  ≤ 1e-9 relative per signal. One 10 s loop per arm prints the RMSE of each importer
  against the Gauss–Seidel schedule of docs/interface.md.
* OMSimulator: every package, in tests/python/test_omsimulator.py.
* Open to other FMUs: a plant built here with pythonfmu replaces ours inside an `.ssp`.
* Bad input: `robofmu check-ssp` accepts the packages and refuses broken ones by name.
"""

from __future__ import annotations

import io
import subprocess
import sys
import tempfile
import zipfile
from functools import cache
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import SUMMARIES, robofmu_cli
from fmpy.ssp.simulation import simulate_ssp
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from lxml import etree
from robofmu.master import ARMS, FMU_DIR, LAWS, metrics, run_closed_loop
from ssp_replay import (
    COMPONENTS,
    SETS,
    SSP_DIR,
    component_parameters,
    extract_fmus,
    fmpy_parameter_set,
    replay_fmpy_ssp,
    ssd_file,
    ssp_path,
    unpack_ssp,
)

TOL = 1e-9
H_NS = 1_000_000
SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"
LOOPS = [(arm, law) for arm in ARMS for law in LAWS]
# Importer runs are short (the package's default experiment is 10 s; fmpy's master makes
# one Python call per connector and step); one 10 s run per arm is in the RMSE test.
DURATION = 0.5
SCENARIO = "time_varying_disturbance"

log_output_level(CosimLogLevel.ERROR)


@cache
def schema(name: str):
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / name)))


def relative(name, got, want):
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert got.shape == want.shape, f"{name}: shape {got.shape} vs {want.shape}"
    scale = max(float(np.max(np.abs(want))), 1e-300)
    worst = float(np.max(np.abs(got - want))) / scale
    assert worst <= TOL, f"{name}: worst relative difference {worst:.3e} > {TOL}"
    return worst


# --- structure and validity --------------------------------------------------------------


def test_every_closed_loop_has_a_package():
    found = sorted(p.name for p in SSP_DIR.glob("*.ssp"))
    assert found == sorted(f"{arm}_{law}.ssp" for arm, law in LOOPS)
    for arm, law in LOOPS:
        with zipfile.ZipFile(ssp_path(arm, law)) as archive:
            names = set(archive.namelist())
        expected = {f"resources/{arm}_trajectory.fmu", f"resources/{arm}_{law}.fmu", f"resources/{arm}_plant.fmu"}
        expected |= {ssd_file(s) for s in SETS} | {f"resources/{s}.ssv" for s in SETS}
        expected |= {f"resources/{s}/{c}.ssv" for s in SETS for c in COMPONENTS}
        assert names == expected, f"{arm}_{law}.ssp: {sorted(names ^ expected)}"


@pytest.mark.parametrize("arm,law", LOOPS)
def test_documents_validate_against_the_ssp_schemas(arm, law):
    ssd_schema = schema("SystemStructureDescription.xsd")
    ssv_schema = schema("SystemStructureParameterValues.xsd")
    with zipfile.ZipFile(ssp_path(arm, law)) as archive:
        for name in archive.namelist():
            if name.endswith(".ssd") or name.endswith(".ssv"):
                document = etree.fromstring(archive.read(name))
                checker = ssd_schema if name.endswith(".ssd") else ssv_schema
                assert checker.validate(document), f"{arm}_{law}.ssp/{name}: {checker.error_log}"


@pytest.mark.parametrize("arm,law", LOOPS)
def test_fmus_inside_are_the_ones_in_fmus(arm, law):
    """Byte-identical, and each component's source and the system's robofmu:Fmu annotation
    for it name that FMU's modelIdentifier and GUID."""
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription", "robofmu": "urn:robofmu:ssp-annotation:1"}
    with zipfile.ZipFile(ssp_path(arm, law)) as archive:
        ssd = etree.fromstring(archive.read("SystemStructure.ssd"))
        for role, model in zip(COMPONENTS, (f"{arm}_trajectory", f"{arm}_{law}", f"{arm}_plant")):
            inside = archive.read(f"resources/{model}.fmu")
            assert inside == (FMU_DIR / f"{model}.fmu").read_bytes(), f"{model}.fmu differs"
            component = ssd.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{role}']", ns)
            assert component.get("source") == f"resources/{model}.fmu"
            # On the system, not on the component: OMSimulator refuses component annotations.
            assert component.find("ssd:Annotations", ns) is None
            tag = ssd.find(f"ssd:System/ssd:Annotations/*/robofmu:Components/robofmu:Fmu[@component='{role}']", ns)
            guid = fmpy.read_model_description(str(FMU_DIR / f"{model}.fmu")).guid
            assert (tag.get("modelIdentifier"), tag.get("guid")) == (model, guid)


def test_ssd_content():
    """Connectors typed with units, connections by name, experiment and annotations."""
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription", "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    with zipfile.ZipFile(ssp_path("scara", "asmc")) as archive:
        root = etree.fromstring(archive.read("SystemStructure.ssd"))
    plant = root.find("ssd:System/ssd:Elements/ssd:Component[@name='plant']", ns)
    assert plant.get("source") == "resources/scara_plant.fmu"
    units = {c.get("name"): c.find("ssc:Real", ns).get("unit") for c in plant.findall("ssd:Connectors/ssd:Connector", ns) if c.find("ssc:Real", ns) is not None}
    assert units["tau[1]"] == "N.m" and units["tau[3]"] == "N" and units["q[3]"] == "m" and units["qd[1]"] == "rad/s"
    defined = {u.get("name") for u in root.findall("ssd:Units/ssc:Unit", ns)}
    assert {u for u in units.values() if u} <= defined
    connections = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector")) for c in root.findall("ssd:System/ssd:Connections/ssd:Connection", ns)}
    expected = set()
    for i in range(1, 5):
        expected |= {("plant", f"{v}[{i}]", "controller", f"{v}[{i}]") for v in ("q", "qd")}
        expected |= {("trajectory", f"{v}[{i}]", "controller", f"{v}[{i}]") for v in ("q_ref", "qd_ref", "qdd_ref")}
        expected.add(("controller", f"tau[{i}]", "plant", f"tau[{i}]"))
    assert connections == expected
    experiment = root.find("ssd:DefaultExperiment", ns)
    assert float(experiment.get("startTime")) == 0.0 and float(experiment.get("stopTime")) == 10.0
    text = etree.tostring(root).decode()
    assert 'baseStepSize="0.001"' in text and 'stepSize="0.001"' in text and 'type="org.openmodelica"' in text


def test_parameter_sets_by_name():
    params = {s: component_parameters(ssp_path("rr", "rfbl"), s) for s in SETS}
    assert params["nominal"]["plant"]["uncertainty"] == 0.0 and params["nominal"]["plant"]["disturbance_kind"] == 0
    assert params["perturbed"]["plant"]["uncertainty"] > 0 and params["perturbed"]["plant"]["disturbance_kind"] == 0
    assert params["constant_disturbance"]["plant"]["disturbance_kind"] == 1
    assert params[SCENARIO]["plant"]["disturbance_kind"] == 2
    assert isinstance(params[SCENARIO]["plant"]["seed"], int)
    # The whole-system set fmpy takes holds the same values under component.variable names.
    whole = {p.name: p.value for p in fmpy_parameter_set(ssp_path("rr", "rfbl"), SCENARIO).parameters}
    flat = {f"{c}.{k}": v for c, values in params[SCENARIO].items() for k, v in values.items()}
    assert {k: float(v) for k, v in whole.items()} == {k: float(v) for k, v in flat.items()}


# --- fmpy.ssp.simulate_ssp ---------------------------------------------------------------


def run_fmpy(ssp: Path, parameter_set: str, stop_time: float, n: int):
    result = simulate_ssp(str(ssp), stop_time=stop_time, step_size=1e-3, parameter_set=fmpy_parameter_set(ssp, parameter_set))
    col = lambda comp, name: np.column_stack([result[f"{comp}.{name}[{i}]"] for i in range(1, n + 1)])  # noqa: E731
    return {"time": result["time"], "q": col("plant", "q"), "q_ref": col("trajectory", "q_ref"), "tau": col("controller", "tau")}


def compare_fmpy(arm, law, parameter_set, stop_time, ssp=None):
    ssp = ssp or ssp_path(arm, law)
    got = run_fmpy(ssp, parameter_set, stop_time, ARMS[arm])
    want = replay_fmpy_ssp(arm, law, ssp, parameter_set, stop_time)
    np.testing.assert_array_equal(got["time"], want["time"])
    worst = max(relative(k, got[k], want[k]) for k in ("q", "q_ref", "tau"))
    SUMMARIES.setdefault(f"fmpy simulate_ssp vs our replay of its exchange, worst relative difference ({parameter_set})", {})[(arm, law)] = f"{worst:.1e}"
    return got, want


@pytest.mark.parametrize("arm,law", LOOPS)
def test_fmpy_simulate_ssp_default_set(arm, law):
    compare_fmpy(arm, law, "nominal", DURATION)


@pytest.mark.parametrize("arm,law", LOOPS)
def test_fmpy_simulate_ssp_scenario_set(arm, law):
    compare_fmpy(arm, law, SCENARIO, DURATION)


# --- libcosim ------------------------------------------------------------------------------


def run_libcosim(path: str, components: dict[str, str], n: int, duration: float):
    """libcosim over an .ssp (or one of its .ssd files, extracted): q, q_ref, tau."""
    execution = CosimExecution.from_ssp_file(path)
    steps = round(duration * 1e9) // H_NS
    observer = CosimObserver.create_time_series(buffer_size=steps + 10)
    execution.add_observer(observer)
    watched = {"q": ("plant", "q"), "q_ref": ("trajectory", "q_ref"), "tau": ("controller", "tau")}
    refs = {}
    for key, (role, base) in watched.items():
        index = execution.slave_index_from_instance_name(role)
        assert index is not None, f"libcosim has no slave {role}"
        by_name = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
        refs[key] = (index, [by_name[f"{base}[{i}]"] for i in range(1, n + 1)])
        for ref in refs[key][1]:
            observer.start_time_series(index, ref, CosimVariableType.REAL)
    assert execution.simulate_until((steps + 1) * H_NS), f"libcosim failed: {execution.status()}"
    out = {}
    for key, (index, references) in refs.items():
        columns = []
        for ref in references:
            times, step_numbers, values = observer.time_series_real_samples(index, ref, 0, steps + 2)
            assert list(step_numbers)[: steps + 1] == list(range(steps + 1))
            columns.append(list(values)[: steps + 1])
        out[key] = np.array(columns).T
    return out


def compare_libcosim(arm, law, parameter_set, duration):
    ssp = ssp_path(arm, law)
    if parameter_set == "nominal":
        path = str(ssp)  # libcosim unpacks the .ssp and reads SystemStructure.ssd
    else:
        path = str(unpack_ssp(ssp) / ssd_file(parameter_set))  # the variant SSD of that set
    got = run_libcosim(path, {}, ARMS[arm], duration)
    params = component_parameters(ssp, parameter_set)
    want = run_closed_loop(
        arm, law, duration, plant_params=params["plant"], controller_params=params["controller"],
        trajectory_params=params["trajectory"], schedule="libcosim", fmu_dir=extract_fmus(ssp),
    )
    worst = max(relative("q", got["q"], want.q), relative("q_ref", got["q_ref"], want.q_ref), relative("tau", got["tau"], want.tau))
    SUMMARIES.setdefault(f"libcosim from_ssp_file vs our replay of its exchange, worst relative difference ({parameter_set})", {})[(arm, law)] = f"{worst:.1e}"
    return got, want


@pytest.mark.parametrize("arm,law", LOOPS)
def test_libcosim_ssp_default_set(arm, law):
    compare_libcosim(arm, law, "nominal", DURATION)


@pytest.mark.parametrize("arm,law", LOOPS)
def test_libcosim_ssp_scenario_set(arm, law):
    compare_libcosim(arm, law, SCENARIO, DURATION)


# --- what each exchange does to the RMSE -------------------------------------------------


def rmse(q_ref, q):
    return metrics(np.asarray(q_ref), np.asarray(q), np.zeros_like(np.asarray(q)))["rmse"]


@pytest.mark.parametrize("arm,law", [("rr", "fbl"), ("scara", "arfbl"), ("ur10", "smc_erl")])
def test_importer_rmse_against_the_spec_schedule(arm, law):
    """10 s (the default experiment) with the scenario set: RMSE under the Gauss–Seidel schedule,
    fmpy simulate_ssp and libcosim, all three from the package's parameters."""
    ssp = ssp_path(arm, law)
    params = component_parameters(ssp, SCENARIO)
    spec = run_closed_loop(
        arm, law, 10.0, plant_params=params["plant"], controller_params=params["controller"],
        trajectory_params=params["trajectory"], fmu_dir=extract_fmus(ssp),
    )
    got_fmpy, _ = compare_fmpy(arm, law, SCENARIO, 10.0)
    got_lc, _ = compare_libcosim(arm, law, SCENARIO, 10.0)
    r_spec, r_fmpy, r_lc = spec.metrics["rmse"], rmse(got_fmpy["q_ref"], got_fmpy["q"]), rmse(got_lc["q_ref"], got_lc["q"])
    assert len(got_fmpy["time"]) == 10_001  # accumulated time: one step past 10 s
    table = SUMMARIES.setdefault(f"RMSE over 10 s ({SCENARIO}): Gauss–Seidel schedule, fmpy simulate_ssp, libcosim", {})
    table[(arm, "law")] = law
    table[(arm, "Gauss–Seidel")] = f"{r_spec:.6g}"
    table[(arm, "fmpy")] = f"{r_fmpy:.6g}"
    table[(arm, "fmpy/GS - 1")] = f"{r_fmpy / r_spec - 1:+.1e}"
    table[(arm, "libcosim")] = f"{r_lc:.6g}"
    table[(arm, "libcosim/GS - 1")] = f"{r_lc / r_spec - 1:+.1e}"
    # A one-step delay at 1 ms moves the RMSE, but not by much: both still track.
    assert r_fmpy != r_spec and r_lc != r_spec
    assert abs(r_fmpy - r_spec) < 0.1 * r_spec and abs(r_lc - r_spec) < 0.1 * r_spec


# --- another exporter's plant ------------------------------------------------------------------


@cache
def foreign_plant_fmu() -> Path:
    """The pythonfmu RR plant of tests/python/foreign, built into a fresh directory."""
    script = Path(__file__).parent / "foreign" / "ForeignRrPlant.py"
    out = Path(tempfile.mkdtemp(prefix="foreign_plant_"))
    proc = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(out), "--no-external-tool"],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, f"pythonfmu build failed:\n{proc.stdout}\n{proc.stderr}"
    return out / "ForeignRrPlant.fmu"


def with_foreign_plant(tmp_path: Path, law: str) -> Path:
    """rr_<law>.ssp with resources/rr_plant.fmu replaced by the pythonfmu plant (SSD untouched)."""
    source, target = ssp_path("rr", law), tmp_path / f"rr_{law}_foreign_plant.ssp"
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as new:
        for item in old.infolist():
            data = foreign_plant_fmu().read_bytes() if item.filename == "resources/rr_plant.fmu" else old.read(item)
            new.writestr(item.filename, data)
    return target


def test_foreign_plant_runs_in_the_package(tmp_path):
    """The loop with another exporter's plant runs under fmpy and libcosim, and tracks like
    ours: the same exchange with our plant gives q equal to ≤ 1e-7 relative over 2 s
    (closed-form Python dynamics against robofmu's recursive algorithms: round-off only)."""
    law, stop = "fbl", 2.0
    foreign = with_foreign_plant(tmp_path, law)
    with zipfile.ZipFile(foreign) as archive, zipfile.ZipFile(io.BytesIO(archive.read("resources/rr_plant.fmu"))) as plant:
        assert b'generationTool="PythonFMU' in plant.read("modelDescription.xml")
    ours = run_fmpy(ssp_path("rr", law), "nominal", stop, 2)
    theirs = run_fmpy(foreign, "nominal", stop, 2)
    scale = float(np.max(np.abs(ours["q"])))
    diff_fmpy = float(np.max(np.abs(theirs["q"] - ours["q"]))) / scale
    assert diff_fmpy <= 1e-7, f"fmpy: foreign plant differs from ours by {diff_fmpy:.2e}"
    steps = round(stop / 1e-3)
    lc_ours = run_libcosim(str(ssp_path("rr", law)), {}, 2, stop)
    lc_theirs = run_libcosim(str(foreign), {}, 2, stop)
    diff_lc = float(np.max(np.abs(lc_theirs["q"] - lc_ours["q"]))) / scale
    assert diff_lc <= 1e-7, f"libcosim: foreign plant differs from ours by {diff_lc:.2e}"
    assert lc_theirs["q"].shape == (steps + 1, 2)
    SUMMARIES.setdefault("pythonfmu plant in rr_fbl.ssp vs ours, worst relative difference in q over 2 s", {})[("rr", "fbl")] = f"fmpy {diff_fmpy:.1e}, libcosim {diff_lc:.1e}"


def test_foreign_plant_refuses_what_it_cannot_model(tmp_path):
    """The perturbed set asks for a perturbation the foreign plant does not implement: the
    run fails at initialization instead of silently simulating the nominal arm."""
    foreign = with_foreign_plant(tmp_path, "fbl")
    with pytest.raises(Exception, match="fmi2ExitInitializationMode|Error"):
        run_fmpy(foreign, "perturbed", 0.01, 2)


# --- bad input: robofmu check-ssp --------------------------------------------------------------


def check_ssp(path: Path, *args: str):
    return subprocess.run([str(robofmu_cli()), "check-ssp", str(path), *args], capture_output=True, text=True, timeout=120)


def rewrite(source: Path, target: Path, edit) -> Path:
    """A copy of `source` whose entries pass through edit(name, bytes) -> bytes | None (None drops it)."""
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as new:
        for item in old.infolist():
            data = edit(item.filename, old.read(item))
            if data is not None:
                new.writestr(item.filename, data)
    return target


def test_check_ssp_accepts_every_package_and_variant():
    for arm, law in [("rr", "fbl"), ("ur10", "asmc")]:
        for parameter_set in SETS:
            proc = check_ssp(ssp_path(arm, law), "--ssd", ssd_file(parameter_set))
            assert proc.returncode == 0, proc.stderr
            assert "3 components" in proc.stdout and "valid" in proc.stdout


def test_check_ssp_refuses_bad_packages(tmp_path):
    ssp = ssp_path("rr", "arfbl")
    missing = rewrite(ssp, tmp_path / "missing.ssp", lambda n, d: None if n == "resources/rr_plant.fmu" else d)
    proc = check_ssp(missing)
    assert proc.returncode != 0 and "component plant" in proc.stderr and "resources/rr_plant.fmu is not in" in proc.stderr, proc.stderr

    def bad_connection(name, data):
        if name != "SystemStructure.ssd":
            return data
        return data.replace(b'startConnector="q[2]" endElement="controller" endConnector="q[2]"', b'startConnector="q[7]" endElement="controller" endConnector="q[2]"')

    proc = check_ssp(rewrite(ssp, tmp_path / "connection.ssp", bad_connection))
    assert proc.returncode != 0 and "connection plant.q[7] → controller.q[2]" in proc.stderr and "declares no variable q[7]" in proc.stderr, proc.stderr

    def bad_type(name, data):
        if name != "resources/perturbed/plant.ssv":
            return data
        return data.replace(b'<ssv:Integer value="1"/>', b'<ssv:Real value="1.5"/>', 1)

    proc = check_ssp(rewrite(ssp, tmp_path / "type.ssp", bad_type), "--ssd", "perturbed.ssd")
    assert proc.returncode != 0 and "resources/perturbed/plant.ssv, parameter seed" in proc.stderr and "Integer" in proc.stderr, proc.stderr
