"""Configuration of ``QuadTrot-v0`` as frozen dataclasses.

Every field can be set through ``gymnasium.make("QuadTrot-v0", **kwargs)``; ``reward_scales``
takes a dict of the :class:`RewardScales` fields to change. Unknown names and bad values raise at
make time with the allowed values in the message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any


@dataclass(frozen=True)
class RewardScales:
    """Weight of each reward term (the reward is the sum of weight × term; see the env docstring)."""

    alive: float = 1.0
    attitude: float = 20.0
    forward_velocity: float = 1.0
    lateral_drift: float = 5.0
    heading: float = 5.0
    height: float = 20.0
    action: float = 0.05
    action_rate: float = 0.5
    torque: float = 2e-5


@dataclass(frozen=True)
class QuadTrotConfig:
    """Parameters of the experiment. Defaults are the paper's (SPEC §7). Units: SI, angles deg.

    Attributes:
        xml_file: MJCF of an ANYmal-like robot on a floor; ``None`` = the shipped ANYmal C scene.
        frame_skip: physics steps (``timestep`` 2 ms) per env step; 5 → 100 Hz control.
        episode_duration: simulated time before truncation (s); the paper runs 9 s.
        stand_duration: stand-up from straight legs to the walking posture (s).
        gait_period: trot period T0 (s). step_height: swing apex h (m). step_length: s (m).
        base_height: walking-posture height of the base origin above the ground (m).
        max_foot_offset: foot offset (m) per unit of action, per axis; actions are clipped to ±1.
        actuator_kp: position-actuator stiffness (N·m/rad), applied to every joint.
        actuator_kv: position-actuator damping (N·m·s/rad). torque_limit: actuator force range (N·m).
        reset_noise_scale: half-width of the uniform joint-angle noise added at reset (rad).
        max_tilt: tilt of the base z axis from vertical that ends the episode (deg).
        min_height, max_height: base height range (m) outside which the episode ends.
        reward_scales: weights of the reward terms.
    """

    xml_file: str | None = None
    frame_skip: int = 5
    episode_duration: float = 9.0
    stand_duration: float = 1.0
    gait_period: float = 2.0
    step_height: float = 0.04
    step_length: float = 0.10
    base_height: float = 0.50
    max_foot_offset: float = 0.05
    actuator_kp: float = 2000.0
    actuator_kv: float = 20.0
    torque_limit: float = 80.0
    reset_noise_scale: float = 0.01
    max_tilt: float = 40.0
    min_height: float = 0.25
    max_height: float = 1.0
    reward_scales: RewardScales = field(default_factory=RewardScales)

    def __post_init__(self) -> None:
        positive = ("episode_duration", "stand_duration", "gait_period", "base_height", "actuator_kp", "torque_limit")
        non_negative = ("step_height", "step_length", "max_foot_offset", "actuator_kv", "reset_noise_scale")
        for name in positive + non_negative:
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and math.isfinite(value)
            ok = ok and (value > 0 if name in positive else value >= 0)
            if not ok:
                bound = "> 0" if name in positive else ">= 0"
                raise ValueError(f"{name} must be a finite number {bound}; got {value!r}")
        if not isinstance(self.frame_skip, int) or not 1 <= self.frame_skip <= 50:
            raise ValueError(f"frame_skip must be an integer in [1, 50]; got {self.frame_skip!r}")
        if not 0 < self.max_tilt < 90:
            raise ValueError(f"max_tilt must be in (0, 90) deg; got {self.max_tilt!r}")
        if not 0 <= self.min_height < self.max_height:
            raise ValueError(f"need 0 <= min_height < max_height; got {self.min_height!r}, {self.max_height!r}")
        if not isinstance(self.reward_scales, RewardScales):
            raise TypeError(f"reward_scales must be a RewardScales; got {type(self.reward_scales).__name__}")

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> QuadTrotConfig:
        """Build a config from ``gymnasium.make`` keyword arguments, with clear errors."""
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - allowed)
        if unknown:
            raise TypeError(f"unknown QuadTrot-v0 argument(s) {unknown}; allowed: {sorted(allowed)}")
        scales = kwargs.pop("reward_scales", None)
        config = cls(**kwargs)
        if scales is None:
            return config
        if isinstance(scales, RewardScales):
            return replace(config, reward_scales=scales)
        terms = {f.name for f in fields(RewardScales)}
        bad = sorted(set(scales) - terms)
        if bad:
            raise TypeError(f"unknown reward term(s) {bad}; allowed: {sorted(terms)}")
        return replace(config, reward_scales=replace(RewardScales(), **scales))
