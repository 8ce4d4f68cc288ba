"""The one place a step's ``info`` is built, for the single env and the vector envs alike.

``info`` reports the true base state from the simulator (not the IMU's reading): see the class
docstring of :class:`~quadtrot_env.env.QuadTrotEnv` for each key. Its keys are the tables below,
then every scaled reward term (``reward_<name>``, :data:`quadtrot_env.rewards.INFO_KEYS`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadtrot_env import rewards
from quadtrot_env.tables import MOTION, OUTCOME

MOTION_INFO: tuple[tuple[str, str, float], ...] = (
    ("roll_deg", "roll", 180.0 / math.pi),
    ("pitch_deg", "pitch", 180.0 / math.pi),
    ("heading_error_deg", "heading_error", 180.0 / math.pi),
    ("forward_velocity", "forward_velocity", 1.0),
    ("lateral_velocity", "lateral_velocity", 1.0),
    ("yaw_rate", "yaw_rate", 1.0),
)
"""Info key, its :data:`~quadtrot_env.tables.MOTION` column and the unit factor (rad → deg)."""
FLAG_INFO = ("ik_clamped", "physics_error", "fell")
"""Info keys that are :data:`~quadtrot_env.tables.OUTCOME` flags (bool)."""
ARRAY_INFO: tuple[tuple[str, str], ...] = (
    ("base_pos", "base_pos"),
    ("foot_force", "foot_force"),
    ("planned_swing", "swing"),
    ("command", "v_command"),
)
"""Info key and the :class:`~quadtrot_env.pipeline.StepPipeline` array it copies, per robot."""
STEP_INFO_KEYS = (
    "time",
    *(k for k, _, _ in MOTION_INFO),
    *FLAG_INFO,
    "foot_contact",
    "foot_pos",
    *(k for k, _ in ARRAY_INFO),
    *rewards.INFO_KEYS,
)
"""Every key of a step's info."""
RESET_INFO_KEYS = ("time", "physics_error")
"""Every key of a reset's info."""

_MOTION = [(key, MOTION.index(column), scale) for key, column, scale in MOTION_INFO]
_FLAGS = [(key, OUTCOME.index(key)) for key in FLAG_INFO]


def step_info(pipeline: Any, foot_pos: np.ndarray, row: int | None = None) -> dict[str, Any]:
    """The step's info of robot ``row`` (Python scalars and ``(4,)``-shaped arrays: the single
    env), or with ``row=None`` of every robot as ``(n, ...)`` arrays (the vector envs).
    ``foot_pos``: the foot-sphere centres ``(4, 3)`` or ``(n, 4, 3)`` (m, world), already a copy."""
    p = pipeline
    if row is None:
        motion, outcome, terms = p.motion.T, p.outcome.T.astype(bool), p.terms.T.copy()
        info: dict[str, Any] = {"time": p.report_time.copy()}
        arrays = {key: getattr(p, name).copy() for key, name in ARRAY_INFO}
        contact = p.contact > 0.5
    else:  # plain floats from one row: the single env's step is a few µs of Python around MuJoCo
        motion, outcome, terms = p.motion[row].tolist(), p.outcome[row].astype(bool).tolist(), p.terms[row].tolist()
        info = {"time": float(p.report_time[row])}
        arrays = {key: getattr(p, name)[row].copy() for key, name in ARRAY_INFO}
        contact = p.contact[row] > 0.5
    info.update({key: motion[col] * scale for key, col, scale in _MOTION})
    info.update({key: outcome[col] for key, col in _FLAGS})
    info["foot_contact"], info["foot_pos"] = contact, foot_pos
    info.update(arrays)
    info.update(zip(rewards.INFO_KEYS, terms, strict=True))
    return info


def reset_info(pipeline: Any, row: int | None = None) -> dict[str, Any]:
    """A reset's info: the episode clock and a clear physics flag, as :func:`step_info` gives them."""
    if row is None:
        return {"time": pipeline.report_time.copy(), "physics_error": np.zeros(pipeline.n, dtype=bool)}
    return {"time": float(pipeline.report_time[row]), "physics_error": False}
