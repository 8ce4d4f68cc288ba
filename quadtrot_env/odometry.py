"""Leg odometry: the base's velocity from what a robot measures (joint encoders, gyro, IMU, contacts).

A stance foot's sphere rolls on the ground without slipping: its centre ``p`` (forward kinematics,
base frame {B}) moves in the world at ``Ω × (-r·ĝ)``, with ``Ω = ω + ω_shank`` the foot's angular
velocity (gyro plus :meth:`~quadtrot_env.kinematics.RobotKinematics.shank_angular_velocity`),
``r`` the foot radius and ``ĝ`` the gravity direction in {B} (the centre sits ``r`` above the
contact point). In {B} the same centre moves at ``v + ω × p + J(q)·q̇``, so each foot in contact
gives ``v = ρ·Ω × (-r·ĝ) - ω × p - J(q)·q̇``; the estimate is their mean.

``ρ`` (``rolling``) is the fraction of that rolling the foot really does. The rubber foot, with
rolling friction, neither rolls cleanly nor stays put: in MuJoCo a loaded foot centre moves at
0.4 to 0.9 of the pure-rolling rate depending on speed and controller (the rest is slip of the
contact point; ``tests/test_commands.py`` measures it). :data:`ROLLING_FRACTION` = 0.5 is a
calibration within that range, as one would calibrate a real robot's odometry on a treadmill; the
estimate's remaining error, a few cm/s, is bounded by a test against the true velocity.

:class:`Odometry` low-passes the estimate along the commanded heading, as FootPlacementPI does,
and integrates its error to the command: ``observe_odometry=True`` appends both to the env's
observation, so that a policy reads its speed and how far it has fallen behind (or run ahead of)
the command from the same sensors the classical controller reads.

All arrays are batched over robots ``n``; legs in the order LF, RF, LH, RH; SI units.
"""

from __future__ import annotations

import numpy as np

from quadtrot_env import constants as C
from quadtrot_env.kinematics import RobotKinematics
from quadtrot_env.observation import OBS_SLICES
from quadtrot_env.rotations import gravity_to_roll_pitch, turn_back

ROLLING_FRACTION = 0.5
"""Fraction of pure rolling a stance foot does (see the module doc)."""
VELOCITY_FILTER = 0.15
"""Time constant (s) of :class:`Odometry`'s velocity low-pass: about a third of the joystick's
0.45 s trot period, so the estimate follows a push within a step yet averages over the stance
feet's switching (FootPlacementPI's default ``velocity_filter``)."""
MAX_DISTANCE_ERROR = 1.0
"""Bound (m) of :class:`Odometry`'s distance error: the integral stops there (anti-windup, as
FootPlacementPI clips its stride integral); a 120 N·s push moves the robot about half of it."""


def foot_velocities(
    kinematics: RobotKinematics,
    q: np.ndarray,
    qd: np.ndarray,
    gyro: np.ndarray,
    gravity: np.ndarray,
    rolling: float = ROLLING_FRACTION,
    feet: np.ndarray | None = None,
) -> np.ndarray:
    """Base velocity in {B} (m/s, ``(n, 4, 3)``) each foot gives if it is on the ground (module doc).

    Args:
        kinematics: the robot's legs.
        q, qd: joint angles (rad) and velocities (rad/s), ``(n, 4, 3)``.
        gyro: base angular velocity in {B} (rad/s), ``(n, 3)``.
        gravity: unit gravity direction in {B}, ``(n, 3)`` (the observation's).
        rolling: the rolling fraction ``ρ``.
        feet: ``kinematics.foot_positions(q)`` ``(n, 4, 3)`` when the caller has it already.
    """
    p = kinematics.foot_positions(q) if feet is None else feet  # (n, 4, 3)
    foot_v = np.einsum("nlij,nlj->nli", kinematics.jacobian(q), qd)
    spin = gyro[:, None, :] + kinematics.shank_angular_velocity(q, qd)  # (n, 4, 3)
    radius = np.asarray(kinematics.foot_radius, dtype=np.float64)[..., None]  # (4, 1) or scalar
    roll = rolling * np.cross(spin, -radius * gravity[:, None, :])
    return roll - foot_v - np.cross(gyro[:, None, :], p)


def contact_mean(per_foot: np.ndarray, contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean ``(n, 3)`` of :func:`foot_velocities`' ``per_foot (n, 4, 3)`` over the feet in
    ``contact (n, 4)``, and whether any was; rows with none get a zero velocity and ``False``."""
    weight = contact.astype(np.float64)[..., None]
    count = weight.sum(axis=1)  # (n, 1)
    return (per_foot * weight).sum(axis=1) / np.maximum(count, 1.0), count[:, 0] > 0


def heading_frame(velocity: np.ndarray, roll_pitch: np.ndarray, heading_error: np.ndarray) -> np.ndarray:
    """Horizontal velocity ``(..., 2)`` (m/s) along the commanded heading: ``velocity`` in {B}
    ``(..., 3)`` turned level by the IMU's roll and pitch ``(..., 2)`` (z-y-x Euler,
    ``Ry(pitch)·Rx(roll)·v``), then by ``heading_error (...)`` (yaw minus the commanded heading, rad);
    the leading dimensions broadcast (e.g. ``(n, 4, 3)`` per-foot velocities against ``(n, 1, 2)``)."""
    level = turn_back(-roll_pitch[..., 0], -roll_pitch[..., 1], velocity)
    c, s = np.cos(heading_error), np.sin(heading_error)
    return np.stack([c * level[..., 0] - s * level[..., 1], s * level[..., 0] + c * level[..., 1]], axis=-1)


def integrate_distance(
    error: np.ndarray, last_command: np.ndarray, velocity: np.ndarray, command: np.ndarray, dt: float
) -> np.ndarray:
    """A distance error ``(n, 2)`` (m) one control step on: ``error + dt·(velocity - command)``,
    from 0 for robots whose ``command`` is not ``last_command`` (it changed), clipped at
    ±:data:`MAX_DISTANCE_ERROR` (velocities and commands ``(n, 2)``, m/s)."""
    kept = np.all(command == last_command, axis=1)[:, None]
    return np.clip(np.where(kept, error, 0.0) + dt * (velocity - command), -MAX_DISTANCE_ERROR, MAX_DISTANCE_ERROR)


class Odometry:
    """Per robot, from leg odometry along the commanded heading (forward, lateral):

    * ``velocity (n, 2)`` (m/s), low-passed with :data:`VELOCITY_FILTER`: each step averages the
      feet the contact sensors report down (:func:`foot_velocities`, :func:`contact_mean`,
      :func:`heading_frame`) and moves the estimate ``dt / VELOCITY_FILTER`` of the way to it; with
      no foot down it holds;
    * ``distance_error (n, 2)`` (m), ``∫ (velocity - command) dt`` since the command (the
      observation's) last changed: how far the robot is ahead of where the command would have
      taken it, clipped at ±:data:`MAX_DISTANCE_ERROR`; what an integral controller acts on.
    """

    def __init__(self, kinematics: RobotKinematics, n: int, dt: float, time_constant: float = VELOCITY_FILTER) -> None:
        if not time_constant > 0.0:
            raise ValueError(f"time_constant must be > 0 s; got {time_constant!r}")
        self.kinematics, self.dt, self.alpha = kinematics, dt, min(dt / time_constant, 1.0)
        self.velocity, self.distance_error, self.command = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))

    def reset(self, ids: np.ndarray) -> None:
        """Robots ``ids`` start a new episode standing still."""
        self.velocity[ids] = self.distance_error[ids] = self.command[ids] = 0.0

    def update(self, obs: np.ndarray, rows: np.ndarray) -> None:
        """Take in the observations ``obs (n, OBS_SIZE)`` of robots ``rows``."""
        o = obs[rows]
        shape = (len(o), C.N_LEGS, 3)
        gravity = o[:, OBS_SLICES["gravity"]]
        q, qd = o[:, OBS_SLICES["joint_pos"]].reshape(shape), o[:, OBS_SLICES["joint_vel"]].reshape(shape)
        per_foot = foot_velocities(self.kinematics, q, qd, o[:, OBS_SLICES["gyro"]], gravity)
        v_body, valid = contact_mean(per_foot, o[:, OBS_SLICES["foot_contact"]] > 0.5)
        measured = heading_frame(v_body, gravity_to_roll_pitch(gravity), o[:, OBS_SLICES["heading_error"]][:, 0])
        v = self.velocity[rows]
        v = self.velocity[rows] = np.where(valid[:, None], v + self.alpha * (measured - v), v)
        command = o[:, OBS_SLICES["command"]][:, :2]
        self.distance_error[rows] = integrate_distance(
            self.distance_error[rows], self.command[rows], v, command, self.dt
        )
        self.command[rows] = command
