"""Configuration of ``QuadTrot-v0`` as frozen dataclasses.

Every field can be set through ``gymnasium.make("QuadTrot-v0", **kwargs)``; ``reward_scales``
takes a dict of the :class:`RewardScales` fields to change. Unknown names and bad values raise at
make time with the allowed values in the message. Numeric fields accept Python and numpy numbers
(stored as ``int``/``float``) and reject bools and strings; their allowed ranges are the tables
:data:`FIELD_BOUNDS`, :data:`REWARD_SCALE_BOUND` and :data:`RANDOMIZATION_BOUNDS`, checked by one
helper, :func:`checked_number`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from quadtrot_env.base_policy import check_base_policy
from quadtrot_env.gait import (
    FORWARD_SPEED_RANGE,
    MAX_LATERAL_SPEED,
    MAX_YAW_RATE,
    PAPER_SPEED,
    gait_for_command,
    stance_depth_for_period,
)
from quadtrot_env.validation import Bound, check_fields, checked_number

PHYSICS_TIMESTEP = 0.002
"""MuJoCo timestep (s) the env runs at; a control step is ``frame_skip`` of them."""


REWARD_SCALE_BOUND = Bound(0.0, 1e6)
"""Every reward weight (each term carries its own sign, see the env docstring)."""


@dataclass(frozen=True)
class RewardScales:
    """Weight of each reward term (the reward is the sum of weight × term; see the env docstring).
    Each weight is in :data:`REWARD_SCALE_BOUND`."""

    alive: float = 1.0
    attitude: float = 20.0
    forward_velocity: float = 1.0
    lateral_drift: float = 5.0
    heading: float = 5.0
    height: float = 20.0
    action: float = 0.05
    action_rate: float = 0.5
    torque: float = 2e-5
    linear_tracking: float = 0.0
    yaw_tracking: float = 0.0
    gait: float = 0.0
    vertical_velocity: float = 0.0
    roll_pitch_rate: float = 0.0
    feet_air_time: float = 0.0
    feet_clearance: float = 0.0
    feet_slip: float = 0.0
    termination: float = 0.0
    distance_tracking: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, "reward_scales.", {f.name: REWARD_SCALE_BOUND for f in fields(self)}, {})


MAX_IMU_LATENCY = 0.1
"""Longest IMU delay (s) allowed, fixed or randomised."""

RANDOMIZATION_BOUNDS: dict[str, Bound] = {
    "trunk_mass_scale": Bound(0.0, 10.0, open_low=True),
    "friction": Bound(0.0, 10.0, open_low=True),
    "actuator_gain_scale": Bound(0.0, 10.0, open_low=True),
    "imu_latency": Bound(0.0, MAX_IMU_LATENCY, "s"),
}
"""Allowed values of both ends of each :class:`DomainRandomization` range."""


@dataclass(frozen=True)
class DomainRandomization:
    """Ranges sampled uniformly at every reset when ``domain_randomization=True`` (for RL).

    A range set to ``None`` is not randomised. :meth:`QuadTrotConfig.from_kwargs` sets it to
    ``None`` for every knob given explicitly (as a kwarg or by the scenario preset): an explicit
    ``friction``, ``imu_latency`` or ``actuator_kp`` always wins over randomisation. The trunk
    mass has no knob of its own (``payload_mass`` adds to the randomised trunk).

    Attributes:
        trunk_mass_scale: factor on the trunk's mass and inertia.
        friction: foot-ground sliding friction coefficient (the ``friction`` knob).
        actuator_gain_scale: factor on every actuator's stiffness ``actuator_kp`` (damping unchanged).
        imu_latency: IMU latency (s), rounded to physics steps (2 ms) (the ``imu_latency`` knob).
    """

    _NULLABLE = ("trunk_mass_scale", "friction", "actuator_gain_scale", "imu_latency")

    trunk_mass_scale: tuple[float, float] | None = (0.85, 1.15)
    friction: tuple[float, float] | None = (0.4, 1.2)
    actuator_gain_scale: tuple[float, float] | None = (0.8, 1.2)
    imu_latency: tuple[float, float] | None = (0.0, 0.004)

    def __post_init__(self) -> None:
        check_fields(self, "randomization.", {}, RANDOMIZATION_BOUNDS)


RANDOMIZED_KNOBS: dict[str, str] = {
    "friction": "friction",
    "imu_latency": "imu_latency",
    "actuator_kp": "actuator_gain_scale",
}
"""Config knob → the :class:`DomainRandomization` range that an explicit value of it switches off."""

SCENARIOS: dict[str, dict[str, Any]] = {
    "flat": {},
    "push": {"push_force": 200.0, "push_duration": 0.1, "push_interval": 2.0},
    "payload": {"payload_mass": 10.0, "payload_offset": 0.1},
    "slope": {"slope_deg": 5.0},
    "rough": {"terrain_amplitude": 0.03},
    "friction": {"friction": (0.25, 0.5)},
    "noisy_imu": {"imu_noise": 0.002, "gyro_noise": 0.02, "imu_bias_drift": 0.001, "imu_latency": 0.004},
}
"""Scenario presets: each sets some of the :class:`QuadTrotConfig` knobs (explicit kwargs win)."""

SCENARIO_KNOBS: tuple[str, ...] = (
    "scenario",
    *sorted({knob for preset in SCENARIOS.values() for knob in preset}),
    "push_force_min",
    "push_probability",
    "payload_probability",
    "domain_randomization",
)
"""Every kwarg that describes the world rather than the agent (dropped when a scenario is swapped)."""

MAX_SLOPE_DEG = 15.0
"""Steepest ground allowed (deg)."""
MAX_TERRAIN_AMPLITUDE = 0.1
"""Roughest terrain allowed (m, peak to peak)."""
MAX_EPISODE_DURATION = 3600.0
"""Longest episode allowed (s)."""

FIELD_BOUNDS: dict[str, Bound] = {
    "frame_skip": Bound(1, 50, integer=True),
    "episode_duration": Bound(0.0, MAX_EPISODE_DURATION, "s", open_low=True),
    "stand_duration": Bound(0.0, 60.0, "s", open_low=True),
    "gait_period": Bound(0.1, 10.0, "s"),
    "step_height": Bound(0.0, 1.0, "m"),  # the leg-reach check at make time is the real limit
    "step_length": Bound(0.0, 1.0, "m"),
    "handover_fraction": Bound(0.0, 0.25, open_high=True),  # < ¼: the load transfer fits in half a period
    "stance_depth": Bound(0.0, 0.05, "m"),
    "base_height": Bound(0.0, 1.5, "m", open_low=True),
    "max_foot_offset": Bound(0.0, 0.5, "m", open_low=True),  # 0 would scale every action to nothing
    "actuator_kp": Bound(0.0, 1e5, "N·m/rad", open_low=True),
    "actuator_kv": Bound(0.0, 1e4, "N·m·s/rad"),
    "torque_limit": Bound(0.0, 1e4, "N·m", open_low=True),
    "reset_noise_scale": Bound(0.0, 0.5, "rad"),
    "max_tilt": Bound(0.0, 90.0, "deg", open_low=True, open_high=True),
    "min_height": Bound(0.0, 5.0, "m"),
    "max_height": Bound(0.0, 5.0, "m", open_low=True),
    "forward_speed": Bound(*FORWARD_SPEED_RANGE, "m/s"),
    "lateral_speed": Bound(-MAX_LATERAL_SPEED, MAX_LATERAL_SPEED, "m/s"),
    "yaw_rate": Bound(-MAX_YAW_RATE, MAX_YAW_RATE, "rad/s"),
    "push_force": Bound(0.0, 2000.0, "N"),
    "push_force_min": Bound(0.0, 2000.0, "N"),
    "push_duration": Bound(0.0, 60.0, "s", open_low=True),
    "push_interval": Bound(0.0, MAX_EPISODE_DURATION, "s", open_low=True),
    "payload_mass": Bound(0.0, 100.0, "kg"),
    "payload_offset": Bound(0.0, 0.5, "m"),
    "push_probability": Bound(0.0, 1.0),
    "payload_probability": Bound(0.0, 1.0),
    "slope_deg": Bound(-MAX_SLOPE_DEG, MAX_SLOPE_DEG, "deg"),
    "terrain_amplitude": Bound(0.0, MAX_TERRAIN_AMPLITUDE, "m"),
    "imu_noise": Bound(0.0, 0.5, "rad"),
    "gyro_noise": Bound(0.0, 10.0, "rad/s"),
    "imu_bias_drift": Bound(0.0, 0.5, "rad/√s"),
    "imu_latency": Bound(0.0, MAX_IMU_LATENCY, "s"),
}
"""Allowed values of every numeric :class:`QuadTrotConfig` field (SI units, angles in deg)."""

RANGE_BOUNDS: dict[str, Bound] = {"friction": RANDOMIZATION_BOUNDS["friction"]}
"""Allowed values of both ends of the ``(low, high)`` fields."""


@dataclass(frozen=True)
class QuadTrotConfig:
    """Parameters of the experiment. Defaults are the paper's (SPEC §7). Units: SI, angles deg.
    Allowed ranges: :data:`FIELD_BOUNDS` (plus ``min_height < max_height``, ``push_duration <=
    push_interval`` and ``push_interval`` at least one control step).

    Attributes:
        xml_file: MJCF of an ANYmal-like robot on a floor; ``None`` = the shipped ANYmal C scene.
            A relative path is resolved against the current directory (stored absolute).
        frame_skip: physics steps (``timestep`` 2 ms) per env step; 5 → 100 Hz control.
        episode_duration: simulated time before truncation (s, at most 3600); the paper runs 9 s.
        stand_duration: stand-up from straight legs to the walking posture (s).
        gait_period: trot period T0 (s). step_height: swing apex h (m). step_length: s (m).
        handover_fraction: the load-transfer window at each switch of the diagonal pairs, as a
            fraction of the period (both pairs on the ground; see :class:`~quadtrot_env.gait.TrotGait`);
            0.05 → 0.1 s at the paper's T0 = 2 s, planned duty factor 0.55. 0 = the paper's ½.
        stance_depth: how far stance feet are pressed below the planned ground (m): the rubber
            foot's compression under the robot's weight (about 19 mm with the Menagerie foot
            contact) plus the legs' sag under load, so that swing feet leave and meet the
            uncompressed surface on time. Needs ``handover_fraction > 0``.
        base_height: walking-posture height of the base origin above the ground (m).
        max_foot_offset: foot offset (m) per unit of action, per axis; actions are clipped to ±1.
        actuator_kp: position-actuator stiffness (N·m/rad), applied to every joint.
        actuator_kv: position-actuator damping (N·m·s/rad). torque_limit: actuator force range (N·m).
        reset_noise_scale: half-width of the uniform joint-angle noise added at reset (rad).
        max_tilt: tilt of the base z axis from vertical that ends the episode (deg).
        min_height, max_height: range (m) of the base's height above the slope plane outside which
            the episode ends.
        reward_scales: weights of the reward terms.
        scenario: preset name from :data:`SCENARIOS`; it only sets defaults of the knobs below.
        forward_speed: commanded forward speed (m/s) in ``[-0.5, 1]``; ``None`` = the paper's
            ``2s/T0``. When any command component is given, ``gait_period`` and ``step_length``
            come from the whole command (:func:`~quadtrot_env.gait.gait_for_command`: the cadence
            rises with the command's foot speed; the forward speed is the paper's 0.1 m/s when
            only ``lateral_speed`` or ``yaw_rate`` is given) and, unless given, ``stance_depth``
            from :func:`~quadtrot_env.gait.stance_depth_for_period`. Giving ``gait_period`` or
            ``step_length`` too is an error with ``forward_speed``; with a lateral or yaw command
            alone it keeps that gait, which the command then strides within.
        lateral_speed: commanded sideways speed (m/s, + = left) in ``[-0.3, 0.3]``; the feet carry a
            sideways stride.
        yaw_rate: commanded yaw rate (rad/s, + = left) in ``[-1, 1]``; the feet carry a turning
            stride and the heading reference turns.
        push_force, push_duration, push_interval: horizontal force (N) on the trunk, held for
            ``push_duration`` (s, rounded to control steps) once in every ``push_interval`` (s) of
            trot, at a random time within the interval and in a random direction.
        push_force_min: ``None`` (every push is ``push_force``), or the low end (N, at most
            ``push_force``) of a magnitude drawn uniformly per push in ``[push_force_min,
            push_force]``: pushes of every size up to the hardest, for training.
        payload_mass: extra point mass (kg) on the trunk, at a CoM offset drawn uniformly in
            ``±payload_offset`` (m) along the trunk's x and y at every reset.
        push_probability, payload_probability: the share of episodes that get the pushes and the
            payload above, drawn per reset (1: every episode, the scenarios' way; 0.5 each mixes the
            flat, push, payload and push + payload cases in equal parts, for training on all four).
        slope_deg: ground inclination (deg), uphill along the walking direction (+x).
        terrain_amplitude: peak-to-peak height (m) of a seeded, smooth random heightfield (0 = flat).
        friction: foot-ground sliding friction drawn uniformly in ``(low, high)`` per episode;
            ``None`` keeps the model's.
        imu_noise: white orientation noise (rad, std per axis); gyro_noise: white gyro noise (rad/s).
        imu_bias_drift: random-walk orientation bias (rad/√s). imu_latency: IMU delay (s, at most
            0.1), rounded to physics steps (2 ms).
        domain_randomization: sample :class:`DomainRandomization` ranges at every reset.
        randomization: the ranges used by ``domain_randomization``.
        base_policy: ``"trot"`` (the action adds to the open-loop trot) or a name registered in
            :mod:`quadtrot_env.base_policy`: ``"pi"`` (registered by ``import controllers``) adds
            the action to the PI reference controller's, run inside the env: a residual on the
            classical loop; ``"foot-placement"`` (also registered there) to FootPlacementPI's.
        observe_odometry: append leg odometry (:class:`~quadtrot_env.odometry.Odometry`, from the
            joints, IMU and contact sensors, as FootPlacementPI measures it) to the observation:
            ``velocity_estimate``, the base's velocity along the commanded heading (forward,
            lateral; m/s), and ``distance_error``, its integral minus the command's since the
            command changed (m), after ``command``.
    """

    _NULLABLE = ("forward_speed", "friction", "push_force_min")

    xml_file: str | None = None
    frame_skip: int = 5
    episode_duration: float = 9.0
    stand_duration: float = 1.0
    gait_period: float = 2.0
    step_height: float = 0.04
    step_length: float = 0.10
    handover_fraction: float = 0.05
    stance_depth: float = 0.022
    base_height: float = 0.50
    max_foot_offset: float = 0.08
    actuator_kp: float = 2000.0
    actuator_kv: float = 20.0
    torque_limit: float = 80.0
    reset_noise_scale: float = 0.01
    max_tilt: float = 40.0
    min_height: float = 0.25
    max_height: float = 1.0
    reward_scales: RewardScales = field(default_factory=RewardScales)
    scenario: str = "flat"
    forward_speed: float | None = None
    lateral_speed: float = 0.0
    yaw_rate: float = 0.0
    push_force: float = 0.0
    push_force_min: float | None = None
    push_duration: float = 0.1
    push_interval: float = 2.0
    payload_mass: float = 0.0
    payload_offset: float = 0.0
    push_probability: float = 1.0
    payload_probability: float = 1.0
    slope_deg: float = 0.0
    terrain_amplitude: float = 0.0
    friction: tuple[float, float] | None = None
    imu_noise: float = 0.0
    gyro_noise: float = 0.0
    imu_bias_drift: float = 0.0
    imu_latency: float = 0.0
    domain_randomization: bool = False
    randomization: DomainRandomization = field(default_factory=DomainRandomization)
    base_policy: str = "trot"
    observe_odometry: bool = False

    def __post_init__(self) -> None:
        check_fields(self, "", FIELD_BOUNDS, RANGE_BOUNDS)
        self._check_choices()
        self._check_relations()
        if self.xml_file is not None:
            if not isinstance(self.xml_file, (str, os.PathLike)):
                raise ValueError(f"xml_file must be a path (str) or None; got {self.xml_file!r}")
            object.__setattr__(self, "xml_file", str(Path(self.xml_file).expanduser().absolute()))

    @property
    def control_dt(self) -> float:
        """Length of one env step (s)."""
        return self.frame_skip * PHYSICS_TIMESTEP

    def _check_choices(self) -> None:
        if not isinstance(self.scenario, str) or self.scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {self.scenario!r}; allowed: {sorted(SCENARIOS)}")
        check_base_policy(self.base_policy)
        if not isinstance(self.domain_randomization, (bool, np.bool_)):
            raise ValueError(f"domain_randomization must be True or False; got {self.domain_randomization!r}")
        object.__setattr__(self, "domain_randomization", bool(self.domain_randomization))
        if not isinstance(self.observe_odometry, (bool, np.bool_)):
            raise ValueError(f"observe_odometry must be True or False; got {self.observe_odometry!r}")
        object.__setattr__(self, "observe_odometry", bool(self.observe_odometry))
        if not isinstance(self.reward_scales, RewardScales):
            raise TypeError(f"reward_scales must be a RewardScales; got {type(self.reward_scales).__name__}")
        if not isinstance(self.randomization, DomainRandomization):
            raise TypeError(f"randomization must be a DomainRandomization; got {type(self.randomization).__name__}")

    def _check_relations(self) -> None:
        if self.min_height >= self.max_height:
            raise ValueError(f"need min_height < max_height; got {self.min_height!r}, {self.max_height!r}")
        if self.push_duration > self.push_interval:
            raise ValueError(f"push_duration {self.push_duration} must not exceed push_interval {self.push_interval}")
        if self.push_force_min is not None and self.push_force_min > self.push_force:
            raise ValueError(
                f"push_force_min {self.push_force_min!r} must not exceed push_force {self.push_force!r} (N)"
            )
        if self.push_interval < self.control_dt:
            raise ValueError(
                f"push_interval must be at least one control step ({self.control_dt:g} s at "
                f"frame_skip={self.frame_skip}); got {self.push_interval!r}"
            )

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> QuadTrotConfig:
        """Build a config from ``gymnasium.make`` keyword arguments, with clear errors.

        ``scenario`` fills in its preset first, then explicit kwargs override it; ``reward_scales``
        and ``randomization`` also take a dict of the fields to change; a command derives
        ``gait_period`` and ``step_length`` (:func:`_derive_gait`). With
        ``domain_randomization``, every knob of :data:`RANDOMIZED_KNOBS` that the kwargs or the
        preset set is left out of the randomisation (its range becomes ``None``). The command
        (``forward_speed``, ``lateral_speed``, ``yaw_rate``) is checked before the gait is derived.
        """
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - allowed)
        if unknown:
            raise TypeError(f"unknown QuadTrot-v0 argument(s) {unknown}; allowed: {sorted(allowed)}")
        scenario = kwargs.get("scenario", "flat")
        if not isinstance(scenario, str) or scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {scenario!r}; allowed: {sorted(SCENARIOS)}")
        kwargs = {**SCENARIOS[scenario], **kwargs}
        kwargs["reward_scales"] = _nested(RewardScales, "reward term", kwargs.get("reward_scales"))
        randomization = _nested(DomainRandomization, "randomization range", kwargs.get("randomization"))
        fixed = {RANDOMIZED_KNOBS[k]: None for k in kwargs if k in RANDOMIZED_KNOBS}
        kwargs["randomization"] = (
            replace(randomization, **fixed) if kwargs.get("domain_randomization") else randomization
        )
        _derive_gait(kwargs)
        return cls(**kwargs)


def _derive_gait(kwargs: dict[str, Any]) -> None:
    """Set ``gait_period``, ``step_length`` and (unless given) ``stance_depth`` in ``kwargs`` from
    the command when any of its components is given: :func:`~quadtrot_env.gait.gait_for_command`
    of the whole command, the forward speed being the paper's :data:`PAPER_SPEED` when only the
    lateral speed or the yaw rate is given. With ``forward_speed`` the gait may not be given too;
    without it, a gait given explicitly is kept (the command then strides within it)."""
    names = ("forward_speed", "lateral_speed", "yaw_rate")
    given = {name for name in names if kwargs.get(name) is not None}
    if not given:
        return
    gait = sorted({"gait_period", "step_length"} & set(kwargs))
    if "forward_speed" in given and gait:
        raise ValueError(f"forward_speed derives {gait}; give one or the other")
    if gait:
        return
    defaults = {"forward_speed": PAPER_SPEED, "lateral_speed": 0.0, "yaw_rate": 0.0}
    command = [checked_number(name, kwargs.get(name, defaults[name]), FIELD_BOUNDS[name]) for name in names]
    kwargs["gait_period"], kwargs["step_length"] = gait_for_command(*command)
    kwargs.setdefault("stance_depth", stance_depth_for_period(kwargs["gait_period"]))


def _nested(cls: type, what: str, value: Any) -> Any:
    """A nested config from ``None`` (defaults), an instance, or a dict of fields to change."""
    if value is None or isinstance(value, cls):
        return value if value is not None else cls()
    if not isinstance(value, dict):
        raise TypeError(f"expected a {cls.__name__} or a dict of its fields; got {type(value).__name__}")
    names = {f.name for f in fields(cls)}
    bad = sorted(set(value) - names)
    if bad:
        raise TypeError(f"unknown {what}(s) {bad}; allowed: {sorted(names)}")
    return replace(cls(), **value)
