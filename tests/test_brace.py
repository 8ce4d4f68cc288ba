"""FootPlacementPI's brace: a lifting foot stays on the ground while the body falls towards it."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import quadtrot_env  # noqa: F401
from controllers import FootPlacementConfig, FootPlacementPI, PIConfig
from controllers.foot_placement import PLACEMENT
from quadtrot_env import constants as C
from quadtrot_env.observation import OBS_SLICES

RF, LH = C.LEG_NAMES.index("RF"), C.LEG_NAMES.index("LH")


def _tilted(obs: np.ndarray, roll: float, pitch: float) -> np.ndarray:
    """``obs`` with the IMU's gravity direction of a body rolled and pitched by these angles (rad)."""
    out = obs.copy()
    out[OBS_SLICES["gravity"]] = (math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch))
    return out


def _walk_to(env: gym.Env, policy: FootPlacementPI, t_end: float) -> tuple[np.ndarray, np.ndarray, int]:
    """The undisturbed trot up to ``t_end`` (s): the last observation, the controller state and how
    many steps had a brace on."""
    obs, _ = env.reset(seed=3)
    state, start, braced = None, np.ones(1, dtype=bool), 0
    while env.unwrapped.time < t_end - 1e-9:
        action, state = policy.predict(obs, state=state, episode_start=start)
        start = np.zeros(1, dtype=bool)
        braced += int(state[0, PLACEMENT["brace"]].any())
        obs, *_ = env.step(action)
    return obs, state, braced


def _after_lift_off(env: gym.Env, seconds: float) -> float:
    """Run time (s) ``seconds`` after the second pair (RF, LH) first lifts off."""
    gait = env.unwrapped.gait
    return env.unwrapped.config.stand_duration + gait.swing_duration + gait.handover + seconds


def test_a_lifting_foot_is_kept_down_when_the_body_falls_towards_it():
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env)
    obs, state, braced = _walk_to(env, policy, _after_lift_off(env, 0.05))
    assert braced == 0, "the brace acted on the undisturbed trot"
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
    assert env.unwrapped.gait.period < policy.placement_config.brace_min_period
    obs, state, _ = _walk_to(env, policy, _after_lift_off(env, 0.02))
    _, state = policy.predict(_tilted(obs, math.radians(5.0), math.radians(5.0)), state=state)
    assert not state[0, PLACEMENT["brace"]].any()


def test_brace_settings_are_checked():
    with pytest.raises(ValueError, match=r"FootPlacementConfig.brace_drop must be a finite number >= 0; got -0.01"):
        FootPlacementConfig(brace_drop=-0.01)
    with pytest.raises(ValueError, match=r"FootPlacementConfig.brace_until must be in \[0, 1\]; got 1.5"):
        FootPlacementConfig(brace_until=1.5)
    assert FootPlacementConfig().pi.max_correction < PIConfig().max_correction  # the lower lean limit
