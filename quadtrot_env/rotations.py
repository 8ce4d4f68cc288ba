"""Rotation helpers, each written once (quaternions are MuJoCo's ``(w, x, y, z)``; angles in rad).

Euler angles are roll-pitch-yaw in the z-y-x (yaw, then pitch, then roll) convention:
``R = Rz(yaw)·Ry(pitch)·Rx(roll)``, body frame to world frame.

The scalar helpers (:func:`wrap_angle`, :func:`rpy_of_quat`, :func:`yaw_of_quat`, :func:`mul_quat`,
:func:`rotvec_quat`) are compiled with numba: the step kernels of :mod:`quadtrot_env.step_math`
and :mod:`quadtrot_env.kinematics` call them (their modules list this one in ``DEPENDS``, see
:mod:`quadtrot_env.jit`), and the numpy-facing functions below are thin loops over them, so each
formula has one implementation. :func:`mul_quat` and :func:`rotvec_quat` reproduce MuJoCo's
``mju_mulQuat`` and numpy's ``np.linalg.norm`` + ``mju_axisAngle2Quat`` bit for bit (the IMU
noise model was written with those; the tests check it).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload
from numpy.typing import ArrayLike, NDArray

from quadtrot_env import jit

# --- compiled scalar helpers -------------------------------------------------------------------


def fma(a: float, b: float, c: float) -> float:
    """``a·b + c`` rounded once (a fused multiply-add); compiled to the hardware instruction."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


@intrinsic
def _llvm_fma(typingctx, a, b, c):
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fn, args)

    return sig, codegen


@overload(fma)
def _fma_compiled(a, b, c):
    def impl(a, b, c):
        return _llvm_fma(float(a), float(b), float(c))

    return impl


@njit(cache=True)
def wrap_angle(angle: float) -> float:
    """Angle wrapped to ``[-π, π)`` (rad)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def yaw_of_quat(w: float, x: float, y: float, z: float) -> float:
    """Yaw (rad, z-y-x) of the unit quaternion ``(w, x, y, z)``."""
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@njit(cache=True)
def rpy_of_quat(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad, z-y-x) of the unit quaternion ``(w, x, y, z)``: the one quaternion to
    Euler conversion of the package (the observation's heading, the base motion, :func:`quat_to_rpy`)."""
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return roll, pitch, yaw_of_quat(w, x, y, z)


@njit(cache=True)
def mul_quat(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Hamilton product ``a ⊗ b`` into ``out`` (may alias ``a`` or ``b``), summed as MuJoCo's
    ``mju_mulQuat`` is compiled: the four products of each component added in pairs."""
    r0 = (a[0] * b[0] - a[1] * b[1]) + (-(a[2] * b[2]) - a[3] * b[3])
    r1 = (a[0] * b[1] + a[1] * b[0]) + (a[2] * b[3] - a[3] * b[2])
    r2 = (a[0] * b[2] - a[1] * b[3]) + (a[2] * b[0] + a[3] * b[1])
    r3 = (a[0] * b[3] + a[1] * b[2]) + (-(a[2] * b[1]) + a[3] * b[0])
    out[0], out[1], out[2], out[3] = r0, r1, r2, r3


@njit(cache=True)
def rotvec_quat(vx: float, vy: float, vz: float, out: np.ndarray) -> None:
    """Quaternion of the rotation vector ``(vx, vy, vz)`` (axis × angle, rad) into ``out``. The angle
    is the vector's norm accumulated as one fused multiply-add per entry (as ``np.linalg.norm``
    computes it through BLAS ``ddot``), the rest as ``mju_axisAngle2Quat``."""
    angle = math.sqrt(fma(vz, vz, fma(vy, vy, vx * vx)))
    if angle == 0.0:
        out[0], out[1], out[2], out[3] = 1.0, 0.0, 0.0, 0.0
        return
    s = math.sin(angle * 0.5)
    out[0] = math.cos(angle * 0.5)
    out[1], out[2], out[3] = (vx / angle) * s, (vy / angle) * s, (vz / angle) * s


@njit(cache=True)
def _rpy_rows(quat: np.ndarray, out: np.ndarray) -> None:
    for i in range(quat.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = rpy_of_quat(quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3])


# --- numpy-facing functions --------------------------------------------------------------------


def quat_to_rpy(quat: ArrayLike) -> NDArray[np.float64]:
    """Roll, pitch, yaw (rad) of unit quaternions ``(..., 4)``; returns ``(..., 3)``."""
    q = np.asarray(quat, dtype=np.float64)
    flat = np.ascontiguousarray(q.reshape(-1, 4))
    out = np.empty((flat.shape[0], 3))
    _rpy_rows(flat, out)
    return out.reshape(*q.shape[:-1], 3)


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


def turn_back_yaw(yaw: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """``Rz(yaw)^T · p`` for vectors ``p (..., 3)``, with ``yaw`` broadcasting against ``p[..., 0]``:
    commanding it to the stance feet turns the body by ``yaw`` about the vertical."""
    p = np.asarray(p, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = p[..., 0], p[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y, p[..., 2]], axis=-1)


def quat_multiply(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of two quaternions ``(4,)`` (:func:`mul_quat`)."""
    out = np.empty(4)
    mul_quat(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64), out)
    return out


def rotvec_to_quat(rotvec: ArrayLike) -> np.ndarray:
    """Quaternion ``(4,)`` of a rotation vector (axis × angle, rad) (:func:`rotvec_quat`)."""
    v = np.asarray(rotvec, dtype=np.float64)
    out = np.empty(4)
    rotvec_quat(float(v[0]), float(v[1]), float(v[2]), out)
    return out


def rotation_y_quat(angle: float) -> np.ndarray:
    """Quaternion ``(4,)`` of a rotation by ``angle`` (rad) about y."""
    return np.array([math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0])


DEPENDS = ()
"""Modules whose code the compiled functions here read (none: they are the leaves)."""
_DEPENDENCY_KEY = jit.dependency_key(*DEPENDS)


@njit(cache=True)
def _compiled_dependency_key() -> int:
    return _DEPENDENCY_KEY


jit.guard(globals(), _compiled_dependency_key, _DEPENDENCY_KEY)
