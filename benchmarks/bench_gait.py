"""Is it a trot? What the feet do for each policy, on both robot models, at the paper's gait and at
0.5 m/s, on seeds never used for tuning. Prints JSON; writes ``benchmarks/results/gait.{json,md}``.

Usage: python -m benchmarks.bench_gait [--seeds 10] [--seed0 100] [--workers 2]

Each episode is the 9 s protocol of ``QuadTrot-v0``; the gait is measured from MuJoCo's own contacts
and foot positions over the whole gait cycles after the first half cycle of trot
(:func:`quadtrot_env.evaluation.gait_metrics`). The floors are the issue's: every swing lifts
≥ 30 mm above stance, contact duty per foot in [0.40, 0.65], diagonal pairs in the same contact
state ≥ 75 % of the time, median stance slip ≤ 2 cm/s at the paper's gait and ≤ 5 cm/s at 0.5 m/s;
for the reference PI on our model also max |roll| ≤ 0.4°, max |pitch| ≤ 1.0° and 0.8 m ± 10 %.
The Menagerie reference model is read from ``../shared/reference/`` beside the repository.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import machine, meets_trot_floors, write_results
from controllers import PIConfig
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.runner import run_episodes

REFERENCE_XML = Path(__file__).resolve().parents[2] / "shared" / "reference" / "anymal_c_menagerie_collision.xml"
MODELS = {"ours": {}, "menagerie": {"xml_file": str(REFERENCE_XML)}}
GAITS = {"paper": {}, "0.5 m/s": {"forward_speed": 0.5}}
POLICIES = {
    "pi": policies.classical("pi"),
    "paper_pi": policies.classical("pi", asdict(PIConfig.paper()), name="paper_pi"),
    "open_loop": policies.classical("open-loop", name="open_loop"),
}
KEYS = ("min_swing_lift_mm", "min_duty", "max_duty", "diagonal_agreement", "stance_slip_median_mps")
KEYS += ("swing_load_fraction", "max_abs_roll_deg", "max_abs_pitch_deg", "forward_distance_m", "fell", "physics_error")


def gait_episode(model: str, gait: str, policy: str, seed: int) -> Episode:
    kwargs = {**MODELS[model], **GAITS[gait]}
    return Episode(f"{model}|{gait}|{policy}|{seed}", POLICIES[policy], gait, "QuadTrot-v0", kwargs, seed, "survive")


def run_one(model: str, gait: str, policy: str, seed: int) -> dict[str, float]:
    """One episode's :data:`KEYS`, on its own (a check or a test)."""
    (record,) = run_episodes([gait_episode(model, gait, policy, seed)], progress=False)
    return {k: record["metrics"][k] for k in KEYS}


def paper_ok(m: dict[str, float]) -> bool:
    return bool(
        m["max_abs_roll_deg"] <= 0.4 and m["max_abs_pitch_deg"] <= 1.0 and 0.72 <= m["forward_distance_m"] <= 0.88
    )


def cell(runs: list[dict[str, float]], gait: str) -> dict[str, Any]:
    trots = [meets_trot_floors(r, max_slip=0.02 if gait == "paper" else 0.05) for r in runs]
    out: dict[str, Any] = {"episodes": len(runs), "trot_floors_met": sum(trots)}
    for k in KEYS:
        values = np.array([r[k] for r in runs])
        out[k] = {"mean": float(values.mean()), "min": float(values.min()), "max": float(values.max())}
    out["paper_floors_met"] = sum(trot and paper_ok(r) for trot, r in zip(trots, runs, strict=True))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--seed0", type=int, default=100, help="first seed (tuning used seeds 0-7)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    models = [m for m in MODELS if m == "ours" or REFERENCE_XML.is_file()]
    seeds = list(range(args.seed0, args.seed0 + args.seeds))
    jobs = [(m, g, p, s) for m in models for g in GAITS for p in POLICIES for s in seeds]
    records = run_episodes([gait_episode(*job) for job in jobs], args.workers, "gait")
    runs = [{k: r["metrics"][k] for k in KEYS} for r in records]
    table: dict[str, Any] = {}
    for m in models:
        for g in GAITS:
            for p in POLICIES:
                mine = [r for (a, b, c, _), r in zip(jobs, runs, strict=True) if (a, b, c) == (m, g, p)]
                table[f"{m} | {g} | {p}"] = cell(mine, g)
    result = {"benchmark": "gait", "machine": machine(), "seeds": seeds, "results": table}
    md = [
        f"# Gait: is it a trot? ({args.seeds} seeds, {seeds[0]}-{seeds[-1]}, never used for tuning)",
        "",
        "From MuJoCo's contacts and foot positions, whole gait cycles after t = 2 s. Cells: mean (min … max) over "
        "seeds. *Trot floors*: every swing ≥ 30 mm above stance, duty in [0.40, 0.65], diagonal pairs together "
        "≥ 75 %, median stance slip ≤ 2 cm/s (paper gait) or ≤ 5 cm/s (0.5 m/s), no fall. *Paper floors* add, on "
        "the paper gait: max |roll| ≤ 0.4°, max |pitch| ≤ 1.0°, forward 0.72-0.88 m.",
        "",
        "| model | gait | policy | trot floors met | paper floors met | lowest swing lift (mm) | duty (min / max) "
        "| diagonal pairs | stance slip (cm/s) | swing load / weight | max roll (deg) | max pitch (deg) | falls |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key, c in table.items():
        model, gait, policy = key.split(" | ")
        f = c
        paper = f"{c['paper_floors_met']}/{c['episodes']}" if gait == "paper" else "—"
        md.append(
            f"| {model} | {gait} | {policy} | {c['trot_floors_met']}/{c['episodes']} | {paper} | "
            f"{f['min_swing_lift_mm']['mean']:.0f} ({f['min_swing_lift_mm']['min']:.0f} … {f['min_swing_lift_mm']['max']:.0f}) | "
            f"{f['min_duty']['min']:.2f} / {f['max_duty']['max']:.2f} | "
            f"{f['diagonal_agreement']['mean']:.2f} ({f['diagonal_agreement']['min']:.2f} … {f['diagonal_agreement']['max']:.2f}) | "
            f"{f['stance_slip_median_mps']['mean'] * 100:.1f} ({f['stance_slip_median_mps']['max'] * 100:.1f} max) | "
            f"{f['swing_load_fraction']['mean']:.3f} | {f['max_abs_roll_deg']['mean']:.2f} ({f['max_abs_roll_deg']['max']:.2f}) | "
            f"{f['max_abs_pitch_deg']['mean']:.2f} ({f['max_abs_pitch_deg']['max']:.2f}) | {f['fell']['mean'] * c['episodes']:.0f} |"
        )
    md += ["", "Produced by `python -m benchmarks.bench_gait`."]
    write_results("gait", result, md)


if __name__ == "__main__":
    main()
