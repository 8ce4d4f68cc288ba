"""``QuadTrot-v0``: ANYmal C trotting in MuJoCo, with a residual foot-position action."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import EzPickle

from quadtrot_env import constants as C
from quadtrot_env import rewards, step_math
from quadtrot_env.config import QuadTrotConfig
from quadtrot_env.display import has_display, require_display
from quadtrot_env.gait import FootPlanner, TrotGait
from quadtrot_env.kinematics import RobotKinematics
from quadtrot_env.model import default_scene_path, load_model
from quadtrot_env.observation import OBSERVATION_STRUCTURE
from quadtrot_env.rotations import quat_to_rpy
from quadtrot_env.scenarios import BodyInertia, ImuModel, PushSchedule, edit_ground, sample_terrain

_PHYSICS_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
)

DEFAULT_CAMERA_CONFIG = {
    "type": mujoco.mjtCamera.mjCAMERA_TRACKING,  # follows the base body (its id is set per model)
    "distance": 2.6,
    "elevation": -18.0,
    "azimuth": 135.0,
    "lookat": np.array([0.0, 0.0, 0.35]),
}


MAX_ANGULAR_RATE = 100.0
"""Bound (rad/s) of the gyro and joint-velocity observations; larger readings are clipped."""
MAX_COMMAND = (1.0, 1.0, 2.0)
"""Bounds of the command observation: forward (m/s), lateral (m/s), yaw rate (rad/s)."""


MAX_PLAN_TABLE_STEPS = 60_000
"""Steps of foot plan computed at start-up (10 min at 100 Hz); longer episodes plan the rest per step."""


def _draw(rng: np.random.Generator, bounds: tuple[float, float] | None, default: float) -> float:
    """A uniform draw in ``bounds``, or ``default`` for a knob that is not randomised."""
    return float(rng.uniform(*bounds)) if bounds is not None else default


def _given_path(kwargs: dict[str, Any], cfg: QuadTrotConfig) -> dict[str, Any]:
    """The config's absolute ``xml_file`` where the kwargs gave one (for the constructor record)."""
    return {"xml_file": cfg.xml_file} if kwargs.get("xml_file") is not None else {}


def _as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """A slice when ``ids`` are consecutive (a cheap view), else the index array itself."""
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids


class QuadTrotEnv(MujocoEnv, EzPickle):
    """ANYmal C trotting on the paper's quintic gait; the agent adds foot-position offsets.

    ## Description
    Reproduces Fang & Li (2023): 1 s stand-up from straight legs to the walking posture, then a
    trot (diagonal pairs LF+RH / RF+LH) with period T0 = 2 s, step height h = 40 mm and step
    length s = 100 mm, so the body should walk at v0 = 2s/T0 = 0.1 m/s; 9 s in all. At each switch
    of the pairs both stay on the ground for ``handover_fraction·T0`` (0.1 s) while the weight moves
    over, and stance feet are pressed ``stance_depth`` (22 mm) into the compliant rubber foot so that
    swing feet leave and meet the uncompressed ground on time (planned duty factor 0.55; see
    :class:`~quadtrot_env.gait.TrotGait`). Each step the planned foot positions (base frame) plus the
    action's offsets go through exact closed-form IK to joint targets for the position actuators.
    Zero action = the open-loop trot (which, left alone, tips about its support diagonals and
    drags its hind feet; the PI reference in :mod:`controllers` keeps it a trot).

    ## Action space
    ``Box(-1, 1, (12,), float32)``; values outside are clipped (documented, not an error).

    | index | meaning                                        | unit                    |
    |-------|------------------------------------------------|-------------------------|
    | 3i+0  | x offset of foot i (LF, RF, LH, RH) in {B}     | ``max_foot_offset`` m   |
    | 3i+1  | y offset of foot i                             | ``max_foot_offset`` m   |
    | 3i+2  | z offset of foot i                             | ``max_foot_offset`` m   |

    ## Observation space
    ``Box(low, high, (53,), float64)`` with finite bounds per slice (rates at ±100 rad/s, joint
    angles at the model's limits); readings are clipped to them. Slices in
    :data:`~quadtrot_env.observation.OBSERVATION_STRUCTURE` (by name: ``OBS_SLICES``). IMU values are the model's ``imu_quat``/``imu_gyro`` sensors as
    computed at the last physics substep, after the scenario's IMU faults (noise, bias, latency).

    | slice  | name          | meaning                                                  | unit  |
    |--------|---------------|----------------------------------------------------------|-------|
    | 0:3    | gravity       | unit gravity direction in {B} (from ``imu_quat``)        | -     |
    | 3      | heading_error | yaw minus the commanded heading, wrapped to [-π, π)      | rad   |
    | 4:7    | gyro          | base angular velocity in {B} (``imu_gyro``)              | rad/s |
    | 7:19   | joint_pos     | joint angles, LF..RH × (HAA, HFE, KFE)                   | rad   |
    | 19:31  | joint_vel     | joint velocities, same order                             | rad/s |
    | 31:33  | phase         | sin, cos of 2π·(gait phase); phase 0 during stand-up     | -     |
    | 33     | stand_progress| time / stand_duration, capped at 1 (0 only at reset)     | -     |
    | 34:38  | foot_contact  | 1 if the foot touches the floor, LF..RH                  | -     |
    | 38:50  | last_action   | the previous (clipped) action, the agent's own           | -     |
    | 50:53  | command       | commanded (forward, lateral, yaw rate); 0 while standing | m/s, rad/s |

    ## Rewards
    ``reward = Σ_k scale_k · term_k`` with :class:`~quadtrot_env.config.RewardScales` and

    * alive: ``1``
    * attitude: ``-(roll² + pitch²)`` (rad²)
    * forward_velocity: ``exp(-(v_fwd - v_cmd)² / 0.1²)`` (v along the commanded heading, m/s)
    * lateral_drift: ``-v_lat²``
    * heading: ``-heading_error²``
    * height: ``-(z - base_height)²``
    * action: ``-|a|²``; action_rate: ``-|a - a_prev|²``
    * torque: ``-Σ τ²`` (actuator forces, N·m)

    Each scaled term is in ``info["reward_<name>"]``.

    ## Episode end
    Terminated when the base tilts more than ``max_tilt`` from vertical, its height leaves
    ``[min_height, max_height]``, the trunk or a thigh touches the floor, or the physics diverges
    (MuJoCo warning or non-finite state; then ``info["physics_error"] = True`` and the last finite
    observation is returned). Truncated by the env itself after ``episode_duration`` s, i.e.
    :attr:`max_episode_steps` ``= ceil(episode_duration / dt)`` steps (900 by default), whatever
    ``frame_skip`` is. The registered id has no ``TimeLimit``; ``env.spec.max_episode_steps`` reports
    that same count (a ``max_episode_steps`` given to ``gymnasium.make`` adds a ``TimeLimit`` as usual).

    ## Info
    ``roll_deg``, ``pitch_deg``, ``yaw_deg`` (heading error to the commanded heading), ``base_pos`` (m, world),
    ``forward_velocity``, ``lateral_velocity`` (m/s), ``time`` (s), ``ik_clamped`` (a foot target
    was out of reach and was clamped), ``physics_error``, ``fell``, the reward terms, and per foot
    (LF..RH, ``(4,)``): ``foot_contact`` (bool, from MuJoCo's contact list), ``foot_force`` (normal
    contact force, N), ``foot_pos`` (``(4, 3)`` foot-sphere centres, m, world) and
    ``planned_swing`` (the plan has the foot in the air). After a
    physics divergence these report the last finite state (its time, base pose, attitude and
    velocities), not the state MuJoCo resets the simulation to; the reward terms are 0.

    ## Arguments
    Every field of :class:`~quadtrot_env.config.QuadTrotConfig`, plus ``render_mode``
    (``"human"``, ``"rgb_array"``, ``"depth_array"``), ``width``, ``height``, ``camera_name``.
    ``xml_file`` takes any MJCF with quadtrot's joint, foot, base and imu names and a ground geom.
    Without ``camera_name`` the camera tracks the base body. ``render_mode="human"`` needs a display
    (a RuntimeError says so where there is none, and ``metadata["render_modes"]`` then omits it).

    ## Copies
    ``copy.deepcopy`` and pickling rebuild the env from its constructor arguments (Gymnasium's
    ``EzPickle``): the copy is a new, independent env, to be reset before use.

    ## Scenarios and commands
    ``scenario=`` picks a preset of :data:`~quadtrot_env.config.SCENARIOS` (every knob is also its
    own kwarg, and explicit kwargs win). All randomness is drawn from the reset seed.

    | scenario   | knobs (preset values)                                                          |
    |------------|--------------------------------------------------------------------------------|
    | flat       | the paper's experiment (default)                                               |
    | push       | ``push_force`` 200 N for ``push_duration`` 0.1 s, once per ``push_interval`` 2 s of trot, random time and horizontal direction |
    | payload    | ``payload_mass`` 10 kg point mass, CoM offset uniform in ±``payload_offset`` 0.1 m (x, y) |
    | slope      | ``slope_deg`` 5°, uphill along +x                                              |
    | rough      | ``terrain_amplitude`` 0.03 m peak-to-peak seeded smooth heightfield            |
    | friction   | ``friction`` (0.25, 0.5): foot-ground friction drawn per episode               |
    | noisy_imu  | ``imu_noise`` 0.002 rad, ``gyro_noise`` 0.02 rad/s, ``imu_bias_drift`` 0.001 rad/√s, ``imu_latency`` 4 ms |

    ``domain_randomization=True`` samples trunk mass, friction, actuator stiffness and IMU latency
    from :class:`~quadtrot_env.config.DomainRandomization` at every reset, except the knobs given
    explicitly (``friction``, ``imu_latency``, ``actuator_kp``, as kwargs or by the preset), which
    stay as given. ``forward_speed`` (0 to
    0.5 m/s) sets the period and step length (:func:`~quadtrot_env.gait.gait_for_speed`);
    ``yaw_rate`` (±0.5 rad/s) adds a turning stride and turns the heading reference.
    ``base_policy="pi"`` adds the action to the PI reference controller's (run inside the env),
    so an agent learns a residual on the classical loop; the default ``"trot"`` adds it to the
    open-loop trot.

    ## Version history
    * v0: initial release; the trot gained its load-transfer window and stance depth, the model
      Menagerie's rolling-friction feet, the observation ``stand_progress``, the info the per-foot
      readings, and ``max_foot_offset`` went from 0.05 to 0.08 m (the PI reference's sway and
      compensation need it).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 100}

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.config = QuadTrotConfig.from_kwargs(**kwargs)
        cfg = self.config
        if render_mode == "human":
            require_display()  # before MujocoEnv: GLFW without a display aborts the process
        # Copies rebuild from these arguments (the xml_file made absolute, so any cwd works).
        EzPickle.__init__(self, render_mode, width, height, camera_name, **{**kwargs, **_given_path(kwargs, cfg)})
        path = default_scene_path() if cfg.xml_file is None else cfg.xml_file
        self._model_path = path
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / (0.002 * cfg.frame_skip))}
        if not has_display():
            self.metadata["render_modes"] = [m for m in self.metadata["render_modes"] if m != "human"]
        if not Path(path).expanduser().is_file():  # before MujocoEnv, which raises a bare OSError
            raise FileNotFoundError(f"MJCF model file not found: {path}")
        super().__init__(
            str(path),
            cfg.frame_skip,
            observation_space=None,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
            default_camera_config=None if camera_name else DEFAULT_CAMERA_CONFIG,
        )
        self.metadata["render_fps"] = round(1.0 / self.dt)
        if camera_name is None:  # track the base; camera id None keeps gymnasium from resetting it to free
            base_id = self.model.body(C.BASE_BODY_NAME).id
            self.mujoco_renderer.default_cam_config = {**DEFAULT_CAMERA_CONFIG, "trackbodyid": base_id}
            self.mujoco_renderer.camera_id = None
        self.action_space = spaces.Box(-1.0, 1.0, shape=(C.N_JOINTS,), dtype=np.float32)
        self._lookup_ids()
        self.observation_space = self._observation_space()
        self.observation_structure = dict(OBSERVATION_STRUCTURE)
        self.kinematics = RobotKinematics.from_model(self.model)
        self.gait = TrotGait(
            cfg.gait_period,
            cfg.step_height,
            cfg.step_length,
            handover=cfg.handover_fraction * cfg.gait_period,
            stance_depth=cfg.stance_depth,
        )
        self.nominal_feet = self._nominal_feet()
        self.home_feet = self.kinematics.foot_positions(np.zeros((C.N_LEGS, 3)))
        self.planner = FootPlanner(self.gait, self.nominal_feet, self.home_feet, cfg.stand_duration)
        self._check_plan_reachable()
        self._turn_dir = np.cross([0.0, 0.0, 1.0], self.nominal_feet)  # ẑ × p_nominal, (4, 3)
        self._command = np.array([self.gait.speed, 0.0, cfg.yaw_rate])
        self._init_scenario()
        self._max_steps = max(1, math.ceil(cfg.episode_duration / self.dt - 1e-6))  # tolerates dt's rounding
        steps = min(self._max_steps, MAX_PLAN_TABLE_STEPS) + 2  # later steps are planned as they come
        self._plan_table = self._planned_feet(np.arange(steps) * self.dt)  # (steps, 4, 3)
        self._swing_table = self.planner.plan(np.arange(steps) * self.dt).swing  # (steps, 4)
        self._step_index = 0
        self._obs_size = self.observation_space.shape[0]
        self._obs_low, self._obs_high = self.observation_space.low, self.observation_space.high
        self._last_action = np.zeros(C.N_JOINTS)
        self._last_obs = np.zeros(self.observation_space.shape)
        self._yaw0 = 0.0
        # Buffers the compiled step math writes into (see quadtrot_env.step_math).
        self._q = np.zeros((C.N_LEGS, 3))
        self._feet = np.zeros(C.N_LEGS)
        self._foot_force = np.zeros(C.N_LEGS)
        self._base = np.zeros(step_math.BASE_STATE_SIZE)
        self._finite_base = np.zeros(step_math.BASE_STATE_SIZE)  # the last finite state, for info after a divergence
        self._finite_pos = np.zeros(3)
        self._finite_time = 0.0
        self._reward_terms = np.zeros(len(rewards.TERM_NAMES))
        self._reward_scales = rewards.scale_vector(cfg.reward_scales)
        self._no_command = np.zeros(3)
        self._heading_axes = np.eye(2)

    # --- set-up ------------------------------------------------------------------------------

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        cfg = self.config
        model = load_model(self._model_path, edit=lambda spec: edit_ground(spec, cfg.slope_deg, cfg.terrain_amplitude))
        model.opt.timestep = 0.002
        model.actuator_gainprm[:, 0] = cfg.actuator_kp
        model.actuator_biasprm[:, :3] = (0.0, -cfg.actuator_kp, -cfg.actuator_kv)
        model.actuator_forcerange[:] = (-cfg.torque_limit, cfg.torque_limit)
        model.actuator_forcelimited[:] = 1
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _lookup_ids(self) -> None:
        m = self.model
        self._act_ids = np.array([m.actuator(n).id for n in C.ACTUATOR_NAMES])
        if not np.all(m.actuator_biastype[self._act_ids] == mujoco.mjtBias.mjBIAS_AFFINE):
            raise ValueError("every actuator must be a position actuator (affine bias)")
        joints = [m.joint(n) for n in C.JOINT_NAMES]
        self._qpos_ids = np.array([m.jnt_qposadr[j.id] for j in joints])
        self._qvel_ids = np.array([m.jnt_dofadr[j.id] for j in joints])
        base = m.body(C.BASE_BODY_NAME)
        if base.jntnum[0] < 1 or m.jnt_type[base.jntadr[0]] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"body {C.BASE_BODY_NAME!r} needs a free joint")
        self._qpos_sel, self._qvel_sel = _as_slice(self._qpos_ids), _as_slice(self._qvel_ids)
        self._act_sel = _as_slice(self._act_ids)
        self._free_qpos = int(m.jnt_qposadr[base.jntadr[0]])
        self._free_qvel = int(m.jnt_dofadr[base.jntadr[0]])
        self._base_id = base.id
        self._foot_geoms = np.array([m.geom(n).id for n in C.FOOT_GEOM_NAMES])
        # Per-geom tables for the contact scan (quadtrot_env.step_math.floor_contacts).
        self._is_floor = m.geom_bodyid == 0  # ground = any geom on the world body
        self._floor_geoms = np.flatnonzero(self._is_floor)
        ends_episode = {base.id, *(m.body(n).id for n in C.THIGH_BODY_NAMES)}
        self._ends_episode = np.isin(m.geom_bodyid, list(ends_episode))
        self._leg_of_geom = np.full(m.ngeom, -1, dtype=np.int64)
        self._leg_of_geom[self._foot_geoms] = np.arange(C.N_LEGS)
        if len(self._floor_geoms) == 0:
            raise ValueError(
                f"model {self._model_path} has no ground: add a geom (e.g. {C.FLOOR_GEOM_NAME!r}) to worldbody"
            )
        quat_adr = int(m.sensor_adr[m.sensor(C.IMU_QUAT_SENSOR).id])
        gyro_adr = int(m.sensor_adr[m.sensor(C.IMU_GYRO_SENSOR).id])
        # Live views into MjData (its buffers never move), made once: each binding access costs.
        d = self.data
        self._quat_view, self._gyro_view = d.sensordata[quat_adr : quat_adr + 4], d.sensordata[gyro_adr : gyro_adr + 3]
        self._qpos_view, self._qvel_view = d.qpos, d.qvel
        self._free_qpos_view = d.qpos[self._free_qpos : self._free_qpos + 7]
        self._free_qvel_view = d.qvel[self._free_qvel : self._free_qvel + 6]
        self._warning_counts = d.warning.number

    def _init_scenario(self) -> None:
        """Fixed scenario set-up (slope, terrain ids, IMU model, base policy) and nominal physics
        values that the per-episode randomisation starts from."""
        cfg, m = self.config, self.model
        self._slope = math.radians(cfg.slope_deg)
        self._terrain = m.hfield("terrain").id if cfg.terrain_amplitude > 0 else None
        self._nominal_base = BodyInertia.of(m, self._base_id)
        self._nominal_friction = m.geom_friction[:, 0].copy()
        self._contact_geoms = np.concatenate([self._foot_geoms, self._floor_geoms])
        self._randomize = (
            cfg.domain_randomization or cfg.payload_mass > 0 or cfg.friction is not None or self._terrain is not None
        )
        self._imu_split = 0
        self._imu_reading = None
        self._imu = ImuModel(cfg.imu_noise, cfg.gyro_noise, cfg.imu_bias_drift, 0, self.dt)
        self._set_imu_latency(cfg.imu_latency)
        self._pushes = PushSchedule.empty()
        self.base_policy = None
        if cfg.base_policy == "pi":
            from controllers.pi_attitude import PIAttitudeController  # lazy: controllers import this module

            self.base_policy = PIAttitudeController(self)
        self._base_state: np.ndarray | None = None

    def _sample_episode_physics(self) -> None:
        """Draw this episode's trunk mass, payload, friction, actuator gain, IMU latency and terrain."""
        cfg, m, rng = self.config, self.model, self.np_random
        dr = cfg.randomization if cfg.domain_randomization else None
        body = self._nominal_base.scaled(_draw(rng, dr and dr.trunk_mass_scale, 1.0))
        if cfg.payload_mass > 0:
            offset = rng.uniform(-cfg.payload_offset, cfg.payload_offset, size=2)
            body = body.with_point_mass(cfg.payload_mass, self._nominal_base.ipos + np.array([*offset, 0.0]))
        body.write(m, self._base_id)
        m.geom_friction[:, 0] = self._nominal_friction
        friction_range = cfg.friction or (dr.friction if dr else None)
        if friction_range is not None:
            m.geom_friction[self._contact_geoms, 0] = rng.uniform(*friction_range)
        kp = cfg.actuator_kp * _draw(rng, dr and dr.actuator_gain_scale, 1.0)
        m.actuator_gainprm[self._act_ids, 0] = kp
        m.actuator_biasprm[self._act_ids, 1] = -kp
        if dr and dr.imu_latency is not None:
            self._set_imu_latency(rng.uniform(*dr.imu_latency))
        if self._terrain is not None:
            n, k = int(m.hfield_nrow[self._terrain]), int(m.hfield_ncol[self._terrain])
            adr = int(m.hfield_adr[self._terrain])
            m.hfield_data[adr : adr + n * k] = sample_terrain(rng, n, k).reshape(-1)
            self._upload_terrain()
        mujoco.mj_setConst(m, self.data)

    def _set_imu_latency(self, latency: float) -> None:
        """IMU delay (s), rounded to physics steps: whole control steps of delay in the IMU model's
        buffer, plus the reading taken ``_imu_split`` substeps into the step (0 = at its end)."""
        substeps = round(latency / self.model.opt.timestep)
        steps, rest = divmod(substeps, self.frame_skip)
        self._imu.set_latency_steps(steps)
        self._imu_split = self.frame_skip - rest if rest else 0

    def _upload_terrain(self) -> None:
        """Send the new heightfield to any live renderer (its GPU copy is made once)."""
        for viewer in getattr(self.mujoco_renderer, "_viewers", {}).values():
            if hasattr(viewer, "make_context_current"):
                viewer.make_context_current()
            mujoco.mjr_uploadHField(self.model, viewer.con, self._terrain)

    def _ground_height(self, xy: np.ndarray) -> np.ndarray:
        """Ground height (m) under world points ``(k, 2)``: slope plane plus terrain."""
        z = xy[:, 0] * math.tan(self._slope)
        if self._terrain is not None:
            m, t = self.model, self._terrain
            n, k = int(m.hfield_nrow[t]), int(m.hfield_ncol[t])
            rx, ry, top, _ = m.hfield_size[t]
            grid = m.hfield_data[m.hfield_adr[t] : m.hfield_adr[t] + n * k].reshape(n, k)
            col = np.clip(np.round((xy[:, 0] + rx) / (2 * rx) * (k - 1)).astype(int), 0, k - 1)
            row = np.clip(np.round((xy[:, 1] + ry) / (2 * ry) * (n - 1)).astype(int), 0, n - 1)
            z = z + grid[row, col] * top - top / 2
        return z

    def _observation_space(self) -> spaces.Box:
        """Finite bounds per slice; observations are clipped to them (see the class docstring)."""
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
        }
        low = np.concatenate([np.asarray(bounds[k][0], dtype=np.float64) for k in OBSERVATION_STRUCTURE])
        high = np.concatenate([np.asarray(bounds[k][1], dtype=np.float64) for k in OBSERVATION_STRUCTURE])
        return spaces.Box(low, high, dtype=np.float64)

    def _nominal_feet(self) -> np.ndarray:
        """Walking posture: feet under the HFE joints, at the zero-angle lateral offset, ``base_height``
        below the base origin (minus the foot radius)."""
        feet = self.kinematics.hip_positions.copy()
        feet[:, 1] = self.kinematics.foot_positions(np.zeros((C.N_LEGS, 3)))[:, 1]
        feet[:, 2] = -(self.config.base_height - self.kinematics.foot_radius)
        return feet

    def _check_plan_reachable(self) -> None:
        t = np.linspace(0.0, self.config.stand_duration + self.gait.period, 401)
        ik = self.kinematics.inverse(self.planner.plan(t).position)
        if not np.all(ik.success):
            worst = float(ik.residual.max())
            raise ValueError(
                "the planned foot path is out of the leg's reach (worst miss "
                f"{worst * 1000:.1f} mm) for base_height={self.config.base_height}, "
                f"step_height={self.config.step_height}, step_length={self.config.step_length}; "
                f"the foot can reach {self._reach_text()} below the hip"
            )

    def _reach_text(self) -> str:
        k = self.kinematics
        a = np.linalg.norm(k.kfe_offset[:, [0, 2]], axis=-1)
        b = np.linalg.norm(k.foot_offset[:, [0, 2]], axis=-1)
        return f"between {float(np.max(np.abs(a - b))):.3f} and {float(np.min(a + b)):.3f} m"

    # --- Gymnasium API -----------------------------------------------------------------------

    @property
    def max_episode_steps(self) -> int:
        """Steps in a full episode: ``episode_duration / dt``, rounded up."""
        return self._max_steps

    _spec: EnvSpec | None = None

    @property
    def spec(self) -> EnvSpec | None:
        """Gymnasium's spec, with ``max_episode_steps`` filled in where no ``TimeLimit`` set it."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        if value is not None and value.max_episode_steps is None:
            value = dataclasses.replace(value, max_episode_steps=self._max_steps)
        self._spec = value

    def __getstate__(self) -> dict[str, Any]:
        return {**EzPickle.__getstate__(self), "spec": self._spec}

    def __setstate__(self, state: dict[str, Any]) -> None:
        EzPickle.__setstate__(self, state)  # a new env from the constructor arguments
        self._spec = state.get("spec")

    @property
    def time(self) -> float:
        """Simulated time since reset (s)."""
        return float(self.data.time)

    @property
    def command(self) -> np.ndarray:
        """Commanded (forward m/s, lateral m/s, yaw rate rad/s) at the current time."""
        trotting = self.data.time >= self.config.stand_duration
        return self._command if trotting else self._no_command

    def _heading_reference(self) -> float:
        """Commanded heading (rad): the reset yaw, turned at ``yaw_rate`` once trotting."""
        return self._yaw0 + self.config.yaw_rate * max(self.data.time - self.config.stand_duration, 0.0)

    def reset_model(self) -> np.ndarray:
        cfg = self.config
        if self._randomize:
            self._sample_episode_physics()
        qpos = self.model.qpos0.copy()
        ground = self._ground_height(self.home_feet[:, :2] + qpos[self._free_qpos : self._free_qpos + 2])
        clearance = -self.home_feet[:, 2] + self.kinematics.foot_radius + ground
        qpos[self._free_qpos + 2] = float(np.max(clearance)) + 1e-3
        noise = self.np_random.uniform(-cfg.reset_noise_scale, cfg.reset_noise_scale, size=C.N_JOINTS)
        qpos[self._qpos_ids] = noise
        qvel = np.zeros(self.model.nv)
        self.set_state(qpos, qvel)
        self.data.ctrl[self._act_ids] = 0.0
        self._yaw0 = float(quat_to_rpy(qpos[self._free_qpos + 3 : self._free_qpos + 7])[2])
        c, s = math.cos(self._yaw0), math.sin(self._yaw0)
        self._heading_axes = np.array([[c, s], [-s, c]])  # world xy -> (forward, lateral)
        self._last_action = np.zeros(C.N_JOINTS)
        self._pushes = PushSchedule.sample(
            self.np_random,
            cfg.push_force,
            cfg.push_duration,
            cfg.push_interval,
            cfg.stand_duration,
            cfg.episode_duration,
        )
        self.data.xfrc_applied[self._base_id] = 0.0
        self._imu.reset(self.np_random)
        self._base_state = None
        self._imu_reading = None
        self._step_index = 0
        mujoco.mj_forward(self.model, self.data)
        step_math.base_state(
            self._free_qpos_view, self._free_qvel_view, self._heading_reference(), cfg.base_height, self._finite_base
        )
        self._finite_pos[:], self._finite_time = self._free_qpos_view[:3], 0.0
        self._last_obs = self._get_obs()
        return self._last_obs

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = self._validate_action(action)
        applied = a if self.base_policy is None else np.clip(self._base_action() + a, -1.0, 1.0)
        _, ik_clamped = self.kinematics.solve(self._foot_targets(applied), out=self._q)
        self._apply_push()
        self.do_simulation(self._q.reshape(-1), self.frame_skip)
        self._step_index += 1
        physics_error = self._physics_diverged()
        body_on_floor = self._floor_contacts(self._feet)
        if physics_error:
            obs = self._last_obs.copy()
        else:
            obs = self._get_obs(last_action=a, feet=self._feet)
            self._last_obs = obs
        reward, info = self._reward_and_info(a, ik_clamped, physics_error, body_on_floor)
        self._last_action = a
        terminated = physics_error or info["fell"]
        truncated = not terminated and self._step_index >= self._max_steps
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def do_simulation(self, ctrl: np.ndarray, n_frames: int) -> None:
        """Set the joint targets (actuator order) and step the physics ``n_frames`` times; with an
        IMU latency that is not a whole control step, the IMU is read part-way through."""
        self.data.ctrl[self._act_sel] = ctrl
        split = self._imu_split if n_frames == self.frame_skip else 0
        if split:
            mujoco.mj_step(self.model, self.data, nstep=split)
            self._imu_reading = self._read_imu()
            mujoco.mj_step(self.model, self.data, nstep=n_frames - split)
        else:
            mujoco.mj_step(self.model, self.data, nstep=n_frames)
            self._imu_reading = None

    def _read_imu(self) -> tuple[np.ndarray, np.ndarray]:
        """Orientation quaternion and gyro from the model's IMU sensors, as copies."""
        return self._quat_view.copy(), self._gyro_view.copy()

    def close(self) -> None:
        """Close and drop every renderer (and its GL context), so nothing outlives the env."""
        super().close()
        renderer = getattr(self, "mujoco_renderer", None)
        if renderer is not None:
            renderer._viewers.clear()
            renderer.viewer = None

    # --- pieces ------------------------------------------------------------------------------

    def _planned_feet(self, t: np.ndarray) -> np.ndarray:
        """Planned feet ``(..., 4, 3)`` (m, base frame) at times ``t``: the trot plus the turning stride."""
        cfg = self.config
        feet = self.planner.plan(t).position
        if cfg.yaw_rate:
            sigma = self.gait.stride_fraction(np.maximum(t - cfg.stand_duration, 0.0))
            turn = np.where(t >= cfg.stand_duration, cfg.yaw_rate * self.gait.swing_duration, 0.0)
            feet = feet + (sigma * turn[..., None])[..., None] * self._turn_dir
        return feet

    def _foot_targets(self, action: np.ndarray) -> np.ndarray:
        """Planned feet at the end of this step (from the table made at start-up) plus the offsets."""
        k = self._step_index + 1
        plan = self._plan_table[k] if k < len(self._plan_table) else self._planned_feet(np.array(k * self.dt))
        return plan + action.reshape(C.N_LEGS, 3) * self.config.max_foot_offset

    def _planned_swing(self) -> np.ndarray:
        """Which feet the plan has in the air at this step, ``(4,)`` bool."""
        k = self._step_index
        return self._swing_table[k].copy() if k < len(self._swing_table) else self.planner.plan(k * self.dt).swing

    def _base_action(self) -> np.ndarray:
        """The PI reference's action for the last observation (``base_policy="pi"``)."""
        start = np.array([self._base_state is None])
        act, self._base_state = self.base_policy.predict(self._last_obs, self._base_state, start)
        return np.asarray(act, dtype=np.float64)

    def _apply_push(self) -> None:
        if len(self._pushes.starts):
            force = self._pushes.force_at(self.data.time)
            self.data.xfrc_applied[self._base_id, :3] = 0.0 if force is None else force

    def _validate_action(self, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (C.N_JOINTS,):
            raise ValueError(f"action must have shape ({C.N_JOINTS},); got {a.shape}")
        clipped = np.empty(C.N_JOINTS)
        i = step_math.clip_action(a, clipped)
        if i >= 0:
            raise ValueError(f"action[{i}] = {a[i]} is not finite; actions must be finite, in [-1, 1]")
        return clipped

    def _physics_diverged(self) -> bool:
        counts = self._warning_counts
        warned = counts[_PHYSICS_WARNINGS[0]] or counts[_PHYSICS_WARNINGS[1]] or counts[_PHYSICS_WARNINGS[2]]
        return bool(warned) or not step_math.all_finite(self._qpos_view, self._qvel_view)

    def _floor_contacts(self, feet: np.ndarray) -> bool:
        """Foot contacts with the ground into ``feet (4,)`` (1.0/0.0) and their normal forces into
        ``self._foot_force``; whether the trunk or a thigh touches the ground. A scan of MuJoCo's
        contact list (contact sensors would cost more physics time)."""
        d = self.data
        n = d.ncon
        return bool(
            step_math.floor_contacts(
                d.contact.geom[:n],
                d.contact.efc_address[:n],
                d.efc_force,
                self._leg_of_geom,
                self._is_floor,
                self._ends_episode,
                feet,
                self._foot_force,
            )
        )

    def _phase(self) -> float:
        """Gait phase in ``[0, 1)``; 0 during the stand-up (plain floats: this runs every step)."""
        return (max(self.data.time - self.config.stand_duration, 0.0) / self.gait.period) % 1.0

    def _get_obs(self, last_action: np.ndarray | None = None, feet: np.ndarray | None = None) -> np.ndarray:
        d = self.data
        if self._imu.idle and self._imu_reading is None:  # plain sensors: no copies needed
            quat, gyro = self._quat_view, self._gyro_view
        else:
            reading = self._imu_reading if self._imu_reading is not None else self._read_imu()
            quat, gyro = self._imu.read(*reading)
        if feet is None:
            feet = np.zeros(C.N_LEGS)
            self._floor_contacts(feet)
        obs = np.empty(self._obs_size)
        step_math.observation(
            quat,
            gyro,
            d.qpos[self._qpos_sel],
            d.qvel[self._qvel_sel],
            self._phase(),
            min(d.time / self.config.stand_duration, 1.0),
            feet,
            self._last_action if last_action is None else last_action,
            self.command,
            self._heading_reference(),
            self._obs_low,
            self._obs_high,
            obs,
        )
        return obs

    def _reward_and_info(
        self, action: np.ndarray, ik_clamped: bool, physics_error: bool, body_on_floor: bool
    ) -> tuple[float, dict[str, Any]]:
        """The reward and the step's ``info`` (the true base state, not the IMU's). After a physics
        error the state is the last finite one (MuJoCo may have reset the data) and every reward term is 0."""
        d, cfg = self.data, self.config
        state, terms = self._base, self._reward_terms
        if physics_error:
            state[:], base_pos, time = self._finite_base, self._finite_pos.copy(), self._finite_time
        else:
            step_math.base_state(
                self._free_qpos_view, self._free_qvel_view, self._heading_reference(), cfg.base_height, state
            )
            base_pos, time = self._free_qpos_view[:3].copy(), float(d.time)
            self._finite_base[:], self._finite_pos[:], self._finite_time = state, base_pos, time
        reward = rewards.scaled_terms(
            state,
            float(self.command[0]),
            action,
            self._last_action,
            d.actuator_force[self._act_sel],
            self._reward_scales,
            terms,
        )
        if physics_error:
            reward, terms[:] = 0.0, 0.0
        roll, pitch, heading_error, v_fwd, v_lat, _ = state.tolist()
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch)))))
        fell = tilt > cfg.max_tilt or not cfg.min_height <= base_pos[2] <= cfg.max_height or body_on_floor
        info = {
            "time": time,
            "roll_deg": math.degrees(roll),
            "pitch_deg": math.degrees(pitch),
            "yaw_deg": math.degrees(heading_error),
            "base_pos": base_pos,
            "forward_velocity": v_fwd,
            "lateral_velocity": v_lat,
            "ik_clamped": ik_clamped,
            "physics_error": physics_error,
            "fell": bool(fell) and not physics_error,
            "foot_contact": self._feet > 0.5,
            "foot_force": self._foot_force.copy(),
            "foot_pos": d.geom_xpos[self._foot_geoms].copy(),
            "planned_swing": self._planned_swing(),
        }
        info.update(zip(rewards.INFO_KEYS, terms.tolist(), strict=True))
        return float(reward), info

    def _get_reset_info(self) -> dict[str, Any]:
        return {"time": float(self.data.time), "physics_error": False}
