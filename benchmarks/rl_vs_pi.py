"""Open-loop trot vs PI reference vs a learned agent, same scenarios and seeds. Prints JSON; writes results.

Usage: python benchmarks/rl_vs_pi.py [--agent benchmarks/agents/ppo_residual_push] [--seeds 20]

The agent acts in its own env configuration (its ``env_kwargs.json``: e.g. ``base_policy="pi"``,
a residual on the PI), with the scenario knobs of each case; the PI and the open loop run the
same case with ``base_policy="trot"``. Test seeds start at 2000 (training uses ``--seed`` and the
in-training evaluation 1000-1004). Writes ``benchmarks/results/rl_vs_pi.{json,md,png}``.

Loading an SB3 agent unpickles Python objects: only load trusted files.
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
from common import RESULTS, machine, mean_std, parallel_map, write_results

import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)
from controllers import OpenLoopTrot, PIAttitudeController
from quadtrot_env.agents import load_agent
from quadtrot_env.config import SCENARIO_KNOBS
from quadtrot_env.evaluation import score_episode

DEFAULT_AGENT = Path(__file__).resolve().parent / "agents" / "ppo_residual_push"
TEST_SEED0 = 2000
CASES: dict[str, dict[str, Any]] = {
    "flat": {"scenario": "flat"},
    "push": {"scenario": "push"},
    "payload": {"scenario": "payload"},
    "push+payload": {"scenario": "push", "payload_mass": 10.0, "payload_offset": 0.1},
}
"""Scenario knobs per case (the training distribution is push+payload)."""
METRICS = ("rms_attitude_deg", "rms_roll_deg", "rms_pitch_deg", "max_abs_roll_deg", "max_abs_pitch_deg")
METRICS += ("heading_drift_deg", "mean_speed_mps")


def env_kwargs(case: str, policy: str, agent_kwargs: dict[str, Any]) -> dict[str, Any]:
    if policy != "agent":
        return dict(CASES[case])
    base = {k: v for k, v in agent_kwargs.items() if k not in SCENARIO_KNOBS}
    return {**base, **CASES[case]}


@functools.lru_cache(maxsize=2)
def cached_agent(agent_dir: str) -> Any:
    """One load per worker process (loading imports torch and unpickles the model)."""
    import torch

    torch.set_num_threads(1)  # one core per worker: tiny MLP, and the workers already fill the cores
    return load_agent(agent_dir)


def run_one(case: str, policy: str, seed: int, agent_dir: str) -> dict[str, float]:
    agent = cached_agent(agent_dir) if policy == "agent" else None
    env = gym.make("QuadTrot-v0", **env_kwargs(case, policy, agent.env_kwargs if agent else {}))
    controller = {"agent": agent, "pi": PIAttitudeController, "open_loop": OpenLoopTrot}[policy]
    if policy != "agent":
        controller = controller(env)
    m = score_episode(env, controller, seed)
    env.close()
    return m


def summarise(runs: list[dict[str, float]]) -> dict[str, float]:
    out = {"episodes": len(runs), "falls": int(sum(r["fell"] or r["physics_error"] for r in runs))}
    return out | mean_std(runs, METRICS)


def verdict(row: dict[str, dict[str, float]]) -> dict[str, Any]:
    """The issue's bar: ≥ 25 % lower RMS tilt than PI, no more falls, speed within 10 % of PI's."""
    a, p = row["agent"], row["pi"]
    reduction = 1.0 - a["rms_attitude_deg_mean"] / p["rms_attitude_deg_mean"]
    speed = abs(a["mean_speed_mps_mean"] / p["mean_speed_mps_mean"] - 1.0)
    return {
        "rms_tilt_reduction_vs_pi": reduction,
        "speed_diff_vs_pi": speed,
        "beats_pi": bool(reduction >= 0.25 and a["falls"] <= p["falls"] and speed <= 0.10),
    }


def plot(table: dict[str, dict[str, dict[str, float]]], path: Path) -> None:
    cases = list(table)
    x = np.arange(len(cases))
    fig, ax = plt.subplots(figsize=(8, 4))
    for k, (policy, color) in enumerate((("open_loop", "tab:gray"), ("pi", "tab:blue"), ("agent", "tab:orange"))):
        mean = [table[c][policy]["rms_attitude_deg_mean"] for c in cases]
        std = [table[c][policy]["rms_attitude_deg_std"] for c in cases]
        ax.bar(x + (k - 1) * 0.27, mean, 0.27, yerr=std, color=color, label=policy, capsize=2)
    ax.set_xticks(x, cases)
    ax.set_ylabel("RMS tilt sqrt(roll² + pitch²) (deg)")
    ax.set_yscale("log")
    ax.grid(axis="y", alpha=0.3)
    ax.legend()
    ax.set_title("Open loop vs PI reference vs residual agent (mean ± std over test seeds)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", type=Path, default=DEFAULT_AGENT)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    seeds = range(TEST_SEED0, TEST_SEED0 + args.seeds)
    jobs = [(c, p, s, str(args.agent)) for c in args.cases for p in ("open_loop", "pi", "agent") for s in seeds]
    runs = parallel_map(run_one, jobs, args.workers, "rl_vs_pi")
    table = {
        c: {
            p: summarise([r for (jc, jp, _, _), r in zip(jobs, runs, strict=True) if (jc, jp) == (c, p)])
            for p in ("open_loop", "pi", "agent")
        }
        for c in args.cases
    }
    verdicts = {c: verdict(row) for c, row in table.items()}
    agent_kwargs = load_agent(args.agent).env_kwargs
    result = {
        "benchmark": "rl_vs_pi",
        "machine": machine(),
        "agent": str(args.agent),
        "agent_env_kwargs": agent_kwargs,
        "test_seeds": list(seeds),
        "cases": {c: CASES[c] for c in args.cases},
        "results": table,
        "verdict": verdicts,
    }
    md = [
        f"# Open loop vs PI vs agent ({args.seeds} test seeds from {TEST_SEED0})",
        "",
        f"Agent: `{args.agent.name}`, env kwargs `{agent_kwargs}`. Mean ± std over seeds; attitude after "
        "the first half cycle of trot.",
        "",
        "| case | policy | falls | RMS tilt (deg) | RMS roll (deg) | RMS pitch (deg) | max roll (deg) | "
        "max pitch (deg) | heading drift (deg) | speed (m/s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c, row in table.items():
        for p, r in row.items():
            cells = " | ".join(f"{r[f'{k}_mean']:.3f} ± {r[f'{k}_std']:.3f}" for k in METRICS)
            md.append(f"| {c} | {p} | {r['falls']}/{r['episodes']} | {cells} |")
    md += [
        "",
        "| case | RMS tilt reduction vs PI | speed difference vs PI | beats PI (≥ 25 %, no more falls, ±10 % speed) |",
    ]
    md += ["|---|---|---|---|"]
    md += [
        f"| {c} | {v['rms_tilt_reduction_vs_pi'] * 100:.1f} % | {v['speed_diff_vs_pi'] * 100:.1f} % | {v['beats_pi']} |"
        for c, v in verdicts.items()
    ]
    md += ["", "![rl_vs_pi](rl_vs_pi.png)", "", "Produced by `python benchmarks/rl_vs_pi.py`."]
    args.out.mkdir(parents=True, exist_ok=True)
    plot(table, args.out / "rl_vs_pi.png")
    write_results("rl_vs_pi", result, md, out_dir=args.out)
    return result


if __name__ == "__main__":
    main()
