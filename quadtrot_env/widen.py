"""Carry a trained PPO agent into an observation with more fields at its end.

A branch that turns on an observation option (``observe_odometry``) gives the policy inputs its agent
was never trained on. Rather than train from scratch, the agent is widened (net2net-style surgery):

- every weight matrix that reads the observation gains zero columns for the new fields, and Adam's
  moments for them start at zero, so the widened agent acts exactly as the old one did until
  training gives the new inputs weight (their gradient is not zero: it is the layer's error times
  the input);
- the new fields' normalisation statistics are measured on the agent's own rollouts in the new env
  before it trains, over one whole episode per robot (stand-up, trot and every command change: the
  stream VecNormalize sees in training): VecNormalize's running count is the agent's, millions of
  samples, so statistics left at (0, 1), or measured on the stand-up alone, would barely move.

The old observation must be a prefix of the new one, field by field (:func:`check_prefix`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from quadtrot_env.agents import read_vecnormalize
from quadtrot_env.layout import Layout

WARMUP_ROBOTS = 64
"""Robots of the env that measures the new fields' statistics: 64 whole episodes (128,000 samples of
the 20 s joystick episode) pin a mean and variance down, at a quarter of a 256-robot run's cost."""


def check_prefix(old: Layout, new: Layout) -> None:
    """Refuse a widening that is not appending fields: the old fields must open the new layout in
    order, with their sizes."""
    head = list(new.sizes.items())[: len(old.sizes)]
    if head != list(old.sizes.items()) or new.size <= old.size:
        raise ValueError(
            f"cannot widen an agent observing {list(old.sizes)} to {list(new.sizes)}: "
            "the new observation must be the old one with fields appended"
        )


def widen_params(params: dict[str, Any], old_size: int, new_size: int) -> dict[str, Any]:
    """SB3's saved ``params`` (``policy`` state dict and ``policy.optimizer`` state) with every
    weight of input width ``old_size`` padded to ``new_size`` with zeros, and its Adam moments too."""
    import torch

    policy = dict(params["policy"])
    optimizer = params["policy.optimizer"]
    names = list(policy)
    if len(names) != len(optimizer["param_groups"][0]["params"]):
        raise ValueError("cannot widen: the optimizer's parameters are not the policy's, one to one")
    state = {k: dict(v) for k, v in optimizer["state"].items()}

    def pad(t: Any) -> Any:
        return torch.cat([t, torch.zeros(t.shape[0], new_size - old_size, dtype=t.dtype)], dim=1)

    widened = [name for name in names if policy[name].ndim == 2 and policy[name].shape[1] == old_size]
    if not widened:
        raise ValueError(f"cannot widen: no weight of the policy reads {old_size} observations")
    for index, name in enumerate(names):
        if name in widened:
            policy[name] = pad(policy[name])
            for moment in ("exp_avg", "exp_avg_sq"):
                if index in state and moment in state[index]:
                    state[index][moment] = pad(state[index][moment])
    return {**params, "policy": policy, "policy.optimizer": {**optimizer, "state": state}}


def measure_new_fields(model_path: Path, vecnorm: Any, venv: Any, old_size: int, steps: int) -> tuple[Any, Any]:
    """Mean and variance of observation entries ``old_size:`` over ``steps`` control steps of the
    old agent (deterministic, on its own normalised observation) driving ``venv``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    model = PPO.load(model_path, device="cpu")
    obs = venv.reset()
    stats = RunningMeanStd(shape=(obs.shape[1] - old_size,))
    for _ in range(steps):
        stats.update(obs[:, old_size:])
        action, _ = model.predict(vecnorm.normalize_obs(obs[:, :old_size]), deterministic=True)
        obs, _, _, _ = venv.step(action)
    return stats.mean, stats.var


def episode_steps(venv: Any) -> int:
    """Control steps of one whole episode of ``venv`` (an SB3 vector env of quadtrot envs)."""
    return int(venv.get_attr("max_episode_steps")[0])


def widen_checkpoint(model_path: Path, vecnorm_path: Path, venv: Any, warmup_steps: int | None = None) -> None:
    """Rewrite a PPO checkpoint (``model_path`` and its VecNormalize ``vecnorm_path``) in place for
    ``venv``'s wider observation (an unnormalised vector env of the new env kwargs), the new fields'
    statistics measured over ``warmup_steps`` control steps per robot (default: one whole episode)."""
    from stable_baselines3.common.save_util import load_from_zip_file, save_to_zip_file

    data, params, variables = load_from_zip_file(model_path, device="cpu")
    old_size, new_size = data["observation_space"].shape[0], venv.observation_space.shape[0]
    vecnorm = read_vecnormalize(vecnorm_path)
    steps = episode_steps(venv) if warmup_steps is None else warmup_steps
    mean, var = measure_new_fields(model_path, vecnorm, venv, old_size, steps)
    rms = vecnorm.obs_rms
    rms.mean, rms.var = np.concatenate([rms.mean, mean]), np.concatenate([rms.var, var])
    vecnorm.observation_space = venv.observation_space
    vecnorm.set_venv(venv)  # an unpickled VecNormalize saves only with a venv set
    data = {**data, "observation_space": venv.observation_space, "_last_obs": None}
    save_to_zip_file(
        model_path, data=data, params=widen_params(params, old_size, new_size), pytorch_variables=variables
    )
    vecnorm.save(vecnorm_path)
