"""Arms loaded from URDF files that we did not write, against Pinocchio on the same files.

``examples/urdf_dump.rs`` loads a URDF of the ``example-robot-data`` package with our
loader (``src/urdf.rs``: the chain from the root to a tip, fixed joints merged, everything
beyond the chain locked at 0) and prints our mass matrix, bias forces n(q, q̇), gravity,
inverse and forward dynamics at random states. Pinocchio parses the same file with its own
URDF parser; ``buildReducedModel`` locks, at the neutral configuration (0), every joint
that is not on our chain. Each quantity must agree to 1e-9 relative:
max |ours − Pinocchio| / max |Pinocchio| per sample.

Nothing is skipped: if the dump cannot be built or run, the tests fail.
"""

from __future__ import annotations

import json
from functools import cache

import numpy as np
import pinocchio as pin
import pytest
import urdf_arms
from conftest import SUMMARIES, example, run_checked
from urdf_arms import ARMS, ROBOTS_DIR, pin_configuration, urdf_path

COUNT = 20
SEED = 3
TOL = 1e-9

SUMMARY = SUMMARIES.setdefault(f"URDF arms: max relative error vs Pinocchio ({COUNT} states)", {})


def test_robots_dir_found():
    assert urdf_path(ARMS[0][1]).is_file(), f"example-robot-data's UR5 not under {ROBOTS_DIR}"


@cache
def rust_dump(relative: str, tip: str | None) -> tuple[dict, tuple[dict, ...]]:
    args = ["--arm", str(urdf_path(relative)), "--count", str(COUNT), "--seed", str(SEED)]
    if tip is not None:
        args += ["--tip", tip]
    out = run_checked([example("urdf_dump"), *args])
    lines = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert len(lines) == COUNT + 1, f"dump printed {len(lines)} lines, expected {COUNT + 1}"
    return lines[0], tuple(lines[1:])


reduced_model = cache(urdf_arms.reduced_model)


def relative_error(ours, reference) -> float:
    ours, reference = np.asarray(ours, dtype=float), np.asarray(reference, dtype=float)
    return float(np.max(np.abs(ours - reference)) / np.max(np.abs(reference)))


@pytest.mark.parametrize(("label", "relative", "tip"), ARMS, ids=[a[0] for a in ARMS])
def test_urdf_dynamics_match_pinocchio(label, relative, tip):
    header, samples = rust_dump(relative, tip)
    joints = tuple(header["joints"])
    model = reduced_model(relative, joints)
    data = model.createData()
    assert model.nv == len(joints)
    np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -9.81])
    viscous, coulomb = np.array(header["friction"]), np.array(header["coulomb_friction"])

    def friction(qd: np.ndarray) -> np.ndarray:
        """F q̇ + F_c tanh(q̇ / v_s): the URDF's damping and friction, as src/dynamics applies them."""
        return viscous * qd + coulomb * np.tanh(qd / header["coulomb_smoothing_speed"])

    worst = dict.fromkeys(("mass_matrix", "nonlinear_effects", "gravity", "tau", "qdd_forward"), 0.0)
    for s in samples:
        q, qd, qdd = (np.array(s[k]) for k in ("q", "qd", "qdd"))
        config = pin_configuration(model, q)
        mass = pin.crba(model, data, config)
        mass = np.triu(mass) + np.triu(mass, 1).T
        expected = {
            "mass_matrix": mass,
            "nonlinear_effects": pin.nonLinearEffects(model, data, config, qd) + friction(qd),
            "gravity": pin.computeGeneralizedGravity(model, data, config),
            "tau": pin.rnea(model, data, config, qd, qdd) + friction(qd),
            "qdd_forward": pin.aba(model, data, config, qd, np.array(s["tau"]) - friction(qd)),
        }
        for quantity, reference in expected.items():
            worst[quantity] = max(worst[quantity], relative_error(s[quantity], reference))
    for quantity, error in worst.items():
        SUMMARY[(label, quantity)] = f"{error:.1e}"
    assert max(worst.values()) <= TOL, f"{label}: {worst}"


def test_panda_chain_is_the_arm_with_the_hand_lumped():
    header, _ = rust_dump("panda_description/urdf/panda.urdf", "panda_link8")
    assert header["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    # The default (longest) chain runs into a finger.
    default, _ = rust_dump("panda_description/urdf/panda.urdf", None)
    assert len(default["joints"]) == 8 and default["joints"][-1].startswith("panda_finger_joint")
