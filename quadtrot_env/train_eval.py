"""The evaluation inside a training run: the agent and a classical reference on the same held-out
seeds, scored by the env's task (RMS tilt on ``QuadTrot-v0``, velocity tracking on
``QuadTrotJoystick-v0``), logged under ``eval/``; the best agent so far is kept."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers import FootPlacementPI, PIAttitudeController
from quadtrot_env import ENV_ID, JOYSTICK_ENV_ID
from quadtrot_env.agents import Agent, save_agent
from quadtrot_env.evaluation import score_episode

EVAL_FIRST_SEED = 1000
"""The in-training evaluation runs seeds ``1000 … 1000 + --eval-episodes - 1`` (training envs are
seeded from ``--seed``)."""
DEFAULT_EVAL_EPISODES = 5
MAX_EVAL_EPISODES = 1000
"""So that the eval seeds stay below 2000, where the benchmarks' test seeds begin (``rl_vs_pi.py``)."""


def attitude_score(env: Any, policy: Any, seeds: list[int]) -> dict[str, float]:
    """Mean RMS tilt (deg), falls and speed of ``policy`` on ``env`` over ``seeds``."""
    runs = [score_episode(env, policy, s) for s in seeds]
    return {
        "rms_attitude_deg": float(np.mean([r["rms_attitude_deg"] for r in runs])),
        "falls": float(sum(r["fell"] or r["physics_error"] for r in runs)),
        "mean_speed_mps": float(np.mean([r["mean_speed_mps"] for r in runs])),
    }


def tracking_score(env: Any, policy: Any, seeds: list[int]) -> dict[str, float]:
    """How well ``policy`` follows the commands of ``env`` (``QuadTrotJoystick-v0``) over ``seeds``:
    the mean over the trot (after the stand-up) of the planar velocity error
    ``|(v_forward, v_lateral) - (c_x, c_y)|`` (m/s, heading frame) and of the yaw-rate error
    ``|ω_z - c_ωz|`` (rad/s), each episode weighted by its steps, and the falls."""
    linear, yaw, falls = [], [], 0.0
    stand = float(env.unwrapped.config.stand_duration)
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        state, start, done, info = None, True, False, {}
        while not done:
            action, state = policy.predict(obs, state, np.array([start]), deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            start, done = False, terminated or truncated
            if info["time"] >= stand:
                c = info["command"]
                linear.append(float(np.hypot(info["forward_velocity"] - c[0], info["lateral_velocity"] - c[1])))
                yaw.append(abs(float(info["yaw_rate"]) - float(c[2])))
        falls += float(info.get("fell", False) or info.get("physics_error", False))
    return {
        "tracking_error_mps": float(np.mean(linear)) if linear else float("nan"),
        "yaw_rate_error_radps": float(np.mean(yaw)) if yaw else float("nan"),
        "falls": falls,
    }


@dataclass(frozen=True)
class EvalTask:
    """What the in-training eval measures for one env id: the score, the key it ranks agents by
    (lower is better), and the classical reference it compares with (named in the logs)."""

    score: Any  # (env, policy, seeds) -> dict[str, float]
    key: str
    reference: str

    def reference_policy(self, env: Any) -> Any:
        return {"pi": PIAttitudeController, "foot_placement": FootPlacementPI}[self.reference](env)


EVAL_TASKS: dict[str, EvalTask] = {
    ENV_ID: EvalTask(attitude_score, "rms_attitude_deg", "pi"),
    JOYSTICK_ENV_ID: EvalTask(tracking_score, "tracking_error_mps", "foot_placement"),
}
"""Per env id, the eval of :func:`make_eval_callback`."""


def make_eval_callback(
    env_id: str, env_kwargs: dict[str, Any], vecnorm: Any, freq: int, seeds: list[int], best_dir: Path
) -> Any:
    """An SB3 callback scoring the agent and a classical reference on the same held-out seeds.

    The reference (:data:`EVAL_TASKS`: the PI on ``QuadTrot-v0``, scored by RMS tilt;
    FootPlacementPI on ``QuadTrotJoystick-v0``, scored by velocity tracking error) runs on the same
    scenario without the residual (``base_policy="trot"``); its score is computed once. Logged
    under ``eval/``: ``agent_{score}`` and ``{reference}_{score}`` for every score, and
    ``agent_vs_{reference}`` (ratio of the ranking key). The agent with the lowest key and no falls
    so far (``best_dir/eval.json`` remembers it across ``--resume``) is saved to ``best_dir``.
    """
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback

    task = EVAL_TASKS[env_id]

    class ReferenceEval(BaseCallback):
        def _on_training_start(self) -> None:
            self.agent_env = gym.make(env_id, **env_kwargs)
            ref_env = gym.make(env_id, **{**env_kwargs, "base_policy": "trot"})
            self.ref_score = task.score(ref_env, task.reference_policy(ref_env), seeds)
            previous = best_dir / "eval.json"
            self.last = self.num_timesteps
            self.best = json.loads(previous.read_text())[task.key] if previous.is_file() else float("inf")

        def _on_step(self) -> bool:
            if self.num_timesteps - self.last < freq:
                return True
            self.last = self.num_timesteps
            agent = Agent(self.model, obs_rms=getattr(vecnorm, "obs_rms", None), env_id=env_id)
            score = task.score(self.agent_env, agent, seeds)
            for k, v in score.items():
                self.logger.record(f"eval/agent_{k}", v)
                self.logger.record(f"eval/{task.reference}_{k}", self.ref_score[k])
            self.logger.record(f"eval/agent_vs_{task.reference}", score[task.key] / self.ref_score[task.key])
            if score["falls"] == 0 and score[task.key] < self.best:
                self.best = score[task.key]
                save_agent(best_dir, self.model, vecnorm, env_kwargs, env_id)
                (best_dir / "eval.json").write_text(json.dumps({"env_steps": self.num_timesteps, **score}) + "\n")
            return True

    return ReferenceEval()


def eval_seeds(episodes: int) -> list[int]:
    """The seeds of the in-training evaluation's ``episodes`` episodes, from :data:`EVAL_FIRST_SEED`."""
    return list(range(EVAL_FIRST_SEED, EVAL_FIRST_SEED + episodes))
