"""The three arms of docs/conventions.md built in Pinocchio, independently of our Rust code.

Everything here is taken from docs/conventions.md and the thesis' tables 5.1–5.8, never from
``src/dynamics``: it is the oracle the Rust dynamics are checked against.

Standard DH (eq. 3.1): ``T(i-1, i) = Rz(θi) Tz(di) Tx(ai) Rx(αi)``. Joint i moves about, or
along, z(i-1); link i is rigid with frame i, its centre of mass and its inertia (about the
centre of mass, axes of frame i) are given in frame i.

In Pinocchio each joint frame J_i is placed so that its motion is the DH joint's:

* revolute joint i (JointModelRZ): ``J_i = F_{i-1} · Rz(q_i)`` (every θ offset is zero in
  the tables), so ``F_i = J_i · Tz(d_i) Tx(a_i) Rx(α_i)``;
* prismatic joint i (JointModelPZ) with ``d_i = q_i + d_offset``:
  ``J_i = F_{i-1} · Rz(θ_i) Tz(d_offset) · Tz(q_i)``, so ``F_i = J_i · Tx(a_i) Rx(α_i)``.

So the placement of joint i in its parent joint's frame is ``after(i-1) · before(i)``, where
``before`` is the fixed transform from F_{i-1} to the unmoved joint frame and ``after`` the
fixed transform from the joint frame to F_i. Link i's inertia is appended to joint i at the
placement ``after(i)`` (it is expressed in frame i); the end-effector frame ``ee`` is F_N.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import pi

import numpy as np
import pinocchio as pin

G = 9.81


@dataclass(frozen=True)
class DhJoint:
    """One DH row. For a revolute joint θ is the variable (offset ``theta``); for a
    prismatic joint d is the variable: ``d = q + d``."""

    kind: str  # "R" or "P"
    theta: float
    d: float
    a: float
    alpha: float


@dataclass(frozen=True)
class Link:
    mass: float
    com: tuple[float, float, float]  # in frame i
    inertia: np.ndarray  # 3×3 about the COM, axes of frame i


@dataclass(frozen=True)
class ArmSpec:
    name: str
    joints: tuple[DhJoint, ...]
    links: tuple[Link, ...]
    gravity: tuple[float, float, float]

    @property
    def dof(self) -> int:
        return len(self.joints)


def cylinder(m: float, r: float, length: float) -> np.ndarray:
    """docs/conventions.md: I = diag(m(3r²+l²)/12, m(3r²+l²)/12, m r²/2), axis z_i, in frame i."""
    side = m * (3.0 * r * r + length * length) / 12.0
    return np.diag([side, side, m * r * r / 2.0])


def rr_spec() -> ArmSpec:
    """Tables 5.1, 5.2 and docs/conventions.md: COM at x = −(a_i − lc_i) in frame i, I_i about z."""
    l1, l2 = 0.3, 0.15
    m1, m2 = 7.848, 4.49
    lc1, lc2 = 0.1554, 0.0411
    i1, i2 = 0.176, 0.0411
    return ArmSpec(
        name="rr",
        joints=(DhJoint("R", 0.0, 0.0, l1, 0.0), DhJoint("R", 0.0, 0.0, l2, 0.0)),
        links=(
            Link(m1, (-(l1 - lc1), 0.0, 0.0), np.diag([0.0, 0.0, i1])),
            Link(m2, (-(l2 - lc2), 0.0, 0.0), np.diag([0.0, 0.0, i2])),
        ),
        gravity=(0.0, -G, 0.0),
    )


def scara_spec() -> ArmSpec:
    """Tables 5.4, 5.5 (links 1–4; link 0 is the fixed base)."""
    rows = [  # m, px, py, pz, r, l
        (20.0, -0.25, 0.0, 0.0, 0.1, 0.5),
        (15.0, -0.2, 0.0, 0.0, 0.1, 0.4),
        (10.0, 0.0, 0.0, 0.15, 0.1, 0.3),
        (5.0, -0.1, 0.0, 0.0, 0.1, 0.2),
    ]
    return ArmSpec(
        name="scara",
        joints=(
            DhJoint("R", 0.0, 0.5, 0.5, 0.0),
            DhJoint("R", 0.0, -0.005, 0.4, 0.0),
            DhJoint("P", 0.0, -0.15, 0.0, 0.0),  # d3 = q3 − 0.15
            DhJoint("R", 0.0, -0.005, 0.2, 0.0),
        ),
        links=tuple(Link(m, (px, py, pz), cylinder(m, r, l)) for m, px, py, pz, r, l in rows),
        gravity=(0.0, 0.0, -G),
    )


def ur10_spec() -> ArmSpec:
    """Table 5.7 with d5 = 0.1157 (docs/conventions.md), table 5.8 as printed."""
    rows = [  # m, px, py, pz, r, l
        (7.1, 0.021, 0.0, 0.027, 0.2, 0.1273),
        (12.7, 0.382, 0.0, 0.158, 0.15, 0.612),
        (4.27, 0.24, 0.0, 0.068, 0.15, 0.5723),
        (2.0, 0.01, 0.007, 0.018, 0.1, 0.163941),
        (2.0, 0.0, 0.007, 0.018, 0.1, 0.1157),
        (0.365, 0.0, 0.0, -0.026, 0.1, 0.0922),
    ]
    return ArmSpec(
        name="ur10",
        joints=(
            DhJoint("R", 0.0, 0.1273, 0.0, pi / 2),
            DhJoint("R", 0.0, 0.0, -0.612, 0.0),
            DhJoint("R", 0.0, 0.0, -0.5723, 0.0),
            DhJoint("R", 0.0, 0.163941, 0.0, pi / 2),
            DhJoint("R", 0.0, 0.1157, 0.0, -pi / 2),
            DhJoint("R", 0.0, 0.0922, 0.0, 0.0),
        ),
        links=tuple(Link(m, (px, py, pz), cylinder(m, r, l)) for m, px, py, pz, r, l in rows),
        gravity=(0.0, 0.0, -G),
    )


SPECS = {"rr": rr_spec, "scara": scara_spec, "ur10": ur10_spec}


def _rz(theta: float) -> pin.SE3:
    c, s = np.cos(theta), np.sin(theta)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.zeros(3))


def _rx(alpha: float) -> pin.SE3:
    c, s = np.cos(alpha), np.sin(alpha)
    return pin.SE3(np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]), np.zeros(3))


def _translation(x: float, y: float, z: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([x, y, z], dtype=float))


def _before_after(j: DhJoint) -> tuple[pin.SE3, pin.SE3]:
    """(F_{i-1} → unmoved joint frame, joint frame → F_i)."""
    if j.kind == "R":
        return _rz(j.theta), _translation(0.0, 0.0, j.d) * _translation(j.a, 0.0, 0.0) * _rx(j.alpha)
    if j.kind == "P":
        return _rz(j.theta) * _translation(0.0, 0.0, j.d), _translation(j.a, 0.0, 0.0) * _rx(j.alpha)
    raise ValueError(j.kind)


@dataclass
class PinArm:
    spec: ArmSpec
    model: pin.Model
    data: pin.Data
    ee_frame: int


def build(spec: ArmSpec) -> PinArm:
    model = pin.Model()
    model.name = spec.name
    parent = 0  # universe
    previous_after = pin.SE3.Identity()  # base frame F_0 is the universe frame
    for k, (joint, link) in enumerate(zip(spec.joints, spec.links, strict=True), start=1):
        before, after = _before_after(joint)
        joint_model = pin.JointModelRZ() if joint.kind == "R" else pin.JointModelPZ()
        jid = model.addJoint(parent, joint_model, previous_after * before, f"joint{k}")
        inertia = pin.Inertia(link.mass, np.array(link.com, dtype=float), np.asarray(link.inertia, dtype=float))
        model.appendBodyToJoint(jid, inertia, after)
        model.addJointFrame(jid)
        parent, previous_after = jid, after
    ee = model.addFrame(pin.Frame("ee", parent, previous_after, pin.FrameType.OP_FRAME))
    model.gravity = pin.Motion(np.array(spec.gravity, dtype=float), np.zeros(3))
    return PinArm(spec, model, model.createData(), ee)


def arm(name: str) -> PinArm:
    return build(SPECS[name]())


# --- quantities, in the conventions of our Rust API -------------------------------------


def mass_matrix(a: PinArm, q: np.ndarray) -> np.ndarray:
    m = pin.crba(a.model, a.data, q).copy()
    return np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle only


def rnea(a: PinArm, q, qd, qdd) -> np.ndarray:
    return pin.rnea(a.model, a.data, q, qd, qdd).copy()


def gravity(a: PinArm, q) -> np.ndarray:
    return pin.computeGeneralizedGravity(a.model, a.data, q).copy()


def aba(a: PinArm, q, qd, tau) -> np.ndarray:
    return pin.aba(a.model, a.data, q, qd, tau).copy()


def ee_position(a: PinArm, q) -> np.ndarray:
    pin.framesForwardKinematics(a.model, a.data, q)
    return a.data.oMf[a.ee_frame].translation.copy()


def jacobian(a: PinArm, q) -> np.ndarray:
    """6×N: linear velocity of the end-effector origin (base frame) first, angular second,
    which is also Pinocchio's order for a Jacobian."""
    return pin.computeFrameJacobian(a.model, a.data, q, a.ee_frame, pin.LOCAL_WORLD_ALIGNED).copy()


def kinetic_energy(a: PinArm, q, qd) -> float:
    return float(pin.computeKineticEnergy(a.model, a.data, q, qd))
