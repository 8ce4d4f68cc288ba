"""Gain sweep of the PI attitude controller on the paper's flat experiment (how the defaults were chosen).

Usage: python benchmarks/tune_pi.py [--seeds 3]

For each (kp, ki, stand_gain_scale) the default ``QuadTrot-v0`` episode runs on a few seeds; the
table reports the worst seed: max |roll| and |pitch| after the first half cycle of trot, forward
distance and falls. An unstable setting shows up as a large tilt or a fall. Writes
``benchmarks/results/tune_pi.{json,md}``.
"""

from __future__ import annotations

import argparse
import itertools

import gymnasium as gym
from common import machine, write_results
from tqdm import tqdm

import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)
from controllers import PIAttitudeController, PIConfig
from quadtrot_env.evaluation import episode_metrics, run_episode

KP = (1.0, 2.0, 3.0, 4.0)
KI = (10.0, 30.0, 60.0, 100.0, 150.0)
STAND_GAIN_SCALE = (1.0, 0.3)
WORST = ("max_abs_roll_deg", "max_abs_pitch_deg", "fell")


def sweep(seeds: int) -> list[dict]:
    env = gym.make("QuadTrot-v0")
    cfg = env.unwrapped.config
    rows = []
    grid = list(itertools.product(STAND_GAIN_SCALE, KP, KI))
    for scale, kp, ki in tqdm(grid, desc="PI gain sweep"):
        policy = PIAttitudeController(env, PIConfig(kp=kp, ki=ki, stand_gain_scale=scale))
        runs = [
            episode_metrics(run_episode(env, policy, seed=s), cfg.stand_duration, cfg.gait_period) for s in range(seeds)
        ]
        row = {"kp": kp, "ki": ki, "stand_gain_scale": scale}
        row |= {k: max(r[k] for r in runs) for k in WORST}
        row["forward_distance_m"] = min(r["forward_distance_m"] for r in runs)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    rows = sweep(args.seeds)
    default = PIConfig()
    result = {"benchmark": "tune_pi", "machine": machine(), "seeds": args.seeds, "default": vars(default), "rows": rows}
    md = [
        "# PI gain sweep (flat paper experiment, worst of seeds 0.."
        f"{args.seeds - 1})",
        "",
        f"Default: kp {default.kp}, ki {default.ki}, stand_gain_scale {default.stand_gain_scale}. "
        "Actuators: kp 2000 N·m/rad, kv 20 N·m·s/rad, 100 Hz control.",
        "",
        "| stand gain scale | kp | ki (1/s) | max roll (deg) | max pitch (deg) | forward (m) | fell |",
        "|---|---|---|---|---|---|---|",
    ]
    md += [
        f"| {r['stand_gain_scale']} | {r['kp']} | {r['ki']} | {r['max_abs_roll_deg']:.3f} | "
        f"{r['max_abs_pitch_deg']:.3f} | {r['forward_distance_m']:.3f} | {int(r['fell'])} |"
        for r in rows
    ]
    md += ["", "Produced by `python benchmarks/tune_pi.py`."]
    write_results("tune_pi", result, md)


if __name__ == "__main__":
    main()
