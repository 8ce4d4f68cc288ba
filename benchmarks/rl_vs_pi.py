"""Open-loop trot vs PI reference vs learned agents, same scenarios and seeds. Prints JSON; writes results.

Usage: python -m benchmarks.rl_vs_pi [--agents DIR [DIR ...]] [--seeds 20]

Each agent (one per training seed; default: every ``seed_*`` folder of
``benchmarks/agents/ppo_residual_push``) keeps the settings it acts through (from its
``env_kwargs.json``: e.g. ``base_policy="pi"``, a residual on the PI; what ``quadtrot benchmark``
keeps) under each case's world; the PI and the open loop run the same case with
``base_policy="trot"``. Test seeds start at 2000 (training uses ``--seed`` and the in-training
evaluation 1000-1004).

Statistics: per case, each agent's mean RMS tilt over the test seeds; the agents' figure is the
mean over training seeds with a 95 % bootstrap interval over training seeds, and the IQM
(interquartile mean) over all agent episodes. The agents beat the PI in a case only if the whole
interval of the reduction is ≥ 25 %, no agent falls more often than the PI, and every agent's speed
is within 10 % of the PI's. Writes ``benchmarks/results/rl_vs_pi.{json,md,png}``.

Loading an SB3 agent unpickles Python objects: only load trusted files.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from benchmarks.common import RESULTS, machine, mean_std, meets_trot_floors, write_results
from quadtrot_env.agents import load_agent
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.runner import run_episodes

AGENT_ROOT = Path(__file__).resolve().parent / "agents" / "ppo_residual_push"
BOOTSTRAP = 10_000
"""Bootstrap resamples of the training seeds."""
TEST_SEED0 = 2000
CASES: dict[str, dict[str, Any]] = {
    "flat": {"scenario": "flat"},
    "push": {"scenario": "push"},
    "payload": {"scenario": "payload"},
    "push+payload": {"scenario": "push", "payload_mass": 10.0, "payload_offset": 0.1},
}
"""Scenario knobs per case (the training distribution is push+payload)."""
METRICS = ("rms_attitude_deg", "rms_roll_deg", "rms_pitch_deg", "max_abs_roll_deg", "max_abs_pitch_deg")
METRICS += ("heading_drift_deg", "mean_speed_mps", "diagonal_agreement", "min_swing_lift_mm")


CLASSICAL = {"open_loop": "open-loop", "pi": "pi"}
"""The table's classical rows by the ladder's names (:mod:`quadtrot_env.benchmark.policies`)."""


def case_episode(case: str, policy: str, seed: int, agent_dir: str) -> Episode:
    """One episode, as ``quadtrot benchmark`` builds it: an agent (``policy`` ``"agent"``) keeps its
    own settings (:data:`~quadtrot_env.benchmark.policies.AGENT_OWN_KNOBS`) under the case's world."""
    spec = policies.resolve(agent_dir if policy == "agent" else CLASSICAL[policy])
    return Episode(f"{case}|{policy}|{agent_dir}|{seed}", spec, case, "QuadTrot-v0", CASES[case], seed, "survive")


def run_one(case: str, policy: str, seed: int, agent_dir: str) -> dict[str, float]:
    """One episode's metrics, on its own (a check or a test)."""
    (record,) = run_episodes([case_episode(case, policy, seed, agent_dir)], progress=False)
    return record["metrics"]


def summarise(runs: list[dict[str, float]]) -> dict[str, float]:
    out = {"episodes": len(runs), "falls": int(sum(r["fell"] or r["physics_error"] for r in runs))}
    out["trots"] = int(sum(meets_trot_floors(r, max_slip=0.02) for r in runs))
    return out | mean_std(runs, METRICS)


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % (robust to a few bad episodes)."""
    v = np.sort(np.asarray(values, dtype=np.float64))
    lo, hi = int(np.floor(0.25 * len(v))), int(np.ceil(0.75 * len(v)))
    return float(v[lo:hi].mean()) if hi > lo else float(v.mean())


def agent_statistics(per_agent: list[list[dict[str, float]]], pi_mean: float) -> dict[str, Any]:
    """Across training seeds: mean of per-agent mean RMS tilt, its 95 % bootstrap interval, the IQM of
    all episodes, and the reduction vs the PI with its interval."""
    means = np.array([np.mean([r["rms_attitude_deg"] for r in runs]) for runs in per_agent])
    rng = np.random.default_rng(0)
    boot = rng.choice(means, size=(BOOTSTRAP, len(means)), replace=True).mean(axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    everything = np.concatenate([[r["rms_attitude_deg"] for r in runs] for runs in per_agent])
    return {
        "training_seeds": len(means),
        "rms_attitude_deg_per_agent": means.tolist(),
        "rms_attitude_deg_mean": float(means.mean()),
        "rms_attitude_deg_ci95": [float(lo), float(hi)],
        "rms_attitude_deg_iqm": iqm(everything),
        "reduction_vs_pi": float(1.0 - means.mean() / pi_mean),
        "reduction_vs_pi_ci95": [float(1.0 - hi / pi_mean), float(1.0 - lo / pi_mean)],
    }


def verdict(row: dict[str, Any]) -> dict[str, Any]:
    """The bar: the whole interval of the RMS-tilt reduction ≥ 25 %, no agent with more falls than
    the PI, every agent's speed within 10 % of the PI's."""
    stats, p = row["agents"], row["pi"]
    speeds = [abs(a["mean_speed_mps_mean"] / p["mean_speed_mps_mean"] - 1.0) for a in row["per_agent"]]
    falls = max(a["falls"] for a in row["per_agent"])
    return {
        "rms_tilt_reduction_vs_pi": stats["reduction_vs_pi"],
        "rms_tilt_reduction_ci95": stats["reduction_vs_pi_ci95"],
        "speed_diff_vs_pi_max": float(max(speeds)),
        "beats_pi": bool(stats["reduction_vs_pi_ci95"][0] >= 0.25 and falls <= p["falls"] and max(speeds) <= 0.10),
    }


def plot(table: dict[str, dict[str, Any]], path: Path) -> None:
    cases = list(table)
    x = np.arange(len(cases))
    fig, ax = plt.subplots(figsize=(8, 4))
    for k, (policy, color) in enumerate((("open_loop", "tab:gray"), ("pi", "tab:blue"))):
        mean = [table[c][policy]["rms_attitude_deg_mean"] for c in cases]
        std = [table[c][policy]["rms_attitude_deg_std"] for c in cases]
        ax.bar(x + (k - 1) * 0.27, mean, 0.27, yerr=std, color=color, label=policy, capsize=2)
    mean = np.array([table[c]["agents"]["rms_attitude_deg_mean"] for c in cases])
    ci = np.array([table[c]["agents"]["rms_attitude_deg_ci95"] for c in cases])
    ax.bar(
        x + 0.27,
        mean,
        0.27,
        yerr=[mean - ci[:, 0], ci[:, 1] - mean],
        color="tab:orange",
        capsize=2,
        label=f"agents ({table[cases[0]]['agents']['training_seeds']} training seeds, 95 % CI)",
    )
    ax.set_xticks(x, cases)
    ax.set_ylabel("RMS tilt sqrt(roll² + pitch²) (deg)")
    ax.set_yscale("log")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Open loop vs PI reference vs residual agents")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=Path, nargs="+", default=sorted(AGENT_ROOT.glob("seed_*")))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if not args.agents:
        raise SystemExit(f"no agents given and none found under {AGENT_ROOT}/seed_*")
    seeds = range(TEST_SEED0, TEST_SEED0 + args.seeds)
    agents = [str(a) for a in args.agents]
    jobs = [(c, p, s, "") for c in args.cases for p in ("open_loop", "pi") for s in seeds]
    jobs += [(c, "agent", s, a) for c in args.cases for a in agents for s in seeds]
    runs = [r["metrics"] for r in run_episodes([case_episode(*job) for job in jobs], args.workers, "rl_vs_pi")]

    def select(case: str, policy: str, agent: str = "") -> list[dict[str, float]]:
        return [r for (jc, jp, _, ja), r in zip(jobs, runs, strict=True) if (jc, jp, ja) == (case, policy, agent)]

    table: dict[str, dict[str, Any]] = {}
    for c in args.cases:
        row: dict[str, Any] = {p: summarise(select(c, p)) for p in ("open_loop", "pi")}
        per_agent = [select(c, "agent", a) for a in agents]
        row["per_agent"] = [summarise(r) for r in per_agent]
        row["agents"] = agent_statistics(per_agent, row["pi"]["rms_attitude_deg_mean"])
        table[c] = row
    verdicts = {c: verdict(row) for c, row in table.items()}
    agent_kwargs = load_agent(agents[0]).env_kwargs
    result = {
        "benchmark": "rl_vs_pi",
        "machine": machine(),
        "agents": agents,
        "agent_env_kwargs": agent_kwargs,
        "test_seeds": list(seeds),
        "cases": {c: CASES[c] for c in args.cases},
        "results": table,
        "verdict": verdicts,
    }
    md = [
        f"# Open loop vs PI vs agents ({args.seeds} test seeds from {TEST_SEED0}, {len(agents)} training seeds)",
        "",
        f"Agents: {', '.join(f'`{Path(a).name}`' for a in agents)}, env kwargs `{agent_kwargs}`. Attitude after the "
        "first half cycle of trot; *trots* = episodes meeting every trot floor (swing lift, duty, diagonal pairs, "
        "slip). Open loop and PI: mean ± std over test seeds; agents: mean over training seeds of each agent's "
        "mean, [95 % bootstrap interval over training seeds], and the IQM over all their episodes.",
        "",
        "| case | policy | falls | trots | RMS tilt (deg) | max roll (deg) | max pitch (deg) | diagonal pairs | speed (m/s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c, row in table.items():
        for p in ("open_loop", "pi"):
            r = row[p]
            cells = " | ".join(
                f"{r[f'{k}_mean']:.3f} ± {r[f'{k}_std']:.3f}"
                for k in (
                    "rms_attitude_deg",
                    "max_abs_roll_deg",
                    "max_abs_pitch_deg",
                    "diagonal_agreement",
                    "mean_speed_mps",
                )
            )
            md.append(f"| {c} | {p} | {r['falls']}/{r['episodes']} | {r['trots']}/{r['episodes']} | {cells} |")
        a, per = row["agents"], row["per_agent"]
        falls, trots, n = sum(x["falls"] for x in per), sum(x["trots"] for x in per), sum(x["episodes"] for x in per)
        md.append(
            f"| {c} | agents | {falls}/{n} | {trots}/{n} | {a['rms_attitude_deg_mean']:.3f} "
            f"[{a['rms_attitude_deg_ci95'][0]:.3f}, {a['rms_attitude_deg_ci95'][1]:.3f}], IQM {a['rms_attitude_deg_iqm']:.3f} | "
            + " | ".join(
                f"{np.mean([x[f'{k}_mean'] for x in per]):.3f}"
                for k in ("max_abs_roll_deg", "max_abs_pitch_deg", "diagonal_agreement", "mean_speed_mps")
            )
            + " |"
        )
    md += [
        "",
        "| case | RMS tilt reduction vs PI [95 % CI] | largest speed difference vs PI | beats PI (whole CI ≥ 25 %, "
        "no more falls, ±10 % speed) |",
        "|---|---|---|---|",
    ]
    md += [
        f"| {c} | {v['rms_tilt_reduction_vs_pi'] * 100:.1f} % [{v['rms_tilt_reduction_ci95'][0] * 100:.1f}, "
        f"{v['rms_tilt_reduction_ci95'][1] * 100:.1f}] | {v['speed_diff_vs_pi_max'] * 100:.1f} % | {v['beats_pi']} |"
        for c, v in verdicts.items()
    ]
    md += ["", "![rl_vs_pi](rl_vs_pi.png)", "", "Produced by `python -m benchmarks.rl_vs_pi`."]
    args.out.mkdir(parents=True, exist_ok=True)
    plot(table, args.out / "rl_vs_pi.png")
    write_results("rl_vs_pi", result, md, out_dir=args.out)
    return result


if __name__ == "__main__":
    main()
