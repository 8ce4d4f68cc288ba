"""Foot placement on top of the PI reference: the third step of the classical ladder.

:class:`FootPlacementPI` is :class:`~controllers.pi_attitude.PIAttitudeController` plus velocity
feedback through the feet, feet that follow the slope, and a push recovery, using only what a real
robot measures: the IMU (gravity direction, gyro), joint encoders, foot contacts and the command in
the observation. It never reads the simulator's base state. Everything is in the PI's action space:
foot offsets of at most ``max_foot_offset`` per axis, clipped.

**Leg odometry** (:mod:`quadtrot_env.odometry`, ``velocity_filter``, ``ramp_periods``, ``max_accel``).
The base velocity comes from the stance legs, ``v = -mean(J(q)·q̇ + ω × p)`` over the feet both in
contact and fully loaded by the plan, levelled by the IMU, turned onto the commanded heading and
and low-passed (``velocity_filter``). The error is taken against the *planned* body velocity, the
command plus the sway plan's own weave, so the deliberate sway is not read as a tracking error, and
it fades in over the first ``ramp_periods`` gait periods of the trot, while the body speeds up from
standing. The controller's own stride starts at zero and blends up to the command over
``|v_cmd| / max_accel`` (a full-speed stride from standing makes a fast trot stumble). The blend is
a sweep speed, ``-(1 - a(t))·v_cmd``: every foot on the ground moves by it each step from where it
stands (the feet down at the first step of trot from where the stand-up left them; all at one speed,
so the two pairs never pull against each other in a handover), and a swing foot lands where that
speed centres its next stance.

**Stride correction** (``stride_kp``, ``stride_ki``, ``max_stride_correction``, ``gain_period``).
Stance feet sweep at the command plus ``Δv = kp·e + ∫ki·e dt`` (``e`` planned minus measured
velocity, clipped), as the linear stride ``σ·Δv·(Ts + τ)`` (:func:`~quadtrot_env.gait.linear_stride`),
each leg's ``Δv`` latched at its touch-down (a stance foot's sweep is never changed under it) and
blended in over its swing. A foot that slips, or a slope that takes away progress, is made up by
sweeping faster. The gains hold for periods up to ``gain_period`` and shrink as
``(gain_period / T0)²`` on slower trots, whose stance-leg estimate swings with the sway.

**Raibert placement** (``raibert_gain``, ``max_placement``, ``placement_window``). The plan
already lands each foot at stance time × command / 2; the controller moves that landing by
``k·(v̄ - v_plan)``, clipped, blended in over the swing and held through the stance (a foot on the
ground stays where it landed), so a push that speeds the body up makes the next feet land further
out and catch it. As in Raibert's hopper, ``v̄ - v_plan`` is the velocity error averaged over the
last stride (``placement_window`` gait periods; 0: the low-passed error of the stride correction):
a mean over whole periods passes none of the trot's own sway and bob, which the low-pass lets
through, and a landing target that swings with them moves the foot sideways as it touches down.
The stance-time term stays on the command: on a position-controlled trot the stride, not the landing
point, sets the speed.

**Terrain** (``terrain``, ``terrain_filter``, ``terrain_deadband``). The ground's slope comes from
the feet on it (:mod:`controllers.terrain`: a least-squares plane through the stance feet, levelled
by the IMU, forgetting over ``terrain_filter``, less a deadband so that flat ground reads flat),
and every planned foot height is sheared onto it, ``Δz = s·(x, y)``. The body then stays level with
its feet under its hips, uphill and down; the leg-vector method alone would level the body by
turning the legs about the base and leave the support uphill of the centre of mass.

**Push recovery** (``recovery``, :mod:`controllers.push_recovery`). On slow trots a detector (IMU
tilt and leg odometry) starts, for a while after a push, a brace of lifting feet, a lower lean
limit, a wider stance, quicker steps and a softer integral. The recovery decides each step once, at
its start (:meth:`~controllers.push_recovery.PushRecovery.update`); the placement takes its stance
widening and its quick trot's loaded feet, the PI its lean limit, integral gain and braced feet
through its hooks, and a braced foot's offset is held where it is.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from controllers import terrain
from controllers.pi_attitude import PI_STATE, PIAttitudeController, PIConfig, _blend
from controllers.push_recovery import RECOVERY_STATE, PushRecovery, PushRecoveryConfig, RecoveryStatus, RecoveryStep
from controllers.state import StateLayout
from quadtrot_env import constants as C
from quadtrot_env.gait import TrotGait
from quadtrot_env.observation import OBS_SLICES
from quadtrot_env.odometry import contact_mean, foot_velocities, heading_frame
from quadtrot_env.rotations import gravity_to_roll_pitch
from quadtrot_env.validation import Bound, check_fields, check_flags

PLACEMENT_STATE = StateLayout(
    {
        "velocity": (2,),  # filtered leg-odometry velocity along the commanded heading (m/s)
        "stride_integral": (2,),  # integral term of the stride correction (m/s)
        "stride_hold": (C.N_LEGS, 2),  # per leg: the stride correction it landed with, held in stance (m/s)
        "ramp_offset": (C.N_LEGS, 2),  # per leg: its offset from the plan by the stride's ramp-up (m)
        "ramp_liftoff": (C.N_LEGS, 2),  # per leg: that offset at its last lift-off (m)
        "placement": (C.N_LEGS, 2),  # per leg: the placement offset of the last step (m, x y)
        "hold": (C.N_LEGS, 2),  # per leg: the placement it landed with, held in stance (m)
        "terrain": (terrain.STATE_SIZE,),  # running plane fit of the stance feet (m²)
    }
)
"""The velocity feedback's and the slope's per-robot state, by name (after the PI's)."""

PLACEMENT_BOUNDS: dict[str, Bound] = {
    "velocity_filter": Bound(0.0, 100.0, "s", open_low=True),
    "placement_window": Bound(0.0, 10.0),
    "stride_kp": Bound(0.0, 100.0),
    "stride_ki": Bound(0.0, 1000.0, "1/s"),
    "gain_period": Bound(0.0, 100.0, "s"),
    "max_stride_correction": Bound(0.0, 100.0, "m/s"),
    "raibert_gain": Bound(0.0, 100.0, "s"),
    "max_placement": Bound(0.0, 1.0, "m"),
    "ramp_periods": Bound(0.0, 1000.0),
    "max_accel": Bound(0.0, 1000.0, "m/s²"),
    "terrain_filter": Bound(0.0, 100.0, "s", open_low=True),
    "terrain_deadband": Bound(0.0, 1.0),
}
"""Allowed values of :class:`FootPlacementConfig`'s numeric fields."""
PLACEMENT_FLAGS = ("terrain",)


@dataclass(frozen=True)
class FootPlacementConfig:
    """Gains of :class:`FootPlacementPI` (velocities in m/s, times in s, lengths in m; module doc).

    ``pi`` is the attitude controller underneath (the reference's defaults), ``recovery`` the push
    recovery (:class:`~controllers.push_recovery.PushRecoveryConfig`); :meth:`from_dict` builds one
    from nested changes, e.g. ``{"recovery": {"quick_steps": 3}}``."""

    pi: PIConfig = field(default_factory=PIConfig)
    velocity_filter: float = 0.15
    stride_kp: float = 0.2
    stride_ki: float = 1.0
    gain_period: float = 0.6
    max_stride_correction: float = 0.3
    raibert_gain: float = 0.05
    max_placement: float = 0.03
    placement_window: float = 1.0
    ramp_periods: float = 1.0
    max_accel: float = 1.0
    terrain: bool = True
    terrain_filter: float = 0.5
    terrain_deadband: float = 0.02
    recovery: PushRecoveryConfig = field(default_factory=PushRecoveryConfig)

    def __post_init__(self) -> None:
        for name, kind in (("pi", PIConfig), ("recovery", PushRecoveryConfig)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(
                    f"FootPlacementConfig.{name} must be a {kind.__name__}; got {type(getattr(self, name)).__name__}"
                )
        check_fields(self, "FootPlacementConfig.", PLACEMENT_BOUNDS)
        check_flags(self, "FootPlacementConfig.", PLACEMENT_FLAGS)
        if self.recovery.lean_limit > self.pi.max_correction:
            raise ValueError(
                f"FootPlacementConfig.recovery.lean_limit must be in [0, pi.max_correction = "
                f"{self.pi.max_correction}]; got {self.recovery.lean_limit!r}"
            )

    @classmethod
    def from_dict(cls, changes: Mapping[str, Any]) -> FootPlacementConfig:
        """The defaults with ``changes``: field values, and for ``pi`` and ``recovery`` dicts of their
        own fields (as a JSON ``--config`` or a variant of ``benchmarks/variants.json`` gives them)."""
        nested = {"pi": PIConfig, "recovery": PushRecoveryConfig}
        kwargs = {k: nested[k](**v) if k in nested and isinstance(v, Mapping) else v for k, v in changes.items()}
        return cls(**kwargs)


class FootPlacementPI(PIAttitudeController):
    """The PI reference plus leg-odometry velocity feedback through stride and foot placement, foot
    heights that follow the slope felt by the stance feet, and push recovery.

    Args:
        env: as for :class:`~controllers.pi_attitude.PIAttitudeController`.
        config: gains (:class:`FootPlacementConfig`).

    ``predict`` follows SB3 like the PI's; the state's fields (:attr:`layout`) are the PI's, then
    :data:`PLACEMENT_STATE`, then the recovery's (:data:`~controllers.push_recovery.RECOVERY_STATE`),
    then, with ``placement_window > 0``, the stride average's ring of velocity-error samples
    (``error_window``, :attr:`window_steps` × 2) and their count (``error_samples``).
    :meth:`recovery_status` reads the push recovery of a state.
    """

    layout = PI_STATE + PLACEMENT_STATE + RECOVERY_STATE
    state_size = layout.size

    def __init__(self, env: gym.Env, config: FootPlacementConfig | None = None) -> None:
        self.placement_config = config or FootPlacementConfig()
        super().__init__(env, self.placement_config.pi)
        self.kinematics = env.unwrapped.kinematics
        self.stance_duration_s = float(self.gait.stance_duration)
        # Gentler on slow trots, whose stance-leg estimate swings with the sway (see the module doc).
        cfg = self.placement_config
        scale = min(1.0, cfg.gain_period / self.gait.period) ** 2
        self._stride_kp, self._stride_ki = cfg.stride_kp * scale, cfg.stride_ki * scale
        self.window_steps = round(cfg.placement_window * self.gait.period / self.dt)
        if self.window_steps:  # the stride average's samples, a ring per robot, after the class's fields
            self.layout = type(self).layout + StateLayout({"error_window": (self.window_steps, 2), "error_samples": ()})
            self.state_size = self.layout.size
        self.recovery = PushRecovery(cfg.recovery, self)

    def recovery_status(self, state: np.ndarray) -> RecoveryStatus:
        """The push recovery of each robot of ``state`` after its last step."""
        return self.recovery.status(np.asarray(state, dtype=np.float64).reshape(-1, self.state_size))

    def _offsets(self, obs: np.ndarray, state: np.ndarray) -> np.ndarray:
        t = self.layout.get(state, "time") + self.dt  # the step the action is for
        was_in_air = self.layout.get(state, "in_air")
        legs = {**self._legs(obs), "sway_rate": self._sway_rate(t - self.dt)}  # the plan's weave, m/s
        step = self.recovery.update(obs, state, t, legs)  # this step's push recovery, decided once
        now = step.now
        extra = self._placement_offsets(obs, state, t, was_in_air, step, legs)
        offset = super()._offsets(obs, state, now)  # its hooks read the recovery's decision
        extra[..., :2] = np.where(step.braced[..., None], 0.0, extra[..., :2])  # a braced foot stays where it is
        offset = self.recovery.fade_release(state, offset + extra, step)
        return offset + now["shift"]  # the quick trot's feet against the env's plan (0 off it)

    # --- the PI's hooks: this step's push recovery, as update() left it in the state --------------

    def _lean_limit(self, state: np.ndarray) -> np.ndarray:
        return self.recovery.lean_limit(state)

    def _integral_gain(self, state: np.ndarray) -> np.ndarray:
        return self.recovery.integral_gain(state)

    def _kept_down(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        return self.recovery.kept_down(state)

    # --- velocity feedback and slope ------------------------------------------------------------

    def _placement_offsets(
        self,
        obs: np.ndarray,
        state: np.ndarray,
        t: np.ndarray,
        was_in_air: np.ndarray,
        step: RecoveryStep,
        legs: dict[str, np.ndarray],
    ) -> np.ndarray:
        """Stride correction plus Raibert placement (and the slope's shear), ``(n, 4, 3)``, with
        ``step`` this step's push recovery (its time-only terms, its widening, its quick trot) and
        ``legs`` its :meth:`_legs` and planned sway velocity; updates ``state``."""
        cfg, layout, now = self.placement_config, self.layout, step.now
        trot_time = t - self.dt - self.stand_duration
        trotting = trot_time >= 0
        ramp = _blend(trot_time / max(cfg.ramp_periods * self.gait.period, 1e-9))[:, None]
        command = obs[:, OBS_SLICES["command"]][:, :2]
        accel_time = np.maximum(np.linalg.norm(command, axis=-1) / max(cfg.max_accel, 1e-9), 1e-9)
        accel = _blend(trot_time / accel_time)[:, None]
        legs = {**legs, "contact": self._feet_down(obs, t, step.on_quick_trot)}
        lowpass, sample, valid = self._velocity_error(obs, state, accel * command, trotting, legs)
        error = ramp * lowpass  # (n, 2), planned - measured
        integral = layout.get(state, "stride_integral") + self._stride_ki * error * self.dt
        limit = cfg.max_stride_correction
        integral = np.where(trotting[:, None], np.clip(integral, -limit, limit), 0.0)
        layout.set(state, "stride_integral", integral)
        correction = np.clip(self._stride_kp * error + integral, -limit, limit)
        per_leg = self._latched(state, correction, now["swing"], now["progress"], was_in_air)
        offset = np.zeros((len(obs), C.N_LEGS, 3))
        offset[..., :2] = now["sigma"][..., None] * per_leg * self.stance_duration_s  # σ·Δv·(Ts + τ) per leg
        ramp_sweep = -(1.0 - accel) * command
        offset[..., :2] += self._stride_ramp(state, ramp_sweep, now["swing"], now["progress"], was_in_air, trotting)
        stride_mean = ramp * self._stride_average(state, sample, valid, trotting) if self.window_steps else error
        offset[..., :2] += self._placement(
            state, -stride_mean, step.widening, now["swing"], now["progress"], was_in_air, trotting
        )
        if cfg.terrain:
            offset[..., 2] += self._terrain_shear(state, now["feet"], legs)
        return offset

    def _legs(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """What this step's odometry, push detector and slope estimate read, computed once: joint
        angles ``q (n, 4, 3)``, the feet by forward kinematics ``(n, 4, 3)`` (m, {B}), the IMU's
        roll and pitch ``(n, 2)`` and each foot's odometry (:func:`~quadtrot_env.odometry.foot_velocities`,
        ``(n, 4, 3)``, m/s, {B})."""
        n = len(obs)
        q = obs[:, OBS_SLICES["joint_pos"]].reshape(n, C.N_LEGS, 3)
        qd = obs[:, OBS_SLICES["joint_vel"]].reshape(n, C.N_LEGS, 3)
        feet = self.kinematics.foot_positions(q)
        gyro, gravity = obs[:, OBS_SLICES["gyro"]], obs[:, OBS_SLICES["gravity"]]
        return {
            "q": q,
            "feet": feet,
            "tilt": gravity_to_roll_pitch(gravity),
            "foot_velocity": foot_velocities(self.kinematics, q, qd, gyro, gravity, feet=feet),
        }

    def _terrain_shear(self, state: np.ndarray, feet: np.ndarray, legs: dict[str, np.ndarray]) -> np.ndarray:
        """Planned ``feet`` heights moved onto the estimated ground plane, ``(n, 4)`` (m); updates the fit."""
        alpha = self.dt / self.placement_config.terrain_filter
        fit = terrain.update_fit(self.layout.get(state, "terrain"), legs["feet"], legs["tilt"], legs["contact"], alpha)
        self.layout.set(state, "terrain", fit)
        slope = terrain.shrink(terrain.gradient(fit), self.placement_config.terrain_deadband)
        return slope[:, None, 0] * feet[..., 0] + slope[:, None, 1] * feet[..., 1]

    def _latched(
        self,
        state: np.ndarray,
        correction: np.ndarray,
        in_air: np.ndarray,
        progress: np.ndarray,
        was_in_air: np.ndarray,
    ) -> np.ndarray:
        """Each leg's stride correction ``(n, 4, 2)`` (m/s): a stance leg keeps the one it landed
        with (changing a stance foot's sweep would drag it over the ground); a swing leg blends
        from it to the current ``correction (n, 2)``."""
        hold = self.layout.get(state, "stride_hold")
        now = np.broadcast_to(correction[:, None, :], hold.shape)
        out = _held_through_stance(hold, was_in_air & ~in_air, now, now, in_air, progress)
        self.layout.set(state, "stride_hold", hold)
        return out

    def _stride_ramp(
        self,
        state: np.ndarray,
        sweep: np.ndarray,
        in_air: np.ndarray,
        progress: np.ndarray,
        was_in_air: np.ndarray,
        trotting: np.ndarray,
    ) -> np.ndarray:
        """Each foot's offset ``(n, 4, 2)`` (m) from the plan while the stride ramps up from
        standing, for stance feet that sweep back ``sweep (n, 2)`` (m/s) faster than planned: a foot
        on the ground moves by ``-sweep·dt`` a step from where it is; a swing foot blends from where
        it lifted off to ``sweep·Tst/2``, the landing that centres its next stance (``Tst`` the
        stance time). Updates ``state``."""
        layout = self.layout
        off, lift = layout.get(state, "ramp_offset"), layout.get(state, "ramp_liftoff")
        lifted = in_air & ~was_in_air
        lift[lifted] = off[lifted]
        landing = 0.5 * self.stance_duration_s * sweep[:, None, :]
        out = _swing_towards(lift, landing, in_air, progress, off - sweep[:, None, :] * self.dt)
        out = np.where(trotting[:, None, None], out, 0.0)
        layout.set(state, "ramp_offset", out)
        layout.set(state, "ramp_liftoff", np.where(trotting[:, None, None], lift, 0.0))
        return out

    def _velocity_error(
        self,
        obs: np.ndarray,
        state: np.ndarray,
        command: np.ndarray,
        trotting: np.ndarray,
        legs: dict[str, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned (``command`` plus the sway's weave, ``legs["sway_rate"]``) minus measured body
        velocity along the commanded heading ``(n, 2)`` (m/s), 0 while standing up: with the
        low-passed estimate (which it updates), and with this step's, which is valid ``(n,)`` where
        a foot is fully loaded."""
        v_body, valid = contact_mean(legs["foot_velocity"], legs["contact"])
        measured = heading_frame(v_body, legs["tilt"], obs[:, OBS_SLICES["heading_error"]][:, 0])
        alpha = min(self.dt / self.placement_config.velocity_filter, 1.0)
        velocity = self.layout.get(state, "velocity")
        velocity = np.where(valid[:, None], velocity + alpha * (measured - velocity), velocity)
        self.layout.set(state, "velocity", velocity)
        planned = command + legs["sway_rate"]
        trot = trotting[:, None]
        return np.where(trot, planned - velocity, 0.0), np.where(trot, planned - measured, 0.0), valid

    def _stride_average(
        self, state: np.ndarray, sample: np.ndarray, valid: np.ndarray, trotting: np.ndarray
    ) -> np.ndarray:
        """Mean ``(n, 2)`` (m/s) of the last :attr:`window_steps` velocity-error samples ``(n, 2)`` of each
        trotting robot, from its first step of trot on; a step without a ``valid`` sample (no foot
        fully loaded) repeats the one before. Updates the ring in ``state``."""
        ring, n_ring = self.layout.get(state, "error_window").copy(), self.window_steps
        count = np.where(trotting, self.layout.get(state, "error_samples"), 0.0).astype(np.int64)
        rows = np.arange(len(state))
        held = np.where(count[:, None] > 0, ring[rows, (count - 1) % n_ring], np.nan)
        sample = np.where(valid[:, None], sample, held)
        write = trotting & np.isfinite(sample).all(axis=-1)  # nothing to hold before the first sample
        ring[rows[write], count[write] % n_ring] = sample[write]
        count = count + write
        ring[count == 0] = 0.0
        self.layout.set(state, "error_window", ring)
        self.layout.set(state, "error_samples", count.astype(np.float64))
        filled = np.minimum(count, n_ring)[:, None]
        return ring.sum(axis=1) / np.maximum(filled, 1)  # a ring with no samples is all zeros

    def _feet_down(self, obs: np.ndarray, t: np.ndarray, on_quick_trot: np.ndarray | None) -> np.ndarray:
        """Feet ``(n, 4)`` both sensed in contact and fully loaded by the plan (the quick trot's on
        the robots ``on_quick_trot``), for the action at ``t``."""
        loaded = self._loaded(t - self.dt)
        if on_quick_trot is not None and on_quick_trot.any():
            quick = self._loaded(t - self.dt, self.recovery.quick_planner.gait)
            loaded = np.where(on_quick_trot[:, None], quick, loaded)
        return (obs[:, OBS_SLICES["foot_contact"]] > 0.5) & loaded

    def _loaded(self, t: np.ndarray, gait: TrotGait | None = None) -> np.ndarray:
        """Feet the plan (or ``gait``) has fully on the ground at run time ``t``, ``(n, 4)``: stance
        minus the load-transfer windows, where a foot half-loaded slides (a touching swing foot scuffs)."""
        g = gait or self.gait
        since_switch = g.leg_time(t - self.stand_duration)  # [0, T0): unload, air, load, stance
        return (since_switch >= g.swing_duration + g.handover) | (t < self.stand_duration)[:, None]

    def _sway_rate(self, t: np.ndarray) -> np.ndarray:
        """Velocity ``(n, 2)`` (m/s) of the planned body sway at run time ``t`` (central difference)."""
        h = 0.5 * self.dt
        gait_t = t - self.stand_duration
        return (self.sway.offset(gait_t + h) - self.sway.offset(gait_t - h)) / (2 * h)

    def _placement(
        self,
        state: np.ndarray,
        excess: np.ndarray,
        widening: np.ndarray,
        in_air: np.ndarray,
        progress: np.ndarray,
        was_in_air: np.ndarray,
        trotting: np.ndarray,
    ) -> np.ndarray:
        """Raibert offsets ``(n, 4, 2)`` (m) for a body moving ``excess`` (m/s) faster than planned,
        plus the push recovery's stance ``widening`` ``(n, 4, 2)`` (m)."""
        cfg, layout = self.placement_config, self.layout
        gain = cfg.raibert_gain
        target = np.clip(gain * excess, -cfg.max_placement, cfg.max_placement)  # (n, 2)
        hold = layout.get(state, "hold")
        last = layout.get(state, "placement")
        targets = target[:, None, :] + widening  # (n, 4, 2)
        out = _held_through_stance(hold, was_in_air & ~in_air, last, targets, in_air, progress)
        out = np.where(trotting[:, None, None], out, 0.0)
        layout.set(state, "hold", np.where(trotting[:, None, None], hold, 0.0))
        layout.set(state, "placement", out)
        return out


def _held_through_stance(
    hold: np.ndarray,
    landed: np.ndarray,
    landing: np.ndarray,
    target: np.ndarray,
    in_air: np.ndarray,
    progress: np.ndarray,
) -> np.ndarray:
    """A per-leg value ``(n, 4, 2)`` held through each stance and re-aimed in each swing: where a
    leg has just ``landed`` its ``hold`` (updated in place) becomes ``landing``; a stance leg
    gives its ``hold``, a swing leg blends from it to ``target`` over its swing (quintic in the
    airborne ``progress``, 0 at lift-off → 1 at touch-down)."""
    hold[landed] = landing[landed]
    return _swing_towards(hold, target, in_air, progress, hold)


def _swing_towards(
    start: np.ndarray, target: np.ndarray, in_air: np.ndarray, progress: np.ndarray, on_ground: np.ndarray
) -> np.ndarray:
    """Per leg ``(n, 4, 2)``: a swing leg's value blended from ``start`` to ``target`` (quintic in
    the airborne ``progress``, 0 at lift-off → 1 at touch-down), a leg on the ground's ``on_ground``."""
    b = _blend(progress)[..., None]
    return np.where(in_air[..., None], start + (target - start) * b, on_ground)
