"""The classical ladder (open loop, PI reference, foot placement) across the scenarios, on the same seeds. Prints JSON; writes results.

Usage: python -m benchmarks.bench_robustness [--seeds 20] [--scenarios push payload ...] [--workers 2]
[--foot-placement JSON --name NAME] [--out DIR]

Every (scenario, policy, seed) episode is the default 9 s run of ``QuadTrot-v0`` with that
scenario's preset; metrics come from the simulator state (``info``), attitude after the first half
cycle of trot. Writes ``benchmarks/results/robustness.{json,md,png}``. ``--foot-placement`` runs
FootPlacementPI with those :class:`~controllers.FootPlacementConfig` fields changed from its
defaults (a variant, e.g. ``'{"brace_step_out": 0.08}'``), written under ``--name``; a variant is
an investigation, not the headline, so it goes to ``benchmarks/results/archive/`` (``--out``
chooses the folder either way).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from benchmarks.common import ARCHIVE, RESULTS, ladder_spec, machine, mean_std, meets_trot_floors, write_results
from controllers import FootPlacementConfig
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.runner import run_episodes
from quadtrot_env.config import SCENARIOS

PAPER_GAIT = {"gait_period": 2.0, "step_length": 0.1}
"""The paper's trot, given explicitly where a command would otherwise pick its own cadence."""
SCENARIO_KWARGS: dict[str, dict[str, Any]] = {
    **{name: {"scenario": name} for name in SCENARIOS},
    "fast_0.5": {"forward_speed": 0.5},
    "turn_0.3": {"yaw_rate": 0.3, **PAPER_GAIT},  # at the paper's gait (the command alone would pick its cadence)
    "domain_randomization": {"domain_randomization": True},
}
"""Benchmark cases: every preset, the fastest command, a turn, and domain randomisation."""

POLICIES = {"pi": "pi", "open_loop": "open-loop", "foot_placement": "foot-placement"}
"""The table's policy names and the ladder's (:mod:`quadtrot_env.benchmark.policies`)."""
METRICS = ("rms_roll_deg", "rms_pitch_deg", "max_abs_roll_deg", "max_abs_pitch_deg", "heading_drift_deg")
GAIT = ("diagonal_agreement", "min_swing_lift_mm")


def case_episode(case: str, policy: str, seed: int, changes: dict[str, Any]) -> Episode:
    """One episode, keyed ``case|policy|seed``; ``changes``: FootPlacementConfig fields changed for
    the foot-placement policy."""
    spec = ladder_spec(policy, POLICIES[policy], changes)
    return Episode(f"{case}|{policy}|{seed}", spec, case, "QuadTrot-v0", SCENARIO_KWARGS[case], seed, "survive")


def measures(record: dict[str, Any]) -> dict[str, float]:
    """An episode's metrics with its speed error and its trot floors (slip by the commanded speed)."""
    m = dict(record["metrics"])
    command = m["command_speed_mps"]
    m["speed_error_mps"] = abs(m["mean_speed_mps"] - command)
    m["trots"] = float(meets_trot_floors(m, max_slip=0.02 if command <= 0.1 else 0.05))
    return m


def run_case(case: str, policy: str, seed: int, changes: dict[str, Any]) -> dict[str, float]:
    """One episode's measures, on its own (a check or a test)."""
    (record,) = run_episodes([case_episode(case, policy, seed, changes)], progress=False)
    return measures(record)


def summarise(runs: list[dict[str, float]]) -> dict[str, float]:
    out = {"episodes": len(runs), "fall_rate": float(np.mean([r["fell"] or r["physics_error"] for r in runs]))}
    out |= mean_std(runs, (*METRICS, *GAIT, "speed_error_mps"))
    out["trots"] = int(sum(r["trots"] for r in runs))
    out["max_abs_roll_deg_worst"] = float(max(r["max_abs_roll_deg"] for r in runs))
    out["max_abs_pitch_deg_worst"] = float(max(r["max_abs_pitch_deg"] for r in runs))
    return out


def evaluate(
    cases: list[str], seeds: int, workers: int, changes: dict[str, Any]
) -> dict[str, dict[str, dict[str, float]]]:
    todo = [case_episode(c, p, s, changes) for c in cases for p in POLICIES for s in range(seeds)]
    runs = {e.key: measures(r) for e, r in zip(todo, run_episodes(todo, workers, "robustness"), strict=True)}
    return {c: {p: summarise([runs[f"{c}|{p}|{s}"] for s in range(seeds)]) for p in POLICIES} for c in cases}


def at_least_as_good(row: dict[str, dict[str, float]]) -> bool:
    """PI is at least as good as open loop: no more falls and no larger RMS roll + pitch."""
    pi, ol = row["pi"], row["open_loop"]
    rms = ("rms_roll_deg_mean", "rms_pitch_deg_mean")
    return pi["fall_rate"] <= ol["fall_rate"] and sum(pi[k] for k in rms) <= sum(ol[k] for k in rms)


def plot(table: dict[str, dict[str, dict[str, float]]], path) -> None:
    cases = list(table)
    x = np.arange(len(cases))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharex=True)
    for ax, metric in zip(axes, ("rms_roll_deg", "rms_pitch_deg"), strict=True):
        bars = (("open_loop", "tab:gray"), ("pi", "tab:blue"), ("foot_placement", "tab:green"))
        for k, (policy, color) in enumerate(bars):
            mean = [table[c][policy][f"{metric}_mean"] for c in cases]
            std = [table[c][policy][f"{metric}_std"] for c in cases]
            ax.bar(x + (k - 1) * 0.27, mean, 0.27, yerr=std, color=color, label=policy, capsize=2)
        ax.set_xticks(x, cases, rotation=35, ha="right")
        ax.set_ylabel(metric.replace("_deg", " (deg)").replace("_", " "))
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle("The classical ladder across scenarios (mean ± std over seeds)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIO_KWARGS), choices=list(SCENARIO_KWARGS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--foot-placement", type=json.loads, default={}, help="FootPlacementConfig fields to change")
    parser.add_argument("--name", default="robustness", help="results file name")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="results folder (default benchmarks/results, or benchmarks/results/archive for a --foot-placement variant)",
    )
    args = parser.parse_args()
    FootPlacementConfig.from_dict(args.foot_placement)  # a bad field fails here, not in a worker
    out = args.out or (ARCHIVE if args.foot_placement else RESULTS)
    table = evaluate(args.scenarios, args.seeds, args.workers, args.foot_placement)
    checks = {
        "pi_never_falls_in_push": table.get("push", {}).get("pi", {}).get("fall_rate") == 0.0,
        "pi_at_least_as_good_everywhere": all(at_least_as_good(row) for row in table.values()),
    }
    result = {
        "benchmark": "robustness",
        "machine": machine(),
        "seeds": args.seeds,
        "scenarios": {c: SCENARIO_KWARGS[c] for c in args.scenarios},
        "foot_placement_changes": args.foot_placement,
        "presets": SCENARIOS,
        "results": table,
        "checks": checks,
    }
    md = [
        f"# Robustness: the classical ladder ({args.seeds} seeds per cell)",
        "",
        *(
            [f"FootPlacementPI with FootPlacementConfig changes {args.foot_placement}.", ""]
            if args.foot_placement
            else []
        ),
        "Mean ± std over seeds; attitude after the first half cycle of trot; speed error = |mean speed − command|; "
        "trots = episodes meeting every trot floor (swing lift ≥ 30 mm, duty 0.40-0.65, diagonal pairs together "
        "≥ 75 %, stance slip ≤ 2 cm/s, or 5 cm/s at 0.5 m/s, no fall); diagonal pairs = mean fraction of time each "
        "diagonal pair is in one contact state.",
        "",
        "| scenario | policy | falls | trots | diagonal pairs | RMS roll (deg) | RMS pitch (deg) | max roll (deg) "
        "| max pitch (deg) | heading drift (deg) | speed error (m/s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case, row in table.items():
        for policy, r in row.items():
            cells = [f"{r[f'{k}_mean']:.2f} ± {r[f'{k}_std']:.2f}" for k in (*METRICS, "speed_error_mps")]
            md.append(
                f"| {case} | {policy} | {r['fall_rate'] * r['episodes']:.0f}/{r['episodes']} | "
                f"{r['trots']}/{r['episodes']} | {r['diagonal_agreement_mean']:.2f} | " + " | ".join(cells) + " |"
            )
    md += ["", "Checks: " + ", ".join(f"{k} = {v}" for k, v in checks.items()), "", f"![robustness]({args.name}.png)"]
    flags = [f"--foot-placement '{json.dumps(args.foot_placement)}' --name {args.name}"] if args.foot_placement else []
    flags += [f"--out {args.out}"] if args.out is not None else []
    md += [
        "",
        "Produced by `python -m benchmarks.bench_robustness`" + (f" with `{' '.join(flags)}`." if flags else "."),
    ]
    out.mkdir(parents=True, exist_ok=True)
    plot(table, out / f"{args.name}.png")
    write_results(args.name, result, md, out_dir=out)


if __name__ == "__main__":
    main()
