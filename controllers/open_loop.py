"""The open-loop trot: zero residual action, i.e. the paper's run without attitude control."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from controllers.common import as_batch, zero_actions


class OpenLoopTrot:
    """Always returns the zero action, so the robot follows the planned quintic trot unchanged.

    Implements SB3's ``predict`` so it plugs into ``evaluate_policy`` like a learned agent.
    """

    def __init__(self, env: gym.Env) -> None:
        space = getattr(env, "single_observation_space", env.observation_space)  # a vector env's: one robot's
        self.obs_size = int(np.prod(space.shape))

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        batch, single = as_batch(observation, self.obs_size)
        actions = zero_actions(len(batch))
        return (actions[0] if single else actions), state
