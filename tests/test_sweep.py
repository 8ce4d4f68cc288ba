"""quadtrot train --seeds: a training-seed sweep, one run (process, folder) per seed."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from quadtrot_env.sweep import parse_seeds, seed_argv

TINY = """
QuadTrot-v0:
  n_envs: 1
  n_timesteps: 128
  policy: 'MlpPolicy'
  n_steps: 64
  batch_size: 32
  n_epochs: 1
  policy_kwargs: "dict(net_arch=[16, 16])"
"""


@pytest.mark.parametrize(
    ("spec", "seeds"), [("1-5", [1, 2, 3, 4, 5]), ("7", [7]), ("1,3,7", [1, 3, 7]), ("1-3, 9", [1, 2, 3, 9])]
)
def test_parse_seeds(spec, seeds):
    assert parse_seeds(spec) == seeds


@pytest.mark.parametrize("spec", ["", "a", "5-1", "1-2-3", "1,1", "-3", "0-5000"])
def test_bad_seed_specs_are_refused_by_name(spec):
    with pytest.raises(ValueError, match="--seeds"):
        parse_seeds(spec)


def test_each_seed_runs_the_sweep_command_without_its_own_options():
    argv = ["--algo", "ppo", "--seeds", "1-3", "--workers", "2", "--out", "x", "--ray", "--no-progress"]
    assert seed_argv(argv, 2) == ["--algo", "ppo", "--out", "x", "--no-progress", "--seed", "2"]
    assert seed_argv(["--ray", "head:6379", "--seeds=1-2"], 1) == ["--seed", "1"]


def test_sweep_options_that_cannot_go_together_are_refused():
    pytest.importorskip("stable_baselines3")
    from quadtrot_env.train import main as train_main

    for argv, message in [
        (["--workers", "2"], "for a seed sweep"),
        (["--seeds", "1-2", "--seed", "3"], "--seeds and --seed"),
        (["--seeds", "1-2", "--workers", "2", "--ray"], "choose one"),
        (["--seeds", "1-2", "--resume", "somewhere"], "resume each seed"),
        (["--seeds", "2-1"], "--seeds must be like"),
        (["--seeds", "1-2", "--workers", "0"], "--workers must be"),
    ]:
        with pytest.raises(SystemExit, match=message):
            train_main(argv)


def _sweep(tmp_path: Path, *extra: str) -> list[Path]:
    from quadtrot_env.train import main as train_main

    hp = tmp_path / "ppo.yml"
    hp.write_text(TINY)
    kwargs = json.dumps({"episode_duration": 0.5})
    args = ["--hyperparams", str(hp), "--out", str(tmp_path / "runs"), "--no-progress", "--eval-freq", "0"]
    assert train_main([*args, "--env-kwargs", kwargs, "--seeds", "1-2", *extra]) == tmp_path / "runs"
    return sorted((tmp_path / "runs").iterdir())


def test_a_sweep_trains_one_run_per_seed(tmp_path):
    pytest.importorskip("stable_baselines3")
    runs = _sweep(tmp_path, "--workers", "2")
    assert [r.name.split("__")[2] for r in runs] == ["1", "2"]
    for run in runs:
        assert (run / "model.zip").is_file()
        assert "--seed" in (run / "command.txt").read_text() and "--seeds" not in (run / "command.txt").read_text()


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="needs the cluster extra (ray)")
def test_a_sweep_runs_on_a_local_ray(tmp_path):
    pytest.importorskip("stable_baselines3")
    runs = _sweep(tmp_path, "--ray")
    assert len(runs) == 2 and all((r / "model.zip").is_file() for r in runs)
