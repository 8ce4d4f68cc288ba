"""The observation layout of ``QuadTrot-v0``, declared once (see :class:`quadtrot_env.env.QuadTrotEnv`).

Everything that writes or reads the observation does so by these names: the compiled step kernels
(:mod:`quadtrot_env.step_math`), the env's bounds and the PI reference controller.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from quadtrot_env.layout import Layout

OBSERVATION = Layout(
    {
        "gravity": 3,
        "heading_error": 1,
        "gyro": 3,
        "joint_pos": 12,
        "joint_vel": 12,
        "phase": 2,
        "stand_progress": 1,
        "foot_contact": 4,
        "last_action": 12,
        "command": 3,
    }
)
"""Observation fields, in order, and their sizes."""

OBSERVATION_STRUCTURE: dict[str, int] = OBSERVATION.sizes
"""Observation slices, in order, and their sizes (``OBSERVATION.sizes``)."""

OBS_SLICES = OBSERVATION.slices
"""Slice of each named part of the observation."""

OBS_SIZE = OBSERVATION.size

ODOMETRY = {"velocity_estimate": 2, "distance_error": 2}
"""``observe_odometry``'s fields after ``command``: the leg-odometry velocity (forward, lateral;
m/s) and its integrated error to the command (m; :class:`~quadtrot_env.odometry.Odometry`)."""


def observation_layout(observe_odometry: bool) -> Layout:
    """The fields of an env's observation: :data:`OBSERVATION`, then :data:`ODOMETRY` when it
    observes the odometry."""
    return Layout({**OBSERVATION.sizes, **ODOMETRY}) if observe_odometry else OBSERVATION


def observed_clock(t: ArrayLike, stand_duration: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """The observation's ``phase`` ``(..., 2)`` (sin, cos of 2π·phase) and ``stand_progress``
    ``(...)`` at episode times ``t`` (s), as the step kernel writes them."""
    t = np.asarray(t, dtype=np.float64)
    angle = 2 * np.pi * ((np.maximum(t - stand_duration, 0.0) / period) % 1.0)
    return np.stack([np.sin(angle), np.cos(angle)], axis=-1), np.minimum(t / stand_duration, 1.0)


def with_clock(obs: ArrayLike, t: ArrayLike, stand_duration: float, period: float) -> np.ndarray:
    """A copy of observations ``obs`` ``(..., OBS_SIZE)`` with the phase and stand-up progress of
    episode times ``t`` (for feeding a controller observations made up field by field)."""
    out = np.array(obs, dtype=np.float64)
    phase, progress = observed_clock(t, stand_duration, period)
    out[..., OBS_SLICES["phase"]] = phase
    out[..., OBS_SLICES["stand_progress"]] = np.asarray(progress)[..., None]
    return out
