"""RL plumbing (fast): a tiny PPO run trains, saves, loads and evaluates; the shipped agent runs;
``rl_vs_pi.py`` runs on one seed. Long training stays out of the test suite."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from benchmarks import rl_vs_pi

pytest.importorskip("stable_baselines3")

from quadtrot_env.agents import load_agent
from quadtrot_env.cli import main
from quadtrot_env.evaluation import run_episode, score_episode
from quadtrot_env.run_plan import load_hyperparams
from quadtrot_env.train import main as train_main

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "benchmarks" / "agents" / "ppo_residual_push" / "seed_1"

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


def test_the_batch_recipe_is_the_default_on_64_robots():
    """``hyperparams/ppo_batch.yml`` (the shipped agents' recipe) changes only how the 4,096 samples
    of an update are collected: 64 robots × 64 steps instead of 2 envs × 2,048."""
    default, batch = load_hyperparams("ppo"), load_hyperparams("ppo", path=ROOT / "hyperparams" / "ppo_batch.yml")
    assert batch["n_envs"] == 64
    assert batch["n_envs"] * batch["n_steps"] == default["n_envs"] * default["n_steps"]
    same = ("n_envs", "n_steps")
    assert {k: v for k, v in batch.items() if k not in same} == {k: v for k, v in default.items() if k not in same}
    assert (SHIPPED / "hyperparams.yml").read_text().count("n_envs: 64") == 1


def test_the_learning_rate_trial_changes_only_the_learning_rate():
    """``benchmarks/results/archive/lr_schedule/ppo_batch_lin.yml`` is, as its README says, the shipped
    recipe with ``learning_rate: lin_3e-4``."""
    trial_file = ROOT / "benchmarks" / "results" / "archive" / "lr_schedule" / "ppo_batch_lin.yml"
    batch, trial = (load_hyperparams("ppo", path=p) for p in (ROOT / "hyperparams" / "ppo_batch.yml", trial_file))
    assert batch.pop("learning_rate") == 3e-4 and trial.pop("learning_rate")(0.5) == pytest.approx(1.5e-4)
    assert trial == batch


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


def test_hyperparams_strings_take_dict_literals_and_a_missing_entry_is_named(tmp_path):
    hp = tmp_path / "ppo.yml"
    hp.write_text("QuadTrot-v0:\n  policy_kwargs: \"{'net_arch': {'pi': [8], 'vf': [4]}, 'log_std_init': -2.0}\"\n")
    assert load_hyperparams("ppo", path=hp)["policy_kwargs"] == {
        "net_arch": {"pi": [8], "vf": [4]},
        "log_std_init": -2.0,
    }
    with pytest.raises(KeyError, match=r"ppo.yml has no entry for Ant-v5; it has \['QuadTrot-v0'\]"):
        load_hyperparams("ppo", env_id="Ant-v5", path=hp)


def test_lin_schedules_fall_from_their_value_to_zero_and_bad_ones_are_named(tmp_path):
    hp = tmp_path / "ppo.yml"
    hp.write_text("QuadTrot-v0:\n  learning_rate: lin_3e-4\n  clip_range: lin_0.2\n  n_epochs: 4\n")
    parsed = load_hyperparams("ppo", path=hp)
    lr, clip = parsed["learning_rate"], parsed["clip_range"]
    assert [lr(p) for p in (1.0, 0.5, 0.0)] == pytest.approx([3e-4, 1.5e-4, 0.0])
    assert clip(0.25) == pytest.approx(0.05) and parsed["n_epochs"] == 4
    for bad in ("lin_", "lin_abc", "lin_-1e-3", "lin_nan", "cos_3e-4", "3e-4"):
        hp.write_text(f"QuadTrot-v0:\n  learning_rate: {json.dumps(bad)}\n")
        with pytest.raises(ValueError, match=rf"ppo.yml: learning_rate: '{bad}' is neither a number nor a schedule"):
            load_hyperparams("ppo", path=hp)


def test_a_lin_learning_rate_decays_over_the_run_and_carries_on_after_a_resume(tmp_path):
    import csv

    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO + "  learning_rate: lin_1e-3\n")
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0"]
    args += ["--checkpoint-freq", "256", "--timesteps", "512", "--env-kwargs", json.dumps({"episode_duration": 1.0})]
    run = train_main(args)
    # stopped after its first checkpoint, as if killed there
    for path in [run / "model.zip", run / "training_stats.json", *(run / "checkpoints").glob("*_512_steps*")]:
        path.unlink()
    assert train_main(["--resume", str(run), "--no-progress"]) == run
    rates = {}
    for part in (run / "progress.csv", run / "resumed_256_steps" / "progress.csv"):
        with part.open() as f:
            rows = [r for r in csv.DictReader(f) if r["train/learning_rate"]]
        # a row logs the update made one rollout (128 steps) before it
        rates[part.parent.name] = [
            (float(r["time/total_timesteps"]) - 128, float(r["train/learning_rate"])) for r in rows
        ]
    assert [steps for steps, _ in rates[run.name]] == [128, 256, 384]
    assert [steps for steps, _ in rates["resumed_256_steps"]] == [384]
    for steps, rate in rates[run.name] + rates["resumed_256_steps"]:
        assert rate == pytest.approx(1e-3 * (1 - steps / 512))


def test_eval_episodes_sets_how_many_held_out_seeds_the_eval_runs(tmp_path, monkeypatch):
    from quadtrot_env import train

    seen = []

    def spy(env_id, env_kwargs, vecnorm, freq, seeds, best_dir, stage):
        seen.append(seeds)
        return make_eval_callback(env_id, env_kwargs, vecnorm, freq, seeds, best_dir, stage)

    make_eval_callback = train.make_eval_callback
    monkeypatch.setattr(train, "make_eval_callback", spy)
    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO.replace("n_timesteps: 256", "n_timesteps: 128"))
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "128"]
    train_main([*args, "--eval-episodes", "7", "--env-kwargs", json.dumps({"episode_duration": 0.5})])
    assert seen == [list(range(1000, 1007))]  # not capped at the default 5


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory) -> Path:
    """A tiny PPO run: a residual on the PI, 1.5 s episodes, checkpoints and an eval every 128 steps."""
    tmp = tmp_path_factory.mktemp("ppo")
    hp = tmp / "ppo.yml"
    hp.write_text(TINY_PPO)
    args = ["--hyperparams", str(hp), "--out", str(tmp), "--no-progress", "--eval-freq", "128"]
    args += ["--checkpoint-freq", "128", "--eval-episodes", "1"]
    return train_main([*args, "--env-kwargs", json.dumps({"episode_duration": 1.5, "base_policy": "pi"})])


@pytest.mark.slow
def test_short_ppo_run_trains_saves_loads_and_evaluates(ppo_run):
    run = ppo_run
    assert run.name.startswith("QuadTrot-v0__ppo__0__")
    for name in ("model.zip", "vecnormalize.pkl", "env_kwargs.json", "hyperparams.yml", "training_curve.png"):
        assert (run / name).is_file(), name
    assert "eval/agent_rms_attitude_deg" in (run / "progress.csv").read_text()
    agent = load_agent(run)
    assert agent.env_kwargs["base_policy"] == "pi" and agent.obs_rms is not None
    env = gym.make("QuadTrot-v0", **agent.env_kwargs)
    m = score_episode(env, agent, seed=0)
    assert np.isfinite(m["rms_attitude_deg"])


@pytest.mark.slow
def test_a_joystick_run_trains_evaluates_on_tracking_and_loads_into_its_own_env(tmp_path, capsys):
    """``--env-id QuadTrotJoystick-v0``: the run is named for it, the in-training eval scores
    velocity tracking against FootPlacementPI, and the saved agent loads into the joystick env."""
    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO.replace("QuadTrot-v0:", "QuadTrotJoystick-v0:"))
    args = ["--env-id", "QuadTrotJoystick-v0", "--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress"]
    args += ["--eval-freq", "128", "--eval-episodes", "1", "--checkpoint-freq", "128"]
    run = train_main([*args, "--env-kwargs", json.dumps({"episode_duration": 2.0})])
    assert run.name.startswith("QuadTrotJoystick-v0__ppo__0__")
    assert (run / "env_id.txt").read_text().strip() == "QuadTrotJoystick-v0"
    log = (run / "progress.csv").read_text()
    assert "eval/agent_tracking_error_mps" in log and "eval/foot_placement_tracking_error_mps" in log
    for folder in (run, run / "checkpoints" / "model_128_steps.zip"):
        assert load_agent(folder).env_id == "QuadTrotJoystick-v0"
    capsys.readouterr()
    assert main(["evaluate", "--policy", str(run), "--episodes", "1", "--env-kwargs", '{"episode_duration": 2.0}']) == 0
    assert '"env_id": "QuadTrotJoystick-v0"' in capsys.readouterr().out


def test_an_agent_that_observes_odometry_trains_and_keeps_its_observation_in_the_benchmark(tmp_path, capsys):
    """``observe_odometry`` is the agent's own: the benchmark accepts its 57 observations and makes
    every cell's env with it, and ``quadtrot evaluate`` runs it."""
    from quadtrot_env.benchmark import policies as specs

    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO.replace("QuadTrot-v0:", "QuadTrotJoystick-v0:"))
    args = ["--env-id", "QuadTrotJoystick-v0", "--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress"]
    args += ["--eval-freq", "256", "--eval-episodes", "1", "--timesteps", "256"]
    kwargs = {"episode_duration": 1.0, "base_policy": "pi", "observe_odometry": True}
    run = train_main([*args, "--env-kwargs", json.dumps(kwargs)])
    assert load_agent(run).model.observation_space.shape == (57,)
    spec = specs.resolve(str(run))
    assert specs._own_settings(spec)["observe_odometry"] is True
    capsys.readouterr()
    assert main(["evaluate", "--policy", str(run), "--episodes", "1"]) == 0
    assert '"env_id": "QuadTrotJoystick-v0"' in capsys.readouterr().out


def test_tracking_score_reads_the_commands_of_the_episode():
    from controllers import FootPlacementPI, OpenLoopTrot
    from quadtrot_env.train_eval import tracking_score

    env = gym.make("QuadTrotJoystick-v0", episode_duration=4.0)
    tracked = tracking_score(env, FootPlacementPI(env), [3])
    loose = tracking_score(env, OpenLoopTrot(env), [3])
    assert tracked["falls"] == 0 and 0 < tracked["tracking_error_mps"] < loose["tracking_error_mps"]


def test_a_curriculum_stage_goes_on_from_the_checkpoint_with_its_env_kwargs_recorded(tmp_path):
    """``--resume RUN --stage-env-kwargs``: the run counts on from its newest checkpoint on the
    stage's scenario (here 0.5 s episodes instead of 1 s), records it in ``stages.json`` and
    ``env_kwargs.json``, and a plain ``--resume`` later stays on that stage."""
    import csv

    from quadtrot_env.train import read_stages

    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO)
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0"]
    args += ["--checkpoint-freq", "256", "--timesteps", "512", "--env-kwargs", json.dumps({"episode_duration": 1.0})]
    run = train_main(args)
    for path in [run / "model.zip", run / "training_stats.json", *(run / "checkpoints").glob("*_512_steps*")]:
        path.unlink()  # stopped after its first checkpoint
    with pytest.raises(SystemExit, match="--stage-env-kwargs starts a curriculum stage of a run: give the run"):
        train_main([*args, "--stage-env-kwargs", '{"episode_duration": 0.5}'])
    with pytest.raises(SystemExit, match=r"--stage-env-kwargs must be a non-empty JSON object; got \[1\]"):
        train_main(["--resume", str(run), "--stage-env-kwargs", "[1]"])
    with pytest.raises(ValueError, match="episode_duration"):  # checked before anything is written
        train_main(["--resume", str(run), "--stage-env-kwargs", '{"episode_duration": -1}'])
    assert read_stages(run) == [{"from_env_steps": 0, "env_kwargs": {"episode_duration": 1.0}}]
    assert train_main(["--resume", str(run), "--no-progress", "--stage-env-kwargs", '{"episode_duration": 0.5}']) == run
    assert read_stages(run) == [
        {"from_env_steps": 0, "env_kwargs": {"episode_duration": 1.0}},
        {"from_env_steps": 256, "env_kwargs": {"episode_duration": 0.5}},
    ]
    assert json.loads((run / "env_kwargs.json").read_text()) == {"episode_duration": 0.5}
    assert load_agent(run).env_kwargs == {"episode_duration": 0.5}
    with (run / "resumed_256_steps" / "progress.csv").open() as f:
        lengths = [float(r["rollout/ep_len_mean"]) for r in csv.DictReader(f)]
    # SB3 keeps its window of episode lengths in the checkpoint: the stage's 50-step episodes pull
    # the mean below the first stage's 100
    assert 50.0 < lengths[-1] < lengths[0] < 100.0
    assert json.loads((run / "training_stats.json").read_text())["env_steps"] == 512
    from benchmarks import ship_agents

    ship_agents.main(["staged", str(run), "--agents", str(tmp_path / "agents")])
    seed = tmp_path / "agents" / "staged" / "seed_0"  # a run folder that resumes on the last stage
    assert read_stages(seed) == read_stages(run)
    assert ship_agents.RunPlan.from_run(seed).env_kwargs == {"episode_duration": 0.5}


def test_timesteps_with_resume_carries_a_finished_run_on_to_a_higher_total(tmp_path):
    """``--resume RUN --timesteps N`` trains a finished run on from its newest checkpoint to ``N``
    (recorded in its hyperparams.yml); its own total does nothing more, and a lower one is refused."""
    import yaml

    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO)
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0"]
    run = train_main(
        [*args, "--checkpoint-freq", "256", "--timesteps", "256", "--env-kwargs", '{"episode_duration": 1.0}']
    )
    with pytest.raises(SystemExit, match="--timesteps 128: the run's total is already 256 env steps"):
        train_main(["--resume", str(run), "--timesteps", "128"])
    assert train_main(["--resume", str(run), "--timesteps", "256"]) == run  # its own total: nothing to do
    assert json.loads((run / "training_stats.json").read_text())["env_steps"] == 256
    assert train_main(["--resume", str(run), "--no-progress", "--timesteps", "512"]) == run
    assert json.loads((run / "training_stats.json").read_text())["env_steps"] == 512
    assert yaml.safe_load((run / "hyperparams.yml").read_text())["QuadTrot-v0"]["n_timesteps"] == 512
    assert (run / "checkpoints" / "model_512_steps.zip").is_file()
    assert train_main(["--resume", str(run), "--no-progress"]) == run  # finished again: nothing to do


def _shipped_tiny_run(tmp_path: Path, checkpoint_freq: int) -> Path:
    """A 512-step tiny PPO run (1 s episodes, an eval every 128 steps) shipped as method ``m``: its
    seed folder."""
    from benchmarks import ship_agents

    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO)
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "128"]
    args += ["--checkpoint-freq", str(checkpoint_freq), "--eval-episodes", "1", "--timesteps", "512"]
    run = train_main([*args, "--env-kwargs", json.dumps({"episode_duration": 1.0})])
    ship_agents.main(["m", str(run), "--agents", str(tmp_path / "agents")])
    return tmp_path / "agents" / "m" / "seed_0"


def test_a_shipped_seed_folder_carried_to_its_total_keeps_its_shipped_agent(tmp_path):
    """The top of a shipped seed folder is the shipped agent (its ``eval.json`` says which): when
    ``--resume`` carries the folder to its total, the run's final agent goes to ``final/``."""
    from benchmarks import ship_agents

    seed = _shipped_tiny_run(tmp_path, checkpoint_freq=256)
    shipped = (seed / "model.zip").read_bytes()
    assert (seed / "eval.json").is_file() and train_main(["--resume", str(seed), "--no-progress"]) == seed
    assert (seed / "model.zip").read_bytes() == shipped and (seed / "final" / "model.zip").is_file()
    assert ship_agents.best_source(seed, "QuadTrot-v0") in (seed, seed / "best")


def test_from_agent_branches_a_shipped_run_at_its_agent_and_sets_the_rest_aside(tmp_path):
    """``--resume SEED --from-agent --timesteps N``: the run goes on from its shipped agent's step
    ``S`` (not its newest checkpoint), in a new stage, with what came after ``S`` set aside."""
    from benchmarks import ship_agents
    from quadtrot_env.train import read_stages

    seed = _shipped_tiny_run(tmp_path, checkpoint_freq=128)
    at = json.loads((seed / "eval.json").read_text())["env_steps"]
    with pytest.raises(SystemExit, match="--from-agent branches a run from its agent: give the run with --resume"):
        train_main(["--resume", str(seed), "--from-agent"])
    with pytest.raises(SystemExit, match=f"--timesteps {at} is not above the agent's {at} env steps"):
        train_main(["--resume", str(seed), "--from-agent", "--timesteps", str(at)])
    before = sorted(p.name for p in (seed / "checkpoints").iterdir())
    stage = ["--stage-env-kwargs", '{"episode_duration": 0.5}']
    assert (
        train_main(["--resume", str(seed), "--from-agent", "--timesteps", str(at + 256), *stage, "--no-progress"])
        == seed
    )
    aside = seed / f"branched_off_{at}_steps"
    assert sorted(p.name for p in (aside / "checkpoints").iterdir()) == [
        n for n in before if f"_{at}_" in n or "512" in n
    ]
    assert json.loads((seed / "training_stats.json").read_text())["env_steps"] == at + 256
    assert (seed / f"resumed_{at}_steps").is_dir()
    assert not (aside / "stages.json").exists()  # a one-stage run: no stages to set aside
    assert read_stages(seed) == [
        {"from_env_steps": 0, "env_kwargs": {"episode_duration": 1.0}},
        {"from_env_steps": at, "env_kwargs": {"episode_duration": 0.5}},
    ]
    # the steps the set-aside branch trained past its agent count too: 512 - at of them
    assert ship_agents.trained(seed)["env_steps"] == at + 256 + (512 - at)
    # another stage tried from the same agent sets the first try aside beside the earlier branch
    again = ["--resume", str(seed), "--from-agent", "--timesteps", str(at + 128), "--no-progress"]
    assert train_main([*again, "--stage-env-kwargs", '{"episode_duration": 0.75}']) == seed
    second = seed / f"branched_off_{at}_steps_2"
    assert (second / f"resumed_{at}_steps").is_dir() and (aside / "checkpoints").is_dir()
    assert read_stages(seed)[-1] == {"from_env_steps": at, "env_kwargs": {"episode_duration": 0.75}}
    assert ship_agents.trained(seed)["env_steps"] == at + 128 + 256 + (512 - at)


def test_from_agent_into_a_wider_observation_widens_the_agent_which_acts_as_before(tmp_path):
    """A stage that turns ``observe_odometry`` on widens the branch's agent: zero weights and Adam
    moments for the new inputs (the same actions on the old fields), the new fields' statistics
    measured on its rollouts; the branch trains and its agent loads with 57 observations."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.save_util import load_from_zip_file

    from quadtrot_env.agents import read_vecnormalize
    from quadtrot_env.observation import OBSERVATION, observation_layout
    from quadtrot_env.sb3 import BatchVecEnv
    from quadtrot_env.widen import check_prefix, widen_checkpoint

    seed = _shipped_tiny_run(tmp_path, checkpoint_freq=256)
    wide = tmp_path / "wide"
    wide.mkdir()
    trained = seed / "checkpoints"  # the run's newest checkpoint: Adam has moments by then
    shutil.copyfile(trained / "model_512_steps.zip", wide / "model.zip")
    shutil.copyfile(trained / "model_vecnormalize_512_steps.pkl", wide / "vecnormalize.pkl")
    venv = BatchVecEnv(4, {"episode_duration": 1.0, "observe_odometry": True})
    venv.seed(3)
    widen_checkpoint(wide / "model.zip", wide / "vecnormalize.pkl", venv, warmup_steps=20)
    old, new = PPO.load(trained / "model_512_steps.zip", device="cpu"), PPO.load(wide / "model.zip", device="cpu")
    old_norm = read_vecnormalize(trained / "model_vecnormalize_512_steps.pkl")
    new_norm = read_vecnormalize(wide / "vecnormalize.pkl")
    assert new.observation_space.shape == (57,) and new_norm.obs_rms.mean.shape == (57,)
    np.testing.assert_array_equal(new_norm.obs_rms.mean[:53], old_norm.obs_rms.mean)
    assert np.all(new_norm.obs_rms.var[53:] != 1.0)  # measured, not left at their initial (0, 1)
    obs = venv.reset()
    for _ in range(10):
        a_old, _ = old.predict(old_norm.normalize_obs(obs[:, :53]), deterministic=True)
        a_new, _ = new.predict(new_norm.normalize_obs(obs), deterministic=True)
        np.testing.assert_allclose(a_new, a_old, rtol=0, atol=1e-6)
        obs, _, _, _ = venv.step(a_new)
    venv.close()
    _, params, _ = load_from_zip_file(wide / "model.zip", device="cpu")
    first = params["policy"]["mlp_extractor.policy_net.0.weight"]
    assert first.shape[1] == 57 and not first[:, 53:].any()
    moments = params["policy.optimizer"]["state"][1]  # the state of parameter 1, that weight
    assert moments["exp_avg"].shape == first.shape and not moments["exp_avg_sq"][:, 53:].any()
    with pytest.raises(ValueError, match="the new observation must be the old one with fields appended"):
        check_prefix(observation_layout(True), OBSERVATION)

    at = json.loads((seed / "eval.json").read_text())["env_steps"]
    stage = ["--stage-env-kwargs", '{"observe_odometry": true}']
    train_main(["--resume", str(seed), "--from-agent", "--timesteps", str(at + 256), *stage, "--no-progress"])
    assert load_agent(seed / "final").model.observation_space.shape == (57,)


def test_the_widening_measures_the_new_fields_over_a_whole_episode_not_the_stand_up(tmp_path):
    """The new fields' normalisation is the training stream's: measured over one whole episode per
    robot, its variance is the episode's, not the 1 s stand-up's (where the odometry reads ~0)."""
    from stable_baselines3 import PPO

    from quadtrot_env.agents import read_vecnormalize
    from quadtrot_env.sb3 import BatchVecEnv
    from quadtrot_env.widen import episode_steps, widen_checkpoint

    seed = _shipped_tiny_run(tmp_path, checkpoint_freq=256)
    trained = seed / "checkpoints"
    shutil.copyfile(trained / "model_512_steps.zip", tmp_path / "model.zip")
    shutil.copyfile(trained / "model_vecnormalize_512_steps.pkl", tmp_path / "vecnormalize.pkl")
    venv = BatchVecEnv(4, {"episode_duration": 3.0, "observe_odometry": True})  # 1 s stand-up, 2 s trot
    venv.seed(5)
    assert episode_steps(venv) == 300
    widen_checkpoint(tmp_path / "model.zip", tmp_path / "vecnormalize.pkl", venv)
    measured = read_vecnormalize(tmp_path / "vecnormalize.pkl").obs_rms.var[53:]
    old = PPO.load(trained / "model_512_steps.zip", device="cpu")
    old_norm = read_vecnormalize(trained / "model_vecnormalize_512_steps.pkl")
    venv.seed(5)
    obs, rows = venv.reset(), []
    for _ in range(300):  # the same episodes again: the widened agent acts as the old one
        rows.append(obs[:, 53:])
        action, _ = old.predict(old_norm.normalize_obs(obs[:, :53]), deterministic=True)
        obs, _, _, _ = venv.step(action)
    venv.close()
    rows = np.stack(rows)
    np.testing.assert_allclose(measured, rows.reshape(-1, 4).var(axis=0), rtol=1e-3)
    stand_up = rows[:100].reshape(-1, 4).var(axis=0)
    assert np.all(measured > 5 * stand_up)  # the stand-up alone would over-scale them


def test_the_in_training_eval_keeps_agents_that_trot_and_ranks_later_stages_first():
    from quadtrot_env.train_eval import EVAL_TASKS, TROT_EVAL_FRACTION

    joystick, attitude = EVAL_TASKS["QuadTrotJoystick-v0"], EVAL_TASKS["QuadTrot-v0"]

    def ev(score, trot=1.0, falls=0.0, stage=0):
        return {
            "tracking_error_mps": score,
            "rms_attitude_deg": score,
            "trot_fraction": trot,
            "falls": falls,
            "stage": stage,
        }

    assert (
        joystick.better(ev(0.2), None) and joystick.better(ev(0.1), ev(0.2)) and not joystick.better(ev(0.3), ev(0.2))
    )
    assert not joystick.better(ev(0.1, trot=TROT_EVAL_FRACTION - 0.01), ev(0.2))  # tracks better, trots less
    assert joystick.better(ev(0.1, trot=TROT_EVAL_FRACTION), ev(0.2))
    assert not joystick.better(ev(0.1, falls=1.0), ev(0.2))
    assert joystick.better(ev(0.3), ev(0.2, trot=0.5))  # a trotting agent replaces one that does not
    assert joystick.better(ev(0.3, stage=1), ev(0.2)) and not joystick.better(ev(0.1), ev(0.2, stage=1))
    assert attitude.better(ev(0.1, trot=0.0), ev(0.2))  # QuadTrot-v0 ranks by tilt alone


def test_held_command_trots_counts_the_episodes_meeting_every_trot_floor():
    from controllers import FootPlacementPI, OpenLoopTrot
    from quadtrot_env.benchmark.suites import COMMANDS
    from quadtrot_env.train_eval import held_command_trots

    env = gym.make("QuadTrotJoystick-v0")
    placed = held_command_trots("QuadTrotJoystick-v0", {"push_force": 400.0}, FootPlacementPI(env), [1000])
    loose = held_command_trots("QuadTrotJoystick-v0", {}, OpenLoopTrot(env), [1000])
    assert placed["trot_fraction"] * len(COMMANDS) == round(placed["trot_fraction"] * len(COMMANDS))
    assert placed["trot_fraction"] > loose["trot_fraction"]


def test_init_from_starts_a_new_run_from_an_agent(ppo_run, tmp_path):
    from stable_baselines3 import PPO

    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO)
    args = ["--hyperparams", str(hp), "--out", str(tmp_path), "--no-progress", "--eval-freq", "0", "--seed", "3"]
    run = train_main([*args, "--timesteps", "128", "--init-from", str(ppo_run / "best")])
    assert run.parent == tmp_path and run != ppo_run
    assert PPO.load(run / "model.zip").num_timesteps == 128  # its own step count
    from quadtrot_env.agents import read_vecnormalize

    before = read_vecnormalize(ppo_run / "best" / "vecnormalize.pkl").obs_rms.count
    after = read_vecnormalize(run / "vecnormalize.pkl").obs_rms.count
    assert before + 128 <= after <= before + 130  # the agent's statistics went on, not from scratch


def _stats_mean(path: Path) -> np.ndarray:
    from quadtrot_env.agents import read_vecnormalize

    return read_vecnormalize(path).obs_rms.mean


def test_checkpoints_and_best_folder_load_with_their_own_normalization(ppo_run):
    ckpt = ppo_run / "checkpoints"
    agent = load_agent(ckpt / "model_128_steps.zip")
    np.testing.assert_array_equal(agent.obs_rms.mean, _stats_mean(ckpt / "model_vecnormalize_128_steps.pkl"))
    assert not np.array_equal(agent.obs_rms.mean, _stats_mean(ppo_run / "vecnormalize.pkl"))
    assert agent.env_kwargs == json.loads((ppo_run / "env_kwargs.json").read_text())  # from the run folder
    best = load_agent(ppo_run / "best")
    np.testing.assert_array_equal(best.obs_rms.mean, _stats_mean(ppo_run / "best" / "vecnormalize.pkl"))
    assert best.env_kwargs["base_policy"] == "pi"


def test_an_agent_without_its_statistics_or_env_kwargs_does_not_load(ppo_run, tmp_path, capsys):
    import shutil

    lone = tmp_path / "copy" / "checkpoints"
    lone.mkdir(parents=True)
    shutil.copy(ppo_run / "checkpoints" / "model_128_steps.zip", lone)
    with pytest.raises(FileNotFoundError, match=r"no env kwargs .*env_kwargs.json"):
        load_agent(lone / "model_128_steps.zip")
    shutil.copy(ppo_run / "env_kwargs.json", lone.parent)
    shutil.copy(ppo_run / "hyperparams.yml", lone.parent)  # says normalize: the statistics must be found
    with pytest.raises(FileNotFoundError, match=r"trained with normalize.*model_vecnormalize_128_steps.pkl"):
        load_agent(lone / "model_128_steps.zip")
    (lone / "model_vecnormalize_128_steps.pkl").write_bytes(b"not a pickle")
    with pytest.raises(ValueError, match=r"model_vecnormalize_128_steps.pkl: not readable VecNormalize statistics"):
        load_agent(lone / "model_128_steps.zip")
    assert main(["evaluate", "--policy", str(lone / "model_128_steps.zip"), "--episodes", "1"]) == 2
    assert "model_vecnormalize_128_steps.pkl: not readable" in capsys.readouterr().err  # a sentence, no traceback


def test_rl_zoo3_run_folders_and_checkpoints_load_with_their_statistics(ppo_run, tmp_path):
    import shutil
    from collections import OrderedDict

    import yaml

    zoo = tmp_path / "logs" / "ppo" / "QuadTrot-v0_1"  # rl-zoo3's layout (written as rl-zoo3 writes it)
    (zoo / "QuadTrot-v0").mkdir(parents=True)
    shutil.copy(ppo_run / "model.zip", zoo / "QuadTrot-v0.zip")
    shutil.copy(ppo_run / "checkpoints" / "model_128_steps.zip", zoo / "rl_model_128_steps.zip")
    shutil.copy(ppo_run / "vecnormalize.pkl", zoo / "QuadTrot-v0" / "vecnormalize.pkl")
    config = OrderedDict([("n_timesteps", 256), ("normalize", "dict(norm_obs=True, norm_reward=True)")])
    args = OrderedDict([("algo", "ppo"), ("env", "QuadTrot-v0"), ("env_kwargs", {"base_policy": "pi"})])
    (zoo / "QuadTrot-v0" / "config.yml").write_text(yaml.dump(config))
    (zoo / "QuadTrot-v0" / "args.yml").write_text(yaml.dump(args))
    final = load_agent(zoo)
    np.testing.assert_array_equal(final.obs_rms.mean, _stats_mean(ppo_run / "vecnormalize.pkl"))
    assert final.env_kwargs == {"base_policy": "pi"}
    with pytest.warns(UserWarning, match="using .*QuadTrot-v0/vecnormalize.pkl"):  # rl-zoo3 keeps one set
        checkpoint = load_agent(zoo / "rl_model_128_steps.zip")
    assert checkpoint.obs_rms is not None and checkpoint.env_kwargs == {"base_policy": "pi"}
    (zoo / "QuadTrot-v0" / "vecnormalize.pkl").unlink()
    with pytest.raises(FileNotFoundError, match="trained with normalize"):
        load_agent(zoo)


def test_shipped_agent_loads_and_runs_one_episode():
    agent = load_agent(SHIPPED / "model.zip")
    assert (SHIPPED / "model.zip").stat().st_size < 5 * 2**20
    env = gym.make("QuadTrot-v0", **agent.env_kwargs)
    traj = run_episode(env, agent, seed=2000)
    assert not traj.fell and not traj.physics_error and len(traj.time) == 900


def test_evaluate_cli_runs_the_shipped_agent(tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--policy", str(SHIPPED / "model.zip"), "--episodes", "1", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["env_kwargs"]["base_policy"] == "pi" and result["summary"]


@pytest.mark.slow
def test_rl_vs_pi_runs_on_one_seed(tmp_path):
    result = rl_vs_pi.main(
        ["--agents", str(SHIPPED), "--seeds", "1", "--cases", "push", "--workers", "1", "--out", str(tmp_path)]
    )
    row = result["results"]["push"]
    assert set(row) == {"open_loop", "pi", "per_agent", "agents"} and row["per_agent"][0]["episodes"] == 1
    assert row["agents"]["training_seeds"] == 1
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


TINY_SAC = """
QuadTrot-v0:
  n_envs: 1
  n_timesteps: 2400
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 100
  train_freq: 20
  batch_size: 32
  buffer_size: 5000
  policy_kwargs: "dict(net_arch=[16, 16])"
"""


@pytest.mark.slow
def test_a_run_killed_with_sigkill_resumes_from_its_latest_checkpoint(tmp_path):
    import csv
    import signal
    import subprocess
    import time

    from stable_baselines3.common.save_util import load_from_pkl

    hp = tmp_path / "sac.yml"
    hp.write_text(TINY_SAC)
    args = ["--algo", "sac", "--hyperparams", str(hp), "--out", str(tmp_path / "runs"), "--no-progress"]
    args += ["--eval-freq", "0", "--checkpoint-freq", "400", "--env-kwargs", json.dumps({"episode_duration": 1.0})]
    proc = subprocess.Popen([sys.executable, "-m", "quadtrot_env.cli", "train", *args], stdout=subprocess.DEVNULL)

    def whole(stats: Path) -> bool:  # SB3 writes a checkpoint's VecNormalize statistics last
        try:
            load_from_pkl(stats)
        except Exception:  # a file cut off anywhere: EOFError, UnpicklingError, ...
            return False
        return True

    deadline = time.monotonic() + 120
    try:  # kill once the second checkpoint is whole (its statistics file appears before it is written)
        while not any(whole(p) for p in tmp_path.glob("runs/*/checkpoints/model_vecnormalize_800_steps.pkl")):
            assert proc.poll() is None and time.monotonic() < deadline, "training ended before its second checkpoint"
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    (run,) = (tmp_path / "runs").iterdir()
    for name in ("command.txt", "env_kwargs.json", "hyperparams.yml"):  # written before the first step
        assert (run / name).is_file(), name
    assert not (run / "model.zip").exists()
    # the latest whole checkpoint (the kill can land while a later one is half written, and
    # resuming skips that one)
    stats_files = (run / "checkpoints").glob("model_vecnormalize_*_steps.pkl")
    killed_at = max(int(p.name.split("_")[2]) for p in stats_files if whole(p))

    with pytest.raises(SystemExit, match=r"refusing .*--env-kwargs \{\"episode_duration\": 2.0\}"):
        train_main(["--resume", str(run), "--env-kwargs", json.dumps({"episode_duration": 2.0})])
    with pytest.raises(SystemExit, match=r"--timesteps 1000: the run's total is already 2400 env steps"):
        train_main(["--resume", str(run), "--timesteps", "1000"])
    # the original options, repeated, are fine, and so are runtime knobs that do not change the run
    assert train_main([*args, "--resume", str(run), "--torch-threads", "1"]) == run

    stats = json.loads((run / "training_stats.json").read_text())
    assert stats["env_steps"] == 2400 and stats["resumed_at_env_steps"] >= killed_at >= 800
    steps = sorted(int(p.name.split("_")[1]) for p in (run / "checkpoints").glob("model_*_steps.zip"))
    assert steps == list(range(400, 2401, 400))  # numbering went on from the checkpoint
    buffer = load_from_pkl(run / "checkpoints" / "model_replay_buffer_2400_steps.pkl")
    # the killed run's transitions were carried over (SB3 checkpoints before storing that step's own)
    assert buffer.size() == 2400 - 2
    with (run / f"resumed_{stats['resumed_at_env_steps']}_steps" / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert float(rows[0]["time/total_timesteps"]) > stats["resumed_at_env_steps"]
    assert {float(r["rollout/ep_len_mean"]) for r in rows} == {100.0}  # the run's own 1 s episodes
    assert load_agent(run).obs_rms is not None and (run / "training_curve.png").is_file()


def test_a_total_below_one_rollout_is_refused_and_a_ragged_one_rounds_up_to_what_runs():
    from quadtrot_env.run_plan import RunPlan, parse_args

    # hyperparams/ppo.yml: n_steps 2048, so 64 robots collect 131,072 steps a rollout
    with pytest.raises(SystemExit, match=r"--timesteps 8192 is less than one PPO collection round \(131072 env"):
        RunPlan.from_args(parse_args(["--env-id", "QuadTrotJoystick-v0", "--n-envs", "64", "--timesteps", "8192"]))
    plan = RunPlan.from_args(parse_args(["--n-envs", "2", "--timesteps", "5000"]))
    assert plan.total == plan.hyperparams["n_timesteps"] == 2 * 2048 * 2  # two rollouts, recorded as they run
    sac = RunPlan.from_args(parse_args(["--algo", "sac", "--n-envs", "3", "--timesteps", "100"]))
    assert sac.total == 102


def test_hyperparams_by_bare_name_come_from_the_shipped_files_and_missing_entries_are_named(tmp_path, monkeypatch):
    from quadtrot_env.run_plan import RunPlan, hyperparams_dir, parse_args

    monkeypatch.chdir(tmp_path)  # away from the repository's hyperparams/
    plan = RunPlan.from_args(parse_args(["--hyperparams", "ppo_batch.yml", "--timesteps", "8192"]))
    assert plan.hyperparams["n_steps"] == load_hyperparams("ppo", path=hyperparams_dir() / "ppo_batch.yml")["n_steps"]
    with pytest.raises(SystemExit, match=r"has no entry for QuadTrotJoystick-v0; it has \['QuadTrot-v0'\]"):
        RunPlan.from_args(parse_args(["--hyperparams", "ppo_batch.yml", "--env-id", "QuadTrotJoystick-v0"]))
    with pytest.raises(SystemExit, match=r"nope.yml not found; the shipped ones are \['ppo.yml', 'ppo_batch.yml'"):
        RunPlan.from_args(parse_args(["--hyperparams", "nope.yml"]))


def test_a_run_that_cannot_start_leaves_no_folder(tmp_path):
    hp = tmp_path / "sac.yml"
    hp.write_text(TINY_SAC)
    base = ["--algo", "sac", "--hyperparams", str(hp), "--out", str(tmp_path / "runs"), "--no-progress"]
    with pytest.raises(ValueError, match="episode_duration"):
        train_main([*base, "--env-kwargs", json.dumps({"episode_duration": -1})])
    with pytest.raises(SystemExit, match="not a quadtrot train run folder"):
        train_main(["--resume", str(tmp_path)])
    assert not (tmp_path / "runs").exists()


def test_train_rejects_bad_runtime_options_before_making_a_run_folder(tmp_path, capsys):
    out = ["--out", str(tmp_path / "runs"), "--no-progress"]
    with pytest.raises(SystemExit, match=r"--torch-threads must be a whole number >= 1; got 0"):
        train_main([*out, "--torch-threads", "0"])
    for option, value, low in (
        ("--timesteps", "0", 1),  # not "the YAML's total"
        ("--timesteps", "-5", 1),
        ("--timesteps", "nan", 1),
        ("--n-envs", "0", 1),  # not "the YAML's n_envs"
        ("--checkpoint-freq", "0", 1),  # not "every step"
        ("--eval-freq", "-1", 0),
    ):
        with pytest.raises(SystemExit, match=rf"{option} must be a whole number >= {low}; got {value}"):
            train_main([*out, option, value])
    for episodes in ("0", "1001"):  # the eval seeds run from 1000 and must stay below the test seeds (2000)
        with pytest.raises(SystemExit, match=rf"--eval-episodes must be in \[1, 1000\]; got {episodes}"):
            train_main([*out, "--eval-episodes", episodes])
    with pytest.raises(SystemExit):
        train_main([*out, "--vec", "gpu"])
    assert "invalid choice: 'gpu'" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_runs_started_in_the_same_second_get_their_own_folders(tmp_path):
    from quadtrot_env.train import _new_run_dir

    name = "QuadTrot-v0__ppo__0__1700000000"
    first = _new_run_dir(tmp_path, name)
    first.mkdir()
    second = _new_run_dir(tmp_path, name)
    assert first.name == name and second.name == f"{name}_2"


def test_ctrl_c_says_how_to_resume(tmp_path, monkeypatch):
    import quadtrot_env.train

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(quadtrot_env.train, "_learn", interrupted)
    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY_PPO)
    with pytest.raises(SystemExit, match=r"interrupted at 0 env steps.*quadtrot train --resume .*QuadTrot-v0__ppo__0"):
        train_main(["--hyperparams", str(hp), "--out", str(tmp_path / "runs"), "--no-progress", "--eval-freq", "0"])


def test_the_fast_batch_hyperparams_change_only_the_batch_shape():
    """``hyperparams/ppo_batch_fast.yml`` is ``ppo.yml`` in rsl_rl's shape (its comment): 256 robots x
    32 steps, 5 epochs of 4 minibatches, on both tasks."""
    fast_file = ROOT / "hyperparams" / "ppo_batch_fast.yml"
    for env_id in ("QuadTrot-v0", "QuadTrotJoystick-v0"):
        default, fast = load_hyperparams("ppo", env_id), load_hyperparams("ppo", env_id, path=fast_file)
        assert (fast["n_envs"], fast["n_steps"], fast["n_epochs"]) == (256, 32, 5)
        assert fast["n_envs"] * fast["n_steps"] == 4 * fast["batch_size"]
        shape = ("n_envs", "n_steps", "batch_size", "n_epochs")
        assert {k: v for k, v in fast.items() if k not in shape} == {k: v for k, v in default.items() if k not in shape}


@pytest.mark.slow
def test_ship_agents_copies_each_runs_best_agent_and_learning_curve(ppo_run, tmp_path):
    from benchmarks import rl_statistics, ship_agents

    ship_agents.main(["tiny", str(ppo_run), "--agents", str(tmp_path)])
    seed = tmp_path / "tiny" / "seed_0"
    assert load_agent(seed).env_kwargs == load_agent(ppo_run / "best").env_kwargs
    assert (seed / "progress.csv").read_text() == (ppo_run / "progress.csv").read_text()
    assert len(rl_statistics.learning_curve(seed, "rms_attitude_deg")) > 0
    readme = (tmp_path / "tiny" / "README.md").read_text()
    assert "| seed_0 | 256 |" in readme, readme
    assert rl_statistics.agents_for("QuadTrot-v0", tmp_path) == {"tiny": [seed]}
    # the newest checkpoint travels too: a copy of the folder is a run that --resume carries on
    assert ship_agents.checkpoint_steps(seed) == ship_agents.checkpoint_steps(ppo_run)[:1]
    assert ship_agents.RunPlan.from_run(seed).seed == 0
    assert (seed / "best" / "eval.json").read_text().strip() == (seed / "eval.json").read_text().strip()
    with pytest.raises(SystemExit):
        ship_agents.main(["twice", str(ppo_run), str(ppo_run), "--agents", str(tmp_path)])


def test_a_carried_on_seed_folder_ships_the_better_of_its_own_agent_and_best(tmp_path):
    from benchmarks.ship_agents import best_source

    def agent(folder, score, falls=0.0):
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "model.zip").write_bytes(b"")
        (folder / "eval.json").write_text(json.dumps({"env_steps": 1, "tracking_error_mps": score, "falls": falls}))

    run = tmp_path / "seed_1"
    agent(run, 0.18)  # the agent it was shipped with
    agent(run / "best", 0.19)  # a later, worse best
    assert best_source(run, "QuadTrotJoystick-v0") == run
    agent(run / "best", 0.17)
    assert best_source(run, "QuadTrotJoystick-v0") == run / "best"
    agent(run / "best", 0.10, falls=1.0)  # a fall disqualifies
    assert best_source(run, "QuadTrotJoystick-v0") == run
    (run / "best" / "model.zip").unlink()  # a copy whose run never beat the shipped agent
    assert best_source(run, "QuadTrotJoystick-v0") == run
    assert best_source(tmp_path / "none", "QuadTrotJoystick-v0") is None
    agent(run / "best", 0.25)
    evaluation = json.loads((run / "best" / "eval.json").read_text())
    (run / "best" / "eval.json").write_text(json.dumps({**evaluation, "stage": 1, "trot_fraction": 1.0}))
    assert best_source(run, "QuadTrotJoystick-v0") == run / "best"  # a later stage's agent that trots
