"""The paper's PI attitude controller (SPEC §5-6), as a reference policy in the env's action space.

The paper's loop, every control step:

1. IMU roll/pitch (from the observation's gravity vector) → error ``e = -(roll, pitch)``.
2. PI → a corrective rotation ``R_c = Rx(u_roll)·Ry(u_pitch)``.
3. Leg-vector method (SPEC §5): with feet on the ground the foot positions seen from the body are
   ``R^T·p_level``; commanding ``R_c^T·p_plan`` turns the body by ``R_c``. The compensation per leg
   is ``Δp = R_c^T·p_plan - p_plan``, added to the planned foot positions by the env.

That is :meth:`PIConfig.paper` (compensation on all four feet, nothing else). On a real trot, where
each diagonal pair spends 0.9 s alone on the ground, it is not enough, and the defaults add what the
physics needs (each addition is a field, so each can be switched off and measured):

* **CoM over the support diagonal** (``sway``): two point feet cannot hold any moment about the line
  joining them, so the body weaves ±3 cm so that the zero-moment point stays on each support
  diagonal (:mod:`controllers.balance`, from MuJoCo's inverse dynamics of the planned motion).
* **Per-leg compensation** (``per_leg``): the PI's rotation is applied to the stance legs as the change
  since each foot's touch-down (a foot lands where the level body puts it; later corrections turn the
  body about all its stance feet together). The paper's form, one rotation for all four feet, also
  turns the swing feet with the body: the standing correction of a few degrees then pushes the hind
  swing foot into the floor, and the robot shuffles on three feet.
* **Swing feet in the level frame**: a swing foot follows its plan in the gravity-aligned frame of
  the IMU (``R_imu^T·p``), blended from where it lifted off over the first half of the swing, so it
  clears the floor by the planned height whatever the body's tilt.
* **Catching a fall** (``catch_gain``): between touch-downs the robot is an inverted pendulum on the
  support line (time constant ~0.2 s, nothing to push against); the PI keeps the body level while the
  legs lean, and a leaning robot must step into its fall. Beyond ``catch_deadband`` of lean the swing
  feet turn with the stance legs' lean, so the foot on the falling side lands early, as a rigid
  robot's would.
* **Heading** (not in the paper, which leaves yaw uncontrolled and so drifts): a PI on the IMU heading
  error gives a yaw-rate command ``ω``; the feet then carry a turning stride, ``Δp +=
  σ_i(t)·ω·Ts·(ẑ × p_nominal)`` with ``σ_i`` the foot's place in its stride (−½…½).

Gains (``kp = 1``, ``ki = 40`` 1/s on roll, pitch ×0.3): the leg-vector correction turns the body
within a control step, so the loop is delay-limited; the pitch loop, with its long fore-aft lever
arms, has the smaller margin. ``ki = 60`` levels the flat run as well but tips over with 4 ms of
IMU latency, and every setting without the pitch scale breaks the trot (``benchmarks/tune_pi.py``). The integral term is accumulated in output units (``I += ki·e·dt``)
so a gain change never makes the output jump. ``stand_gain_scale`` scales both gains during the
stand-up; it was 0.3 for the shuffling gait of earlier versions and is 1 now (at 0.3 the stand-up
tilts more). See ``benchmarks/tune_pi.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import gymnasium as gym
import numpy as np

from controllers.balance import SwayPlan, plan_sway
from controllers.common import as_batch
from quadtrot_env import constants as C
from quadtrot_env.gait import turn_directions, turning_stride
from quadtrot_env.layout import slices
from quadtrot_env.observation import OBS_SLICES
from quadtrot_env.rotations import gravity_to_roll_pitch, turn_back

STATE_FIELDS: dict[str, int] = {
    "integral": 2,  # roll, pitch integral terms (rad, output units)
    "heading_integral": 1,  # yaw-rate integral term (rad/s)
    "time": 1,  # episode time of the observation (s)
    "touchdown": 2 * C.N_LEGS,  # per leg: the PI output minus the IMU tilt at its last touch-down (rad)
    "liftoff": 3 * C.N_LEGS,  # per leg: its compensation (m) when it last lifted off
    "in_air": C.N_LEGS,  # per leg: 1 while the plan has it in the air
}
"""Columns of the controller state (SB3 ``state``), by name."""
STATE = slices(STATE_FIELDS)
STATE_SIZE = sum(STATE_FIELDS.values())


@dataclass(frozen=True)
class PIConfig:
    """Gains and features of :class:`PIAttitudeController` (angles in rad, rates in rad/s)."""

    kp: float = 1.0
    ki: float = 40.0
    max_correction: float = 0.17
    stand_gain_scale: float = 1.0
    pitch_gain_scale: float = 0.3
    heading_kp: float = 1.0
    heading_ki: float = 0.3
    max_yaw_rate: float = 0.3
    heading_control: bool = True
    sway: bool = True
    per_leg: bool = True
    catch_gain: float = 1.0
    catch_deadband: float = 0.08

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "bool":
                if not isinstance(value, bool):
                    raise ValueError(f"PIConfig.{f.name} must be True or False; got {value!r}")
            elif isinstance(value, bool) or not (np.isfinite(value) and value >= 0):
                raise ValueError(f"PIConfig.{f.name} must be a finite number >= 0; got {value!r}")

    @classmethod
    def paper(cls) -> PIConfig:
        """The paper's plain loop: the PI rotation on all four feet, no heading, sway or catch."""
        return cls(heading_control=False, sway=False, per_leg=False, catch_gain=0.0)


_SWAY_CACHE: dict[tuple, SwayPlan] = {}


def _nominal_sway(env: object) -> SwayPlan:
    """The env's :func:`~controllers.balance.plan_sway`, for its nominal robot (``nominal_model()``:
    no payload or trunk randomisation); cached per model file and gait, since it takes a few tenths
    of a second."""
    key = (str(env.model_path), env.gait, env.nominal_feet.tobytes(), env.config.base_height)
    if key not in _SWAY_CACHE:
        model = env.nominal_model()
        _SWAY_CACHE[key] = plan_sway(model, env.kinematics, env.gait, env.nominal_feet, env.config.base_height)
    return _SWAY_CACHE[key]


def _blend(x: np.ndarray) -> np.ndarray:
    """Quintic blend 0 → 1 on ``[0, 1]`` (zero slope and curvature at both ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x * x)


class PIAttitudeController:
    """Reference policy: the paper's PI attitude loop plus the additions a real trot needs.

    Args:
        env: a ``QuadTrot-v0`` env (wrapped or not), its native vector env, or anything with their
            ``dt``, ``gait``, ``planner``, ``nominal_feet``, ``kinematics``, ``config``, ``model_path``
            and ``nominal_model()`` (:class:`quadtrot_env.pipeline.TrotSetup`); read once.
        config: gains and features (:meth:`PIConfig.paper` for the paper's plain loop).

    ``predict(obs, state, episode_start)`` follows SB3: ``obs`` is one observation or ``(n, obs)``;
    ``state`` is ``(n, STATE_SIZE)`` (columns :data:`STATE`) or ``None``; rows where
    ``episode_start`` is True start afresh. Returns ``(action, state)``. Called with ``state=None``
    the controller keeps the state itself (one env, or one batch of a fixed size), so a plain
    ``a, _ = pi.predict(obs)`` loop behaves like one that passes the state back; it starts afresh
    when ``episode_start`` says so or when an observation's stand-up progress is 0 (a reset).
    """

    def __init__(self, env: gym.Env, config: PIConfig | None = None) -> None:
        core = env.unwrapped
        self.config = config or PIConfig()
        space = getattr(env, "single_observation_space", env.observation_space)  # a vector env's: one robot's
        self.obs_size = int(np.prod(space.shape))
        self.dt = float(core.dt)
        self.gait = core.gait
        self.planner = core.planner
        self.nominal = np.asarray(core.nominal_feet, dtype=np.float64)
        self.max_offset = float(core.config.max_foot_offset)
        self.stand_duration = float(core.config.stand_duration)
        self._turn_dir = turn_directions(self.nominal)  # ẑ × p_nominal, (4, 3)
        self.sway = _nominal_sway(core) if self.config.sway else SwayPlan.zero(self.gait.period)
        self._state: np.ndarray | None = None
        self._tables = self._step_tables()

    def _step_tables(self) -> dict[str, np.ndarray] | None:
        """Everything that depends only on time, at every control step of the stand-up and of one
        gait period (the plan is periodic): planned feet minus the sway, the sway, the swing flags,
        the airborne progress and the stride fraction. ``None`` when the stand-up or the period is
        not a whole number of steps (then they are computed each call)."""
        stand, period = self.stand_duration / self.dt, self.gait.period / self.dt
        if abs(stand - round(stand)) > 1e-9 or abs(period - round(period)) > 1e-9:
            return None
        t = np.arange(round(stand) + round(period)) * self.dt
        tables = self._time_terms(t)
        tables["stand_steps"] = np.array(round(stand))
        return tables

    def _time_terms(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The time-only terms at run times ``t`` (see :meth:`_step_tables`)."""
        plan = self.planner.plan(t)
        sway = self.sway.offset(t - self.stand_duration) * _blend(t / self.stand_duration)[:, None]
        feet = plan.position.copy()
        feet[..., :2] -= sway[:, None, :]
        trotting = t >= self.stand_duration
        sigma = np.where(trotting[:, None], self.gait.stride_fraction(np.maximum(t - self.stand_duration, 0.0)), 0.0)
        return {"feet": feet, "sway": sway, "swing": plan.swing, "progress": self._air_progress(t), "sigma": sigma}

    def _at(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The time-only terms at run times ``t``, from the tables when there are tables."""
        tab = self._tables
        if tab is None:
            return self._time_terms(t)
        step = np.rint(t / self.dt).astype(np.intp)
        n_stand = int(tab["stand_steps"])
        k = np.where(step < n_stand, step, n_stand + (step - n_stand) % (len(tab["feet"]) - n_stand))
        return {name: tab[name][k] for name in ("feet", "sway", "swing", "progress", "sigma")}

    state_size = STATE_SIZE
    """Columns of this controller's state (a subclass appends its own after :data:`STATE`)."""

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.state_size))

    def reset(self) -> None:
        """Forget the internal state (used when ``predict`` is called with ``state=None``)."""
        self._state = None

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        obs, single = as_batch(observation, self.obs_size)
        n = len(obs)
        internal = state is None
        if internal:
            state = self._state if self._state is not None and len(self._state) == n else self.initial_state(n)
            fresh = obs[:, OBS_SLICES["stand_progress"]][:, 0] == 0.0
        else:
            state = np.array(state, dtype=np.float64).reshape(n, self.state_size)
            fresh = np.zeros(n, dtype=bool)
        if episode_start is not None:
            fresh |= np.asarray(episode_start, dtype=bool).reshape(n)
        state[fresh] = 0.0
        actions, state = self._step(obs, state)
        if internal:
            self._state = state
        actions = actions.astype(np.float32)
        return (actions[0] if single else actions), state

    # --- one control step for a batch ------------------------------------------------------

    def _step(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(obs)
        offset = self._offsets(obs, state)
        actions = np.clip(offset.reshape(n, C.N_JOINTS) / self.max_offset, -1.0, 1.0)
        return actions, state

    def _offsets(self, obs: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Foot offsets ``(n, 4, 3)`` (m, base frame) of this step; updates ``state``."""
        cfg = self.config
        t_obs = state[:, STATE["time"]][:, 0]
        t = t_obs + self.dt  # the env applies this action's foot targets at the end of the step
        standing = t_obs < self.stand_duration
        tilt = gravity_to_roll_pitch(obs[:, OBS_SLICES["gravity"]])  # (n, 2)
        u = self._attitude_pi(tilt, standing, state)

        now = self._at(t)
        feet = now["feet"]  # (n, 4, 3) planned feet minus the sway, base frame
        if cfg.per_leg:
            comp = self._per_leg_compensation(feet, now["swing"], now["progress"], u, tilt, state)
        else:
            comp = turn_back(u[:, None, 0], u[:, None, 1], feet) - feet  # the paper's R_c^T p - p
        offset = comp
        offset[..., :2] -= now["sway"][:, None, :]
        if cfg.heading_control:
            offset += self._turning_stride(obs, now["sigma"], standing, state)
        state[:, STATE["time"]] = t[:, None]
        return offset

    def _attitude_pi(self, tilt: np.ndarray, standing: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The PI output ``u = (roll, pitch)`` (rad); updates the integral in ``state``."""
        cfg = self.config
        error = -tilt
        scale = np.where(standing, cfg.stand_gain_scale, 1.0)[:, None]
        gains = np.array([1.0, cfg.pitch_gain_scale])
        integral = state[:, STATE["integral"]] + cfg.ki * gains * scale * error * self.dt
        if not cfg.per_leg:  # the paper's loop: one rotation for every foot, clamped
            integral = np.clip(integral, -cfg.max_correction, cfg.max_correction)
        state[:, STATE["integral"]] = integral
        u = cfg.kp * gains * scale * error + integral
        return u if cfg.per_leg else np.clip(u, -cfg.max_correction, cfg.max_correction)

    def _per_leg_compensation(
        self,
        feet: np.ndarray,
        in_air: np.ndarray,
        progress: np.ndarray,
        u: np.ndarray,
        tilt: np.ndarray,
        state: np.ndarray,
    ) -> np.ndarray:
        """Compensation ``(n, 4, 3)``: stance legs turn by the PI's change since their touch-down;
        swing legs move from their lift-off offset to the level frame (plus the catch)."""
        cfg, n = self.config, len(feet)
        was_in_air = state[:, STATE["in_air"]] > 0.5
        touchdown = state[:, STATE["touchdown"]].reshape(n, C.N_LEGS, 2)
        liftoff = state[:, STATE["liftoff"]].reshape(n, C.N_LEGS, 3)
        landed = was_in_air & ~in_air
        touchdown[landed] = np.broadcast_to((u - tilt)[:, None, :], (n, C.N_LEGS, 2))[landed]
        lean = np.clip(u[:, None, :] - touchdown, -cfg.max_correction, cfg.max_correction)  # (n, 4, 2)
        stance_comp = turn_back(lean[..., 0], lean[..., 1], feet) - feet
        lifted = ~was_in_air & in_air
        liftoff[lifted] = stance_comp[lifted]

        level = turn_back(tilt[:, None, 0], tilt[:, None, 1], feet) - feet
        if cfg.catch_gain > 0:
            level += self._catch(feet, in_air, lean)
        b = _blend(2.0 * progress)[..., None]  # progress: 0 → 1 over the airborne time
        swing_comp = (1.0 - b) * liftoff + b * level
        state[:, STATE["touchdown"]] = touchdown.reshape(n, -1)
        state[:, STATE["liftoff"]] = liftoff.reshape(n, -1)
        state[:, STATE["in_air"]] = in_air
        return np.where(in_air[..., None], swing_comp, stance_comp)

    def _catch(self, feet: np.ndarray, in_air: np.ndarray, lean: np.ndarray) -> np.ndarray:
        """Swing feet turned with the stance legs' mean lean beyond the deadband, ``(n, 4, 3)``."""
        cfg = self.config
        stance = (~in_air)[..., None]
        count = np.maximum(stance.sum(axis=1), 1)
        mean = (lean * stance).sum(axis=1) / count  # (n, 2)
        size = np.hypot(mean[:, 0], mean[:, 1])
        gain = cfg.catch_gain * np.maximum(size - cfg.catch_deadband, 0.0) / np.maximum(size, 1e-12)
        turned = turn_back((gain * mean[:, 0])[:, None], (gain * mean[:, 1])[:, None], feet) - feet
        out = np.zeros_like(feet)
        out[..., 2] = np.minimum(turned[..., 2], 0.0)  # only the falling side's foot goes down
        return out

    def _air_progress(self, t: np.ndarray) -> np.ndarray:
        """Fraction of the airborne time elapsed per leg, ``(n, 4)`` (0 on the ground)."""
        g = self.gait
        since_liftoff = g.leg_time(t - self.stand_duration) - g.handover
        return np.clip(since_liftoff / g.air_duration, 0.0, 1.0)

    def _turning_stride(
        self, obs: np.ndarray, sigma: np.ndarray, standing: np.ndarray, state: np.ndarray
    ) -> np.ndarray:
        """Heading PI → yaw rate → turning stride ``(n, 4, 3)``; updates the heading integral."""
        cfg = self.config
        error = -obs[:, OBS_SLICES["heading_error"]][:, 0]
        integral = np.clip(
            state[:, STATE["heading_integral"]][:, 0] + cfg.heading_ki * error * self.dt,
            -cfg.max_yaw_rate,
            cfg.max_yaw_rate,
        )
        state[:, STATE["heading_integral"]] = integral[:, None]
        rate = np.clip(cfg.heading_kp * error + integral, -cfg.max_yaw_rate, cfg.max_yaw_rate)
        rate = np.where(standing, 0.0, rate)
        return turning_stride(sigma, rate, self.gait.swing_duration, self._turn_dir)


def with_gains(config: PIConfig, **changes: float) -> PIConfig:
    """A copy of ``config`` with some fields changed (for sweeps)."""
    return replace(config, **changes)
