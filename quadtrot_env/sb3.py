"""stable-baselines3 on the native batch: a ``VecEnv`` over :class:`~quadtrot_env.vector.QuadTrotVectorEnv`.

``BatchVecEnv(n_envs, env_kwargs)`` is what ``quadtrot train --vec batch`` trains on: N robots in
one ``mujoco.batch.Batch`` in the training process, instead of one env per worker process behind
pipes (``SubprocVecEnv``). SB3's ``VecEnv`` semantics are kept exactly as ``DummyVecEnv`` has them
on ``gym.make`` envs: ``seed(s)`` then ``reset()`` seeds env ``i`` with ``s + i``; a finished
episode is reset in the same step, its last observation in ``infos[i]["terminal_observation"]``
and ``infos[i]["TimeLimit.truncated"]`` set; rewards are float32. So a run on the batch sees the
same observations and rewards as one on ``DummyVecEnv``/``SubprocVecEnv`` with the same seed
(tested). Per-step ``infos`` are empty dicts except at episode ends (the single env's info keys
are in :attr:`BatchVecEnv.last_infos`, batched); wrap it in ``VecMonitor`` for episode statistics.

``stagger_starts=True`` cuts each robot's first episode after each ``reset()`` at a step drawn
uniformly from 1 to the episode's length (a truncation, bootstrapped as a time limit), as legged_gym
starts its robots at random points of their episode: without it every robot stands up at the same
step, a rollout now and then holds nothing but the stand-up, and PPO's update on it is off the
scale (``python -m benchmarks.kl_spikes``). The cut points come from their own generator, seeded
from the env's seed, so the robots' own episodes draw what they would have drawn.

:class:`StepTimer` wraps any ``VecEnv`` and adds up the wall time of its steps, so that a training
run can say how much of it the env took (``benchmarks/bench_training.py``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
    VecEnvWrapper,
)

from quadtrot_env import ENV_ID, JOYSTICK_ENV_ID
from quadtrot_env.joystick import QuadTrotJoystickVectorEnv
from quadtrot_env.vector import QuadTrotVectorEnv

VECTOR_ENVS: dict[str, type[QuadTrotVectorEnv]] = {
    ENV_ID: QuadTrotVectorEnv,
    JOYSTICK_ENV_ID: QuadTrotJoystickVectorEnv,
}
"""The native vector env of each registered id."""
STAGGER_STREAM = 0x5747
"""Mixed into the env's seed for ``stagger_starts``' generator, apart from the robots' own streams."""


class BatchVecEnv(VecEnv):
    """SB3 ``VecEnv`` of ``n_envs`` robots of ``env_id`` in one batch (see the module doc).

    Args:
        n_envs: robots.
        env_kwargs: ``gymnasium.make(env_id, **env_kwargs)`` arguments.
        num_threads: the batch's threads (default: one per CPU, at most ``n_envs``).
        env_id: ``"QuadTrot-v0"`` (default) or ``"QuadTrotJoystick-v0"``.
        stagger_starts: cut each robot's first episode after a reset at a random step (module doc).
    """

    def __init__(
        self,
        n_envs: int,
        env_kwargs: dict[str, Any] | None = None,
        num_threads: int | None = None,
        env_id: str = ENV_ID,
        stagger_starts: bool = False,
    ):
        if env_id not in VECTOR_ENVS:
            raise ValueError(f"env_id must be one of {sorted(VECTOR_ENVS)}; got {env_id!r}")
        self.venv = VECTOR_ENVS[env_id](
            num_envs=n_envs, num_threads=num_threads, autoreset_mode=AutoresetMode.SAME_STEP, **(env_kwargs or {})
        )
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self.last_infos: dict[str, Any] = {}
        self._actions: np.ndarray | None = None
        self.stagger_starts = bool(stagger_starts)
        self._cut_at = np.zeros(n_envs, dtype=np.int64)  # step of a robot's first episode it ends at; 0: none
        self._age = np.zeros(n_envs, dtype=np.int64)  # control steps since the reset

    def reset(self) -> VecEnvObs:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, self.last_infos = self.venv.reset(seed=seeds)
        if self.stagger_starts:
            rng = np.random.default_rng(None if seeds is None else [STAGGER_STREAM, seeds[0]])
            self._cut_at = rng.integers(1, self.venv.max_episode_steps + 1, self.num_envs)
            self._age[:] = 0
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        self.last_infos = infos
        final_obs = infos.get("final_obs")
        if self._cut_at.any():
            obs, truncated, final_obs = self._cut_first_episodes(obs, terminated | truncated, truncated, final_obs)
        dones = terminated | truncated
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            out[i] = {
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                "terminal_observation": final_obs[i],
            }
        return obs, rewards.astype(np.float32), dones, out

    def _cut_first_episodes(
        self, obs: np.ndarray, done: np.ndarray, truncated: np.ndarray, final_obs: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``stagger_starts``: the robots whose first episode reaches its cut step end it here,
        truncated, and start over; ``(obs, truncated, final_obs)`` with them."""
        self._age += 1
        cut = (self._cut_at > 0) & (self._age >= self._cut_at) & ~done
        self._cut_at[done | cut] = 0  # a robot is cut at most once, in its first episode
        if not cut.any():
            return obs, truncated, final_obs
        final = np.full(self.num_envs, None, dtype=object) if final_obs is None else final_obs.copy()
        for i in np.flatnonzero(cut):
            final[i] = obs[i].copy()
        obs, _ = self.venv.reset(options={"reset_mask": cut})  # their generators go on: no seed
        return obs, truncated | cut, final

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"{type(self).__name__}: the robots share one env object; set_attr is not supported")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        raise AttributeError(f"{type(self).__name__}: the robots share one env object; env_method is not supported")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


class StepTimer(VecEnvWrapper):
    """The wrapped ``VecEnv`` unchanged, with the wall seconds of its steps added up.

    ``step_s`` is the time from each ``step_async`` to the end of its ``step_wait`` (so wrapped
    around ``VecNormalize`` it includes the wrappers under it); ``steps`` counts the steps. Resets
    are not timed: outside of an episode end (which is part of a step) SB3 resets only at the start.
    """

    def __init__(self, venv: VecEnv):
        super().__init__(venv)
        self.step_s = 0.0
        self.steps = 0
        self._start = 0.0

    def reset(self) -> VecEnvObs:
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self._start = time.perf_counter()
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        out = self.venv.step_wait()
        self.step_s += time.perf_counter() - self._start
        self.steps += 1
        return out
