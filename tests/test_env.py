"""QuadTrot-v0: API conformance, determinism, rewards, errors, rendering, other models."""

from __future__ import annotations

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest

import controllers  # noqa: F401  (registers base_policy="pi")
import quadtrot_env
from quadtrot_env.evaluation import run_episode
from quadtrot_env.observation import OBS_SIZE, OBS_SLICES, OBSERVATION_STRUCTURE

os.environ.setdefault("MUJOCO_GL", "egl")


def rollout(env: gym.Env, seed: int, steps: int, action_fn=None) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for i in range(steps):
        action = np.zeros(12) if action_fn is None else action_fn(i)
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


def test_registered_and_make_both_ids():
    env = gym.make("QuadTrot-v0")
    assert env.spec.max_episode_steps == quadtrot_env.MAX_EPISODE_STEPS
    assert isinstance(env.unwrapped, quadtrot_env.QuadTrotEnv)
    env2 = gym.make("quadtrot_env:QuadTrot-v0")
    assert isinstance(env2.unwrapped, quadtrot_env.QuadTrotEnv)
    u = env.unwrapped
    assert u.frame_skip == 5 and abs(u.dt - 0.01) < 1e-12 and u.model.opt.timestep <= 0.002
    assert u.metadata["render_fps"] == 100


def test_gymnasium_check_env_passes_without_warnings():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("QuadTrot-v0").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_sb3_check_env_passes_without_warnings():
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make("QuadTrot-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_env_checker.check_env(env, warn=True)


def test_observation_structure_matches_space():
    env = gym.make("QuadTrot-v0")
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (sum(OBSERVATION_STRUCTURE.values()),)
    assert env.unwrapped.observation_structure == OBSERVATION_STRUCTURE
    g = obs[OBS_SLICES["gravity"]]
    np.testing.assert_allclose(np.linalg.norm(g), 1.0, atol=1e-6)
    assert g[2] < -0.99  # standing upright
    np.testing.assert_array_equal(obs[OBS_SLICES["command"]], [0.0, 0.0, 0.0])  # standing up: no command
    for _ in range(20):
        obs, *_ = env.step(np.zeros(12))
    np.testing.assert_array_equal(obs[OBS_SLICES["foot_contact"]], 1.0)  # all four feet down while standing
    for _ in range(130):  # to t = 1.5 s: mid-swing of the LF+RH pair
        obs, *_ = env.step(np.zeros(12))
    np.testing.assert_allclose(obs[OBS_SLICES["command"]], [0.1, 0.0, 0.0])  # trotting at v0 = 2 s / T0
    np.testing.assert_array_equal(obs[OBS_SLICES["foot_contact"]][:3], [0.0, 1.0, 1.0])  # LF swings, RF+LH stand


def test_same_seed_identical_different_seed_differs():
    env = gym.make("QuadTrot-v0")
    a, ra = rollout(env, seed=3, steps=150)
    b, rb = rollout(env, seed=3, steps=150)
    c, _ = rollout(env, seed=4, steps=150)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(a, c)


def test_reward_is_sum_of_named_terms():
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    names = {f"reward_{n}" for n in quadtrot_env.RewardScales.__dataclass_fields__}
    for _ in range(60):
        _, reward, _, _, info = env.step(rng.uniform(-0.3, 0.3, 12))
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert set(terms) == names
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
    assert info["reward_action"] < 0 and info["reward_alive"] == 1.0


def test_reward_scales_kwarg_changes_terms():
    env = gym.make("QuadTrot-v0", reward_scales={"alive": 0.0, "torque": 0.0})
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(12))
    assert info["reward_alive"] == 0.0 and info["reward_torque"] == 0.0


def test_zero_action_is_the_plain_trot_and_walks_forward():
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    u = env.unwrapped
    x0 = u.data.qpos[0]
    info = {}
    for _ in range(900):
        _, _, terminated, truncated, info = env.step(np.zeros(12))
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert info["time"] == pytest.approx(9.0)
    assert info["base_pos"][0] - x0 > 0.6  # 0.8 m planned over the 8 s of trot
    assert not info["fell"]


def test_action_offsets_move_the_ik_targets():
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    u = env.unwrapped
    action = np.zeros(12)
    action[2] = 1.0  # LF foot up by max_foot_offset
    env.step(action)
    plan = u.planner.plan(u.data.time).position
    target = plan.copy()
    target[0, 2] += u.config.max_foot_offset
    np.testing.assert_allclose(
        u.data.ctrl[u.world.ids.actuators].reshape(4, 3), u.kinematics.inverse(target).q, atol=1e-12
    )


def test_out_of_range_action_is_clipped():
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    env.step(np.full(12, 5.0))
    ctrl_big = env.unwrapped.data.ctrl.copy()
    env.reset(seed=0)
    env.step(np.full(12, 1.0))
    np.testing.assert_array_equal(ctrl_big, env.unwrapped.data.ctrl)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_naming_index(bad):
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    action = np.zeros(12)
    action[7] = bad
    with pytest.raises(ValueError, match=r"action\[7\]"):
        env.step(action)


def test_wrong_action_shape_raises():
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(12,\)"):
        env.step(np.zeros(11))


def test_unknown_kwarg_and_bad_values_raise_at_make_time():
    with pytest.raises(TypeError, match=r"unknown QuadTrot-v0 argument.*allowed"):
        gym.make("QuadTrot-v0", gait_perod=2.0)
    with pytest.raises(ValueError, match=r"gait_period must be a finite number in \[0.1, 10\] s; got -1.0"):
        gym.make("QuadTrot-v0", gait_period=-1.0)
    with pytest.raises(ValueError, match="out of the leg's reach"):
        gym.make("QuadTrot-v0", step_height=0.5)
    with pytest.raises(TypeError, match="unknown reward term"):
        gym.make("QuadTrot-v0", reward_scales={"speed": 1.0})


def test_missing_xml_file_raises_file_not_found(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(FileNotFoundError, match=r"nope\.xml"):
        gym.make("QuadTrot-v0", xml_file=str(missing))


def test_kwargs_override_config():
    env = gym.make("QuadTrot-v0", gait_period=1.6, step_length=0.08, frame_skip=4)
    u = env.unwrapped
    assert u.config.gait_period == 1.6 and u.gait.speed == pytest.approx(0.1)
    assert u.dt == pytest.approx(0.008) and u.metadata["render_fps"] == 125


def test_rgb_array_frame_renders():
    env = gym.make("QuadTrot-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    env.step(np.zeros(12))
    frame = env.render()
    env.close()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image


def test_make_vec_steps():
    envs = gym.make_vec("QuadTrot-v0", num_envs=2)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, OBS_SIZE)
    obs, rewards, _terminated, _truncated, _ = envs.step(np.zeros((2, 12)))
    assert obs.shape == (2, OBS_SIZE) and rewards.shape == (2,)
    assert np.all(np.isfinite(obs))
    envs.close()


def test_reference_model_runs(reference_xml_path):
    env = gym.make("QuadTrot-v0", xml_file=str(reference_xml_path))
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs))
    info = {}
    for _ in range(300):
        obs, _, terminated, _, info = env.step(np.zeros(12))
        assert not terminated
    # the reference starts facing -x: forward progress is along the reset heading, not world x
    assert info["base_pos"][0] < -0.05
    assert abs(info["heading_error_deg"]) < 10


@pytest.mark.parametrize(
    ("kwargs", "steps"),
    [({"episode_duration": 12.0}, 1200), ({"frame_skip": 1}, 4500), ({"frame_skip": 3, "episode_duration": 1.0}, 167)],
)
def test_episode_lasts_episode_duration_whatever_frame_skip(kwargs, steps):
    env = gym.make("QuadTrot-v0", **kwargs)
    assert env.spec.max_episode_steps == env.unwrapped.max_episode_steps == steps
    env.reset(seed=0)
    n, info, truncated = 0, {}, False
    while not truncated:
        _, _, terminated, truncated, info = env.step(np.zeros(12))
        assert not terminated
        n += 1
    duration = env.unwrapped.config.episode_duration
    assert n == steps and duration - 1e-9 <= info["time"] < duration + env.unwrapped.dt


def test_vector_envs_truncate_at_episode_duration():
    from gymnasium.utils.env_checker import check_env

    envs = gym.make_vec("QuadTrot-v0", num_envs=2, episode_duration=0.5)
    envs.reset(seed=0)
    for k in range(50):
        _, _, terminated, truncated, _ = envs.step(np.zeros((2, 12)))
        assert not terminated.any() and truncated.all() == (k == 49)
    envs.close()
    env_util = pytest.importorskip("stable_baselines3.common.env_util")
    venv = env_util.make_vec_env("QuadTrot-v0", n_envs=1, env_kwargs={"episode_duration": 0.3})
    venv.reset()
    dones = [venv.step(np.zeros((1, 12)))[2][0] for _ in range(30)]
    assert dones == [False] * 29 + [True]
    check_env(gym.make("QuadTrot-v0", episode_duration=0.3).unwrapped, skip_render_check=True)


def test_copies_are_independent_envs_that_replay_a_fresh_one(tmp_path, monkeypatch):
    import copy
    import pickle
    import shutil

    from quadtrot_env.model import assets_dir

    for name in ("scene.xml", "anymal_c.xml"):
        shutil.copy(assets_dir() / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    kwargs = {"xml_file": "scene.xml", "scenario": "noisy_imu", "base_policy": "pi", "episode_duration": 1.5}
    env = gym.make("QuadTrot-v0", **kwargs)  # a relative xml_file resolves against the current directory
    fresh, _ = rollout(gym.make("QuadTrot-v0", **kwargs), seed=5, steps=120)
    env.reset(seed=1)
    for _ in range(30):
        env.step(np.full(12, 0.1))
    state = env.unwrapped.data.qpos.copy()
    blob = pickle.dumps(env)
    assert len(blob) < 4096  # the constructor arguments, not MuJoCo's buffers
    monkeypatch.chdir(tmp_path.parent)  # the copy does not depend on the current directory
    for twin in (copy.deepcopy(env), pickle.loads(blob)):
        assert twin.unwrapped.data is not env.unwrapped.data and twin.spec == env.spec
        replay, _ = rollout(twin, seed=5, steps=120)
        np.testing.assert_array_equal(replay, fresh)  # IMU, heading and all: live, not frozen copies
        np.testing.assert_array_equal(env.unwrapped.data.qpos, state)  # the original is untouched
    _, _, _, _, info = env.step(np.full(12, 0.1))  # and still steps from where it was
    assert info["time"] == pytest.approx(0.31)
    # an env of the shipped model records no path, so its pickle loads under another install too
    assert b"xml_file" not in pickle.dumps(gym.make("QuadTrot-v0", episode_duration=1.5))


def test_rgb_array_camera_follows_the_robot():
    from controllers import PIAttitudeController

    env = gym.make("QuadTrot-v0", render_mode="rgb_array", width=160, height=120, forward_speed=0.5)
    traj = run_episode(env, PIAttitudeController(env), seed=0)
    assert traj.base_pos[-1, 0] - traj.base_pos[0, 0] > 2.0  # far from where the episode started
    u = env.unwrapped
    frame = env.render()
    rgba = u.model.geom_rgba.copy()
    u.model.geom_rgba[u.model.geom_bodyid != 0, 3] = 0.0  # the same view without the robot
    empty = env.render()
    u.model.geom_rgba[:] = rgba
    env.close()
    robot = np.abs(frame.astype(int) - empty.astype(int)).sum(axis=-1) > 30
    rows, cols = np.nonzero(robot)
    assert robot.mean() > 0.02, "the robot is not in the last frame"
    assert 40 < cols.mean() < 120 and 30 < rows.mean() < 90  # near the centre of the 160×120 frame
