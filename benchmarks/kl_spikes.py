"""Where PPO's oversized updates happen in the shipped agents' training: at the robots' stand-up.

Usage: python -m benchmarks.kl_spikes [--agents benchmarks/agents] [--pattern '*/seed_*'] [--threshold 1.0]

Every PPO run of the native batch starts all its robots at once, at each start and each
``--resume``, and they stay in step: an episode ends for all of them at the same control step
unless a robot falls. So every ``episode_duration`` one rollout (``n_steps`` control steps of all
robots) holds the stand-up and little else. This script reads every ``progress.csv`` of every
shipped PPO seed (its log parts and the branches set aside by ``--from-agent``); each part starts
with all robots reset, and its ``k``-th logged ``train/approx_kl`` is the update on rollout ``k``
(SB3 logs an update at the next rollout's dump), which covers control steps ``[k·n, (k + 1)·n)``
of the part. A rollout is *at a stand-up* when it overlaps the first ``stand_duration`` of an
episode (the episode length and stand-up from the run's env kwargs, the rollout length from its
``hyperparams.yml``); in a run with ``stagger_starts`` only the first stand-up of a part is
shared. ``--agents DIR --pattern '*/*'`` reads any run folders, one method per folder above them.
Reported: the updates with ``approx_kl`` above ``--threshold`` (SB3's
estimate; PPO's usual early-stopping target is 0.01-0.05), at stand-ups and elsewhere, against
the share of rollouts that are at a stand-up, and how many of them are at a part's first stand-up.
``BatchVecEnv(stagger_starts=True)`` spreads the robots over their episodes after that first one,
as legged_gym does; the first rollout of a start or ``--resume`` still holds every robot's stand-up.

Writes ``benchmarks/results/kl_spikes.{json,md}``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

import controllers  # noqa: F401  (registers the env ids and the base policies the agents were trained on)
from benchmarks.common import RESULTS, machine, write_results
from quadtrot_env.agents import ENV_ID_FILE, ENV_KWARGS_FILE, HYPERPARAMS_FILE
from quadtrot_env.zoo import load_yaml

AGENT_ROOT = Path(__file__).resolve().parent / "agents"
NAME = "kl_spikes"
KEYS = ("updates", "at_stand_up", "spikes", "spikes_at_stand_up", "spikes_at_first_stand_up")
"""What :func:`count` counts per method; the last is the spikes on the rollouts of a log part's
first stand-up, which every start and ``--resume`` has, staggered or not."""


def run_shape(seed_dir: Path) -> tuple[int, int, int, bool] | None:
    """``(n_steps, episode_steps, stand_steps, stagger_starts)`` of a PPO run folder, ``None`` for
    another algorithm."""
    env_id = (seed_dir / ENV_ID_FILE).read_text().strip()
    (hyperparams,) = load_yaml(seed_dir / HYPERPARAMS_FILE).values()
    if "n_steps" not in hyperparams:
        return None
    env = gym.make(env_id, **json.loads((seed_dir / ENV_KWARGS_FILE).read_text()))
    config, dt = env.unwrapped.config, env.unwrapped.dt
    env.close()
    episode = math.ceil(config.episode_duration / dt - 1e-6)
    return (
        int(hyperparams["n_steps"]),
        episode,
        round(config.stand_duration / dt),
        bool(hyperparams.get("stagger_starts")),
    )


def at_stand_up(k: int, n_steps: int, episode: int, stand: int, staggered: bool = False) -> bool:
    """Whether rollout ``k`` of a part (control steps ``[k·n, (k + 1)·n)``) overlaps a stand-up the
    robots share: every episode's, or with ``stagger_starts`` the part's first only."""
    if staggered:
        return k * n_steps < stand
    start = (k * n_steps) % episode
    return start < stand or start + n_steps > episode


def part_kls(progress: Path) -> list[float]:
    """A log part's ``train/approx_kl``, one per update, in order."""
    with progress.open() as f:
        return [float(r["train/approx_kl"]) for r in csv.DictReader(f) if r.get("train/approx_kl")]


def count(agents: Path, threshold: float, pattern: str = "*/seed_*") -> dict[str, Any]:
    """Per method, the updates and their spikes at stand-ups and elsewhere (see the module doc)."""
    methods: dict[str, dict[str, int]] = {}
    for seed_dir in sorted(d for d in agents.glob(pattern) if (d / HYPERPARAMS_FILE).is_file()):
        shape = run_shape(seed_dir)
        if shape is None:
            continue
        c = methods.setdefault(seed_dir.parent.name, dict.fromkeys(KEYS, 0))
        for part in sorted(seed_dir.glob("**/progress.csv")):
            for k, kl in enumerate(part_kls(part)):
                here = at_stand_up(k, *shape)
                c["updates"] += 1
                c["at_stand_up"] += here
                c["spikes"] += kl > threshold
                c["spikes_at_stand_up"] += here and kl > threshold
                first = at_stand_up(k, *shape[:3], staggered=True)  # the part's own start, shared in any run
                c["spikes_at_first_stand_up"] += first and kl > threshold
    return {name: c for name, c in methods.items() if c["updates"]}  # a method whose logs have no updates


def markdown(result: dict[str, Any]) -> list[str]:
    lines = [
        "# PPO's oversized updates and the robots' stand-up",
        "",
        f"`python -m benchmarks.kl_spikes`: every logged update of the shipped PPO agents' training; a spike is "
        f"`train/approx_kl` > {result['threshold']:g}; a rollout is at a stand-up when it overlaps the first "
        "`stand_duration` of the robots' synchronised episodes (module doc).",
        "",
        "| method | updates | rollouts at a stand-up | spikes | spikes at a stand-up | of them at a part's first |",
        "|---|---|---|---|---|---|",
    ]
    for name, c in result["methods"].items():
        share = c["at_stand_up"] / max(c["updates"], 1)
        lines.append(
            f"| {name} | {c['updates']:,} | {share:.1%} | {c['spikes']} | {c['spikes_at_stand_up']} | "
            f"{c['spikes_at_first_stand_up']} |"
        )
    return lines


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", type=Path, default=AGENT_ROOT)
    parser.add_argument("--pattern", default="*/seed_*", help="run folders under --agents, one method per parent")
    parser.add_argument("--threshold", type=float, default=1.0)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if not args.threshold > 0:
        parser.error(f"--threshold must be > 0; got {args.threshold}")
    result = {
        "threshold": args.threshold,
        "methods": count(args.agents, args.threshold, args.pattern),
        "machine": machine(),
    }
    write_results(NAME, result, markdown(result), args.out)
    return result


if __name__ == "__main__":
    main()
