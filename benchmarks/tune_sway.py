"""Sweep of the PI's ``sway_gain``: how its default was chosen. Prints JSON; writes results.

Usage: python -m benchmarks.tune_sway [--first-seed 10] [--seeds 10] [--workers 2] [--out DIR]

The PI reference commands the sideways part of the inverse-dynamics sway plan times ``sway_gain``
(:mod:`controllers.pi_attitude`). For each gain, the paper's flat experiment and the same with 4 ms
of IMU latency, on the tuning seeds (10-19 by default; the paper's report uses seeds 0-2). The
table gives, over the seeds: the worst sideways drift (``max_sideways_m``: how far the gait-cycle
average of the lateral position strays after t = 2 s; the paper's Fig. 21 floor is 2 cm), the
forward distance (the paper's protocol plans 0.8 m; the report's floor is ±10 %), the worst max
|roll| / |pitch| and max yaw change, falls, and the seeds meeting every trot floor. Writes
``benchmarks/results/archive/tune_sway.{json,md}`` (an investigation kept for the record; ``--out``
changes the folder).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.common import ARCHIVE, machine, meets_trot_floors, write_results
from controllers import PIConfig
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.runner import run_episodes

GAINS = (0.85, 0.88, 0.9, 0.93, 0.95, 1.0)
CASES = {"flat": {}, "imu_latency_4ms": {"imu_latency": 0.004}}


def cell_episodes(gain: float, case: str, seeds: list[int]) -> list[Episode]:
    """The episodes of one cell: the PI with sway gain ``gain`` on ``case``, one per seed."""
    spec = policies.classical("pi", {"sway_gain": gain})
    return [Episode(f"{gain}|{case}|{s}", spec, case, "QuadTrot-v0", CASES[case], s, "survive") for s in seeds]


def run(gain: float, case: str, seeds: list[int]) -> dict[str, float]:
    """One cell, on its own (a check or a test)."""
    return cell([r["metrics"] for r in run_episodes(cell_episodes(gain, case, seeds), progress=False)])


def cell(runs: list[dict[str, float]]) -> dict[str, float]:
    """A cell's worst seeds (the table's entry) from its episodes' metrics."""
    distance = [r["forward_distance_m"] for r in runs]
    return {
        "max_sideways_m": max(r["max_sideways_m"] for r in runs),
        "min_forward_distance_m": min(distance),
        "max_forward_distance_m": max(distance),
        "max_abs_roll_deg": max(r["max_abs_roll_deg"] for r in runs),
        "max_abs_pitch_deg": max(r["max_abs_pitch_deg"] for r in runs),
        "max_yaw_change_deg": max(r["max_yaw_change_deg"] for r in runs),
        "falls": sum(r["fell"] for r in runs),
        "trots": sum(meets_trot_floors(r, max_slip=0.02) for r in runs),
    }


def _cell(c: dict[str, float], n: int) -> str:
    return (
        f"{100 * c['max_sideways_m']:.2f} cm, {c['min_forward_distance_m']:.3f}-{c['max_forward_distance_m']:.3f} m, "
        f"{c['max_abs_roll_deg']:.2f} / {c['max_abs_pitch_deg']:.2f}°, yaw {c['max_yaw_change_deg']:.2f}°, "
        f"{int(c['falls'])} falls, {int(c['trots'])}/{n} trot"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first-seed", type=int, default=10)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ARCHIVE, help="results folder (default benchmarks/results/archive)")
    args = parser.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    todo = [cell_episodes(gain, case, seeds) for gain in GAINS for case in CASES]
    records = iter(run_episodes([e for c in todo for e in c], args.workers, "sway gain sweep"))
    results = [cell([next(records)["metrics"] for _ in c]) for c in todo]
    rows = [
        {"sway_gain": gain, **dict(zip(CASES, results[i * len(CASES) : (i + 1) * len(CASES)], strict=True))}
        for i, gain in enumerate(GAINS)
    ]
    default = PIConfig().sway_gain
    result = {"benchmark": "tune_sway", "machine": machine(), "seeds": seeds, "default": default, "cases": CASES}
    result["rows"] = rows
    md = [
        f"# PI sway gain sweep (seeds {seeds[0]}-{seeds[-1]})",
        "",
        "Per cell, over the seeds: worst sideways drift (floor 2 cm), forward distance (plan 0.8 m), worst max "
        "|roll| / |pitch|, worst max yaw change (floor 0.67°), falls, seeds meeting every trot floor.",
        "",
        "| sway_gain | " + " | ".join(CASES) + " |",
        "|---|" + "---|" * len(CASES),
    ]
    for r in rows:
        mark = " **(default)**" if r["sway_gain"] == default else ""
        md.append(f"| {r['sway_gain']}{mark} | " + " | ".join(_cell(r[c], len(seeds)) for c in CASES) + " |")
    md += ["", "Produced by `python -m benchmarks.tune_sway`."]
    write_results("tune_sway", result, md, out_dir=args.out)


if __name__ == "__main__":
    main()
