"""``QuadTrot-v0``: ANYmal C trotting in MuJoCo, with a residual foot-position action.

The env is the Gymnasium face of the step pipeline (:mod:`quadtrot_env.pipeline`) for one robot on
its own ``MjData``; the world (model, scenarios) is :mod:`quadtrot_env.world`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import EzPickle

from quadtrot_env import constants as C
from quadtrot_env.config import QuadTrotConfig
from quadtrot_env.display import has_display, require_display
from quadtrot_env.info import reset_info, step_info
from quadtrot_env.model import default_scene_path
from quadtrot_env.physics import DataPhysics
from quadtrot_env.pipeline import MAX_ANGULAR_RATE, MAX_COMMAND, MAX_PLAN_TABLE_STEPS, StepPipeline, TrotSetup
from quadtrot_env.tables import COUNTERS, OUTCOME
from quadtrot_env.world import build_model

__all__ = ["DEFAULT_CAMERA_CONFIG", "MAX_ANGULAR_RATE", "MAX_COMMAND", "MAX_PLAN_TABLE_STEPS", "QuadTrotEnv"]

DEFAULT_CAMERA_CONFIG = {
    "type": mujoco.mjtCamera.mjCAMERA_TRACKING,  # follows the base body (its id is set per model)
    "distance": 2.6,
    "elevation": -18.0,
    "azimuth": 135.0,
    "lookat": np.array([0.0, 0.0, 0.35]),
}

_DELAY, _SPLIT = COUNTERS.index("imu_delay"), COUNTERS.index("imu_split")
_TERMINATED, _TRUNCATED = OUTCOME.index("terminated"), OUTCOME.index("truncated")


def _given_path(kwargs: dict[str, Any], cfg: QuadTrotConfig) -> dict[str, Any]:
    """The config's absolute ``xml_file`` where the kwargs gave one (for the constructor record)."""
    return {"xml_file": cfg.xml_file} if kwargs.get("xml_file") is not None else {}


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
    angles at the model's limits); readings are clipped to them. Fields declared once in
    :data:`~quadtrot_env.observation.OBSERVATION` (slices by name: ``OBS_SLICES``). IMU values are
    the model's ``imu_quat``/``imu_gyro`` sensors as computed at the last physics substep, after
    the scenario's IMU faults (noise, bias, latency).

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

    With ``observe_odometry=True`` it is ``(57,)``, leg odometry after the command
    (:class:`~quadtrot_env.odometry.Odometry`: from the joints, IMU and contact sensors, what
    FootPlacementPI measures); the first 53 entries are unchanged:

    | slice  | name              | meaning                                                       | unit |
    |--------|-------------------|---------------------------------------------------------------|------|
    | 53:55  | velocity_estimate | base velocity along the commanded heading (forward, lateral), low-passed over 0.15 s, clipped at ±5 | m/s |
    | 55:57  | distance_error    | ``∫ (velocity_estimate - command) dt`` since the command changed, clipped at ±1 | m |

    ## Rewards
    ``reward = Σ_k scale_k · term_k`` with :class:`~quadtrot_env.config.RewardScales` and

    * alive: ``1``
    * attitude: ``-(roll² + pitch²)`` (rad²)
    * forward_velocity: ``exp(-(v_fwd - v_cmd)² / 0.1²)`` (v along the commanded heading, m/s)
    * lateral_drift: ``-(v_lat - vy_cmd)²`` (m/s; ``-v_lat²`` without a lateral command)
    * heading: ``-heading_error²``
    * height: ``-(z - x·tan(slope) - base_height)²`` (the base's height above the slope plane)
    * action: ``-|a|²``; action_rate: ``-|a - a_prev|²``
    * torque: ``-Σ τ²`` (actuator forces, N·m)
    * linear_tracking: ``exp(-|v_xy - c_xy|² / σ²)``, ``σ = 0.5·max(|c_xy|, 0.1 m/s)`` (velocity along
      the commanded heading against the command; weight 0 here, the joystick task's main term)
    * yaw_tracking: ``exp(-(ω_z - ω_cmd)² / σ²)``, ``σ = 0.5·max(|ω_cmd|, 0.2 rad/s)`` (weight 0 here)
    * gait: ``(1/4)·Σ_i [c_i = ¬s_i]``, the share of the feet on the ground where the plan has them in
      stance and off it where in swing (``c``: ``info["foot_contact"]``, ``s``: ``info["planned_swing"]``;
      weight 0 here: a residual policy can be paid for keeping the planned trot)
    * vertical_velocity: ``-(v_z - v_x·tan(slope))²`` (m/s, off the slope plane); roll_pitch_rate:
      ``-(ω_x² + ω_y²)`` (rad/s, body frame)
    * feet_air_time: ``Σ_feet (t_air - t₀)·first_contact`` while the command is non-zero (s; each
      touchdown pays its time aloft beyond ``t₀``, half the plan's airborne time)
    * feet_clearance: ``-Σ_feet |z_foot - step_height|·√|v_xy,foot|``; feet_slip: ``-Σ_feet
      contact·|v_xy,foot|²`` (foot-sphere bottoms above the slope plane, m; horizontal foot
      velocities over the control step, m/s)
    * termination: ``-1`` at a fall (not at the time limit)
    * distance_tracking: ``exp(-‖e‖² / σ²)``, ``σ = 0.25 m``, with ``e = ∫ (v_xy - c_xy) dt`` since
      the command last changed (the true velocity along the heading; clipped at ±1 m): paid for
      making up the distance a push or a stumble cost, as the push frontier's mean-speed test asks

    These last seven are weight 0 here (the joystick task's legged terms; see
    :class:`~quadtrot_env.joystick.QuadTrotJoystickEnv`). Each scaled term is in ``info["reward_<name>"]``.

    ## Episode end
    Terminated when the base tilts more than ``max_tilt`` from vertical, its height above the slope
    plane (``z - x·tan(slope)``, the terrain's mean surface) leaves ``[min_height, max_height]``, the trunk or a thigh touches the floor, or the physics diverges
    (MuJoCo warning or non-finite state; then ``info["physics_error"] = True`` and the last finite
    observation is returned). Truncated by the env itself after ``episode_duration`` s, i.e.
    :attr:`max_episode_steps` ``= ceil(episode_duration / dt)`` steps (900 by default), whatever
    ``frame_skip`` is. The registered id has no ``TimeLimit``; ``env.spec.max_episode_steps`` reports
    that same count (a ``max_episode_steps`` given to ``gymnasium.make`` adds a ``TimeLimit`` as usual).

    ## Info
    ``roll_deg``, ``pitch_deg``, ``heading_error_deg`` (yaw minus the commanded heading), ``base_pos`` (m, world),
    ``forward_velocity``, ``lateral_velocity`` (m/s), ``yaw_rate`` (rad/s, about the world vertical), ``time`` (s), ``ik_clamped`` (a foot target
    was out of reach and was clamped), ``physics_error``, ``fell``, the reward terms, and per foot
    (LF..RH, ``(4,)``): ``foot_contact`` (bool, from MuJoCo's contacts, read through the model's
    ground-contact sensors), ``foot_force`` (normal contact force, N), ``foot_pos`` (``(4, 3)`` foot-sphere centres, m, world) and
    ``planned_swing`` (the plan has the foot in the air); ``command``: the command being tracked,
    ``(vx m/s, vy m/s, ωz rad/s)`` (0 while standing up). After a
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

    ``push_probability`` and ``payload_probability`` (default 1) give the pushes and the payload to
    that share of the episodes, drawn per reset: ``scenario="push", payload_mass=10,
    payload_offset=0.1, push_probability=0.5, payload_probability=0.5`` trains on flat, push,
    payload and push + payload episodes in equal parts.

    ``domain_randomization=True`` samples trunk mass, friction, actuator stiffness and IMU latency
    from :class:`~quadtrot_env.config.DomainRandomization` at every reset, except the knobs given
    explicitly (``friction``, ``imu_latency``, ``actuator_kp``, as kwargs or by the preset), which
    stay as given.

    The command, constant over an episode: ``forward_speed`` (-0.5 to 1 m/s), ``lateral_speed``
    (±0.3 m/s), ``yaw_rate`` (±1 rad/s). Any of them switches on the cadence (the forward speed is
    the paper's 0.1 m/s when only the others are given): the period shortens with the command's
    foot speed ``v = √(vx² + vy² + (0.45 m·ωz)²)`` (:func:`~quadtrot_env.gait.cadence_period`: 2 s
    at 0.1 m/s, 0.6 s from 1/3 to 0.5 m/s, 0.45 s at 1 m/s), so steps are the paper's 0.1 m up to
    1/3 m/s and lengthen beyond. Each foot strides ``σ·(vx, vy)·(Ts + τ)`` plus
    ``σ·ωz·Ts`` along its turning direction, ``σ ∈ [-½, ½]`` its place in its stride, and the heading
    reference turns at ``ωz``. ``step_height`` stays a kwarg. A command whose feet leave the leg's
    reach raises a ValueError at make time, naming the command.
    ``base_policy="pi"`` adds the action to the PI reference controller's (run inside the env),
    so an agent learns a residual on the classical loop; ``"foot-placement"`` adds it to
    FootPlacementPI's; the default ``"trot"`` adds it to the open-loop trot.

    ## Many robots
    ``gymnasium.make_vec("QuadTrot-v0", num_envs=N, **kwargs)`` is the native
    :class:`~quadtrot_env.vector.QuadTrotVectorEnv`: the same step pipeline
    (:mod:`quadtrot_env.pipeline`) for N robots on MuJoCo's thread-pooled ``mujoco.batch.Batch``;
    robot ``i`` reset with seed ``s`` walks this env's episode of seed ``s + i``.

    ## Version history
    * v0: initial release; commands widened to -0.5…1 m/s forward, ±0.3 m/s lateral (new) and
      ±1 rad/s yaw, with the cadence; ``info["command"]``; ``lateral_drift`` tracks the lateral
      command; the trot gained its load-transfer window and stance depth, the model
      Menagerie's rolling-friction feet, the observation ``stand_progress``, the info the per-foot
      readings, and ``max_foot_offset`` went from 0.05 to 0.08 m (the PI reference's sway and
      compensation need it); ``info["yaw_deg"]`` became ``info["heading_error_deg"]`` (it always was
      the heading error), and foot contacts are read through ground-contact sensors added to the
      model (same values); the height term and the height termination are measured above the slope
      plane (they used the world height, so a robot walking down a 10° slope "fell" after 1.4 m);
      the reward gained the ``gait`` term (weight 0 by default, so the default reward is unchanged);
      ``push_probability`` and ``payload_probability`` (1 by default: every episode as before) give
      the pushes and the payload to a share of the episodes, drawn per reset; the legged reward
      terms (vertical velocity, roll/pitch rate, feet air time, clearance, slip, termination),
      weight 0 by default; ``push_force_min`` (``None`` by default: every push ``push_force``)
      draws each push's magnitude in ``[push_force_min, push_force]``; ``observe_odometry``
      (``False`` by default) appends leg odometry (velocity and distance error) to the observation.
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
        self.model_path = path
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / cfg.control_dt)}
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
        self.setup = setup = TrotSetup(cfg, self.model, path)
        self.world = setup.world
        if camera_name is None:  # track the base; camera id None keeps gymnasium from resetting it to free
            base_id = self.world.ids.base_body
            self.mujoco_renderer.default_cam_config = {**DEFAULT_CAMERA_CONFIG, "trackbodyid": base_id}
            self.mujoco_renderer.camera_id = None
        self.action_space = setup.action_space
        self.observation_space = setup.observation_space
        self.observation_structure = dict(setup.observation_layout.sizes)
        self.kinematics, self.gait, self.planner = setup.kinematics, setup.gait, setup.planner
        self.nominal_feet, self.home_feet = setup.nominal_feet, setup.home_feet
        self.pipeline = StepPipeline(setup, DataPhysics(self.model, self.data))
        self._rngs = [self.np_random]
        self._geom_xpos, self._foot_geoms = self.data.geom_xpos, self.world.ids.foot_geoms  # a live view, made once

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = build_model(self.config, self.fullpath, (self.width, self.height))
        return model, mujoco.MjData(model)

    # --- Gymnasium API -----------------------------------------------------------------------

    @property
    def max_episode_steps(self) -> int:
        """Steps in a full episode: ``episode_duration / dt``, rounded up."""
        return self.setup.max_steps

    _spec: EnvSpec | None = None

    @property
    def spec(self) -> EnvSpec | None:
        """Gymnasium's spec, with ``max_episode_steps`` filled in where no ``TimeLimit`` set it."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        if value is not None and value.max_episode_steps is None:
            value = dataclasses.replace(value, max_episode_steps=self.setup.max_steps)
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
        """Commanded (forward m/s, lateral m/s, yaw rate rad/s) at the current time (0 while standing)."""
        trotting = self.data.time >= self.config.stand_duration
        return self.pipeline.commands[0].copy() if trotting else np.zeros(3)

    @property
    def heading0(self) -> float:
        """Yaw (rad) at reset: the heading the commands refer to."""
        return float(self.pipeline.heading0[0])

    def heading_reference(self) -> float:
        """Commanded heading (rad): the reset yaw, turned at the commanded yaw rate once trotting."""
        rate = float(self.pipeline.commands[0, 2])
        return self.heading0 + rate * max(self.data.time - self.config.stand_duration, 0.0)

    @property
    def heading_axes(self) -> np.ndarray:
        """World xy → (forward, lateral) along the reset heading, ``(2, 2)``."""
        return self.pipeline.heading_axes(0)

    @property
    def imu_delay(self) -> tuple[int, int]:
        """This episode's IMU latency as (whole control steps, substeps into a step of the reading; 0 = its end)."""
        c = self.pipeline.counters[0]
        return int(c[_DELAY]), int(c[_SPLIT])

    def nominal_model(self) -> mujoco.MjModel:
        """A copy of the model as built, before any episode (:meth:`~quadtrot_env.pipeline.TrotSetup.nominal_model`)."""
        return self.setup.nominal_model()

    def reset_model(self) -> np.ndarray:
        if self._rngs[0] is not self.np_random:
            self._rngs = [self.np_random]
        self.pipeline.reset(self.pipeline.all_rows, self._rngs)
        if self.world.terrain is not None:
            self._upload_terrain()
        return self.pipeline.observation[0].copy()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (C.N_JOINTS,):
            raise ValueError(f"action must have shape ({C.N_JOINTS},); got {a.shape}")
        p = self.pipeline
        p.step(a[None])
        outcome = p.outcome[0].tolist()
        terminated, truncated = bool(outcome[_TERMINATED]), bool(outcome[_TRUNCATED])
        info = step_info(p, self._geom_xpos[self._foot_geoms], 0)
        if self.render_mode == "human":
            self.render()
        return p.observation[0].copy(), float(p.reward[0]), terminated, truncated, info

    def _get_reset_info(self) -> dict[str, Any]:
        return reset_info(self.pipeline, 0)

    def close(self) -> None:
        """Close and drop every renderer (and its GL context), so nothing outlives the env."""
        super().close()
        renderer = getattr(self, "mujoco_renderer", None)
        if renderer is not None:
            renderer._viewers.clear()
            renderer.viewer = None

    def _upload_terrain(self) -> None:
        """Send the episode's heightfield to any live renderer (its GPU copy is made once)."""
        terrain = self.world.ids.terrain
        if terrain is None:
            return
        for viewer in getattr(self.mujoco_renderer, "_viewers", {}).values():
            if hasattr(viewer, "make_context_current"):
                viewer.make_context_current()
            mujoco.mjr_uploadHField(self.model, viewer.con, terrain)
