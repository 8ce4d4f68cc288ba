"""Reward terms of ``QuadTrot-v0``: one small function per term, weighted by :class:`RewardScales`.

Each term function returns the *unscaled* term; :func:`scaled_terms` multiplies each by its scale
(the env reports the products in ``info["reward_<name>"]``) and returns their sum, the reward;
:func:`reward_terms` does that for every robot of a batch in one call. Terms are written by name
into the columns of :data:`~quadtrot_env.tables.REWARD_TERMS` (the :class:`RewardScales` field order).

The functions are compiled with numba (they run every env step; a Python call per term would cost
more than the arithmetic). Each one's ``.py_func`` is the same code in plain Python. They read the
layouts of :mod:`quadtrot_env.tables` as compiled-in constants (``DEPENDS``, see :mod:`quadtrot_env.jit`).
"""

from __future__ import annotations

import math
from dataclasses import astuple

import numpy as np
from numba import njit

from quadtrot_env import config, jit, layout, tables
from quadtrot_env.config import RewardScales
from quadtrot_env.tables import COMMAND, FOOT, MOTION, OUTCOME, PARAMS, REWARD_TERMS

FORWARD_VELOCITY_SIGMA = 0.1
"""Width (m/s) of the Gaussian velocity-tracking kernel."""

TRACKING_SIGMA_FRACTION = 0.5
"""Width of the command-tracking kernels as a fraction of the command's size: standing still
under any command earns ``e^-4`` (1.8 %) of a tracking term."""
MIN_TRACKING_SPEED = 0.1
"""Command size (m/s) below which the linear-tracking width stops shrinking (σ ≥ 0.05 m/s)."""
MIN_TRACKING_YAW_RATE = 0.2
"""Yaw-rate command (rad/s) below which the yaw-tracking width stops shrinking (σ ≥ 0.1 rad/s)."""

DISTANCE_SIGMA = 0.25
"""Width (m) of the distance-tracking kernel: a quarter metre behind (or ahead of) the command's
path costs 63 % of the term, about what a 60 N·s push costs a robot that only matches speed."""

AIR_TIME_TARGET_FRACTION = 0.5
"""``feet_air_time``'s target as a share of the plan's airborne time per swing (``Ts - τ``): a
touchdown after less than half the planned swing (a scuff, a stumble) costs reward, one after the
full swing pays. legged_gym's 0.5 s and Playground's 0.2 s are set for gaits that choose their own
step time; this trot's steps are planned (0.2 s aloft at the joystick's 0.45 s period)."""

TERM_NAMES: tuple[str, ...] = REWARD_TERMS.names
"""Reward terms in :class:`RewardScales` order, the order of :func:`scaled_terms`' output."""

INFO_KEYS: tuple[str, ...] = tuple(f"reward_{name}" for name in TERM_NAMES)
"""``info`` key of each term."""

_R_ALIVE, _R_ATTITUDE, _R_FORWARD = (REWARD_TERMS.index(k) for k in ("alive", "attitude", "forward_velocity"))
_R_LATERAL, _R_HEADING, _R_HEIGHT = (REWARD_TERMS.index(k) for k in ("lateral_drift", "heading", "height"))
_R_ACTION, _R_ACTION_RATE, _R_TORQUE = (REWARD_TERMS.index(k) for k in ("action", "action_rate", "torque"))
_R_LINEAR, _R_YAW = REWARD_TERMS.index("linear_tracking"), REWARD_TERMS.index("yaw_tracking")
_R_GAIT = REWARD_TERMS.index("gait")
_R_VERTICAL, _R_RP_RATE = REWARD_TERMS.index("vertical_velocity"), REWARD_TERMS.index("roll_pitch_rate")
_R_AIR, _R_CLEARANCE = REWARD_TERMS.index("feet_air_time"), REWARD_TERMS.index("feet_clearance")
_R_SLIP, _R_TERMINATION = REWARD_TERMS.index("feet_slip"), REWARD_TERMS.index("termination")
_R_DISTANCE = REWARD_TERMS.index("distance_tracking")
_M_ROLL, _M_PITCH, _M_HEADING = (MOTION.index(k) for k in ("roll", "pitch", "heading_error"))
_M_FORWARD, _M_LATERAL, _M_HEIGHT = (MOTION.index(k) for k in ("forward_velocity", "lateral_velocity", "height_error"))
_M_YAW_RATE, _M_VERTICAL = MOTION.index("yaw_rate"), MOTION.index("vertical_velocity")
_M_ROLL_RATE, _M_PITCH_RATE = MOTION.index("roll_rate"), MOTION.index("pitch_rate")
_F_CLEARANCE, _F_SPEED = FOOT.index("clearance"), FOOT.index("speed")
_F_FIRST, _F_AIR = FOOT.index("first_contact"), FOOT.index("air_time")
_P_AIR_TARGET, _P_CLEARANCE = PARAMS.index("air_time_target"), PARAMS.index("clearance_height")
_O_ERROR, _O_FELL = OUTCOME.index("physics_error"), OUTCOME.index("fell")
_CMD_FORWARD, _CMD_LATERAL, _CMD_YAW = (COMMAND.index(k) for k in ("forward", "lateral", "yaw_rate"))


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
def lateral_drift(v_lateral: float, v_command: float) -> float:
    """``-(v_lat - v_lat,cmd)²``, m/s: sideways speed off the command."""
    err = v_lateral - v_command
    return -(err * err)


@njit(cache=True)
def linear_tracking(v_forward: float, v_lateral: float, c_forward: float, c_lateral: float) -> float:
    """``exp(-|v - c|² / σ²)`` of the horizontal velocity (m/s, along the commanded heading) and its
    command, ``σ = 0.5·max(|c|, 0.1 m/s)``: the kernel narrows with the command, so standing
    still never pays under a small command (a fixed σ = 0.25 m/s pays 96 % of it at 0.1 m/s)."""
    ex, ey = v_forward - c_forward, v_lateral - c_lateral
    sigma = TRACKING_SIGMA_FRACTION * max(math.sqrt(c_forward * c_forward + c_lateral * c_lateral), MIN_TRACKING_SPEED)
    return math.exp(-(ex * ex + ey * ey) / (sigma * sigma))


@njit(cache=True)
def yaw_tracking(yaw_rate: float, command: float) -> float:
    """``exp(-(ω - ω_cmd)² / σ²)`` (rad/s), ``σ = 0.5·max(|ω_cmd|, 0.2 rad/s)``."""
    err = yaw_rate - command
    sigma = TRACKING_SIGMA_FRACTION * max(abs(command), MIN_TRACKING_YAW_RATE)
    return math.exp(-(err * err) / (sigma * sigma))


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
def gait(contact: np.ndarray, swing: np.ndarray) -> float:
    """Share of the feet whose contact is the plan's: on the ground where the plan has the foot in
    stance, off it where in swing (``contact``, ``swing``: ``(4,)``, 1/0), in [0, 1]."""
    agree = 0
    for i in range(contact.shape[0]):
        agree += (contact[i] > 0.5) == (swing[i] < 0.5)
    return agree / contact.shape[0]


@njit(cache=True)
def torque(force: np.ndarray) -> float:
    """``-Σ τ²`` of the actuator forces (N·m)."""
    return -_squared_norm(force)


@njit(cache=True)
def vertical_velocity(v_z: float) -> float:
    """``-v_z²`` (m/s), the base's velocity off the slope plane."""
    return -(v_z * v_z)


@njit(cache=True)
def roll_pitch_rate(omega_x: float, omega_y: float) -> float:
    """``-(ω_x² + ω_y²)`` (rad/s), the base's body-frame roll and pitch rates."""
    return -(omega_x * omega_x + omega_y * omega_y)


@njit(cache=True)
def feet_air_time(air_time: np.ndarray, first_contact: np.ndarray, target: float, command: np.ndarray) -> float:
    """``Σ_feet (t_air - target)·first_contact`` (s) while the command is non-zero, else 0
    (legged_gym's): each touchdown pays its time aloft beyond ``target``, or costs the shortfall."""
    if command[0] == 0.0 and command[1] == 0.0 and command[2] == 0.0:
        return 0.0
    total = 0.0
    for i in range(air_time.shape[0]):
        total += (air_time[i] - target) * first_contact[i]
    return total


@njit(cache=True)
def feet_clearance(clearance: np.ndarray, speed: np.ndarray, height: float) -> float:
    """``-Σ_feet |z_foot - h|·√|v_xy,foot|`` (Playground's): a foot moving over the ground should
    be at the swing apex ``h`` (m); a still foot costs nothing."""
    total = 0.0
    for i in range(clearance.shape[0]):
        total += abs(clearance[i] - height) * math.sqrt(speed[i])
    return -total


@njit(cache=True)
def feet_slip(contact: np.ndarray, speed: np.ndarray) -> float:
    """``-Σ_feet contact·|v_xy,foot|²`` (m²/s²): stance feet sliding over the ground."""
    total = 0.0
    for i in range(contact.shape[0]):
        if contact[i] > 0.5:
            total += speed[i] * speed[i]
    return -total


@njit(cache=True)
def distance_tracking(distance: np.ndarray) -> float:
    """``exp(-|e|² / σ²)``, ``σ = 0.25 m``, of the distance error ``e (2,)`` (m): the integral of
    the true velocity minus the command along the heading since the command changed (clipped at
    ±1 m), so that a robot pushed off the command's path is paid to make the distance up."""
    return math.exp(-(distance[0] * distance[0] + distance[1] * distance[1]) / (DISTANCE_SIGMA * DISTANCE_SIGMA))


@njit(cache=True)
def termination(fell: bool) -> float:
    """``-1`` at the step that ends the episode in a fall (not at a truncation), else 0."""
    return -1.0 if fell else 0.0


@njit(cache=True)
def scaled_terms(
    motion: np.ndarray,
    command: np.ndarray,
    a: np.ndarray,
    last_action: np.ndarray,
    force: np.ndarray,
    contact: np.ndarray,
    swing: np.ndarray,
    feet: np.ndarray,
    distance: np.ndarray,
    fell: bool,
    params: np.ndarray,
    scales: np.ndarray,
    out: np.ndarray,
) -> float:
    """Write ``scale · term`` of every term into ``out`` (``REWARD_TERMS`` columns); return their sum.

    ``motion`` is the base motion (:data:`~quadtrot_env.tables.MOTION`: roll, pitch, heading error
    in rad, forward and lateral velocity in m/s, height error in m, yaw rate in rad/s, vertical
    velocity in m/s, roll and pitch rates in rad/s); ``command`` the command being tracked
    (:data:`~quadtrot_env.tables.COMMAND`; 0 while standing up); ``contact`` the feet on the
    ground and ``swing`` the feet the plan has in the air (``(4,)``, 1/0); ``feet (4, FOOT)`` the
    feet's motion (:data:`~quadtrot_env.tables.FOOT`); ``distance (2,)`` the true distance error
    (m, :func:`distance_tracking`); ``fell`` whether the step ended in a fall;
    ``params`` the :data:`~quadtrot_env.tables.PARAMS` (air-time target, clearance height);
    ``scales`` is :func:`scale_vector` of the scales.
    """
    out[_R_ALIVE] = alive()
    out[_R_ATTITUDE] = attitude(motion[_M_ROLL], motion[_M_PITCH])
    out[_R_FORWARD] = forward_velocity(motion[_M_FORWARD], command[_CMD_FORWARD])
    out[_R_LATERAL] = lateral_drift(motion[_M_LATERAL], command[_CMD_LATERAL])
    out[_R_HEADING] = heading(motion[_M_HEADING])
    out[_R_HEIGHT] = height(motion[_M_HEIGHT])
    out[_R_ACTION] = action(a)
    out[_R_ACTION_RATE] = action_rate(a, last_action)
    out[_R_TORQUE] = torque(force)
    out[_R_LINEAR] = linear_tracking(
        motion[_M_FORWARD], motion[_M_LATERAL], command[_CMD_FORWARD], command[_CMD_LATERAL]
    )
    out[_R_YAW] = yaw_tracking(motion[_M_YAW_RATE], command[_CMD_YAW])
    out[_R_GAIT] = gait(contact, swing)
    out[_R_VERTICAL] = vertical_velocity(motion[_M_VERTICAL])
    out[_R_RP_RATE] = roll_pitch_rate(motion[_M_ROLL_RATE], motion[_M_PITCH_RATE])
    out[_R_AIR] = feet_air_time(feet[:, _F_AIR], feet[:, _F_FIRST], params[_P_AIR_TARGET], command)
    out[_R_CLEARANCE] = feet_clearance(feet[:, _F_CLEARANCE], feet[:, _F_SPEED], params[_P_CLEARANCE])
    out[_R_SLIP] = feet_slip(contact, feet[:, _F_SPEED])
    out[_R_TERMINATION] = termination(fell)
    out[_R_DISTANCE] = distance_tracking(distance)
    total = 0.0
    for k in range(out.shape[0]):
        out[k] *= scales[k]
        total += out[k]
    return total


@njit(cache=True)
def reward_terms(
    motion: np.ndarray,
    v_command: np.ndarray,
    a: np.ndarray,
    last_action: np.ndarray,
    actuator_force: np.ndarray,
    actuators: np.ndarray,
    contact: np.ndarray,
    swing: np.ndarray,
    feet: np.ndarray,
    distance: np.ndarray,
    params: np.ndarray,
    scales: np.ndarray,
    outcome: np.ndarray,
    rows: np.ndarray,
    terms: np.ndarray,
    reward: np.ndarray,
) -> None:
    """:func:`scaled_terms` for each listed robot (arrays ``(n, ...)``, ``v_command (n, 3)``; ``actuator_force (n, nu)``
    read at ``actuators``; ``contact``, ``swing (n, 4)``; ``feet (n, 4, FOOT)``; ``distance (n, 2)``; the fall from ``outcome``), into
    ``terms (n, R)`` and ``reward (n,)``; every term is 0 after a physics divergence."""
    force = np.empty(actuators.shape[0])
    for r in rows:
        for j in range(actuators.shape[0]):
            force[j] = actuator_force[r, actuators[j]]
        total = scaled_terms(
            motion[r], v_command[r], a[r], last_action[r], force, contact[r], swing[r], feet[r], distance[r],
            outcome[r, _O_FELL] != 0, params, scales, terms[r],
        )  # fmt: skip
        if outcome[r, _O_ERROR]:
            total = 0.0
            for k in range(terms.shape[1]):
                terms[r, k] = 0.0
        reward[r] = total


def scale_vector(scales: RewardScales) -> np.ndarray:
    """The scales as an array in ``TERM_NAMES`` order."""
    return np.array(astuple(scales), dtype=np.float64)


DEPENDS = (config, layout, tables)
"""Modules whose constants the kernels here compile in (see :mod:`quadtrot_env.jit`)."""
_DEPENDENCY_KEY = jit.dependency_key(*DEPENDS)


@njit(cache=True)
def _compiled_dependency_key() -> int:
    return _DEPENDENCY_KEY


jit.guard(globals(), _compiled_dependency_key, _DEPENDENCY_KEY)
