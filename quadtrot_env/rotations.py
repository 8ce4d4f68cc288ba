"""Small rotation helpers (quaternions are MuJoCo's ``(w, x, y, z)``; angles in rad).

Euler angles are roll-pitch-yaw in the z-y-x (yaw, then pitch, then roll) convention:
``R = Rz(yaw)·Ry(pitch)·Rx(roll)``, body frame to world frame.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray


def quat_to_rpy(quat: ArrayLike) -> NDArray[np.float64]:
    """Roll, pitch, yaw (rad) of unit quaternions ``(..., 4)``; returns ``(..., 3)``."""
    q = np.asarray(quat, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def gravity_to_roll_pitch(gravity: ArrayLike) -> NDArray[np.float64]:
    """Roll and pitch (rad) from a body-frame gravity direction ``(..., 3)``; returns ``(..., 2)``."""
    g = np.asarray(gravity, dtype=np.float64)
    roll = np.arctan2(-g[..., 1], -g[..., 2])
    pitch = np.arcsin(np.clip(g[..., 0] / np.maximum(np.linalg.norm(g, axis=-1), 1e-12), -1.0, 1.0))
    return np.stack([roll, pitch], axis=-1)


def rotation_xy(roll: ArrayLike, pitch: ArrayLike) -> NDArray[np.float64]:
    """``Rx(roll)·Ry(pitch)`` as ``(..., 3, 3)`` matrices."""
    r, p = np.asarray(roll, dtype=np.float64), np.asarray(pitch, dtype=np.float64)
    cr, sr, cp, sp = np.cos(r), np.sin(r), np.cos(p), np.sin(p)
    zero = np.zeros_like(cr * cp)
    return np.stack(
        [
            np.stack([cp, zero, sp], axis=-1),
            np.stack([sr * sp, cr + zero, -sr * cp], axis=-1),
            np.stack([-cr * sp, sr + zero, cr * cp], axis=-1),
        ],
        axis=-2,
    )


def turn_back(roll: ArrayLike, pitch: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """``(Rx(roll)·Ry(pitch))^T · p`` for vectors ``p (..., 3)``, with ``roll``/``pitch`` broadcasting
    against ``p[..., 0]``: the leg-vector compensation's rotation, without building matrices."""
    p = np.asarray(p, dtype=np.float64)
    r, q = np.asarray(roll, dtype=np.float64), np.asarray(pitch, dtype=np.float64)
    cr, sr, cp, sp = np.cos(r), np.sin(r), np.cos(q), np.sin(q)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    y1, z1 = cr * y + sr * z, -sr * y + cr * z  # Rx^T
    return np.stack([cp * x - sp * z1, y1, sp * x + cp * z1], axis=-1)  # Ry^T


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of two quaternions ``(4,)``."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    return out


def rotvec_to_quat(rotvec: np.ndarray) -> np.ndarray:
    """Quaternion ``(4,)`` of a rotation vector (axis × angle, rad)."""
    v = np.asarray(rotvec, dtype=np.float64)
    angle = float(np.linalg.norm(v))
    if angle == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    out = np.empty(4)
    mujoco.mju_axisAngle2Quat(out, v / angle, angle)
    return out


def rotation_y_quat(angle: float) -> np.ndarray:
    """Quaternion ``(4,)`` of a rotation by ``angle`` (rad) about y."""
    return np.array([math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0])
