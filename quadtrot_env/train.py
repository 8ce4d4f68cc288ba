"""``quadtrot train``: stable-baselines3 PPO (default) or SAC on ``QuadTrot-v0`` or
``QuadTrotJoystick-v0`` (``--env-id``), CleanRL style.

Reads top to bottom: arguments → hyperparameters (rl-zoo3 YAML) → seeded vector env (``--vec``:
the native batch of :mod:`quadtrot_env.sb3` by default, or worker processes) (+ VecNormalize)
→ model → run folder → logger (stdout, CSV, tensorboard) → callbacks (checkpoints; an eval that
scores the agent and a classical reference on the same held-out seeds: on ``QuadTrot-v0`` the PI
on RMS tilt, on ``QuadTrotJoystick-v0`` FootPlacementPI on velocity tracking) → learn → save the
agent (with ``env_id.txt``, so that loading it makes the env it was trained on).
Runs are named ``{env}__{algo}__{seed}__{time}``; the run folder holds, as the run goes:

* from its first second: ``command.txt`` (the command), ``env_kwargs.json`` and ``hyperparams.yml``
  (the rl-zoo3 entry with the run's ``n_envs`` and ``n_timesteps``);
* every ``--checkpoint-freq`` env steps: ``checkpoints/model_{N}_steps.zip`` with its
  ``model_vecnormalize_{N}_steps.pkl`` and, for SAC, ``model_replay_buffer_{N}_steps.pkl``;
  ``best/`` (the best agent on the held-out seeds);
* at the end: ``model.zip``, ``vecnormalize.pkl``, ``training_stats.json``, ``training_curve.png``.

``--resume RUN_DIR`` continues a run that stopped (even killed with SIGKILL) from its newest
complete checkpoint (model, VecNormalize, SAC replay buffer), with the run's own env kwargs and
hyperparameters, counting on (``reset_num_timesteps=False``: the step counter and the checkpoint
numbers continue) up to the run's total; the continuation logs to ``RUN_DIR/resumed_{N}_steps/``.
Options given with ``--resume`` must agree with the run's (it refuses otherwise). ``--init-from
AGENT`` starts a new run from an agent's weights and statistics instead.

Example (a residual on the PI under pushes; the shipped agents' exact commands are in
``benchmarks/agents/ppo_residual_push/seed_*/command.txt``)::

    quadtrot train --algo ppo --seed 1 --n-envs 2 --env-kwargs '{"scenario": "push", "base_policy": "pi"}'
    quadtrot train --env-id QuadTrotJoystick-v0 --seed 1
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import sys
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from quadtrot_env import ENV_ID, JOYSTICK_ENV_ID
from quadtrot_env.agents import (
    COMMAND_FILE,
    ENV_ID_FILE,
    ENV_KWARGS_FILE,
    HYPERPARAMS_FILE,
    MODEL_FILE,
    VECNORMALIZE_FILE,
    Agent,
    find_agent_files,
    read_vecnormalize,
)
from quadtrot_env.evaluation import score_episode
from quadtrot_env.zoo import load_yaml, parse_hyperparams

EVAL_FIRST_SEED = 1000
"""The in-training evaluation runs seeds ``1000 … 1000 + --eval-episodes - 1`` (training envs are
seeded from ``--seed``)."""
DEFAULT_EVAL_EPISODES = 5
MAX_EVAL_EPISODES = 1000
"""So that the eval seeds stay below 2000, where the benchmarks' test seeds begin (``rl_vs_pi.py``)."""
RL_EXTRA_HINT = "quadtrot train needs the 'rl' extra: pip install 'quadtrot[rl]'"
CHECKPOINTS = "checkpoints"
CHECKPOINT_PREFIX = "model"
STATS_FILE = "training_stats.json"
RUN_KEYS = ("n_envs", "n_timesteps", "env_kwargs")
"""Entries of a hyperparams.yml that describe the run rather than the algorithm's constructor."""
VEC_BACKENDS = ("auto", "batch", "subproc")
"""``--vec`` choices; ``auto`` is ``batch``, the faster (``benchmarks/bench_training.py``)."""
ENV_IDS = (ENV_ID, JOYSTICK_ENV_ID)
"""``--env-id`` choices."""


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
    ``policy_kwargs`` / ``normalize`` parsed without eval (:func:`quadtrot_env.zoo.parse_expression`)
    and ``lin_`` schedules made (:func:`quadtrot_env.zoo.parse_schedule`)."""
    file = path or hyperparams_dir() / f"{algo}.yml"
    return parse_hyperparams(raw_hyperparams(algo, env_id, file), str(file))


def build_parser(defaults: bool = True) -> argparse.ArgumentParser:
    """The parser; ``defaults=False`` leaves the options that were not given out of the namespace."""
    p = argparse.ArgumentParser(prog="quadtrot train", description=__doc__.splitlines()[0], epilog=f"{RL_EXTRA_HINT}.")

    def d(value: Any) -> Any:
        return value if defaults else argparse.SUPPRESS

    p.add_argument("--algo", choices=("ppo", "sac"), default=d("ppo"))
    p.add_argument("--env-id", choices=ENV_IDS, default=d(ENV_ID), help="the task (default %(default)s)")
    p.add_argument("--seed", type=int, default=d(0))
    p.add_argument(
        "--n-envs", type=int, default=d(None), help="parallel envs (robots of one batch, or worker processes)"
    )
    p.add_argument(
        "--vec",
        choices=VEC_BACKENDS,
        default=d("auto"),
        help="batch: the n envs in one mujoco.batch.Batch in this process (BatchVecEnv); subproc: one worker "
        "process per env (SubprocVecEnv; DummyVecEnv for 1); auto (default): the faster, batch",
    )
    p.add_argument("--timesteps", type=float, default=d(None), help="override n_timesteps of the YAML")
    p.add_argument("--env-kwargs", type=json.loads, default=d({}), help="JSON dict for gymnasium.make")
    p.add_argument("--hyperparams", type=Path, default=d(None), help="YAML file (default hyperparams/{algo}.yml)")
    p.add_argument("--out", type=Path, default=d(Path("runs")))
    p.add_argument("--eval-freq", type=int, default=d(50_000), help="env steps between evaluations (0 = off)")
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=d(DEFAULT_EVAL_EPISODES),
        help=f"1 to {MAX_EVAL_EPISODES}, seeds from {EVAL_FIRST_SEED}",
    )
    p.add_argument("--checkpoint-freq", type=int, default=d(200_000), help="env steps between checkpoints")
    p.add_argument("--no-progress", action="store_true", default=d(False), help="hide SB3's progress bar")
    p.add_argument("--resume", type=Path, default=d(None), help="run folder of a stopped run to continue (trusted)")
    p.add_argument("--init-from", type=Path, default=d(None), help="agent to start a new run from (trusted)")
    p.add_argument(
        "--torch-threads",
        type=int,
        default=d(1),
        help="torch's CPU threads (default 1: the MLPs are small, and extra threads fight the simulation for "
        "the cores; on 2 cores torch's default made one PPO update take 60 s instead of 0.7 s)",
    )
    return p


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    return build_parser().parse_args(argv)


@dataclass(frozen=True)
class RunPlan:
    """What a run trains, settled before anything is written (and read back by ``--resume``)."""

    algo: str
    seed: int
    n_envs: int
    total: int
    hyperparams: dict[str, Any]  # the rl-zoo3 entry as written, with this run's n_envs / n_timesteps
    env_kwargs: dict[str, Any]
    checkpoint_freq: int
    eval_freq: int
    eval_episodes: int
    vec: str = "auto"
    env_id: str = ENV_ID

    @property
    def backend(self) -> str:
        """The vector env the run steps: ``batch`` or ``subproc``."""
        return "subproc" if self.vec == "subproc" else "batch"

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RunPlan:
        raw = raw_hyperparams(args.algo, args.env_id, path=args.hyperparams)
        n_envs, total = int(args.n_envs or raw.get("n_envs", 1)), int(args.timesteps or raw["n_timesteps"])
        env_kwargs = {**(raw.get("env_kwargs") or {}), **args.env_kwargs}
        hp = {**raw, "n_envs": n_envs, "n_timesteps": total}
        return cls(args.algo, args.seed, n_envs, total, hp, env_kwargs, *_freqs(args), vec=args.vec, env_id=args.env_id)

    @classmethod
    def from_run(cls, run_dir: Path) -> RunPlan:
        """The plan of the run in ``run_dir``: its command, hyperparams.yml and env_kwargs.json."""
        missing = [n for n in (COMMAND_FILE, HYPERPARAMS_FILE, ENV_KWARGS_FILE) if not (run_dir / n).is_file()]
        if missing:
            raise SystemExit(f"--resume {run_dir}: not a quadtrot train run folder (no {', '.join(missing)})")
        original = parse_args(_original_argv(run_dir))
        hp = raw_hyperparams(original.algo, original.env_id, path=run_dir / HYPERPARAMS_FILE)
        env_kwargs = json.loads((run_dir / ENV_KWARGS_FILE).read_text())
        return cls(
            original.algo,
            original.seed,
            int(hp["n_envs"]),
            int(hp["n_timesteps"]),
            hp,
            env_kwargs,
            *_freqs(original),
            vec=original.vec,
            env_id=original.env_id,
        )

    def model_kwargs(self) -> dict[str, Any]:
        """The algorithm's constructor arguments (expression strings parsed; run keys dropped)."""
        hp = parse_hyperparams({k: v for k, v in self.hyperparams.items() if k not in RUN_KEYS}, HYPERPARAMS_FILE)
        hp.pop("normalize", None)
        hp.pop("policy", None)
        return hp

    @property
    def policy(self) -> str:
        return str(self.hyperparams.get("policy", "MlpPolicy"))

    @property
    def normalize(self) -> dict[str, Any] | None:
        """VecNormalize's arguments, or ``None`` without normalisation."""
        value = parse_hyperparams(self.hyperparams, HYPERPARAMS_FILE).get("normalize", False)
        return (value if isinstance(value, dict) else {}) if value else None


def _freqs(args: argparse.Namespace) -> tuple[int, int, int]:
    return args.checkpoint_freq, args.eval_freq, args.eval_episodes


def _original_argv(run_dir: Path) -> list[str]:
    """The arguments of the command that started the run (the first line of ``command.txt``)."""
    line = (run_dir / COMMAND_FILE).read_text().splitlines()[0]
    words = shlex.split(line)
    return words[2:] if words[:2] == ["quadtrot", "train"] else words


def resume_conflicts(argv: list[str], run_dir: Path, run: RunPlan) -> list[str]:
    """The options in ``argv`` (a ``--resume`` command) that ask for something else than the run's."""
    given = vars(build_parser(defaults=False).parse_args(argv))
    asked = parse_args(argv)
    asked.algo = given.get("algo", run.algo)
    asked.env_id = given.get("env_id", run.env_id)
    asked.hyperparams = given.get("hyperparams", run_dir / HYPERPARAMS_FILE)  # the run's, unless another is named
    plan = RunPlan.from_args(asked)
    option_field = {"timesteps": "total", "hyperparams": "hyperparams"} | {f.name: f.name for f in fields(RunPlan)}
    out = []
    runtime_only = {"resume", "no_progress", "torch_threads"}  # how to run, not what the run is
    for dest in sorted(set(given) - runtime_only):
        if dest == "out":
            same = (asked.out / run_dir.name).resolve() == run_dir.resolve()
            mine, theirs = asked.out, run_dir.parent
        elif dest == "init_from":
            same, mine, theirs = False, asked.init_from, "a run that already has its weights"
        else:
            name = option_field[dest]
            mine, theirs = getattr(plan, name), getattr(run, name)
            same = mine == theirs
        if not same:
            out.append(
                f"--{dest.replace('_', '-')} {json.dumps(mine, default=str)} (the run has {json.dumps(theirs, default=str)})"
            )
    return out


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
        from controllers import FootPlacementPI, PIAttitudeController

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


def save_agent(folder: Path, model: Any, vecnorm: Any, env_kwargs: dict[str, Any], env_id: str = ENV_ID) -> None:
    """Write an agent folder: ``model.zip``, ``vecnormalize.pkl`` (if normalised), ``env_kwargs.json``
    and ``env_id.txt``."""
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / MODEL_FILE)
    if vecnorm is not None:
        vecnorm.save(str(folder / VECNORMALIZE_FILE))
    (folder / ENV_KWARGS_FILE).write_text(json.dumps(env_kwargs, indent=2) + "\n")
    (folder / ENV_ID_FILE).write_text(env_id + "\n")


def plot_training_curve(progress_csvs: Path | list[Path], out: Path) -> None:
    """Training return and held-out attitude error (agent vs PI) against env steps. Several
    ``progress.csv`` files (a run and its ``--resume`` continuations, whose step counts go on) are
    joined: rows an earlier part logged past the step where the next one restarted are dropped."""
    import csv

    import matplotlib.pyplot as plt

    rows: list[dict[str, float]] = []
    for path in [progress_csvs] if isinstance(progress_csvs, Path) else progress_csvs:
        with path.open() as f:
            part = [{k: float(v) for k, v in r.items() if v not in (None, "")} for r in csv.DictReader(f)]
        start = min((r["time/total_timesteps"] for r in part), default=float("inf"))
        rows = [r for r in rows if r["time/total_timesteps"] < start] + part

    def column(name: str) -> tuple[list[float], list[float]]:
        kept = [r for r in rows if name in r]
        return [r["time/total_timesteps"] for r in kept], [r[name] for r in kept]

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


def checkpoint_steps(run_dir: Path) -> list[int]:
    """Env steps of the run's checkpoints, newest first."""
    name = re.compile(rf"^{CHECKPOINT_PREFIX}_(\d+)_steps\.zip$")
    found = (name.match(p.name) for p in (run_dir / CHECKPOINTS).glob("*.zip"))
    return sorted((int(m[1]) for m in found if m), reverse=True)


def _checkpoint_file(run_dir: Path, steps: int, kind: str = "", ext: str = "zip") -> Path:
    return run_dir / CHECKPOINTS / f"{CHECKPOINT_PREFIX}_{kind}{steps}_steps.{ext}"


def require_rl_extra() -> None:
    """Exit with the install hint where the ``rl`` extra is missing (instead of a traceback)."""
    import importlib

    missing = []
    for name in ("yaml", "stable_baselines3", "torch"):
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise SystemExit(f"{RL_EXTRA_HINT} (missing: {', '.join(missing)})")


def main(argv: list[str] | None = None) -> Path:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse_args(argv)
    require_rl_extra()
    import torch
    import yaml
    from stable_baselines3.common.utils import set_random_seed

    import quadtrot_env  # noqa: F401  (registers QuadTrot-v0 in this process)

    if args.torch_threads < 1:
        raise SystemExit(f"--torch-threads must be >= 1; got {args.torch_threads}")
    if not 1 <= args.eval_episodes <= MAX_EVAL_EPISODES:
        raise SystemExit(f"--eval-episodes must be in [1, {MAX_EVAL_EPISODES}]; got {args.eval_episodes}")
    torch.set_num_threads(args.torch_threads)
    if args.resume is not None:
        run_dir = args.resume
        plan = RunPlan.from_run(run_dir)
        conflicts = resume_conflicts(argv, run_dir, plan)
        if conflicts:
            raise SystemExit(
                f"--resume {run_dir}: refusing options that differ from the run's own: {'; '.join(conflicts)}. "
                "Drop them to continue the run as it was started."
            )
        if (run_dir / STATS_FILE).is_file():
            print(f"{run_dir} already finished ({STATS_FILE} is there); nothing to resume")
            return run_dir
    else:
        plan = RunPlan.from_args(args)
        _check_env_kwargs(plan.env_id, plan.env_kwargs)  # a clear error now, not one from a worker process
        run_dir = args.out / f"{plan.env_id}__{plan.algo}__{plan.seed}__{int(time.time())}"

    set_random_seed(plan.seed)
    venv = _make_venv(plan)
    model, venv, resumed_at = _make_model(plan, venv, run_dir if args.resume else None, args.init_from)
    log_dir = run_dir if resumed_at is None else run_dir / f"resumed_{resumed_at}_steps"
    if args.resume is None:  # the run folder, with what it takes to resume it, before the first step
        run_dir.mkdir(parents=True, exist_ok=False)
        (run_dir / COMMAND_FILE).write_text(_command_line(argv) + "\n")
        (run_dir / ENV_KWARGS_FILE).write_text(json.dumps(plan.env_kwargs, indent=2) + "\n")
        (run_dir / HYPERPARAMS_FILE).write_text(yaml.safe_dump({plan.env_id: plan.hyperparams}, sort_keys=False))
    else:
        with (run_dir / COMMAND_FILE).open("a") as f:
            f.write(f"# resumed at {resumed_at or 0} steps: {_command_line(argv)}\n")
    print(f"run {run_dir.name} -> {run_dir}" + (f" (resumed at {resumed_at or 0} steps)" if args.resume else ""))
    elapsed = _learn(plan, model, venv, run_dir, log_dir, args.no_progress)

    save_agent(run_dir, model, _vecnorm(venv), plan.env_kwargs, plan.env_id)
    stats = {"env_steps": int(model.num_timesteps), "wall_s": elapsed}
    stats["env_steps_per_s"] = (model.num_timesteps - (resumed_at or 0)) / max(elapsed, 1e-9)
    if args.resume:
        stats["resumed_at_env_steps"] = resumed_at or 0
    (run_dir / STATS_FILE).write_text(json.dumps(stats, indent=2) + "\n")
    parts = [run_dir / "progress.csv", *sorted(run_dir.glob("resumed_*_steps/progress.csv"), key=_resumed_at)]
    plot_training_curve([p for p in parts if p.is_file()], run_dir / "training_curve.png")
    venv.close()
    print(json.dumps({"run": run_dir.name, "dir": str(run_dir), **stats}, indent=2))
    return run_dir


def _resumed_at(progress: Path) -> int:
    return int(progress.parent.name.split("_")[1])


def _command_line(argv: list[str]) -> str:
    return "quadtrot train " + " ".join(shlex.quote(a) for a in argv)


def _check_env_kwargs(env_id: str, env_kwargs: dict[str, Any]) -> None:
    import gymnasium as gym

    gym.make(env_id, **env_kwargs).close()


def _make_venv(plan: RunPlan) -> Any:
    """The run's seeded vector env: env ``i`` is seeded ``seed + i`` at the first reset, on either
    backend (the batch and the worker processes walk the same episodes)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if plan.backend == "batch":
        from quadtrot_env.sb3 import BatchVecEnv

        venv = VecMonitor(BatchVecEnv(plan.n_envs, plan.env_kwargs, env_id=plan.env_id))
        venv.seed(plan.seed)
        return venv
    vec_cls = SubprocVecEnv if plan.n_envs > 1 else DummyVecEnv
    return make_vec_env(
        f"quadtrot_env:{plan.env_id}",
        n_envs=plan.n_envs,
        seed=plan.seed,
        vec_env_cls=vec_cls,
        env_kwargs=plan.env_kwargs,
    )


def _make_model(
    plan: RunPlan, venv: Any, resume_dir: Path | None, init_from: Path | None
) -> tuple[Any, Any, int | None]:
    """``(model, venv, resumed_at)``: from the newest complete checkpoint of ``resume_dir``
    (``resumed_at`` its steps; 0 when the run stopped before its first checkpoint), from an
    agent (``init_from``), or new (``resumed_at`` None)."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    algo = {"ppo": PPO, "sac": SAC}[plan.algo]
    if resume_dir is not None:
        for steps in checkpoint_steps(resume_dir):
            loaded = _load_checkpoint(algo, plan, venv, resume_dir, steps)
            if loaded is not None:
                return (*loaded, steps)
        print(f"{resume_dir}: no complete checkpoint; starting the run over in it")
    if init_from is not None:  # the agent's weights and statistics, a new step count
        files = find_agent_files(init_from)
        if files.vecnormalize is not None:
            vecnorm = read_vecnormalize(files.vecnormalize)
            vecnorm.set_venv(venv)
            venv = vecnorm
        model = algo.load(files.model, env=venv, device="cpu", seed=plan.seed)
        model.num_timesteps, model._last_obs = 0, None  # a new run: its own count, a fresh reset
        return model, venv, None
    if plan.normalize is not None:
        venv = VecNormalize(venv, **plan.normalize)
    model = algo(plan.policy, venv, seed=plan.seed, device="cpu", verbose=0, **plan.model_kwargs())
    return model, venv, 0 if resume_dir is not None else None


def _load_checkpoint(algo: Any, plan: RunPlan, venv: Any, run_dir: Path, steps: int) -> tuple[Any, Any] | None:
    """``(model, venv)`` from checkpoint ``steps``, or ``None`` if a piece is missing or unreadable
    (a run killed while writing it)."""
    stats = _checkpoint_file(run_dir, steps, "vecnormalize_", "pkl")
    buffer = _checkpoint_file(run_dir, steps, "replay_buffer_", "pkl")
    needed = [stats] * (plan.normalize is not None) + [buffer] * (plan.algo == "sac")
    if any(not p.is_file() for p in needed):
        return None
    try:
        if plan.normalize is not None:
            vecnorm = read_vecnormalize(stats)
            vecnorm.set_venv(venv)
            venv = vecnorm
        model = algo.load(_checkpoint_file(run_dir, steps), env=venv, device="cpu")
        if plan.algo == "sac":
            model.load_replay_buffer(buffer)
    except Exception as exc:  # any unreadable piece: try the previous checkpoint
        print(f"skipping checkpoint {steps}: {type(exc).__name__}: {exc}")
        return None
    model._last_obs = None  # a fresh env: learn() resets it (the saved observation is stale)
    return model, venv


def _learn(plan: RunPlan, model: Any, venv: Any, run_dir: Path, log_dir: Path, no_progress: bool) -> float:
    """Train up to the plan's total (counting on from the model's steps); returns the wall time."""
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure

    model.set_logger(configure(str(log_dir), ["stdout", "csv", "tensorboard"]))
    vecnorm = _vecnorm(venv)
    every = max(plan.checkpoint_freq // plan.n_envs, 1)
    checkpoints = CheckpointCallback(
        every, str(run_dir / CHECKPOINTS), CHECKPOINT_PREFIX, save_replay_buffer=True, save_vecnormalize=True
    )
    callbacks = [checkpoints]
    if plan.eval_freq > 0:
        seeds = eval_seeds(plan.eval_episodes)
        best = run_dir / "best"
        callbacks.append(make_eval_callback(plan.env_id, plan.env_kwargs, vecnorm, plan.eval_freq, seeds, best))
    remaining = plan.total - model.num_timesteps
    start = time.perf_counter()
    if remaining > 0:
        model.learn(
            remaining, callback=CallbackList(callbacks), progress_bar=not no_progress, reset_num_timesteps=False
        )
    return time.perf_counter() - start


def eval_seeds(episodes: int) -> list[int]:
    """The seeds of the in-training evaluation's ``episodes`` episodes, from :data:`EVAL_FIRST_SEED`."""
    return list(range(EVAL_FIRST_SEED, EVAL_FIRST_SEED + episodes))


def _vecnorm(venv: Any) -> Any:
    """The VecNormalize wrapper, if the run normalises (its statistics are saved with the agent)."""
    return venv if hasattr(venv, "obs_rms") else None
