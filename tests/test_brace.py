"""FootPlacementPI's push recovery: a lifting foot stays on the ground while the body falls towards
it (the brace), the stance legs lean less and the attitude loop integrates more softly for a while
after a push, and slow trots stand wider and step faster; a push is seen from the IMU's tilt or
from the leg odometry."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import quadtrot_env  # noqa: F401
from benchmarks import push_falls, tune_push
from benchmarks.bench_robustness import SCENARIO_KWARGS
from benchmarks.variants import variant_changes, variant_config
from controllers import FootPlacementConfig, FootPlacementPI, PIAttitudeController, PIConfig, PushRecoveryConfig
from controllers.pi_attitude import PI_STATE
from controllers.push_recovery import tip_over_lift
from quadtrot_env import constants as C
from quadtrot_env.evaluation import fall_times, vector_episode
from quadtrot_env.observation import OBS_SLICES, with_clock
from quadtrot_env.rotations import gravity_to_roll_pitch
from quadtrot_env.vector import QuadTrotVectorEnv

RF, LH = C.LEG_NAMES.index("RF"), C.LEG_NAMES.index("LH")
PUSHES = {"push_force": 600.0, "push_duration": 0.1, "push_interval": 2.0}
"""The ladder's push case at the paper's gait."""


def _tilted(obs: np.ndarray, roll: float, pitch: float) -> np.ndarray:
    """``obs`` with the IMU's gravity direction of a body rolled and pitched by these angles (rad)."""
    out = obs.copy()
    out[OBS_SLICES["gravity"]] = (math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch))
    return out


def _now(env: gym.Env, obs: np.ndarray, state: np.ndarray) -> np.ndarray:
    """A held observation ``obs`` with the env's clock moved on to where the controller's ``state``
    expects its next observation."""
    core = env.unwrapped
    return with_clock(obs, PI_STATE.get(state, "time")[0], core.config.stand_duration, core.gait.period)


def _walk_to(env: gym.Env, policy: FootPlacementPI, t_end: float) -> tuple[np.ndarray, np.ndarray, int]:
    """The undisturbed trot up to ``t_end`` (s): the last observation, the controller state and how
    many steps had a brace on or the lower lean limit of a push."""
    obs, _ = env.reset(seed=3)
    state, start, acted = None, np.ones(1, dtype=bool), 0
    while env.unwrapped.time < t_end - 1e-9:
        action, state = policy.predict(obs, state=state, episode_start=start)
        start = np.zeros(1, dtype=bool)
        status = policy.recovery_status(state)
        acted += int(status.braced.any() or status.recovering[0] or status.quick_weight[0] > 0)
        obs, *_ = env.step(action)
    return obs, state, acted


def _after_lift_off(env: gym.Env, seconds: float) -> float:
    """Run time (s) ``seconds`` after the second pair (RF, LH) first lifts off."""
    gait = env.unwrapped.gait
    return env.unwrapped.config.stand_duration + gait.swing_duration + gait.handover + seconds


def _recovery(**changes) -> FootPlacementConfig:
    """FootPlacementConfig with these push recovery fields changed."""
    return FootPlacementConfig(recovery=PushRecoveryConfig(**changes))


def _braced(policy: FootPlacementPI, state: np.ndarray) -> list[bool]:
    """Which of the first robot's feet the brace keeps on the ground."""
    return policy.recovery_status(state).braced[0].tolist()


def test_a_lifting_foot_is_kept_down_when_the_body_falls_towards_it():
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env)
    obs, state, braced = _walk_to(env, policy, _after_lift_off(env, 0.05))
    assert braced == 0, "the push recovery acted on the undisturbed trot"
    off = FootPlacementPI(env, _recovery(brace_drop=0.0))
    falling = _tilted(obs, roll=math.radians(3.0), pitch=math.radians(3.0))  # towards RF: right side and nose down
    kept_state, swung_state = state.copy(), state.copy()
    gap = []
    for _ in range(30):  # 0.3 s of the same fall, the plan's swing rising towards its apex
        kept, kept_state = policy.predict(_now(env, falling, kept_state), state=kept_state)
        swung, swung_state = off.predict(_now(env, falling, swung_state), state=swung_state)
        assert _braced(policy, kept_state) == [False, True, False, False]  # RF only: LH is on the rising side
        gap.append((kept - swung).reshape(C.N_LEGS, 3)[:, 2] * env.unwrapped.config.max_foot_offset)
    gap = np.array(gap)
    assert abs(gap[0, RF]) < 0.015  # it starts where the swing would have been ...
    assert gap[-1, RF] < -0.03, f"RF is only {gap[-1, RF]:.4f} m below its swing"  # ... and stays down, pushing
    assert np.abs(gap[:, LH]).max() < 1e-6
    _, level_state = policy.predict(obs, state=state.copy())
    assert not any(_braced(policy, level_state))


def test_brace_step_out_sets_the_braced_foot_down_further_out():
    env = gym.make("QuadTrot-v0")
    obs, state, _ = _walk_to(env, FootPlacementPI(env), _after_lift_off(env, 0.05))
    falling = _tilted(obs, roll=math.radians(3.0), pitch=math.radians(3.0))  # towards RF, as above
    kept = {}
    for out in (0.0, 0.05):
        policy = FootPlacementPI(env, _recovery(brace_step_out=out))
        _, after = policy.predict(falling, state=state.copy())
        assert _braced(policy, after) == [False, True, False, False]
        kept[out] = policy.layout.get(after, "brace_feet")[0, RF]
    np.testing.assert_allclose(kept[0.05] - kept[0.0], [0.0, -0.05, 0.0], atol=1e-12)  # RF: outward is -y
    with pytest.raises(ValueError, match=r"brace_step_out must be in \[0, max_foot_offset = 0.08\] m; got 0.1"):
        FootPlacementPI(env, _recovery(brace_step_out=0.1))


def test_a_released_foot_rejoins_its_swing_without_a_jump():
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env)
    obs, state, _ = _walk_to(env, policy, _after_lift_off(env, 0.05))
    falling = _tilted(obs, roll=math.radians(3.0), pitch=math.radians(3.0))
    actions = []
    for k in range(20):  # braced for 10 steps, then the body is level again and RF lets go
        a, state = policy.predict(_now(env, falling if k < 10 else obs, state), state=state)
        actions.append(a.reshape(C.N_LEGS, 3)[RF] * env.unwrapped.config.max_foot_offset)
        if k < 10:
            assert _braced(policy, state)[RF]
    assert not _braced(policy, state)[RF]
    steps = np.abs(np.diff(np.array(actions[9:]), axis=0)).max()
    assert steps < 0.004, f"RF's offset jumped by {steps:.4f} m in a step after the release"
    unfaded = FootPlacementPI(env)
    unfaded.recovery.fade_release = lambda state, offset, step: offset  # the step the fade removes
    _, state2, _ = _walk_to(env, unfaded, _after_lift_off(env, 0.05))
    jumps = []
    for k in range(12):
        a, state2 = unfaded.predict(_now(env, falling if k < 10 else obs, state2), state=state2)
        jumps.append(a.reshape(C.N_LEGS, 3)[RF] * env.unwrapped.config.max_foot_offset)
    assert np.abs(np.diff(np.array(jumps[9:]), axis=0)).max() > 2 * steps


def test_the_brace_stays_off_on_fast_trots():
    env = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    policy = FootPlacementPI(env)
    assert env.unwrapped.gait.period < policy.placement_config.recovery.min_period
    obs, state, _ = _walk_to(env, policy, _after_lift_off(env, 0.02))
    _, state = policy.predict(_tilted(obs, math.radians(5.0), math.radians(5.0)), state=state)
    assert not any(_braced(policy, state))


def test_the_stance_legs_lean_less_for_a_while_after_a_push():
    """A tilt past ``push_tilt`` holds the stance legs' lean (the PI's change since touch-down) within
    ``lean_limit`` instead of the PI's own limit, for ``lean_hold`` s after the tilt is gone,
    and the wider stance for ``widen_hold`` s. Without the quick steps, whose trot would hand the
    body to the other pair within the 0.2 s held here."""
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env, _recovery(quick_steps=1))
    cfg, dt = policy.placement_config, env.unwrapped.dt
    rec = cfg.recovery
    obs, state, acted = _walk_to(env, policy, env.unwrapped.config.stand_duration + 2.0)
    assert acted == 0
    pushed = _tilted(obs, roll=rec.push_tilt + 0.03, pitch=0.0)
    unlimited = FootPlacementPI(env, replace(cfg, recovery=replace(rec, lean_limit=cfg.pi.max_correction)))
    leans = {}
    for name, controller in (("pushed", policy), ("unlimited", unlimited)):
        s = state.copy()
        for _ in range(20):  # 0.2 s: unchecked, the PI's roll output would run to -ki·0.1·0.2 = -0.8 rad
            _, s = controller.predict(_now(env, pushed, s), state=s)
        stance = ~PI_STATE.get(s, "in_air")[0]
        u = cfg.pi.kp * -(rec.push_tilt + 0.03) + PI_STATE.get(s, "integral")[0, 0]
        leans[name] = u - PI_STATE.get(s, "touchdown")[0, stance, 0].max()
        if name == "pushed":
            state = s
    assert leans["pushed"] == pytest.approx(-rec.lean_limit, abs=1e-9)
    assert leans["unlimited"] == pytest.approx(-cfg.pi.max_correction, abs=1e-9)
    left = []
    for _ in range(round(rec.lean_hold / dt) + 2):  # level again: the lower limit runs out
        _, state = policy.predict(_now(env, obs, state), state=state)
        left.append(policy.recovery_status(state).lean_left[0])
    expected = np.maximum(rec.lean_hold - dt * np.arange(1, len(left) + 1), 0.0)
    np.testing.assert_allclose(left, expected, atol=1e-9)
    assert left[0] > 0.0 and left[-1] == 0.0
    widened = policy.recovery_status(state).widen_left[0]  # the wider stance outlasts the lower limit
    assert widened == pytest.approx(rec.widen_hold - dt * len(left), abs=1e-9)


def test_brace_settings_are_checked():
    with pytest.raises(
        ValueError, match=r"PushRecoveryConfig.brace_drop must be a finite number in \[0, 1\] m; got -0.01"
    ):
        PushRecoveryConfig(brace_drop=-0.01)
    with pytest.raises(
        ValueError, match=r"PushRecoveryConfig.brace_until must be a finite number in \[0, 1\]; got 1.5"
    ):
        PushRecoveryConfig(brace_until=1.5)
    with pytest.raises(ValueError, match=r"recovery.lean_limit must be in \[0, pi.max_correction = 0.17\]; got 0.2"):
        _recovery(lean_limit=0.2)
    assert FootPlacementConfig().pi == PIConfig()  # the PI's own lean limit until a push
    assert FootPlacementConfig().recovery.lean_limit < PIConfig().max_correction


def _lowered_lean_limit_steps(seed: int) -> int:
    """Control steps of an undisturbed 5 s trot at 1 m/s with the lower lean limit on."""
    env = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0, episode_duration=5.0)
    policy = FootPlacementPI(env)
    obs, _ = env.reset(seed=seed)
    state, start, lowered = None, np.ones(1, dtype=bool), 0
    for _ in range(env.unwrapped.max_episode_steps):
        action, state = policy.predict(obs, state=state, episode_start=start)
        start = np.zeros(1, dtype=bool)
        lowered += int(policy.recovery_status(state).lean_left[0] > 0)
        obs, _, terminated, truncated, _ = env.step(action)
        assert not terminated
        if truncated:
            break
    return lowered


def test_the_lower_lean_limit_stays_off_on_the_undisturbed_fast_trot():
    """The 1 m/s trot never tilts past ``push_tilt``, not even while it speeds up from standing, so
    the PI's own lean limit holds throughout."""
    assert [_lowered_lean_limit_steps(seed) for seed in range(8)] == [0] * 8


def _stance_feet(config: FootPlacementConfig, tilt: float = 0.0) -> np.ndarray:
    """Mean |x|, |y| (m, {B}, by forward kinematics of the joint encoders) of the feet on the ground
    over the second and third gait periods of an undisturbed paper's trot (seed 3); the IMU reads a
    roll of ``tilt`` (rad) for the first step of the trot."""
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env, config)
    obs, _ = env.reset(seed=3)
    core = env.unwrapped
    begin = core.config.stand_duration + core.gait.period
    state, start, spans = None, np.ones(1, dtype=bool), []
    while core.time < begin + 2 * core.gait.period - 1e-9:
        seen = _tilted(obs, roll=tilt, pitch=0.0) if abs(core.time - core.config.stand_duration) < 1e-9 else obs
        action, state = policy.predict(seen, state=state, episode_start=start)
        start = np.zeros(1, dtype=bool)
        obs, _, terminated, _, info = env.step(action)
        assert not terminated
        if core.time >= begin:
            feet = core.kinematics.foot_positions(obs[OBS_SLICES["joint_pos"]].reshape(C.N_LEGS, 3))
            spans.append(np.abs(feet[info["foot_contact"], :2]))
    return np.concatenate(spans).mean(axis=0)


def test_a_push_widens_the_stance_of_a_slow_trot_for_a_while():
    """After the IMU tilt passes ``push_tilt`` the paper's 2 s trot stands ``stance_widening`` further
    out than with none (within 1.5 cm: the lean and the placement move the feet too); without a push
    it keeps the plan's stance; the 1 m/s trot never widens."""
    cfg = _recovery(widen_hold=10.0)  # the whole run
    rec = cfg.recovery
    push = rec.push_tilt + 0.03
    wide = _stance_feet(cfg, tilt=push)
    plain = _stance_feet(replace(cfg, recovery=replace(rec, widening_x=0.0, widening_y=0.0)), tilt=push)
    np.testing.assert_allclose(wide - plain, [rec.widening_x, rec.widening_y], atol=0.015)
    np.testing.assert_array_equal(_stance_feet(cfg), _stance_feet(replace(cfg, recovery=replace(rec, widening_y=0.0))))
    fast = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    assert fast.unwrapped.gait.period < rec.min_period
    assert not FootPlacementPI(fast, cfg).recovery.widening.any()


def test_stance_widening_is_checked():
    with pytest.raises(ValueError, match=r"PushRecoveryConfig.widening_y must be a finite number in \[0, 1\] m"):
        PushRecoveryConfig(widening_y=-0.01)
    env = gym.make("QuadTrot-v0")
    with pytest.raises(ValueError, match=r"widening_x must be in \[0, max_foot_offset = 0.08\] m; got 0.1"):
        FootPlacementPI(env, _recovery(widening_x=0.1))


def test_a_wider_stance_raises_the_tip_over_lift():
    assert tip_over_lift(0.0, 0.47) == 0.0
    assert tip_over_lift(0.3, 0.4) == pytest.approx(0.1)
    assert tip_over_lift(0.37, 0.47) > tip_over_lift(0.30, 0.47)


def _falls(config: FootPlacementConfig, first_seed: int, n: int) -> np.ndarray:
    """Which of ``n`` robots (seeds ``first_seed`` on) fall in the ladder's push case: the paper's
    gait, 600 N × 0.1 s pushes every 2 s, 9 s."""
    env = QuadTrotVectorEnv(num_envs=n, **PUSHES)
    policy = FootPlacementPI(env, config)
    obs, _ = env.reset(seed=first_seed)
    fell = np.isfinite(fall_times(env, policy, obs))
    env.close()
    return fell


def test_push_recovery_keeps_up_robots_that_fall_without_it():
    """Of 16 robots of ``tune_push.py``'s tuning set, several fall without the push recovery; with
    the brace, the lower lean limit and the wider stance after a push (no quick steps yet) none do."""
    assert _falls(variant_config("no_push_recovery"), 5000, 16).sum() >= 4
    assert not _falls(variant_config("before_quick"), 5000, 16).any()


# Each part the push recovery added, on a robot of ``push_falls.py``'s set that falls without it
# and stays up with it (of its seeds 20000-20479, the falls go 12 → 4 → 2 → 1 → 1 down this chain).
@pytest.mark.parametrize(
    ("seed", "without", "with_it"),
    [
        (20204, "before_quick", "before_softer"),  # steps three times as fast after a push
        (20363, "before_softer", "before_kick"),  # the softer integral after a push
        (20137, "before_kick", "before_five"),  # the odometry trigger
        (20465, "before_five", "defaults"),  # five-fold quick steps
    ],
)
def test_each_part_of_the_push_recovery_keeps_up_a_robot_that_falls_without_it(seed, without, with_it):
    assert _falls(variant_config(without), seed, 1).tolist() == [True]
    assert _falls(variant_config(with_it), seed, 1).tolist() == [False]


class _PushSeen:
    """FootPlacementPI, recording after each step's action the run time and whether a push was seen
    by the odometry trigger and by the tilt."""

    def __init__(self, policy: FootPlacementPI) -> None:
        self.policy, self.rows = policy, []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        action, state = self.policy.predict(obs, state=state, episode_start=episode_start)
        kicked = self.policy.recovery_status(state).odometry_push
        tilt = np.abs(_roll_pitch(obs)).max(axis=1) > self.policy.placement_config.recovery.push_tilt
        self.rows.append((PI_STATE.get(state, "time").copy(), kicked, tilt))
        return action, state


def _roll_pitch(obs: np.ndarray) -> np.ndarray:
    return gravity_to_roll_pitch(obs[:, OBS_SLICES["gravity"]])


def _first_seen(config: FootPlacementConfig, seed: int) -> tuple[float, float, float]:
    """The episode's first push (s) on robot ``seed`` of the push case, and the first run times (s)
    the odometry trigger and the tilt saw a push (inf where they did not) within 0.5 s of it."""
    env = QuadTrotVectorEnv(num_envs=1, **PUSHES)
    seen = _PushSeen(FootPlacementPI(env, config))
    obs, _ = env.reset(seed=seed)
    push = float(env.pipeline.push_starts[0, 0])
    for _, info, _, _ in vector_episode(env, seen, obs):
        if info["time"][0] > push + 0.5:
            break
    env.close()
    t = np.array([r[0][0] for r in seen.rows])
    kicked, tilted = np.array([r[1][0] for r in seen.rows]), np.array([r[2][0] for r in seen.rows])
    first = [float(t[seen.argmax()]) if seen.any() else math.inf for seen in (kicked, tilted)]
    return push, first[0], first[1]


def test_odometry_trigger_sees_a_push_before_the_tilt_does():
    """A robot's first push (2.05 s, 600 N × 0.1 s): every foot on the ground reads the body
    ``push_speed`` off its plan before the push is over; without the trigger the tilt passes
    ``push_tilt`` 0.25 s or more after the push began, if at all."""
    push, first_kick, _ = _first_seen(FootPlacementConfig(), 20740)
    assert push == pytest.approx(2.05, abs=0.005)
    assert push <= first_kick <= push + 0.1
    _, never, first_tilt = _first_seen(variant_config("before_kick"), 20740)
    assert never == math.inf and first_tilt >= push + 0.25


def test_odometry_trigger_stays_quiet_on_the_undisturbed_paper_trot():
    """Eight undisturbed robots at the paper's protocol, whole episodes: the trigger never fires,
    so nothing of the push recovery starts (the tilt stays under ``push_tilt`` too)."""
    env = QuadTrotVectorEnv(num_envs=8)
    seen = _PushSeen(FootPlacementPI(env))
    obs, _ = env.reset(seed=23000)
    for _ in vector_episode(env, seen, obs):
        pass
    env.close()
    assert len(seen.rows) >= env.max_episode_steps - 1
    assert not any(r[1].any() or r[2].any() for r in seen.rows)


def test_odometry_trigger_is_checked_and_stays_off_where_the_quick_steps_are():
    with pytest.raises(ValueError, match=r"push_speed_window must be a finite number in \[0, 1\]; got 1.5"):
        PushRecoveryConfig(push_speed_window=1.5)
    with pytest.raises(ValueError, match=r"push_speed must be a finite number in \[0, 100\] m/s; got -0.1"):
        PushRecoveryConfig(push_speed=-0.1)
    slow = gym.make("QuadTrot-v0")
    assert FootPlacementPI(slow).recovery.kick_on
    assert not FootPlacementPI(slow, _recovery(quick_steps=1)).recovery.kick_on
    assert not FootPlacementPI(slow, variant_config("before_kick")).recovery.kick_on
    fast = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    assert not FootPlacementPI(fast).recovery.kick_on


def test_a_push_softens_the_attitude_integral_for_a_while():
    """After the IMU tilt passes ``push_tilt`` on the paper's trot the PI underneath integrates at
    ``pushed_ki_scale`` of its ``ki`` for as long as the quick steps are wanted (``quick_hold`` s),
    then at the full gain again; the undisturbed trot, the PI reference and the 1 m/s trot (no quick
    steps) keep the full gain."""
    env = gym.make("QuadTrot-v0")
    cfg = FootPlacementConfig()
    policy = FootPlacementPI(env, cfg)
    obs, state, acted = _walk_to(env, policy, env.unwrapped.config.stand_duration + 2.0)
    assert acted == 0
    ki, rec = cfg.pi.ki, cfg.recovery
    np.testing.assert_array_equal(policy.recovery.integral_gain(state), [ki])
    tilted = _tilted(obs, roll=rec.push_tilt + 0.03, pitch=0.0)
    gains = []
    for k in range(round((rec.quick_hold + 0.5) / policy.dt)):
        _, state = policy.predict(_now(env, tilted if k == 0 else obs, state), state=state)
        gains.append(policy.recovery.integral_gain(state)[0])
    held = round(rec.quick_hold / policy.dt)
    assert gains[0] == gains[held - 2] == pytest.approx(rec.ki_scale * ki)
    assert gains[-1] == ki
    assert PIAttitudeController(env)._integral_gain(state)[0] == ki
    fast = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    fast_policy = FootPlacementPI(fast, cfg)
    pushed = fast_policy.initial_state(1)
    fast_policy.layout.set(pushed, "quick_left", np.ones(1))
    assert fast_policy.recovery.integral_gain(pushed)[0] == ki


def test_softer_integral_is_checked():
    with pytest.raises(ValueError, match=r"ki_scale must be a finite number in \[0, 1\]; got 1.5"):
        PushRecoveryConfig(ki_scale=1.5)


def test_a_push_makes_a_slow_trot_step_faster_for_a_while():
    """After the IMU tilt passes ``push_tilt`` on the paper's trot the controller goes over to the
    trot of a third of its period (waiting until both have the same feet in the air, then over
    ``quick_ramp``): the feet it has in the air are the quick trot's, and a foot the plan has on the
    ground but the quick trot has in the air near its apex is lifted (its vertical offset 3 cm up or
    more); ``quick_hold`` s
    after the tilt it is back on the plan. The 1 m/s trot never steps quick."""
    env = gym.make("QuadTrot-v0")
    cfg = FootPlacementConfig()
    policy = FootPlacementPI(env, cfg)
    obs, state, acted = _walk_to(env, policy, env.unwrapped.config.stand_duration + 2.0)
    assert acted == 0
    rec = cfg.recovery
    tilted = _tilted(obs, roll=rec.push_tilt + 0.03, pitch=0.0)
    weights, lifted = [], 0
    max_offset = env.unwrapped.config.max_foot_offset
    for k in range(round((rec.quick_hold + 1.0) / policy.dt)):
        seen = tilted if k == 0 else obs
        action, state = policy.predict(_now(env, seen, state), state=state)
        weights.append(policy.recovery_status(state).quick_weight[0])
        if weights[-1] == 1.0:
            t = PI_STATE.get(state, "time")
            now, plan = policy.recovery.timing(t, np.array(weights[-1:])), policy._at(t)
            quick = policy._time_terms(t, policy.recovery.quick_planner)
            np.testing.assert_array_equal(now["swing"], quick["swing"])
            apex = (quick["progress"][0] > 0.3) & (quick["progress"][0] < 0.7)
            only_quick = quick["swing"][0] & ~plan["swing"][0] & apex
            z = action[2::3] * max_offset
            assert (z[only_quick] > 0.03).all()
            lifted += int(only_quick.any())
    weights = np.array(weights)
    ramp = round(rec.quick_ramp / policy.dt)
    assert weights.max() == 1.0 and lifted > 10
    assert np.all(np.abs(np.diff(weights)) <= 1.0 / ramp + 1e-9)  # no jump: ramps of quick_ramp
    assert weights[-1] == 0.0 and weights[round(rec.quick_hold / policy.dt) - 1] > 0
    fast = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    assert not FootPlacementPI(fast, cfg).recovery.quick_on


def test_quick_steps_stay_off_under_a_turning_command():
    """The robustness table's 0.3 rad/s turn at the paper's gait: the env times the commanded turn
    to the plan's stride, so a tilt past ``push_tilt`` does not start the quick steps (nor the softer
    integral that goes with them)."""
    env = gym.make("QuadTrot-v0", **SCENARIO_KWARGS["turn_0.3"])
    cfg = FootPlacementConfig()
    policy = FootPlacementPI(env, cfg)
    assert policy.recovery.quick_on
    obs, state, _ = _walk_to(env, policy, env.unwrapped.config.stand_duration + 2.0)
    tilted = _tilted(obs, roll=cfg.recovery.push_tilt + 0.03, pitch=0.0)
    for _ in range(50):
        _, state = policy.predict(_now(env, tilted, state), state=state)
        assert policy.recovery_status(state).quick_weight[0] == 0.0
        assert policy.recovery.integral_gain(state)[0] == cfg.pi.ki  # nor the softer integral
    assert policy.recovery_status(state).widen_left[0] > 0  # the rest of the push recovery still acts


def test_quick_steps_are_checked():
    with pytest.raises(ValueError, match=r"PushRecoveryConfig.quick_steps must be odd \(1: off\); got 2"):
        PushRecoveryConfig(quick_steps=2)
    for bad in (0, 1.5, -1):
        with pytest.raises(ValueError, match=r"PushRecoveryConfig.quick_steps must be an integer in \[1, 99\]; got"):
            PushRecoveryConfig(quick_steps=bad)
    with pytest.raises(ValueError, match=r"quick_ramp must be a finite number in \(0, 10\] s; got 0.0"):
        PushRecoveryConfig(quick_ramp=0.0)


def test_tune_push_reuses_only_rows_with_the_same_settings_and_seeds(tmp_path):
    """``tune_push.py --reuse``: an earlier row is taken over where its settings and seed sets are
    the same, never where one setting differs or the seeds do; a fresh run (weaker pushes too) only
    with its settings and push force recorded and equal, on the same fresh seeds."""
    module = tune_push
    seeds, fresh_seeds = {"tuning": [5000, 5159]}, [12000, 12479]
    row = {**module.settings("defaults"), "tuning": {"falls": 0}, "slow_max_rms_tilt_deg": 0.7}
    run = {"falls": 1, "settings": module.settings("before_five"), "push_force_N": 600.0}
    path = tmp_path / "tune_push.json"
    weak = {**run, "push_force_N": 400.0}
    fresh = {"seeds": fresh_seeds, "x": run}
    path.write_text(json.dumps({"seeds": seeds, "rows": [row], "fresh": fresh, "fresh_weaker_pushes_N": {"400": weak}}))
    earlier = module.Earlier(path, seeds, fresh_seeds)
    assert earlier.row(module.settings("defaults"))["reused"]
    assert earlier.row(module.settings("before_five")) is None  # the quick steps differ
    assert earlier.run(module.settings("before_five"), 600.0)["falls"] == 1
    assert earlier.run(module.settings("before_five"), 500.0) is None
    assert earlier.run(module.settings("defaults"), 600.0) is None
    assert earlier.run(module.settings("before_five"), 400.0)["push_force_N"] == 400.0
    assert earlier.taken == 3
    other = module.Earlier(path, {"tuning": [5000, 5099]}, [12000, 12239])
    assert other.row(module.settings("defaults")) is None
    for force in (600.0, 400.0):
        assert other.run(module.settings("before_five"), force) is None
    assert module.Earlier(None, seeds, fresh_seeds).row(module.settings("defaults")) is None


def test_push_falls_reads_the_push_behind_each_fall():
    """``benchmarks/push_falls.py`` on a robot that falls without the quick steps: the fall is put on
    the push before it, with its timing, and read as sideways, front/back or diagonal."""
    module = push_falls
    (fall,) = module.run(20204, 1, variant_config("before_quick"))["falls"]
    assert fall["push"] >= 1 and fall["push_s"] < fall["fell_s"]
    assert fall["fell_s"] == pytest.approx(fall["push_s"] + fall["push_to_fall_s"], abs=1e-3)
    assert (fall["since_previous_push_s"] is None) == (fall["push"] == 1)
    assert fall["mode"] == module.fall_mode(fall["final_roll_deg"], fall["final_pitch_deg"])
    assert not module.run(20204, 1, variant_config("before_softer"))["falls"]
    assert module.fall_mode(30.0, 10.0) == "side" and module.fall_mode(5.0, -20.0) == "front/back"


def test_push_falls_sweep_variants_are_valid_settings():
    """Every variant ``benchmarks/push_falls.py --sweep`` runs is a FootPlacementConfig the controller
    accepts (a renamed field would fail here, not after a sweep's first rows)."""
    module = push_falls
    env = gym.make("QuadTrot-v0")
    for changes in module.SWEEP:
        FootPlacementPI(env, FootPlacementConfig.from_dict(module.merged(variant_changes(module.SWEEP_BASE), changes)))
    assert {} in module.SWEEP and {"recovery": {"brace_step_out": 0.08}} in module.SWEEP
    assert module.merged({"recovery": {"quick_steps": 1}}, {"recovery": {"brace_drop": 0.0}}) == {
        "recovery": {"quick_steps": 1, "brace_drop": 0.0}
    }


def test_push_falls_trace_follows_one_robot_to_its_fall():
    """``push_falls.py --trace``: a robot that falls without the quick steps (above), written every
    other step from 2 s on and at the fall, each foot's contact, plan, brace, height and offset."""
    module = push_falls
    result, md = module.trace(20204, 2.0, variant_changes("before_quick"))
    rows = result["rows"]
    assert result["fell"] and result["pushes"][0]["at_s"] < rows[-1]["t_s"]
    assert rows[0]["t_s"] >= 2.0 and np.allclose(np.diff([r["t_s"] for r in rows[:-1]]), 0.02)
    assert all(len(r[k]) == C.N_LEGS for r in rows for k in ("contact", "planned_stance", "braced", "foot_z_cm"))
    assert math.hypot(rows[-1]["roll_deg"], rows[-1]["pitch_deg"]) > 30  # the fall's step, written too
    assert len(md) == 6 + len(rows)
    assert result["config_changes"] == variant_changes("before_quick") and "FootPlacementConfig changes" in md[2]


def test_push_falls_report_of_a_run_without_falls_says_so():
    """A plain ``push_falls.py`` run in which no robot fell reports the count and its interval, and
    no breakdown of falls that did not happen."""
    module = push_falls
    result = {"seeds": [30000, 30959], "config_changes": {}, "summary": module.summary([], 960), "falls": []}
    md = module.falls_report(result, 1.0)
    assert md[-1].endswith("0 falls of 960 (0.0%; 95 % Wilson interval 0.0% to 0.4%).")
    assert not any("None" in line or "Of the falls" in line for line in md)
