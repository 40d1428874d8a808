"""Study files that name an SSP package (`ssp = "…/rr_fbl.ssp"`, `parameter_set = "…"`)
instead of robot/law/fmus (python/robofmu/study.py, python/robofmu/ssp.py): the rows equal
the equivalent robot/law study's bit for bit (both the Gauss–Seidel schedule of docs/interface.md); a list
of packages on a local 2-worker Dask cluster equals the serial runs; bad input (a missing
package, an unknown parameter set, a key no component declares, a wrong type, broken SSDs
and parameter sets inside the package) is refused before anything runs, naming the element.

Budget: 0.5 s RR loops, about 20 runs and one cluster start-up.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from robofmu.master import FMU_DIR
from robofmu.study import StudyError, load_study, run_serial, run_study
from test_study import assert_rows_equal, results
from thesis_scenarios import REPO_ROOT

SSP_DIR = FMU_DIR / "ssp"
METRICS = ("status", "message", "seed", "rmse", "rmse_1", "rmse_2", "max_abs_tau", "chattering", "max_abs_error")
# The `perturbed` set of rr_fbl.ssp for the plant: thesis table 5.3, "No Error"
# (robofmu::scenarios), written out here by hand for the robot/law study.
PERTURBED_PLANT = """\
uncertainty = 0.2
payload_mass = 0.2
"friction[1]" = 0.1
"friction[2]" = 0.1
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text.format(fmus=FMU_DIR, ssp=os.path.relpath(SSP_DIR, tmp_path)))
    return path


def assert_same_bits(got: list[dict], want: list[dict]):
    assert len(got) == len(want) > 0
    for i, (a, b) in enumerate(zip(got, want)):
        for column in METRICS:
            x, y = a[column], b[column]
            if isinstance(y, float):
                assert np.float64(x).tobytes() == np.float64(y).tobytes(), f"row {i} {column}: {x!r} vs {y!r}"
            else:
                assert x == y, f"row {i} {column}: {x!r} vs {y!r}"


@pytest.mark.parametrize(
    "parameter_set,plant",
    [(None, ""), ("perturbed", PERTURBED_PLANT)],
    ids=["ssd-bindings", "perturbed"],
)
def test_ssp_study_equals_the_robot_law_study(tmp_path, parameter_set, plant):
    """rr_fbl.ssp with its own bindings (nominal) or `perturbed`, a K_P sweep and two
    seeds: every row equals the robot/law study with the same plant start values."""
    chosen = f'parameter_set = "{parameter_set}"\n' if parameter_set else ""
    common = '\nstop_time = 0.5\nstep = 0.001\n[controller]\nkd = 15.0\n[sweep]\n"controller.kp" = [60.0, 120.0]\n[monte_carlo]\nsamples = 2\nseed0 = 4\n'
    ssp = load_study(write(tmp_path, 'ssp = "{ssp}/rr_fbl.ssp"\n' + chosen + common, "ssp.toml"))
    classic = load_study(write(tmp_path, 'robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\n' + common + "[plant]\n" + plant, "classic.toml"))
    got, want = run_serial(ssp), run_serial(classic)
    assert_same_bits(got, want)
    assert all(r["status"] == "ok" for r in got), [r["message"] for r in got]
    assert [(r["ssp"], r["law"], r["controller.kp"], r["seed"]) for r in got] == [("rr_fbl", "fbl", kp, s) for kp in (60.0, 120.0) for s in (4, 5)]
    # The parameter set matters: perturbed and nominal differ.
    if parameter_set:
        assert ssp.system_start["rr_fbl"]["plant"]["uncertainty"] == 0.2
        nominal = load_study(write(tmp_path, 'ssp = "{ssp}/rr_fbl.ssp"\n' + common, "nominal.toml"))
        assert run_serial(nominal, nominal.runs()[:1])[0]["rmse"] != got[0]["rmse"]


def test_list_of_packages_on_two_dask_workers_equals_serial(tmp_path):
    """ssp = [rr_fbl, rr_smc] (relative to the study file), the constant-disturbance set,
    three seeds each: the FMUs inside the packages travel to the workers; rows equal serial."""
    path = write(
        tmp_path,
        'ssp = ["{ssp}/rr_fbl.ssp", "{ssp}/rr_smc.ssp"]\nparameter_set = "constant_disturbance"\n'
        "stop_time = 0.5\nstep = 0.001\n[monte_carlo]\nsamples = 3\nseed0 = 1\n",
    )
    study = load_study(path)
    serial = run_serial(study)
    assert [(r["ssp"], r["law"]) for r in serial] == [("rr_fbl", "fbl")] * 3 + [("rr_smc", "smc")] * 3
    assert all(r["status"] == "ok" for r in serial), [r["message"] for r in serial]
    assert len({r["rmse"] for r in serial}) == 6
    tally = run_study(study, tmp_path / "out", workers=2, show_progress=False)
    assert tally == {"runs": 6, "already": 0, "ok": 6, "failed": 0}
    rows = results(tmp_path / "out")
    assert_rows_equal(rows, serial)
    assert [r["ssp"] for r in sorted(rows, key=lambda r: r["run"])] == [r["ssp"] for r in sorted(serial, key=lambda r: r["run"])]
    assert len({r["worker"] for r in rows}) == 2, "both workers ran"
    assert sorted(p.name for p in (tmp_path / "out/ssp").iterdir()) == ["rr_fbl.ssp", "rr_smc.ssp"]
    # Started again: nothing to do.
    assert run_study(study, tmp_path / "out", workers=0, show_progress=False)["already"] == 6


def test_report_replays_the_worst_ssp_run(tmp_path):
    """`report` reruns the worst run from DIR/fmus through System and checks its RMSE."""
    path = write(tmp_path, 'ssp = "{ssp}/rr_rfbl.ssp"\nparameter_set = "time_varying_disturbance"\nstop_time = 0.5\nstep = 0.001\n[monte_carlo]\nsamples = 2\n')
    out = tmp_path / "out"
    assert run_study(load_study(path), out, workers=0, show_progress=False)["ok"] == 2
    proc = subprocess.run([sys.executable, "-m", "robofmu.study", "report", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (out / "worst_run.png").stat().st_size > 0
    assert "| rfbl | rr_rfbl | 2 | 0 |" in (out / "summary.md").read_text()


def test_example_study_file():
    study = load_study(REPO_ROOT / "examples/studies/rr_ssp_perturbed.toml")
    assert list(study.systems) == ["rr_fbl", "rr_rfbl"] and len(study.runs()) == 2 * 20


# --- bad input -----------------------------------------------------------------------------


def broken_package(tmp_path: Path, member: str, edit) -> Path:
    """rr_fbl.ssp with `member` rewritten by `edit(text)` (or removed when edit is None)."""
    target = tmp_path / "broken" / "rr_fbl.ssp"
    target.parent.mkdir(exist_ok=True)
    with zipfile.ZipFile(SSP_DIR / "rr_fbl.ssp") as source, zipfile.ZipFile(target, "w") as out:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == member:
                if edit is None:
                    continue
                text = data.decode()
                changed = edit(text)
                assert changed != text, f"the edit changed nothing in {member}"
                data = changed.encode()
            out.writestr(info, data)
    return target


STUDY = 'ssp = "{path}"\nstop_time = 0.5\nstep = 0.001\n'
BAD = [
    ("missing package", "nothing.ssp", None, None, "", "nothing.ssp: no such SSP package"),
    ("unknown set", None, None, None, 'parameter_set = "perturbd"\n', "no parameter set 'perturbd'"),
    ("unknown key", None, None, None, "[plant]\nuncertainity = 0.2\n", "rr_fbl.ssp component plant (resources/rr_plant.fmu) declares no parameter 'uncertainity'"),
    ("wrong type", None, None, None, "[plant]\nseed = 1.5\n", "seed is Integer, got float"),
    ("vector too long", None, None, None, '[controller]\n"kp[3]" = 1.0\n', "component controller (resources/rr_fbl.fmu) declares no parameter 'kp[3]'"),
    ("robot and ssp", None, None, None, 'robot = "rr"\n', "given with ssp"),
    ("libcosim schedule", None, None, None, 'schedule = "libcosim"\n', "runs the \"spec\" schedule only"),
    (
        "connection to a missing variable",
        None,
        "SystemStructure.ssd",
        lambda t: t.replace('startConnector="q[2]"', 'startConnector="q[7]"'),
        "",
        "SystemStructure.ssd, connection plant.q[7] → controller.q[2]: resources/rr_plant.fmu declares no variable q[7]",
    ),
    (
        "connection not by name",
        None,
        "SystemStructure.ssd",
        lambda t: t.replace('startElement="controller" startConnector="tau[1]" endElement="plant" endConnector="tau[1]"', 'startElement="controller" startConnector="tau[2]" endElement="plant" endConnector="tau[1]"'),
        "",
        "connection controller.tau[2] → plant.tau[1]: the study runner's master couples outputs and inputs of the same name",
    ),
    (
        "parameter set of the wrong type",
        None,
        "resources/perturbed/plant.ssv",
        lambda t: t.replace('<ssv:Integer value="1"/>', '<ssv:Real value="1.0"/>'),
        'parameter_set = "perturbed"\n',
        "resources/perturbed/plant.ssv, parameter seed: given as Real, but resources/rr_plant.fmu declares seed Integer",
    ),
    ("FMU missing from the package", None, "resources/rr_plant.fmu", None, "", "component plant: its FMU resources/rr_plant.fmu is not in the package"),
]


@pytest.mark.parametrize("label,package,member,edit,extra,culprit", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_refused_before_anything_runs(tmp_path, label, package, member, edit, extra, culprit):
    if member is not None:
        package = broken_package(tmp_path, member, edit)
    elif package is None:
        package = SSP_DIR / "rr_fbl.ssp"
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(path=package) + extra)
    with pytest.raises(StudyError) as error:
        load_study(path)
    assert culprit in str(error.value), str(error.value)
    assert str(path) in str(error.value)


def test_bad_package_on_the_command_line(tmp_path):
    """The CLI: exit 2, the message on stderr, no output folder made."""
    package = broken_package(tmp_path, "SystemStructure.ssd", lambda t: t.replace('startConnector="q[2]"', 'startConnector="q[7]"'))
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(path=package))
    proc = subprocess.run(
        [sys.executable, "-m", "robofmu.study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "resources/rr_plant.fmu declares no variable q[7]" in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_start_values_by_component_and_package(tmp_path):
    """The set's values, then [plant], then [controller.<package stem>] for that package only."""
    path = write(
        tmp_path,
        'ssp = ["{ssp}/rr_fbl.ssp", "{ssp}/rr_smc.ssp"]\nparameter_set = "perturbed"\nstop_time = 0.5\nstep = 0.001\n'
        "[plant]\nuncertainty = 0.25\n[controller.rr_fbl]\nkd = 9.0\n",
    )
    study = load_study(path)
    fbl, smc = (r.start for r in study.runs())
    assert fbl["plant"]["uncertainty"] == smc["plant"]["uncertainty"] == 0.25
    assert fbl["plant"]["payload_mass"] == 0.2  # from the set
    assert fbl["controller"]["kd[1]"] == fbl["controller"]["kd[2]"] == 9.0
    assert "kd[1]" not in smc["controller"] and smc["controller"] == study.system_start["rr_smc"]["controller"]


def test_ssd_connections_are_the_masters():
    """What the loader accepts (the SSD's connections, checked against connections_by_name)
    is what System couples."""
    from robofmu.master import System, connections_by_name
    from robofmu.ssp import read_ssp

    package = read_ssp(SSP_DIR / "rr_asmc.ssp")
    system = System({c: package.fmu_file(c) for c in package.components})
    try:
        assert system.connections() == package.connections == connections_by_name({c: x.md for c, x in package.components.items()})
        assert len(package.connections) == 12
    finally:
        system.close()
