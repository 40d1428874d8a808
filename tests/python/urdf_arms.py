"""URDF arms of the ``example-robot-data`` package in Pinocchio, as our loader reads them.

Our loader (``src/urdf.rs``) takes the chain from the root to a tip link, merges fixed
joints and locks everything beyond the chain at 0. Pinocchio parses the same file with its
own URDF parser; ``reduced_model`` locks, at the neutral configuration (0), every joint
that is not on the chain. Shared by ``test_urdf_pinocchio.py`` and
``benches/pinocchio/arms.py``.
"""

from __future__ import annotations

from importlib.metadata import distribution
from pathlib import Path

import numpy as np
import pinocchio as pin

# The package ships no Python module, only the files, under its cmeel prefix.
ROBOTS_DIR = Path(distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
# (label, URDF under example-robot-data's robots/, tip link or None for the longest chain)
ARMS = (
    ("ur5", "ur_description/urdf/ur5_robot.urdf", None),
    ("ur3", "ur_description/urdf/ur3_robot.urdf", None),
    # The arm chain: the hand and both fingers (one a mimic joint) are locked and lumped.
    ("panda", "panda_description/urdf/panda.urdf", "panda_link8"),
    ("pendulum", "double_pendulum_description/urdf/double_pendulum.urdf", None),
    # Continuous joints (Pinocchio: cos/sin coordinates); fingers locked.
    ("kinova", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    ("z1", "z1_description/urdf/z1.urdf", None),
    # Damping and Coulomb friction on every joint; a force-torque sensor link of 0.1 kg with
    # zero inertia (a point mass) fixed beyond the wrist; the whole chain, to the gripper.
    ("talos_left_arm", "talos_data/robots/talos_left_arm.urdf", None),
)


def urdf_path(relative: str) -> Path:
    return ROBOTS_DIR / relative


def reduced_model(relative: str, joints: tuple[str, ...]) -> pin.Model:
    """Pinocchio's model of the URDF with every joint but ``joints`` locked at neutral."""
    full = pin.buildModelFromUrdf(str(urdf_path(relative)))
    locked = [full.getJointId(name) for name in full.names[1:] if name not in joints]
    # Nothing to lock: the full model (buildReducedModel with an empty list trips over the
    # Z1's fixed joint and link that share the name "gripperStator").
    model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
    if tuple(model.names[1:]) != joints:
        raise ValueError(f"{relative}: Pinocchio's chain {list(model.names[1:])} is not {list(joints)}")
    return model


def pin_configuration(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Our joint angles as Pinocchio's configuration: (cos, sin) for continuous joints."""
    config = pin.neutral(model)
    for k, joint in enumerate(model.joints[1:]):
        if joint.nq == 2:
            config[joint.idx_q : joint.idx_q + 2] = [np.cos(q[k]), np.sin(q[k])]
        else:
            config[joint.idx_q] = q[k]
    return config


def chain_joints(relative: str, tip: str | None) -> tuple[str, ...]:
    """Pinocchio's reading of the chain our loader takes: the joints from the root to
    ``tip``'s joint or, without a tip, to the deepest joint."""
    full = pin.buildModelFromUrdf(str(urdf_path(relative)))
    if tip is not None:
        if not full.existFrame(tip):
            raise ValueError(f"{relative}: no link {tip!r}")
        last = full.frames[full.getFrameId(tip)].parentJoint
    else:
        last = max(range(1, full.njoints), key=lambda j: len(full.supports[j]))
    return tuple(full.names[j] for j in full.supports[last][1:])
