"""ONNX export (``quadtrot export``): onnxruntime's actions equal the SB3 agent's deterministic
``predict`` (through the same VecNormalize statistics) on observations recorded from the env, for
the shipped PPO agent and for SAC / squashed-PPO / unnormalised agents; errors name their value."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import controllers  # noqa: F401  (registers base_policy="pi", which the shipped agent runs on)
from quadtrot_env import JOYSTICK_ENV_ID
from quadtrot_env.agents import HYPERPARAMS_FILE, load_agent, save_agent
from quadtrot_env.cli import main
from quadtrot_env.export import (
    META_ENV_ID,
    TOLERANCE,
    export_onnx,
    load_onnx_policy,
    max_abs_diff,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "benchmarks" / "agents" / "ppo_residual_push" / "seed_1"
RECORDED_STEPS = 300
"""Env steps recorded per agent (a few hundred, episodes reset as they end)."""
EPISODE_S = 1.5
"""The joystick episodes of the small agents below (short: the recording crosses resets)."""


def record_observations(env: gym.Env, policy, steps: int = RECORDED_STEPS, seed: int = 7) -> np.ndarray:
    """The raw observations ``policy`` meets in ``env`` over ``steps`` steps."""
    obs, _ = env.reset(seed=seed)
    seen = []
    for _ in range(steps):
        seen.append(obs)
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    env.close()
    return np.asarray(seen)


@pytest.fixture(scope="module")
def shipped_export(tmp_path_factory) -> tuple[Path, object]:
    out = tmp_path_factory.mktemp("onnx") / "ppo.onnx"
    result = export_onnx(SHIPPED, out)
    return out, result


def test_the_shipped_ppo_agent_exports_and_onnxruntime_matches_sb3_on_recorded_observations(shipped_export):
    out, result = shipped_export
    agent = load_agent(SHIPPED)
    observations = record_observations(gym.make(agent.env_id, **agent.env_kwargs), agent)
    assert observations.shape == (RECORDED_STEPS, result.obs_dim)
    policy = load_onnx_policy(out)
    assert max_abs_diff(agent, policy, observations) <= TOLERANCE
    single, _ = policy.predict(observations[0])
    expected, _ = agent.predict(observations[0], deterministic=True)
    assert single.shape == expected.shape == (result.act_dim,) and single.dtype == np.float32
    np.testing.assert_allclose(single, expected, atol=TOLERANCE, rtol=0)
    assert (result.algo, result.env_id, result.normalized) == ("ppo", "QuadTrot-v0", True)
    assert (policy.env_id, policy.env_kwargs, policy.algo) == (agent.env_id, agent.env_kwargs, "ppo")


def test_the_normalisation_is_in_the_graph(shipped_export):
    """The raw network on the raw observation acts otherwise: the file's match needs the statistics."""
    out, _ = shipped_export
    agent = load_agent(SHIPPED)
    observations = record_observations(gym.make(agent.env_id, **agent.env_kwargs), agent, steps=20)
    unnormalised, _ = agent.model.predict(observations.astype(np.float32), deterministic=True)
    onnx_actions, _ = load_onnx_policy(out).predict(observations)
    assert np.max(np.abs(onnx_actions - unnormalised)) > 100 * TOLERANCE


def _small_agent(folder: Path, model, normalize: bool) -> Path:
    """An agent folder for ``model`` on the joystick, with statistics from the env's own
    observations (a non-trivial mean and variance) when ``normalize``."""
    env_kwargs = {"episode_duration": EPISODE_S}
    vecnorm = None
    if normalize:
        venv = DummyVecEnv([lambda: gym.make(JOYSTICK_ENV_ID, **env_kwargs)])
        vecnorm = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=5.0)
        seen = record_observations(gym.make(JOYSTICK_ENV_ID, **env_kwargs), model, steps=100, seed=3)
        vecnorm.obs_rms.update(seen)
    save_agent(folder, model, vecnorm, env_kwargs, JOYSTICK_ENV_ID)
    (folder / HYPERPARAMS_FILE).write_text(f"{JOYSTICK_ENV_ID}:\n  normalize: {str(normalize).lower()}\n")
    return folder


SMALL_AGENTS = {
    "sac": (SAC, {"policy_kwargs": {"net_arch": [32, 32]}, "learning_starts": 0}, True),
    "ppo-squashed-sde": (PPO, {"use_sde": True, "policy_kwargs": {"squash_output": True, "net_arch": [16]}}, True),
    "ppo-unnormalised-tanh": (PPO, {"policy_kwargs": {"net_arch": [24, 24]}}, False),
}


@pytest.mark.parametrize("name", sorted(SMALL_AGENTS))
def test_sac_squashed_and_unnormalised_agents_match_sb3_on_recorded_observations(name, tmp_path):
    algo, kwargs, normalize = SMALL_AGENTS[name]
    model = algo("MlpPolicy", gym.make(JOYSTICK_ENV_ID), seed=1, device="cpu", **kwargs)
    folder = _small_agent(tmp_path / name, model, normalize)
    result = export_onnx(folder, tmp_path / f"{name}.onnx")
    agent = load_agent(folder)
    observations = record_observations(gym.make(JOYSTICK_ENV_ID, **agent.env_kwargs), agent)
    assert max_abs_diff(agent, load_onnx_policy(result.path), observations) <= TOLERANCE
    assert result.normalized == normalize and result.algo == name.split("-")[0]


def test_sac_actions_are_rescaled_to_a_non_unit_action_space(tmp_path):
    """SB3's ``unscale_action`` (``low + 0.5 (a + 1) (high - low)``) on a box that is not [-1, 1]."""
    low, high = np.full(12, -0.2, np.float32), np.full(12, 0.6, np.float32)
    env = gym.wrappers.RescaleAction(gym.make(JOYSTICK_ENV_ID), min_action=low, max_action=high)
    model = SAC("MlpPolicy", env, seed=2, device="cpu", policy_kwargs={"net_arch": [8]})
    folder = _small_agent(tmp_path / "sac", model, normalize=True)
    result = export_onnx(folder, tmp_path / "sac.onnx")
    actions, _ = load_onnx_policy(result.path).predict(np.zeros((5, result.obs_dim)))
    assert actions.min() >= -0.2 - TOLERANCE and actions.max() <= 0.6 + TOLERANCE
    assert result.max_abs_diff <= TOLERANCE


def test_the_cli_exports_and_evaluates_the_onnx_file(shipped_export, tmp_path, capsys):
    out = tmp_path / "cli.onnx"
    assert main(["export", str(SHIPPED), "--onnx", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}: PPO policy for QuadTrot-v0, observation 53 -> action 12" in printed
    report = tmp_path / "eval.json"
    kwargs = json.dumps({"episode_duration": 1.0})
    args = ["evaluate", "--policy", str(out), "--episodes", "1", "--env-kwargs", kwargs, "--json", str(report)]
    assert main(args) == 0
    assert json.loads(report.read_text())["env_kwargs"]["base_policy"] == "pi"  # the agent's own env


def _error(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_export_errors_name_the_missing_file_the_folder_and_the_algorithm(tmp_path, capsys):
    missing = tmp_path / "nowhere"
    assert f"SB3 model not found: {missing}" in _error(["export", str(missing), "--onnx", "x.onnx"], capsys)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert f"SB3 model not found in {empty}" in _error(["export", str(empty), "--onnx", "x.onnx"], capsys)
    td3 = TD3("MlpPolicy", gym.make(JOYSTICK_ENV_ID), device="cpu", policy_kwargs={"net_arch": [8]})
    folder = _small_agent(tmp_path / "td3", td3, normalize=False)
    message = _error(["export", str(folder), "--onnx", str(tmp_path / "td3.onnx")], capsys)
    assert "not a stable-baselines3 PPO or SAC model" in message and "stable_baselines3.td3.policies" in message
    wrong = _error(["export", str(SHIPPED), "--onnx", str(tmp_path / "out.txt")], capsys)
    assert "must end in .onnx" in wrong and "out.txt" in wrong


def test_load_onnx_policy_refuses_missing_unreadable_and_foreign_files(shipped_export, tmp_path):
    with pytest.raises(FileNotFoundError, match="ONNX policy not found"):
        load_onnx_policy(tmp_path / "none.onnx")
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a readable ONNX model"):
        load_onnx_policy(junk)
    import onnx

    out, _ = shipped_export
    foreign = onnx.load(str(out))
    del foreign.metadata_props[:]
    onnx.save(foreign, str(tmp_path / "foreign.onnx"))
    with pytest.raises(ValueError, match=f"no {META_ENV_ID} metadata"):
        load_onnx_policy(tmp_path / "foreign.onnx")
    with pytest.raises(ValueError, match="deterministically"):
        load_onnx_policy(out).predict(np.zeros(53), deterministic=False)


def test_quadtrot_benchmark_scores_an_exported_agent_on_its_own_settings(shipped_export, tmp_path):
    from quadtrot_env.benchmark import policies

    path, _ = shipped_export
    spec = policies.resolve(str(path))
    assert (spec.name, spec.kind) == ("ppo", "onnx")
    kwargs = policies.env_kwargs(spec, {"forward_speed": 1.0})
    assert kwargs["base_policy"] == "pi" and kwargs["forward_speed"] == 1.0 and "scenario" not in kwargs
    env = gym.make("QuadTrot-v0", **kwargs)
    obs, _ = env.reset(seed=0)
    action, _ = policies.build(spec, env).predict(obs)
    assert action.shape == (12,) and np.all(np.isfinite(action))
    env.close()
    (tmp_path / "junk.onnx").write_bytes(b"not onnx")
    with pytest.raises(ValueError, match=r"junk\.onnx.*not a readable ONNX model"):
        policies.resolve(str(tmp_path / "junk.onnx"))
