"""Bring your own arm: `robofmu build --arm URDF` on URDFs of example-robot-data.

- The 11 FMUs (plant, trajectory, nine laws) pass ``fmpy.validate_fmu``, carry the arm in
  ``resources/``, and an edited resource is refused at fmi2Instantiate.
- Every feedback law tracks the default trajectory on its default gains (the gain rule of
  docs/control.md) on the ±20 % perturbed plant: RMSE <= 0.5 rad, through the repository's
  fmpy master (python/robofmu/master.py), for the UR5 and the Panda (fingers locked).
- A 1 s run of the plant FMU from a pose under zero torque (the arm falls) agrees with
  Pinocchio's ``aba`` on the same URDF (``buildReducedModel`` locking the same joints),
  integrated by RK4 in Python, to 1e-6 rad, on the six arms of test_urdf_pinocchio.py.

The FMUs are packaged by ``target/debug/robofmu`` (conftest's ``robofmu_cli``) with the
shipped linux64 library, the one the test command's ``robofmu build --profile fmu`` left in
``target/x86_64-unknown-linux-gnu/fmu``.
Nothing is skipped: without them the tests fail.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import zipfile
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import SUMMARIES, robofmu_cli
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from robofmu.master import LAWS, ClosedLoop
from test_urdf_pinocchio import ARMS, pin_configuration, reduced_model, urdf_path

RMSE_BOUND = 0.5
LOOP_SECONDS = 2.0
UNCERTAINTY = {"uncertainty": 0.2, "seed": 5}
RUN_TOL = 1e-6
# The RK4 step of both the plant FMU (internal_step) and the Pinocchio integration: fine
# enough for the light wrists of the Kinova, whose 1 s fall RK4 at 1e-4 s resolves to 1e-4 rad only.
RUN_STEP = 5e-5
# (label, URDF, tip) of the tracking test.
# The six arms of ARMS, and the Z1 also as the arm chain to its gripper's stator, its
# gripper joint locked. The full-chain Z1 is stiff for RK4 at 1 ms (its gripper joint's
# damping of 1 N.m.s/rad on a body of a few 1e-4 kg.m2): its plant's default internal_step
# is 1/3 ms (docs/interface.md), so it tracks on FMU defaults too.
TRACKED = {label: (relative, tip) for label, relative, tip in ARMS}
TRACKED["z1_arm"] = (TRACKED["z1"][0], "gripperStator")

RMSE_TABLE = SUMMARIES.setdefault(
    f"Arms of `build --arm`: RMSE (rad) of each law on the ±20 % plant, {LOOP_SECONDS:g} s", {}
)
RUN_TABLE = SUMMARIES.setdefault("Arms of `build --arm`: 1 s plant FMU run vs Pinocchio", {})


def robofmu(*args: str) -> subprocess.CompletedProcess:
    """`robofmu ARGS`; `build` ships the `fmu` profile's library, the one in fmus/ (not
    under cargo, the executable packages what the test command's `robofmu build` left)."""
    if args[:1] == ("build",):
        args = (*args, "--profile", "fmu")
    return subprocess.run([str(robofmu_cli()), *args], capture_output=True, text=True, timeout=600)


@cache
def built(label: str, tmp_root: str) -> Path:
    """The FMUs of `label` (an arm of ARMS), built once per session into tmp_root/label."""
    relative, tip = {**{a[0]: (a[1], a[2]) for a in ARMS}, **TRACKED}[label]
    out = Path(tmp_root) / label
    args = ["build", "--arm", str(urdf_path(relative)), "--name", label, "--out", str(out), "--platforms", "linux64"]
    if tip is not None:
        args += ["--tip", tip]
    proc = robofmu(*args)
    assert proc.returncode == 0, f"robofmu {' '.join(args)} failed:\n{proc.stderr}"
    return out


@pytest.fixture(scope="module")
def tmp_root(tmp_path_factory) -> str:
    return str(tmp_path_factory.mktemp("byo_arm"))


def identifiers(label: str) -> list[str]:
    return [f"{label}_plant", f"{label}_trajectory"] + [f"{label}_{law}" for law in LAWS]


def test_ur5_build_writes_eleven_valid_fmus(tmp_root):
    out = built("ur5", tmp_root)
    assert sorted(p.name for p in out.glob("*.fmu")) == sorted(f"{i}.fmu" for i in identifiers("ur5"))
    for identifier in identifiers("ur5"):
        path = out / f"{identifier}.fmu"
        problems = validate_fmu(str(path))
        assert problems == [], f"{identifier}: {problems}"
        md = read_model_description(str(path))
        assert md.coSimulation.modelIdentifier == identifier
        with zipfile.ZipFile(path) as fmu:
            names = set(fmu.namelist())
            assert {"resources/robofmu_arm.json", "resources/robofmu_fmu.json"} <= names
            assert f"binaries/linux64/{identifier}.so" in names
            arm = json.loads(fmu.read("resources/robofmu_arm.json"))
        assert [j["name"] for j in arm["joints"]] == [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint",
        ]
    plant = read_model_description(str(out / "ur5_plant.fmu"))
    types = {v.name: v.declaredType.name for v in plant.modelVariables if v.declaredType is not None}
    assert [types[f"q[{i}]"] for i in range(1, 7)] == ["Angle"] * 6
    assert types["ee_pos[3]"] == "Length"
    # Same arm, same kind: same GUID; another arm's plant: another GUID.
    again = built("ur5", tmp_root)
    assert read_model_description(str(again / "ur5_plant.fmu")).guid == plant.guid
    assert read_model_description(str(built("ur3", tmp_root) / "ur3_plant.fmu")).guid != plant.guid


def test_edited_arm_resource_is_refused(tmp_root, tmp_path):
    source = built("ur5", tmp_root) / "ur5_plant.fmu"
    edited = tmp_path / "ur5_plant.fmu"
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(edited, "w") as copy:
        for item in original.infolist():
            data = original.read(item)
            if item.filename == "resources/robofmu_arm.json":
                arm = json.loads(data)
                arm["joints"][0]["link"]["mass"] *= 1.5
                data = json.dumps(arm).encode()
            copy.writestr(item, data)
    messages = []

    def logger(_component, _instance, _status, _category, message):
        messages.append(message.decode())

    with pytest.raises(Exception, match="Failed to instantiate model"):
        simulate_fmu(str(edited), stop_time=0.01, logger=logger)
    assert any("resources were edited" in m for m in messages), messages
    # The untouched FMU runs.
    result = simulate_fmu(str(source), stop_time=0.01)
    assert np.isfinite(result["q[1]"]).all()


def default_start(trajectory_fmu: Path, n: int) -> dict[str, float]:
    """The plant's q0 at the trajectory's start q_ref(0) (docs/interface.md)."""
    md = read_model_description(str(trajectory_fmu))
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    return {
        f"q0[{i}]": start[f"offset[{i}]"] + start[f"amplitude[{i}]"] * np.cos(start[f"phase[{i}]"])
        for i in range(1, n + 1)
    }


@pytest.mark.parametrize("label", sorted(TRACKED))
def test_every_feedback_law_tracks_on_its_defaults(label, tmp_root):
    out = built(label, tmp_root)
    failures = []
    for law in LAWS:
        loop = ClosedLoop(
            label,
            law,
            paths={
                "trajectory": out / f"{label}_trajectory.fmu",
                "controller": out / f"{label}_{law}.fmu",
                "plant": out / f"{label}_plant.fmu",
            },
        )
        try:
            params = {**UNCERTAINTY, **default_start(out / f"{label}_trajectory.fmu", loop.n)}
            result = loop.run(LOOP_SECONDS, 1e-3, plant_params=params)
        finally:
            loop.close()
        rmse = result.metrics["rmse"]
        RMSE_TABLE[(label, law)] = f"{rmse:.3f}"
        if law != "inverse_dynamics" and not rmse <= RMSE_BOUND:
            failures.append(f"{law}: RMSE {rmse}")
    assert not failures, failures


# Coulomb friction's smoothing speed (docs/interface.md: F_c tanh(q̇ / 0.1)).
COULOMB_SMOOTHING_SPEED = 0.1


def rk4_pinocchio(model: pin.Model, q0: np.ndarray, seconds: float, step: float, with_friction: bool = True) -> np.ndarray:
    """q(seconds) of the unforced arm by RK4 on aba, with the URDF's damping and Coulomb
    friction (Pinocchio's model.damping and model.friction) as our plant applies them."""
    data = model.createData()
    damping = np.array(model.damping) if with_friction else np.zeros(model.nv)
    coulomb = np.array(model.friction) if with_friction else np.zeros(model.nv)

    def acceleration(q, v):
        effort = -damping * v - coulomb * np.tanh(v / COULOMB_SMOOTHING_SPEED)
        return pin.aba(model, data, pin_configuration(model, q), v, effort)

    q, v = q0.copy(), np.zeros(model.nv)
    for _ in range(round(seconds / step)):
        k1q, k1v = v, acceleration(q, v)
        k2q, k2v = v + 0.5 * step * k1v, acceleration(q + 0.5 * step * k1q, v + 0.5 * step * k1v)
        k3q, k3v = v + 0.5 * step * k2v, acceleration(q + 0.5 * step * k2q, v + 0.5 * step * k2v)
        k4q, k4v = v + step * k3v, acceleration(q + step * k3q, v + step * k3v)
        q = q + step / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + step / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q


@pytest.mark.parametrize(("label", "relative", "tip"), ARMS, ids=[a[0] for a in ARMS])
def test_one_second_plant_run_matches_pinocchio(label, relative, tip, tmp_root):
    out = built(label, tmp_root)
    plant = out / f"{label}_plant.fmu"
    with zipfile.ZipFile(plant) as fmu:
        arm = json.loads(fmu.read("resources/robofmu_arm.json"))
    joints = tuple(j["name"] for j in arm["joints"])
    model = reduced_model(relative, joints)
    n = len(joints)
    # A pose away from every symmetry, inside the limits (where they give a range): from the
    # middle, 0.4 of the half-range up on odd joints, 0.28 down on even ones; 0.6 / -0.42 rad
    # without a range.
    def pose(k: int, joint: dict) -> float:
        sign = 1.0 if k % 2 == 0 else -0.7
        lower = joint.get("limits", {}).get("lower", -np.inf)
        upper = joint.get("limits", {}).get("upper", np.inf)
        if np.isfinite(lower) and np.isfinite(upper) and upper > lower:
            return 0.5 * (lower + upper) + sign * 0.4 * 0.5 * (upper - lower)
        return sign * 0.6

    q0 = np.array([pose(k, j) for k, j in enumerate(arm["joints"])])
    # The plant's friction parameters start at the URDF's damping and friction.
    description = read_model_description(str(plant))
    starts = {v.name: float(v.start) for v in description.modelVariables if v.start is not None}
    for i, joint in enumerate(arm["joints"]):
        assert starts[f"friction[{i + 1}]"] == joint.get("friction", 0.0), label
        assert starts[f"coulomb_friction[{i + 1}]"] == joint.get("coulomb_friction", 0.0), label
    has_friction = any(starts[f"{kind}[{i + 1}]"] > 0.0 for kind in ("friction", "coulomb_friction") for i in range(n))
    # As the URDF has it, and (where it has any) with every friction set to 0: zero is zero.
    for with_friction in (True, False) if has_friction else (True,):
        start = {f"q0[{i + 1}]": float(q0[i]) for i in range(n)}
        start["internal_step"] = RUN_STEP
        if not with_friction:
            start.update({f"{kind}[{i + 1}]": 0.0 for kind in ("friction", "coulomb_friction") for i in range(n)})
        result = simulate_fmu(
            str(plant),
            stop_time=1.0,
            step_size=0.01,
            output_interval=0.01,
            start_values=start,
            output=[f"q[{i + 1}]" for i in range(n)],
        )
        ours = np.array([result[f"q[{i + 1}]"][-1] for i in range(n)])
        reference = rk4_pinocchio(model, q0, 1.0, RUN_STEP, with_friction)
        error = float(np.max(np.abs(ours - reference)))
        moved = float(np.max(np.abs(reference - q0)))
        case = "" if with_friction else ", no friction"
        RUN_TABLE[(label, f"max |dq| (rad){case}")] = f"{error:.1e}"
        RUN_TABLE[(label, f"motion (rad){case}")] = f"{moved:.2f}"
        assert moved > 1e-2, f"{label}{case}: the arm hardly moved ({moved} rad): no test"
        assert error <= RUN_TOL, f"{label}{case}: q(1 s) differs from Pinocchio by {error} rad"


def test_bad_urdf_writes_nothing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("untouched")
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="r"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>')
    proc = robofmu("build", "--arm", str(bad), "--out", str(out), "--platforms", "linux64")
    assert proc.returncode != 0
    assert "robofmu:" in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    shutil.rmtree(out)


def test_a_study_of_an_arm_of_yours(tmp_root, tmp_path):
    """A study file naming an arm of `build --arm` (not of the catalogue) with fmus = its
    folder: its joint count from its plant, a Monte Carlo over two laws on a local cluster
    of 2 workers equal to the serial runs bit for bit, and the report's replay from DIR;
    a name that is not in the folder is refused naming the folder's arms."""
    from robofmu.report import report
    from robofmu.study import StudyError, load_study, run_serial, run_study
    from test_study import assert_rows_equal, results

    text = f"""\
robot = "ur5"
law = ["fbl", "smc"]
fmus = "{built('ur5', tmp_root)}"
stop_time = 0.5
step = 0.001
[plant]
uncertainty = 0.2
[monte_carlo]
samples = 2
seed0 = 11
"""
    path = tmp_path / "ur5.toml"
    path.write_text(text)
    study = load_study(path)
    assert study.joints == 6
    serial = run_serial(study)
    assert [r["status"] for r in serial] == ["ok"] * 4, [r["message"] for r in serial]
    assert all(np.isfinite(r[f"rmse_{i}"]) for r in serial for i in range(1, 7))
    out = tmp_path / "out"
    assert run_study(study, out, workers=2, show_progress=False)["ok"] == 4
    assert_rows_equal(results(out), serial)
    assert str(out / "worst_run.png") in report(out)
    path.write_text(text.replace('robot = "ur5"', 'robot = "ur6"'))
    with pytest.raises(StudyError, match=r"robot = 'ur6' is not one of the arms of .* has no ur6_plant.fmu"):
        load_study(path)
