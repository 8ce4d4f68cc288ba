"""The observation layout of ``QuadTrot-v0``, declared once (see :class:`quadtrot_env.env.QuadTrotEnv`)."""

from __future__ import annotations

from quadtrot_env.layout import slices

OBSERVATION_STRUCTURE: dict[str, int] = {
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
"""Observation slices, in order, and their sizes."""

OBS_SLICES = slices(OBSERVATION_STRUCTURE)
"""Slice of each named part of the observation."""

OBS_SIZE = sum(OBSERVATION_STRUCTURE.values())
