"""Reference policies: SB3 predict interface, integrator reset, and the paper's floors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from controllers import OpenLoopTrot, PIAttitudeController, PIConfig
from quadtrot_env.evaluation import episode_metrics, run_episode


@pytest.fixture(scope="module")
def env():
    return gym.make("QuadTrot-v0")


def test_open_loop_returns_zeros(env):
    policy = OpenLoopTrot(env)
    obs, _ = env.reset(seed=0)
    action, state = policy.predict(obs)
    assert action.shape == (12,) and not action.any() and state is None
    batch, _ = policy.predict(np.stack([obs, obs]))
    assert batch.shape == (2, 12)


def test_pi_predict_batches_and_resets_integrator_on_episode_start(env):
    policy = PIAttitudeController(env)
    obs, _ = env.reset(seed=0)
    tilted = obs.copy()
    tilted[:3] = [0.0, -np.sin(0.05), -np.cos(0.05)]  # rolled by 0.05 rad
    _, state = policy.predict(np.stack([tilted, tilted]))
    _, state = policy.predict(np.stack([tilted, tilted]), state=state)
    assert state.shape == (2, 4) and state[0, 0] < 0  # error -roll integrates negative
    _, reset = policy.predict(np.stack([tilted, tilted]), state=state, episode_start=np.array([True, False]))
    dt, cfg = env.unwrapped.dt, policy.config
    step = cfg.stand_gain_scale * cfg.ki * -0.05 * dt  # still in the stand-up: scaled gain
    assert reset[0, 0] == pytest.approx(step) and reset[0, 3] == pytest.approx(dt)
    assert reset[1, 0] == pytest.approx(3 * step) and reset[1, 3] == pytest.approx(3 * dt)


def test_pi_integral_is_clamped_and_full_gain_after_stand_up(env):
    policy = PIAttitudeController(env)
    obs, _ = env.reset(seed=0)
    obs[:3] = [0.0, -np.sin(0.1), -np.cos(0.1)]  # rolled by 0.1 rad
    cfg, dt = policy.config, env.unwrapped.dt
    trotting = np.array([[0.0, 0.0, 0.0, env.unwrapped.config.stand_duration]])
    _, state = policy.predict(obs, state=trotting)
    assert state[0, 0] == pytest.approx(-cfg.ki * 0.1 * dt)
    for _ in range(200):
        _, state = policy.predict(obs, state=state)
    assert state[0, 0] == pytest.approx(-cfg.max_correction)


def test_pi_compensation_levels_a_roll(env):
    """A positive roll (left side up) must lower the right feet and raise the left ones."""
    policy = PIAttitudeController(env, PIConfig(ki=0.0, heading_control=False))
    obs, _ = env.reset(seed=0)
    obs[:3] = [0.0, -np.sin(0.02), -np.cos(0.02)]
    action, _ = policy.predict(obs)
    dz = action.reshape(4, 3)[:, 2]
    left, right = dz[[0, 2]], dz[[1, 3]]
    assert np.all(left > 0) and np.all(right < 0)


def test_pi_rejects_bad_config_and_obs(env):
    with pytest.raises(ValueError, match="kp"):
        PIConfig(kp=-1.0)
    with pytest.raises(ValueError, match="observation must have shape"):
        PIAttitudeController(env).predict(np.zeros(10))


def test_sb3_evaluate_policy_runs_classical_controllers():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make("QuadTrot-v0", episode_duration=1.5))
    mean, _std = evaluation.evaluate_policy(PIAttitudeController(env), env, n_eval_episodes=1)
    assert np.isfinite(mean) and mean > 0


def test_paper_floors_flat_one_seed(env):
    """The paper's experiment on one seed: PI keeps the body level, open loop does not."""
    cfg = env.unwrapped.config
    pi = episode_metrics(run_episode(env, PIAttitudeController(env), seed=0), cfg.stand_duration, cfg.gait_period)
    ol = episode_metrics(run_episode(env, OpenLoopTrot(env), seed=0), cfg.stand_duration, cfg.gait_period)
    assert not pi["fell"] and not ol["fell"]
    assert pi["max_abs_roll_deg"] <= 0.4
    assert pi["max_abs_pitch_deg"] <= 1.0
    assert pi["heading_drift_deg"] <= 0.67
    assert pi["lateral_drift_m"] <= 0.02
    assert 0.72 <= pi["forward_distance_m"] <= 0.88
    assert ol["max_abs_roll_deg"] >= 2 * pi["max_abs_roll_deg"]
    assert ol["max_abs_pitch_deg"] >= 2 * pi["max_abs_pitch_deg"]


def test_pi_walks_the_menagerie_reference_model_level(reference_xml_path):
    env = gym.make("QuadTrot-v0", xml_file=str(reference_xml_path))
    cfg = env.unwrapped.config
    pi = episode_metrics(run_episode(env, PIAttitudeController(env), seed=0), cfg.stand_duration, cfg.gait_period)
    ol = episode_metrics(run_episode(env, OpenLoopTrot(env), seed=0), cfg.stand_duration, cfg.gait_period)
    assert not pi["fell"] and pi["forward_distance_m"] > 0.6
    assert pi["rms_attitude_deg"] < 0.5 * ol["rms_attitude_deg"]


def test_pi_keeps_the_body_within_2_deg_at_half_a_metre_per_second():
    env = gym.make("QuadTrot-v0", forward_speed=0.5)
    cfg = env.unwrapped.config
    m = episode_metrics(run_episode(env, PIAttitudeController(env), seed=0), cfg.stand_duration, cfg.gait_period)
    assert not m["fell"] and m["max_abs_roll_deg"] <= 2.0 and m["max_abs_pitch_deg"] <= 2.0
    assert m["mean_speed_mps"] > 0.3
