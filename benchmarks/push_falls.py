"""What the falls FootPlacementPI has left under the ladder's pushes look like. Prints JSON; writes results.

Usage: python benchmarks/push_falls.py [--first-seed 20000] [--seeds 960] [--config JSON --name NAME]

The ladder's push case (600 N × 0.1 s every 2 s at the paper's gait, :data:`tune_push.PUSH`) on
``--seeds`` robots of one native vector env, seeds never used by ``tune_push.py`` or the ladder.
For every fall, from the push schedule drawn at reset and the controller's own state: the last
push before the fall (which one of the episode, its time since the last switch of the diagonal
pairs, its direction in the world frame, 0° = the walking direction +x, 90° = left), whether the
stance widening was on when it came (:class:`~controllers.foot_placement.FootPlacementPI` widens
only after the IMU tilt passes ``push_tilt``, for ``widen_hold`` s), the time since the push before
it, how long the robot took to fall, and how it fell (roll and pitch at the end: *side* where the
roll is more than twice the pitch, *front/back* the other way round, else *diagonal*).
``--config`` runs :class:`~controllers.FootPlacementConfig` with those fields changed instead of its
defaults (a variant), written under ``--name``. Writes ``benchmarks/results/push_falls.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np
from common import machine, wilson, write_results
from tune_push import CLOSE_PUSHES, EARLY_PUSH, PUSH, push_behind

from controllers import FootPlacementConfig, FootPlacementPI
from controllers.foot_placement import PLACEMENT
from quadtrot_env.evaluation import vector_episode
from quadtrot_env.vector import QuadTrotVectorEnv

DOMINANT = 2.0
"""A fall is *side* (or *front/back*) where its final roll is this many times its pitch (or the reverse)."""


class WideningRecorder:
    """FootPlacementPI, recording after each step whether each robot's stance widening is on."""

    def __init__(self, policy: FootPlacementPI) -> None:
        self.policy = policy
        self.widened: list[np.ndarray] = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        action, state = self.policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        self.widened.append(state[:, PLACEMENT["widened"]][:, 0] > 0)
        return action, state


def fall_mode(roll: float, pitch: float) -> str:
    if abs(roll) > DOMINANT * abs(pitch):
        return "side"
    if abs(pitch) > DOMINANT * abs(roll):
        return "front/back"
    return "diagonal"


def run(first_seed: int, seeds: int, config: FootPlacementConfig | None = None) -> dict[str, Any]:
    env = QuadTrotVectorEnv(num_envs=seeds, **PUSH)
    recorder = WideningRecorder(FootPlacementPI(env, config))
    obs, _ = env.reset(seed=first_seed)
    p = env.pipeline  # the schedule, read before a fallen robot's auto-reset draws a new one
    starts, forces, counts = p.push_starts.copy(), p.push_forces.copy(), p.push_counts.copy()
    half, stand, dt = env.gait.swing_duration, env.config.stand_duration, env.dt
    fell_at = np.full(seeds, np.nan)
    final = np.zeros((seeds, 2))
    for alive, info, terminated, _ in vector_episode(env, recorder, obs):
        now = alive & terminated
        fell_at = np.where(now, info["time"], fell_at)
        final[now] = np.stack([info["roll_deg"], info["pitch_deg"]], axis=1)[now]
    env.close()
    widened = np.array(recorder.widened)  # (steps, n), after each step
    falls = []
    for i in np.flatnonzero(np.isfinite(fell_at)):
        s = starts[i, : counts[i]]
        j, since_switch, since_previous = push_behind(s, fell_at[i], stand, half)
        step = round(s[j] / dt) - 1  # the step before the push began (pushes start after the stand-up)
        falls.append(
            {
                "seed": first_seed + int(i),
                "fell_s": round(float(fell_at[i]), 3),
                "push": j + 1,
                "push_s": round(float(s[j]), 3),
                "push_since_switch_s": round(since_switch, 3),
                "push_direction_deg": round(math.degrees(math.atan2(forces[i, j, 1], forces[i, j, 0]))),
                "widened_at_push": bool(widened[step, i]),
                "since_previous_push_s": None if since_previous is None else round(since_previous, 3),
                "push_to_fall_s": round(float(fell_at[i] - s[j]), 3),
                "final_roll_deg": round(float(final[i, 0]), 1),
                "final_pitch_deg": round(float(final[i, 1]), 1),
                "mode": fall_mode(final[i, 0], final[i, 1]),
            }
        )
    return {"falls": falls, "half_period_s": half}


def summary(falls: list[dict[str, Any]], seeds: int) -> dict[str, Any]:
    k = len(falls)
    gaps = [f["since_previous_push_s"] for f in falls]
    return {
        "falls": k,
        "fall_rate_ci95": wilson(k, seeds),
        "not_widened_at_push": sum(not f["widened_at_push"] for f in falls),
        "first_push": sum(f["push"] == 1 for f in falls),
        "close_to_previous_push": sum(g is not None and g < CLOSE_PUSHES for g in gaps),
        "early_in_swing": sum(f["push_since_switch_s"] < EARLY_PUSH for f in falls),
        "modes": {m: sum(f["mode"] == m for f in falls) for m in ("side", "front/back", "diagonal")},
        "push_to_fall_s": [
            min((f["push_to_fall_s"] for f in falls), default=None),
            max((f["push_to_fall_s"] for f in falls), default=None),
        ],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first-seed", type=int, default=20000)
    parser.add_argument("--seeds", type=int, default=960)
    parser.add_argument("--config", type=json.loads, default={}, help="FootPlacementConfig fields to change")
    parser.add_argument("--name", default="push_falls", help="results file name")
    args = parser.parse_args()
    out = run(args.first_seed, args.seeds, FootPlacementConfig(**args.config))
    stats = summary(out["falls"], args.seeds)
    last = args.first_seed + args.seeds - 1
    result = {
        "benchmark": "push_falls",
        "machine": machine(),
        "push": PUSH,
        "seeds": [args.first_seed, last],
        "config_changes": args.config,
        "summary": stats,
        "falls": out["falls"],
    }
    k, n = stats["falls"], args.seeds
    lo, hi = stats["fall_rate_ci95"]
    md = [
        "# FootPlacementPI's falls under 600 N × 0.1 s pushes every 2 s (paper's gait)",
        "",
        f"`python benchmarks/push_falls.py`, seeds {args.first_seed}-{last}"
        + (f", FootPlacementConfig changes {args.config}" if args.config else ", FootPlacementConfig's defaults")
        + f": {k} falls of {n} "
        f"({k / n:.1%}; 95 % Wilson interval {lo:.1%} to {hi:.1%}). Of the falls:",
        "",
        f"* {stats['not_widened_at_push']} came from a push that found the stance not widened "
        f"({stats['first_push']} from the episode's first push);",
        f"* {stats['close_to_previous_push']} from a push less than {CLOSE_PUSHES} s after the one before;",
        f"* {stats['early_in_swing']} from a push within {EARLY_PUSH} s of a switch of the diagonal pairs "
        f"(the hand-over and the early swing, {EARLY_PUSH / out['half_period_s']:.0%} of the half period);",
        "* by how the robot went over (final roll against pitch): "
        + ", ".join(f"{m} {c}" for m, c in stats["modes"].items())
        + f"; {stats['push_to_fall_s'][0]}-{stats['push_to_fall_s'][1]} s after the push.",
        "",
        "| seed | push | at (s) | since switch (s) | direction (deg) | widened | since previous (s) | to fall (s) | roll, pitch at the end (deg) | mode |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for f in out["falls"]:
        gap = "-" if f["since_previous_push_s"] is None else f"{f['since_previous_push_s']:.2f}"
        md.append(
            f"| {f['seed']} | {f['push']} | {f['push_s']:.2f} | {f['push_since_switch_s']:.2f} | "
            f"{f['push_direction_deg']} | {'yes' if f['widened_at_push'] else 'no'} | {gap} | "
            f"{f['push_to_fall_s']:.2f} | {f['final_roll_deg']}, {f['final_pitch_deg']} | {f['mode']} |"
        )
    write_results(args.name, result, md)


if __name__ == "__main__":
    main()
