"""SB3 on the native batch: BatchVecEnv is DummyVecEnv over gym.make envs, step for step, and
``quadtrot train --vec batch`` trains PPO and SAC (VecNormalize included) on it."""

from __future__ import annotations

import json
import time

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from quadtrot_env.sb3 import BatchVecEnv
from quadtrot_env.train import main as train_main

KWARGS = {"episode_duration": 0.4, "scenario": "push", "domain_randomization": True}


def _pair(n: int = 3, seed: int = 5, env_id: str = "QuadTrot-v0", kwargs: dict | None = None):
    kwargs = KWARGS if kwargs is None else kwargs
    dummy = make_vec_env(f"quadtrot_env:{env_id}", n_envs=n, seed=seed, env_kwargs=kwargs)
    batch = BatchVecEnv(n, kwargs, env_id=env_id)
    batch.seed(seed)
    return dummy, batch


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [("QuadTrot-v0", KWARGS), ("QuadTrotJoystick-v0", {**KWARGS, "episode_duration": 1.4, "command_interval": 0.1})],
)
def test_batch_vec_env_steps_as_dummy_vec_env(env_id, kwargs):
    dummy, batch = _pair(env_id=env_id, kwargs=kwargs)
    np.testing.assert_array_equal(batch.reset(), dummy.reset())
    rng = np.random.default_rng(2)
    episodes = 0
    for _ in range(100 if env_id == "QuadTrot-v0" else 300):
        actions = rng.uniform(-1, 1, (3, 12)).astype(np.float32)
        obs_b, rew_b, done_b, info_b = batch.step(actions)
        obs_d, rew_d, done_d, info_d = dummy.step(actions)
        np.testing.assert_array_equal(obs_b, obs_d)
        np.testing.assert_array_equal(rew_b, rew_d)
        assert rew_b.dtype == rew_d.dtype == np.float32
        np.testing.assert_array_equal(done_b, done_d)
        for i in np.flatnonzero(done_d):
            episodes += 1
            np.testing.assert_array_equal(info_b[i]["terminal_observation"], info_d[i]["terminal_observation"])
            assert info_b[i]["TimeLimit.truncated"] == info_d[i]["TimeLimit.truncated"]
    assert episodes >= 3
    assert batch.observation_space == dummy.observation_space and batch.action_space == dummy.action_space
    batch.close()
    dummy.close()


def test_ppo_learns_the_same_on_the_batch_as_on_dummy_vec_env():
    """Same seeds, same hyperparameters: the same rollouts, so the same weights, bit for bit."""
    import torch
    from stable_baselines3 import PPO

    weights = []
    for venv in _pair(n=2):
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True)
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=2, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [16, 16]})  # fmt: skip
        model.learn(256)
        weights.append(torch.cat([p.detach().flatten() for p in model.policy.parameters()]).numpy())
    np.testing.assert_array_equal(weights[0], weights[1])


TINY_PPO = """
QuadTrot-v0:
  n_envs: 4
  n_timesteps: 256
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 32
  batch_size: 64
  n_epochs: 1
  policy_kwargs: "dict(net_arch=[16, 16])"
"""

TINY_SAC = """
QuadTrot-v0:
  n_envs: 4
  n_timesteps: 200
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 40
  batch_size: 32
  buffer_size: 1000
  policy_kwargs: "dict(net_arch=[16, 16])"
"""


@pytest.mark.parametrize(("algo", "yaml"), [("ppo", TINY_PPO), ("sac", TINY_SAC)])
def test_train_vec_batch_trains_ppo_and_sac_with_vecnormalize(tmp_path, algo, yaml):
    from quadtrot_env.agents import load_agent

    hp = tmp_path / f"{algo}.yml"
    hp.write_text(yaml)
    args = ["--algo", algo, "--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0"]
    run = train_main([*args, "--vec", "batch", "--n-envs", "4", "--env-kwargs", json.dumps({"episode_duration": 0.3})])
    stats = json.loads((run / "training_stats.json").read_text())
    assert stats["env_steps"] >= 200 and "--vec batch" in (run / "command.txt").read_text()
    agent = load_agent(run)
    assert agent.obs_rms is not None and agent.obs_rms.count > 200
    assert "rollout/ep_rew_mean" in (run / "progress.csv").read_text()  # VecMonitor's episode statistics


def test_train_vec_subproc_still_runs_worker_envs(tmp_path):
    hp = tmp_path / "ppo.yml"
    hp.write_text(
        TINY_PPO.replace("n_envs: 4", "n_envs: 1").replace("256", "64").replace("batch_size: 64", "batch_size: 32")
    )
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0", "--vec", "subproc"]
    run = train_main([*args, "--env-kwargs", json.dumps({"episode_duration": 0.3})])
    assert json.loads((run / "training_stats.json").read_text())["env_steps"] >= 64


class _SlowEnv(gym.Env):
    """A one-number env whose step takes at least ``SLEEP_S``."""

    SLEEP_S = 0.005
    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        time.sleep(self.SLEEP_S)
        return np.asarray(action, np.float32), 1.0, False, False, {}


def test_step_timer_adds_up_the_wrapped_steps_and_changes_nothing():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from quadtrot_env.sb3 import StepTimer

    timed = StepTimer(DummyVecEnv([_SlowEnv, _SlowEnv]))  # two envs stepped in turn: 2 sleeps a step
    assert timed.reset().shape == (2, 1) and timed.steps == 0 and timed.step_s == 0.0
    for i in range(5):
        obs = timed.step(np.full((2, 1), 0.1 * i, np.float32))[0]
        np.testing.assert_array_equal(obs, np.full((2, 1), 0.1 * i, np.float32))
    assert timed.steps == 5
    assert 5 * 2 * _SlowEnv.SLEEP_S <= timed.step_s < 5 * 2 * _SlowEnv.SLEEP_S + 1.0
    batch = BatchVecEnv(2, KWARGS)
    batch.seed(3)
    outer = StepTimer(VecNormalize(StepTimer(batch)))
    outer.reset()
    outer.step(np.zeros((2, 12), np.float32))
    assert outer.steps == outer.venv.venv.steps == 1 and outer.step_s >= outer.venv.venv.step_s > 0
    outer.close()


def _episode_lengths(batch: BatchVecEnv, steps: int) -> tuple[list[list[int]], list[np.ndarray]]:
    """Per robot, the lengths of the episodes it ended in ``steps`` zero-action steps, and every
    step's observations."""
    lengths: list[list[int]] = [[] for _ in range(batch.num_envs)]
    age = np.zeros(batch.num_envs, dtype=int)
    seen = [batch.reset()]
    for _ in range(steps):
        obs, _, dones, infos = batch.step(np.zeros((batch.num_envs, 12), np.float32))
        age += 1
        for i in np.flatnonzero(dones):
            assert infos[i]["TimeLimit.truncated"] and infos[i]["terminal_observation"].shape == obs[i].shape
            lengths[i].append(int(age[i]))
            age[i] = 0
        seen.append(obs)
    return lengths, seen


def test_stagger_starts_cuts_each_first_episode_once_at_a_seeded_step_and_changes_nothing_before():
    kwargs = {"episode_duration": 0.4}
    plain = BatchVecEnv(8, kwargs)
    full = plain.venv.max_episode_steps
    runs = []
    for _ in range(2):
        staggered = BatchVecEnv(8, kwargs, stagger_starts=True)
        staggered.seed(3)
        runs.append(_episode_lengths(staggered, 3 * full))
        staggered.close()
    plain.seed(3)
    plain_lengths, plain_seen = _episode_lengths(plain, 3 * full)
    (lengths, seen), (lengths_again, seen_again) = runs
    assert lengths == lengths_again and all(np.array_equal(a, b) for a, b in zip(seen, seen_again, strict=True))
    assert all(p == [full, full, full] for p in plain_lengths)
    first = [robot[0] for robot in lengths]
    assert all(1 <= n <= full for n in first) and len(set(first)) >= 4  # spread over the episode
    assert all(robot[1:] and set(robot[1:]) == {full} for robot in lengths)  # later episodes are whole
    for i, cut in enumerate(first):  # up to its cut a robot walks the plain env's episode, bit for bit
        np.testing.assert_array_equal(np.array([s[i] for s in seen[:cut]]), np.array([s[i] for s in plain_seen[:cut]]))
    plain.close()


@pytest.mark.parametrize(
    ("value", "vec", "message"),
    [("1", "batch", "stagger_starts must be true or false; got 1"), ("true", "subproc", "needs --vec batch")],
)
def test_a_run_refuses_a_stagger_starts_it_cannot_honour(tmp_path, value, vec, message):
    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO + f"  stagger_starts: {value}\n")
    with pytest.raises(SystemExit, match=message):
        train_main(["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--vec", vec])
    assert not any(p.is_dir() for p in tmp_path.iterdir())  # refused before a run folder was made


def test_train_with_stagger_starts_records_it_and_cuts_the_first_episodes(tmp_path):
    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO + "  stagger_starts: true\n")
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0"]
    run = train_main([*args, "--env-kwargs", json.dumps({"episode_duration": 0.64})])
    assert "stagger_starts: true" in (run / "hyperparams.yml").read_text()
    rows = (run / "progress.csv").read_text().splitlines()
    header, first = rows[0].split(","), rows[1].split(",")
    length = float(first[header.index("rollout/ep_len_mean")])
    assert 0 < length < 64  # the first episodes end before the 0.64 s (64 steps) they would run


def test_kl_spikes_places_rollouts_on_the_synchronised_episodes_and_counts_the_spikes(tmp_path):
    from benchmarks import kl_spikes

    # 2,000-step episodes, a 100-step stand-up, 32-step rollouts: rollouts 0-3 and the one over
    # the episode's end (62: steps 1,984-2,015) are at a stand-up; 4 (128-159) and 61 are not
    assert [kl_spikes.at_stand_up(k, 32, 2000, 100) for k in (0, 3, 4, 61, 62, 63)] == [1, 1, 0, 0, 1, 1]
    staggered = [kl_spikes.at_stand_up(k, 32, 2000, 100, staggered=True) for k in (0, 3, 4, 61, 62, 63)]
    assert staggered == [1, 1, 0, 0, 0, 0]  # with stagger_starts only the part's first stand-up is shared
    seed = tmp_path / "method" / "seed_1"
    (seed / "resumed_64_steps").mkdir(parents=True)
    (seed / "env_id.txt").write_text("QuadTrot-v0\n")
    (seed / "env_kwargs.json").write_text(json.dumps({"episode_duration": 0.64}))  # 64 steps, stand-up 100
    (seed / "hyperparams.yml").write_text(TINY_PPO)
    rows = "time/total_timesteps,train/approx_kl\n4,\n8,2.0\n12,0.01\n"  # first row: no update yet
    for part in (seed, seed / "resumed_64_steps"):
        (part / "progress.csv").write_text(rows)
    counts = kl_spikes.count(tmp_path, threshold=1.0)
    # a stand-up longer than the episode: every rollout is at one
    assert counts == {
        "method": {"updates": 4, "at_stand_up": 4, "spikes": 2, "spikes_at_stand_up": 2, "spikes_at_first_stand_up": 2}
    }
    (seed / "env_kwargs.json").write_text(json.dumps({"episode_duration": 3.2, "stand_duration": 0.32}))
    (seed / "progress.csv").write_text("train/approx_kl\n0.5\n3.0\n")  # rollout 1 (32-63) is past the stand-up
    counts = kl_spikes.count(tmp_path, threshold=1.0)["method"]
    assert counts == {
        "updates": 4,
        "at_stand_up": 2,
        "spikes": 2,
        "spikes_at_stand_up": 1,
        "spikes_at_first_stand_up": 1,
    }
