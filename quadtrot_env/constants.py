"""Every MJCF name the package looks up, in one place.

Leg order is ANYmal's ``LF, RF, LH, RH`` (left-front, right-front, left-hind, right-hind) for
bodies, joints, actuators and every ``(..., 4, 3)`` array in the package. The paper lists its
legs as ``LF, LH, RF, RH``; :data:`PAPER_LEG_ORDER` maps between the two at the edges.
"""

from __future__ import annotations

LEG_NAMES: tuple[str, ...] = ("LF", "RF", "LH", "RH")
"""Leg order used everywhere in quadtrot (the robot model's order)."""

PAPER_LEG_NAMES: tuple[str, ...] = ("LF", "LH", "RF", "RH")
"""Leg order of the paper's tables and figures."""

PAPER_LEG_ORDER: tuple[int, ...] = tuple(LEG_NAMES.index(n) for n in PAPER_LEG_NAMES)
"""Index into quadtrot's leg axis that yields the paper's order: ``x[..., PAPER_LEG_ORDER, :]``."""

JOINT_SUFFIXES: tuple[str, ...] = ("HAA", "HFE", "KFE")
"""Hip abduction/adduction, hip flexion/extension, knee flexion/extension."""

JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEG_NAMES for j in JOINT_SUFFIXES)
ACTUATOR_NAMES: tuple[str, ...] = JOINT_NAMES
FOOT_GEOM_NAMES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEG_NAMES)
THIGH_BODY_NAMES: tuple[str, ...] = tuple(f"{leg}_THIGH" for leg in LEG_NAMES)
BASE_BODY_NAME = "base"
FLOOR_GEOM_NAME = "floor"
IMU_SITE_NAME = "imu"

IMU_QUAT_SENSOR = "imu_quat"
IMU_GYRO_SENSOR = "imu_gyro"
IMU_ACC_SENSOR = "imu_acc"

DIAGONAL_PAIRS: tuple[tuple[str, str], ...] = (("LF", "RH"), ("RF", "LH"))
"""Trot pairs: legs of a pair swing together; pair 0 swings first."""

N_LEGS = len(LEG_NAMES)
N_JOINTS = len(JOINT_NAMES)
