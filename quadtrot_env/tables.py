"""The named index tables of the step pipeline (the observation's is :mod:`quadtrot_env.observation`).

Each flat array that the compiled kernels pass around is declared here once, as a
:class:`~quadtrot_env.layout.Layout`, and read by field name everywhere (kernels take the field
offsets as int constants; :mod:`quadtrot_env.jit` keeps their cache in step with this file).

Per robot:

* :data:`MOTION`: the base body's true motion, from its free joint: roll, pitch (z-y-x Euler),
  heading error to the commanded heading, forward and lateral velocity along that heading, height
  minus ``base_height``, yaw rate, vertical velocity, roll and pitch rates. Rewards and ``info``
  read it (never the IMU).
* :data:`FOOT`: each foot's true motion over the step (clearance, horizontal speed, air time at a
  touchdown), for the feet's reward terms.
* :data:`REWARD_TERMS`: one column per reward term, in :class:`~quadtrot_env.config.RewardScales`
  field order (so a scale vector ``astuple(scales)`` lines up by construction).
* :data:`IMU_READING`: one reading of the IMU: orientation quaternion ``(w, x, y, z)`` and gyro.
* :data:`CONTACT_SLOT`: one contact as a foot's ground-contact sensor reports it.
* :data:`OUTCOME`: what a step ended in, as 0/1 flags.
* :data:`COUNTERS`: the per-robot integers of the pipeline.
* :data:`COMMAND`: each robot's command, once trotting.

Shared by every robot of a pipeline:

* :data:`MODEL_INDEX`: MjModel addresses the kernels read (free joint, sensors, joints, actuators).
* :data:`PARAMS`: the config's numbers the kernels use.
"""

from __future__ import annotations

from dataclasses import fields

from quadtrot_env.config import RewardScales
from quadtrot_env.layout import Layout

MOTION = Layout(
    {
        "roll": 1,
        "pitch": 1,
        "heading_error": 1,
        "forward_velocity": 1,
        "lateral_velocity": 1,
        "height_error": 1,
        "yaw_rate": 1,  # world-vertical angular velocity (rad/s)
        "vertical_velocity": 1,  # velocity off the slope plane, v_z - v_x·tan(slope) (m/s)
        "roll_rate": 1,  # body-frame angular velocity ω_x (rad/s)
        "pitch_rate": 1,  # body-frame angular velocity ω_y (rad/s)
    }
)
"""The base body's motion (rad, m/s, m), measured from the free joint along the commanded heading."""

FOOT = Layout(
    {
        "clearance": 1,  # foot-sphere bottom above the slope plane (m)
        "speed": 1,  # horizontal (world xy) speed over the control step (m/s)
        "first_contact": 1,  # 1 at the step the foot touches down after being in the air, else 0
        "air_time": 1,  # time (s) in the air before that touchdown (0 when none)
    }
)
"""Per foot (rows LF..RH): its motion over the last control step, read from the simulator's foot
spheres (:func:`quadtrot_env.step_math.feet`)."""

REWARD_TERMS = Layout({f.name: 1 for f in fields(RewardScales)})
"""Reward terms, in :class:`RewardScales` field order (the order of ``info``'s ``reward_<name>``)."""

IMU_READING = Layout({"quat": 4, "gyro": 3})
"""An IMU reading: the ``imu_quat`` sensor ``(w, x, y, z)`` and the ``imu_gyro`` sensor (rad/s)."""

CONTACT_SLOT = Layout({"found": 1, "force": 3})
"""One contact of a foot's ground-contact sensor: contacts found, then the force in the contact
frame (normal first), as MuJoCo's contact sensor writes them (data ``found force``)."""

OUTCOME = Layout(
    {
        "physics_error": 1,  # MuJoCo warned of a divergence, or the state is not finite
        "body_on_floor": 1,  # the trunk or a thigh touches the ground
        "fell": 1,  # tilt, height or body contact out of bounds (and no physics error)
        "terminated": 1,
        "truncated": 1,
        "ik_clamped": 1,  # a foot target was out of reach and was clamped
    }
)
"""What a step ended in, per robot (uint8 0/1)."""

COUNTERS = Layout(
    {
        "step": 1,  # control steps since reset
        "imu_delay": 1,  # IMU latency in whole control steps
        "imu_split": 1,  # substeps into a step at which the IMU is read (0: at its end)
        "imu_readings": 1,  # IMU readings since reset (the latency buffer's fill)
        "noise_row": 1,  # next row of the robot's IMU noise draws
    }
)
"""Per-robot integers (int64)."""

COMMAND = Layout({"forward": 1, "lateral": 1, "yaw_rate": 1})
"""A robot's command once trotting: forward and lateral speed (m/s), yaw rate (rad/s); it is
the observation's ``command``, strides the robot's feet and turns its heading reference."""

MODEL_INDEX = Layout(
    {
        "free_qpos": 1,  # qpos address of the base's free joint (position, then quaternion)
        "free_qvel": 1,  # its qvel address (world linear velocity first)
        "imu_quat": 1,  # sensordata address of the imu_quat sensor
        "imu_gyro": 1,  # ... and of imu_gyro
        "foot_contact": 4,  # sensordata address of each foot's ground-contact sensor
        "contact_slots": 1,  # contacts each foot sensor reports (found, then normal force, per slot)
        "body_contact": 5,  # sensordata address of the trunk's and each thigh's ground-contact count
        "joint_qpos": 12,  # qpos address of each joint, LF..RH × (HAA, HFE, KFE)
        "joint_qvel": 12,  # qvel address of each joint
        "actuator": 12,  # actuator id of each joint
    }
)
"""MjModel addresses (int64) the kernels read; built by :class:`quadtrot_env.world.World`."""

PARAMS = Layout(
    {
        "stand_duration": 1,
        "gait_period": 1,
        "swing_duration": 1,  # Ts = T0/2, the turning stride's time scale
        "stance_duration": 1,  # Ts + τ, the linear stride's time scale
        "plan_speed": 1,  # forward speed (m/s) the plan table carries; commands stride the difference
        "base_height": 1,
        "slope_tan": 1,  # tan(slope): heights are measured above the slope plane z = x·tan(slope)
        "max_foot_offset": 1,
        "max_tilt": 1,  # deg
        "min_height": 1,
        "max_height": 1,
        "max_steps": 1,
        "bias_step": 1,  # IMU bias random-walk std per reading (rad), 0 = off
        "tilt_noise": 1,  # IMU orientation noise std (rad), 0 = off
        "gyro_noise": 1,  # gyro noise std (rad/s), 0 = off
        "control_dt": 1,  # one control step (s)
        "air_time_target": 1,  # air time (s) below which a touchdown costs reward (feet_air_time)
        "clearance_height": 1,  # the swing apex (m) feet_clearance measures against: step_height
    }
)
"""The config's numbers (float64) the kernels read; built by :class:`quadtrot_env.pipeline.StepPipeline`."""
