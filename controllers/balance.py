"""Keeping the centre of mass over the support diagonal: the body sway of a level trot.

Why a trotting robot has to sway: with one diagonal pair on the ground, the two feet are (nearly)
points, and forces applied at two points have no moment about the line through them. Whatever the
legs do, the only moment about that support line is gravity's (and the inertial reactions of the
moving legs), so the robot falls about the line unless its centre of mass moves so that the moment
is zero: the "zero-moment point" must stay on the line. Walking straight ahead at the paper's
0.1 m/s, the CoM would cross the support diagonal once per half cycle and tip the robot by
several degrees (the hind swing foot then drops onto the floor and drags). The body has to weave:
sideways (and a little fore-aft) so that gravity, the CoM's own acceleration and the swing legs'
reactions balance about every support line.

How the sway is found: :func:`plan_sway` writes the body offset as a short Fourier series in the
gait time (odd harmonics sideways, so the sway mirrors between the two diagonals, even ones
fore-aft), and picks the coefficients by Gauss-Newton so that MuJoCo's inverse dynamics of the
whole planned motion (trunk at constant forward speed plus the offset, every leg following the
planned feet) needs no moment about the support line in any two-leg instant. Lateral motion is
cheap in the cost, fore-aft surging is not (it costs stance-foot slip in the simulation).

One more effect is modelled: a ball foot on a compliant contact rolls as its leg sweeps through
the stance, and MuJoCo's rolling friction (``condim=6``, coefficient ``μ_r`` m, the Menagerie
calibration of ANYmal's rubber feet) opposes that with a torque ``μ_r·N``. That torque is
saturated the whole stance (the foot keeps rotating), so it is a known bias, not a balance
reserve: about 1 cm of forward shift of the body, which the solution includes.

Everything comes from the MjModel, the kinematics and the gait (no tuned numbers): it works on any
ANYmal-like model, e.g. the shipped one and the Menagerie reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from quadtrot_env import constants as C
from quadtrot_env.gait import TrotGait
from quadtrot_env.kinematics import RobotKinematics

Array = NDArray[np.float64]

HARMONICS = 4
"""Fourier harmonics per axis: sideways k = 1, 3, 5, 7; fore-aft a mean plus k = 2, 4, 6, 8."""
SAMPLES = 100
"""Samples of the gait period at which the support-line moment is evaluated."""
SURGE_WEIGHT = 100.0
"""Cost of fore-aft surging relative to sideways sway (the mean fore-aft shift is free)."""
REGULARISATION = 1e-3
"""Weight of the offset's size in the Gauss-Newton cost (m² per m² of support-line error)."""
ITERATIONS = 3
"""Gauss-Newton steps (chord method: one Jacobian; the problem is close to linear)."""
_FD_STEP = 1e-4
"""Finite-difference step (m) of the Jacobian."""


@dataclass(frozen=True)
class SwayPlan:
    """A periodic body offset ``(Δx, Δy)`` (m, base frame) over the gait time, and how well it works.

    Attributes:
        period: gait period (s).
        lateral: sine/cosine coefficients of the odd harmonics, ``(HARMONICS, 2)``.
        fore_aft: mean, then sine/cosine coefficients of the even harmonics, ``(1 + 2·HARMONICS,)``.
        residual: worst remaining support-line moment over ``M·g`` (m): the ZMP's distance from
            the support line the plan leaves, for reports and tests.
    """

    period: float
    lateral: Array
    fore_aft: Array
    residual: float

    @classmethod
    def zero(cls, period: float) -> SwayPlan:
        return cls(period, np.zeros((HARMONICS, 2)), np.zeros(1 + 2 * HARMONICS), 0.0)

    def offset(self, t_gait: Array | float) -> Array:
        """Body offset ``(..., 2)`` (m, base frame x and y) at gait time ``t_gait`` (s)."""
        t = np.asarray(t_gait, dtype=np.float64)
        return np.stack(_evaluate(_flat(self), self.period, t), axis=-1)


def _flat(plan: SwayPlan) -> Array:
    return np.concatenate([plan.lateral.reshape(-1), plan.fore_aft])


def _evaluate(p: Array, period: float, t: Array) -> tuple[Array, Array]:
    w = 2.0 * math.pi / period
    y = np.zeros_like(t)
    for i, k in enumerate(range(1, 2 * HARMONICS, 2)):
        y = y + p[2 * i] * np.sin(w * k * t) + p[2 * i + 1] * np.cos(w * k * t)
    fore_aft = 2 * HARMONICS  # where the fore-aft coefficients start
    x = np.full_like(t, p[fore_aft])
    for i, k in enumerate(range(2, 2 * HARMONICS + 1, 2)):
        x = x + p[fore_aft + 1 + 2 * i] * np.sin(w * k * t) + p[fore_aft + 2 + 2 * i] * np.cos(w * k * t)
    return x, y


class _InverseDynamics:
    """The trunk-plus-legs motion of one gait period and its support-line moments."""

    def __init__(
        self, model: mujoco.MjModel, kinematics: RobotKinematics, gait: TrotGait, nominal: Array, height: float
    ) -> None:
        self.model = model.__copy__()
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # the moment is what contacts must supply
        self.data = mujoco.MjData(self.model)
        self.kin, self.gait, self.height = kinematics, gait, height
        self.dt = gait.period / SAMPLES
        self.t = np.arange(SAMPLES) * self.dt
        plan = gait.offsets(self.t)
        self.feet = nominal + plan.position  # (n, 4, 3) base frame
        self.two_leg = plan.swing.sum(axis=1) == 2
        self.stance = ~plan.swing
        base = model.body(C.BASE_BODY_NAME)
        self.free_q = int(model.jnt_qposadr[base.jntadr[0]])
        self.free_v = int(model.jnt_dofadr[base.jntadr[0]])
        self.q_ids = np.array([model.jnt_qposadr[model.joint(n).id] for n in C.JOINT_NAMES])
        self.v_ids = np.array([model.jnt_dofadr[model.joint(n).id] for n in C.JOINT_NAMES])
        feet = [model.geom(n).id for n in C.FOOT_GEOM_NAMES]
        rolls = model.geom_condim[feet] == 6
        self.mu_roll = float(np.mean(np.where(rolls, model.geom_friction[feet, 2], 0.0)))
        self.weight = float(np.sum(model.body_mass)) * float(-model.opt.gravity[2])

    def line_error(self, p: Array) -> Array:
        """Support-line moment over ``M·g`` (m) at every sample (0 outside the two-leg phases)."""
        dx, dy = _evaluate(p, self.gait.period, self.t)
        feet = self.feet.copy()
        feet[..., 0] -= dx[:, None]
        feet[..., 1] -= dy[:, None]
        q = self.kin.inverse(feet).q.reshape(SAMPLES, C.N_JOINTS)
        base = np.stack([self.gait.speed * self.t + dx, dy, np.full(SAMPLES, self.height)], axis=-1)
        lap = np.array([self.gait.speed * self.gait.period, 0.0, 0.0])
        base_next, base_prev = np.roll(base, -1, axis=0), np.roll(base, 1, axis=0)
        base_next[-1] += lap
        base_prev[0] -= lap
        q_next, q_prev = np.roll(q, -1, axis=0), np.roll(q, 1, axis=0)
        v_base, a_base = (base_next - base_prev) / (2 * self.dt), (base_next - 2 * base + base_prev) / self.dt**2
        v_q, a_q = (q_next - q_prev) / (2 * self.dt), (q_next - 2 * q + q_prev) / self.dt**2
        axes = self.kin._chain(q.reshape(SAMPLES, C.N_LEGS, 3))[2]  # (n, 4, 3 joints, 3) current joint axes
        omega = np.einsum("nlj,nljk->nlk", v_q.reshape(SAMPLES, C.N_LEGS, 3), axes)  # foot angular velocity
        m, d = self.model, self.data
        out = np.zeros(SAMPLES)
        for k in np.flatnonzero(self.two_leg):
            d.qpos[:] = m.qpos0
            d.qpos[self.free_q : self.free_q + 7] = (*base[k], 1.0, 0.0, 0.0, 0.0)
            d.qpos[self.q_ids] = q[k]
            d.qvel[:] = 0.0
            d.qvel[self.free_v : self.free_v + 3] = v_base[k]
            d.qvel[self.v_ids] = v_q[k]
            d.qacc[:] = 0.0
            d.qacc[self.free_v : self.free_v + 3] = a_base[k]
            d.qacc[self.v_ids] = a_q[k]
            mujoco.mj_inverse(m, d)
            force = d.qfrc_inverse[self.free_v : self.free_v + 3]
            torque = d.qfrc_inverse[self.free_v + 3 : self.free_v + 6].copy()  # about the base origin, level
            legs = np.flatnonzero(self.stance[k])
            for leg in legs:  # the rolling-friction torque the ground supplies opposes each foot's roll
                w = omega[k, leg, :2]
                norm = float(np.hypot(*w))
                if norm > 1e-9 and self.mu_roll > 0:
                    torque[:2] += self.mu_roll * (force[2] / len(legs)) * w / norm
            a, b = feet[k, legs[0]], feet[k, legs[1]]
            axis = (b - a) / np.linalg.norm(b - a)
            out[k] = float((torque + np.cross(-a, force)) @ axis) * (1.0 if axis[0] >= 0 else -1.0)
        return out / self.weight


def plan_sway(
    model: mujoco.MjModel, kinematics: RobotKinematics, gait: TrotGait, nominal: Array, height: float
) -> SwayPlan:
    """The periodic body offset that keeps the zero-moment point on the support diagonal.

    Args:
        model: the robot (any ANYmal-like MjModel; it is copied, not changed).
        kinematics: its leg kinematics.
        gait: the trot (period, step, load-transfer window).
        nominal: nominal stance feet ``(4, 3)`` in the base frame (m).
        height: base height above the ground (m) (only the CoM height matters).

    Returns:
        A :class:`SwayPlan`; for a gait with no two-leg phase (standing) it is zero.
    """
    dynamics = _InverseDynamics(model, kinematics, gait, np.asarray(nominal, dtype=np.float64), height)
    n_params = 2 * HARMONICS + 1 + 2 * HARMONICS
    if not dynamics.two_leg.any():
        return SwayPlan.zero(gait.period)
    weights = np.ones(n_params)
    weights[2 * HARMONICS + 1 :] = SURGE_WEIGHT
    reg = math.sqrt(REGULARISATION) * weights
    p = np.zeros(n_params)
    r = dynamics.line_error(p)
    jac = np.empty((SAMPLES, n_params))
    for j in range(n_params):
        step = np.zeros(n_params)
        step[j] = _FD_STEP
        jac[:, j] = (dynamics.line_error(p + step) - r) / _FD_STEP
    lhs = np.vstack([jac, np.diag(reg)])
    for _ in range(ITERATIONS):
        delta = np.linalg.lstsq(lhs, -np.concatenate([r, reg * p]), rcond=None)[0]
        p = p + delta
        r = dynamics.line_error(p)
    lateral = p[: 2 * HARMONICS].reshape(HARMONICS, 2)
    return SwayPlan(gait.period, lateral, p[2 * HARMONICS :].copy(), float(np.max(np.abs(r))))
