"""The per-step arithmetic of ``QuadTrot-v0``, compiled with numba.

An env step runs about 100 µs of MuJoCo physics. The math around it (action check, contacts,
observation, base state) works on a few dozen numbers, where a numpy call (about 1 µs) costs
more than the arithmetic. Compiled, each function here costs about a microsecond a call or less,
so the env step stays close to the physics (``benchmarks/bench_throughput.py``).

Each function's ``.py_func`` is the same code in plain Python (the tests compare the two), and
``NUMBA_DISABLE_JIT=1`` runs everything uncompiled for debugging. These functions only call
compiled functions of this module: numba's on-disk cache does not notice edits in other files.
Angles in rad, quaternions MuJoCo's ``(w, x, y, z)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

BASE_STATE_SIZE = 6
"""Entries of :func:`base_state`'s output: roll, pitch, heading error (rad), forward and lateral
velocity (m/s, along the commanded heading), height error (m)."""


@njit(cache=True)
def wrap_angle(angle: float) -> float:
    """Angle wrapped to ``[-π, π)`` (rad)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def clip_action(action: np.ndarray, out: np.ndarray) -> int:
    """Clip ``action`` into ``[-1, 1]``, writing ``out``; return the index of the first
    non-finite entry (``out`` is then incomplete), or -1 when all are finite."""
    for i in range(action.shape[0]):
        v = action[i]
        if not math.isfinite(v):
            return i
        out[i] = min(max(v, -1.0), 1.0)
    return -1


@njit(cache=True)
def all_finite(qpos: np.ndarray, qvel: np.ndarray) -> bool:
    """Whether every entry of the physics state is finite (no divergence)."""
    for v in qpos:
        if not math.isfinite(v):
            return False
    for v in qvel:  # noqa: SIM110 (a plain loop compiles to the tightest code)
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def floor_contacts(
    pairs: np.ndarray,
    efc_address: np.ndarray,
    efc_force: np.ndarray,
    leg_of_geom: np.ndarray,
    is_floor: np.ndarray,
    ends_episode: np.ndarray,
    feet: np.ndarray,
    force: np.ndarray,
) -> bool:
    """Foot-ground contacts, their normal forces, and whether a body that ends the episode
    touches the ground.

    Args:
        pairs: geom ids of the active contacts, ``(ncon, 2)`` (``data.contact.geom``).
        efc_address: each contact's first constraint row (``data.contact.efc_address``); with
            elliptic cones that row holds the normal force.
        efc_force: the constraint forces (``data.efc_force``).
        leg_of_geom: per geom, the leg whose foot it is (0-3), or -1.
        is_floor: per geom, whether it is ground (attached to the world body).
        ends_episode: per geom, whether touching the ground ends the episode (trunk, thighs).
        feet: out, ``(4,)``: 1.0 where the foot touches the ground, else 0.0.
        force: out, ``(4,)``: normal contact force on each foot (N), 0 off the ground.
    """
    feet[:] = 0.0
    force[:] = 0.0
    body_on_floor = False
    for k in range(pairs.shape[0]):
        g1, g2 = pairs[k, 0], pairs[k, 1]
        if is_floor[g1] == is_floor[g2]:
            continue
        robot = g2 if is_floor[g1] else g1
        leg = leg_of_geom[robot]
        if leg >= 0:
            feet[leg] = 1.0
            if efc_address[k] >= 0:
                force[leg] += efc_force[efc_address[k]]
        body_on_floor = body_on_floor or ends_episode[robot]
    return body_on_floor


@njit(cache=True)
def _put(out: np.ndarray, start: int, values: np.ndarray) -> int:
    for i in range(values.shape[0]):
        out[start + i] = values[i]
    return start + values.shape[0]


@njit(cache=True)
def observation(
    quat: np.ndarray,
    gyro: np.ndarray,
    joint_pos: np.ndarray,
    joint_vel: np.ndarray,
    phase: float,
    stand_progress: float,
    feet: np.ndarray,
    last_action: np.ndarray,
    command: np.ndarray,
    heading_reference: float,
    low: np.ndarray,
    high: np.ndarray,
    out: np.ndarray,
) -> None:
    """Assemble the observation into ``out``, clipped to ``[low, high]``.

    Slices in :data:`quadtrot_env.observation.OBSERVATION_STRUCTURE` order: gravity direction in {B}
    ``(sin(pitch), -sin(roll)·cos(pitch), -cos(roll)·cos(pitch))`` and heading error (yaw minus
    ``heading_reference``, wrapped), both from the IMU quaternion; gyro; joint angles and
    velocities; ``sin, cos`` of ``2π·phase``; the stand-up progress; foot contacts; the last
    action; the command.
    """
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    out[0] = 2 * (w * y - x * z)
    out[1] = -2 * (w * x + y * z)
    out[2] = -(1 - 2 * (x * x + y * y))
    out[3] = wrap_angle(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) - heading_reference)
    k = _put(out, 4, gyro)
    k = _put(out, k, joint_pos)
    k = _put(out, k, joint_vel)
    out[k], out[k + 1] = math.sin(2 * math.pi * phase), math.cos(2 * math.pi * phase)
    out[k + 2] = stand_progress
    k = _put(out, k + 3, feet)
    k = _put(out, k, last_action)
    _put(out, k, command)
    for i in range(out.shape[0]):
        out[i] = min(max(out[i], low[i]), high[i])


@njit(cache=True)
def base_state(
    free_qpos: np.ndarray, free_qvel: np.ndarray, heading_reference: float, height: float, out: np.ndarray
) -> None:
    """True base state from the free joint (``qpos (7,)``: position, quaternion; ``qvel (6,)``,
    world linear velocity first), into ``out (BASE_STATE_SIZE,)``: roll, pitch (z-y-x Euler),
    heading error to ``heading_reference``, forward and lateral velocity along that heading,
    and the base height minus ``height``."""
    w, x, y, z = free_qpos[3], free_qpos[4], free_qpos[5], free_qpos[6]
    out[0] = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    out[1] = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out[2] = wrap_angle(yaw - heading_reference)
    c, s = math.cos(heading_reference), math.sin(heading_reference)
    vx, vy = free_qvel[0], free_qvel[1]
    out[3] = c * vx + s * vy
    out[4] = -s * vx + c * vy
    out[5] = free_qpos[2] - height
