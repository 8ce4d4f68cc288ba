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
    """The paper's trot: duty factor ½, diagonal pairs (LF+RH, RF+LH) half a period apart.

    Args:
        period: gait period T0 (s). Swing lasts ``Ts = T0/2``.
        step_height: swing apex h (m).
        step_length: foot travel s in the base frame per half period (m); the body speed is
            ``v0 = 2·s/T0`` (SPEC §4: periodic only if ``v0·Ts = s``).

    Per leg, with local time ``t`` from its lift-off, the x offset runs from ``-s/2`` to ``+s/2``
    in swing and back in stance; z rises and falls in two quintic halves. Pair LF+RH lifts off at
    gait time 0, pair RF+LH at ``T0/2``.

    * swing x: ``x = x_i - v0·t + D·q(t/Ts)`` with velocity ``-v0`` and zero acceleration at both
      ends. **[fix]** the paper prints ``D = s + v0·T0``, which misses ``x_j`` at ``t = Ts``; it is
      ``D = s + v0·Ts``.
    * swing z: ``h·q(t/(Ts/2))`` up, then ``h·q((Ts - t)/(Ts/2))`` down. **[fix]** the paper prints
      ``(T0 - t)``, which does not land at the end of swing; it is ``(T0/2 - t)`` = ``(Ts - t)``.
    * stance: ``x = x_j - v0·(t - Ts)``, ``z = 0``.

    Both swing pieces come from :func:`quintic_coefficients`, i.e. the paper's eq. (18).
    """

    period: float = 2.0
    step_height: float = 0.04
    step_length: float = 0.10
    pairs: tuple[tuple[str, str], ...] = C.DIAGONAL_PAIRS

    def __post_init__(self) -> None:
        for name in ("period", "step_height", "step_length"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0 or (name == "period" and value == 0):
                raise ValueError(
                    f"TrotGait.{name} must be finite and {'> 0' if name == 'period' else '>= 0'}; got {value}"
                )
        legs = sorted(leg for pair in self.pairs for leg in pair)
        if len(self.pairs) != 2 or legs != sorted(C.LEG_NAMES):
            raise ValueError(f"pairs must split {C.LEG_NAMES} into two pairs; got {self.pairs}")

    @property
    def swing_duration(self) -> float:
        """Ts = T0/2 (s)."""
        return 0.5 * self.period

    @property
    def speed(self) -> float:
        """Body speed v0 = 2·s/T0 (m/s)."""
        return 2.0 * self.step_length / self.period

    @cached_property
    def phase_offsets(self) -> Array:
        """Per-leg phase at gait time 0, in periods, ``(4,)``: 0 for the first pair, ½ for the second."""
        return np.array([0.0 if leg in self.pairs[0] else 0.5 for leg in C.LEG_NAMES])

    @cached_property
    def _swing_x(self) -> Array:
        s, v0, Ts = self.step_length, self.speed, self.swing_duration
        return quintic_coefficients(-s / 2, -v0, 0.0, s / 2, -v0, 0.0, Ts)

    @cached_property
    def _swing_z(self) -> Array:
        h, half = self.step_height, self.swing_duration / 2
        return np.stack(
            [
                quintic_coefficients(0.0, 0.0, 0.0, h, 0.0, 0.0, half),
                quintic_coefficients(h, 0.0, 0.0, 0.0, 0.0, 0.0, half),
            ]
        )

    def leg_time(self, t: ArrayLike) -> Array:
        """Time since each leg's last lift-off (s), ``(..., 4)``, in ``[0, T0)``."""
        t = np.asarray(t, dtype=np.float64)[..., None]
        return np.mod(t + self.phase_offsets * self.period, self.period)

    def phase(self, t: ArrayLike) -> Array:
        """Gait phase in ``[0, 1)`` at time ``t`` (s); 0 = lift-off of the LF+RH pair."""
        return np.mod(np.asarray(t, dtype=np.float64) / self.period, 1.0)

    def stride_fraction(self, t: ArrayLike) -> Array:
        """Each foot's fore-aft place in its stride, ``σ ∈ [-½, ½]``, ``(..., 4)``: the x offset of a
        gait with unit step length (defined for ``step_length = 0`` too, to steer a trot in place)."""
        return _unit_stride(self.period).offsets(t).position[..., 0]

    def offsets(self, t: ArrayLike) -> FootPlan:
        """Foot offsets from the nominal stance at gait time ``t`` (s), shape ``(..., 4, 3)``."""
        tl = self.leg_time(t)
        Ts, s, v0 = self.swing_duration, self.step_length, self.speed
        swing = tl < Ts
        xs = quintic_eval(self._swing_x, np.minimum(tl, Ts))
        x = np.where(swing, xs[0], s / 2 - v0 * (tl - Ts))
        vx = np.where(swing, xs[1], -v0)
        ax = np.where(swing, xs[2], 0.0)
        first = tl < Ts / 2
        up = quintic_eval(self._swing_z[0], np.minimum(tl, Ts / 2))
        down = quintic_eval(self._swing_z[1], np.clip(tl - Ts / 2, 0.0, Ts / 2))
        z, vz, az = (np.where(swing, np.where(first, u, d), 0.0) for u, d in zip(up, down, strict=True))
        zeros = np.zeros_like(x)
        return FootPlan(
            position=np.stack([x, zeros, z], axis=-1),
            velocity=np.stack([vx, zeros, vz], axis=-1),
            acceleration=np.stack([ax, zeros, az], axis=-1),
            swing=swing,
        )


@functools.lru_cache(maxsize=8)
def _unit_stride(period: float) -> TrotGait:
    return TrotGait(period=period, step_height=0.0, step_length=1.0)


NOMINAL_STEP_LENGTH = 0.10
"""Step length (m) kept while the period can shrink to go faster (the paper's s)."""
PERIOD_RANGE = (0.6, 2.0)
"""Trot periods (s) used by :func:`gait_for_speed`: the paper's 2 s down to 0.6 s."""
MAX_FORWARD_SPEED = 0.5
"""Largest commanded forward speed (m/s)."""


def gait_for_speed(speed: float) -> tuple[float, float]:
    """Period T0 (s) and step length s (m) for a commanded forward speed ``v`` (m/s), ``v = 2s/T0``.

    Keeps the paper's s = 0.1 m and shortens the period, ``T0 = 2s/v`` within :data:`PERIOD_RANGE`;
    below 0.1 m/s the period stays 2 s and the step shortens, above 1/3 m/s the period stays 0.6 s
    and the step lengthens (0.15 m at 0.5 m/s).
    """
    if not (math.isfinite(speed) and 0.0 <= speed <= MAX_FORWARD_SPEED):
        raise ValueError(f"forward_speed must be in [0, {MAX_FORWARD_SPEED}] m/s; got {speed!r}")
    lo, hi = PERIOD_RANGE
    period = hi if speed == 0 else min(max(2 * NOMINAL_STEP_LENGTH / speed, lo), hi)
    return period, speed * period / 2


@dataclass(frozen=True)
class FootPlanner:
    """Planned foot positions in the base frame for the paper's whole run (SPEC §7).

    ``0 ≤ t < stand_duration``: every foot moves on a quintic from ``home`` (straight legs) to the
    trot's first posture ``nominal + gait.offsets(0)``, arriving with the trot's own velocity and
    acceleration so the hand-over is C² continuous. Afterwards: ``nominal + gait.offsets(t - stand)``.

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

    @cached_property
    def _stand_coeffs(self) -> Array:
        start = self.gait.offsets(0.0)
        return quintic_coefficients(
            self.home, 0.0, 0.0, self.nominal + start.position, start.velocity, start.acceleration, self.stand_duration
        )

    def plan(self, t: ArrayLike) -> FootPlan:
        """Planned feet at run time ``t`` (s), ``(..., 4, 3)``."""
        t = np.asarray(t, dtype=np.float64)
        trot = self.gait.offsets(np.maximum(t - self.stand_duration, 0.0))
        standing = (t < self.stand_duration)[..., None, None]
        sp, sv, sa = quintic_eval(self._stand_coeffs, np.clip(t, 0.0, self.stand_duration)[..., None, None])
        return FootPlan(
            position=np.where(standing, sp, self.nominal + trot.position),
            velocity=np.where(standing, sv, trot.velocity),
            acceleration=np.where(standing, sa, trot.acceleration),
            swing=trot.swing & ~standing[..., 0],
        )
