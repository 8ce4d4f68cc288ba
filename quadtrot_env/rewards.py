"""Reward terms of ``QuadTrot-v0``: one small function per term, weighted by :class:`RewardScales`.

Each term function returns the *unscaled* term; :func:`scaled_terms` multiplies each by its scale
(the env reports the products in ``info["reward_<name>"]``) and returns their sum, the reward.

The functions are compiled with numba (they run every env step; a Python call per term would cost
more than the arithmetic). Each one's ``.py_func`` is the same code in plain Python. They only call
compiled functions of this module: numba's cache does not notice edits in other files.
"""

from __future__ import annotations

import math
from dataclasses import astuple, fields

import numpy as np
from numba import njit

from quadtrot_env.config import RewardScales

FORWARD_VELOCITY_SIGMA = 0.1
"""Width (m/s) of the Gaussian velocity-tracking kernel."""

TERM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(RewardScales))
"""Reward terms in :class:`RewardScales` order, the order of :func:`scaled_terms`' output."""

INFO_KEYS: tuple[str, ...] = tuple(f"reward_{name}" for name in TERM_NAMES)
"""``info`` key of each term."""


@njit(cache=True)
def alive() -> float:
    return 1.0


@njit(cache=True)
def attitude(roll: float, pitch: float) -> float:
    """``-(roll² + pitch²)``, angles in rad."""
    return -(roll * roll + pitch * pitch)


@njit(cache=True)
def forward_velocity(v_forward: float, v_command: float) -> float:
    """Gaussian tracking kernel ``exp(-(v - v_cmd)² / σ²)``, m/s."""
    err = v_forward - v_command
    return math.exp(-(err * err) / (FORWARD_VELOCITY_SIGMA * FORWARD_VELOCITY_SIGMA))


@njit(cache=True)
def lateral_drift(v_lateral: float) -> float:
    return -(v_lateral * v_lateral)


@njit(cache=True)
def heading(heading_error: float) -> float:
    return -(heading_error * heading_error)


@njit(cache=True)
def height(height_error: float) -> float:
    return -(height_error * height_error)


@njit(cache=True)
def _squared_norm(x: np.ndarray) -> float:
    total = 0.0
    for v in x:
        total += v * v
    return total


@njit(cache=True)
def action(a: np.ndarray) -> float:
    """``-|a|²`` of the (clipped) action."""
    return -_squared_norm(a)


@njit(cache=True)
def action_rate(a: np.ndarray, last_action: np.ndarray) -> float:
    """``-|a - a_prev|²``."""
    total = 0.0
    for i in range(a.shape[0]):
        d = a[i] - last_action[i]
        total += d * d
    return -total


@njit(cache=True)
def torque(force: np.ndarray) -> float:
    """``-Σ τ²`` of the actuator forces (N·m)."""
    return -_squared_norm(force)


@njit(cache=True)
def scaled_terms(
    base: np.ndarray,
    v_command: float,
    a: np.ndarray,
    last_action: np.ndarray,
    force: np.ndarray,
    scales: np.ndarray,
    out: np.ndarray,
) -> float:
    """Write ``scale · term`` of every term into ``out`` (``TERM_NAMES`` order); return their sum.

    ``base`` is the env's base state ``(roll, pitch, heading_error, v_forward, v_lateral,
    height_error)`` (rad, m/s, m); ``scales`` is :func:`scale_vector` of the scales.
    """
    out[0] = alive()
    out[1] = attitude(base[0], base[1])
    out[2] = forward_velocity(base[3], v_command)
    out[3] = lateral_drift(base[4])
    out[4] = heading(base[2])
    out[5] = height(base[5])
    out[6] = action(a)
    out[7] = action_rate(a, last_action)
    out[8] = torque(force)
    total = 0.0
    for k in range(out.shape[0]):
        out[k] *= scales[k]
        total += out[k]
    return total


def scale_vector(scales: RewardScales) -> np.ndarray:
    """The scales as an array in ``TERM_NAMES`` order."""
    return np.array(astuple(scales), dtype=np.float64)
