"""Shared fixtures: the shipped model, the Menagerie reference model and their kinematics.

The reference model (README, "Run the tests") lives in ``shared/reference/`` beside the repository
checkout (read-only, never copied into the repo): the nearest folder above the checkout that has
it, or the file named by ``QUADTROT_REFERENCE_XML``. Tests that need it are skipped with a clear
reason when it is absent.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadtrot_env import constants as C
from quadtrot_env.kinematics import RobotKinematics
from quadtrot_env.model import load_model

REFERENCE_IN_SHARED = Path("shared") / "reference" / "anymal_c_menagerie_collision.xml"


def _reference_xml() -> Path:
    if os.environ.get("QUADTROT_REFERENCE_XML"):
        return Path(os.environ["QUADTROT_REFERENCE_XML"]).expanduser()
    checkout = Path(__file__).resolve().parents[1]
    found = [folder / REFERENCE_IN_SHARED for folder in checkout.parents if (folder / REFERENCE_IN_SHARED).is_file()]
    return found[0] if found else checkout.parent / REFERENCE_IN_SHARED  # the documented place


REFERENCE_XML = _reference_xml()

ROBOTS = ("ours", "reference")


@pytest.fixture(scope="session")
def reference_xml_path() -> Path:
    """Path of the Menagerie ANYmal C reference (skips the test when it is missing)."""
    if not REFERENCE_XML.is_file():
        pytest.skip(
            f"reference model not found at {REFERENCE_XML} (shared/reference/ beside the checkout, or "
            "QUADTROT_REFERENCE_XML; see README)"
        )
    return REFERENCE_XML


@pytest.fixture(scope="session")
def our_model() -> mujoco.MjModel:
    """The shipped scene (robot + floor)."""
    return load_model()


@pytest.fixture(scope="session")
def reference_model(reference_xml_path: Path) -> mujoco.MjModel:
    """The Menagerie reference, loaded through :func:`load_model` (IMU sensors added)."""
    return load_model(reference_xml_path)


@pytest.fixture(scope="session")
def our_kin(our_model: mujoco.MjModel) -> RobotKinematics:
    return RobotKinematics.from_model(our_model)


@pytest.fixture(scope="session")
def reference_kin(reference_model: mujoco.MjModel) -> RobotKinematics:
    return RobotKinematics.from_model(reference_model)


@pytest.fixture(params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> tuple[mujoco.MjModel, RobotKinematics]:
    """``(model, kinematics)`` for each of the two robots in turn."""
    if request.param == "ours":
        return request.getfixturevalue("our_model"), request.getfixturevalue("our_kin")
    return request.getfixturevalue("reference_model"), request.getfixturevalue("reference_kin")


def _mujoco_feet(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    """Foot-geom centres in the base frame by MuJoCo's own ``mj_kinematics``, base at identity.

    ``q`` has shape ``(..., 4, 3)`` in quadtrot's joint order; returns ``(..., 4, 3)``.
    """
    q = np.asarray(q, dtype=np.float64)
    data = mujoco.MjData(model)
    base = model.body(C.BASE_BODY_NAME)
    base_qadr = int(model.jnt_qposadr[base.jntadr[0]])
    joint_qadr = [int(model.jnt_qposadr[model.joint(n).id]) for n in C.JOINT_NAMES]
    foot_ids = [model.geom(n).id for n in C.FOOT_GEOM_NAMES]
    flat = q.reshape(-1, C.N_JOINTS)
    out = np.empty((flat.shape[0], C.N_LEGS, 3))
    for k, qk in enumerate(flat):
        data.qpos[:] = model.qpos0
        data.qpos[base_qadr : base_qadr + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        data.qpos[joint_qadr] = qk
        mujoco.mj_kinematics(model, data)
        R_wb = data.xmat[base.id].reshape(3, 3)
        out[k] = (data.geom_xpos[foot_ids] - data.xpos[base.id]) @ R_wb
    return out.reshape(q.shape)


@pytest.fixture(scope="session")
def mujoco_feet() -> Callable[[mujoco.MjModel, np.ndarray], np.ndarray]:
    """``f(model, q) -> feet``: MuJoCo's FK of the foot-geom centres in the base frame."""
    return _mujoco_feet


def nominal_stance(kin: RobotKinematics, base_height: float = 0.50) -> np.ndarray:
    """Walking posture as the env builds it: feet under HFE, zero-angle lateral offset, base at
    ``base_height`` above the ground."""
    feet = kin.hip_positions.copy()
    feet[:, 1] = kin.foot_positions(np.zeros((C.N_LEGS, 3)))[:, 1]
    feet[:, 2] = -(base_height - kin.foot_radius)
    return feet


@pytest.fixture(scope="session")
def nominal_feet() -> Callable[[RobotKinematics], np.ndarray]:
    """``f(kin) -> (4, 3)`` nominal walking stance in the base frame."""
    return nominal_stance
