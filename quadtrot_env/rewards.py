"""Reward terms of ``QuadTrot-v0``: one small function per term, weighted by :class:`RewardScales`.

Each function returns the *unscaled* term; the env multiplies by the scale and reports the product
in ``info["reward_<name>"]``. The reward is the sum of the scaled terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from quadtrot_env.config import RewardScales

FORWARD_VELOCITY_SIGMA = 0.1
"""Width (m/s) of the Gaussian velocity-tracking kernel."""


@dataclass(slots=True)
class RewardState:
    """What the reward reads after a step (base frame = heading-aligned where noted)."""

    roll: float  # rad
    pitch: float  # rad
    heading_error: float  # rad, yaw minus the initial yaw
    forward_velocity: float  # m/s along the initial heading
    lateral_velocity: float  # m/s perpendicular to it
    command_velocity: float  # m/s
    height_error: float  # m, base height minus the walking-posture height
    action: np.ndarray  # (12,)
    last_action: np.ndarray  # (12,)
    torque: np.ndarray  # (12,) N·m


def alive(s: RewardState) -> float:
    return 1.0


def attitude(s: RewardState) -> float:
    return -(s.roll**2 + s.pitch**2)


def forward_velocity(s: RewardState) -> float:
    return math.exp(-((s.forward_velocity - s.command_velocity) ** 2) / FORWARD_VELOCITY_SIGMA**2)


def lateral_drift(s: RewardState) -> float:
    return -(s.lateral_velocity**2)


def heading(s: RewardState) -> float:
    return -(s.heading_error**2)


def height(s: RewardState) -> float:
    return -(s.height_error**2)


def action(s: RewardState) -> float:
    return -float(np.dot(s.action, s.action))


def action_rate(s: RewardState) -> float:
    d = s.action - s.last_action
    return -float(np.dot(d, d))


def torque(s: RewardState) -> float:
    return -float(np.dot(s.torque, s.torque))


TERMS = {f.name: globals()[f.name] for f in fields(RewardScales)}
"""Reward term functions by name, in :class:`RewardScales` order."""


def scaled_terms(state: RewardState, scales: RewardScales) -> dict[str, float]:
    """Scaled value of every term, keyed ``reward_<name>``."""
    return {f"reward_{name}": getattr(scales, name) * fn(state) for name, fn in TERMS.items()}
