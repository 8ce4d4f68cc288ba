"""The push recovery as one component (:mod:`controllers.push_recovery`): its nested settings, its
named state, one decision per step read back by the PI's hooks, and the named variants of
``benchmarks/variants.json``. What each part does to a pushed robot is in ``test_brace.py``."""

from __future__ import annotations

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import quadtrot_env  # noqa: F401
from benchmarks import push_falls, tune_push
from benchmarks.variants import variant_changes, variant_config, variant_description, variant_names
from controllers import FootPlacementConfig, FootPlacementPI, PushRecoveryConfig
from controllers.foot_placement import PLACEMENT_STATE
from controllers.pi_attitude import PI_STATE
from controllers.push_recovery import RECOVERY_STATE, RecoveryStep
from quadtrot_env.observation import OBS_SLICES


def test_every_variant_builds_a_valid_config_the_controller_accepts():
    env = gym.make("QuadTrot-v0")
    names = variant_names()
    assert len(names) == len(set(names)) and "defaults" in names
    for name in names:
        config = variant_config(name)
        assert isinstance(config, FootPlacementConfig) and isinstance(config.recovery, PushRecoveryConfig)
        assert variant_description(name)
        FootPlacementPI(env, config)
    assert variant_config("defaults") == FootPlacementConfig()
    with pytest.raises(KeyError, match="no variant 'nope'"):
        variant_changes("nope")


def test_the_variants_are_the_earlier_stages_of_the_push_recovery():
    """Each stage differs from the next by the part that came after it."""
    default = FootPlacementConfig()

    def recovery(**changes) -> FootPlacementConfig:
        return replace(default, recovery=replace(default.recovery, **changes))

    assert variant_config("before_five") == recovery(quick_steps=3)
    assert variant_config("before_kick") == recovery(quick_steps=3, push_speed=0.0)
    assert variant_config("before_softer") == recovery(quick_steps=3, push_speed=0.0, ki_scale=1.0)
    before_quick = recovery(quick_steps=1, push_speed=0.0, ki_scale=1.0)
    assert variant_config("before_quick") == before_quick
    assert variant_config("before_widening") == replace(
        before_quick, recovery=replace(before_quick.recovery, widening_x=0.0, widening_y=0.0)
    )
    assert variant_config("step_out") == replace(
        before_quick, recovery=replace(before_quick.recovery, brace_step_out=0.08)
    )
    low_ki = variant_config("low_ki_throughout")
    assert low_ki.pi.ki == default.recovery.ki_scale * default.pi.ki
    assert replace(low_ki, pi=default.pi) == variant_config("before_softer")


def test_the_benchmarks_name_variants_of_the_file():
    names = set(variant_names())
    assert set(tune_push.VARIANTS) <= names and set(tune_push.FRESH) <= names
    assert {push_falls.SWEEP_BASE, push_falls.CADENCE_VARIANT} <= names
    assert tune_push.settings("defaults")["quick"] == FootPlacementConfig().recovery.quick_steps
    assert tune_push.settings("low_ki_throughout")["ki"] == 10.0 and "ki" not in tune_push.settings("defaults")


def test_the_state_is_named_and_its_timers_are_floats():
    assert FootPlacementPI.layout.names == PI_STATE.names + PLACEMENT_STATE.names + RECOVERY_STATE.names
    assert FootPlacementPI.state_size == FootPlacementPI.layout.size
    assert RECOVERY_STATE.flags == {"brace"}
    for timer in ("lean_left", "widen_left", "quick_left", "quick_weight", "kick_steps"):
        assert RECOVERY_STATE.shapes[timer] == () and timer not in FootPlacementPI.layout.flags


def _tilted(obs: np.ndarray, roll: float) -> np.ndarray:
    out = obs.copy()
    out[OBS_SLICES["gravity"]] = (0.0, -math.sin(roll), -math.cos(roll))
    return out


def test_one_decision_per_step_and_the_hooks_read_it_back_without_changing_anything():
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env)
    steps: list[RecoveryStep] = []
    update = policy.recovery.update

    def recorded(*args):
        steps.append(update(*args))
        return steps[-1]

    policy.recovery.update = recorded
    obs, _ = env.reset(seed=3)
    state = None
    for k in range(round((env.unwrapped.config.stand_duration + 2.05) / env.unwrapped.dt)):
        pushed = k * env.unwrapped.dt > env.unwrapped.config.stand_duration + 2.0
        action, state = policy.predict(_tilted(obs, 0.1) if pushed else obs, state=state)
        obs, *_ = env.step(action)
        assert len(steps) == k + 1  # one update per step
    step, cfg = steps[-1], policy.placement_config
    assert step.push_seen.all()
    before = state.copy()
    np.testing.assert_array_equal(policy._lean_limit(state), step.lean_limit)
    np.testing.assert_array_equal(step.lean_limit, [cfg.recovery.lean_limit])
    np.testing.assert_array_equal(policy._integral_gain(state), step.integral_gain)
    np.testing.assert_array_equal(step.integral_gain, [cfg.recovery.ki_scale * cfg.pi.ki])
    down, _ = policy._kept_down(state)
    np.testing.assert_array_equal(down, step.braced)
    np.testing.assert_array_equal(state, before)  # the hooks are pure reads
    status = policy.recovery_status(state)
    assert status.recovering.all() and status.lean_left[0] == pytest.approx(cfg.recovery.lean_hold)
    assert steps[0].widening.shape == (1, 4, 2) and not steps[0].widening.any()
