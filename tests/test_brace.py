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
from controllers import FootPlacementConfig, FootPlacementPI, PIAttitudeController, PIConfig
from controllers.foot_placement import PLACEMENT, tip_over_lift
from controllers.pi_attitude import STATE
from quadtrot_env import constants as C
from quadtrot_env.evaluation import fall_times, vector_episode
from quadtrot_env.observation import OBS_SLICES
from quadtrot_env.rotations import gravity_to_roll_pitch
from quadtrot_env.vector import QuadTrotVectorEnv

RF, LH = C.LEG_NAMES.index("RF"), C.LEG_NAMES.index("LH")
BEFORE_QUICK = {"quick_steps": 1, "pushed_ki_scale": 1.0, "push_speed": 0.0}
"""FootPlacementConfig changes that give the controller from before the quick steps (and the softer
integral after a push, and the odometry trigger, which both need them), bit for bit."""
BEFORE_FIVE = {"quick_steps": 3}
"""FootPlacementConfig changes that give the controller from before the quick steps went from three to
five times the cadence."""
BEFORE_KICK = {**BEFORE_FIVE, "push_speed": 0.0}
"""FootPlacementConfig changes that give the controller from before the leg odometry's push trigger."""
PUSHES = {"push_force": 600.0, "push_duration": 0.1, "push_interval": 2.0}
"""The ladder's push case at the paper's gait."""


def _tilted(obs: np.ndarray, roll: float, pitch: float) -> np.ndarray:
    """``obs`` with the IMU's gravity direction of a body rolled and pitched by these angles (rad)."""
    out = obs.copy()
    out[OBS_SLICES["gravity"]] = (math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch))
    return out


def _walk_to(env: gym.Env, policy: FootPlacementPI, t_end: float) -> tuple[np.ndarray, np.ndarray, int]:
    """The undisturbed trot up to ``t_end`` (s): the last observation, the controller state and how
    many steps had a brace on or the lower lean limit of a push."""
    obs, _ = env.reset(seed=3)
    state, start, acted = None, np.ones(1, dtype=bool), 0
    while env.unwrapped.time < t_end - 1e-9:
        action, state = policy.predict(obs, state=state, episode_start=start)
        start = np.zeros(1, dtype=bool)
        acted += int(
            state[0, PLACEMENT["brace"]].any()
            or state[0, PLACEMENT["pushed"]][0] > 0
            or state[0, PLACEMENT["widened"]][0] > 0
            or state[0, PLACEMENT["quick_weight"]][0] > 0
        )
        obs, *_ = env.step(action)
    return obs, state, acted


def _after_lift_off(env: gym.Env, seconds: float) -> float:
    """Run time (s) ``seconds`` after the second pair (RF, LH) first lifts off."""
    gait = env.unwrapped.gait
    return env.unwrapped.config.stand_duration + gait.swing_duration + gait.handover + seconds


def test_a_lifting_foot_is_kept_down_when_the_body_falls_towards_it():
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env)
    obs, state, braced = _walk_to(env, policy, _after_lift_off(env, 0.05))
    assert braced == 0, "the push recovery acted on the undisturbed trot"
    off = FootPlacementPI(env, FootPlacementConfig(brace_drop=0.0))
    falling = _tilted(obs, roll=math.radians(3.0), pitch=math.radians(3.0))  # towards RF: right side and nose down
    kept_state, swung_state = state.copy(), state.copy()
    gap = []
    for _ in range(30):  # 0.3 s of the same fall, the plan's swing rising towards its apex
        kept, kept_state = policy.predict(falling, state=kept_state)
        swung, swung_state = off.predict(falling, state=swung_state)
        assert kept_state[0, PLACEMENT["brace"]].tolist() == [0.0, 1.0, 0.0, 0.0]  # RF only: LH is on the rising side
        gap.append((kept - swung).reshape(C.N_LEGS, 3)[:, 2] * env.unwrapped.config.max_foot_offset)
    gap = np.array(gap)
    assert abs(gap[0, RF]) < 0.015  # it starts where the swing would have been ...
    assert gap[-1, RF] < -0.03, f"RF is only {gap[-1, RF]:.4f} m below its swing"  # ... and stays down, pushing
    assert np.abs(gap[:, LH]).max() < 1e-6
    _, level_state = policy.predict(obs, state=state.copy())
    assert not level_state[0, PLACEMENT["brace"]].any()


def test_brace_step_out_sets_the_braced_foot_down_further_out():
    env = gym.make("QuadTrot-v0")
    obs, state, _ = _walk_to(env, FootPlacementPI(env), _after_lift_off(env, 0.05))
    falling = _tilted(obs, roll=math.radians(3.0), pitch=math.radians(3.0))  # towards RF, as above
    kept = {}
    for out in (0.0, 0.05):
        _, after = FootPlacementPI(env, FootPlacementConfig(brace_step_out=out)).predict(falling, state=state.copy())
        assert after[0, PLACEMENT["brace"]].tolist() == [0.0, 1.0, 0.0, 0.0]
        kept[out] = after[0, PLACEMENT["brace_feet"]].reshape(C.N_LEGS, 3)[RF]
    np.testing.assert_allclose(kept[0.05] - kept[0.0], [0.0, -0.05, 0.0], atol=1e-12)  # RF: outward is -y
    with pytest.raises(ValueError, match=r"brace_step_out must be in \[0, max_foot_offset = 0.08\] m; got 0.1"):
        FootPlacementPI(env, FootPlacementConfig(brace_step_out=0.1))


def test_a_released_foot_rejoins_its_swing_without_a_jump():
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env)
    obs, state, _ = _walk_to(env, policy, _after_lift_off(env, 0.05))
    falling = _tilted(obs, roll=math.radians(3.0), pitch=math.radians(3.0))
    actions = []
    for k in range(20):  # braced for 10 steps, then the body is level again and RF lets go
        a, state = policy.predict(falling if k < 10 else obs, state=state)
        actions.append(a.reshape(C.N_LEGS, 3)[RF] * env.unwrapped.config.max_foot_offset)
        if k < 10:
            assert state[0, PLACEMENT["brace"]][RF] == 1.0
    assert state[0, PLACEMENT["brace"]][RF] == 0.0
    steps = np.abs(np.diff(np.array(actions[9:]), axis=0)).max()
    assert steps < 0.004, f"RF's offset jumped by {steps:.4f} m in a step after the release"
    unfaded = FootPlacementPI(env)
    unfaded._fade_release = lambda state, offset, released, now: offset  # the step the fade removes
    _, state2, _ = _walk_to(env, unfaded, _after_lift_off(env, 0.05))
    jumps = []
    for k in range(12):
        a, state2 = unfaded.predict(falling if k < 10 else obs, state=state2)
        jumps.append(a.reshape(C.N_LEGS, 3)[RF] * env.unwrapped.config.max_foot_offset)
    assert np.abs(np.diff(np.array(jumps[9:]), axis=0)).max() > 2 * steps


def test_the_brace_stays_off_on_fast_trots():
    env = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    policy = FootPlacementPI(env)
    assert env.unwrapped.gait.period < policy.placement_config.recovery_min_period
    obs, state, _ = _walk_to(env, policy, _after_lift_off(env, 0.02))
    _, state = policy.predict(_tilted(obs, math.radians(5.0), math.radians(5.0)), state=state)
    assert not state[0, PLACEMENT["brace"]].any()


def test_the_stance_legs_lean_less_for_a_while_after_a_push():
    """A tilt past ``push_tilt`` holds the stance legs' lean (the PI's change since touch-down) within
    ``pushed_lean_limit`` instead of the PI's own limit, for ``push_hold`` s after the tilt is gone,
    and the wider stance for ``widen_hold`` s. Without the quick steps, whose trot would hand the
    body to the other pair within the 0.2 s held here."""
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env, FootPlacementConfig(quick_steps=1))
    cfg, dt = policy.placement_config, env.unwrapped.dt
    obs, state, acted = _walk_to(env, policy, env.unwrapped.config.stand_duration + 2.0)
    assert acted == 0
    pushed = _tilted(obs, roll=cfg.push_tilt + 0.03, pitch=0.0)
    unlimited = FootPlacementPI(env, replace(cfg, pushed_lean_limit=cfg.pi.max_correction))
    leans = {}
    for name, controller in (("pushed", policy), ("unlimited", unlimited)):
        s = state.copy()
        for _ in range(20):  # 0.2 s: unchecked, the PI's roll output would run to -ki·0.1·0.2 = -0.8 rad
            _, s = controller.predict(pushed, state=s)
        stance = s[0, STATE["in_air"]] < 0.5
        u = cfg.pi.kp * -(cfg.push_tilt + 0.03) + s[0, STATE["integral"]][0]
        leans[name] = u - s[0, STATE["touchdown"]].reshape(C.N_LEGS, 2)[stance, 0].max()
        if name == "pushed":
            state = s
    assert leans["pushed"] == pytest.approx(-cfg.pushed_lean_limit, abs=1e-9)
    assert leans["unlimited"] == pytest.approx(-cfg.pi.max_correction, abs=1e-9)
    left = []
    for _ in range(round(cfg.push_hold / dt) + 2):  # level again: the lower limit runs out
        _, state = policy.predict(obs, state=state)
        left.append(state[0, PLACEMENT["pushed"]][0])
    expected = np.maximum(cfg.push_hold - dt * np.arange(1, len(left) + 1), 0.0)
    np.testing.assert_allclose(left, expected, atol=1e-9)
    assert left[0] > 0.0 and left[-1] == 0.0
    widened = state[0, PLACEMENT["widened"]][0]  # the wider stance outlasts the lower limit
    assert widened == pytest.approx(cfg.widen_hold - dt * len(left), abs=1e-9)


def test_brace_settings_are_checked():
    with pytest.raises(ValueError, match=r"FootPlacementConfig.brace_drop must be a finite number >= 0; got -0.01"):
        FootPlacementConfig(brace_drop=-0.01)
    with pytest.raises(ValueError, match=r"FootPlacementConfig.brace_until must be in \[0, 1\]; got 1.5"):
        FootPlacementConfig(brace_until=1.5)
    with pytest.raises(ValueError, match=r"pushed_lean_limit must be in \[0, pi.max_correction = 0.17\]; got 0.2"):
        FootPlacementConfig(pushed_lean_limit=0.2)
    assert FootPlacementConfig().pi == PIConfig()  # the PI's own lean limit until a push
    assert FootPlacementConfig().pushed_lean_limit < PIConfig().max_correction


def test_the_lower_lean_limit_stays_off_on_the_undisturbed_fast_trot():
    """The 1 m/s trot tilts past ``push_tilt`` only while it speeds up from standing (its first
    second of trot); after that the PI's own lean limit holds."""
    env = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0, episode_duration=5.0)
    policy = FootPlacementPI(env)
    obs, _ = env.reset(seed=4)
    settled = env.unwrapped.config.stand_duration + 1.0
    state, start, before, after, steps = None, np.ones(1, dtype=bool), 0, 0, 0
    for _ in range(env.unwrapped.max_episode_steps):
        action, state = policy.predict(obs, state=state, episode_start=start)
        start = np.zeros(1, dtype=bool)
        lowered = int(state[0, PLACEMENT["pushed"]][0] > 0)
        if env.unwrapped.time >= settled + policy.placement_config.push_hold:
            after += lowered
            steps += 1
        else:
            before += lowered
        obs, _, terminated, truncated, _ = env.step(action)
        assert not terminated
        if truncated:
            break
    assert before > 0, "the speed-up no longer tilts past push_tilt: update this test and the docs"
    assert steps > 200 and after == 0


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
    cfg = FootPlacementConfig(widen_hold=10.0)  # the whole run
    push = cfg.push_tilt + 0.03
    wide = _stance_feet(cfg, tilt=push)
    plain = _stance_feet(replace(cfg, stance_widening_x=0.0, stance_widening_y=0.0), tilt=push)
    np.testing.assert_allclose(wide - plain, [cfg.stance_widening_x, cfg.stance_widening_y], atol=0.015)
    np.testing.assert_array_equal(_stance_feet(cfg), _stance_feet(replace(cfg, stance_widening_y=0.0)))
    fast = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    assert fast.unwrapped.gait.period < cfg.recovery_min_period
    assert not FootPlacementPI(fast, cfg)._widening.any()


def test_stance_widening_is_checked():
    with pytest.raises(ValueError, match=r"FootPlacementConfig.stance_widening_y must be a finite number >= 0"):
        FootPlacementConfig(stance_widening_y=-0.01)
    env = gym.make("QuadTrot-v0")
    with pytest.raises(ValueError, match=r"stance_widening_x must be in \[0, max_foot_offset = 0.08\] m; got 0.1"):
        FootPlacementPI(env, FootPlacementConfig(stance_widening_x=0.1))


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
    """Seeds 5002-5010 (``tune_push.py``'s tuning set), without the quick steps: with the brace, the
    lower lean limit and the wider stance after a push one of the nine falls (5007); without them
    four do (5002, 5006, 5007, 5010)."""
    without = FootPlacementConfig(
        brace_drop=0.0,
        pushed_lean_limit=PIConfig().max_correction,
        stance_widening_x=0.0,
        stance_widening_y=0.0,
        **BEFORE_QUICK,
    )
    assert _falls(without, 5002, 9).tolist() == [True, False, False, False, True, True, False, False, True]
    assert _falls(FootPlacementConfig(**BEFORE_QUICK), 5002, 9).tolist() == [False] * 5 + [True] + [False] * 3


def test_quick_steps_keep_up_a_robot_that_falls_without_them():
    """Seed 5043 goes over sideways after two pushes 0.32 s apart (below) with every other part of
    the push recovery; stepping three (or five) times as fast after a push it stays up."""
    assert _falls(FootPlacementConfig(**BEFORE_QUICK), 5043, 1).tolist() == [True]
    assert _falls(FootPlacementConfig(pushed_ki_scale=1.0, **BEFORE_KICK), 5043, 1).tolist() == [False]


def test_softer_integral_keeps_up_a_robot_that_falls_without_it():
    """Seed 40171 (one of those the softer integral was tried on) goes over with every other part of
    the push recovery; with the attitude loop integrating at a quarter of its gain for a while after
    each push it stays up."""
    assert _falls(FootPlacementConfig(pushed_ki_scale=1.0, **BEFORE_KICK), 40171, 1).tolist() == [True]
    assert _falls(FootPlacementConfig(**BEFORE_KICK), 40171, 1).tolist() == [False]


def test_odometry_trigger_keeps_up_robots_that_fall_without_it():
    """Seeds 20373 and 20740 (``push_falls.py``'s set, where the trigger was tried) go over after
    the episode's first push, just after the first switch of the pairs, with every other part of the
    push recovery: seen from the tilt only, 0.3 s late. Seen from the leg odometry they stay up."""
    for seed in (20373, 20740):
        assert _falls(FootPlacementConfig(**BEFORE_KICK), seed, 1).tolist() == [True]
        assert _falls(FootPlacementConfig(**BEFORE_FIVE), seed, 1).tolist() == [False]


def test_five_fold_quick_steps_keep_up_robots_that_fall_with_three():
    """Seeds 7018 (``tune_push.py``'s unseen set) and 20462 (``push_falls.py``'s) go over sideways
    with every part of the push recovery stepping three times as fast after a push (7018 0.59 s after
    a push 0.36 s into the half period, 20462 0.73 s after one 0.63 s into it, where the odometry
    trigger is not armed); stepping five times as fast, they stay up."""
    for seed in (7018, 20462):
        assert _falls(FootPlacementConfig(**BEFORE_FIVE), seed, 1).tolist() == [True]
        assert _falls(FootPlacementConfig(), seed, 1).tolist() == [False]


class _PushSeen:
    """FootPlacementPI, recording after each step's action the run time and whether a push was seen
    by the odometry trigger and by the tilt."""

    def __init__(self, policy: FootPlacementPI) -> None:
        self.policy, self.rows = policy, []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        action, state = self.policy.predict(obs, state=state, episode_start=episode_start)
        kicked = self.policy._kicked(state)
        tilt = np.abs(_roll_pitch(obs)).max(axis=1) > self.policy.placement_config.push_tilt
        self.rows.append((state[:, STATE["time"]][:, 0].copy(), kicked, tilt))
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
    return push, float(t[kicked.argmax()]) if kicked.any() else math.inf, float(t[tilted.argmax()])


def test_odometry_trigger_sees_a_push_before_the_tilt_does():
    """Seed 20740's first push (2.05 s, 600 N × 0.1 s towards the front right, the one it falls
    from without the trigger): every foot on the ground reads the body ``push_speed`` off its plan
    before the push is over; without the trigger the tilt passes ``push_tilt`` only 0.25 s or more
    after the push began."""
    push, first_kick, _ = _first_seen(FootPlacementConfig(), 20740)
    assert push == pytest.approx(2.05, abs=0.005)
    assert push <= first_kick <= push + 0.1
    _, never, first_tilt = _first_seen(FootPlacementConfig(**BEFORE_KICK), 20740)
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
    with pytest.raises(ValueError, match=r"push_speed_window must be in \[0, 1\]; got 1.5"):
        FootPlacementConfig(push_speed_window=1.5)
    with pytest.raises(ValueError, match=r"push_speed must be a finite number >= 0; got -0.1"):
        FootPlacementConfig(push_speed=-0.1)
    slow = gym.make("QuadTrot-v0")
    assert FootPlacementPI(slow)._kicking
    assert not FootPlacementPI(slow, FootPlacementConfig(quick_steps=1))._kicking
    assert not FootPlacementPI(slow, FootPlacementConfig(**BEFORE_KICK))._kicking
    assert not FootPlacementPI(gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0))._kicking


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
    ki = cfg.pi.ki
    np.testing.assert_array_equal(policy._integral_gain(state), [ki])
    tilted = _tilted(obs, roll=cfg.push_tilt + 0.03, pitch=0.0)
    gains = []
    for k in range(round((cfg.quick_hold + 0.5) / policy.dt)):
        _, state = policy.predict(tilted if k == 0 else obs, state=state)
        gains.append(policy._integral_gain(state)[0])
    held = round(cfg.quick_hold / policy.dt)
    assert gains[0] == gains[held - 2] == pytest.approx(cfg.pushed_ki_scale * ki)
    assert gains[-1] == ki
    assert PIAttitudeController(env)._integral_gain(state)[0] == ki
    fast = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    fast_policy = FootPlacementPI(fast, cfg)
    pushed = fast_policy.initial_state(1)
    pushed[:, PLACEMENT["quick"]] = 1.0
    assert fast_policy._integral_gain(pushed)[0] == ki


def test_softer_integral_is_checked():
    with pytest.raises(ValueError, match=r"pushed_ki_scale must be in \[0, 1\]; got 1.5"):
        FootPlacementConfig(pushed_ki_scale=1.5)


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
    tilted = _tilted(obs, roll=cfg.push_tilt + 0.03, pitch=0.0)
    weights, lifted = [], 0
    max_offset = env.unwrapped.config.max_foot_offset
    for k in range(round((cfg.quick_hold + 1.0) / policy.dt)):
        seen = tilted if k == 0 else obs
        action, state = policy.predict(seen, state=state)
        weights.append(state[0, PLACEMENT["quick_weight"]][0])
        if weights[-1] == 1.0:
            t = state[:, STATE["time"]][:, 0]
            now, plan = policy._now(t, state), policy._at(t)
            quick = policy._time_terms(t, policy._quick_planner)
            np.testing.assert_array_equal(now["swing"], quick["swing"])
            apex = (quick["progress"][0] > 0.3) & (quick["progress"][0] < 0.7)
            only_quick = quick["swing"][0] & ~plan["swing"][0] & apex
            z = action[2::3] * max_offset
            assert (z[only_quick] > 0.03).all()
            lifted += int(only_quick.any())
    weights = np.array(weights)
    ramp = round(cfg.quick_ramp / policy.dt)
    assert weights.max() == 1.0 and lifted > 10
    assert np.all(np.abs(np.diff(weights)) <= 1.0 / ramp + 1e-9)  # no jump: ramps of quick_ramp
    assert weights[-1] == 0.0 and weights[round(cfg.quick_hold / policy.dt) - 1] > 0
    fast = gym.make("QuadTrot-v0", forward_speed=1.0, lateral_speed=0.0, yaw_rate=0.0)
    assert not FootPlacementPI(fast, cfg)._quick


def test_quick_steps_stay_off_under_a_turning_command():
    """The robustness table's 0.3 rad/s turn at the paper's gait: the env times the commanded turn
    to the plan's stride, so a tilt past ``push_tilt`` does not start the quick steps (nor the softer
    integral that goes with them)."""
    env = gym.make("QuadTrot-v0", yaw_rate=0.3)
    cfg = FootPlacementConfig()
    policy = FootPlacementPI(env, cfg)
    assert policy._quick
    obs, state, _ = _walk_to(env, policy, env.unwrapped.config.stand_duration + 2.0)
    tilted = _tilted(obs, roll=cfg.push_tilt + 0.03, pitch=0.0)
    for _ in range(50):
        _, state = policy.predict(tilted, state=state)
        assert state[0, PLACEMENT["quick_weight"]][0] == 0.0
        assert policy._integral_gain(state)[0] == cfg.pi.ki  # nor the softer integral
    assert state[0, PLACEMENT["widened"]][0] > 0  # the rest of the push recovery still acts


def test_quick_steps_are_checked():
    for bad in (2, 0, 1.5):
        with pytest.raises(ValueError, match=r"quick_steps must be an odd whole number >= 1 \(1: off\); got"):
            FootPlacementConfig(quick_steps=bad)
    with pytest.raises(ValueError, match=r"quick_steps must be a finite number >= 0; got -1"):
        FootPlacementConfig(quick_steps=-1)
    with pytest.raises(ValueError, match=r"quick_ramp must be > 0"):
        FootPlacementConfig(quick_ramp=0.0)


def test_tune_push_names_the_controllers_defaults():
    """``benchmarks/tune_push.py``'s ``DEFAULTS`` row is :class:`FootPlacementConfig`'s defaults, its
    ``BEFORE_QUICK`` row differs from them only by the quick steps, ``BEFORE_WIDENING`` by the stance
    widening as well and its ``STEP_OUT`` row from ``BEFORE_QUICK`` only by the brace's step-out;
    ``BEFORE_SOFTER`` is the defaults without the softer integral after a push and the odometry
    trigger, ``BEFORE_KICK`` without the trigger as well as the five-fold quick steps, ``BEFORE_FIVE``
    without the five-fold quick steps alone."""
    module = tune_push
    assert module._config(module.DEFAULTS) == FootPlacementConfig()
    assert module._config(module.BEFORE_SOFTER) == replace(FootPlacementConfig(), pushed_ki_scale=1.0, **BEFORE_KICK)
    assert module._config(module.BEFORE_KICK) == replace(FootPlacementConfig(), **BEFORE_KICK)
    assert module._config(module.BEFORE_FIVE) == replace(FootPlacementConfig(), **BEFORE_FIVE)
    assert module.FIRST_QUICK_STEPS == BEFORE_FIVE["quick_steps"] != FootPlacementConfig().quick_steps
    before_quick = module._config(module.BEFORE_QUICK)
    assert before_quick == replace(FootPlacementConfig(), **BEFORE_QUICK)
    before = module._config(module.BEFORE_WIDENING)
    assert before == replace(before_quick, stance_widening_x=0.0, stance_widening_y=0.0)
    assert module._config(module.STEP_OUT) == replace(before_quick, brace_step_out=0.08)


def test_tune_push_reuses_only_rows_with_the_same_settings_and_seeds(tmp_path):
    """``tune_push.py --reuse``: an earlier row is taken over where its settings and seed sets are
    the same, never where one setting differs or the seeds do; a fresh run (weaker pushes too) only
    with its settings and push force recorded and equal, on the same fresh seeds."""
    module = tune_push
    seeds, fresh_seeds = {"tuning": [5000, 5159]}, [12000, 12479]
    row = {**module._settings(module.DEFAULTS), "tuning": {"falls": 0}, "slow_max_rms_tilt_deg": 0.7}
    run = {"falls": 1, "settings": module._settings(module.BEFORE_FIVE), "push_force_N": 600.0}
    path = tmp_path / "tune_push.json"
    weak = {**run, "push_force_N": 400.0}
    fresh = {"seeds": fresh_seeds, "x": run}
    path.write_text(json.dumps({"seeds": seeds, "rows": [row], "fresh": fresh, "fresh_weaker_pushes_N": {"400": weak}}))
    earlier = module.Earlier(path, seeds, fresh_seeds)
    assert earlier.row(module._settings(module.DEFAULTS))["reused"]
    assert earlier.row(module._settings(module.BEFORE_FIVE)) is None  # the quick steps differ
    assert earlier.run(module._settings(module.BEFORE_FIVE), 600.0)["falls"] == 1
    assert earlier.run(module._settings(module.BEFORE_FIVE), 500.0) is None
    assert earlier.run(module._settings(module.DEFAULTS), 600.0) is None
    assert earlier.run(module._settings(module.BEFORE_FIVE), 400.0)["push_force_N"] == 400.0
    assert earlier.taken == 3
    other = module.Earlier(path, {"tuning": [5000, 5099]}, [12000, 12239])
    assert other.row(module._settings(module.DEFAULTS)) is None
    for force in (600.0, 400.0):
        assert other.run(module._settings(module.BEFORE_FIVE), force) is None
    assert module.Earlier(None, seeds, fresh_seeds).row(module._settings(module.DEFAULTS)) is None


def test_push_falls_reads_the_push_behind_each_fall():
    """``benchmarks/push_falls.py`` on two of ``tune_push.py``'s falls without the quick steps: 5007
    goes over diagonally after its first push, 5043 sideways after a second push 0.32 s behind the first, neither with the
    stance widened yet (the first push had not tilted 5043 past the trigger)."""
    module = push_falls
    before = FootPlacementConfig(**BEFORE_QUICK)  # seed 5043 stays up with the quick steps
    (first,) = module.run(5007, 1, before)["falls"]
    assert (first["push"], first["widened_at_push"], first["mode"]) == (1, False, "diagonal")
    assert first["since_previous_push_s"] is None
    (second,) = module.run(5043, 1, before)["falls"]
    assert (second["push"], second["widened_at_push"], second["mode"]) == (2, False, "side")
    assert second["since_previous_push_s"] == pytest.approx(0.32, abs=0.005)
    assert second["fell_s"] == pytest.approx(second["push_s"] + second["push_to_fall_s"], abs=1e-3)
    assert module.fall_mode(30.0, 10.0) == "side" and module.fall_mode(5.0, -20.0) == "front/back"


def test_push_falls_sweep_variants_are_valid_settings():
    """Every variant ``benchmarks/push_falls.py --sweep`` runs is a FootPlacementConfig the controller
    accepts (a renamed field would fail here, not after a sweep's first rows)."""
    module = push_falls
    env = gym.make("QuadTrot-v0")
    for changes in module.SWEEP:
        FootPlacementPI(env, FootPlacementConfig(**changes))
    assert {} in module.SWEEP and {"brace_step_out": 0.08} in module.SWEEP


def test_push_falls_trace_follows_one_robot_to_its_fall():
    """``push_falls.py --trace``: seed 5007 without the quick steps (it falls, above), written every
    other step from 2 s on and at the fall, each foot's contact, plan, brace, height and offset."""
    module = push_falls
    result, md = module.trace(5007, 2.0, BEFORE_QUICK)
    rows = result["rows"]
    assert result["fell"] and result["pushes"][0]["at_s"] < rows[-1]["t_s"]
    assert rows[0]["t_s"] >= 2.0 and np.allclose(np.diff([r["t_s"] for r in rows[:-1]]), 0.02)
    assert all(len(r[k]) == C.N_LEGS for r in rows for k in ("contact", "planned_stance", "braced", "foot_z_cm"))
    assert math.hypot(rows[-1]["roll_deg"], rows[-1]["pitch_deg"]) > 30  # the fall's step, written too
    assert len(md) == 6 + len(rows)
    assert result["config_changes"] == BEFORE_QUICK and "FootPlacementConfig changes" in md[2]


def test_push_falls_report_of_a_run_without_falls_says_so():
    """A plain ``push_falls.py`` run in which no robot fell reports the count and its interval, and
    no breakdown of falls that did not happen."""
    module = push_falls
    result = {"seeds": [30000, 30959], "config_changes": {}, "summary": module.summary([], 960), "falls": []}
    md = module.falls_report(result, 1.0)
    assert md[-1].endswith("0 falls of 960 (0.0%; 95 % Wilson interval 0.0% to 0.4%).")
    assert not any("None" in line or "Of the falls" in line for line in md)
