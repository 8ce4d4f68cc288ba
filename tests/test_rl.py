"""RL plumbing (fast): a tiny PPO run trains, saves, loads and evaluates; the shipped agent runs;
``rl_vs_pi.py`` runs on one seed. Long training stays out of the test suite."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from quadtrot_env.agents import load_agent
from quadtrot_env.evaluation import episode_metrics, run_episode
from quadtrot_env.train import load_hyperparams
from quadtrot_env.train import main as train_main

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "benchmarks" / "agents" / "ppo_residual_push"

TINY_PPO = """
QuadTrot-v0:
  n_envs: 1
  n_timesteps: 256
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 128
  batch_size: 64
  n_epochs: 1
  policy_kwargs: "dict(log_std_init=-3.5, net_arch=[32, 32])"
"""


def test_zoo_hyperparams_parse_for_both_algorithms():
    import torch

    for algo in ("ppo", "sac"):
        hp = load_hyperparams(algo)
        assert hp["policy"] == "MlpPolicy" and isinstance(hp["policy_kwargs"], dict)
        assert hp["n_timesteps"] > 0
    shipped = load_hyperparams("ppo", path=SHIPPED / "hyperparams.yml")  # a string YAML wraps over two lines
    assert shipped["policy_kwargs"] == {
        "log_std_init": -3.5,
        "ortho_init": True,
        "activation_fn": torch.nn.ELU,
        "net_arch": {"pi": [128, 128], "vf": [128, 128]},
    }
    assert shipped["normalize"] == {"norm_obs": True, "norm_reward": True, "gamma": 0.99}


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('touch pwned')",
        "dict(net_arch=().__class__.__base__.__subclasses__())",
        "dict(activation_fn=nn.Module)",
        "dict(**{'a': 1})",
        "dict(f=(lambda: 1))",
        "dict(net_arch=[64, 64]",
    ],
)
def test_hyperparams_strings_are_parsed_not_evaluated(tmp_path, text):
    hp = tmp_path / "ppo.yml"
    hp.write_text(f"QuadTrot-v0:\n  n_timesteps: 10\n  policy_kwargs: {json.dumps(text)}\n")
    with pytest.raises(ValueError, match=r"ppo.yml: policy_kwargs: .*(is not allowed|is not a Python expression)"):
        load_hyperparams("ppo", path=hp)
    assert not (tmp_path / "pwned").exists()


def test_hyperparams_may_be_yaml_mappings(tmp_path):
    import torch

    hp = tmp_path / "ppo.yml"
    hp.write_text("QuadTrot-v0:\n  policy_kwargs: {activation_fn: nn.Tanh, net_arch: [8]}\n  normalize: true\n")
    parsed = load_hyperparams("ppo", path=hp)
    assert parsed["policy_kwargs"] == {"activation_fn": torch.nn.Tanh, "net_arch": [8]} and parsed["normalize"] is True


def test_short_ppo_run_trains_saves_loads_and_evaluates(tmp_path):
    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO)
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "128"]
    args += ["--eval-episodes", "1", "--env-kwargs", json.dumps({"episode_duration": 1.5, "base_policy": "pi"})]
    run = train_main(args)
    assert run.name.startswith("QuadTrot-v0__ppo__0__")
    for name in ("model.zip", "vecnormalize.pkl", "env_kwargs.json", "hyperparams.yml", "training_curve.png"):
        assert (run / name).is_file(), name
    assert "eval/agent_rms_attitude_deg" in (run / "progress.csv").read_text()
    agent = load_agent(run)
    assert agent.env_kwargs["base_policy"] == "pi" and agent.obs_rms is not None
    env = gym.make("QuadTrot-v0", **agent.env_kwargs)
    m = episode_metrics(run_episode(env, agent, seed=0), 1.0, 2.0)
    assert np.isfinite(m["rms_attitude_deg"])


def test_shipped_agent_loads_and_runs_one_episode():
    agent = load_agent(SHIPPED / "model.zip")
    assert (SHIPPED / "model.zip").stat().st_size < 5 * 2**20
    env = gym.make("QuadTrot-v0", **agent.env_kwargs)
    traj = run_episode(env, agent, seed=2000)
    assert not traj.fell and not traj.physics_error and len(traj.time) == 900


def test_evaluate_cli_runs_the_shipped_agent(tmp_path, capsys):
    from quadtrot_env.cli import main

    out = tmp_path / "eval.json"
    assert main(["evaluate", "--policy", str(SHIPPED / "model.zip"), "--episodes", "1", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["env_kwargs"]["base_policy"] == "pi" and result["summary"]


def test_rl_vs_pi_runs_on_one_seed(tmp_path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        spec = importlib.util.spec_from_file_location("rl_vs_pi", ROOT / "benchmarks" / "rl_vs_pi.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        result = module.main(["--seeds", "1", "--cases", "push", "--workers", "1", "--out", str(tmp_path)])
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    row = result["results"]["push"]
    assert set(row) == {"open_loop", "pi", "agent"} and row["agent"]["episodes"] == 1
    assert (tmp_path / "rl_vs_pi.md").is_file() and (tmp_path / "rl_vs_pi.png").is_file()


def test_short_sac_run_trains_and_its_agent_loads(tmp_path):
    hp = tmp_path / "sac.yml"
    hp.write_text(
        "QuadTrot-v0:\n  n_envs: 1\n  n_timesteps: 200\n  policy: 'MlpPolicy'\n  learning_starts: 50\n"
        '  batch_size: 32\n  buffer_size: 1000\n  policy_kwargs: "dict(net_arch=[16, 16])"\n'
    )
    args = ["--algo", "sac", "--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0"]
    run = train_main([*args, "--env-kwargs", json.dumps({"episode_duration": 1.0})])
    assert run.name.startswith("QuadTrot-v0__sac__0__")
    agent = load_agent(run)
    assert agent.obs_rms is None and type(agent.model).__name__ == "SAC"
    obs, _ = gym.make("QuadTrot-v0").reset(seed=0)
    action, _ = agent.predict(obs)
    assert action.shape == (12,) and np.all(np.abs(action) <= 1)
