"""Configuration of ``QuadTrot-v0`` as frozen dataclasses.

Every field can be set through ``gymnasium.make("QuadTrot-v0", **kwargs)``; ``reward_scales``
takes a dict of the :class:`RewardScales` fields to change. Unknown names and bad values raise at
make time with the allowed values in the message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from quadtrot_env.gait import gait_for_speed, stance_depth_for_period


@dataclass(frozen=True)
class RewardScales:
    """Weight of each reward term (the reward is the sum of weight × term; see the env docstring)."""

    alive: float = 1.0
    attitude: float = 20.0
    forward_velocity: float = 1.0
    lateral_drift: float = 5.0
    heading: float = 5.0
    height: float = 20.0
    action: float = 0.05
    action_rate: float = 0.5
    torque: float = 2e-5


@dataclass(frozen=True)
class DomainRandomization:
    """Ranges sampled uniformly at every reset when ``domain_randomization=True`` (for RL).

    Attributes:
        trunk_mass_scale: factor on the trunk's mass and inertia.
        friction: foot-ground sliding friction coefficient.
        actuator_gain_scale: factor on every actuator's stiffness ``kp`` (damping unchanged).
        imu_latency: IMU latency (s), rounded to physics steps (2 ms).
    """

    trunk_mass_scale: tuple[float, float] = (0.85, 1.15)
    friction: tuple[float, float] = (0.4, 1.2)
    actuator_gain_scale: tuple[float, float] = (0.8, 1.2)
    imu_latency: tuple[float, float] = (0.0, 0.004)

    def __post_init__(self) -> None:
        for f in fields(self):
            _check_range(f"domain randomization {f.name}", getattr(self, f.name), positive=f.name != "imu_latency")


def _check_range(name: str, value: Any, positive: bool) -> None:
    ok = isinstance(value, tuple) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value)
    ok = ok and all(math.isfinite(v) for v in value) and value[0] <= value[1]
    ok = ok and (value[0] > 0 if positive else value[0] >= 0)
    if not ok:
        low = "0 <" if positive else "0 <="
        raise ValueError(f"{name} must be a (low, high) tuple with {low} low <= high; got {value!r}")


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
    "domain_randomization",
)
"""Every kwarg that describes the world rather than the agent (dropped when a scenario is swapped)."""

BASE_POLICIES = ("trot", "pi")
MAX_YAW_RATE = 0.5
"""Largest commanded yaw rate (rad/s)."""
MAX_SLOPE_DEG = 15.0
"""Steepest ground allowed (deg)."""
MAX_TERRAIN_AMPLITUDE = 0.1
"""Roughest terrain allowed (m, peak to peak)."""


@dataclass(frozen=True)
class QuadTrotConfig:
    """Parameters of the experiment. Defaults are the paper's (SPEC §7). Units: SI, angles deg.

    Attributes:
        xml_file: MJCF of an ANYmal-like robot on a floor; ``None`` = the shipped ANYmal C scene.
        frame_skip: physics steps (``timestep`` 2 ms) per env step; 5 → 100 Hz control.
        episode_duration: simulated time before truncation (s); the paper runs 9 s.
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
        min_height, max_height: base height range (m) outside which the episode ends.
        reward_scales: weights of the reward terms.
        scenario: preset name from :data:`SCENARIOS`; it only sets defaults of the knobs below.
        forward_speed: commanded speed (m/s) in ``[0, 0.5]``; ``None`` = the paper's ``2s/T0``.
            When set, ``gait_period`` and ``step_length`` come from :func:`~quadtrot_env.gait.gait_for_speed`
            and, unless given, ``stance_depth`` from :func:`~quadtrot_env.gait.stance_depth_for_period`.
        yaw_rate: commanded yaw rate (rad/s) in ``[-0.5, 0.5]``; the feet carry a turning stride.
        push_force, push_duration, push_interval: horizontal force (N) on the trunk, held for
            ``push_duration`` (s, rounded to control steps) once in every ``push_interval`` (s) of
            trot, at a random time within the interval and in a random direction.
        payload_mass: extra point mass (kg) on the trunk, at a CoM offset drawn uniformly in
            ``±payload_offset`` (m) along the trunk's x and y at every reset.
        slope_deg: ground inclination (deg), uphill along the walking direction (+x).
        terrain_amplitude: peak-to-peak height (m) of a seeded, smooth random heightfield (0 = flat).
        friction: foot-ground sliding friction drawn uniformly in ``(low, high)`` per episode;
            ``None`` keeps the model's.
        imu_noise: white orientation noise (rad, std per axis); gyro_noise: white gyro noise (rad/s).
        imu_bias_drift: random-walk orientation bias (rad/√s). imu_latency: IMU delay (s), rounded
            to physics steps (2 ms).
        domain_randomization: sample :class:`DomainRandomization` ranges at every reset.
        randomization: the ranges used by ``domain_randomization``.
        base_policy: ``"trot"`` (the action adds to the open-loop trot) or ``"pi"`` (the action adds
            to the PI reference controller's action, run inside the env: a residual on the
            classical loop).
    """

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
    yaw_rate: float = 0.0
    push_force: float = 0.0
    push_duration: float = 0.1
    push_interval: float = 2.0
    payload_mass: float = 0.0
    payload_offset: float = 0.0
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

    def __post_init__(self) -> None:
        self._check_numbers()
        self._check_scenario_knobs()
        if not isinstance(self.reward_scales, RewardScales):
            raise TypeError(f"reward_scales must be a RewardScales; got {type(self.reward_scales).__name__}")
        if not isinstance(self.randomization, DomainRandomization):
            raise TypeError(f"randomization must be a DomainRandomization; got {type(self.randomization).__name__}")

    def _check_numbers(self) -> None:
        positive = ("episode_duration", "stand_duration", "gait_period", "base_height", "actuator_kp", "torque_limit")
        positive += ("push_duration", "push_interval")
        non_negative = ("step_height", "step_length", "max_foot_offset", "actuator_kv", "reset_noise_scale")
        non_negative += ("handover_fraction", "stance_depth")
        non_negative += ("push_force", "payload_mass", "payload_offset", "terrain_amplitude", "imu_noise")
        non_negative += ("gyro_noise", "imu_bias_drift", "imu_latency")
        for name in positive + non_negative:
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and math.isfinite(value)
            ok = ok and (value > 0 if name in positive else value >= 0)
            if not ok:
                bound = "> 0" if name in positive else ">= 0"
                raise ValueError(f"{name} must be a finite number {bound}; got {value!r}")
        if not isinstance(self.frame_skip, int) or not 1 <= self.frame_skip <= 50:
            raise ValueError(f"frame_skip must be an integer in [1, 50]; got {self.frame_skip!r}")
        if not 0 < self.max_tilt < 90:
            raise ValueError(f"max_tilt must be in (0, 90) deg; got {self.max_tilt!r}")
        if not 0 <= self.min_height < self.max_height:
            raise ValueError(f"need 0 <= min_height < max_height; got {self.min_height!r}, {self.max_height!r}")

    def _check_scenario_knobs(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {self.scenario!r}; allowed: {sorted(SCENARIOS)}")
        if self.base_policy not in BASE_POLICIES:
            raise ValueError(f"base_policy must be one of {BASE_POLICIES}; got {self.base_policy!r}")
        if not (isinstance(self.yaw_rate, (int, float)) and abs(self.yaw_rate) <= MAX_YAW_RATE):
            raise ValueError(f"yaw_rate must be in [-{MAX_YAW_RATE}, {MAX_YAW_RATE}] rad/s; got {self.yaw_rate!r}")
        if not (isinstance(self.slope_deg, (int, float)) and abs(self.slope_deg) <= MAX_SLOPE_DEG):
            raise ValueError(f"slope_deg must be in [-{MAX_SLOPE_DEG}, {MAX_SLOPE_DEG}]; got {self.slope_deg!r}")
        if self.terrain_amplitude > MAX_TERRAIN_AMPLITUDE:
            raise ValueError(
                f"terrain_amplitude must be in [0, {MAX_TERRAIN_AMPLITUDE}] m; got {self.terrain_amplitude!r}"
            )
        if self.push_duration > self.push_interval:
            raise ValueError(f"push_duration {self.push_duration} must not exceed push_interval {self.push_interval}")
        if self.friction is not None:
            _check_range("friction", self.friction, positive=True)
        if not isinstance(self.domain_randomization, bool):
            raise ValueError(f"domain_randomization must be True or False; got {self.domain_randomization!r}")

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> QuadTrotConfig:
        """Build a config from ``gymnasium.make`` keyword arguments, with clear errors.

        ``scenario`` fills in its preset first, then explicit kwargs override it; ``reward_scales``
        and ``randomization`` also take a dict of the fields to change; ``forward_speed`` derives
        ``gait_period`` and ``step_length`` (giving them too is an error).
        """
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - allowed)
        if unknown:
            raise TypeError(f"unknown QuadTrot-v0 argument(s) {unknown}; allowed: {sorted(allowed)}")
        scenario = kwargs.get("scenario", "flat")
        if scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {scenario!r}; allowed: {sorted(SCENARIOS)}")
        kwargs = {**SCENARIOS[scenario], **kwargs}
        if isinstance(kwargs.get("friction"), list):
            kwargs["friction"] = tuple(kwargs["friction"])
        kwargs["reward_scales"] = _nested(RewardScales, "reward term", kwargs.get("reward_scales"))
        kwargs["randomization"] = _nested(DomainRandomization, "randomization range", kwargs.get("randomization"))
        if kwargs.get("forward_speed") is not None:
            clash = sorted({"gait_period", "step_length"} & set(kwargs))
            if clash:
                raise ValueError(f"forward_speed derives {clash}; give one or the other")
            kwargs["gait_period"], kwargs["step_length"] = gait_for_speed(float(kwargs["forward_speed"]))
            kwargs.setdefault("stance_depth", stance_depth_for_period(kwargs["gait_period"]))
        return cls(**kwargs)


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
    value = {k: tuple(v) if isinstance(v, list) else v for k, v in value.items()}
    return replace(cls(), **value)
