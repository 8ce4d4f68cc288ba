"""The per-step arithmetic of ``QuadTrot-v0`` around the physics, compiled with numba, for N robots.

Each kernel is one stage of :class:`quadtrot_env.pipeline.StepPipeline` for a whole batch: it
loops over the robots listed in ``rows`` (every robot of the batch, or the ones that step when
some are being reset) inside compiled code, so a stage costs one call per step whatever N is,
and about a microsecond plus a few hundred nanoseconds per robot. The single env is the N = 1
case of the same calls.

Stages: :func:`clip_actions` (action check), :func:`foot_targets` (plan + offsets), then the IK
(:func:`quadtrot_env.kinematics.solve_rows`), :func:`apply_pushes`, the physics, then
:func:`observe` (divergence check, contacts, IMU faults, observation, base motion, termination),
:func:`feet` (each foot's clearance, speed and air time over the step); rewards are
:func:`quadtrot_env.rewards.reward_terms`. :func:`observe_reset` is :func:`observe` at a reset.

Arrays are read and written by the names of their layouts (:mod:`quadtrot_env.observation`,
:mod:`quadtrot_env.tables`); those offsets are compiled in as constants, and :mod:`quadtrot_env.jit`
recompiles these kernels when a module of ``DEPENDS`` changes. Each function's ``.py_func`` is the
same code in plain Python, and ``NUMBA_DISABLE_JIT=1`` runs everything uncompiled for debugging.
Angles in rad, quaternions MuJoCo's ``(w, x, y, z)``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit

from quadtrot_env import jit, layout, observation, rotations, tables
from quadtrot_env.observation import OBSERVATION
from quadtrot_env.rotations import mul_quat, rotvec_quat, wrap_angle, yaw_of_quat
from quadtrot_env.tables import COMMAND, CONTACT_SLOT, COUNTERS, FOOT, IMU_READING, MODEL_INDEX, MOTION, OUTCOME, PARAMS

# Field offsets, compiled in as constants.
_OBS_GRAVITY, _OBS_HEADING, _OBS_GYRO = (OBSERVATION.start(k) for k in ("gravity", "heading_error", "gyro"))
_OBS_JOINT_POS, _OBS_JOINT_VEL, _OBS_PHASE = (OBSERVATION.start(k) for k in ("joint_pos", "joint_vel", "phase"))
_OBS_STAND, _OBS_CONTACT = OBSERVATION.start("stand_progress"), OBSERVATION.start("foot_contact")
_OBS_LAST_ACTION, _OBS_COMMAND = OBSERVATION.start("last_action"), OBSERVATION.start("command")
_N_JOINTS, _N_ACTION = OBSERVATION.sizes["joint_pos"], OBSERVATION.sizes["last_action"]
_M_ROLL, _M_PITCH, _M_HEADING = (MOTION.index(k) for k in ("roll", "pitch", "heading_error"))
_M_FORWARD, _M_LATERAL, _M_HEIGHT = (MOTION.index(k) for k in ("forward_velocity", "lateral_velocity", "height_error"))
_M_YAW_RATE, _M_VERTICAL = MOTION.index("yaw_rate"), MOTION.index("vertical_velocity")
_M_ROLL_RATE, _M_PITCH_RATE = MOTION.index("roll_rate"), MOTION.index("pitch_rate")
_F_CLEARANCE, _F_SPEED = FOOT.index("clearance"), FOOT.index("speed")
_F_FIRST, _F_AIR = FOOT.index("first_contact"), FOOT.index("air_time")
_I_FREE_QPOS, _I_FREE_QVEL = MODEL_INDEX.index("free_qpos"), MODEL_INDEX.index("free_qvel")
_I_QUAT, _I_GYRO, _I_SLOTS = (
    MODEL_INDEX.index("imu_quat"),
    MODEL_INDEX.index("imu_gyro"),
    MODEL_INDEX.index("contact_slots"),
)
_I_FOOT, _N_FEET = MODEL_INDEX.start("foot_contact"), MODEL_INDEX.sizes["foot_contact"]
_I_BODY, _N_BODIES = MODEL_INDEX.start("body_contact"), MODEL_INDEX.sizes["body_contact"]
_I_JOINT_QPOS, _I_JOINT_QVEL = MODEL_INDEX.start("joint_qpos"), MODEL_INDEX.start("joint_qvel")
_P_STAND, _P_PERIOD, _P_HEIGHT = (PARAMS.index(k) for k in ("stand_duration", "gait_period", "base_height"))
_P_SLOPE_TAN = PARAMS.index("slope_tan")
_P_SWING, _P_OFFSET = PARAMS.index("swing_duration"), PARAMS.index("max_foot_offset")
_P_STANCE, _P_PLAN_SPEED = PARAMS.index("stance_duration"), PARAMS.index("plan_speed")
_CMD_FORWARD, _CMD_LATERAL, _CMD_YAW_RATE = (
    COMMAND.index("forward"),
    COMMAND.index("lateral"),
    COMMAND.index("yaw_rate"),
)
_P_MAX_TILT, _P_MIN_H, _P_MAX_H = (PARAMS.index(k) for k in ("max_tilt", "min_height", "max_height"))
_P_MAX_STEPS, _P_DT = PARAMS.index("max_steps"), PARAMS.index("control_dt")
_P_BIAS, _P_TILT_NOISE, _P_GYRO_NOISE = (PARAMS.index(k) for k in ("bias_step", "tilt_noise", "gyro_noise"))
_C_STEP, _C_DELAY, _C_SPLIT = (COUNTERS.index(k) for k in ("step", "imu_delay", "imu_split"))
_C_READINGS, _C_NOISE_ROW = COUNTERS.index("imu_readings"), COUNTERS.index("noise_row")
_O_ERROR, _O_ON_FLOOR, _O_FELL = (OUTCOME.index(k) for k in ("physics_error", "body_on_floor", "fell"))
_O_TERMINATED, _O_TRUNCATED = OUTCOME.index("terminated"), OUTCOME.index("truncated")
_IMU_QUAT, _IMU_GYRO, _IMU_SIZE = IMU_READING.start("quat"), IMU_READING.start("gyro"), IMU_READING.size
_SLOT, _SLOT_FOUND, _SLOT_NORMAL = CONTACT_SLOT.size, CONTACT_SLOT.start("found"), CONTACT_SLOT.start("force")
_WARN_QACC, _WARN_QPOS, _WARN_QVEL = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
)


# --- before the physics ------------------------------------------------------------------------


@njit(cache=True)
def clip_action(action: np.ndarray, out: np.ndarray) -> int:
    """Clip one action into ``[-1, 1]``, writing ``out``; return the index of the first non-finite
    entry (``out`` is then incomplete), or -1 when all are finite."""
    for i in range(action.shape[0]):
        v = action[i]
        if not math.isfinite(v):
            return i
        out[i] = min(max(v, -1.0), 1.0)
    return -1


@njit(cache=True)
def clip_actions(actions: np.ndarray, out: np.ndarray, rows: np.ndarray) -> int:
    """:func:`clip_action` of each listed row of ``actions (n, 12)`` into ``out``; returns
    ``row·12 + index`` of the first non-finite entry, or -1."""
    for r in rows:
        bad = clip_action(actions[r], out[r])
        if bad >= 0:
            return r * actions.shape[1] + bad
    return -1


@njit(cache=True)
def planned_swing(table: np.ndarray, counters: np.ndarray, swing: np.ndarray, swing_f: np.ndarray) -> bool:
    """Every robot's planned swing at its step counter, from the plan ``table (steps, 4)`` (bool),
    into ``swing (n, 4)`` (bool) and ``swing_f`` (the same as 1.0/0.0, for the gait reward);
    False, and nothing written, when a counter is past the table (the caller plans those steps)."""
    steps = table.shape[0]
    for r in range(counters.shape[0]):
        if counters[r, _C_STEP] >= steps:
            return False
    for r in range(counters.shape[0]):
        k = counters[r, _C_STEP]
        for leg in range(table.shape[1]):
            swing[r, leg] = table[k, leg]
            swing_f[r, leg] = 1.0 if table[k, leg] else 0.0
    return True


@njit(cache=True)
def foot_targets(
    plan: np.ndarray,
    turn_sigma: np.ndarray,
    turn_directions: np.ndarray,
    commands: np.ndarray,
    counters: np.ndarray,
    action: np.ndarray,
    params: np.ndarray,
    rows: np.ndarray,
    out: np.ndarray,
) -> int:
    """Foot targets ``(n, 4, 3)`` (m, base frame) at the end of each robot's step: the planned feet
    of step ``k + 1`` from ``plan (steps, 4, 3)`` (the trot at the table's forward speed
    ``plan_speed``), plus the strides of the robot's command, plus the action's offsets
    (``max_foot_offset`` per unit). With ``σ = turn_sigma[k + 1] (4,)`` the feet's stride fractions
    (0 while standing): the turning stride ``σ·ωz·Ts`` along ``turn_directions (4, 3)``
    (:func:`quadtrot_env.gait.turning_stride`) and the linear stride ``σ·Δv·(Ts + τ)`` of the
    command's velocity minus the table's, ``Δv = (vx - plan_speed, vy)``
    (:func:`quadtrot_env.gait.linear_stride`). Returns how many listed robots are past the end of
    the table (their rows are left for the caller, which plans them)."""
    scale, swing, stance = params[_P_OFFSET], params[_P_SWING], params[_P_STANCE]
    beyond = 0
    for r in rows:
        k = counters[r, _C_STEP] + 1
        if k >= plan.shape[0]:
            beyond += 1
            continue
        turn = commands[r, _CMD_YAW_RATE] * swing
        dx = (commands[r, _CMD_FORWARD] - params[_P_PLAN_SPEED]) * stance
        dy = commands[r, _CMD_LATERAL] * stance
        for leg in range(plan.shape[1]):
            sigma = turn_sigma[k, leg]
            stride = sigma * turn
            linear = (sigma * dx, sigma * dy, 0.0)
            for j in range(3):
                target = (plan[k, leg, j] + stride * turn_directions[leg, j]) + linear[j]
                out[r, leg, j] = target + action[r, 3 * leg + j] * scale
    return beyond


@njit(cache=True)
def apply_pushes(
    time: np.ndarray,
    starts: np.ndarray,
    forces: np.ndarray,
    counts: np.ndarray,
    duration: float,
    body: int,
    rows: np.ndarray,
    xfrc_applied: np.ndarray,
) -> None:
    """The push acting at each robot's time (its latest ``starts[r, i] <= t``, held for
    ``duration`` s) as the force on ``body`` in ``xfrc_applied (n, nbody, 6)``; 0 between pushes.
    Robots without pushes (``counts[r] == 0``) are left alone."""
    for r in rows:
        if counts[r] == 0:
            continue
        t, i = time[r], -1
        for j in range(counts[r]):
            if starts[r, j] <= t:
                i = j
        pushing = i >= 0 and t < starts[r, i] + duration
        for a in range(3):
            xfrc_applied[r, body, a] = forces[r, i, a] if pushing else 0.0


# --- after the physics ------------------------------------------------------------------------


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
def _diverged(warnings: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> bool:
    """MuJoCo warned of a bad acceleration, position or velocity since reset, or the state is not finite."""
    if warnings[_WARN_QACC] > 0 or warnings[_WARN_QPOS] > 0 or warnings[_WARN_QVEL] > 0:
        return True
    return not all_finite(qpos, qvel)


@njit(cache=True)
def _contacts(sensors: np.ndarray, index: np.ndarray, contact: np.ndarray, force: np.ndarray) -> bool:
    """From the ground-contact sensors (see :func:`quadtrot_env.world.add_contact_sensors`): per
    foot, 1.0/0.0 contact into ``contact (4,)`` and the summed normal force into ``force (4,)``
    (N, in contact-list order); returns whether the trunk or a thigh touches the ground."""
    slots = index[_I_SLOTS]
    for leg in range(_N_FEET):
        adr = index[_I_FOOT + leg]
        found = int(sensors[adr + _SLOT_FOUND])
        total = 0.0
        for s in range(min(found, slots)):
            total += sensors[adr + s * _SLOT + _SLOT_NORMAL]
        contact[leg] = 1.0 if found > 0 else 0.0
        force[leg] = total
    on_floor = False
    for b in range(_N_BODIES):
        on_floor = on_floor or sensors[index[_I_BODY + b]] > 0
    return on_floor


@njit(cache=True)
def _faulty_imu(
    quat: np.ndarray,
    gyro: np.ndarray,
    counters: np.ndarray,
    ring: np.ndarray,
    bias: np.ndarray,
    noise: np.ndarray,
    params: np.ndarray,
    out: np.ndarray,
) -> None:
    """One robot's IMU reading ``quat, gyro`` through its faults, into ``out (7,)`` (IMU_READING):
    a random-walk orientation bias and white orientation noise (a small rotation applied in the
    body frame), white gyro noise, then the latency buffer (``counters[imu_delay]`` readings deep,
    the first reading repeated until it fills). ``noise`` holds the robot's standard-normal draws,
    one row per reading (bias, orientation, gyro: the enabled ones, three each)."""
    q = np.empty(4)
    dq = np.empty(4)
    for i in range(4):
        q[i] = quat[i]
    row = noise[counters[_C_NOISE_ROW]]
    counters[_C_NOISE_ROW] += 1
    col = 0
    if params[_P_BIAS] > 0:
        for a in range(3):
            bias[a] += params[_P_BIAS] * row[col + a]
        col += 3
    tx, ty, tz = bias[0], bias[1], bias[2]
    if params[_P_TILT_NOISE] > 0:
        s = params[_P_TILT_NOISE]
        tx, ty, tz = tx + s * row[col], ty + s * row[col + 1], tz + s * row[col + 2]
        col += 3
    if tx != 0.0 or ty != 0.0 or tz != 0.0:
        rotvec_quat(tx, ty, tz, dq)
        mul_quat(q, dq, q)
    delay = counters[_C_DELAY]
    slot = ring[counters[_C_READINGS] % (delay + 1)]
    for i in range(4):
        slot[_IMU_QUAT + i] = q[i]
    for a in range(3):
        slot[_IMU_GYRO + a] = gyro[a] + params[_P_GYRO_NOISE] * row[col + a] if params[_P_GYRO_NOISE] > 0 else gyro[a]
    counters[_C_READINGS] += 1
    oldest = max(counters[_C_READINGS] - 1 - delay, 0)
    out[:] = ring[oldest % (delay + 1)]


@njit(cache=True)
def _imu(
    r: int,
    sensors: np.ndarray,
    index: np.ndarray,
    mid_step: np.ndarray,
    counters: np.ndarray,
    ring: np.ndarray,
    bias: np.ndarray,
    noise: np.ndarray,
    params: np.ndarray,
    faults: bool,
    at_reset: bool,
    out: np.ndarray,
) -> None:
    """Robot ``r``'s IMU reading into ``out (7,)``: the sensors at the step's end, or as read part-way
    through it (``mid_step``, for a latency that is not a whole number of steps), through the faults."""
    if counters[r, _C_SPLIT] > 0 and not at_reset:
        quat, gyro = mid_step[r, _IMU_QUAT : _IMU_QUAT + 4], mid_step[r, _IMU_GYRO : _IMU_GYRO + 3]
    else:
        quat = sensors[index[_I_QUAT] : index[_I_QUAT] + 4]
        gyro = sensors[index[_I_GYRO] : index[_I_GYRO] + 3]
    if faults or counters[r, _C_DELAY] > 0:
        _faulty_imu(quat, gyro, counters[r], ring[r], bias[r], noise[r], params, out)
    else:
        out[_IMU_QUAT : _IMU_QUAT + 4] = quat
        out[_IMU_GYRO : _IMU_GYRO + 3] = gyro


@njit(cache=True)
def _heading_reference(heading0: float, time: float, yaw_rate: float, params: np.ndarray) -> float:
    """Commanded heading (rad): the reset yaw, turned at ``yaw_rate`` once trotting."""
    return heading0 + yaw_rate * max(time - params[_P_STAND], 0.0)


@njit(cache=True)
def _observation(
    imu: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    index: np.ndarray,
    time: float,
    heading: float,
    contact: np.ndarray,
    last_action: np.ndarray,
    command: np.ndarray,
    params: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    out: np.ndarray,
) -> None:
    """One observation into ``out``, clipped to ``[low, high]`` (fields of
    :data:`~quadtrot_env.observation.OBSERVATION`): gravity direction in {B}
    ``(sin(pitch), -sin(roll)·cos(pitch), -cos(roll)·cos(pitch))`` and heading error (yaw minus
    ``heading``, wrapped), both from the IMU quaternion; gyro; joint angles and velocities;
    ``sin, cos`` of ``2π·phase``; the stand-up progress; foot contacts; the last action; the command
    (0 while standing up)."""
    w, x, y, z = imu[_IMU_QUAT], imu[_IMU_QUAT + 1], imu[_IMU_QUAT + 2], imu[_IMU_QUAT + 3]
    out[_OBS_GRAVITY] = 2 * (w * y - x * z)
    out[_OBS_GRAVITY + 1] = -2 * (w * x + y * z)
    out[_OBS_GRAVITY + 2] = -(1 - 2 * (x * x + y * y))
    out[_OBS_HEADING] = wrap_angle(yaw_of_quat(w, x, y, z) - heading)
    for a in range(3):
        out[_OBS_GYRO + a] = imu[_IMU_GYRO + a]
    for j in range(_N_JOINTS):
        out[_OBS_JOINT_POS + j] = qpos[index[_I_JOINT_QPOS + j]]
        out[_OBS_JOINT_VEL + j] = qvel[index[_I_JOINT_QVEL + j]]
    stand = params[_P_STAND]
    phase = (max(time - stand, 0.0) / params[_P_PERIOD]) % 1.0
    out[_OBS_PHASE], out[_OBS_PHASE + 1] = math.sin(2 * math.pi * phase), math.cos(2 * math.pi * phase)
    out[_OBS_STAND] = min(time / stand, 1.0)
    for leg in range(contact.shape[0]):
        out[_OBS_CONTACT + leg] = contact[leg]
    for j in range(last_action.shape[0]):
        out[_OBS_LAST_ACTION + j] = last_action[j]
    trotting = time >= stand
    for a in range(3):
        out[_OBS_COMMAND + a] = command[a] if trotting else 0.0
    for i in range(out.shape[0]):
        out[i] = min(max(out[i], low[i]), high[i])


@njit(cache=True)
def _motion(
    free_qpos: np.ndarray, free_qvel: np.ndarray, heading: float, height: float, slope_tan: float, out: np.ndarray
) -> None:
    """The base's true motion from its free joint (``qpos (7,)``: position, quaternion; ``qvel (6,)``,
    world linear velocity first) into ``out`` (:data:`~quadtrot_env.tables.MOTION`): roll, pitch,
    heading error to ``heading``, forward and lateral velocity along it, height above the slope plane
    ``z = x·slope_tan`` minus ``height``, the yaw rate (MuJoCo's free-joint angular velocity is in
    the body frame, so ``ω_z,world = R[2, :]·ω``), the velocity off the slope plane ``v_z -
    v_x·slope_tan`` and the body-frame roll and pitch rates ``ω_x``, ``ω_y``."""
    roll, pitch, yaw = rotations.rpy_of_quat(free_qpos[3], free_qpos[4], free_qpos[5], free_qpos[6])
    out[_M_ROLL], out[_M_PITCH] = roll, pitch
    out[_M_HEADING] = wrap_angle(yaw - heading)
    c, s = math.cos(heading), math.sin(heading)
    vx, vy = free_qvel[0], free_qvel[1]
    out[_M_FORWARD] = c * vx + s * vy
    out[_M_LATERAL] = -s * vx + c * vy
    out[_M_HEIGHT] = free_qpos[2] - free_qpos[0] * slope_tan - height
    w, x, y, z = free_qpos[3], free_qpos[4], free_qpos[5], free_qpos[6]
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    out[_M_YAW_RATE] = r20 * free_qvel[3] + r21 * free_qvel[4] + r22 * free_qvel[5]
    out[_M_VERTICAL] = free_qvel[2] - vx * slope_tan
    out[_M_ROLL_RATE], out[_M_PITCH_RATE] = free_qvel[3], free_qvel[4]


@njit(cache=True)
def feet(
    geom_xpos: np.ndarray,
    foot_geoms: np.ndarray,
    foot_radius: np.ndarray,
    contact: np.ndarray,
    params: np.ndarray,
    rows: np.ndarray,
    last_pos: np.ndarray,
    air_time: np.ndarray,
    out: np.ndarray,
) -> None:
    """Each listed robot's feet over the control step just taken, into ``out (n, 4, FOOT)``
    (:data:`~quadtrot_env.tables.FOOT`), from the foot-sphere centres ``geom_xpos[r, foot_geoms]``
    (m, world, as MuJoCo's last forward pass left them) and ``contact (n, 4)`` (1/0):

    * clearance: the sphere's bottom above the slope plane, ``z - x·slope_tan - foot_radius`` (m);
    * speed: ``|Δp_xy| / dt`` against ``last_pos (n, 4, 3)``, the centres a control step earlier
      (m/s; the mean horizontal speed over the step, 0 in the first step after a reset);
    * first_contact and air_time: a foot on the ground now that was in the air at the end of the
      last step has just touched down after ``air_time`` s aloft (whole control steps, this one
      counted, as legged_gym counts them); otherwise both are 0.

    Updates ``last_pos`` and ``air_time (n, 4)``, each foot's time aloft so far (0 on the ground);
    the pipeline sets them at a reset."""
    dt, slope_tan = params[_P_DT], params[_P_SLOPE_TAN]
    for r in rows:
        for leg in range(foot_geoms.shape[0]):
            p = geom_xpos[r, foot_geoms[leg]]
            dx, dy = p[0] - last_pos[r, leg, 0], p[1] - last_pos[r, leg, 1]
            out[r, leg, _F_SPEED] = math.sqrt(dx * dx + dy * dy) / dt
            out[r, leg, _F_CLEARANCE] = p[2] - p[0] * slope_tan - foot_radius[leg]
            for a in range(3):
                last_pos[r, leg, a] = p[a]
            if contact[r, leg] > 0.5:
                landed = air_time[r, leg] > 0.0
                out[r, leg, _F_FIRST] = 1.0 if landed else 0.0
                out[r, leg, _F_AIR] = air_time[r, leg] + dt if landed else 0.0
                air_time[r, leg] = 0.0
            else:
                out[r, leg, _F_FIRST], out[r, leg, _F_AIR] = 0.0, 0.0
                air_time[r, leg] += dt


@njit(cache=True)
def observe(
    qpos: np.ndarray,
    qvel: np.ndarray,
    warnings: np.ndarray,
    time: np.ndarray,
    sensors: np.ndarray,
    mid_step: np.ndarray,
    index: np.ndarray,
    params: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    heading0: np.ndarray,
    commands: np.ndarray,
    action: np.ndarray,
    counters: np.ndarray,
    imu_ring: np.ndarray,
    imu_bias: np.ndarray,
    imu_noise: np.ndarray,
    faults: bool,
    rows: np.ndarray,
    obs: np.ndarray,
    motion: np.ndarray,
    base_pos: np.ndarray,
    report_time: np.ndarray,
    contact: np.ndarray,
    force: np.ndarray,
    v_command: np.ndarray,
    outcome: np.ndarray,
) -> None:
    """Everything a step reads from the physics, for each listed robot (arrays are ``(n, ...)``).

    Divergence check (MuJoCo's warnings, non-finite state); contacts; then, unless the physics
    diverged, the IMU reading through its faults, the observation (``obs``; ``action`` is the
    step's clipped action) and the base motion, position and time; after a divergence these keep
    their last finite values (MuJoCo resets a diverged simulation). Then the outcome flags (fell:
    tilt beyond ``max_tilt``, height out of ``[min_height, max_height]`` or the trunk or a thigh on
    the ground; terminated; truncated after ``max_steps``) and the command for the reward (``v_command (n, 3)``, 0 while
    standing).
    The step counter advances.
    """
    imu = np.empty(_IMU_SIZE)
    f, fv = index[_I_FREE_QPOS], index[_I_FREE_QVEL]
    stand, max_steps = params[_P_STAND], params[_P_MAX_STEPS]
    for r in rows:
        counters[r, _C_STEP] += 1
        error = _diverged(warnings[r], qpos[r], qvel[r])
        on_floor = _contacts(sensors[r], index, contact[r], force[r])
        t = time[r]
        if not error:
            heading = _heading_reference(heading0[r], t, commands[r, _CMD_YAW_RATE], params)
            _imu(r, sensors[r], index, mid_step, counters, imu_ring, imu_bias, imu_noise, params, faults, False, imu)
            _observation(
                imu, qpos[r], qvel[r], index, t, heading, contact[r], action[r], commands[r], params, low, high, obs[r]
            )
            free = qpos[r, f : f + 7]
            _motion(free, qvel[r, fv : fv + 6], heading, params[_P_HEIGHT], params[_P_SLOPE_TAN], motion[r])
            base_pos[r, 0], base_pos[r, 1], base_pos[r, 2] = qpos[r, f], qpos[r, f + 1], qpos[r, f + 2]
            report_time[r] = t
        roll, pitch = motion[r, _M_ROLL], motion[r, _M_PITCH]
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch)))))
        z = base_pos[r, 2] - base_pos[r, 0] * params[_P_SLOPE_TAN]  # above the slope plane
        fell = tilt > params[_P_MAX_TILT] or not params[_P_MIN_H] <= z <= params[_P_MAX_H] or on_floor
        terminated = error or fell
        outcome[r, _O_ERROR] = error
        outcome[r, _O_ON_FLOOR] = on_floor
        outcome[r, _O_FELL] = fell and not error
        outcome[r, _O_TERMINATED] = terminated
        outcome[r, _O_TRUNCATED] = not terminated and counters[r, _C_STEP] >= max_steps
        trotting = t >= stand
        for a in range(v_command.shape[1]):
            v_command[r, a] = commands[r, a] if trotting else 0.0


@njit(cache=True)
def observe_reset(
    qpos: np.ndarray,
    qvel: np.ndarray,
    time: np.ndarray,
    sensors: np.ndarray,
    index: np.ndarray,
    params: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    heading0: np.ndarray,
    commands: np.ndarray,
    counters: np.ndarray,
    imu_ring: np.ndarray,
    imu_bias: np.ndarray,
    imu_noise: np.ndarray,
    faults: bool,
    rows: np.ndarray,
    obs: np.ndarray,
    motion: np.ndarray,
    base_pos: np.ndarray,
    report_time: np.ndarray,
    contact: np.ndarray,
    force: np.ndarray,
    outcome: np.ndarray,
) -> None:
    """:func:`observe` at a reset, for each listed robot: the first IMU reading, the first
    observation (no last action), the base motion; no step counted and no outcome."""
    imu = np.empty(_IMU_SIZE)
    no_action = np.zeros(_N_ACTION)
    no_reading = np.zeros((1, _IMU_SIZE))  # no mid-step reading at a reset
    f, fv = index[_I_FREE_QPOS], index[_I_FREE_QVEL]
    for r in rows:
        _contacts(sensors[r], index, contact[r], force[r])
        t = time[r]
        heading = _heading_reference(heading0[r], t, commands[r, _CMD_YAW_RATE], params)
        _imu(r, sensors[r], index, no_reading, counters, imu_ring, imu_bias, imu_noise, params, faults, True, imu)
        _observation(
            imu, qpos[r], qvel[r], index, t, heading, contact[r], no_action, commands[r], params, low, high, obs[r]
        )
        _motion(qpos[r, f : f + 7], qvel[r, fv : fv + 6], heading, params[_P_HEIGHT], params[_P_SLOPE_TAN], motion[r])
        base_pos[r, 0], base_pos[r, 1], base_pos[r, 2] = qpos[r, f], qpos[r, f + 1], qpos[r, f + 2]
        report_time[r] = t
        for k in range(outcome.shape[1]):
            outcome[r, k] = 0


DEPENDS = (layout, observation, tables, rotations)
"""Modules whose constants or compiled functions the kernels here compile in (see :mod:`quadtrot_env.jit`)."""
_DEPENDENCY_KEY = jit.dependency_key(*DEPENDS)


@njit(cache=True)
def _compiled_dependency_key() -> int:
    return _DEPENDENCY_KEY


jit.guard(globals(), _compiled_dependency_key, _DEPENDENCY_KEY)
