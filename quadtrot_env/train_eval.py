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

EVAL_FILE = "eval.json"
"""The evaluation of the agent beside it (in ``best/``, and at the top of a shipped seed folder)."""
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


TROT_EVAL_FRACTION = 0.8
"""Share of the held-command episodes that must meet every trot floor for an agent to be kept as
the run's best on ``QuadTrotJoystick-v0`` (the issue "RL that earns its place"'s floor)."""
TROT_EVAL_DURATION = 9.0
"""The held-command episodes' length (s): ``bench_gait``'s protocol, 1 s stand-up and 8 s of trot."""


def held_command_trots(env_id: str, env_kwargs: dict[str, Any], policy: Any, seeds: list[int]) -> dict[str, float]:
    """The share of held-command episodes meeting every trot floor
    (:func:`~quadtrot_env.evaluation.meets_trot_floors`): each of the ladder's commands
    (:data:`~quadtrot_env.benchmark.suites.COMMANDS`) held for :data:`TROT_EVAL_DURATION` s on flat
    ground (``env_kwargs`` without its world knobs), one episode per command, seed ``seeds[i]`` for
    the ``i``-th command (cycled)."""
    import gymnasium as gym

    from quadtrot_env.benchmark.suites import COMMANDS
    from quadtrot_env.config import SCENARIO_KNOBS
    from quadtrot_env.evaluation import episode_metrics, run_episode, trots

    flat = {k: v for k, v in env_kwargs.items() if k not in SCENARIO_KNOBS}
    met = []
    for i, command in enumerate(COMMANDS):
        env = gym.make(env_id, **{**flat, "held_command": list(command), "episode_duration": TROT_EVAL_DURATION})
        traj = run_episode(env, policy, seeds[i % len(seeds)])
        env.close()
        met.append(trots(episode_metrics(traj), traj.gait_period))
    return {"trot_fraction": float(np.mean(met))}


@dataclass(frozen=True)
class EvalTask:
    """What the in-training eval measures for one env id: the score, the key it ranks agents by
    (lower is better), the classical reference it compares with (named in the logs), and whether an
    agent must also trot at held commands (:func:`held_command_trots`) to be kept."""

    score: Any  # (env, policy, seeds) -> dict[str, float]
    key: str
    reference: str
    gait: bool = False

    def reference_policy(self, env: Any) -> Any:
        return {"pi": PIAttitudeController, "foot_placement": FootPlacementPI}[self.reference](env)

    def qualifies(self, evaluation: dict[str, float]) -> bool:
        """Whether an evaluation may be kept as the best: no falls and, on a gait task, every trot
        floor on at least :data:`TROT_EVAL_FRACTION` of the held-command episodes."""
        trots = not self.gait or evaluation.get("trot_fraction", 0.0) >= TROT_EVAL_FRACTION - 1e-9
        return evaluation.get("falls", 1.0) == 0 and trots

    def rank(self, evaluation: dict[str, float]) -> tuple[bool, int, float]:
        """Orders evaluations, larger is better: qualifying ones first, then the later curriculum
        stage (a stage changes the scenario, so scores of two stages do not compare), then the
        lower ranking key."""
        return self.qualifies(evaluation), int(evaluation.get("stage", 0)), -float(evaluation[self.key])

    def better(self, evaluation: dict[str, float], best: dict[str, float] | None) -> bool:
        """Whether ``evaluation`` replaces ``best`` (an ``eval.json``): it qualifies and ranks higher."""
        return self.qualifies(evaluation) and (best is None or self.rank(evaluation) > self.rank(best))


EVAL_TASKS: dict[str, EvalTask] = {
    ENV_ID: EvalTask(attitude_score, "rms_attitude_deg", "pi"),
    JOYSTICK_ENV_ID: EvalTask(tracking_score, "tracking_error_mps", "foot_placement", gait=True),
}
"""Per env id, the eval of :func:`make_eval_callback`."""


def make_eval_callback(
    env_id: str,
    env_kwargs: dict[str, Any],
    vecnorm: Any,
    freq: int,
    seeds: list[int],
    best_dir: Path,
    stage: int = 0,
) -> Any:
    """An SB3 callback scoring the agent and a classical reference on the same held-out seeds.

    The reference (:data:`EVAL_TASKS`: the PI on ``QuadTrot-v0``, scored by RMS tilt;
    FootPlacementPI on ``QuadTrotJoystick-v0``, scored by velocity tracking error) runs on the same
    scenario without the residual (``base_policy="trot"``); its score is computed once. Logged
    under ``eval/``: ``agent_{score}`` and ``{reference}_{score}`` for every score, and
    ``agent_vs_{reference}`` (ratio of the ranking key); on the joystick also
    ``eval/agent_trot_fraction`` (:func:`held_command_trots`). The agent that
    :meth:`EvalTask.better` prefers to the best so far (``best_dir/eval.json`` remembers it across
    ``--resume``; ``stage``: the run's curriculum stage, recorded with it) is saved to ``best_dir``.
    """
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback

    task = EVAL_TASKS[env_id]

    class ReferenceEval(BaseCallback):
        def _on_training_start(self) -> None:
            self.agent_env = gym.make(env_id, **env_kwargs)
            ref_env = gym.make(env_id, **{**env_kwargs, "base_policy": "trot"})
            self.ref_score = task.score(ref_env, task.reference_policy(ref_env), seeds)
            previous = best_dir / EVAL_FILE
            self.last = self.num_timesteps
            self.best = json.loads(previous.read_text()) if previous.is_file() else None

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
            if task.gait:
                score |= held_command_trots(env_id, env_kwargs, agent, seeds)
                self.logger.record("eval/agent_trot_fraction", score["trot_fraction"])
            evaluation = {"env_steps": self.num_timesteps, "stage": stage, **score}
            if task.better(evaluation, self.best):
                self.best = evaluation
                save_agent(best_dir, self.model, vecnorm, env_kwargs, env_id)
                (best_dir / EVAL_FILE).write_text(json.dumps(evaluation) + "\n")
            return True

    return ReferenceEval()


def eval_seeds(episodes: int) -> list[int]:
    """The seeds of the in-training evaluation's ``episodes`` episodes, from :data:`EVAL_FIRST_SEED`."""
    return list(range(EVAL_FIRST_SEED, EVAL_FIRST_SEED + episodes))
