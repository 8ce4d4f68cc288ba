"""``quadtrot train``: stable-baselines3 PPO (default) or SAC on ``QuadTrot-v0``, CleanRL style.

Reads top to bottom: arguments → hyperparameters (rl-zoo3 YAML) → seeded vector env (+ VecNormalize)
→ model → logger (stdout, CSV, tensorboard) → callbacks (checkpoints; an eval that scores the agent
and the PI reference on the same held-out seeds) → learn → save the agent folder (``model.zip``,
``vecnormalize.pkl``, ``env_kwargs.json``, ``hyperparams.yml``, ``command.txt``,
``training_curve.png``). Runs are named ``{env}__{algo}__{seed}__{time}``.

Example (a residual on the PI under pushes; the shipped agent's exact commands are in
``benchmarks/agents/ppo_residual_push/command.txt``)::

    quadtrot train --algo ppo --seed 1 --n-envs 2 --env-kwargs '{"scenario": "push", "base_policy": "pi"}'
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from quadtrot_env import ENV_ID
from quadtrot_env.agents import ENV_KWARGS_FILE, MODEL_FILE, VECNORMALIZE_FILE, Agent
from quadtrot_env.evaluation import episode_metrics, run_episode
from quadtrot_env.zoo import load_yaml, parse_hyperparams

EVAL_SEEDS = tuple(range(1000, 1005))
"""Held-out seeds for the in-training evaluation (training envs are seeded from ``--seed``)."""


def hyperparams_dir() -> Path:
    """``hyperparams/`` of the repository, installed as ``quadtrot_env/hyperparams``."""
    here = Path(__file__).resolve().parent
    installed = here / "hyperparams"
    return installed if (installed / "ppo.yml").is_file() else here.parent / "hyperparams"


def raw_hyperparams(algo: str, env_id: str = ENV_ID, path: Path | None = None) -> dict[str, Any]:
    """The entry for ``env_id`` in ``hyperparams/{algo}.yml`` (or ``path``) as written."""
    file = path or hyperparams_dir() / f"{algo}.yml"
    entries = load_yaml(file)
    if not isinstance(entries, dict) or env_id not in entries:
        have = sorted(entries) if isinstance(entries, dict) else []
        raise KeyError(f"{file} has no entry for {env_id}; it has {have}")
    return dict(entries[env_id])


def load_hyperparams(algo: str, env_id: str = ENV_ID, path: Path | None = None) -> dict[str, Any]:
    """The rl-zoo3 style entry for ``env_id`` in ``hyperparams/{algo}.yml``, with its string-valued
    ``policy_kwargs`` / ``normalize`` parsed without eval (:func:`quadtrot_env.zoo.parse_expression`)."""
    file = path or hyperparams_dir() / f"{algo}.yml"
    return parse_hyperparams(raw_hyperparams(algo, env_id, file), str(file))


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="quadtrot train", description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=("ppo", "sac"), default="ppo")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (SubprocVecEnv when > 1)")
    p.add_argument("--timesteps", type=float, default=None, help="override n_timesteps of the YAML")
    p.add_argument("--env-kwargs", type=json.loads, default={}, help="JSON dict for gymnasium.make")
    p.add_argument("--hyperparams", type=Path, default=None, help="YAML file (default hyperparams/{algo}.yml)")
    p.add_argument("--out", type=Path, default=Path("runs"))
    p.add_argument("--eval-freq", type=int, default=50_000, help="env steps between evaluations (0 = off)")
    p.add_argument("--eval-episodes", type=int, default=len(EVAL_SEEDS))
    p.add_argument("--checkpoint-freq", type=int, default=200_000, help="env steps between checkpoints")
    p.add_argument("--no-progress", action="store_true", help="hide SB3's progress bar")
    p.add_argument("--resume", type=Path, default=None, help="agent folder to continue training from (trusted)")
    return p.parse_args(argv)


def attitude_score(env: Any, policy: Any, seeds: list[int]) -> dict[str, float]:
    """Mean RMS tilt (deg), falls and speed of ``policy`` on ``env`` over ``seeds``."""
    cfg = env.unwrapped.config
    runs = [episode_metrics(run_episode(env, policy, s), cfg.stand_duration, cfg.gait_period) for s in seeds]
    return {
        "rms_attitude_deg": float(np.mean([r["rms_attitude_deg"] for r in runs])),
        "falls": float(sum(r["fell"] or r["physics_error"] for r in runs)),
        "mean_speed_mps": float(np.mean([r["mean_speed_mps"] for r in runs])),
    }


def make_eval_callback(env_kwargs: dict[str, Any], vecnorm: Any, freq: int, seeds: list[int], best_dir: Path) -> Any:
    """An SB3 callback scoring the agent and the PI reference on the same held-out seeds.

    The PI runs on the same scenario without the residual (``base_policy="trot"``); its score is
    computed once. Logged under ``eval/``: ``agent_rms_attitude_deg``, ``pi_rms_attitude_deg``,
    ``agent_vs_pi`` (ratio), falls and speeds. The agent with the lowest RMS tilt and no falls so
    far is saved to ``best_dir`` (model, VecNormalize statistics, env kwargs).
    """
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback

    from controllers import PIAttitudeController

    class PIComparisonEval(BaseCallback):
        def _on_training_start(self) -> None:
            self.agent_env = gym.make(ENV_ID, **env_kwargs)
            self.pi_env = gym.make(ENV_ID, **{**env_kwargs, "base_policy": "trot"})
            self.pi_score = attitude_score(self.pi_env, PIAttitudeController(self.pi_env), seeds)
            self.last, self.best = 0, float("inf")

        def _on_step(self) -> bool:
            if self.num_timesteps - self.last < freq:
                return True
            self.last = self.num_timesteps
            agent = Agent(self.model, obs_rms=getattr(vecnorm, "obs_rms", None))
            score = attitude_score(self.agent_env, agent, seeds)
            for k, v in score.items():
                self.logger.record(f"eval/agent_{k}", v)
                self.logger.record(f"eval/pi_{k}", self.pi_score[k])
            self.logger.record("eval/agent_vs_pi", score["rms_attitude_deg"] / self.pi_score["rms_attitude_deg"])
            if score["falls"] == 0 and score["rms_attitude_deg"] < self.best:
                self.best = score["rms_attitude_deg"]
                save_agent(best_dir, self.model, vecnorm, env_kwargs)
                (best_dir / "eval.json").write_text(json.dumps({"env_steps": self.num_timesteps, **score}) + "\n")
            return True

    return PIComparisonEval()


def save_agent(folder: Path, model: Any, vecnorm: Any, env_kwargs: dict[str, Any]) -> None:
    """Write an agent folder: ``model.zip``, ``vecnormalize.pkl`` (if normalised), ``env_kwargs.json``."""
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / MODEL_FILE)
    if vecnorm is not None:
        vecnorm.save(str(folder / VECNORMALIZE_FILE))
    (folder / ENV_KWARGS_FILE).write_text(json.dumps(env_kwargs, indent=2) + "\n")


def plot_training_curve(progress_csvs: Path | list[Path], out: Path) -> None:
    """Training return and held-out attitude error (agent vs PI) against env steps. Several
    ``progress.csv`` files (a run and its ``--resume`` continuations) are joined end to end."""
    import csv

    import matplotlib.pyplot as plt

    rows: list[dict[str, float]] = []
    offset = 0.0
    for path in [progress_csvs] if isinstance(progress_csvs, Path) else progress_csvs:
        with path.open() as f:
            part = [{k: float(v) for k, v in r.items() if v not in (None, "")} for r in csv.DictReader(f)]
        for r in part:
            r["steps"] = offset + r["time/total_timesteps"]
        offset = max((r["steps"] for r in part), default=offset)
        rows += part

    def column(name: str) -> tuple[list[float], list[float]]:
        kept = [r for r in rows if name in r]
        return [r["steps"] for r in kept], [r[name] for r in kept]

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    axes[0].plot(*column("rollout/ep_rew_mean"))
    axes[0].set(xlabel="env steps", ylabel="episode return (train)", title="training return")
    axes[1].plot(*column("eval/agent_rms_attitude_deg"), "o-", label="agent")
    axes[1].plot(*column("eval/pi_rms_attitude_deg"), "--", label="PI reference")
    axes[1].legend()
    axes[1].set(xlabel="env steps", ylabel="RMS tilt (deg), held-out seeds", title="attitude error")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> Path:
    import yaml
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    import quadtrot_env  # noqa: F401  (registers QuadTrot-v0 in this process)

    args = parse_args(argv)
    hp = load_hyperparams(args.algo, path=args.hyperparams)
    n_envs_yaml, total_yaml = hp.pop("n_envs", 1), hp.pop("n_timesteps")
    n_envs = int(args.n_envs or n_envs_yaml)
    total = int(args.timesteps or total_yaml)
    normalize = hp.pop("normalize", False)
    policy = hp.pop("policy", "MlpPolicy")
    env_kwargs = {**hp.pop("env_kwargs", {}), **args.env_kwargs}
    run_name = f"{ENV_ID}__{args.algo}__{args.seed}__{int(time.time())}"
    run_dir = args.out / run_name
    run_dir.mkdir(parents=True, exist_ok=True)
    print(f"run {run_name} -> {run_dir}")

    set_random_seed(args.seed)
    vec_cls = SubprocVecEnv if n_envs > 1 else DummyVecEnv
    venv = make_vec_env(
        f"quadtrot_env:{ENV_ID}", n_envs=n_envs, seed=args.seed, vec_env_cls=vec_cls, env_kwargs=env_kwargs
    )
    if normalize and args.resume:
        venv = VecNormalize.load(str(args.resume / VECNORMALIZE_FILE), venv)
    elif normalize:
        venv = VecNormalize(venv, **(normalize if isinstance(normalize, dict) else {}))

    algo = {"ppo": PPO, "sac": SAC}[args.algo]
    if args.resume:
        model = algo.load(args.resume / MODEL_FILE, env=venv, device="cpu", seed=args.seed)
    else:
        model = algo(policy, venv, seed=args.seed, device="cpu", verbose=0, **hp)
    model.set_logger(configure(str(run_dir), ["stdout", "csv", "tensorboard"]))

    vecnorm = venv if normalize else None
    every = max(args.checkpoint_freq // n_envs, 1)
    callbacks = [CheckpointCallback(every, str(run_dir / "checkpoints"), name_prefix="model", save_vecnormalize=True)]
    if args.eval_freq > 0:
        seeds = list(EVAL_SEEDS[: args.eval_episodes])
        callbacks.append(make_eval_callback(env_kwargs, vecnorm, args.eval_freq, seeds, run_dir / "best"))
    start = time.perf_counter()
    model.learn(total_timesteps=total, callback=CallbackList(callbacks), progress_bar=not args.no_progress)
    elapsed = time.perf_counter() - start

    save_agent(run_dir, model, vecnorm, env_kwargs)
    saved_hp = {ENV_ID: {**raw_hyperparams(args.algo, path=args.hyperparams), "n_envs": n_envs, "n_timesteps": total}}
    (run_dir / "hyperparams.yml").write_text(yaml.safe_dump(saved_hp, sort_keys=False))
    command = "quadtrot train " + " ".join(shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    stats = {"env_steps": int(model.num_timesteps), "wall_s": elapsed, "env_steps_per_s": model.num_timesteps / elapsed}
    (run_dir / "command.txt").write_text(command + "\n")
    (run_dir / "training_stats.json").write_text(json.dumps(stats, indent=2) + "\n")
    plot_training_curve(run_dir / "progress.csv", run_dir / "training_curve.png")
    venv.close()
    print(json.dumps({"run": run_name, "dir": str(run_dir), **stats}, indent=2))
    return run_dir
