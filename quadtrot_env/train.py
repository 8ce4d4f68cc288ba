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
* at the end: ``model.zip``, ``vecnormalize.pkl``, ``training_stats.json``, ``training_curve.png``
  (a shipped seed folder carried on, whose top holds the shipped agent and its ``eval.json``,
  saves its final agent to ``final/`` instead).

``--seeds 1-5`` runs one such run per seed (``--workers N`` at a time, or ``--ray [ADDRESS]`` as
Ray tasks; :mod:`quadtrot_env.sweep`), each in its own process and folder.

``--resume RUN_DIR`` continues a run that stopped (even killed with SIGKILL) from its newest
complete checkpoint (model, VecNormalize, SAC replay buffer), with the run's own env kwargs and
hyperparameters, counting on (``reset_num_timesteps=False``: the step counter and the checkpoint
numbers continue) up to the run's total; the continuation logs to ``RUN_DIR/resumed_{N}_steps/``.
Options given with ``--resume`` must agree with the run's (it refuses otherwise), except
``--stage-env-kwargs JSON``: a curriculum stage, the run going on from its newest checkpoint with
those env kwargs merged over its own (harder pushes, say). ``stages.json`` records each stage's
first step and env kwargs, ``env_kwargs.json`` becomes the stage's, and the in-training evaluation
runs on the stage's scenario, ranking its agents above the earlier stages'; and ``--timesteps N``,
which carries the run on (finished or not) to a new total above its own, recorded in its
``hyperparams.yml``. ``--from-agent`` (with ``--timesteps``) branches the run at its shipped or
best agent instead of its newest checkpoint, setting what came later aside in
``branched_off_{S}_steps/``. ``--init-from AGENT`` starts a new run from an agent's weights and
statistics instead.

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
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import controllers  # noqa: F401  (registers base_policy="pi" for the envs built here)
from quadtrot_env.agents import (
    COMMAND_FILE,
    ENV_KWARGS_FILE,
    HYPERPARAMS_FILE,
    MODEL_FILE,
    VECNORMALIZE_FILE,
    find_agent_files,
    read_vecnormalize,
    require_rl_extra,
    save_agent,
)
from quadtrot_env.run_plan import (
    RunPlan,
    build_parser,
    check_args,
    check_sweep_args,
    parse_args,
    resume_conflicts,
    round_total,
)
from quadtrot_env.sweep import RUN_DIR_PREFIX, parse_seeds, run_sweep
from quadtrot_env.train_eval import EVAL_FILE, eval_seeds, make_eval_callback

if TYPE_CHECKING:
    from quadtrot_env.layout import Layout

CHECKPOINTS = "checkpoints"
CHECKPOINT_PREFIX = "model"
STATS_FILE = "training_stats.json"
STAGES_FILE = "stages.json"
FINAL = "final"
"""Where a carried-on shipped seed folder saves the run's final agent (its top holds the shipped one)."""
BEST = "best"
"""The in-training evaluation's best agent (or, in a shipped seed folder, only its ``eval.json``)."""
BRANCHED_PREFIX = "branched_off_"
"""``branched_off_{S}_steps/``: what a run did from step S on, set aside by ``--from-agent``."""


def read_progress(progress_csvs: Path | list[Path]) -> list[dict[str, float]]:
    """The logged rows of a run's ``progress.csv`` files (the run and its ``--resume``
    continuations, whose step counts go on), joined: rows an earlier part logged past the step where
    the next one restarted are dropped, and ``time/time_elapsed`` goes on too (a continuation's
    clock starts at 0: it is offset by the last kept row's, so that it is the wall time of the
    training the row's steps took)."""
    import csv

    elapsed = "time/time_elapsed"
    rows: list[dict[str, float]] = []
    for path in [progress_csvs] if isinstance(progress_csvs, Path) else progress_csvs:
        with path.open() as f:
            part = [{k: float(v) for k, v in r.items() if v not in (None, "")} for r in csv.DictReader(f)]
        start = min((r["time/total_timesteps"] for r in part), default=float("inf"))
        rows = [r for r in rows if r["time/total_timesteps"] < start]
        offset = max((r[elapsed] for r in rows if elapsed in r), default=0.0)
        rows += [{**r, elapsed: r[elapsed] + offset} if elapsed in r else r for r in part]
    return rows


def progress_files(run_dir: Path) -> list[Path]:
    """A run's ``progress.csv`` and its continuations', in order."""
    parts = [run_dir / "progress.csv", *sorted(run_dir.glob("resumed_*_steps/progress.csv"), key=part_start)]
    return [p for p in parts if p.is_file()]


def plot_training_curve(progress_csvs: Path | list[Path], out: Path) -> None:
    """Training return and held-out attitude error (agent vs PI) against env steps, from
    :func:`read_progress` of ``progress_csvs``."""
    import matplotlib.pyplot as plt

    rows = read_progress(progress_csvs)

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


def main(argv: list[str] | None = None) -> Path:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse_args(argv)
    require_rl_extra("quadtrot train")
    import torch
    import yaml
    from stable_baselines3.common.utils import set_random_seed

    import quadtrot_env  # noqa: F401  (registers QuadTrot-v0 in this process)

    check_args(args)
    check_sweep_args(args, vars(build_parser(defaults=False).parse_args(argv)))
    if args.seeds is not None:
        return _sweep(args, argv)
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
        branch = None
        if args.from_agent:  # checked before anything moves
            total = round_total(plan.algo, plan.hyperparams, plan.n_envs, int(args.timesteps))
            branch = branch_point(run_dir, plan, total)
            plan = replace(plan, env_kwargs=branch.stages[-1]["env_kwargs"])
        else:
            total = plan.total if args.timesteps is None else _carried_total(plan, run_dir, int(args.timesteps))
        carried_on = branch is not None or total > plan.total
        plan = replace(plan, total=total, hyperparams={**plan.hyperparams, "n_timesteps": total})
        if not carried_on and (run_dir / STATS_FILE).is_file():
            print(f"{run_dir} already finished ({STATS_FILE} is there); nothing to resume")
            return run_dir
        if args.stage_env_kwargs is not None:
            plan = replace(plan, env_kwargs={**plan.env_kwargs, **args.stage_env_kwargs})
            _check_env_kwargs(plan.env_id, plan.env_kwargs)
        if branch is not None:
            widening = _observation_change(branch, plan)  # refused before anything moves
            with tempfile.TemporaryDirectory() as folder:
                if widening is not None:  # widened to the side first: a failure leaves the run as it was
                    branch = replace(branch, source=_widened(branch, plan, *widening, Path(folder)))
                branch_from_agent(branch)
    else:
        plan = RunPlan.from_args(args)
        _check_env_kwargs(plan.env_id, plan.env_kwargs)  # a clear error now, not one from a worker process
        run_dir = _new_run_dir(args.out, f"{plan.env_id}__{plan.algo}__{plan.seed}__{int(time.time())}")

    set_random_seed(plan.seed)
    venv = _make_venv(plan)
    model, venv, resumed_at = _make_model(plan, venv, run_dir if args.resume else None, args.init_from)
    log_dir = run_dir if resumed_at is None else run_dir / f"resumed_{resumed_at}_steps"
    if args.resume is None:  # the run folder, with what it takes to resume it, before the first step
        run_dir.mkdir(parents=True)
        (run_dir / COMMAND_FILE).write_text(_command_line(argv) + "\n")
        (run_dir / ENV_KWARGS_FILE).write_text(json.dumps(plan.env_kwargs, indent=2) + "\n")
        (run_dir / HYPERPARAMS_FILE).write_text(yaml.safe_dump({plan.env_id: plan.hyperparams}, sort_keys=False))
    else:
        if carried_on:
            (run_dir / HYPERPARAMS_FILE).write_text(yaml.safe_dump({plan.env_id: plan.hyperparams}, sort_keys=False))
        with (run_dir / COMMAND_FILE).open("a") as f:
            f.write(f"# resumed at {resumed_at or 0} steps: {_command_line(argv)}\n")
        if args.stage_env_kwargs is not None:
            record_stage(run_dir, plan.env_kwargs, resumed_at or 0)
    print(f"run {run_dir.name} -> {run_dir}" + (f" (resumed at {resumed_at or 0} steps)" if args.resume else ""))
    try:
        elapsed = _learn(plan, model, venv, run_dir, log_dir, args.no_progress, len(read_stages(run_dir)) - 1)
    except KeyboardInterrupt:
        venv.close()
        raise SystemExit(
            f"\ninterrupted at {model.num_timesteps} env steps; the run continues from its newest checkpoint "
            f"(every {plan.checkpoint_freq} steps) with: quadtrot train --resume {run_dir}"
        ) from None

    # a shipped seed folder carried on keeps its shipped agent on top (its eval.json says which)
    final_dir = run_dir / FINAL if (run_dir / EVAL_FILE).is_file() else run_dir
    save_agent(final_dir, model, _vecnorm(venv), plan.env_kwargs, plan.env_id)
    stats = {"env_steps": int(model.num_timesteps), "wall_s": elapsed}
    stats["env_steps_per_s"] = (model.num_timesteps - (resumed_at or 0)) / max(elapsed, 1e-9)
    if args.resume:
        stats["resumed_at_env_steps"] = resumed_at or 0
    (run_dir / STATS_FILE).write_text(json.dumps(stats, indent=2) + "\n")
    plot_training_curve(progress_files(run_dir), run_dir / "training_curve.png")
    venv.close()
    print(json.dumps({"run": run_dir.name, "dir": str(run_dir), **stats}, indent=2))
    print(f"{RUN_DIR_PREFIX}{run_dir}")
    return run_dir


def read_stages(run_dir: Path) -> list[dict[str, Any]]:
    """A run's curriculum stages (``stages.json``), each ``{"from_env_steps", "env_kwargs"}``, in
    order; a run never staged has its one stage, from step 0 with its env kwargs."""
    path = run_dir / STAGES_FILE
    if path.is_file():
        return json.loads(path.read_text())
    kwargs = run_dir / ENV_KWARGS_FILE
    return [{"from_env_steps": 0, "env_kwargs": json.loads(kwargs.read_text()) if kwargs.is_file() else {}}]


def _carried_total(plan: RunPlan, run_dir: Path, asked: int) -> int:
    """The total (whole rounds) of ``--resume RUN --timesteps N``: the run's own (a repeated
    option), or a higher one that carries the run on. Refuses a lower one, which would stop it short."""
    total = round_total(plan.algo, plan.hyperparams, plan.n_envs, asked)
    if total < plan.total:
        raise SystemExit(
            f"--resume {run_dir} --timesteps {asked}: the run's total is already {plan.total} env steps; "
            f"--timesteps with --resume carries a run on, so it must be at least {plan.total}"
        )
    return total


@dataclass(frozen=True)
class BranchPoint:
    """Where ``--from-agent`` branches a run: its agent's folder, env steps and the stages before."""

    run_dir: Path
    source: Path
    steps: int
    stages: list[dict[str, Any]]
    aside: Path
    """Where what the run did from the agent's step on goes (:func:`aside_folder`)."""


def aside_folder(run_dir: Path, steps: int) -> Path:
    """``branched_off_{S}_steps/``, or ``…_steps_2/``, ``_3/``… for a run branched at ``S`` again
    (a second stage tried from the same agent): no branch overwrites another."""
    base = run_dir / f"{BRANCHED_PREFIX}{steps}_steps"
    k = 2
    folder = base
    while folder.exists():
        folder, k = base.with_name(f"{base.name}_{k}"), k + 1
    return folder


def set_aside_branches(run_dir: Path) -> list[tuple[int, list[Path]]]:
    """The branches ``--from-agent`` set aside in ``run_dir``: each one's step S and its log parts."""
    out = []
    for aside in sorted(p for p in run_dir.glob(f"{BRANCHED_PREFIX}*") if p.is_dir()):
        parts = sorted(aside.glob("resumed_*_steps/progress.csv"), key=part_start)
        out.append((int(aside.name.removeprefix(BRANCHED_PREFIX).split("_")[0]), parts))
    return out


def branch_point(run_dir: Path, plan: RunPlan, total: int) -> BranchPoint:
    """The branch of ``--resume RUN --from-agent --timesteps N``: the run's agent with its
    ``eval.json`` (the top of a shipped seed folder, else ``best/``) and the stages before its step
    ``S``. Refuses SAC (an agent has no replay buffer), a run without such an agent and a total not
    above ``S``."""
    if plan.algo != "ppo":
        raise SystemExit(f"--from-agent: {plan.algo.upper()} resumes with its replay buffer, which an agent has not")
    source = run_dir if (run_dir / EVAL_FILE).is_file() and (run_dir / MODEL_FILE).is_file() else run_dir / BEST
    if not ((source / EVAL_FILE).is_file() and (source / MODEL_FILE).is_file()):
        raise SystemExit(f"--from-agent: {run_dir} has no agent with its {EVAL_FILE} (at the top or in {BEST}/)")
    steps = int(json.loads((source / EVAL_FILE).read_text())["env_steps"])
    if total <= steps:
        raise SystemExit(
            f"--from-agent: cannot branch {run_dir}: --timesteps {total} is not above the agent's {steps} env steps"
        )
    stages = [s for s in read_stages(run_dir) if s["from_env_steps"] < steps]
    return BranchPoint(run_dir, source, steps, stages, aside_folder(run_dir, steps))


def branch_from_agent(branch: BranchPoint) -> None:
    """Make the branch's agent the run's newest checkpoint: every checkpoint, log part, final agent
    and stage from its step on moves to ``branched_off_{S}_steps/``, and ``env_kwargs.json`` is the
    agent's stage's again (:func:`branch_point`)."""
    run_dir, steps, aside = branch.run_dir, branch.steps, branch.aside
    (aside / CHECKPOINTS).mkdir(parents=True)
    for n in (n for n in checkpoint_steps(run_dir) if n >= steps):
        for kind, ext in (("", "zip"), ("vecnormalize_", "pkl"), ("replay_buffer_", "pkl")):
            path = _checkpoint_file(run_dir, n, kind, ext)
            if path.is_file():
                path.rename(aside / CHECKPOINTS / path.name)
    later = [p for p in run_dir.glob("resumed_*_steps") if part_start(p / "progress.csv") >= steps]
    for path in [*later, run_dir / FINAL, run_dir / STATS_FILE]:
        if path.exists():
            path.rename(aside / path.name)
    shutil.copyfile(branch.source / MODEL_FILE, _checkpoint_file(run_dir, steps))
    shutil.copyfile(branch.source / VECNORMALIZE_FILE, _checkpoint_file(run_dir, steps, "vecnormalize_", "pkl"))
    if (run_dir / STAGES_FILE).is_file():
        shutil.copyfile(run_dir / STAGES_FILE, aside / STAGES_FILE)
        (run_dir / STAGES_FILE).write_text(json.dumps(branch.stages, indent=2) + "\n")
    (run_dir / ENV_KWARGS_FILE).write_text(json.dumps(branch.stages[-1]["env_kwargs"], indent=2) + "\n")
    print(f"branched {run_dir} at its agent's {steps} env steps; what came later is in {aside}")


def _observation_change(branch: BranchPoint, plan: RunPlan) -> tuple[Layout, Layout] | None:
    """``(old, new)`` observation layouts where the branch's stage observes more than its agent did
    (an error where it is not the old observation with fields appended), else ``None``."""
    from quadtrot_env.observation import observation_layout
    from quadtrot_env.widen import check_prefix

    old = observation_layout(bool(branch.stages[-1]["env_kwargs"].get("observe_odometry", False)))
    new = observation_layout(bool(plan.env_kwargs.get("observe_odometry", False)))
    if old.sizes == new.sizes:
        return None
    try:
        check_prefix(old, new)
    except ValueError as exc:
        raise SystemExit(f"--from-agent {branch.run_dir}: {exc}") from None
    return old, new


def _widened(branch: BranchPoint, plan: RunPlan, old: Layout, new: Layout, folder: Path) -> Path:
    """A copy in ``folder`` of the branch's agent widened for the stage's observation
    (:mod:`quadtrot_env.widen`), its new fields measured over one episode of ``WARMUP_ROBOTS`` robots
    in an env of its own (the run's env keeps its seeding)."""
    from quadtrot_env.widen import WARMUP_ROBOTS, widen_checkpoint

    for name in (MODEL_FILE, VECNORMALIZE_FILE):
        shutil.copyfile(branch.source / name, folder / name)
    venv = _make_venv(replace(plan, n_envs=min(plan.n_envs, WARMUP_ROBOTS)))
    try:
        widen_checkpoint(folder / MODEL_FILE, folder / VECNORMALIZE_FILE, venv)
    finally:
        venv.close()
    print(f"widened the agent at {branch.steps} env steps from {old.size} to {new.size} observations")
    return folder


def record_stage(run_dir: Path, env_kwargs: dict[str, Any], at_steps: int) -> None:
    """Start a curriculum stage at ``at_steps``: ``env_kwargs`` from there on, appended to
    ``stages.json`` and written to ``env_kwargs.json`` (what a later ``--resume`` and the agent use)."""
    stages = [s for s in read_stages(run_dir) if s["from_env_steps"] < at_steps]
    stages.append({"from_env_steps": at_steps, "env_kwargs": env_kwargs})
    (run_dir / STAGES_FILE).write_text(json.dumps(stages, indent=2) + "\n")
    (run_dir / ENV_KWARGS_FILE).write_text(json.dumps(env_kwargs, indent=2) + "\n")


def _sweep(args: argparse.Namespace, argv: list[str]) -> Path:
    """``--seeds``: every seed's run (:mod:`quadtrot_env.sweep`); returns the runs' parent folder."""
    try:
        seeds = parse_seeds(args.seeds)
        runs = run_sweep(argv, seeds, args.workers, args.ray or None, use_ray=args.ray is not None)
    except (ValueError, RuntimeError) as error:
        raise SystemExit(str(error)) from None
    for seed, run in zip(seeds, runs, strict=True):
        print(f"seed {seed}: {run}")
    return args.out


def _new_run_dir(out: Path, name: str) -> Path:
    """``out/name``, or ``out/name_2``, ``_3``... where a run started in the same second has it."""
    run_dir, k = out / name, 1
    while run_dir.exists():
        k += 1
        run_dir = out / f"{name}_{k}"
    return run_dir


def part_start(progress: Path) -> int:
    """The env step a log part (a ``progress.csv``) starts at: N in ``resumed_N_steps/``, else 0."""
    folder = progress.parent.name
    return int(folder.split("_")[1]) if folder.startswith("resumed_") else 0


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

        batch = BatchVecEnv(plan.n_envs, plan.env_kwargs, env_id=plan.env_id, stagger_starts=plan.stagger_starts)
        venv = VecMonitor(batch)
        venv.seed(plan.seed)
        return venv
    vec_cls = SubprocVecEnv if plan.n_envs > 1 else DummyVecEnv
    return make_vec_env(
        f"controllers:{plan.env_id}",  # a worker imports the controllers first: they register base_policy="pi"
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


def _learn(
    plan: RunPlan, model: Any, venv: Any, run_dir: Path, log_dir: Path, no_progress: bool, stage: int = 0
) -> float:
    """Train up to the plan's total (counting on from the model's steps) in curriculum ``stage``;
    returns the wall time."""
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
        best = run_dir / BEST
        callbacks.append(make_eval_callback(plan.env_id, plan.env_kwargs, vecnorm, plan.eval_freq, seeds, best, stage))
    remaining = plan.total - model.num_timesteps
    start = time.perf_counter()
    if remaining > 0:
        model.learn(
            remaining, callback=CallbackList(callbacks), progress_bar=not no_progress, reset_num_timesteps=False
        )
    return time.perf_counter() - start


def _vecnorm(venv: Any) -> Any:
    """The VecNormalize wrapper, if the run normalises (its statistics are saved with the agent)."""
    return venv if hasattr(venv, "obs_rms") else None
