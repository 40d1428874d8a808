"""Our Rust dynamics against Pinocchio, an independent rigid-body library.

The Pinocchio arms (``pinocchio_arms.py``) are built from docs/conventions.md alone. First they
are checked on their own: the check values and RR closed forms of docs/conventions.md, and a plain-numpy
product of DH transforms. Then ``examples/dynamics_dump.rs`` prints our quantities at 50
random states per arm and each one is compared with Pinocchio's.

Nothing is skipped: if the dump cannot be built or run, the comparison tests fail.
"""

from __future__ import annotations

import json
import math
from functools import cache

import numpy as np
import pinocchio as pin
import pinocchio_arms as P
import pytest
from conftest import SUMMARIES, example, run_checked

ARMS = ("rr", "scara", "ur10")
COUNT = 50
SEED = 7
# Error measure: max |ours − pinocchio| / max(1, max |pinocchio|) over a sample's entries.
TOL = 1e-9

SUMMARY = SUMMARIES.setdefault("max error vs Pinocchio (|Δ| / max(1, |ref|), 50 states)", {})


# --- the Pinocchio model on its own ------------------------------------------------------

def _decimals(text: str) -> int:
    return len(text.split(".")[1]) if "." in text else 0


def _assert_printed(actual: np.ndarray, printed: list[str], what: str) -> None:
    """Agreement to every digit docs/conventions.md prints: within half a unit of the last printed digit."""
    for k, (x, text) in enumerate(zip(np.ravel(actual), printed, strict=True)):
        value = float(text)
        tol = 1e-9 if value == 0.0 else 0.5 * 10.0 ** (-_decimals(text)) + 1e-12
        assert abs(x - value) <= tol, f"{what}[{k}] = {x!r}, docs/conventions.md prints {text}"


def test_pinocchio_rr_check_values():
    a = P.arm("rr")
    q = np.zeros(2)
    _assert_printed(P.mass_matrix(a, q), ["0.929031", "0.104046", "0.104046", "0.048685"], "RR D(0)")
    _assert_printed(P.gravity(a, q), ["26.98847", "1.810328"], "RR g(0)")


def test_pinocchio_scara_check_values():
    a = P.arm("scara")
    _assert_printed(P.gravity(a, np.zeros(4)), ["0", "0", "147.15", "0"], "SCARA g(0)")


def test_pinocchio_ur10_check_values():
    a = P.arm("ur10")
    _assert_printed(
        P.gravity(a, np.zeros(6)), ["0", "-118.727", "-38.2297", "0.1962", "0", "0"], "UR10 g(0)"
    )


def test_pinocchio_rr_matches_spec_closed_forms():
    """docs/conventions.md's corrected two-link closed forms, D, C and g, at random states."""
    m1, m2, l1, lc1, lc2, i1, i2, g = 7.848, 4.49, 0.3, 0.1554, 0.0411, 0.176, 0.0411, 9.81
    a = P.arm("rr")
    rng = np.random.default_rng(1)
    for _ in range(50):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)
        c2 = math.cos(q[1])
        d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + i1 + i2
        d12 = m2 * (lc2**2 + l1 * lc2 * c2) + i2
        d22 = m2 * lc2**2 + i2
        d = np.array([[d11, d12], [d12, d22]])
        h = -m2 * l1 * lc2 * math.sin(q[1])
        c = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
        c12 = math.cos(q[0] + q[1])
        gv = np.array([(m1 * lc1 + m2 * l1) * g * math.cos(q[0]) + m2 * lc2 * g * c12, m2 * lc2 * g * c12])
        np.testing.assert_allclose(P.mass_matrix(a, q), d, rtol=0, atol=1e-12)
        np.testing.assert_allclose(P.gravity(a, q), gv, rtol=0, atol=1e-11)
        np.testing.assert_allclose(P.rnea(a, q, qd, qdd), d @ qdd + c @ qd + gv, rtol=0, atol=1e-11)


def _dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Eq. 3.1 written out: Rz(θ) Tz(d) Tx(a) Rx(α)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
    )


def _dh_forward(spec: P.ArmSpec, q: np.ndarray) -> list[np.ndarray]:
    frames, t = [np.eye(4)], np.eye(4)
    for j, qi in zip(spec.joints, q, strict=True):
        if j.kind == "R":
            t = t @ _dh(j.theta + qi, j.d, j.a, j.alpha)
        else:
            t = t @ _dh(j.theta, j.d + qi, j.a, j.alpha)
        frames.append(t)
    return frames


@pytest.mark.parametrize("name", ARMS)
def test_pinocchio_kinematics_match_plain_dh_product(name):
    """Joint and end-effector placements against eq. 3.1 multiplied out in numpy, and each
    link's mass, centre of mass and inertia against table values expressed in frame i."""
    a = P.arm(name)
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, a.spec.dof)
        frames = _dh_forward(a.spec, q)
        pin.framesForwardKinematics(a.model, a.data, q)
        ee = a.data.oMf[a.ee_frame]
        np.testing.assert_allclose(ee.homogeneous, frames[-1], rtol=0, atol=1e-12)
        for i in range(1, a.spec.dof + 1):
            # joint i's axis is z(i-1), through the origin of frame i-1 (revolute joints)
            oMi = a.data.oMi[i]
            np.testing.assert_allclose(oMi.rotation[:, 2], frames[i - 1][:3, 2], rtol=0, atol=1e-12)
            if a.spec.joints[i - 1].kind == "R":
                np.testing.assert_allclose(oMi.translation, frames[i - 1][:3, 3], rtol=0, atol=1e-12)
        for i, link in enumerate(a.spec.links, start=1):
            com_world = frames[i] @ np.array([*link.com, 1.0])
            pin_com = a.data.oMi[i].act(a.model.inertias[i].lever)
            np.testing.assert_allclose(pin_com, com_world[:3], rtol=0, atol=1e-12)
            # inertia about the COM, axes of frame i, seen in the base frame
            r_pin, r_dh = a.data.oMi[i].rotation, frames[i][:3, :3]
            np.testing.assert_allclose(
                r_pin @ a.model.inertias[i].inertia @ r_pin.T, r_dh @ link.inertia @ r_dh.T, rtol=0, atol=1e-12
            )
            assert a.model.inertias[i].mass == link.mass


# --- our Rust dynamics against Pinocchio -------------------------------------------------


@cache
def rust_dump(name: str) -> tuple[dict, ...]:
    dump = run_checked([example("dynamics_dump"), "--arm", name, "--count", COUNT, "--seed", SEED])
    samples = tuple(json.loads(line) for line in dump.splitlines() if line.strip())
    assert len(samples) == COUNT, f"dump printed {len(samples)} samples, expected {COUNT}"
    return samples


@cache
def pin_arm(name: str) -> P.PinArm:
    return P.arm(name)


def _expected(a: P.PinArm, s: dict, quantity: str) -> np.ndarray:
    q, qd, qdd = (np.array(s[k], dtype=float) for k in ("q", "qd", "qdd"))
    friction = np.array(s["friction"], dtype=float)  # viscous F q̇ (eq. 4.1): zero nominally
    if quantity == "mass_matrix":
        return P.mass_matrix(a, q)
    if quantity == "tau":
        return P.rnea(a, q, qd, qdd) + friction * qd
    if quantity == "gravity":
        return P.gravity(a, q)
    if quantity == "qdd_forward":
        return P.aba(a, q, qd, np.array(s["tau"], dtype=float) - friction * qd)
    if quantity == "ee_position":
        return P.ee_position(a, q)
    if quantity == "jacobian":
        return P.jacobian(a, q)
    if quantity == "kinetic_energy":
        return np.array(P.kinetic_energy(a, q, qd))
    raise KeyError(quantity)


QUANTITIES = ("mass_matrix", "tau", "gravity", "qdd_forward", "ee_position", "jacobian", "kinetic_energy")


@pytest.mark.parametrize("quantity", QUANTITIES)
@pytest.mark.parametrize("name", ARMS)
def test_rust_matches_pinocchio(name, quantity):
    a = pin_arm(name)
    samples = rust_dump(name)
    worst, worst_k = 0.0, -1
    for k, s in enumerate(samples):
        assert s["arm"] == name
        assert len(s["q"]) == a.spec.dof
        ours = np.array(s[quantity], dtype=float)
        ref = _expected(a, s, quantity)
        assert ours.shape == ref.shape, f"{quantity}: shape {ours.shape}, Pinocchio {ref.shape}"
        err = float(np.max(np.abs(ours - ref))) / max(1.0, float(np.max(np.abs(ref))))
        if err > worst:
            worst, worst_k = err, k
    SUMMARY[(name, quantity)] = f"{worst:.1e}"
    if worst > TOL:
        s = samples[worst_k]
        ref = _expected(a, s, quantity)
        pytest.fail(
            f"{name} {quantity}: error {worst:.3e} > {TOL:.0e} at sample {worst_k}\n"
            f"q = {s['q']}\nqd = {s['qd']}\nqdd = {s['qdd']}\n"
            f"ours       = {np.array(s[quantity]).tolist()}\npinocchio  = {ref.tolist()}",
            pytrace=False,
        )


@pytest.mark.parametrize("name", ARMS)
def test_rust_forward_dynamics_inverts_inverse_dynamics(name):
    """Our own round trip: qdd_forward = FD(q, qd, ID(q, qd, qdd)) gives back qdd."""
    worst = 0.0
    for s in rust_dump(name):
        qdd, back = np.array(s["qdd"]), np.array(s["qdd_forward"])
        worst = max(worst, float(np.max(np.abs(back - qdd))) / max(1.0, float(np.max(np.abs(qdd)))))
    SUMMARY[(name, "fd(id) round trip")] = f"{worst:.1e}"
    assert worst <= TOL, f"{name}: FD(ID(qdd)) differs from qdd by {worst:.3e}"
