"""The observation layout of ``QuadTrot-v0``, declared once (see :class:`quadtrot_env.env.QuadTrotEnv`).

Everything that writes or reads the observation does so by these names: the compiled step kernels
(:mod:`quadtrot_env.step_math`), the env's bounds and the PI reference controller.
"""

from __future__ import annotations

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
