"""FootPlacementPI under the ladder's pushes: how its lean limits and brace were chosen. Prints JSON; writes results.

Usage: python benchmarks/tune_push.py [--seeds 160] [--tune-seed 5000] [--check-seed 6000]

The paper's gait with 600 N × 0.1 s pushes every 2 s in a random horizontal direction (the
ladder's push case, 9 s episodes), one native vector env of ``--seeds`` robots per variant, on
the tuning seeds (5000 on) and on seeds never tuned on (6000 on). Variants (:data:`VARIANTS`):
the stance legs' lean limit of the PI underneath (``PIConfig.max_correction``, the reference's
0.17 rad), the lower limit after a push (``FootPlacementConfig.pushed_lean_limit``, held
``push_hold`` s after the IMU tilt passes ``push_tilt``; equal to the first, no change), with and
without the brace (``brace_drop = 0`` switches it off). For every fall it also records when, in
the gait, the last push before it came: the time since the last switch of the diagonal pairs (0
to 1 s at the paper's 2 s period; a pair lifts off 0.1 s after its switch).
Writes ``benchmarks/results/tune_push.{json,md}``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from common import machine, write_results

from controllers import FootPlacementConfig, FootPlacementPI, PIConfig
from quadtrot_env.evaluation import fall_times
from quadtrot_env.vector import QuadTrotVectorEnv

PUSH = {"push_force": 600.0, "push_duration": 0.1, "push_interval": 2.0}
VARIANTS: tuple[dict[str, Any], ...] = (
    {"lean_limit": 0.17, "pushed_lean_limit": 0.17, "brace": False},  # the PI's own limits
    {"lean_limit": 0.17, "pushed_lean_limit": 0.17, "brace": True},
    {"lean_limit": 0.13, "pushed_lean_limit": 0.13, "brace": True},  # the defaults before
    {"lean_limit": 0.10, "pushed_lean_limit": 0.10, "brace": True},
    {"lean_limit": 0.17, "pushed_lean_limit": 0.10, "brace": False},
    {"lean_limit": 0.17, "pushed_lean_limit": 0.10, "brace": True},  # the defaults
    {"lean_limit": 0.17, "pushed_lean_limit": 0.10, "brace": True, "push_hold": 0.3},
    {"lean_limit": 0.17, "pushed_lean_limit": 0.10, "brace": True, "push_hold": 1.0},
)
"""Rows of the table: lean limit, lean limit after a push, brace, and ``push_hold`` (s) where not
the default."""
EARLY_PUSH = 0.35
"""A push this soon (s) after a switch of the pairs lands in the hand-over or the early swing."""
CLOSE_PUSHES = 0.5
"""Two pushes this close (s) act as one of up to twice the impulse: the schedule draws one push at a
random time in each ``push_interval``, so two can come back to back."""
SLOW = {"forward_speed": 0.1, "lateral_speed": 0.0, "yaw_rate": 0.0, "episode_duration": 10.0}
"""The ladder's slowest command, undisturbed: the lean limit must not cost its RMS tilt floor (2°)."""
SLOW_SEEDS = 10
SETTLE = 2.0
"""Seconds of trot left out of the RMS tilt (as in ``bench_ladder.py``)."""


def _config(variant: dict[str, Any]) -> FootPlacementConfig:
    default = FootPlacementConfig()
    return FootPlacementConfig(
        pi=PIConfig(max_correction=variant["lean_limit"]),
        pushed_lean_limit=variant["pushed_lean_limit"],
        push_hold=variant.get("push_hold", default.push_hold),
        brace_drop=default.brace_drop if variant["brace"] else 0.0,
    )


def slow_tilt(config: FootPlacementConfig, first_seed: int) -> float:
    """Worst RMS roll or pitch (deg) over :data:`SLOW_SEEDS` undisturbed 0.1 m/s runs."""
    env = QuadTrotVectorEnv(num_envs=SLOW_SEEDS, **SLOW)
    policy = FootPlacementPI(env, config)
    obs, _ = env.reset(seed=first_seed)
    state, start, tilts = None, np.ones(SLOW_SEEDS, dtype=bool), []
    for _ in range(env.max_episode_steps):
        action, state = policy.predict(obs, state=state, episode_start=start)
        start = np.zeros(SLOW_SEEDS, dtype=bool)
        obs, _, terminated, truncated, info = env.step(action)
        if info["time"][0] >= env.config.stand_duration + SETTLE:
            tilts.append((info["roll_deg"], info["pitch_deg"]))
        if (terminated | truncated).any():
            break
    env.close()
    rms = np.sqrt(np.mean(np.square(np.array(tilts)), axis=0))  # (2, n)
    return float(rms.max())


def run(config: FootPlacementConfig, first_seed: int, seeds: int) -> dict[str, Any]:
    """Falls of ``seeds`` robots, and per fall the last push's time since the last switch (s) and
    since the push before it (s); how many robots had two pushes within :data:`CLOSE_PUSHES`."""
    env = QuadTrotVectorEnv(num_envs=seeds, **PUSH)
    policy = FootPlacementPI(env, config)
    obs, _ = env.reset(seed=first_seed)
    p = env.pipeline  # the push schedule, read before a fallen robot's auto-reset draws a new one
    starts, counts = p.push_starts.copy(), p.push_counts.copy()
    fell_at = fall_times(env, policy, obs)
    half, stand = env.gait.swing_duration, env.config.stand_duration
    env.close()
    fell = np.flatnonzero(np.isfinite(fell_at))
    since_switch, since_push = [], []
    for i in fell:
        s = starts[i, : counts[i]]
        j = max(int(np.searchsorted(s, fell_at[i])) - 1, 0)
        since_switch.append(float((s[j] - stand) % half))
        since_push.append(float(s[j] - s[j - 1]) if j > 0 else None)
    close = sum(bool(np.any(np.diff(starts[i, : counts[i]]) < CLOSE_PUSHES)) for i in range(seeds))
    return {
        "falls": len(fell),
        "seeds_fallen": [first_seed + int(i) for i in fell],
        "push_since_switch_s": since_switch,
        "push_since_previous_push_s": since_push,
        "robots_with_close_pushes": close,
        "half_period_s": half,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=160)
    parser.add_argument("--tune-seed", type=int, default=5000)
    parser.add_argument("--check-seed", type=int, default=6000)
    args = parser.parse_args()
    sets = {"tuning": args.tune_seed, "unseen": args.check_seed}
    rows = []
    default = FootPlacementConfig()
    for variant in VARIANTS:
        began = time.perf_counter()
        config = _config(variant)
        row: dict[str, Any] = {**variant, "push_hold": config.push_hold}
        for name, first in sets.items():
            row[name] = run(config, first, args.seeds)
        row["slow_max_rms_tilt_deg"] = slow_tilt(config, args.tune_seed)
        row["seconds"] = round(time.perf_counter() - began, 1)
        falls = ", ".join(f"{k} {row[k]['falls']}" for k in sets)
        print(f"{variant}: falls {falls}; slow tilt {row['slow_max_rms_tilt_deg']:.2f}", flush=True)
        rows.append(row)
    result = {
        "benchmark": "tune_push",
        "machine": machine(),
        "push": PUSH,
        "seeds": {k: [v, v + args.seeds - 1] for k, v in sets.items()},
        "default": {
            "lean_limit": default.pi.max_correction,
            "pushed_lean_limit": default.pushed_lean_limit,
            "push_tilt": default.push_tilt,
            "push_hold": default.push_hold,
            "brace_drop": default.brace_drop,
        },
        "early_push_s": EARLY_PUSH,
        "rows": rows,
    }
    n = args.seeds
    half = rows[0]["tuning"]["half_period_s"]
    close_text = " and ".join(f"{rows[0][k]['robots_with_close_pushes']} of the {k} robots" for k in sets)
    md = [
        "# FootPlacementPI under 600 N × 0.1 s pushes every 2 s (paper's gait)",
        "",
        f"Falls of {n} robots per cell, tuning seeds {args.tune_seed}-{args.tune_seed + n - 1} and unseen seeds "
        f"{args.check_seed}-{args.check_seed + n - 1}; in brackets, the share of the falls whose last push came "
        f"within {EARLY_PUSH} s of a switch of the diagonal pairs (the hand-over and the early swing; "
        f"{EARLY_PUSH / half:.0%} of the half period), and how many of them came less than {CLOSE_PUSHES} s after "
        f"the push before (two pushes back to back, up to twice the impulse: the schedule draws one push at a "
        f"random time in each {PUSH['push_interval']:g} s, and {close_text} have two pushes that close). "
        f"Defaults: lean limit {default.pi.max_correction} rad, "
        f"{default.pushed_lean_limit} rad for {default.push_hold} s after the IMU tilt passes "
        f"{default.push_tilt} rad, brace on ({default.brace_drop} m).",
        "",
        f"The last column: the worst RMS roll or pitch of the undisturbed {SLOW['forward_speed']} m/s command "
        f"(seeds {args.tune_seed}-{args.tune_seed + SLOW_SEEDS - 1}; the ladder's floor is 2°).",
        "",
        "| lean limit (rad) | after a push (rad) | hold (s) | brace | falls, tuning | falls, unseen "
        "| 0.1 m/s worst RMS tilt |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = []
        for k in sets:
            since = r[k]["push_since_switch_s"]
            early = sum(s < EARLY_PUSH for s in since)
            close = sum(g is not None and g < CLOSE_PUSHES for g in r[k]["push_since_previous_push_s"])
            cells.append(f"{r[k]['falls']}/{n} ({early / max(len(since), 1):.0%}; {close} back to back)")
        cells.append(f"{r['slow_max_rms_tilt_deg']:.2f}°")
        hold = f"{r['push_hold']:g}" if r["pushed_lean_limit"] < r["lean_limit"] else "-"
        head = f"| {r['lean_limit']:g} | {r['pushed_lean_limit']:g} | {hold} | {'on' if r['brace'] else 'off'} | "
        md.append(head + " | ".join(cells) + " |")
    write_results("tune_push", result, md)


if __name__ == "__main__":
    main()
