"""Learned agents as policies: an SB3 model plus what it needs to act (obs normalisation, env kwargs).

An agent folder holds ``model.zip`` (SB3 PPO or SAC), optionally ``vecnormalize.pkl`` (the
observation statistics it was trained with) and ``env_kwargs.json`` (the exact
``gymnasium.make("QuadTrot-v0", **kwargs)`` it was trained on, e.g. ``base_policy="pi"``).

**Security:** SB3 zips and VecNormalize pickles unpickle Python objects. Load only files you trust.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
ENV_KWARGS_FILE = "env_kwargs.json"


@dataclass
class Agent:
    """An SB3 model with its observation normaliser, behind SB3's ``predict`` interface."""

    model: Any
    obs_rms: Any = None  # stable_baselines3.common.running_mean_std.RunningMeanStd
    clip_obs: float = 10.0
    epsilon: float = 1e-8
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        scaled = (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = self.normalize(np.asarray(observation, dtype=np.float64))
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def load_agent(path: str | Path) -> Agent:
    """Load an agent from its folder or its ``model.zip`` (trusted files only; see the module doc)."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    zip_path = folder / MODEL_FILE if path.is_dir() else path
    if not zip_path.is_file():
        raise FileNotFoundError(f"SB3 model not found: {zip_path}")
    try:
        from stable_baselines3 import PPO, SAC
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise ImportError("loading an SB3 agent needs the 'rl' extra: pip install 'quadtrot[rl]'") from exc
    model = None
    for algo in (PPO, SAC):
        try:
            model = algo.load(zip_path, device="cpu")
            break
        except (ValueError, KeyError, RuntimeError, TypeError):
            continue
    if model is None:
        raise ValueError(f"{zip_path} is not a stable-baselines3 PPO or SAC model")
    agent = Agent(model)
    norm = folder / VECNORMALIZE_FILE
    if norm.is_file():
        with norm.open("rb") as f:
            vecnorm = pickle.load(f)  # trusted files only
        agent.obs_rms, agent.clip_obs, agent.epsilon = vecnorm.obs_rms, vecnorm.clip_obs, vecnorm.epsilon
    kwargs = folder / ENV_KWARGS_FILE
    if kwargs.is_file():
        agent.env_kwargs = json.loads(kwargs.read_text())
    return agent
