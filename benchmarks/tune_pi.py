"""Gain sweep of the PI attitude controller: how the defaults were chosen. Prints JSON; writes results.

Usage: python -m benchmarks.tune_pi [--seeds 2] [--workers 2] [--out DIR]

For each (kp, ki, pitch_gain_scale) — stand-up gains scaled by the default ``stand_gain_scale`` —
three runs of ``QuadTrot-v0``: the paper's flat experiment, the same with 4 ms of IMU latency, and
the fastest command (0.5 m/s). The table gives the worst seed's max |roll| / |pitch| after the
first half cycle of trot, and how many seeds meet every trot floor (swing lift, duty, diagonal
pairs, slip; see ``benchmarks/bench_gait.py``); an unstable setting shows up as a large tilt, a
fall or a broken trot. The flat run alone is a poor target. Writes
``benchmarks/results/archive/tune_pi.{json,md}`` (an investigation kept for the record; ``--out``
changes the folder).
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

from benchmarks.common import ARCHIVE, machine, meets_trot_floors, write_results
from controllers import PIConfig
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.runner import run_episodes

KP = (0.5, 1.0, 2.0, 3.0)
KI = (20.0, 40.0, 60.0, 100.0)
PITCH_GAIN_SCALE = (1.0, 0.3)
CASES = {"flat": {}, "imu_latency_4ms": {"imu_latency": 0.004}, "fast_0.5": {"forward_speed": 0.5}}


def cell_episodes(kp: float, ki: float, pitch: float, case: str, seeds: int) -> list[Episode]:
    """The episodes of one cell: seeds ``0 .. seeds - 1`` of the PI with those gains on ``case``."""
    spec = policies.classical("pi", {"kp": kp, "ki": ki, "pitch_gain_scale": pitch})
    key = f"{kp}|{ki}|{pitch}|{case}"
    return [Episode(f"{key}|{s}", spec, case, "QuadTrot-v0", CASES[case], s, "survive") for s in range(seeds)]


def run(kp: float, ki: float, pitch: float, case: str, seeds: int) -> dict[str, float]:
    """One cell, on its own (a check or a test)."""
    return cell([r["metrics"] for r in run_episodes(cell_episodes(kp, ki, pitch, case, seeds), progress=False)], case)


def cell(runs: list[dict[str, float]], case: str) -> dict[str, float]:
    """A cell's worst seed (the table's entry) from its episodes' metrics."""
    return {
        "max_abs_roll_deg": max(r["max_abs_roll_deg"] for r in runs),
        "max_abs_pitch_deg": max(r["max_abs_pitch_deg"] for r in runs),
        "falls": sum(r["fell"] for r in runs),
        "trots": sum(meets_trot_floors(r, max_slip=0.02 if case != "fast_0.5" else 0.05) for r in runs),
        "forward_distance_m": min(r["forward_distance_m"] for r in runs),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ARCHIVE, help="results folder (default benchmarks/results/archive)")
    args = parser.parse_args()
    grid = list(itertools.product(KP, KI, PITCH_GAIN_SCALE))
    jobs = [(kp, ki, pitch, case, args.seeds) for kp, ki, pitch in grid for case in CASES]
    todo = [cell_episodes(*job) for job in jobs]
    records = iter(run_episodes([e for c in todo for e in c], args.workers, "PI gain sweep"))
    results = [cell([next(records)["metrics"] for _ in c], job[3]) for job, c in zip(jobs, todo, strict=True)]
    rows = []
    for i, (kp, ki, pitch) in enumerate(grid):
        cells = dict(zip(CASES, results[i * len(CASES) : (i + 1) * len(CASES)], strict=True))
        rows.append({"kp": kp, "ki": ki, "pitch_gain_scale": pitch, **cells})
    default = PIConfig()
    result = {"benchmark": "tune_pi", "machine": machine(), "seeds": args.seeds, "default": vars(default)}
    result["cases"] = CASES
    result["rows"] = rows
    md = [
        f"# PI gain sweep (worst of seeds 0..{args.seeds - 1}; max abs roll / max abs pitch in deg, falls, "
        "seeds meeting the trot floors)",
        "",
        f"Default: kp {default.kp}, ki {default.ki}, pitch_gain_scale {default.pitch_gain_scale}, "
        f"stand_gain_scale {default.stand_gain_scale}. Actuators 2000 N·m/rad, 20 N·m·s/rad; 100 Hz control.",
        "",
        "| kp | ki (1/s) | pitch scale | " + " | ".join(CASES) + " |",
        "|---|---|---|" + "---|" * len(CASES),
    ]
    for r in rows:
        cells = [
            f"{r[c]['max_abs_roll_deg']:.2f} / {r[c]['max_abs_pitch_deg']:.2f} ({int(r[c]['falls'])} falls, "
            f"{int(r[c]['trots'])}/{args.seeds} trot)"
            for c in CASES
        ]
        mark = (
            " **(default)**"
            if (r["kp"], r["ki"], r["pitch_gain_scale"]) == (default.kp, default.ki, default.pitch_gain_scale)
            else ""
        )
        md.append(f"| {r['kp']} | {r['ki']} | {r['pitch_gain_scale']}{mark} | " + " | ".join(cells) + " |")
    md += ["", "Produced by `python -m benchmarks.tune_pi`."]
    write_results("tune_pi", result, md, out_dir=args.out)


if __name__ == "__main__":
    main()
