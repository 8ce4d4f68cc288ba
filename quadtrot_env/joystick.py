"""``QuadTrotJoystick-v0``: follow velocity commands that change every few seconds.

The env is ``QuadTrot-v0`` (same robot, action, observation, scenarios and kwargs) with its
command resampled, seeded, during the episode; see :class:`QuadTrotJoystickEnv`.
``gymnasium.make_vec("QuadTrotJoystick-v0", num_envs=N)`` is its native vector env,
:class:`QuadTrotJoystickVectorEnv`: robot ``i`` after ``reset(seed=s)`` walks the episodes of the
single env reset with seed ``s + i``, command timeline included (tested bit for bit).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadtrot_env.config import FIELD_BOUNDS, MAX_EPISODE_DURATION, QuadTrotConfig
from quadtrot_env.env import QuadTrotEnv
from quadtrot_env.gait import (
    FORWARD_SPEED_RANGE,
    MAX_LATERAL_SPEED,
    MAX_YAW_RATE,
    cadence_period,
    command_speed,
    stance_depth_for_period,
)
from quadtrot_env.pipeline import StepPipeline
from quadtrot_env.validation import Bound, check_fields, checked_number
from quadtrot_env.vector import QuadTrotVectorEnv

PEER_CONTROL_DT = 0.02
"""Control step (s) of legged_gym's ANYmal C and MuJoCo Playground's Go1 joystick."""
PEER_REWARD_WEIGHTS: dict[str, tuple[float, bool]] = {
    "linear_tracking": (1.0, False),  # both peers (σ 0.25 m/s)
    "yaw_tracking": (0.5, False),  # both
    "attitude": (5.0, False),  # orientation, both (flat)
    "vertical_velocity": (2.0, False),  # lin_vel_z, legged_gym (Playground 0.5)
    "roll_pitch_rate": (0.05, False),  # ang_vel_xy, both
    "action_rate": (0.01, False),  # both
    "torque": (2.5e-5, False),  # legged_gym, ANYmal C flat
    "feet_air_time": (2.0, True),  # legged_gym, ANYmal C flat (paid at touchdowns)
    "feet_clearance": (2.0, False),  # Playground
    "feet_slip": (0.1, False),  # Playground
    "termination": (1.0, True),  # Playground (paid once, at the fall)
}
"""The peers' weight of each term (its magnitude; the term carries the sign) and whether it is paid
per event rather than per step, relative to their linear-tracking weight 1.0."""
LINEAR_TRACKING_WEIGHT = 2.0
"""This env's weight of ``linear_tracking``, the unit the peers' weights are carried over in."""


def _peer_scales(control_dt: float) -> dict[str, float]:
    """The peers' weights in this env: relative to their linear tracking, times ours; per-event
    terms also times ``PEER_CONTROL_DT / control_dt``, as the per-step terms are paid that many
    times as often here."""
    ratio = PEER_CONTROL_DT / control_dt
    base = LINEAR_TRACKING_WEIGHT / PEER_REWARD_WEIGHTS["linear_tracking"][0]
    return {name: w * base * (ratio if event else 1.0) for name, (w, event) in PEER_REWARD_WEIGHTS.items()}


JOYSTICK_REWARD_SCALES: dict[str, float] = {
    "forward_velocity": 0.0,
    "lateral_drift": 0.0,
    "heading": 0.0,
    **_peer_scales(QuadTrotConfig().control_dt),
}
"""Reward weights the joystick task changes from ``QuadTrot-v0``'s (the rest are the same): the
Gaussian forward-velocity, lateral-drift and heading terms off, the peers' weights
(:data:`PEER_REWARD_WEIGHTS`, carried over by :func:`_peer_scales` at the 0.01 s control step; the
table is in :class:`QuadTrotJoystickEnv`) for the rest."""


SAMPLER_RANGE_BOUNDS: dict[str, Bound] = {
    "forward_range": FIELD_BOUNDS["forward_speed"],
    "lateral_range": FIELD_BOUNDS["lateral_speed"],
    "yaw_range": FIELD_BOUNDS["yaw_rate"],
}
"""Allowed values of both ends of each :class:`CommandSampler` range: the env's command bounds."""
SAMPLER_BOUNDS: dict[str, Bound] = {
    "command_interval": Bound(0.0, MAX_EPISODE_DURATION, "s", open_low=True),
    "zero_fraction": Bound(0.0, 1.0),
    "small_fraction": Bound(0.0, 1.0),
    "small_speed": Bound(0.0, MAX_LATERAL_SPEED, "m/s"),
    "small_yaw_rate": Bound(0.0, MAX_YAW_RATE, "rad/s"),
}
"""Allowed values of the :class:`CommandSampler`'s numeric fields."""


@dataclass(frozen=True)
class CommandSampler:
    """How commands are drawn (see :class:`QuadTrotJoystickEnv`)."""

    forward_range: tuple[float, float] = FORWARD_SPEED_RANGE
    lateral_range: tuple[float, float] = (-MAX_LATERAL_SPEED, MAX_LATERAL_SPEED)
    yaw_range: tuple[float, float] = (-MAX_YAW_RATE, MAX_YAW_RATE)
    command_interval: float = 4.0
    zero_fraction: float = 0.1
    small_fraction: float = 0.2
    small_speed: float = 0.1
    small_yaw_rate: float = 0.2
    held_command: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        check_fields(self, "", SAMPLER_BOUNDS, SAMPLER_RANGE_BOUNDS)
        if self.zero_fraction + self.small_fraction > 1.0:
            raise ValueError(
                f"zero_fraction + small_fraction must be <= 1; got {self.zero_fraction} + {self.small_fraction}"
            )
        if self.held_command is not None:
            object.__setattr__(self, "held_command", self._checked_held(self.held_command))

    def _checked_held(self, command: Any) -> tuple[float, float, float]:
        """``held_command`` as three floats, each within its range (the ranges keep setting the
        cadence and the reach check, so a held command must be one the sampler could draw)."""
        if not (isinstance(command, (tuple, list, np.ndarray)) and len(command) == 3):
            raise ValueError(f"held_command must be a (vx, vy, wz) triple or None; got {command!r}")
        ranges = (self.forward_range, self.lateral_range, self.yaw_range)
        names = ("forward_range", "lateral_range", "yaw_range")
        return tuple(  # type: ignore[return-value]
            checked_number(f"held_command[{i}] (within {name})", v, Bound(*r, unit))
            for i, (v, r, name, unit) in enumerate(zip(command, ranges, names, ("m/s", "m/s", "rad/s"), strict=True))
        )

    def corners(self) -> np.ndarray:
        """The 8 extreme commands of the ranges ``(8, 3)``."""
        return np.array(list(itertools.product(self.forward_range, self.lateral_range, self.yaw_range)))

    def period(self) -> float:
        """The trot period (s): the cadence of the fastest command of the ranges."""
        return cadence_period(max(command_speed(*c) for c in self.corners()))

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One command ``(vx, vy, ωz)``: ``held_command`` when one is held (no draw); else zero with
        ``zero_fraction``, each component uniform in ``±small_*`` (clipped to the ranges) with
        ``small_fraction``, else uniform in the ranges."""
        if self.held_command is not None:
            return np.array(self.held_command)
        u = rng.uniform()
        ranges = np.array([self.forward_range, self.lateral_range, self.yaw_range])
        if u < self.zero_fraction:
            return np.zeros(3)
        if u < self.zero_fraction + self.small_fraction:
            small = np.array([self.small_speed, self.small_speed, self.small_yaw_rate])
            return np.clip(rng.uniform(-small, small), ranges[:, 0], ranges[:, 1])
        return rng.uniform(ranges[:, 0], ranges[:, 1])


SAMPLER_KWARGS = tuple(CommandSampler.__dataclass_fields__)
"""Keyword arguments :class:`QuadTrotJoystickEnv` takes on top of ``QuadTrot-v0``'s."""
SAMPLED_KWARGS = ("forward_speed", "lateral_speed", "yaw_rate", "gait_period", "step_length")
"""``QuadTrot-v0`` kwargs the joystick sets itself (refused when given)."""


def joystick_kwargs(kwargs: dict[str, Any]) -> tuple[CommandSampler, dict[str, Any]]:
    """Split the joystick's kwargs into its :class:`CommandSampler` and the ``QuadTrot-v0`` kwargs
    it runs on: one gait period for every command (the fastest one's cadence), no planned step
    (the commands stride the feet), :data:`JOYSTICK_REWARD_SCALES` under any ``reward_scales``
    given, 20 s episodes unless told."""
    kwargs = dict(kwargs)
    taken = sorted(set(SAMPLED_KWARGS) & set(kwargs))
    if taken:
        raise TypeError(f"QuadTrotJoystick-v0 samples the command itself; drop {taken}")
    allowed = (set(QuadTrotConfig.__dataclass_fields__) - set(SAMPLED_KWARGS)) | set(SAMPLER_KWARGS)
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise TypeError(f"unknown QuadTrotJoystick-v0 argument(s) {unknown}; allowed: {sorted(allowed)}")
    sampler = CommandSampler(**{k: kwargs.pop(k) for k in SAMPLER_KWARGS if k in kwargs})
    period = sampler.period()
    scales = {**JOYSTICK_REWARD_SCALES, **(kwargs.pop("reward_scales", None) or {})}
    defaults = {"episode_duration": 20.0, "stance_depth": stance_depth_for_period(period)}
    return sampler, {**defaults, **kwargs, "gait_period": period, "step_length": 0.0, "reward_scales": scales}


class CommandSchedules:
    """Each robot's commands for its episode (one per ``command_interval`` of trot, drawn at its
    reset) and the switch to the next: the joystick's timeline, for one env or a batch."""

    def __init__(self, sampler: CommandSampler, config: QuadTrotConfig, pipeline: StepPipeline, dt: float) -> None:
        if sampler.command_interval < dt:
            raise ValueError(
                f"command_interval must be at least one control step ({dt:g} s); got {sampler.command_interval!r}"
            )
        self.sampler, self.pipeline, self.dt = sampler, pipeline, dt
        self.stand = config.stand_duration
        trot_time = max(config.episode_duration - config.stand_duration, 0.0)
        self.count = max(1, math.ceil(trot_time / sampler.command_interval - 1e-9))
        self.commands = np.zeros((pipeline.n, self.count, 3))
        self.next = np.zeros(pipeline.n, dtype=np.int64)

    def draw(self, ids: np.ndarray, rngs: list[np.random.Generator | None]) -> None:
        """New episodes for robots ``ids``: their commands from their generators (after the reset's
        own draws), the first one taken up at once."""
        for i in ids:
            rng = rngs[i]
            if rng is None:
                raise RuntimeError(f"robot {i} has no random generator; reset it with a seed first")
            self.commands[i] = [self.sampler.draw(rng) for _ in range(self.count)]  # within the checked ranges
            self.pipeline.commands[i] = self.commands[i, 0]
            self.next[i] = 1

    def advance(self, rows: np.ndarray) -> None:
        """Before a step of robots ``rows``: those whose step ends at or after their next command's
        time take it up (the env reports a step by its end time, as the command in ``info``); the
        heading reference ``heading0 + ωz·(t - stand)`` is kept continuous by moving ``heading0``."""
        p = self.pipeline
        t_trot = p.report_time[rows] + self.dt - self.stand
        k = self.next[rows]
        due = (k < self.count) & (t_trot + 1e-9 >= k * self.sampler.command_interval)
        for i, t in zip(rows[due], t_trot[due], strict=True):
            new = self.commands[i, self.next[i]]
            p.heading0[i] += (p.commands[i, 2] - new[2]) * t
            p.commands[i] = new
            self.next[i] += 1


class QuadTrotJoystickEnv(QuadTrotEnv):
    """ANYmal C trotting after a joystick: velocity commands resampled every few seconds.

    ## Description
    ``QuadTrot-v0`` with a changing command. After the 1 s stand-up the robot trots in place or
    walks at a command ``(vx, vy, ωz)`` (m/s, m/s, rad/s, along and about its commanded heading),
    a new one every ``command_interval`` s (4 s), drawn from the reset seed: zero with probability
    ``zero_fraction`` (0.1), small (each component uniform in ±``small_speed`` 0.1 m/s,
    ±``small_yaw_rate`` 0.2 rad/s) with ``small_fraction`` (0.2), else uniform in the ranges
    ``forward_range`` (-0.5, 1) m/s, ``lateral_range`` (±0.3) m/s, ``yaw_range`` (±1) rad/s.
    Episodes last 20 s by default: five commands.

    The gait keeps one period for every command: the cadence of the fastest command of the ranges
    (:func:`~quadtrot_env.gait.cadence_period`; 0.45 s with the default ranges), with the feet
    carrying each command's strides (see ``QuadTrot-v0``); every extreme command of the ranges is
    checked to be within the legs' reach at make time. The commanded heading integrates ``ωz``, so
    it is continuous across command changes.

    ## Action and observation spaces
    As ``QuadTrot-v0``. The observation carries what a policy needs to follow the joystick: the
    current command (``command``, slice 50:53, 0 while standing up) and the gait phase (``phase``,
    slice 31:33, ``sin, cos`` of ``2π·(t - stand_duration) / T0`` at the joystick's single period),
    besides the attitude, gyro, joints, contacts and last action. With ``observe_odometry=True`` it
    also has leg odometry (slice 53:57): the velocity estimate along the commanded heading and its
    integrated error to the command since the command changed, so that a policy can see how far
    its speed is off the command and how much distance it has to make up, as FootPlacementPI's
    stride integral does.

    ## Residual modes
    ``base_policy`` picks what the action adds to: ``"trot"`` (default) the plain trot with the
    command's strides; ``"pi"`` the PI reference controller; ``"foot-placement"`` FootPlacementPI
    (both registered by ``import controllers``, run inside the env on the same observation). A
    zero action is then exactly that controller (tested), on this env and on its vector env.
    Domain randomisation (``domain_randomization=True``) and pushes (``push_force``, ``push_force_min``,
    ``push_duration``, ``push_interval``, ``push_probability``) are ``QuadTrot-v0``'s kwargs.

    ## Rewards
    ``reward = Σ_k w_k · term_k`` (each scaled term in ``info["reward_<name>"]``): ``QuadTrot-v0``'s
    terms with the weights of :data:`JOYSTICK_REWARD_SCALES`, set after legged_gym's ANYmal C (flat)
    and MuJoCo Playground's Go1 joystick: each peer weight relative to the peer's linear-tracking
    weight (1.0) times ours (2.0), the per-event terms (air time, termination) also ×2, since this
    env takes two 0.01 s steps to the peers' one of 0.02 s. Velocities are along the commanded
    heading; ``c`` is the command (0 while standing up).

    | term              | formula                                                     | unit     | weight | peer (weight)             |
    |-------------------|-------------------------------------------------------------|----------|--------|---------------------------|
    | linear_tracking   | ``exp(-‖v_xy - c_xy‖² / σ²)``, ``σ = 0.5·max(‖c_xy‖, 0.1)`` | -        | 2.0    | both 1.0 (σ 0.25 fixed)   |
    | yaw_tracking      | ``exp(-(ω_z - c_ω)² / σ²)``, ``σ = 0.5·max(abs(c_ω), 0.2)`` | -        | 1.0    | both 0.5                  |
    | alive             | ``1``                                                       | -        | 1.0    | none (they clip Σ at ≥ 0) |
    | attitude          | ``-(roll² + pitch²)``                                       | rad²     | 10     | orientation, both −5      |
    | vertical_velocity | ``-(v_z - v_x·tan(slope))²``                                | m²/s²    | 4.0    | lin_vel_z, legged_gym −2  |
    | roll_pitch_rate   | ``-(ω_x² + ω_y²)``, body frame                              | rad²/s²  | 0.1    | ang_vel_xy, both −0.05    |
    | height            | ``-(z - x·tan(slope) - base_height)²``                      | m²       | 20     | none (``QuadTrot-v0``'s)  |
    | action            | ``-‖a‖²``                                                   | -        | 0.05   | none (``QuadTrot-v0``'s)  |
    | action_rate       | ``-‖a - a_prev‖²``                                          | -        | 0.02   | both −0.01                |
    | torque            | ``-Σ τ²``                                                   | N²·m²    | 5e-5   | legged_gym flat −2.5e-5   |
    | feet_air_time     | ``Σ_feet (t_air - t₀)·first_contact`` while ``c ≠ 0``       | s        | 8.0    | legged_gym flat 2.0       |
    | feet_clearance    | ``-Σ_feet abs(z_foot - h)·√‖v_xy,foot‖``                    | m·√(m/s) | 4.0    | Playground −2.0           |
    | feet_slip         | ``-Σ_feet contact·‖v_xy,foot‖²``                            | m²/s²    | 0.2    | Playground −0.1           |
    | termination       | ``-1`` at a fall (not at the time limit)                    | -        | 4.0    | Playground −1.0           |
    | forward_velocity, lateral_drift, heading, gait, distance_tracking | as ``QuadTrot-v0`` | | 0 | -                      |

    ``t_air``: a foot's time aloft before its touchdown at this step (whole steps, the touchdown's
    counted, as legged_gym counts); ``t₀ = 0.5·(Ts - τ)``, half the plan's airborne time (0.10 s
    here; legged_gym's 0.5 s and Playground's 0.2 s are for gaits that pick their own step time).
    ``z_foot``: the foot sphere's bottom above the slope plane; ``h = step_height`` (0.04 m), the
    planned swing apex. Foot velocities are the foot-sphere centres' horizontal displacement over
    the control step divided by ``dt`` (MuJoCo's ``geom_xpos`` after each step). Unlike
    Playground's, slip and clearance are not gated on the command: this robot trots in place under
    a zero command. Energy is not a term (torque is). ``reward_scales`` overrides any weight.
    Standing still under any command earns ``e^-4`` (1.8 %) of the tracking terms, however small
    the command (a fixed σ of 0.25 m/s would pay 96 % for standing still under 0.1 m/s).
    ``info["command"]`` is the command being tracked.

    ## Episode end
    As ``QuadTrot-v0`` (fall, physics divergence, or ``episode_duration``, 20 s here).

    ## Arguments
    ``QuadTrot-v0``'s, except the command knobs (``forward_speed``, ``lateral_speed``, ``yaw_rate``,
    ``gait_period``, ``step_length``: the sampler sets them), plus the :class:`CommandSampler`
    fields: ``forward_range``, ``lateral_range``, ``yaw_range``, ``command_interval``,
    ``zero_fraction``, ``small_fraction``, ``small_speed``, ``small_yaw_rate``, and
    ``held_command`` (``None``; a ``(vx, vy, ωz)`` within the ranges: every command of the episode
    is that one, at the cadence the ranges set, so a policy trained on the joystick can be judged
    at one command without changing the gait it was trained on).

    ## Vector env
    ``gymnasium.make_vec("QuadTrotJoystick-v0", num_envs=N, **kwargs)`` is
    :class:`QuadTrotJoystickVectorEnv`, the native batch of ``QuadTrot-v0`` with this timeline per
    robot (drawn from each robot's generator at its reset, so robot ``i`` after ``reset(seed=s)`` is
    this env reset with seed ``s + i``).

    ## Version history
    * v0: initial release; the native vector env.
    """

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str | None = None,
        **kwargs: Any,
    ) -> None:
        given = dict(kwargs)  # copies rebuild from these
        self.sampler, env_kwargs = joystick_kwargs(kwargs)
        super().__init__(render_mode, width, height, camera_name, **env_kwargs)
        self._ezpickle_kwargs = {**given, **({"xml_file": self.config.xml_file} if given.get("xml_file") else {})}
        self.setup.check_reachable(self.sampler.corners())
        self.schedules = CommandSchedules(self.sampler, self.config, self.pipeline, self.dt)

    def reset_model(self) -> np.ndarray:
        obs = super().reset_model()
        self.schedules.draw(self.pipeline.all_rows, self._rngs)
        return obs

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.schedules.advance(self.pipeline.all_rows)
        return super().step(action)

    @property
    def command_schedule(self) -> np.ndarray:
        """This episode's commands ``(k, 3)``, one per ``command_interval`` of trot."""
        return self.schedules.commands[0].copy()


VECTOR_ARGS = ("num_threads", "autoreset_mode", "max_episode_steps", "render_mode")
""":class:`~quadtrot_env.vector.QuadTrotVectorEnv`'s own arguments (the rest are the env's kwargs)."""


class QuadTrotJoystickVectorEnv(QuadTrotVectorEnv):
    """``num_envs`` ``QuadTrotJoystick-v0`` robots stepped together: the native vector env of
    ``QuadTrot-v0`` (:class:`~quadtrot_env.vector.QuadTrotVectorEnv`, its arguments and vector
    semantics) with each robot's commands drawn at its reset and switched every
    ``command_interval`` s, as :class:`QuadTrotJoystickEnv` does for one."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        vector_args = {k: kwargs.pop(k) for k in VECTOR_ARGS if k in kwargs}
        self.sampler, env_kwargs = joystick_kwargs(kwargs)
        super().__init__(num_envs, **vector_args, **env_kwargs)
        self.kwargs = dict(kwargs)
        self.setup.check_reachable(self.sampler.corners())
        self.schedules = CommandSchedules(self.sampler, self.config, self.pipeline, self.dt)

    def set_commands(self, commands: Any, ids: Any = None) -> None:
        raise TypeError("QuadTrotJoystick-v0 samples its commands itself; set_commands is for QuadTrot-v0")

    def _reset_rows(self, ids: np.ndarray) -> None:
        super()._reset_rows(ids)
        self.schedules.draw(ids, self._rngs)

    def _before_step(self, rows: np.ndarray) -> None:
        self.schedules.advance(rows)

    @property
    def command_schedules(self) -> np.ndarray:
        """Each robot's commands for its current episode ``(n, k, 3)``."""
        return self.schedules.commands.copy()
