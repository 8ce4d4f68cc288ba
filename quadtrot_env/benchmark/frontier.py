"""Failure frontiers: what passes at a level of a stress axis, the axes, and the bisection.

The definitions behind ``python -m benchmarks.bench_frontier`` and the ``full`` suite of
``quadtrot benchmark`` (the frontier cells): one place, imported by both. See the module doc of
``benchmarks/bench_frontier.py`` for the protocol and why the base command is 0.3 m/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from quadtrot_env.config import FIELD_BOUNDS

# --- what passes -------------------------------------------------------------------------------

TRACKING_TOLERANCE = 0.20
"""Relative tracking error allowed (speed along the command, and yaw rate on the yaw axis)."""
SPEED_FLOOR = 0.02
"""Absolute speed error (m/s) allowed when the commanded speed is (near) zero."""
YAW_RATE_FLOOR = 0.02
"""Absolute yaw-rate error (rad/s) allowed when the commanded yaw rate is (near) zero (about 9° of
heading over the 8 s of trot)."""
PASS_FRACTION = 0.90
"""Fraction of seeds that must survive and track for a level to pass."""


BASE_SPEED = 0.3
"""Forward speed (m/s) commanded on every axis but the speed axis (see the module doc)."""

# --- the axes (hardest levels; the config bounds may cut them) ---------------------------------

PUSH_DURATION = 0.1
"""Each push lasts 0.1 s, so the impulse (N·s) is 0.1 × the force (N)."""
PUSH_INTERVAL = 2.0
"""One push, at a random time and horizontal direction, in every 2 s of trot."""
MAX_PUSH_IMPULSE = 60.0
"""Hardest push (N·s): 600 N for 0.1 s, a 1.2 m/s kick to the ~50 kg robot."""
MAX_SLOPE = 15.0
"""Steepest slope tried (deg), up or down."""
MAX_TERRAIN = 0.1
"""Roughest terrain tried (m, peak to peak)."""
NOMINAL_FRICTION = 0.8
"""The foot-ground sliding friction of the shipped model (``assets/anymal_c.xml``)."""
MIN_FRICTION = 0.05
"""Slipperiest ground tried (the friction bound is open at 0)."""
MAX_IMU_LATENCY = 0.05
"""Longest IMU delay tried (s)."""
MAX_PAYLOAD = 50.0
"""Heaviest payload tried (kg; about the robot's own mass)."""
PAYLOAD_OFFSET = 0.1
"""Payload CoM offset drawn in ±0.1 m along the trunk's x and y (as the ``payload`` preset)."""


@dataclass(frozen=True)
class Axis:
    """One stress axis: its levels run from ``nominal`` (fraction 0) to ``hardest`` (fraction 1).

    ``knob`` is the config field a level sets, ``scale`` turns a level into the knob's value
    (the push axis counts N·s and sets N), and ``extra`` are fixed kwargs of every level of the axis.
    """

    name: str
    label: str
    unit: str
    knob: str
    nominal: float
    hardest: float
    scale: float = 1.0
    extra: Mapping[str, Any] = field(default_factory=dict)

    def level(self, fraction: float) -> float:
        """The axis level (in ``unit``) at ``fraction`` of the way from nominal to hardest."""
        return (1.0 - fraction) * self.nominal + fraction * self.hardest  # exact at both ends

    def env_kwargs(self, fraction: float) -> dict[str, Any]:
        """The env kwargs of the level at ``fraction`` (on top of the base command); none at
        fraction 0, the nominal world, which is thus the same run for every axis."""
        if fraction == 0.0:
            return {}
        value = self.level(fraction) * self.scale
        if self.knob == "friction":
            return {**self.extra, "friction": (value, value)}
        return {**self.extra, self.knob: value}

    def definition(self) -> dict[str, Any]:
        """What identifies the axis in the results and the checkpoint."""
        return {k: v for k, v in asdict(self).items() if k != "label"} | {"extra": dict(self.extra)}


def _capped(knob: str, value: float, scale: float = 1.0) -> float:
    """``value`` (in axis units, knob = ``value × scale``) within the knob's config bound."""
    bound = FIELD_BOUNDS[knob]
    return float(np.clip(value * scale, bound.low, bound.high) / scale)


def axes(base_speed: float = BASE_SPEED) -> dict[str, Axis]:
    """The stress axes, their hardest levels cut by ``FIELD_BOUNDS`` as it is now (read at run time,
    so a wider speed or yaw-rate bound widens those axes); the speed axis starts at ``base_speed``."""
    speed, yaw = FIELD_BOUNDS["forward_speed"], FIELD_BOUNDS["yaw_rate"]
    push = {"push_duration": PUSH_DURATION, "push_interval": PUSH_INTERVAL}
    force_per_impulse = 1.0 / PUSH_DURATION
    out = [
        Axis(
            "push",
            "push",
            "N·s",
            "push_force",
            0.0,
            _capped("push_force", MAX_PUSH_IMPULSE, force_per_impulse),
            force_per_impulse,
            push,
        ),
        Axis("slope_up", "slope up", "°", "slope_deg", 0.0, _capped("slope_deg", MAX_SLOPE)),
        Axis("slope_down", "slope down", "°", "slope_deg", 0.0, _capped("slope_deg", MAX_SLOPE, -1.0), -1.0),
        Axis("terrain", "terrain", "m", "terrain_amplitude", 0.0, _capped("terrain_amplitude", MAX_TERRAIN)),
        Axis("friction", "low friction", "μ", "friction", NOMINAL_FRICTION, MIN_FRICTION),
        Axis("speed", "speed", "m/s", "forward_speed", base_speed, float(speed.high)),
        Axis("yaw_rate", "yaw rate", "rad/s", "yaw_rate", 0.0, float(yaw.high)),
        Axis("imu_latency", "IMU latency", "s", "imu_latency", 0.0, _capped("imu_latency", MAX_IMU_LATENCY)),
        Axis(
            "payload",
            "payload",
            "kg",
            "payload_mass",
            0.0,
            _capped("payload_mass", MAX_PAYLOAD),
            extra={"payload_offset": PAYLOAD_OFFSET},
        ),
    ]
    return {a.name: a for a in out}


# --- tracking ----------------------------------------------------------------------------------


def within(measured: float, command: float, floor: float) -> bool:
    """``measured`` is within :data:`TRACKING_TOLERANCE` of ``command`` (at least ± ``floor``)."""
    return bool(abs(measured - command) <= max(TRACKING_TOLERANCE * abs(command), floor))


def tracks(speed: float, yaw_rate: float, command_speed: float, command_yaw_rate: float, check_yaw: bool) -> bool:
    """The tracking test of one episode (module doc): mean speed along the command (m/s, along the
    slope's surface) within 20 % of the commanded speed and, with ``check_yaw``, the mean yaw rate
    (rad/s) within 20 % of the commanded yaw rate."""
    if not math.isfinite(speed) or not within(speed, command_speed, SPEED_FLOOR):
        return False
    return not check_yaw or (math.isfinite(yaw_rate) and within(yaw_rate, command_yaw_rate, YAW_RATE_FLOOR))


def mean_yaw_rate(time_s: np.ndarray, heading_error_deg: np.ndarray, command_yaw_rate: float) -> float:
    """Mean yaw rate (rad/s) over ``time_s``: the commanded rate (the heading reference turns at it)
    plus the net change of the unwrapped heading error over the window."""
    if time_s.size < 2 or time_s[-1] <= time_s[0]:
        return float("nan")
    error = np.unwrap(np.radians(heading_error_deg))
    return float(command_yaw_rate + (error[-1] - error[0]) / (time_s[-1] - time_s[0]))


def along_slope(horizontal_speed: float, slope_deg: float) -> float:
    """Progress along the ground's surface (m/s) from the horizontal speed along the heading."""
    return horizontal_speed / math.cos(math.radians(slope_deg))


# --- bisection ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Bisection:
    """Result of :func:`bisect_frontier`: the frontier (fraction of the axis), how it ended
    (``"nominal_fails"``, ``"all_pass"`` or ``"bracketed"``) and every fraction tried, in order."""

    frontier: float
    status: str
    tried: tuple[float, ...]


def bisect_frontier(passes: Callable[[float], bool], tol: float) -> Bisection:
    """The largest fraction in [0, 1] for which ``passes`` holds, assuming it is monotone (passes up
    to a point, fails beyond): 0 must pass (else frontier 0, ``"nominal_fails"``); if 1 passes,
    frontier 1 (``"all_pass"``); otherwise the bracket [last pass, first fail] is halved until it
    is at most ``tol`` wide and its lower end is returned (``"bracketed"``). The steps are
    :func:`bisection_step`'s."""
    results: list[tuple[float, bool]] = []
    while True:
        step = bisection_step(results, tol)
        if isinstance(step, Bisection):
            return step
        results.append((step, bool(passes(step))))


def bisection_step(results: Sequence[tuple[float, bool]], tol: float) -> float | Bisection:
    """One step of :func:`bisect_frontier` from the ``(fraction, passed)`` results so far, in the
    order tried: the next fraction to try, or the finished :class:`Bisection`. Lets a runner try
    the levels of many axes side by side (and resume) without a callback per level."""
    if not 0.0 < tol <= 1.0:
        raise ValueError(f"tol must be in (0, 1]; got {tol!r}")
    tried = tuple(fraction for fraction, _ in results)
    if not results:
        return 0.0
    if not results[0][1]:
        return Bisection(0.0, "nominal_fails", tried)
    if len(results) == 1:
        return 1.0
    if results[1][1]:
        return Bisection(1.0, "all_pass", tried)
    lo, hi = 0.0, 1.0
    for fraction, passed in results[2:]:
        lo, hi = (fraction, hi) if passed else (lo, fraction)
    if hi - lo > tol:
        return 0.5 * (lo + hi)
    return Bisection(lo, "bracketed", tried)
