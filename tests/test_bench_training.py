"""``benchmarks/bench_training.py``: the split of PPO's time adds up, and each timer times what it names."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch

from benchmarks import bench_training
from benchmarks.bench_training import PARTS, ForwardTimer, breakdown


def test_breakdown_adds_up_to_the_wall_time_and_refuses_timings_that_do_not_nest():
    parts = breakdown(wall_s=10.0, collect_s=8.0, env_s=6.0, env_and_wrappers_s=6.5, inference_s=1.0)
    assert parts == {"env_step": 6.0, "vec_wrappers": 0.5, "inference": 1.0, "buffer_and_loop": 0.5, "update": 2.0}
    assert tuple(parts) == PARTS and sum(parts.values()) == pytest.approx(10.0)
    with pytest.raises(ValueError, match="must nest"):
        breakdown(wall_s=10.0, collect_s=8.0, env_s=7.0, env_and_wrappers_s=6.5, inference_s=1.0)
    with pytest.raises(ValueError, match="must nest"):
        breakdown(wall_s=10.0, collect_s=8.0, env_s=6.0, env_and_wrappers_s=6.5, inference_s=9.0)


def test_forward_timer_counts_calls_of_the_module_only():
    net = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.ELU())
    timer = ForwardTimer(net)
    x = torch.zeros(2, 3)
    net(x)
    net(x)
    net[0](x)  # a submodule's call is not the module's
    assert timer.calls == 2 and timer.seconds > 0
    timer.remove()
    net(x)
    assert timer.calls == 2


TINY = {
    "n_envs": 2,
    "n_timesteps": 64,
    "policy": "MlpPolicy",
    "normalize": {"norm_obs": True, "norm_reward": True},
    "n_steps": 16,
    "batch_size": 16,
    "n_epochs": 1,
    "policy_kwargs": {"net_arch": [8, 8], "log_std_init": -2.0},
}


def test_a_tiny_timed_ppo_run_splits_its_time_and_runs_the_env_alone_around_it():
    run = bench_training.ppo_run(TINY, {"episode_duration": 0.2}, steps=64, rounds=2)
    assert run["env_steps"] == 64 and run["updates"] == 2  # two rollouts of 2 robots x 16 steps, 1 epoch each
    assert run["forward_calls"] == 32  # one forward pass per collection step, none in the updates
    assert sum(run["seconds"].values()) == pytest.approx(run["wall_s"])
    assert all(v >= 0 for v in run["seconds"].values()) and run["seconds"]["env_step"] > 0
    alone = run["env_alone"]
    assert alone["noise_std"] == pytest.approx(np.exp(-2.0))
    assert alone["env_steps"] == {"zero": 32, "noise": 32}  # 64 / 2 rounds / 4 per side, both sides
    assert all(rate > 0 for rate in alone["env_steps_per_s"].values())


def test_markdown_says_what_ppo_spends_beyond_the_env_alone():
    seconds = {"env_step": 12.0, "vec_wrappers": 0.5, "inference": 1.0, "buffer_and_loop": 0.5, "update": 6.0}
    run = {"env_steps": 10_000, "env_steps_per_s": 500.0, "wall_s": 20.0, "seconds": seconds,
           "share": {k: v / 20.0 for k, v in seconds.items()}, "env_step_inside_env_steps_per_s": 10_000 / 12.0}  # fmt: skip
    result = {
        "steps": 10_000,
        "machine": {"cpus": 2},
        "load_average_before_after": [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]],
        "torch_threads": 1,
        "env_kwargs": {},
        "command": "python -m benchmarks.bench_training",
        "recipes": {
            "r.yml": {
                "recipe": "2 robots",
                "env_alone": {"noise_std": 0.03, "env_steps_per_s": {"zero": 1000.0, "noise": 800.0}},
                "ppo": run,
                "ratio": {"zero": 0.5, "noise": 0.625},
            }
        },
    }
    md = "\n".join(bench_training.markdown(result))
    assert "| **50 %** | 800 (σ 0.030) | 62 % |" in md
    # 10 s alone: 10 s beyond, of it 2 s env step above the env alone, 6 s updates, 2 s the rest
    assert "| `r.yml` | 20.0 s | 10.0 s | **10.0 s** | 2.0 s | 6.0 s | 2.0 s |" in md
