"""The paper's PI attitude controller (SPEC §5-6), as a reference policy in the env's action space.

The paper's loop, every control step:

1. IMU roll/pitch (from the observation's gravity vector) → error ``e = -(roll, pitch)``.
2. PI → a corrective rotation ``R_c = Rx(u_roll)·Ry(u_pitch)``.
3. Leg-vector method (SPEC §5): with feet on the ground the foot positions seen from the body are
   ``R^T·p_level``; commanding ``R_c^T·p_plan`` turns the body by ``R_c``. The compensation per leg
   is ``Δp = R_c^T·p_plan - p_plan``, added to the planned foot positions by the env.

That is :meth:`PIConfig.paper`. On a real trot, where each diagonal pair stands alone for most of
a half period, it is not enough; the defaults add what the physics needs, each a field that can be
switched off (the evidence for each is in ``docs/controllers.md``):

* **CoM over the support diagonal** (``sway``, ``sway_gain``): two point feet hold no moment about
  the line joining them, so the body weaves so that the zero-moment point stays on each support
  diagonal (:mod:`controllers.balance`, from MuJoCo's inverse dynamics of the planned motion); the
  sideways part is commanded at ``sway_gain`` of the plan, a value found by a sweep.
* **Per-leg compensation** (``per_leg``): the PI's rotation acts on the stance legs as the change
  since each foot's touch-down, so a foot lands where the level body puts it and later corrections
  turn the body about all its stance feet together. The paper's one rotation for all four feet
  also turns the swing feet, which then scuff the floor.
* **Swing feet in the level frame**: a swing foot follows its plan in the IMU's gravity-aligned
  frame, blended in from where it lifted off over the first half of the swing, so it clears the
  floor by the planned height whatever the body's tilt.
* **Catching a fall** (``catch_gain``, ``catch_deadband``): between touch-downs the body is an
  inverted pendulum on its support line; beyond the deadband of stance-leg lean the swing feet turn
  with that lean, so the foot on the falling side lands early, as a rigid robot's would.
* **Anti-windup**: the stance legs' lean is clipped at ``max_correction`` (or the lower limit a
  subclass asks for, :meth:`PIAttitudeController._lean_limit`); once it is, the integral stops
  where the lean saturates (back-calculation) instead of winding on after a push.
* **Heading** (not in the paper, which lets yaw drift): a PI on the IMU heading error gives a
  yaw-rate command ``ω``, carried by a turning stride ``Δp += σ_i(t)·ω·Ts·(ẑ × p_nominal)``
  (``σ_i`` the foot's place in its stride, −½…½).
* **Compliance feed-forward** (``compliance``): the joint servos give under load, and on a diagonal
  pair that give turns the body about the vertical at every hand-over. Each foot is commanded back
  along its turning direction by its planned share of the weight times its give, from the
  kinematics, ``actuator_kp`` and the nominal mass (no sensing).
* **Yaw hold** (``yaw_kp``, ``yaw_kd``, ``yaw_hold_period``): the stance legs also turn about the
  vertical by the change since their touch-down of ``-yaw_kp·ψ - yaw_kd·(ω_z - ω_cmd)``, which damps
  the hand-over transients the turning stride is too slow for (no integral: the turning stride holds
  the mean heading). The gains shrink as ``(T0 / yaw_hold_period)²`` on faster trots.

Gains: ``kp``, ``ki`` on roll, pitch at ``pitch_gain_scale`` of them (the pitch loop's long lever
arms leave it the smaller margin); the loop is delay-limited. The integral is accumulated in output
units (``I += ki·e·dt``), so a gain change never makes the output jump; ``stand_gain_scale`` scales
both gains during the stand-up.

A subclass changes the step through three hooks, each a pure read of its own state for this step
(it decides before calling :meth:`PIAttitudeController._offsets`): the stance legs' lean limit
(:meth:`~PIAttitudeController._lean_limit`), the integral gain
(:meth:`~PIAttitudeController._integral_gain`) and lifting legs kept on the ground
(:meth:`~PIAttitudeController._kept_down`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np

from controllers.balance import SwayPlan, plan_sway
from controllers.common import as_batch, checked_episode_start, checked_state
from controllers.env_check import EnvCheck, new_episodes
from controllers.state import StateLayout
from quadtrot_env import constants as C
from quadtrot_env.gait import FootPlanner, TrotGait, turn_directions, turning_stride
from quadtrot_env.observation import OBS_SLICES
from quadtrot_env.rotations import gravity_to_roll_pitch, turn_back, turn_back_yaw
from quadtrot_env.validation import Bound, check_fields, check_flags

PI_STATE = StateLayout(
    {
        "integral": (2,),  # roll, pitch integral terms (rad, output units)
        "heading_integral": (),  # yaw-rate integral term (rad/s)
        "time": (),  # episode time of the observation (s)
        "touchdown": (C.N_LEGS, 2),  # per leg: the PI output minus the IMU tilt at its last touch-down (rad)
        "liftoff": (C.N_LEGS, 3),  # per leg: its compensation (m) when it last lifted off
        "in_air": (C.N_LEGS,),  # per leg: the plan has it in the air
        "yaw_touchdown": (C.N_LEGS,),  # per leg: the yaw hold's output at its last touch-down (rad)
    },
    flags=("in_air",),
)
"""The PI's per-robot state (SB3 ``state`` columns), by name."""

PI_BOUNDS: dict[str, Bound] = {
    "kp": Bound(0.0, 100.0),
    "ki": Bound(0.0, 1000.0, "1/s"),
    "max_correction": Bound(0.0, 1.0, "rad"),
    "stand_gain_scale": Bound(0.0, 10.0),
    "pitch_gain_scale": Bound(0.0, 10.0),
    "heading_kp": Bound(0.0, 100.0, "1/s"),
    "heading_ki": Bound(0.0, 100.0, "1/s²"),
    "max_yaw_rate": Bound(0.0, 10.0, "rad/s"),
    "sway_gain": Bound(0.0, 2.0),
    "catch_gain": Bound(0.0, 10.0),
    "catch_deadband": Bound(0.0, 1.0, "rad"),
    "yaw_kp": Bound(0.0, 100.0),
    "yaw_kd": Bound(0.0, 10.0, "s"),
    "yaw_hold_period": Bound(0.0, 10.0, "s"),
}
"""Allowed values of :class:`PIConfig`'s numeric fields."""
PI_FLAGS = ("heading_control", "sway", "per_leg", "compliance")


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
    sway_gain: float = 0.93
    per_leg: bool = True
    catch_gain: float = 1.0
    catch_deadband: float = 0.08
    yaw_kp: float = 1.0
    yaw_kd: float = 0.06
    yaw_hold_period: float = 2.0
    compliance: bool = True

    def __post_init__(self) -> None:
        check_fields(self, "PIConfig.", PI_BOUNDS)
        check_flags(self, "PIConfig.", PI_FLAGS)

    @classmethod
    def paper(cls) -> PIConfig:
        """The paper's plain loop: the PI rotation on all four feet, no heading, sway, catch or
        compliance compensation."""
        return cls(heading_control=False, sway=False, per_leg=False, catch_gain=0.0, compliance=False)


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


def _commanded_sway(env: object, config: PIConfig) -> SwayPlan:
    """The sway the controller commands: the nominal plan with its sideways part scaled by
    ``sway_gain`` (zero without ``sway``)."""
    if not config.sway:
        return SwayPlan.zero(env.gait.period)
    plan = _nominal_sway(env)
    return replace(plan, lateral=plan.lateral * config.sway_gain)


def _leg_compliance(env: object) -> dict[str, np.ndarray]:
    """What :meth:`PIAttitudeController._give` needs, from the robot's own model: each leg's give
    along its turning direction per newton of vertical foot load, ``((J·J^T / k_p)·ẑ)·t̂`` (m/N,
    ``(4,)``; ``J`` the foot Jacobian at the loaded nominal stance, ``k_p`` the joint servos'
    stiffness ``actuator_kp``), those unit directions ``t̂ = ẑ × p_nominal / |p_nominal|`` ``(4, 3)``,
    and the nominal robot's weight (N)."""
    kin, gait = env.kinematics, env.gait
    nominal = np.asarray(env.nominal_feet, dtype=np.float64)
    jac = kin.jacobian(kin.inverse(nominal + np.array([0.0, 0.0, -gait.stance_depth])).q)  # (4, 3, 3)
    give = (jac @ np.swapaxes(jac, -1, -2))[..., 2] / float(env.config.actuator_kp)  # (4, 3) m/N
    tangent = turn_directions(nominal)
    tangent /= np.linalg.norm(tangent, axis=-1, keepdims=True)
    model = env.nominal_model()
    weight = float(np.sum(model.body_mass)) * float(-model.opt.gravity[2])
    return {"give": (give * tangent).sum(axis=-1), "tangent": tangent, "weight": np.array(weight)}


def _blend(x: np.ndarray) -> np.ndarray:
    """Quintic blend 0 → 1 on ``[0, 1]`` (zero slope and curvature at both ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x * x)


class PIAttitudeController:
    """Reference policy: the paper's PI attitude loop plus the additions a real trot needs.

    Args:
        env: a ``QuadTrot-v0`` env (wrapped or not), its native vector env, or anything with their
            ``dt``, ``gait``, ``planner``, ``nominal_feet``, ``kinematics``, ``config``, ``model_path``,
            ``command``, ``check_reachable()`` and ``nominal_model()`` (:class:`quadtrot_env.pipeline.TrotSetup`).
        config: gains and features (:meth:`PIConfig.paper` for the paper's plain loop).

    ``predict(obs, state, episode_start)`` follows SB3: ``obs`` is one observation or ``(n, obs)``;
    ``state`` is ``(n, state_size)`` (fields :attr:`layout`, :data:`PI_STATE` here) or ``None``.
    Returns ``(action, state)``. Called with ``state=None`` the controller keeps the state itself
    (one env, or one batch of a fixed size), so a plain ``a, _ = pi.predict(obs)`` loop behaves like
    one that passes the state back. A row starts afresh where ``episode_start`` is True or where its
    observation is an episode's first (stand-up progress 0, which only a reset gives), so passing the
    state back across episodes, or through a vector env's autoreset, needs no ``episode_start``.
    Every call checks its inputs (:mod:`controllers.env_check`): an observation whose clock (stand-up
    progress, gait phase) is not the controller's, or whose command its gait cannot stride, comes
    from another env and raises a ValueError, as do NaN/inf observations and a ``state`` or
    ``episode_start`` of the wrong shape or with NaN/inf entries.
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
        self.sway = _commanded_sway(core, self.config)
        self._compliance = _leg_compliance(core) if self.config.compliance else None
        self._yaw_scale = (
            min(1.0, self.gait.period / self.config.yaw_hold_period) ** 2 if self.config.yaw_hold_period > 0 else 1.0
        )
        self._state: np.ndarray | None = None
        self._env_check = EnvCheck(core, self.dt)
        self._tables = self._step_tables()

    def _step_tables(self) -> dict[str, np.ndarray] | None:
        """Everything that depends only on time, at every control step of the stand-up and of one
        gait period (the plan is periodic): planned feet minus the sway, the sway, the swing flags,
        the airborne progress, the stride fraction and the legs' give under load. ``None`` when the stand-up or the period is
        not a whole number of steps (then they are computed each call)."""
        stand, period = self.stand_duration / self.dt, self.gait.period / self.dt
        if abs(stand - round(stand)) > 1e-9 or abs(period - round(period)) > 1e-9:
            return None
        t = np.arange(round(stand) + round(period)) * self.dt
        tables = self._time_terms(t)
        tables["stand_steps"] = np.array(round(stand))
        return tables

    def _time_terms(self, t: np.ndarray, planner: FootPlanner | None = None) -> dict[str, np.ndarray]:
        """The time-only terms at run times ``t`` (see :meth:`_step_tables`), of the env's plan or of
        ``planner``'s (the same stand-up and sway, another trot)."""
        planner = planner or self.planner
        plan = planner.plan(t)
        sway = self.sway.offset(t - self.stand_duration) * _blend(t / self.stand_duration)[:, None]
        feet = plan.position.copy()
        feet[..., :2] -= sway[:, None, :]
        trotting = t >= self.stand_duration
        gait_t = np.maximum(t - self.stand_duration, 0.0)
        sigma = np.where(trotting[:, None], planner.gait.stride_fraction(gait_t), 0.0)
        give = np.zeros_like(feet) if self._compliance is None else self._give(t, plan.swing)
        return {
            "feet": feet,
            "sway": sway,
            "swing": plan.swing,
            "progress": self._air_progress(t, planner.gait),
            "sigma": sigma,
            "give": give,
        }

    def _at(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The time-only terms at run times ``t``, from the tables when there are tables."""
        tab = self._tables
        if tab is None:
            return self._time_terms(t)
        step = np.rint(t / self.dt).astype(np.intp)
        n_stand = int(tab["stand_steps"])
        k = np.where(step < n_stand, step, n_stand + (step - n_stand) % (len(tab["feet"]) - n_stand))
        return {name: tab[name][k] for name in ("feet", "sway", "swing", "progress", "sigma", "give")}

    layout: StateLayout = PI_STATE
    """The fields of this controller's state (a subclass appends its own after :data:`PI_STATE`)."""
    state_size = PI_STATE.size
    """Columns of this controller's state."""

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
        else:
            state = checked_state(state, n, self.layout.columns)
        fresh = new_episodes(obs)
        if episode_start is not None:
            fresh |= checked_episode_start(episode_start, n)
        state[fresh] = 0.0
        self._env_check.check(obs, self.layout.get(state, "time"), fresh)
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

    def _offsets(self, obs: np.ndarray, state: np.ndarray, now: dict[str, np.ndarray] | None = None) -> np.ndarray:
        """Foot offsets ``(n, 4, 3)`` (m, base frame) of this step; updates ``state``. ``now``: the
        time-only terms to work with, the env's plan's (:meth:`_at`) unless given
        (:class:`~controllers.FootPlacementPI` passes its quick steps' after a push)."""
        cfg, layout = self.config, self.layout
        t_obs = layout.get(state, "time")
        t = t_obs + self.dt  # the env applies this action's foot targets at the end of the step
        standing = t_obs < self.stand_duration
        tilt = gravity_to_roll_pitch(obs[:, OBS_SLICES["gravity"]])  # (n, 2)
        u = self._attitude_pi(tilt, standing, state)

        now = self._at(t) if now is None else now
        feet, in_air = now["feet"], now["swing"]  # (n, 4, 3) planned feet minus the sway, base frame
        moved: np.ndarray | float = 0.0  # how far kept legs stand from their plan
        kept = self._kept_down(state)
        if kept is not None:  # legs the plan has in the air, kept on the ground at ``kept[1]``
            down, at = kept
            feet = np.where(down[..., None], at, feet)
            in_air = in_air & ~down
            moved = feet - now["feet"]
        if cfg.per_leg:
            yaw = self._yaw_hold(obs)
            limit = self._lean_limit(state)
            comp = self._per_leg_compensation(feet, in_air, now["progress"], u, tilt, yaw, limit, state)
        else:
            comp = turn_back(u[:, None, 0], u[:, None, 1], feet) - feet  # the paper's R_c^T p - p
        offset = comp - now["give"] + moved
        offset[..., :2] -= now["sway"][:, None, :]
        if cfg.heading_control:
            offset += self._turning_stride(obs, now["sigma"], standing, state)
        layout.set(state, "time", t)
        return offset

    def _kept_down(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Hook: legs ``(n, 4)`` that the plan has in the air but that stay on the ground this step,
        and where ``(n, 4, 3)`` (m, base frame, planned feet less the sway); they are compensated as
        stance legs. A pure read of ``state``. The reference keeps none (``None``);
        :class:`~controllers.FootPlacementPI` keeps a lifting foot down when the body falls towards it."""
        return None

    def _lean_limit(self, state: np.ndarray) -> np.ndarray:
        """Hook: the stance legs' lean limit per robot ``(n,)`` (rad), a pure read of ``state``:
        ``max_correction`` in the reference; :class:`~controllers.FootPlacementPI` lowers it for a
        while after a push."""
        return np.full(len(state), self.config.max_correction)

    def _attitude_pi(self, tilt: np.ndarray, standing: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The PI output ``u = (roll, pitch)`` (rad); updates the integral in ``state``."""
        cfg = self.config
        error = -tilt
        scale = np.where(standing, cfg.stand_gain_scale, 1.0)[:, None]
        gains = np.array([1.0, cfg.pitch_gain_scale])
        ki = self._integral_gain(state)[:, None]
        integral = self.layout.get(state, "integral") + ki * gains * scale * error * self.dt
        if not cfg.per_leg:  # the paper's loop: one rotation for every foot, clamped
            integral = np.clip(integral, -cfg.max_correction, cfg.max_correction)
        self.layout.set(state, "integral", integral)
        u = cfg.kp * gains * scale * error + integral
        return u if cfg.per_leg else np.clip(u, -cfg.max_correction, cfg.max_correction)

    def _integral_gain(self, state: np.ndarray) -> np.ndarray:
        """Hook: the attitude loop's integral gain per robot ``(n,)`` (1/s), a pure read of ``state``:
        ``ki`` in the reference; :class:`~controllers.FootPlacementPI` lowers it for a while after a push."""
        return np.full(len(state), self.config.ki)

    def _yaw_hold(self, obs: np.ndarray) -> np.ndarray:
        """The yaw hold's output ``(n,)`` (rad): ``-yaw_kp·ψ - yaw_kd·(ω_z - ω_cmd)`` from the IMU
        heading error ``ψ`` and the gyro's yaw rate less the commanded one; 0 without ``heading_control``."""
        cfg = self.config
        if not cfg.heading_control:
            return np.zeros(len(obs))
        error = obs[:, OBS_SLICES["heading_error"]][:, 0]
        rate = obs[:, OBS_SLICES["gyro"]][:, 2] - obs[:, OBS_SLICES["command"]][:, 2]
        return self._yaw_scale * (-cfg.yaw_kp * error - cfg.yaw_kd * rate)

    def _per_leg_compensation(
        self,
        feet: np.ndarray,
        in_air: np.ndarray,
        progress: np.ndarray,
        u: np.ndarray,
        tilt: np.ndarray,
        yaw: np.ndarray,
        limit: np.ndarray,
        state: np.ndarray,
    ) -> np.ndarray:
        """Compensation ``(n, 4, 3)``: stance legs turn by the PI's change since their touch-down (and
        about the vertical by the yaw hold's change since then); swing legs move from their
        lift-off offset to the level frame (plus the catch)."""
        cfg, n, layout = self.config, len(feet), self.layout
        was_in_air = layout.get(state, "in_air")
        touchdown = layout.get(state, "touchdown")
        u = self._unwound(u, touchdown, ~was_in_air & ~in_air, limit, state)
        liftoff = layout.get(state, "liftoff")
        yaw_touchdown = layout.get(state, "yaw_touchdown")
        landed = was_in_air & ~in_air
        touchdown[landed] = np.broadcast_to((u - tilt)[:, None, :], (n, C.N_LEGS, 2))[landed]
        yaw_touchdown[landed] = np.broadcast_to(yaw[:, None], (n, C.N_LEGS))[landed]
        lim = limit[:, None]
        lean = np.clip(u[:, None, :] - touchdown, -lim[..., None], lim[..., None])  # (n, 4, 2)
        turn = np.clip(yaw[:, None] - yaw_touchdown, -lim, lim)  # (n, 4)
        stance_comp = turn_back(lean[..., 0], lean[..., 1], turn_back_yaw(turn, feet)) - feet
        lifted = ~was_in_air & in_air
        liftoff[lifted] = stance_comp[lifted]

        level = turn_back(tilt[:, None, 0], tilt[:, None, 1], feet) - feet
        if cfg.catch_gain > 0:
            level += self._catch(feet, in_air, lean)
        b = _blend(2.0 * progress)[..., None]  # progress: 0 → 1 over the airborne time
        swing_comp = (1.0 - b) * liftoff + b * level
        layout.set(state, "touchdown", touchdown)
        layout.set(state, "liftoff", liftoff)
        layout.set(state, "in_air", in_air)
        layout.set(state, "yaw_touchdown", yaw_touchdown)
        return np.where(in_air[..., None], swing_comp, stance_comp)

    def _unwound(
        self, u: np.ndarray, touchdown: np.ndarray, stance: np.ndarray, limit: np.ndarray, state: np.ndarray
    ) -> np.ndarray:
        """Anti-windup: the PI output ``u (n, 2)`` kept where no stance leg's lean ``u - touchdown``
        passes its ``limit (n,)`` (:meth:`_lean_limit`; the lean is clipped there, so integrating further
        only winds the integral up), the integral in ``state`` taken back by as much. Rows with no leg
        on the ground, or whose stance legs' touch-downs lie further apart than twice the limit, are left."""
        limit = limit[:, None]
        legs = stance[..., None]
        lo = np.where(legs, touchdown, -np.inf).max(axis=1) - limit
        hi = np.where(legs, touchdown, np.inf).min(axis=1) + limit
        held = np.where(stance.any(axis=1)[:, None] & (lo <= hi), np.clip(u, lo, hi), u)
        self.layout.set(state, "integral", self.layout.get(state, "integral") - (u - held))
        return held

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

    def _give(self, t: np.ndarray, swing: np.ndarray) -> np.ndarray:
        """How far each foot gives way along its turning direction under its planned share of the
        weight, ``(n, 4, 3)`` (m, base frame): ``F_i·g_i·t̂_i`` (:func:`_leg_compliance`). The weight
        is split equally over the feet the plan has on the ground (a foot in its load-transfer window
        counts fully), and fades in over the stand-up."""
        level = np.where((t < self.stand_duration)[:, None], 1.0, np.where(swing, 0.0, 1.0))
        share = level / np.maximum(level.sum(axis=1, keepdims=True), 1e-9)
        c = self._compliance
        force = share * c["weight"] * _blend(t / self.stand_duration)[:, None]  # (n, 4) N
        return (force * c["give"])[..., None] * c["tangent"]

    def _air_progress(self, t: np.ndarray, gait: TrotGait | None = None) -> np.ndarray:
        """Fraction of the airborne time elapsed per leg, ``(n, 4)`` (0 on the ground), in the env's
        trot or in ``gait``."""
        g = gait or self.gait
        since_liftoff = g.leg_time(t - self.stand_duration) - g.handover
        return np.clip(since_liftoff / g.air_duration, 0.0, 1.0)

    def _turning_stride(
        self, obs: np.ndarray, sigma: np.ndarray, standing: np.ndarray, state: np.ndarray
    ) -> np.ndarray:
        """Heading PI → yaw rate → turning stride ``(n, 4, 3)``; updates the heading integral."""
        cfg = self.config
        error = -obs[:, OBS_SLICES["heading_error"]][:, 0]
        integral = np.clip(
            self.layout.get(state, "heading_integral") + cfg.heading_ki * error * self.dt,
            -cfg.max_yaw_rate,
            cfg.max_yaw_rate,
        )
        self.layout.set(state, "heading_integral", integral)
        rate = np.clip(cfg.heading_kp * error + integral, -cfg.max_yaw_rate, cfg.max_yaw_rate)
        rate = np.where(standing, 0.0, rate)
        return turning_stride(sigma, rate, self.gait.swing_duration, self._turn_dir)


def with_gains(config: PIConfig, **changes: float) -> PIConfig:
    """A copy of ``config`` with some fields changed (for sweeps)."""
    return replace(config, **changes)
