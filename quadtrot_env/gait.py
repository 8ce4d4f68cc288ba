"""Foot trajectories: the paper's quintic swing / linear stance trot (SPEC §4) and the stand-up.

All offsets are in the base frame {B} (x forward, y left, z up), in metres, relative to each
foot's nominal stance position, over legs ``LF, RF, LH, RH``. Functions are vectorised over time.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadtrot_env import constants as C

Array = NDArray[np.float64]


def quintic_coefficients(
    p0: ArrayLike, v0: ArrayLike, a0: ArrayLike, p1: ArrayLike, v1: ArrayLike, a1: ArrayLike, duration: ArrayLike
) -> Array:
    """Coefficients ``(a0, ..., a5)`` of ``p(t) = Σ a_k t^k`` meeting position, velocity and
    acceleration at ``t = 0`` and ``t = duration`` (SPEC eq. 18, the 6×6 linear system).

    Inputs broadcast together; returns shape ``broadcast_shape + (6,)``. ``duration`` must be > 0.
    """
    p0, v0, a0, p1, v1, a1, T = np.broadcast_arrays(
        *(np.asarray(x, dtype=np.float64) for x in (p0, v0, a0, p1, v1, a1, duration))
    )
    if np.any(T <= 0) or not np.all(np.isfinite(T)):
        raise ValueError(f"duration must be finite and > 0; got {T[(T <= 0) | ~np.isfinite(T)].ravel()[:3]}")
    one, zero = np.ones_like(T), np.zeros_like(T)
    rows = [
        [one, zero, zero, zero, zero, zero],  # p(0)
        [zero, one, zero, zero, zero, zero],  # p'(0)
        [zero, zero, 2 * one, zero, zero, zero],  # p''(0)
        [one, T, T**2, T**3, T**4, T**5],  # p(T)
        [zero, one, 2 * T, 3 * T**2, 4 * T**3, 5 * T**4],  # p'(T)
        [zero, zero, 2 * one, 6 * T, 12 * T**2, 20 * T**3],  # p''(T)
    ]
    M = np.moveaxis(np.array(rows), (0, 1), (-2, -1))
    rhs = np.stack([p0, v0, a0, p1, v1, a1], axis=-1)
    return np.linalg.solve(M, rhs[..., None])[..., 0]


def quintic_eval(coeffs: ArrayLike, t: ArrayLike) -> tuple[Array, Array, Array]:
    """Position, velocity and acceleration of the quintic ``coeffs (..., 6)`` at times ``t``."""
    a = np.asarray(coeffs, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    a0, a1, a2, a3, a4, a5 = (a[..., k] for k in range(6))
    p = a0 + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    v = a1 + t * (2 * a2 + t * (3 * a3 + t * (4 * a4 + t * 5 * a5)))
    acc = 2 * a2 + t * (6 * a3 + t * (12 * a4 + t * 20 * a5))
    return p, v, acc


def quintic_blend(tau: ArrayLike) -> Array:
    """The normalised quintic ``q(τ) = 10τ³ - 15τ⁴ + 6τ⁵`` (0 → 1 with zero end slopes/curvatures)."""
    tau = np.asarray(tau, dtype=np.float64)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


@dataclass(frozen=True)
class FootPlan:
    """Planned foot motion: ``position`` (m), ``velocity`` (m/s), ``acceleration`` (m/s²), each
    ``(..., 4, 3)`` in the base frame; ``swing`` ``(..., 4)`` is True for legs in the air."""

    position: Array
    velocity: Array
    acceleration: Array
    swing: NDArray[np.bool_]


@dataclass(frozen=True)
class TrotGait:
    """The paper's trot: diagonal pairs (LF+RH, RF+LH) half a period apart, with an optional
    load-transfer window at each switch.

    Args:
        period: gait period T0 (s). Half a period, ``Ts = T0/2``, separates the two pairs.
        step_height: swing apex h (m), above the uncompressed ground.
        step_length: the paper's s (m); the body speed is ``v0 = 2·s/T0`` (SPEC §4: periodic
            only if ``v0·Ts = s``).
        handover: load-transfer time τ (s) at each switch of the pairs: at the paper's switch
            instant k·Ts the landing pair touches down as planned, but the other pair stays on
            the ground for another τ while the weight moves over (all four feet down), then lifts
            off. ``0`` is the paper's duty factor ½.
        stance_depth: how far (m) stance feet are pressed below the planned ground level: the
            compression of a compliant foot under load. A foot ramps down to ``-depth`` over the
            τ after it touches down (loading) and back up to 0 over the τ before it lifts off
            (unloading), so a swing starts and ends on the uncompressed surface. Needs
            ``handover > 0``.

    Per leg, with ``a = Ts - τ`` the airborne time and ``S = v0·(Ts + τ)`` the stance travel
    (``S = s`` when ``τ = 0``): the foot is in the air for ``a``, from lift-off at ``x = -S/2``
    to touch-down at ``x = +S/2``, and on the ground for ``Ts + τ``, moving back at ``-v0``.
    Pair LF+RH starts unloading at gait time 0, lifts off at ``τ`` and lands at ``Ts``; pair
    RF+LH does the same half a period later.

    * swing x: ``x = x_i - v0·t + D·q(t/a)`` with velocity ``-v0`` and zero acceleration at both
      ends. **[fix]** the paper prints ``D = s + v0·T0``, which misses ``x_j`` at the end of the
      swing; it is ``D = S + v0·a`` (``s + v0·Ts`` for the paper's τ = 0).
    * swing z: ``h·q(t/(a/2))`` up, then ``h·q((a - t)/(a/2))`` down. **[fix]** the paper prints
      ``(T0 - t)``, which does not land at the end of swing; it is ``(T0/2 - t)`` = ``(a - t)``.
    * stance: ``x = x_j - v0·(t - a)``; ``z = -depth·q(t'/τ)`` for the first τ after touch-down
      (loading), ``-depth`` until the last τ, then ``-depth·(1 - q(·))`` (unloading); 0 when
      ``depth = 0``.

    The swing pieces come from :func:`quintic_coefficients`, the paper's eq. (18); every piece
    meets its neighbours with equal position, velocity and acceleration.
    """

    period: float = 2.0
    step_height: float = 0.04
    step_length: float = 0.10
    pairs: tuple[tuple[str, str], ...] = C.DIAGONAL_PAIRS
    handover: float = 0.0
    stance_depth: float = 0.0

    def __post_init__(self) -> None:
        for name in ("period", "step_height", "step_length", "handover", "stance_depth"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0 or (name == "period" and value == 0):
                raise ValueError(
                    f"TrotGait.{name} must be finite and {'> 0' if name == 'period' else '>= 0'}; got {value}"
                )
        if self.handover >= self.swing_duration:
            raise ValueError(
                f"TrotGait.handover must be in [0, {self.swing_duration}) s (less than half the period); "
                f"got {self.handover}"
            )
        if self.stance_depth > 0 and self.handover == 0:
            raise ValueError("TrotGait.stance_depth > 0 needs handover > 0 (time to load and unload the foot)")
        legs = sorted(leg for pair in self.pairs for leg in pair)
        if len(self.pairs) != 2 or legs != sorted(C.LEG_NAMES):
            raise ValueError(f"pairs must split {C.LEG_NAMES} into two pairs; got {self.pairs}")

    @property
    def swing_duration(self) -> float:
        """Ts = T0/2 (s): the time between the two pairs' lift-offs."""
        return 0.5 * self.period

    @property
    def air_duration(self) -> float:
        """Time a foot is in the air, ``Ts - τ`` (s)."""
        return self.swing_duration - self.handover

    @property
    def stance_duration(self) -> float:
        """Time a foot is on the ground, ``Ts + τ`` (s)."""
        return self.swing_duration + self.handover

    @property
    def speed(self) -> float:
        """Body speed v0 = 2·s/T0 (m/s)."""
        return 2.0 * self.step_length / self.period

    @property
    def stance_length(self) -> float:
        """Foot travel in the base frame during a stance, ``S = v0·(Ts + τ)`` (m)."""
        return self.speed * self.stance_duration

    @property
    def duty_factor(self) -> float:
        """Planned fraction of the period each foot is on the ground, ``(Ts + τ)/T0``."""
        return self.stance_duration / self.period

    @cached_property
    def phase_offsets(self) -> Array:
        """Per-leg phase at gait time 0, in periods, ``(4,)``: 0 for the first pair, ½ for the second."""
        return np.array([0.0 if leg in self.pairs[0] else 0.5 for leg in C.LEG_NAMES])

    @cached_property
    def _swing_x(self) -> Array:
        S, v0, a = self.stance_length, self.speed, self.air_duration
        return quintic_coefficients(-S / 2, -v0, 0.0, S / 2, -v0, 0.0, a)

    @cached_property
    def _swing_z(self) -> Array:
        h, half = self.step_height, self.air_duration / 2
        return np.stack(
            [
                quintic_coefficients(0.0, 0.0, 0.0, h, 0.0, 0.0, half),
                quintic_coefficients(h, 0.0, 0.0, 0.0, 0.0, 0.0, half),
            ]
        )

    def leg_time(self, t: ArrayLike) -> Array:
        """Time since each leg's last switch instant (s), ``(..., 4)``, in ``[0, T0)``: the
        paper's lift-off time, where the leg starts unloading when ``τ > 0``."""
        t = np.asarray(t, dtype=np.float64)[..., None]
        return np.mod(t + self.phase_offsets * self.period, self.period)

    def phase(self, t: ArrayLike) -> Array:
        """Gait phase in ``[0, 1)`` at time ``t`` (s); 0 = the LF+RH pair's switch instant."""
        return np.mod(np.asarray(t, dtype=np.float64) / self.period, 1.0)

    def stride_fraction(self, t: ArrayLike) -> Array:
        """Each foot's fore-aft place in its stride, ``σ ∈ [-½, ½]``, ``(..., 4)``: the x offset of a
        gait with unit stance travel (defined for ``step_length = 0`` too, to steer a trot in place)."""
        return _unit_stride(self.period, self.handover).offsets(t).position[..., 0]

    def offsets(self, t: ArrayLike) -> FootPlan:
        """Foot offsets from the nominal stance at gait time ``t`` (s), shape ``(..., 4, 3)``."""
        tau, Ts, T0, a = self.handover, self.swing_duration, self.period, self.air_duration
        S, v0 = self.stance_length, self.speed
        tl = self.leg_time(t)
        s_air = tl - tau  # time since lift-off
        swing = (s_air >= 0.0) & (s_air < a)
        since = np.mod(tl - Ts, T0)  # time since touch-down (valid in stance)
        xs = quintic_eval(self._swing_x, np.clip(s_air, 0.0, a))
        x = np.where(swing, xs[0], S / 2 - v0 * since)
        vx = np.where(swing, xs[1], -v0)
        ax = np.where(swing, xs[2], 0.0)
        sa = np.clip(s_air, 0.0, a)
        first = sa < a / 2
        up = quintic_eval(self._swing_z[0], np.minimum(sa, a / 2))
        down = quintic_eval(self._swing_z[1], np.clip(sa - a / 2, 0.0, a / 2))
        stance_z = self._stance_z(since)
        z, vz, az = (np.where(swing, np.where(first, u, d), st) for u, d, st in zip(up, down, stance_z, strict=True))
        zeros = np.zeros_like(x)
        return FootPlan(
            position=np.stack([x, zeros, z], axis=-1),
            velocity=np.stack([vx, zeros, vz], axis=-1),
            acceleration=np.stack([ax, zeros, az], axis=-1),
            swing=swing,
        )

    def _stance_z(self, since: Array) -> tuple[Array, Array, Array]:
        """Stance height offset, velocity, acceleration at ``since`` s after touch-down: the
        loading and unloading ramps of ``stance_depth`` (quintic blends over τ)."""
        d, tau = self.stance_depth, self.handover
        if d == 0.0:
            zero = np.zeros_like(since)
            return zero, zero, zero
        unload_start = self.stance_duration - tau
        loading, unloading = since < tau, since > unload_start
        u = np.where(loading, since / tau, np.where(unloading, (since - unload_start) / tau, 1.0))
        u = np.clip(u, 0.0, 1.0)
        q = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
        dq = 30.0 * u**2 * (1.0 - u) ** 2 / tau
        ddq = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / tau**2
        sign = np.where(unloading, -1.0, 1.0)  # unloading runs the blend backwards
        level = np.where(unloading, 1.0 - q, np.where(loading, q, 1.0))
        ramp = loading | unloading
        return -d * level, np.where(ramp, -d * sign * dq, 0.0), np.where(ramp, -d * sign * ddq, 0.0)


@functools.lru_cache(maxsize=8)
def _unit_stride(period: float, handover: float) -> TrotGait:
    """A gait with the same timing whose stance travel is 1 (see :meth:`TrotGait.stride_fraction`)."""
    return TrotGait(
        period=period, step_height=0.0, step_length=0.5 * period / (0.5 * period + handover), handover=handover
    )


NOMINAL_STEP_LENGTH = 0.10
"""Step length (m) kept while the period can shrink to go faster (the paper's s)."""
PERIOD_RANGE = (0.45, 2.0)
"""Trot periods (s) used by :func:`cadence_period`: the paper's 2 s down to 0.45 s at 1 m/s."""
FAST_PERIOD = 0.6
"""Period (s) from 1/3 to 0.5 m/s, where the steps lengthen from 0.1 to 0.15 m."""
FAST_SPEED = 0.5
"""Foot speed (m/s) beyond which the period shortens again, by :data:`PERIOD_PER_SPEED`."""
PERIOD_PER_SPEED = 0.3
"""Period shortening (s per m/s) beyond :data:`FAST_SPEED`: 0.45 s at 1 m/s, where the leg's
reach ends (a 0.6 s trot at 1 m/s asks 12 mm more than the ANYmal C leg has)."""
PAPER_SPEED = 2 * NOMINAL_STEP_LENGTH / PERIOD_RANGE[1]
"""The paper's walking speed (m/s): its 0.1 m steps at its 2 s period."""
FORWARD_SPEED_RANGE = (-0.5, 1.0)
"""Commanded forward speeds (m/s): backwards to 0.5 m/s, forwards to 1 m/s."""
MAX_FORWARD_SPEED = FORWARD_SPEED_RANGE[1]
"""Largest commanded forward speed (m/s)."""
MAX_LATERAL_SPEED = 0.3
"""Largest commanded sideways speed (m/s), either way."""
MAX_YAW_RATE = 1.0
"""Largest commanded yaw rate (rad/s), either way."""
TURN_RADIUS = 0.45
"""Distance (m) from the base's vertical axis to an ANYmal C foot at its nominal stance: the lever
that turns a yaw rate into a foot speed in :func:`command_speed`."""


STANCE_DEPTH_RANGE = ((2.0, 0.022), (0.6, 0.026))
"""``(period s, stance depth m)`` at the slow and fast ends of :data:`PERIOD_RANGE`: the foot is
pressed 22 mm into its rubber at the paper's 2 s trot and 26 mm at 0.6 s, where the load peaks
higher and the 30 ms unloading ramp leaves less time to lift off (``benchmarks/bench_gait.py``)."""


def stance_depth_for_period(period: float) -> float:
    """Stance depth (m) for a trot period (s): linear in the cadence ``1/T0`` between the ends of
    :data:`STANCE_DEPTH_RANGE`, held constant outside them."""
    (slow_t, slow_d), (fast_t, fast_d) = STANCE_DEPTH_RANGE
    f = min(max(1.0 / period, 1.0 / slow_t), 1.0 / fast_t)
    return slow_d + (fast_d - slow_d) * (f - 1.0 / slow_t) / (1.0 / fast_t - 1.0 / slow_t)


def check_command(forward: float, lateral: float = 0.0, yaw_rate: float = 0.0) -> None:
    """Raise a ValueError naming the first command component outside its range
    (:data:`FORWARD_SPEED_RANGE`, ±:data:`MAX_LATERAL_SPEED`, ±:data:`MAX_YAW_RATE`)."""
    lo, hi = FORWARD_SPEED_RANGE
    limits = (
        ("forward_speed", forward, lo, hi, "m/s"),
        ("lateral_speed", lateral, -MAX_LATERAL_SPEED, MAX_LATERAL_SPEED, "m/s"),
        ("yaw_rate", yaw_rate, -MAX_YAW_RATE, MAX_YAW_RATE, "rad/s"),
    )
    for name, value, low, high, unit in limits:
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(f"{name} must be in [{low:g}, {high:g}] {unit}; got {value!r}")


def command_speed(forward: float, lateral: float = 0.0, yaw_rate: float = 0.0) -> float:
    """The speed (m/s) a command asks of the feet: ``√(vx² + vy² + (ωz·r)²)`` with ``r`` =
    :data:`TURN_RADIUS`, the foot speed of a turn on the spot."""
    return math.sqrt(forward**2 + lateral**2 + (yaw_rate * TURN_RADIUS) ** 2)


def cadence_period(speed: float) -> float:
    """Trot period T0 (s) for a foot speed ``v`` (m/s, :func:`command_speed`), an ANYmal-like
    cadence that rises with speed::

        T0 = clip(2·s0 / v, T_fast(v), 2 s),   T_fast(v) = 0.6 s - 0.3 s/(m/s)·max(v - 0.5 m/s, 0)

    with ``s0`` = :data:`NOMINAL_STEP_LENGTH`. The paper's 0.1 m step is kept while the period
    shrinks (2 s at 0.1 m/s, 1 s at 0.2 m/s, 0.6 s at 1/3 m/s); to 0.5 m/s the period stays 0.6 s
    and the steps lengthen to 0.15 m; beyond, the period shortens again, to 0.45 s (0.225 m steps,
    2.2 Hz) at 1 m/s. Below 0.1 m/s, and for a zero command (a trot in place), the period is the
    paper's 2 s.
    """
    if not (math.isfinite(speed) and speed >= 0.0):
        raise ValueError(f"speed must be finite and >= 0 m/s; got {speed!r}")
    if speed == 0:
        return PERIOD_RANGE[1]
    fast = max(FAST_PERIOD - PERIOD_PER_SPEED * max(speed - FAST_SPEED, 0.0), PERIOD_RANGE[0])
    return min(max(2 * NOMINAL_STEP_LENGTH / speed, fast), PERIOD_RANGE[1])


def gait_for_command(forward: float, lateral: float = 0.0, yaw_rate: float = 0.0) -> tuple[float, float]:
    """Period T0 (s) and forward step length s (m) for a command (m/s, m/s, rad/s).

    T0 is :func:`cadence_period` of :func:`command_speed`; ``s = vx·T0/2`` for a forward command
    and 0 otherwise (a backward command walks a trot in place plus a backward stride, see
    :meth:`TrotGait.stride_fraction`). Raises a ValueError for a command outside the ranges.
    """
    check_command(forward, lateral, yaw_rate)
    period = cadence_period(command_speed(forward, lateral, yaw_rate))
    return period, max(forward, 0.0) * period / 2


def linear_stride(sigma: ArrayLike, velocity: ArrayLike, stance_duration: float) -> Array:
    """Foot offsets ``(..., 4, 3)`` (m, base frame) that carry the body at ``velocity (..., 2)``
    (m/s, base x and y): each foot travels ``σ·v·(Ts + τ)``, ``σ (..., 4)`` its place in its stride
    (:meth:`TrotGait.stride_fraction`), so stance feet sweep back at ``-v``."""
    sigma, velocity = np.asarray(sigma, dtype=np.float64), np.asarray(velocity, dtype=np.float64)
    xy = sigma[..., None] * (velocity * stance_duration)[..., None, :]
    return np.concatenate([xy, np.zeros_like(xy[..., :1])], axis=-1)


def turn_directions(nominal: ArrayLike) -> Array:
    """Direction of each foot's turning stride, ``ẑ × p_nominal`` ``(4, 3)``: tangent to the circle
    about the base's vertical axis through the foot's nominal stance position."""
    return np.cross([0.0, 0.0, 1.0], np.asarray(nominal, dtype=np.float64))


def turning_stride(sigma: ArrayLike, rate: ArrayLike, swing_duration: float, directions: Array) -> Array:
    """Foot offsets ``(..., 4, 3)`` (m, base frame) that turn the body at ``rate`` (rad/s, ``(...)``):
    each foot moves along its :func:`turn_directions` by ``σ·rate·Ts``, with ``σ (..., 4)`` its place
    in its stride (:meth:`TrotGait.stride_fraction`). The env's commanded turn and the PI's
    heading loop both steer with it."""
    sigma, rate = np.asarray(sigma, dtype=np.float64), np.asarray(rate, dtype=np.float64)
    return (sigma * (rate * swing_duration)[..., None])[..., None] * directions


@dataclass(frozen=True)
class FootPlanner:
    """Planned foot positions in the base frame for the paper's whole run (SPEC §7).

    ``0 ≤ t < stand_duration``: every foot moves on a quintic from ``home`` (straight legs) to the
    trot's first posture ``nominal + gait.offsets(0)``, arriving with the trot's own velocity and
    acceleration so the hand-over is C² continuous. Afterwards: ``nominal + gait.offsets(t - stand)``,
    except that the pair which the periodic trot would be loading during the first ``τ`` (it has
    just "landed") is already standing: it stays at ``-stance_depth`` instead.

    Args:
        gait: the trot.
        nominal: nominal stance foot positions ``(4, 3)`` in the base frame (m).
        home: foot positions at the start ``(4, 3)`` (m), usually FK at zero joint angles.
        stand_duration: stand-up time (s), > 0.
    """

    gait: TrotGait
    nominal: Array
    home: Array
    stand_duration: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.stand_duration) and self.stand_duration > 0):
            raise ValueError(f"stand_duration must be finite and > 0; got {self.stand_duration}")

    def trot(self, t_gait: ArrayLike) -> FootPlan:
        """The trot's offsets at gait time ``t_gait ≥ 0`` (s), with the first loading ramp skipped."""
        t_gait = np.asarray(t_gait, dtype=np.float64)
        plan = self.gait.offsets(t_gait)
        first = (t_gait < self.gait.handover)[..., None] & (self.gait.phase_offsets > 0)
        if self.gait.stance_depth == 0.0 or not np.any(first):
            return plan
        z = np.where(first, -self.gait.stance_depth, plan.position[..., 2])
        vz = np.where(first, 0.0, plan.velocity[..., 2])
        az = np.where(first, 0.0, plan.acceleration[..., 2])
        return FootPlan(
            position=np.concatenate([plan.position[..., :2], z[..., None]], axis=-1),
            velocity=np.concatenate([plan.velocity[..., :2], vz[..., None]], axis=-1),
            acceleration=np.concatenate([plan.acceleration[..., :2], az[..., None]], axis=-1),
            swing=plan.swing,
        )

    @cached_property
    def _stand_coeffs(self) -> Array:
        start = self.trot(0.0)
        return quintic_coefficients(
            self.home, 0.0, 0.0, self.nominal + start.position, start.velocity, start.acceleration, self.stand_duration
        )

    def plan(self, t: ArrayLike) -> FootPlan:
        """Planned feet at run time ``t`` (s), ``(..., 4, 3)``."""
        t = np.asarray(t, dtype=np.float64)
        trot = self.trot(np.maximum(t - self.stand_duration, 0.0))
        standing = (t < self.stand_duration)[..., None, None]
        sp, sv, sa = quintic_eval(self._stand_coeffs, np.clip(t, 0.0, self.stand_duration)[..., None, None])
        return FootPlan(
            position=np.where(standing, sp, self.nominal + trot.position),
            velocity=np.where(standing, sv, trot.velocity),
            acceleration=np.where(standing, sa, trot.acceleration),
            swing=trot.swing & ~standing[..., 0],
        )
