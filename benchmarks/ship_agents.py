"""Ship training runs as a method's agents: ``benchmarks/agents/<name>/seed_<k>/``.

Usage: python -m benchmarks.ship_agents NAME RUN_DIR [RUN_DIR ...] [--agents benchmarks/agents]

Each run (a ``quadtrot train`` folder, stopped or finished) gives one ``seed_<k>`` folder, ``k`` its
training seed: its ``best/`` agent (the in-training evaluation's best with no falls, that trots on the
joystick: :meth:`~quadtrot_env.train_eval.EvalTask.rank`; for a shipped
seed folder carried on, the better of ``best/`` and the folder's own agent; the newest checkpoint
where it has none) with the run's command, hyperparameters and progress logs, so that
``benchmarks.rl_statistics`` reads the learning curve next to the agent, and the run's newest
checkpoint and ``best/eval.json`` (the best score so far), so that a copy of the folder is a run
folder ``quadtrot train --resume`` carries on to the run's total, keeping the shipped agent unless
it finds a better one. The method's
``README.md`` lists every seed: env steps and wall time trained, the steps of the shipped agent and
its in-training evaluation score. An earlier folder of the same name is replaced.
"""

from __future__ import annotations

import argparse
import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from quadtrot_env.agents import (
    COMMAND_FILE,
    ENV_ID_FILE,
    ENV_KWARGS_FILE,
    HYPERPARAMS_FILE,
    MODEL_FILE,
    VECNORMALIZE_FILE,
)
from quadtrot_env.run_plan import RunPlan
from quadtrot_env.train import (
    BEST,
    CHECKPOINT_PREFIX,
    CHECKPOINTS,
    STAGES_FILE,
    checkpoint_steps,
    part_start,
    progress_files,
    read_progress,
    set_aside_branches,
)
from quadtrot_env.train_eval import EVAL_FILE, EVAL_TASKS

AGENT_ROOT = Path(__file__).resolve().parent / "agents"


def _wall(parts: list[Path]) -> float:
    """Wall time (s) of a run's log parts, each part's own clock added up."""
    return sum(max((r.get("time/time_elapsed", 0.0) for r in read_progress(p)), default=0.0) for p in parts)


def _last_step(part: Path) -> float:
    return max((r["time/total_timesteps"] for r in read_progress(part)), default=0.0)


def trained(run: Path) -> dict[str, float]:
    """Env steps trained (a finished run's total, else its newest checkpoint's, plus what each branch
    set aside by ``--from-agent`` trained past its branch step), the last step the run's logs
    reach, and wall time (s, every part of the run and of its set-aside branches added up)."""
    parts = progress_files(run)
    rows = read_progress(parts)
    stats = run / "training_stats.json"
    steps = json.loads(stats.read_text())["env_steps"] if stats.is_file() else max(checkpoint_steps(run), default=0)
    wall = _wall(parts)
    counted: set[int] = set()
    for at, aside in set_aside_branches(run):  # each branch's steps past its branch point, in any log part
        # a part begun before S ran on into the first branch set aside at S; a later try from S resumed at S
        before = [p for p in parts if part_start(p) < at] if at not in counted else []
        counted.add(at)
        steps += max((_last_step(p) for p in [*before, *aside]), default=at) - at
        wall += _wall(aside)
    return {
        "env_steps": float(steps),
        "logged_env_steps": max((r["time/total_timesteps"] for r in rows), default=0.0),
        "wall_s": wall,
    }


AGENT_FILES = (MODEL_FILE, VECNORMALIZE_FILE, ENV_ID_FILE, EVAL_FILE)
"""The agent's own files; ``env_kwargs.json`` is the run's (its current curriculum stage's, so that
``--resume`` on the folder goes on as the run would; ``stages.json`` has each stage's)."""


def best_source(run: Path, env_id: str) -> Path | None:
    """The folder of the run's best agent by :meth:`~quadtrot_env.train_eval.EvalTask.rank`:
    ``best/``, or the run folder itself where it is a shipped seed folder carried on (its own agent
    and ``eval.json`` at the top) and ``best/`` has not beaten that agent since; ``None`` where
    neither holds an evaluated agent without falls."""
    task = EVAL_TASKS[env_id]
    candidates = [d for d in (run / BEST, run) if (d / MODEL_FILE).is_file() and (d / EVAL_FILE).is_file()]
    scored = [(json.loads((d / EVAL_FILE).read_text()), d) for d in candidates]
    scored = [(e, d) for e, d in scored if task.key in e and e.get("falls", 0) == 0]
    return max(scored, key=lambda ed: task.rank(ed[0]))[1] if scored else None


def ship(run: Path, dest: Path, env_id: str) -> dict[str, Any]:
    """Copy one run's agent and logs into ``dest``; returns its README row."""
    source = best_source(run, env_id)
    newest = max(checkpoint_steps(run), default=None)
    prefix = run / CHECKPOINTS / CHECKPOINT_PREFIX
    checkpoint = (Path(f"{prefix}_{newest}_steps.zip"), Path(f"{prefix}_vecnormalize_{newest}_steps.pkl"))
    if source is None and newest is None:
        raise SystemExit(f"{run}: no best/ agent and no checkpoint to ship")
    staged = dest.with_name(dest.name + ".staging")  # the run may be a copy of dest itself
    if staged.exists():
        shutil.rmtree(staged)
    staged.mkdir(parents=True)
    if source is not None:
        for name in AGENT_FILES:
            if (source / name).is_file():
                shutil.copy2(source / name, staged / name)
        chosen = json.loads((source / EVAL_FILE).read_text())
        # the best so far, for a copy that is carried on: its evaluations must beat this to replace it
        (staged / BEST).mkdir()
        (staged / BEST / EVAL_FILE).write_text(json.dumps(chosen) + "\n")
    else:
        shutil.copy2(checkpoint[0], staged / MODEL_FILE)
        shutil.copy2(checkpoint[1], staged / VECNORMALIZE_FILE)
        (staged / ENV_ID_FILE).write_text(env_id + "\n")
        chosen = {"env_steps": newest}
    if newest is not None:
        (staged / CHECKPOINTS).mkdir()
        for path in checkpoint:
            shutil.copy2(path, staged / CHECKPOINTS / path.name)
    for name in (COMMAND_FILE, HYPERPARAMS_FILE, ENV_KWARGS_FILE):
        shutil.copy2(run / name, staged / name)
    if (run / STAGES_FILE).is_file():  # a run with curriculum stages
        shutil.copy2(run / STAGES_FILE, staged / STAGES_FILE)
    for part in [*progress_files(run), *(p for _, aside in set_aside_branches(run) for p in aside)]:
        target = staged / part.relative_to(run)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(part, target)
    row = {"seed": dest.name, "run": run.name, **trained(run), "agent": chosen}
    if dest.exists():
        shutil.rmtree(dest)
    staged.rename(dest)
    return row


def readme(name: str, env_id: str, rows: list[dict[str, Any]]) -> list[str]:
    """The method's README: how the folders were made, and a row per seed with the shipped agent's
    in-training evaluation score (the env id's ranking key, :data:`~quadtrot_env.train_eval.EVAL_TASKS`)."""
    key = EVAL_TASKS[env_id].key
    lines = [
        f"# {name}",
        "",
        "Shipped by `python -m benchmarks.ship_agents`: each seed's `best/` agent (the in-training "
        "evaluation's best with no falls, seeds 1000 on; on the joystick also trotting at held commands) with "
        "its run's `command.txt`, `stages.json` where it has curriculum stages, `hyperparams.yml` "
        "and progress logs. Env steps and wall time count every part of the run, branches set aside by "
        "`--from-agent` included; wall time is on this project's 2-core machines, "
        "two to five runs at a time. `checkpoints/` holds each run's newest checkpoint: `quadtrot train --resume` on a copy "
        "of a seed folder carries its run on to the total in its `hyperparams.yml`.",
        "",
        f"| seed | env steps trained | wall time (min) | shipped agent at (env steps) | its eval {key} | eval falls "
        "| held commands trotted |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        agent = r["agent"]
        score = agent.get(key)
        score_text = "-" if score is None else f"{score:.3f}"
        falls, trots = agent.get("falls"), agent.get("trot_fraction")
        lines.append(
            f"| {r['seed']} | {r['env_steps']:,.0f} | {r['wall_s'] / 60:.1f} | {agent['env_steps']:,.0f} | "
            f"{score_text} | {'-' if falls is None else int(falls)} | {'-' if trots is None else f'{trots:.0%}'} |"
        )
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", help="the method's folder name under --agents")
    parser.add_argument("runs", nargs="+", type=Path, help="run folders, one per training seed")
    parser.add_argument("--agents", type=Path, default=AGENT_ROOT)
    args = parser.parse_args(argv)
    plans = [(run, RunPlan.from_run(run)) for run in args.runs]
    seeds = [plan.seed for _, plan in plans]
    if len(set(seeds)) != len(seeds):
        parser.error(f"two runs share a training seed: {sorted(seeds)}")
    env_ids = {plan.env_id for _, plan in plans}
    if len(env_ids) != 1:
        parser.error(f"the runs are for different envs {sorted(env_ids)}; one method is one env id")
    (env_id,) = env_ids
    method = args.agents / args.name
    ordered = sorted(plans, key=lambda kv: kv[1].seed)
    rows = [ship(run, method / f"seed_{plan.seed}", env_id) for run, plan in ordered]
    (method / "README.md").write_text("\n".join(readme(args.name, env_id, rows)) + "\n")
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
