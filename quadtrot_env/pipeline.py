"""One step pipeline for 1 or N robots: plan, IK, pushes, physics, observation, reward, termination.

:class:`StepPipeline` steps N robots of one config together: every stage is one call for the
whole batch (compiled kernels from :mod:`quadtrot_env.step_math`, :mod:`quadtrot_env.kinematics`
and :mod:`quadtrot_env.rewards`, the PI reference as one vectorised ``predict``), around one
physics call (:mod:`quadtrot_env.physics`). ``QuadTrot-v0`` (:class:`quadtrot_env.env.QuadTrotEnv`)
is the N = 1 case on its own ``MjData``; the native vector env
(:class:`quadtrot_env.vector.QuadTrotVectorEnv`) runs N robots on a ``mujoco.batch.Batch``.
Robot ``i`` of a batch reset with seed ``s + i`` walks the episode of a single env reset with
seed ``s + i`` (tested).

:class:`TrotSetup` is what a config fixes for every robot: model ids, kinematics, gait, the foot
plan (tabulated at every control step), observation bounds. The controller under a residual
action (``base_policy``) comes from :mod:`quadtrot_env.base_policy`'s registry, which the
controllers fill: the env core never imports them.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from quadtrot_env import constants as C
from quadtrot_env import rewards, step_math
from quadtrot_env.base_policy import make_base_policy
from quadtrot_env.config import QuadTrotConfig
from quadtrot_env.gait import FootPlanner, TrotGait, linear_stride, turn_directions, turning_stride
from quadtrot_env.kinematics import RobotKinematics, solve_rows
from quadtrot_env.observation import OBSERVATION, observation_layout
from quadtrot_env.odometry import MAX_DISTANCE_ERROR, Odometry, integrate_distance
from quadtrot_env.tables import COUNTERS, FOOT, IMU_READING, MODEL_INDEX, MOTION, OUTCOME, PARAMS, REWARD_TERMS
from quadtrot_env.world import World, imu_delay

MAX_ANGULAR_RATE = 100.0
"""Bound (rad/s) of the gyro and joint-velocity observations; larger readings are clipped."""
MAX_ESTIMATED_SPEED = 5.0
"""Bound (m/s) of the ``velocity_estimate`` observation (a fall's wild readings are clipped)."""
MAX_COMMAND = (1.0, 1.0, 2.0)
"""Bounds of the command observation: forward (m/s), lateral (m/s), yaw rate (rad/s)."""
MAX_PLAN_TABLE_STEPS = 60_000
"""Steps of foot plan computed at start-up (10 min at 100 Hz); longer episodes plan the rest per step."""
IMU_NOISE_CHUNK = 4096
"""IMU noise readings drawn ahead per robot (an episode's worth, up to this many)."""

_C_STEP, _C_DELAY, _C_SPLIT = COUNTERS.index("step"), COUNTERS.index("imu_delay"), COUNTERS.index("imu_split")
_C_READINGS, _C_NOISE_ROW = COUNTERS.index("imu_readings"), COUNTERS.index("noise_row")
_O = {name: OUTCOME.index(name) for name in OUTCOME}
_M_PLANAR = [MOTION.index("forward_velocity"), MOTION.index("lateral_velocity")]
_IMU_QUAT, _IMU_GYRO = IMU_READING["quat"], IMU_READING["gyro"]


class TrotSetup:
    """Everything a config fixes for its robots (see the module doc).

    Exposes what the PI reference reads from an env (``dt``, ``gait``, ``planner``, ``nominal_feet``,
    ``kinematics``, ``config``, ``model_path``, :meth:`nominal_model`, ``observation_space``), so the
    controller runs on either env or on the setup itself.
    """

    def __init__(self, config: QuadTrotConfig, model: mujoco.MjModel, model_path: Any) -> None:
        cfg = self.config = config
        self.model, self.model_path = model, model_path
        self._built = model.__copy__()  # the model before any episode writes into it (nominal_model)
        self.frame_skip = cfg.frame_skip
        self.dt = model.opt.timestep * cfg.frame_skip
        self.kinematics = kin = RobotKinematics.from_model(model)
        self.world = World(cfg, model, model_path, kin)
        self.gait = TrotGait(
            cfg.gait_period,
            cfg.step_height,
            cfg.step_length,
            handover=cfg.handover_fraction * cfg.gait_period,
            stance_depth=cfg.stance_depth,
        )
        self.nominal_feet = self._nominal_feet()
        self.home_feet = kin.foot_positions(np.zeros((C.N_LEGS, 3)))
        self.planner = FootPlanner(self.gait, self.nominal_feet, self.home_feet, cfg.stand_duration)
        self.turn_directions = turn_directions(self.nominal_feet)
        forward = self.gait.speed if cfg.forward_speed is None else cfg.forward_speed
        self.command = np.array([forward, cfg.lateral_speed, cfg.yaw_rate])  # COMMAND
        self.check_reachable(self.command[None])
        self.max_steps = max(1, math.ceil(cfg.episode_duration / self.dt - 1e-6))  # tolerates dt's rounding
        steps = min(self.max_steps, MAX_PLAN_TABLE_STEPS) + 2  # later steps are planned as they come
        t = np.arange(steps) * self.dt
        plan = self.planner.plan(t)
        self.plan_feet = np.ascontiguousarray(plan.position)  # (steps, 4, 3), the trot without a turn
        self.plan_swing = np.ascontiguousarray(plan.swing, dtype=bool)  # (steps, 4)
        sigma = self.gait.stride_fraction(np.maximum(t - cfg.stand_duration, 0.0))
        self.turn_sigma = np.ascontiguousarray(np.where((t >= cfg.stand_duration)[:, None], sigma, 0.0))  # (steps, 4)
        self.observation_layout = observation_layout(cfg.observe_odometry)
        self.observation_space = self._observation_space()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(C.N_JOINTS,), dtype=np.float32)
        self.params = self._params()
        self.reward_scales = rewards.scale_vector(cfg.reward_scales)

    @property
    def unwrapped(self) -> TrotSetup:
        return self

    def planned_feet(self, t: np.ndarray, command: Any = None) -> np.ndarray:
        """Planned feet ``(..., 4, 3)`` (m, base frame) at times ``t``: the trot plus the strides of
        ``command`` (:data:`~quadtrot_env.tables.COMMAND` ``(..., 3)``, broadcasting against ``t``;
        the config's by default) once trotting. The step reads the same from its tables
        (:func:`~quadtrot_env.step_math.foot_targets`)."""
        cfg, g = self.config, self.gait
        t = np.asarray(t, dtype=np.float64)
        command = np.broadcast_to(
            self.command if command is None else np.asarray(command, dtype=np.float64), (*t.shape, 3)
        )
        feet = self.planner.plan(t).position
        trotting = (t >= cfg.stand_duration)[..., None]
        sigma = np.where(trotting, g.stride_fraction(np.maximum(t - cfg.stand_duration, 0.0)), 0.0)
        velocity = command[..., :2] - np.array([g.speed, 0.0])
        feet = feet + linear_stride(sigma, velocity, g.stance_duration)
        return feet + turning_stride(sigma, command[..., 2], g.swing_duration, self.turn_directions)

    def planned_swing(self, steps: np.ndarray) -> np.ndarray:
        """Which feet the plan has in the air at control steps ``steps (n,)``, ``(n, 4)`` bool."""
        if (steps < len(self.plan_swing)).all():
            return self.plan_swing[steps]
        return self.planner.plan(steps * self.dt).swing

    def nominal_model(self) -> mujoco.MjModel:
        """A copy of the model as built, before any episode: the nominal trunk, friction and actuator
        gains (no payload, domain randomisation or scenario values) and the constants
        ``mj_setConst`` derives from them. The single env's ``model`` is the one its episodes write
        into (:meth:`quadtrot_env.world.World.apply`), so a copy of it would carry the last
        episode's values, and what a controller plans from it would depend on what ran before."""
        return self._built.__copy__()

    def _nominal_feet(self) -> np.ndarray:
        """Walking posture: feet under the HFE joints, at the zero-angle lateral offset, ``base_height``
        below the base origin (minus the foot radius)."""
        kin = self.kinematics
        feet = kin.hip_positions.copy()
        feet[:, 1] = kin.foot_positions(np.zeros((C.N_LEGS, 3)))[:, 1]
        feet[:, 2] = -(self.config.base_height - kin.foot_radius)
        return feet

    def check_reachable(self, commands: np.ndarray) -> None:
        """Raise a ValueError if the planned feet of any command ``(k, 3)`` (over the stand-up and
        one gait period) leave the leg's reach, naming the command and the reach."""
        t = np.linspace(0.0, self.config.stand_duration + self.gait.period, 401)
        for command in np.asarray(commands, dtype=np.float64).reshape(-1, 3):
            ik = self.kinematics.inverse(self.planned_feet(t, command))
            if not np.all(ik.success):
                cfg = self.config
                raise ValueError(
                    f"the planned foot path is out of the leg's reach (worst miss {float(ik.residual.max()) * 1000:.1f} "
                    f"mm) for command (vx, vy, wz) = {tuple(round(float(c), 4) for c in command)} at gait period "
                    f"{self.gait.period:g} s, base_height={cfg.base_height}, step_height={cfg.step_height}, "
                    f"step_length={cfg.step_length}; the foot can reach {self._reach_text()} below the hip"
                )

    def _reach_text(self) -> str:
        k = self.kinematics
        a = np.linalg.norm(k.kfe_offset[:, [0, 2]], axis=-1)
        b = np.linalg.norm(k.foot_offset[:, [0, 2]], axis=-1)
        return f"between {float(np.max(np.abs(a - b))):.3f} and {float(np.min(a + b)):.3f} m"

    def _observation_space(self) -> spaces.Box:
        """Finite bounds per field; observations are clipped to them (see the env docstring)."""
        joint_range = self.model.jnt_range[[self.model.joint(n).id for n in C.JOINT_NAMES]]
        bounds = {
            "gravity": ([-1.0] * 3, [1.0] * 3),
            "heading_error": ([-math.pi], [math.pi]),
            "gyro": ([-MAX_ANGULAR_RATE] * 3, [MAX_ANGULAR_RATE] * 3),
            "joint_pos": (joint_range[:, 0], joint_range[:, 1]),
            "joint_vel": ([-MAX_ANGULAR_RATE] * 12, [MAX_ANGULAR_RATE] * 12),
            "phase": ([-1.0] * 2, [1.0] * 2),
            "stand_progress": ([0.0], [1.0]),
            "foot_contact": ([0.0] * 4, [1.0] * 4),
            "last_action": ([-1.0] * 12, [1.0] * 12),
            "command": ([-c for c in MAX_COMMAND], list(MAX_COMMAND)),
            "velocity_estimate": ([-MAX_ESTIMATED_SPEED] * 2, [MAX_ESTIMATED_SPEED] * 2),
            "distance_error": ([-MAX_DISTANCE_ERROR] * 2, [MAX_DISTANCE_ERROR] * 2),
        }
        fields = self.observation_layout
        low = np.concatenate([np.asarray(bounds[k][0], dtype=np.float64) for k in fields])
        high = np.concatenate([np.asarray(bounds[k][1], dtype=np.float64) for k in fields])
        return spaces.Box(low, high, dtype=np.float64)

    def _params(self) -> np.ndarray:
        cfg = self.config
        values = {
            "stand_duration": cfg.stand_duration,
            "gait_period": self.gait.period,
            "swing_duration": self.gait.swing_duration,
            "stance_duration": self.gait.stance_duration,
            "plan_speed": self.gait.speed,
            "base_height": cfg.base_height,
            "slope_tan": math.tan(math.radians(cfg.slope_deg)),
            "max_foot_offset": cfg.max_foot_offset,
            "max_tilt": cfg.max_tilt,
            "min_height": cfg.min_height,
            "max_height": cfg.max_height,
            "max_steps": self.max_steps,
            "bias_step": cfg.imu_bias_drift * math.sqrt(self.dt) if cfg.imu_bias_drift > 0 else 0.0,
            "tilt_noise": cfg.imu_noise,
            "gyro_noise": cfg.gyro_noise,
            "control_dt": self.dt,
            "air_time_target": rewards.AIR_TIME_TARGET_FRACTION * self.gait.air_duration,
            "clearance_height": cfg.step_height,
        }
        params = np.zeros(PARAMS.size)
        for name, value in values.items():
            params[PARAMS[name]] = value
        return params


def _as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """A slice when ``ids`` are consecutive (a cheap view), else the index array itself."""
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids


class StepPipeline:
    """The step of ``physics.n`` robots of one :class:`TrotSetup` (see the module doc).

    State lives in ``(n, ...)`` arrays, read by the envs after each call: ``obs`` (the last
    observation; after a divergence the last finite one), ``motion`` (:data:`~quadtrot_env.tables.MOTION`),
    ``base_pos``, ``report_time``, ``contact``/``foot_force``, ``feet`` (:data:`~quadtrot_env.tables.FOOT`
    per foot, with ``air_time`` each foot's time aloft so far), ``terms``/``reward``, ``outcome``
    (:data:`~quadtrot_env.tables.OUTCOME` flags), ``counters`` (:data:`~quadtrot_env.tables.COUNTERS`).
    """

    def __init__(self, setup: TrotSetup, physics: Any) -> None:
        self.setup, self.physics = setup, physics
        cfg, world = setup.config, setup.world
        n = self.n = physics.n
        self.all_rows = np.arange(n, dtype=np.int64)
        self.index = world.ids.index
        self.actuators = world.ids.actuators
        self._act_sel = _as_slice(self.actuators)
        core = OBSERVATION.size  # what the step kernels write; observe_odometry appends to it
        self.low, self.high = setup.observation_space.low[:core], setup.observation_space.high[:core]
        self.obs = np.zeros((n, core))
        self.odometry = Odometry(setup.kinematics, n, setup.dt) if cfg.observe_odometry else None
        self.observation = self.obs if self.odometry is None else np.zeros((n, setup.observation_layout.size))
        """What the env returns: ``obs``, with the odometry after it under ``observe_odometry``."""
        self.action = np.zeros((n, C.N_JOINTS))  # this step's clipped residual action
        self.last_action = np.zeros((n, C.N_JOINTS))
        self.targets = np.zeros((n, C.N_LEGS, 3))
        self.q = np.zeros((n, C.N_LEGS, 3))
        self.motion = np.zeros((n, MOTION.size))
        self.base_pos = np.zeros((n, 3))
        self.report_time = np.zeros(n)
        self.contact = np.zeros((n, C.N_LEGS))
        self.foot_force = np.zeros((n, C.N_LEGS))
        self.swing = np.zeros((n, C.N_LEGS), dtype=bool)  # the plan has the foot in the air (this step)
        self.swing_f = np.zeros((n, C.N_LEGS))  # the same as 1.0/0.0, for the gait reward
        self.v_command = np.zeros((n, 3))  # the command being tracked (0 while standing)
        self.distance = np.zeros((n, 2))  # true ∫ (v - command) dt since the command changed (m)
        self.track_distance = cfg.reward_scales.distance_tracking != 0.0  # else it stays 0, unread
        self.distance_command = np.zeros((n, 2))  # the command that integral is against
        self.feet = np.zeros((n, C.N_LEGS, FOOT.size))
        self.air_time = np.zeros((n, C.N_LEGS))  # each foot's time aloft so far (s), 0 on the ground
        self.last_feet = np.zeros((n, C.N_LEGS, 3))  # foot-sphere centres a control step ago (m, world)
        self.foot_geoms = np.ascontiguousarray(world.ids.foot_geoms, dtype=np.int64)
        self.foot_radius = np.ascontiguousarray(setup.kinematics.foot_radius, dtype=np.float64)
        self.terms = np.zeros((n, REWARD_TERMS.size))
        self.reward = np.zeros(n)
        self.outcome = np.zeros((n, OUTCOME.size), dtype=np.uint8)
        self.counters = np.zeros((n, COUNTERS.size), dtype=np.int64)
        self.heading0 = np.zeros(n)
        self.commands = np.tile(setup.command, (n, 1))  # (n, 3) COMMAND of each robot's episode
        self.next_commands = self.commands.copy()  # taken up at each robot's next reset
        # Pushes: per robot, the episode's schedule.
        k = max(world.max_pushes, 1)
        self.has_pushes = world.max_pushes > 0
        self.push_starts, self.push_forces = np.zeros((n, k)), np.zeros((n, k, 3))
        self.push_counts = np.zeros(n, dtype=np.int64)
        # IMU: latency buffer, bias, and the noise draws of each robot's generator.
        _, hi = world.imu_latency_bounds()
        max_delay = imu_delay(hi, cfg.frame_skip)[0]
        self.imu_ring = np.zeros((n, max_delay + 1, IMU_READING.size))
        self.imu_bias = np.zeros((n, 3))
        self.imu_mid = np.zeros((n, IMU_READING.size))
        self._imu_adr = int(self.index[MODEL_INDEX.index("imu_quat")]), int(self.index[MODEL_INDEX.index("imu_gyro")])
        width = 3 * ((cfg.imu_bias_drift > 0) + (cfg.imu_noise > 0) + (cfg.gyro_noise > 0))
        self.imu_faults = width > 0
        self._noise_width = width
        self._noise_chunk = min(setup.max_steps + 1, IMU_NOISE_CHUNK) if width else 1
        self.imu_noise = np.zeros((n, self._noise_chunk, max(width, 1)))
        self._noise_rng: list[Any] = [None] * n
        self._noise_state: list[Any] = [None] * n
        self._split_groups: list[tuple[int, np.ndarray]] = []
        # The controller under the residual (base_policy; None for the plain trot).
        self.reference = make_base_policy(cfg.base_policy, setup)
        self._reference_state: np.ndarray | None = None
        self._reference_fresh = np.ones(n, dtype=bool)

    # --- reset --------------------------------------------------------------------------------

    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Start a new episode for robots ``ids`` (sorted), robot ``i`` drawing from ``rngs[i]``."""
        setup, world, ph = self.setup, self.setup.world, self.physics
        cfg = setup.config
        ids = np.asarray(ids, dtype=np.int64)
        batch_ids = None if len(ids) == self.n else ids.astype(np.int32)
        ph.reset(batch_ids)
        edited, starts = [], []
        for i in ids:
            rng = rngs[i]
            self._rewind_noise(i, rng)
            episode = world.new_episode(rng)
            fields = ph.fields_of(i)
            if world.apply(episode, fields):
                edited.append(int(i))
            qpos = world.start_qpos(episode, fields)
            starts.append(qpos)
            self.heading0[i] = world.start_heading(qpos)
            self.commands[i] = self.next_commands[i]
            latency = cfg.imu_latency if episode.imu_latency is None else episode.imu_latency
            self.counters[i] = 0
            self.counters[i, _C_DELAY], self.counters[i, _C_SPLIT] = imu_delay(latency, cfg.frame_skip)
            pushes = episode.pushes
            self.push_counts[i] = len(pushes.starts)
            self.push_starts[i, : len(pushes.starts)] = pushes.starts
            self.push_forces[i, : len(pushes.starts)] = pushes.forces
            self.imu_bias[i] = 0.0
            if self.imu_faults:
                self._draw_noise(i, rng)
        if edited:
            ph.set_const(edited)
        ph.qpos[ids] = np.array(starts)
        ph.forward(batch_ids)
        self.last_action[ids] = 0.0
        self.last_feet[ids] = ph.geom_xpos[ids[:, None], self.foot_geoms]
        self.air_time[ids] = 0.0
        self.feet[ids] = 0.0
        self.distance[ids] = self.distance_command[ids] = 0.0
        self._reference_fresh[ids] = True
        self._update_split_groups()
        step_math.observe_reset(
            ph.qpos,
            ph.qvel,
            ph.time,
            ph.sensordata,
            self.index,
            setup.params,
            self.low,
            self.high,
            self.heading0,
            self.commands,
            self.counters,
            self.imu_ring,
            self.imu_bias,
            self.imu_noise,
            self.imu_faults,
            ids,
            self.obs,
            self.motion,
            self.base_pos,
            self.report_time,
            self.contact,
            self.foot_force,
            self.outcome,
        )
        if self.odometry is not None:
            self.odometry.reset(ids)
            self._observe_odometry(ids)

    def _integrate_distance(self, rows: np.ndarray) -> None:
        """The true distance error of robots ``rows`` (the ``distance_tracking`` reward's): the
        integral of their velocity minus the command along the heading, from 0 when the command
        changes, clipped at ±MAX_DISTANCE_ERROR as the observed one is."""
        command, velocity = self.v_command[rows, :2], self.motion[rows][:, _M_PLANAR]
        self.distance[rows] = integrate_distance(
            self.distance[rows], self.distance_command[rows], velocity, command, self.setup.dt
        )
        self.distance_command[rows] = command

    def _observe_odometry(self, rows: np.ndarray) -> None:
        """``observation`` of robots ``rows``: ``obs``, then the updated odometry (its velocity clipped)."""
        odometry, core = self.odometry, self.obs.shape[1]
        odometry.update(self.obs, rows)
        self.observation[rows, :core] = self.obs[rows]
        self.observation[rows, core : core + 2] = np.clip(
            odometry.velocity[rows], -MAX_ESTIMATED_SPEED, MAX_ESTIMATED_SPEED
        )
        self.observation[rows, core + 2 :] = odometry.distance_error[rows]

    def _draw_noise(self, i: int, rng: np.random.Generator) -> None:
        """Draw robot ``i``'s next IMU noise readings (standard normals, one row per reading)."""
        self._noise_rng[i], self._noise_state[i] = rng, rng.bit_generator.state
        self.imu_noise[i] = rng.standard_normal((self._noise_chunk, self._noise_width))
        self.counters[i, _C_NOISE_ROW] = 0

    def _rewind_noise(self, i: int, rng: np.random.Generator) -> None:
        """Put ``rng`` back where the readings robot ``i`` used leave it (its draws ahead undone),
        so that its next episode is drawn from the same place as in a reading-by-reading model."""
        if self._noise_rng[i] is not rng:
            return  # a new generator (a reset with a seed): nothing drawn ahead from it
        rng.bit_generator.state = self._noise_state[i]
        used = int(self.counters[i, _C_NOISE_ROW])
        if used:
            rng.standard_normal((used, self._noise_width))
        self._noise_rng[i] = None

    def _update_split_groups(self) -> None:
        """Robots that read the IMU part-way through a step, grouped by the substep they read it at."""
        splits = self.counters[:, _C_SPLIT]
        self._split_groups = [(int(s), np.flatnonzero(splits == s)) for s in np.unique(splits) if s > 0]

    # --- step ---------------------------------------------------------------------------------

    def step(self, actions: np.ndarray, rows: np.ndarray | None = None) -> None:
        """One control step of robots ``rows`` (all when ``None``) with ``actions (n, 12)``."""
        setup, ph = self.setup, self.physics
        r = self.all_rows if rows is None else rows
        bad = step_math.clip_actions(actions, self.action, r)
        if bad >= 0:
            robot, i = divmod(bad, C.N_JOINTS)
            where = f"action[{i}]" if self.n == 1 else f"actions[{robot}, {i}]"
            raise ValueError(f"{where} = {actions[robot, i]} is not finite; actions must be finite, in [-1, 1]")
        applied = self.action
        if self.reference is not None:
            applied = np.clip(self._reference_actions() + self.action, -1.0, 1.0)
        if step_math.foot_targets(
            setup.plan_feet, setup.turn_sigma, setup.turn_directions, self.commands, self.counters, applied,
            setup.params, r, self.targets,
        ):  # fmt: skip
            self._plan_beyond_table(r, applied)
        kin = setup.kinematics
        if kin.ideal_axes:
            solve_rows(self.targets, kin._ik_table, r, self.q, self.outcome)
        else:
            result = kin.inverse(self.targets[r])
            self.q[r] = result.q
            self.outcome[r, _O["ik_clamped"]] = ~result.success.all(axis=-1)
        if self.has_pushes:
            body = setup.world.ids.base_body
            step_math.apply_pushes(
                ph.time, self.push_starts, self.push_forces, self.push_counts, setup.config.push_duration, body, r,
                ph.xfrc_applied,
            )  # fmt: skip
        ids = None if rows is None else rows.astype(np.int32)
        if rows is None:
            ph.ctrl[:, self._act_sel] = self.q.reshape(self.n, C.N_JOINTS)
        else:
            ph.ctrl[rows[:, None], self.actuators] = self.q.reshape(self.n, C.N_JOINTS)[rows]
        self._advance(rows, ids)
        if self.imu_faults and np.any(self.counters[r, _C_NOISE_ROW] >= self._noise_chunk):
            for i in r[self.counters[r, _C_NOISE_ROW] >= self._noise_chunk]:
                self._draw_noise(i, self._noise_rng[i])
        step_math.observe(
            ph.qpos,
            ph.qvel,
            ph.warnings,
            ph.time,
            ph.sensordata,
            self.imu_mid,
            self.index,
            setup.params,
            self.low,
            self.high,
            self.heading0,
            self.commands,
            self.action,
            self.counters,
            self.imu_ring,
            self.imu_bias,
            self.imu_noise,
            self.imu_faults,
            r,
            self.obs,
            self.motion,
            self.base_pos,
            self.report_time,
            self.contact,
            self.foot_force,
            self.v_command,
            self.outcome,
        )
        if self.odometry is not None:
            self._observe_odometry(r)
        if self.track_distance:
            self._integrate_distance(r)
        # once a step, every robot: the gait reward and info read it
        if not step_math.planned_swing(setup.plan_swing, self.counters, self.swing, self.swing_f):
            self.swing[:] = self.planned_swing()
            self.swing_f[:] = self.swing
        step_math.feet(
            ph.geom_xpos, self.foot_geoms, self.foot_radius, self.contact, setup.params, r, self.last_feet,
            self.air_time, self.feet,
        )  # fmt: skip
        rewards.reward_terms(
            self.motion,
            self.v_command,
            self.action,
            self.last_action,
            ph.actuator_force,
            self.actuators,
            self.contact,
            self.swing_f,
            self.feet,
            self.distance,
            setup.params,
            setup.reward_scales,
            self.outcome,
            r,
            self.terms,
            self.reward,
        )
        if rows is None:
            self.last_action[:] = self.action
        else:
            self.last_action[rows] = self.action[rows]

    def _advance(self, rows: np.ndarray | None, ids: np.ndarray | None) -> None:
        """``frame_skip`` physics steps; robots with an IMU latency that is not a whole number of
        control steps have their IMU read part-way through, into ``imu_mid``."""
        ph, n_frames, done = self.physics, self.setup.frame_skip, 0
        qa, ga = self._imu_adr
        for split, group in self._split_groups:
            members = group if rows is None else np.intersect1d(group, rows)
            if len(members) == 0:
                continue
            ph.step(split - done, ids)
            self.imu_mid[members, _IMU_QUAT] = ph.sensordata[members, qa : qa + 4]
            self.imu_mid[members, _IMU_GYRO] = ph.sensordata[members, ga : ga + 3]
            done = split
        ph.step(n_frames - done, ids)

    def _plan_beyond_table(self, rows: np.ndarray, applied: np.ndarray) -> None:
        """Foot targets of robots past the end of the plan table, planned now."""
        setup = self.setup
        k = self.counters[rows, _C_STEP] + 1
        late = rows[k >= len(setup.plan_feet)]
        t = (self.counters[late, _C_STEP] + 1) * setup.dt
        plan = setup.planned_feet(t, self.commands[late])
        offsets = applied[late].reshape(-1, C.N_LEGS, 3) * setup.config.max_foot_offset
        self.targets[late] = plan + offsets

    def _reference_actions(self) -> np.ndarray:
        """The reference controller's actions for the last observations, ``(n, 12)`` float64."""
        action, self._reference_state = self.reference.predict(
            self.observation, self._reference_state, self._reference_fresh
        )
        self._reference_fresh[:] = False
        return np.asarray(action, dtype=np.float64)

    # --- reading out --------------------------------------------------------------------------

    def flag(self, name: str) -> np.ndarray:
        """Outcome flag ``name`` of every robot, ``(n,)`` bool."""
        return self.outcome[:, _O[name]].astype(bool)

    def planned_swing(self) -> np.ndarray:
        return self.setup.planned_swing(self.counters[:, _C_STEP])

    def foot_pos(self) -> np.ndarray:
        """Foot-sphere centres ``(n, 4, 3)`` (m, world)."""
        return self.physics.geom_xpos[:, self.setup.world.ids.foot_geoms]

    def heading_axes(self, i: int) -> np.ndarray:
        """World xy → (forward, lateral) along robot ``i``'s reset heading, ``(2, 2)``."""
        c, s = math.cos(self.heading0[i]), math.sin(self.heading0[i])
        return np.array([[c, s], [-s, c]])
