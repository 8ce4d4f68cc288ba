"""``QuadTrotJoystick-v0``: follow velocity commands that change every few seconds.

The env is ``QuadTrot-v0`` (same robot, action, observation, scenarios and kwargs) with its
command resampled, seeded, during the episode; see :class:`QuadTrotJoystickEnv`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadtrot_env.config import Bound, checked_number, checked_range
from quadtrot_env.env import QuadTrotEnv
from quadtrot_env.gait import (
    FORWARD_SPEED_RANGE,
    MAX_LATERAL_SPEED,
    MAX_YAW_RATE,
    cadence_period,
    command_speed,
    stance_depth_for_period,
)

JOYSTICK_REWARD_SCALES: dict[str, float] = {
    "forward_velocity": 0.0,
    "lateral_drift": 0.0,
    "heading": 0.0,
    "linear_tracking": 2.0,
    "yaw_tracking": 1.0,
}
"""Reward weights the joystick task changes from ``QuadTrot-v0``'s (the rest are the same)."""


@dataclass(frozen=True)
class CommandSampler:
    """How commands are drawn (see :class:`QuadTrotJoystickEnv`)."""

    forward_range: tuple[float, float] = FORWARD_SPEED_RANGE
    lateral_range: tuple[float, float] = (-MAX_LATERAL_SPEED, MAX_LATERAL_SPEED)
    yaw_range: tuple[float, float] = (-MAX_YAW_RATE, MAX_YAW_RATE)
    command_interval: float = 4.0
    zero_fraction: float = 0.1
    small_fraction: float = 0.2
    small_speed: float = 0.1
    small_yaw_rate: float = 0.2

    def __post_init__(self) -> None:
        lo, hi = FORWARD_SPEED_RANGE
        ranges = {
            "forward_range": Bound(lo, hi, "m/s"),
            "lateral_range": Bound(-MAX_LATERAL_SPEED, MAX_LATERAL_SPEED, "m/s"),
            "yaw_range": Bound(-MAX_YAW_RATE, MAX_YAW_RATE, "rad/s"),
        }
        for name, bound in ranges.items():
            object.__setattr__(self, name, checked_range(name, getattr(self, name), bound))
        scalars = {
            "command_interval": Bound(0.0, 3600.0, "s", open_low=True),
            "zero_fraction": Bound(0.0, 1.0),
            "small_fraction": Bound(0.0, 1.0),
            "small_speed": Bound(0.0, MAX_LATERAL_SPEED, "m/s"),
            "small_yaw_rate": Bound(0.0, MAX_YAW_RATE, "rad/s"),
        }
        for name, bound in scalars.items():
            object.__setattr__(self, name, checked_number(name, getattr(self, name), bound))
        if self.zero_fraction + self.small_fraction > 1.0:
            raise ValueError(
                f"zero_fraction + small_fraction must be <= 1; got {self.zero_fraction} + {self.small_fraction}"
            )

    def corners(self) -> np.ndarray:
        """The 8 extreme commands of the ranges ``(8, 3)``."""
        return np.array(list(itertools.product(self.forward_range, self.lateral_range, self.yaw_range)))

    def period(self) -> float:
        """The trot period (s): the cadence of the fastest command of the ranges."""
        return cadence_period(max(command_speed(*c) for c in self.corners()))

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One command ``(vx, vy, ωz)``: zero with ``zero_fraction``, each component uniform in
        ``±small_*`` (clipped to the ranges) with ``small_fraction``, else uniform in the ranges."""
        u = rng.uniform()
        ranges = np.array([self.forward_range, self.lateral_range, self.yaw_range])
        if u < self.zero_fraction:
            return np.zeros(3)
        if u < self.zero_fraction + self.small_fraction:
            small = np.array([self.small_speed, self.small_speed, self.small_yaw_rate])
            return np.clip(rng.uniform(-small, small), ranges[:, 0], ranges[:, 1])
        return rng.uniform(ranges[:, 0], ranges[:, 1])


SAMPLER_KWARGS = tuple(CommandSampler.__dataclass_fields__)
"""Keyword arguments :class:`QuadTrotJoystickEnv` takes on top of ``QuadTrot-v0``'s."""


class QuadTrotJoystickEnv(QuadTrotEnv):
    """ANYmal C trotting after a joystick: velocity commands resampled every few seconds.

    ## Description
    ``QuadTrot-v0`` with a changing command. After the 1 s stand-up the robot trots in place or
    walks at a command ``(vx, vy, ωz)`` (m/s, m/s, rad/s, along and about its commanded heading),
    a new one every ``command_interval`` s (4 s), drawn from the reset seed: zero with probability
    ``zero_fraction`` (0.1), small (each component uniform in ±``small_speed`` 0.1 m/s,
    ±``small_yaw_rate`` 0.2 rad/s) with ``small_fraction`` (0.2), else uniform in the ranges
    ``forward_range`` (-0.5, 1) m/s, ``lateral_range`` (±0.3) m/s, ``yaw_range`` (±1) rad/s.
    Episodes last 20 s by default: five commands.

    The gait keeps one period for every command: the cadence of the fastest command of the ranges
    (:func:`~quadtrot_env.gait.cadence_period`; 0.45 s with the default ranges), with the feet
    carrying each command's strides (see ``QuadTrot-v0``); every extreme command of the ranges is
    checked to be within the legs' reach at make time. The commanded heading integrates ``ωz``, so
    it is continuous across command changes.

    ## Action and observation spaces
    As ``QuadTrot-v0``; the observation's ``command`` (slice 50:53) is the current command (0 while
    standing up).

    ## Rewards
    ``QuadTrot-v0``'s terms with the weights changed by :data:`JOYSTICK_REWARD_SCALES`: the
    command-tracking terms lead,

    * linear_tracking (×2): ``exp(-|v_xy - c_xy|² / σ²)``, ``σ = 0.5·max(|c_xy|, 0.1 m/s)``
    * yaw_tracking (×1): ``exp(-(ω_z - ω_cmd)² / σ_ω²)``, ``σ_ω = 0.5·max(|ω_cmd|, 0.2 rad/s)``

    so standing still under any command earns ``e^-4`` (1.8 %) of them, however small the command
    (a fixed σ of 0.25 m/s would pay 96 % of the term for standing still under 0.1 m/s); the
    Gaussian forward-velocity, lateral-drift and heading terms are off; alive, attitude, height,
    action, action-rate and torque are as in ``QuadTrot-v0``. ``reward_scales`` overrides any.
    Each term is in ``info["reward_<name>"]``; ``info["command"]`` is the command being tracked.

    ## Episode end
    As ``QuadTrot-v0`` (fall, physics divergence, or ``episode_duration``, 20 s here).

    ## Arguments
    ``QuadTrot-v0``'s, except the command knobs (``forward_speed``, ``lateral_speed``, ``yaw_rate``,
    ``gait_period``, ``step_length``: the sampler sets them), plus the :class:`CommandSampler`
    fields: ``forward_range``, ``lateral_range``, ``yaw_range``, ``command_interval``,
    ``zero_fraction``, ``small_fraction``, ``small_speed``, ``small_yaw_rate``.

    ## Version history
    * v0: initial release.
    """

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str | None = None,
        **kwargs: Any,
    ) -> None:
        given = dict(kwargs)  # copies rebuild from these
        taken = sorted({"forward_speed", "lateral_speed", "yaw_rate", "gait_period", "step_length"} & set(kwargs))
        if taken:
            raise TypeError(f"QuadTrotJoystick-v0 samples the command itself; drop {taken}")
        self.sampler = CommandSampler(**{k: kwargs.pop(k) for k in SAMPLER_KWARGS if k in kwargs})
        period = self.sampler.period()
        scales = {**JOYSTICK_REWARD_SCALES, **(kwargs.pop("reward_scales", None) or {})}
        defaults = {"episode_duration": 20.0, "stance_depth": stance_depth_for_period(period)}
        super().__init__(
            render_mode, width, height, camera_name,
            gait_period=period, step_length=0.0, reward_scales=scales, **{**defaults, **kwargs},
        )  # fmt: skip
        self._ezpickle_kwargs = {**given, **({"xml_file": self.config.xml_file} if given.get("xml_file") else {})}
        self.setup.check_reachable(self.sampler.corners())
        self._schedule = np.zeros((0, 3))
        self._next_change = 0

    def reset_model(self) -> np.ndarray:
        obs = super().reset_model()
        cfg, s = self.config, self.sampler
        trot_time = max(cfg.episode_duration - cfg.stand_duration, 0.0)
        count = max(1, math.ceil(trot_time / s.command_interval - 1e-9))
        self._schedule = np.array([s.draw(self.np_random) for _ in range(count)])  # within the checked ranges
        self.pipeline.commands[0] = self._schedule[0]
        self._next_change = 1
        return obs

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._maybe_change_command()
        return super().step(action)

    def _maybe_change_command(self) -> None:
        """Take up the next command for the step that ends at or after its time (the env reports a
        step by its end time, as the command in ``info``); the heading reference ``heading0 +
        ωz·(t - stand)`` is kept continuous there by moving ``heading0``."""
        if self._next_change >= len(self._schedule):
            return
        cfg, p = self.config, self.pipeline
        t_trot = self.data.time + self.dt - cfg.stand_duration
        if t_trot + 1e-9 < self._next_change * self.sampler.command_interval:
            return
        new = self._schedule[self._next_change]
        p.heading0[0] += (p.commands[0, 2] - new[2]) * t_trot
        p.commands[0] = new
        self._next_change += 1

    @property
    def command_schedule(self) -> np.ndarray:
        """This episode's commands ``(k, 3)``, one per ``command_interval`` of trot."""
        return self._schedule.copy()
