"""Leg kinematics: the paper's modified-DH leg, and the exact ANYmal leg read from a MuJoCo model.

Two models of a leg live here.

* **The paper's leg** (SPEC §2-3): a planar-offset chain in modified Denavit-Hartenberg form
  (Craig's convention), lengths :data:`PAPER_LEG`. :func:`mdh_fk` gives the foot pose in the leg
  base frame {0}; :func:`geometric_ik` inverts it in closed form on either knee branch.
* **The robot's leg** (:class:`RobotKinematics`): ANYmal's hip has forward and lateral offsets, so
  the planar chain is not exact. The geometry (hip, thigh, shank and foot offsets, joint axis signs
  and limits) is read from any MjModel with quadtrot's joint and foot names, and FK/IK are exact.

Everything is vectorised numpy over leading dimensions, except the robot's closed-form IK: one
numba-compiled loop over the legs of any batch, which :meth:`RobotKinematics.inverse` and the
env's one-step fast path :meth:`RobotKinematics.solve` share. Units: metres and radians. Leg
order is ``LF, RF, LH, RH`` (:data:`quadtrot_env.constants.LEG_NAMES`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Literal

import mujoco
import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from quadtrot_env import constants as C
from quadtrot_env import jit, layout, rotations, tables
from quadtrot_env.rotations import wrap_angle
from quadtrot_env.tables import OUTCOME

Array = NDArray[np.float64]
Branch = Literal["elbow", "knee"]

IK_TOLERANCE = 1e-6
"""A solution whose FK misses the target by more than this (m) is reported as ``success=False``."""

_AXIS_TOLERANCE = 1e-6


@dataclass(frozen=True)
class PaperLeg:
    """Link lengths of the paper's leg (m): L1 hip offset, L2 thigh, L3 shank (SPEC §2)."""

    L1: float
    L2: float
    L3: float


PAPER_LEG = PaperLeg(L1=0.07559, L2=0.27270, L3=0.33700)
"""The paper's leg, recovered from its own FK verification poses (SPEC §2)."""


@dataclass(frozen=True)
class IKResult:
    """Result of an inverse-kinematics call.

    Attributes:
        q: joint angles (rad), shape ``(..., 3)`` for one leg or ``(..., 4, 3)`` for the robot.
        success: ``True`` where the target was reached within :data:`IK_TOLERANCE` without
            clamping to the workspace or the joint limits; shape ``q.shape[:-1]``.
        residual: distance (m) between the foot reached by ``q`` and the target, ``q.shape[:-1]``.
    """

    q: Array
    success: NDArray[np.bool_]
    residual: Array


def _finite(x: ArrayLike, name: str) -> Array:
    arr = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name} must be finite; got {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}")
    return arr


def _check_last_dims(arr: Array, dims: tuple[int, ...], name: str) -> None:
    if arr.shape[arr.ndim - len(dims) :] != dims or arr.ndim < len(dims):
        raise ValueError(f"{name} must have shape (..., {', '.join(map(str, dims))}); got {arr.shape}")


# --------------------------------------------------------------------------------------------
# The paper's leg: modified DH
# --------------------------------------------------------------------------------------------


def mdh_transform(a: ArrayLike, alpha: ArrayLike, d: ArrayLike, theta: ArrayLike) -> Array:
    """Modified-DH (Craig) link transform ``T(i-1 -> i)``, shape ``(..., 4, 4)``.

    ``T = RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d)`` with ``a = a_(i-1)``,
    ``alpha = alpha_(i-1)`` (rad), ``d = d_i`` and ``theta = theta_i`` (rad); inputs broadcast.
    """
    a, alpha, d, theta = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (a, alpha, d, theta)))
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    T = np.zeros((*a.shape, 4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 3] = ct, -st, a
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st * ca, ct * ca, -sa, -d * sa
    T[..., 2, 0], T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = st * sa, ct * sa, ca, d * ca
    T[..., 3, 3] = 1.0
    return T


def mdh_table(leg: PaperLeg = PAPER_LEG) -> Array:
    """The paper's MDH table (SPEC §2) as rows ``(a_(i-1), alpha_(i-1), d_i, theta_offset_i)``."""
    return np.array(
        [
            [0.0, 0.0, 0.0, 0.0],
            [leg.L1, -np.pi / 2, 0.0, 0.0],
            [leg.L2, 0.0, 0.0, 0.0],
            [leg.L3, 0.0, 0.0, 0.0],
        ]
    )


def mdh_fk(q: ArrayLike, leg: PaperLeg = PAPER_LEG) -> Array:
    """Foot pose ``0T4`` of the paper's leg in its base frame {0}, shape ``(..., 4, 4)``.

    Args:
        q: joint angles ``(θ1 HAA, θ2 HFE, θ3 KFE)`` in rad, shape ``(..., 3)``.
        leg: link lengths.

    The product ``0T1·1T2·2T3·3T4`` of :func:`mdh_transform` over :func:`mdh_table`; its
    translation is ``(c1·(L1+L2·c2+L3·c23), s1·(L1+L2·c2+L3·c23), -(L2·s2+L3·s23))``.
    """
    q = _finite(q, "q")
    _check_last_dims(q, (3,), "q")
    table = mdh_table(leg)
    theta = np.concatenate([q, np.zeros((*q.shape[:-1], 1))], axis=-1)
    T = mdh_transform(table[:, 0], table[:, 1], table[:, 2], theta + table[:, 3])
    return T[..., 0, :, :] @ T[..., 1, :, :] @ T[..., 2, :, :] @ T[..., 3, :, :]


def geometric_ik(p: ArrayLike, leg: PaperLeg = PAPER_LEG, branch: Branch = "elbow") -> IKResult:
    """Closed-form IK of the paper's leg (SPEC §3, with its **[fix]**).

    Args:
        p: foot position in the leg base frame {0} (m), shape ``(..., 3)``.
        leg: link lengths.
        branch: ``"elbow"`` gives θ3 ≤ 0, ``"knee"`` θ3 ≥ 0. With z0 pointing forward, θ3 < 0 puts
            the knee behind the hip-foot line (ANYmal's front legs), θ3 > 0 in front (hind legs).

    The paper prints ``θ2 = atan(Pz/r) + acos((L2²+M²-L3²)/(2·L2·M))`` and
    ``θ3 = π - acos((L2²+L3²-M²)/(2·L2·L3))`` with ``r = sqrt(Px²+Py²) - L1`` and
    ``M = sqrt(Pz²+r²)``. **[fix]** Those lines pair "+acos" in θ2 with a positive θ3, which is
    neither branch of the FK. With ``u = -Pz`` the pair ``(r, u)`` is a planar two-link chain with
    angles θ2 and θ2+θ3; with β, γ the two acos terms above, the branches are
    ``θ3 = +(π-γ), θ2 = atan2(u, r) - β`` (knee) and ``θ3 = -(π-γ), θ2 = atan2(u, r) + β`` (elbow).
    Unreachable targets are clamped to the workspace boundary and flagged ``success=False``.
    """
    if branch not in ("elbow", "knee"):
        raise ValueError(f"branch must be 'elbow' or 'knee'; got {branch!r}")
    p = _finite(p, "p")
    _check_last_dims(p, (3,), "p")
    px, py, pz = p[..., 0], p[..., 1], p[..., 2]
    theta1 = np.arctan2(py, px)
    r = np.hypot(px, py) - leg.L1
    u = -pz
    M = np.hypot(r, u)
    M_safe = np.maximum(M, 1e-12)
    beta = np.arccos(np.clip((leg.L2**2 + M**2 - leg.L3**2) / (2 * leg.L2 * M_safe), -1.0, 1.0))
    gamma = np.arccos(np.clip((leg.L2**2 + leg.L3**2 - M**2) / (2 * leg.L2 * leg.L3), -1.0, 1.0))
    sign = -1.0 if branch == "elbow" else 1.0
    theta3 = sign * (np.pi - gamma)
    theta2 = np.arctan2(u, r) - sign * beta
    q = np.stack([theta1, theta2, theta3], axis=-1)
    residual = np.linalg.norm(mdh_fk(q, leg)[..., :3, 3] - p, axis=-1)
    return IKResult(q=q, success=residual <= IK_TOLERANCE, residual=residual)


# --------------------------------------------------------------------------------------------
# The robot's leg, read from a MuJoCo model
# --------------------------------------------------------------------------------------------


def _rotate(axis: Array, c: Array, s: Array, v: Array) -> Array:
    """Rodrigues: rotate ``v (..., 3)`` about unit ``axis (..., 3)`` by the angle (cos ``c``, sin ``s``)."""
    c, s = c[..., None], s[..., None]
    dot = np.sum(axis * v, axis=-1, keepdims=True)
    return v * c + np.cross(axis, v) * s + axis * dot * (1.0 - c)


# Columns of a leg table (RobotKinematics._leg_table): HAA position (x, y, z), the sagittal chain's
# lateral offset dy, the (x, z) of the HFE, KFE and foot offsets, A² + B², 2AB of the two links,
# knee angle offset, knee sign, and per joint the axis sign, lower and upper limit.
_COL_HAA, _COL_DY, _COL_HFE, _COL_KFE, _COL_FOOT, _COL_SUM_SQ, _COL_TWO_AB = 0, 3, 4, 6, 8, 10, 11
_COL_KNEE0, _COL_KNEE_SIGN, _COL_AXIS_SIGN, _COL_Q_MIN, _COL_Q_MAX = 12, 13, 14, 17, 20
_CLAMP_SLACK = 1.0 + 1e-12
_O_IK_CLAMPED = OUTCOME.index("ik_clamped")


@njit(cache=True)
def _ik_leg(p: Array, c: Array, q: Array) -> bool:
    """Closed-form IK of one foot target ``p (3,)`` with leg table row ``c``: angles into ``q (3,)``;
    returns whether the target was clamped (out of reach or past a joint limit)."""
    vx, vy, vz = p[0] - c[_COL_HAA], p[1] - c[_COL_HAA + 1], p[2] - c[_COL_HAA + 2]
    ratio = c[_COL_DY] / max(math.hypot(vy, vz), 1e-12)
    clamped = abs(ratio) > _CLAMP_SLACK
    t1 = math.atan2(vz, vy) + math.acos(min(max(ratio, -1.0), 1.0))
    uz = math.cos(t1) * vz - math.sin(t1) * vy
    Z, X = uz - c[_COL_HFE + 1], vx - c[_COL_HFE]  # target relative to HFE
    cos_k = (Z * Z + X * X - c[_COL_SUM_SQ]) / c[_COL_TWO_AB]
    clamped |= abs(cos_k) > _CLAMP_SLACK
    t3 = c[_COL_KNEE0] + c[_COL_KNEE_SIGN] * math.acos(min(max(cos_k, -1.0), 1.0))
    c3, s3 = math.cos(t3), math.sin(t3)
    fx, fz = c[_COL_FOOT], c[_COL_FOOT + 1]
    wz = c[_COL_KFE + 1] + c3 * fz - s3 * fx
    wx = c[_COL_KFE] + s3 * fz + c3 * fx
    q[0], q[1], q[2] = t1, math.atan2(X, Z) - math.atan2(wx, wz), t3
    for j in range(3):
        angle = wrap_angle(q[j]) * c[_COL_AXIS_SIGN + j]
        q[j] = min(max(angle, c[_COL_Q_MIN + j]), c[_COL_Q_MAX + j])
        clamped |= q[j] != angle
    return clamped


@njit(cache=True)
def _ik_closed_form(p: Array, table: Array, q: Array) -> bool:
    """Closed-form IK of foot targets ``p (m, 3)`` (m, base frame; row ``r`` is leg ``r % 4``, so a
    ``(..., 4, 3)`` batch flattens to rows), compiled: writes the angles into ``q (m, 3)`` and
    returns whether any target was clamped (out of reach or past a joint limit).

    HAA first: after un-rotating about x, the sagittal chain's y is its constant lateral offset
    dy. Then HFE and KFE from the two-link chain (links A = KFE offset, B = foot offset) in the
    (z, x) plane, where a rotation about +y turns (z, x) by +θ, on the branch ``knee_sign``.
    Angles are wrapped to [-π, π), signed by the joint axes, and clamped to the limits.
    """
    clamped = False
    for r in range(p.shape[0]):
        clamped |= _ik_leg(p[r], table[r % table.shape[0]], q[r])
    return clamped


@njit(cache=True)
def solve_rows(p: Array, table: Array, rows: np.ndarray, q: Array, outcome: np.ndarray) -> None:
    """:func:`_ik_closed_form` for the listed robots of a batch: targets ``p (n, 4, 3)``, angles into
    ``q (n, 4, 3)``, and per robot whether any of its targets was clamped into the ``ik_clamped``
    column of ``outcome (n, ...)`` (:data:`~quadtrot_env.tables.OUTCOME`)."""
    for r in rows:
        clamped = False
        for leg in range(p.shape[1]):
            clamped |= _ik_leg(p[r, leg], table[leg], q[r, leg])
        outcome[r, _O_IK_CLAMPED] = clamped


@dataclass(frozen=True)
class RobotKinematics:
    """Exact kinematics of an ANYmal-like robot's four legs, in the base frame {B}.

    Geometry, in the base frame at zero joint angles, over legs LF, RF, LH, RH:

    * ``haa_pos (4, 3)``: HAA joint position (m).
    * ``hfe_offset``, ``kfe_offset (4, 3)``: HFE relative to HAA, KFE relative to HFE (m).
    * ``foot_offset (4, 3)``: foot-sphere centre relative to KFE (m).
    * ``axes (4, 3, 3)``: unit joint axes (HAA ≈ ±x, HFE and KFE ≈ ±y), as the model states them.
    * ``q_min``, ``q_max (4, 3)``: joint limits (rad); ``foot_radius (4,)`` (m).
    * ``knee_sign (4,)``: IK branch, ±1, chosen so front legs bend as elbows, hind legs as knees.

    FK: ``p = haa + R(a1, q1)·(hfe + R(a2, q2)·(kfe + R(a3, q3)·foot))`` with ``R(a, q)`` the
    rotation about axis ``a`` by ``q``. IK is closed form on the ideal axes (±x, ±y); when a
    model's axes deviate from those by rounding (the Menagerie file's quaternions are printed to
    six digits), two Newton steps on the exact FK polish the answer to machine precision.
    """

    haa_pos: Array
    hfe_offset: Array
    kfe_offset: Array
    foot_offset: Array
    axes: Array
    q_min: Array
    q_max: Array
    foot_radius: Array
    knee_sign: Array

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> RobotKinematics:
        """Read the leg geometry from ``model`` at zero joint angles (any MjModel with quadtrot's
        joint and foot names: the shipped asset and the Menagerie reference alike).

        Raises:
            ValueError: a joint axis is not parallel to base x (HAA) or base y (HFE, KFE).
        """
        data = mujoco.MjData(model)
        data.qpos[:] = model.qpos0
        base = model.body(C.BASE_BODY_NAME)
        if base.jntnum[0] > 0:
            adr = model.jnt_qposadr[base.jntadr[0]]
            data.qpos[adr : adr + 7] = (0, 0, 0, 1, 0, 0, 0)
        for name in C.JOINT_NAMES:
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = 0.0
        mujoco.mj_kinematics(model, data)
        R_wb, p_wb = data.xmat[base.id].reshape(3, 3), data.xpos[base.id]

        anchors = np.zeros((C.N_LEGS, 3, 3))
        axes = np.zeros((C.N_LEGS, 3, 3))
        limits = np.tile([-np.inf, np.inf], (C.N_LEGS, 3, 1))
        feet = np.zeros((C.N_LEGS, 3))
        radius = np.zeros(C.N_LEGS)
        for i, leg in enumerate(C.LEG_NAMES):
            for j, suffix in enumerate(C.JOINT_SUFFIXES):
                jid = model.joint(f"{leg}_{suffix}").id
                anchors[i, j] = (data.xanchor[jid] - p_wb) @ R_wb
                axes[i, j] = data.xaxis[jid] @ R_wb
                ideal = np.eye(3)[0 if j == 0 else 1]
                if abs(abs(axes[i, j] @ ideal) - 1.0) > _AXIS_TOLERANCE:
                    raise ValueError(f"joint {leg}_{suffix}: axis {axes[i, j]} is not parallel to base {ideal}")
                if model.jnt_limited[jid]:
                    limits[i, j] = model.jnt_range[jid]
            gid = model.geom(f"{leg}_foot").id
            feet[i] = (data.geom_xpos[gid] - p_wb) @ R_wb
            radius[i] = model.geom_size[gid, 0]
        kin = cls(
            haa_pos=anchors[:, 0],
            hfe_offset=anchors[:, 1] - anchors[:, 0],
            kfe_offset=anchors[:, 2] - anchors[:, 1],
            foot_offset=feet - anchors[:, 2],
            axes=axes,
            q_min=limits[..., 0],
            q_max=limits[..., 1],
            foot_radius=radius,
            knee_sign=np.ones(C.N_LEGS),
        )
        return replace(kin, knee_sign=kin._elbow_front_knee_hind_branches())

    # --- derived geometry ------------------------------------------------------------------

    @cached_property
    def axis_sign(self) -> Array:
        """Sign of each joint axis against its ideal (x for HAA, y for HFE/KFE), ``(4, 3)``."""
        return np.sign(np.stack([self.axes[:, 0, 0], self.axes[:, 1, 1], self.axes[:, 2, 1]], axis=-1))

    @cached_property
    def ideal_axes(self) -> bool:
        """True when every axis is exactly ±x / ±y, so closed-form IK needs no polishing."""
        ideal = np.zeros_like(self.axes)
        ideal[:, 0, 0], ideal[:, 1, 1], ideal[:, 2, 1] = self.axis_sign.T
        return bool(np.max(np.abs(self.axes - ideal)) < 1e-12)

    @property
    def hip_positions(self) -> Array:
        """HFE joint positions in the base frame at zero HAA angle (m), shape ``(4, 3)``."""
        return self.haa_pos + self.hfe_offset

    # --- forward ---------------------------------------------------------------------------

    def foot_positions(self, q: ArrayLike) -> Array:
        """Foot-sphere centres in the base frame (m), shape ``(..., 4, 3)``, for joint angles
        ``q`` (rad) of shape ``(..., 4, 3)`` ordered (HAA, HFE, KFE) per leg."""
        q = _finite(q, "q")
        _check_last_dims(q, (C.N_LEGS, 3), "q")
        return self._fk(q)

    def _fk(self, q: Array) -> Array:
        return self._fk_ideal(q) if self.ideal_axes else self._chain(q)[0]

    def _fk_ideal(self, q: Array) -> Array:
        """FK for axes exactly ±x/±y: the same chain, written out in components (fast path)."""
        theta = q * self.axis_sign
        c, s = np.cos(theta), np.sin(theta)
        c1, s1, c2, s2, c3, s3 = c[..., 0], s[..., 0], c[..., 1], s[..., 1], c[..., 2], s[..., 2]
        fo, ko, ho = self.foot_offset, self.kfe_offset, self.hfe_offset
        # v = kfe + Ry(θ3)·foot ; w = hfe + Ry(θ2)·v ; p = haa + Rx(θ1)·w   (Ry: x'=cx+sz, z'=-sx+cz)
        vx = ko[:, 0] + c3 * fo[:, 0] + s3 * fo[:, 2]
        vz = ko[:, 2] - s3 * fo[:, 0] + c3 * fo[:, 2]
        wy = ho[:, 1] + ko[:, 1] + fo[:, 1]
        wz = ho[:, 2] - s2 * vx + c2 * vz
        out = np.empty(np.broadcast_shapes(q.shape, (C.N_LEGS, 3)))
        out[..., 0] = self.haa_pos[:, 0] + ho[:, 0] + c2 * vx + s2 * vz
        out[..., 1] = self.haa_pos[:, 1] + c1 * wy - s1 * wz
        out[..., 2] = self.haa_pos[:, 2] + s1 * wy + c1 * wz
        return out

    def knee_positions(self, q: ArrayLike) -> Array:
        """KFE joint positions in the base frame (m), shape ``(..., 4, 3)``."""
        q = _finite(q, "q")
        _check_last_dims(q, (C.N_LEGS, 3), "q")
        return self._chain(q)[1][..., 2, :]

    def _chain(self, q: Array) -> tuple[Array, Array, Array]:
        """Foot ``(..., 4, 3)``, joint anchors and current joint axes ``(..., 4, 3, 3)``."""
        c, s = np.cos(q), np.sin(q)
        a1 = np.broadcast_to(self.axes[:, 0], q.shape)
        a2 = _rotate(a1, c[..., 0], s[..., 0], np.broadcast_to(self.axes[:, 1], q.shape))
        # Rotations compose outward-in: R1·R2·v = R1·(R2·v); rotate in the local frame first.
        kfe_local = _rotate(self.axes[:, 1], c[..., 1], s[..., 1], np.broadcast_to(self.kfe_offset, q.shape))
        foot_l3 = _rotate(self.axes[:, 2], c[..., 2], s[..., 2], np.broadcast_to(self.foot_offset, q.shape))
        foot_l2 = _rotate(self.axes[:, 1], c[..., 1], s[..., 1], foot_l3)
        a3_l2 = _rotate(self.axes[:, 1], c[..., 1], s[..., 1], np.broadcast_to(self.axes[:, 2], q.shape))
        hfe = self.haa_pos + _rotate(a1, c[..., 0], s[..., 0], np.broadcast_to(self.hfe_offset, q.shape))
        kfe = hfe + _rotate(a1, c[..., 0], s[..., 0], kfe_local)
        foot = kfe + _rotate(a1, c[..., 0], s[..., 0], foot_l2)
        a3 = _rotate(a1, c[..., 0], s[..., 0], a3_l2)
        anchors = np.stack([np.broadcast_to(self.haa_pos, q.shape), hfe, kfe], axis=-2)
        return foot, anchors, np.stack([a1, a2, a3], axis=-2)

    def jacobian(self, q: ArrayLike) -> Array:
        """Foot-position Jacobian ``d p / d q`` in the base frame (m/rad), shape ``(..., 4, 3, 3)``
        (rows x, y, z; columns HAA, HFE, KFE)."""
        q = _finite(q, "q")
        _check_last_dims(q, (C.N_LEGS, 3), "q")
        return self._jacobian(q)

    def _jacobian(self, q: Array) -> Array:
        foot, anchors, axes = self._chain(q)
        return np.swapaxes(np.cross(axes, foot[..., None, :] - anchors), -1, -2)

    def shank_angular_velocity(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """Angular velocity of each shank relative to the base, in the base frame (rad/s),
        ``(..., 4, 3)``: ``Σ_j axis_j(q)·q̇_j`` over the leg's joints, for joint angles ``q`` (rad) and
        velocities ``qd`` (rad/s), both ``(..., 4, 3)``. A foot sphere fixed to the shank rolls
        on the ground at this rate (plus the base's), which leg odometry must account for."""
        q, qd = _finite(q, "q"), _finite(qd, "qd")
        _check_last_dims(q, (C.N_LEGS, 3), "q")
        _check_last_dims(qd, (C.N_LEGS, 3), "qd")
        axes = self._chain(q)[2]  # (..., 4, 3 joints, 3 xyz)
        return np.einsum("...jk,...j->...k", axes, qd)

    # --- inverse ---------------------------------------------------------------------------

    def inverse(self, p: ArrayLike) -> IKResult:
        """Closed-form IK: joint angles that put the foot-sphere centres at ``p``.

        Args:
            p: targets in the base frame (m), shape ``(..., 4, 3)``.

        Returns:
            :class:`IKResult` with ``q`` of shape ``(..., 4, 3)``. The hip offsets are handled
            exactly: HAA comes from the constant lateral offset of the sagittal chain, then HFE
            and KFE from the planar two-link problem on the branch ``knee_sign``. Targets out of
            reach are clamped to the workspace boundary and angles to the joint limits; such
            results have ``success=False`` and a positive ``residual``. Never returns NaN.

        Raises:
            ValueError: ``p`` has a non-finite entry or the wrong shape.
        """
        p = _finite(p, "p")
        _check_last_dims(p, (C.N_LEGS, 3), "p")
        q = self._ik(p)
        foot = self._fk(q)
        if not self.ideal_axes:
            q, foot = self._polish(q, foot, p)
        residual = np.linalg.norm(foot - p, axis=-1)
        return IKResult(q=q, success=residual <= IK_TOLERANCE, residual=residual)

    def _polish(self, q: Array, foot: Array, p: Array, steps: int = 2) -> tuple[Array, Array]:
        """Newton steps on the exact FK, kept only where they reduce the error."""
        for _ in range(steps):
            J = self._jacobian(q)
            err = p - foot
            ok = np.abs(np.linalg.det(J)) > 1e-9
            J_safe = np.where(ok[..., None, None], J, np.eye(3))
            dq = np.linalg.solve(J_safe, err[..., None])[..., 0]
            q_new = np.clip(q + np.where(ok[..., None], dq, 0.0), self.q_min, self.q_max)
            foot_new = self._chain(q_new)[0]
            better = np.linalg.norm(p - foot_new, axis=-1) < np.linalg.norm(err, axis=-1)
            q = np.where(better[..., None], q_new, q)
            foot = np.where(better[..., None], foot_new, foot)
        return q, foot

    def solve(self, p: Array, out: Array | None = None) -> tuple[Array, bool]:
        """Fast path for validated targets ``(4, 3)`` (m, base frame): joint angles ``(4, 3)``
        (written into ``out`` when given) and whether any target had to be clamped (out of reach
        or past a joint limit). Same result as :meth:`inverse`; on exact ±x/±y axes it runs the
        same compiled closed form (:func:`_ik_closed_form`) and skips the FK check (it is exact).

        Raises:
            ValueError: ``p`` (or ``out``) is not of shape ``(4, 3)``.
        """
        p = np.asarray(p, dtype=np.float64)
        if p.shape != (C.N_LEGS, 3) or (out is not None and out.shape != (C.N_LEGS, 3)):
            shapes = f"p {p.shape}" + ("" if out is None else f", out {out.shape}")
            raise ValueError(f"solve takes foot targets of shape ({C.N_LEGS}, 3); got {shapes}")
        if not self.ideal_axes:
            result = self.inverse(p)
            if out is not None:
                out[...] = result.q
            return result.q, not bool(result.success.all())
        q = np.empty((C.N_LEGS, 3)) if out is None else out
        return q, bool(_ik_closed_form(p, self._ik_table, q))

    def _leg_table(self, knee_sign: Array) -> Array:
        """Per-leg constants of :func:`_ik_closed_form` on the branch ``knee_sign``, ``(4, 23)``,
        columns as its ``_COL_*``."""
        ho, ko, fo = self.hfe_offset, self.kfe_offset, self.foot_offset
        dy = ho[:, 1] + ko[:, 1] + fo[:, 1]
        nA, nB = np.hypot(ko[:, 2], ko[:, 0]), np.hypot(fo[:, 2], fo[:, 0])
        knee0 = np.arctan2(ko[:, 0], ko[:, 2]) - np.arctan2(fo[:, 0], fo[:, 2])
        xz = [0, 2]
        columns = (self.haa_pos, dy, ho[:, xz], ko[:, xz], fo[:, xz], nA * nA + nB * nB, 2.0 * nA * nB, knee0)
        columns += (knee_sign, self.axis_sign, self.q_min, self.q_max)
        table = np.concatenate([np.reshape(c, (C.N_LEGS, -1)) for c in columns], axis=1)
        return np.ascontiguousarray(table, dtype=np.float64)

    @cached_property
    def _ik_table(self) -> Array:
        return self._leg_table(self.knee_sign)

    def _ik(self, p: Array, knee_sign: Array | None = None) -> Array:
        """Closed-form angles ``(..., 4, 3)`` for targets ``(..., 4, 3)`` (:func:`_ik_closed_form`)."""
        table = self._ik_table if knee_sign is None else self._leg_table(knee_sign)
        p = np.ascontiguousarray(p, dtype=np.float64)
        q = np.empty_like(p)
        _ik_closed_form(p.reshape(-1, 3), table, q.reshape(-1, 3))
        return q

    def _elbow_front_knee_hind_branches(self) -> Array:
        """Knee sign per leg so front legs bend as elbows and hind legs as knees.

        Test target: the foot 80 % of full reach below HFE. "Elbow" = knee behind the hip-foot
        line, i.e. ``k_x·f_z - k_z·f_x > 0`` for knee ``k`` and foot ``f`` relative to HFE.
        """
        hfe = self.hip_positions
        reach = np.linalg.norm(self.kfe_offset[:, [0, 2]], axis=-1) + np.linalg.norm(
            self.foot_offset[:, [0, 2]], axis=-1
        )
        lateral = self.kfe_offset[:, 1] + self.foot_offset[:, 1]
        target = hfe + np.stack([np.zeros(C.N_LEGS), lateral, -0.8 * reach], axis=-1)
        q = self._ik(target, knee_sign=np.ones(C.N_LEGS))
        foot, anchors, _ = self._chain(q)  # general chain: ideal_axes is not cached yet here
        k, f = anchors[..., 2, :] - hfe, foot - hfe
        behind = k[:, 0] * f[:, 2] - k[:, 2] * f[:, 0] > 0
        is_front = self.haa_pos[:, 0] > 0
        return np.where(behind == is_front, 1.0, -1.0)


DEPENDS = (layout, tables, rotations)
"""Modules whose constants or compiled functions the kernels here compile in (see :mod:`quadtrot_env.jit`)."""
_DEPENDENCY_KEY = jit.dependency_key(*DEPENDS)


@njit(cache=True)
def _compiled_dependency_key() -> int:
    return _DEPENDENCY_KEY


jit.guard(globals(), _compiled_dependency_key, _DEPENDENCY_KEY)
