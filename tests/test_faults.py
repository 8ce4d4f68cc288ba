"""Faults and abuse: divergence, unreachable targets, random and extreme actions, memory, close()."""

from __future__ import annotations

import gc
import os

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

ACTION_VALUES = st.one_of(
    st.floats(-1.0, 1.0),
    st.sampled_from([-1e3, 1e3, -1.0, 1.0, 0.0, -1e-300, 5.0, 1e308, -1e308]),
)


def test_physics_divergence_ends_the_episode_with_a_flag():
    env = gym.make("QuadTrot-v0")
    obs0, _ = env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e12  # a blow-up in progress
    obs, reward, terminated, truncated, info = env.step(np.zeros(12))
    assert terminated and not truncated and info["physics_error"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    assert env.observation_space.contains(obs)
    obs, _ = env.reset(seed=0)  # and the env recovers on reset
    np.testing.assert_array_equal(obs, obs0)


def test_info_after_a_divergence_reports_the_last_finite_state(tmp_path, monkeypatch, caplog):
    from quadtrot_env.evaluation import episode_metrics, run_episode

    class BlowUpAt:  # zero actions, and a blow-up injected before step ``k``
        def __init__(self, env, k):
            self.env, self.k, self.n = env, k, 0

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            self.n += 1
            if self.n == self.k:
                self.env.unwrapped.data.qvel[:] = 1e12
            return np.zeros(12), state

    monkeypatch.chdir(tmp_path)
    env = gym.make("QuadTrot-v0")
    with caplog.at_level("WARNING", logger="quadtrot_env.mujoco"):
        traj = run_episode(env, BlowUpAt(env, 151), seed=0)
    assert traj.physics_error and len(traj.time) == 151
    # MuJoCo has reset its data to the spawn pose at t ≈ 0; info keeps the state before the blow-up
    np.testing.assert_array_equal(traj.time[-1], traj.time[-2])
    np.testing.assert_array_equal(traj.base_pos[-1], traj.base_pos[-2])
    np.testing.assert_array_equal(traj.rpy[-1], traj.rpy[-2])
    assert traj.time[-1] == pytest.approx(1.5) and env.unwrapped.data.time < 0.1
    m = episode_metrics(traj)
    assert m["duration_s"] == pytest.approx(1.5) and m["forward_distance_m"] > 0.0
    # MuJoCo's warning goes to logging, and no MUJOCO_LOG.TXT is dropped into the current directory
    assert any("unstable" in r.getMessage() for r in caplog.records)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_unreachable_foot_targets_are_clamped_and_flagged():
    env = gym.make("QuadTrot-v0", max_foot_offset=0.4)
    env.reset(seed=0)
    down = np.tile([0.0, 0.0, -1.0], 4)  # 0.4 m below the walking posture: past full extension
    _, _, _, _, info = env.step(down)
    assert info["ik_clamped"]
    env.reset(seed=0)
    assert not env.step(np.zeros(12))[4]["ik_clamped"]


def test_missing_required_joint_names_it(tmp_path):
    from quadtrot_env.model import default_robot_path

    robot = default_robot_path().read_text().replace('name="RH_KFE"', 'name="RH_KNEE"')
    scene = (default_robot_path().parent / "scene.xml").read_text()
    (tmp_path / "anymal_c.xml").write_text(robot)
    (tmp_path / "scene.xml").write_text(scene)
    with pytest.raises(ValueError, match="RH_KFE"):
        gym.make("QuadTrot-v0", xml_file=str(tmp_path / "scene.xml"))


@pytest.fixture(scope="module")
def abuse_env():
    return gym.make("QuadTrot-v0", scenario="push", episode_duration=1.5)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    seed=st.integers(0, 2**31 - 1),
    actions=st.lists(arrays(np.float64, 12, elements=ACTION_VALUES), min_size=20, max_size=60),
)
def test_random_and_extreme_actions_keep_everything_finite(abuse_env, seed, actions):
    obs, _ = abuse_env.reset(seed=seed)
    for a in actions:
        obs, reward, terminated, truncated, _ = abuse_env.step(a)
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert abuse_env.observation_space.contains(obs)
        if terminated or truncated:
            obs, _ = abuse_env.reset(seed=seed + 1)


@pytest.mark.slow
def test_100k_steps_with_resets_do_not_leak_memory():
    psutil = pytest.importorskip("psutil")
    env = gym.make("QuadTrot-v0", episode_duration=2.0, max_episode_steps=None)
    process = psutil.Process(os.getpid())

    def run(steps: int) -> None:
        env.reset(seed=0)
        zero = np.zeros(12)
        for k in range(steps):
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                env.reset(seed=k)

    run(10_000)  # warm-up: caches, allocator pools
    gc.collect()
    before = process.memory_info().rss
    run(100_000)
    gc.collect()
    growth_mb = (process.memory_info().rss - before) / 2**20
    assert growth_mb <= 5.0, f"resident memory grew {growth_mb:.1f} MB over 100k steps"


def test_close_frees_the_renderer():
    os.environ.setdefault("MUJOCO_GL", "egl")
    env = gym.make("QuadTrot-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    assert env.render().shape == (48, 64, 3)
    renderer = env.unwrapped.mujoco_renderer
    assert renderer._viewers
    env.close()
    assert not renderer._viewers and renderer.viewer is None
