"""FootPlacementPI under the ladder's pushes: how its lean limits and brace were chosen. Prints JSON; writes results.

Usage: python -m benchmarks.tune_push [--seeds 160] [--tune-seed 5000] [--tune-seed-2 6000] [--check-seed 7000]
[--fresh-seed 12000] [--fresh-seeds 480] [--reuse benchmarks/results/tune_push.json]

The paper's gait with 600 N × 0.1 s pushes every 2 s in a random horizontal direction (the
ladder's push case, 9 s episodes), one native vector env of ``--seeds`` robots per variant, on
two tuning sets (5000 on, and 6000 on) and on seeds never tuned on (7000 on). The variants
(:data:`VARIANTS`) are named settings of ``benchmarks/variants.json`` (:mod:`benchmarks.variants`),
each switching parts of the push recovery (:mod:`controllers.push_recovery`) on or off: the
stance legs' lean limit of the PI underneath and the lower one after a push, the brace, the stance
widening, the brace's step-out, the quick steps, the softer integral after a push and the leg
odometry's push trigger. For every fall it also records when, in the gait, the last push before it
came: the time since the last switch of the diagonal pairs (0 to 1 s at the paper's 2 s period; a
pair lifts off 0.1 s after its switch). It also gives the centre of mass's lift over the support's
side and front edges, with and without the widening (:func:`~controllers.push_recovery.tip_over_lift`),
and runs the variants of :data:`FRESH` on ``--fresh-seeds`` more robots (12000 on), with the fall
rate's 95 % Wilson interval and how much of the time the robots rocked (tilted past
:data:`ROCKING_TILT`, or had no foot on the ground), and the defaults on them under weaker pushes
too (:data:`WEAKER_PUSHES`). ``--reuse`` takes the rows and fresh runs of an earlier results file
whose settings and seeds are unchanged (:class:`Earlier`) instead of running them again.
Writes ``benchmarks/results/tune_push.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import machine, wilson, write_results
from benchmarks.variants import variant_config
from controllers import FootPlacementConfig, PIConfig, PushRecoveryConfig
from controllers.push_recovery import tip_over_lift
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.policies import PolicySpec
from quadtrot_env.benchmark.runner import run_episodes
from quadtrot_env.evaluation import Trajectory
from quadtrot_env.vector import QuadTrotVectorEnv

ENV_ID = "QuadTrot-v0"
PUSH = {"push_force": 600.0, "push_duration": 0.1, "push_interval": 2.0}
VARIANTS: tuple[str, ...] = (
    "no_push_recovery",
    "widening_only",
    "brace_and_widening",
    "lean_limit_and_widening",
    "before_widening",
    "before_quick",
    "narrow_widening",
    "step_out",
    "before_softer",
    "low_ki_throughout",
    "before_kick",
    "before_five",
    "defaults",
)
"""Rows of the table, variants of ``benchmarks/variants.json`` (:mod:`benchmarks.variants`); each row
shows its lean limit, lean limit after a push, brace, stance widening (x, y) (m), the brace's
step-out (m), the quick steps (times the cadence; 1 = off), the share of the integral gain left
after a push (1 = off), the odometry trigger's speed (m/s; 0 = off), and ``lean_hold`` (s) and the
PI's own integral gain ``ki`` (1/s) where not the default."""
FRESH: tuple[str, ...] = (
    "before_widening",
    "before_quick",
    "before_softer",
    "before_kick",
    "before_five",
    "defaults",
    "step_out",
)
"""The variants also run on ``--fresh-seeds`` robots never used for anything else."""
WEAKER_PUSHES = (400.0, 500.0)
"""Push forces (N, for the same 0.1 s) at which the defaults also run on the fresh robots, to show
how the fall rate grows towards the ladder's 600 N."""
EARLY_PUSH = 0.35
"""A push this soon (s) after a switch of the pairs lands in the hand-over or the early swing."""
CLOSE_PUSHES = 0.5
"""Two pushes this close (s) act as one of up to twice the impulse: the schedule draws one push at a
random time in each ``push_interval``, so two can come back to back."""
ROCKING_TILT = 10.0
"""A robot tilted further than this (deg, roll or pitch) counts as rocking."""
SLOW = {"forward_speed": 0.1, "lateral_speed": 0.0, "yaw_rate": 0.0, "episode_duration": 10.0}
"""The ladder's slowest command, undisturbed: the lean limit must not cost its RMS tilt floor (2°)."""
SLOW_SEEDS = 10
SETTLE = 2.0
"""Seconds of trot left out of the RMS tilt (as in ``bench_ladder.py``)."""


def settings(name: str) -> dict[str, Any]:
    """What the table shows of variant ``name``'s settings (and a row or fresh run's ``settings``
    in the results JSON, as :class:`Earlier` compares them)."""
    config = variant_config(name)
    r = config.recovery
    out = {
        "lean_limit": config.pi.max_correction,
        "pushed_lean_limit": r.lean_limit,
        "brace": r.brace_drop > 0,
        "widening": [r.widening_x, r.widening_y],
        "step_out": r.brace_step_out,
        "quick": r.quick_steps,
        "ki_scale": r.ki_scale,
        "kick": r.push_speed,
        "push_hold": r.lean_hold,
    }
    if config.pi.ki != PIConfig().ki:
        out["ki"] = config.pi.ki
    return out


def foot_placement(config: FootPlacementConfig) -> PolicySpec:
    """FootPlacementPI with ``config``, as the benchmark runner builds it."""
    return policies.classical("foot-placement", asdict(config))


def trajectories(spec: PolicySpec, first_seed: int, seeds: int, desc: str, **env_kwargs: Any) -> list[Trajectory]:
    """One episode of ``spec`` per robot ``first_seed ... first_seed + seeds - 1`` on ``QuadTrot-v0``
    with ``env_kwargs``, as one batch of the benchmark runner (:func:`~quadtrot_env.benchmark.runner.run_episodes`)."""
    todo = [
        Episode(f"{desc}|{s}", spec, desc, ENV_ID, env_kwargs, s, "survive", trajectory=True)
        for s in range(first_seed, first_seed + seeds)
    ]
    return [r["trajectory"] for r in run_episodes(todo, desc=desc, progress=False, batch=True)]


def slow_tilt(config: FootPlacementConfig, first_seed: int) -> float:
    """Worst RMS roll or pitch (deg) over :data:`SLOW_SEEDS` undisturbed 0.1 m/s runs."""
    worst = 0.0
    for traj in trajectories(foot_placement(config), first_seed, SLOW_SEEDS, "slow", **SLOW):
        tilt = traj.rpy[traj.time >= traj.stand_duration + SETTLE, :2]
        worst = max(worst, float(np.sqrt(np.mean(np.square(tilt), axis=0)).max()))
    return worst


def tip_over_lifts() -> dict[str, dict[str, float]]:
    """The centre of mass's lift (m) over the side and the front edge of the support, the plan's
    nominal stance against the widened one (:func:`~controllers.push_recovery.tip_over_lift`)."""
    env = QuadTrotVectorEnv(num_envs=1)
    edge, height = np.abs(env.nominal_feet[0, :2]), -float(env.nominal_feet[0, 2])
    env.close()
    recovery = PushRecoveryConfig()
    widening = (recovery.widening_x, recovery.widening_y)
    out = {}
    for name, axis in (("side", 1), ("front", 0)):
        plain, wide = edge[axis], edge[axis] + widening[axis]
        out[name] = {
            "edge_m": float(plain),
            "lift_m": tip_over_lift(plain, height),
            "widened_edge_m": float(wide),
            "widened_lift_m": tip_over_lift(wide, height),
        }
    return out


def push_behind(starts: np.ndarray, fell_at: float, stand: float, half: float) -> tuple[int, float, float | None]:
    """The last of a robot's push ``starts`` (s) before its fall at ``fell_at`` (s): its index, its time
    since the last switch of the diagonal pairs (s; ``stand`` the stand-up, ``half`` the half period)
    and since the push before it (s; ``None`` for the first)."""
    j = max(int(np.searchsorted(starts, fell_at)) - 1, 0)
    previous = float(starts[j] - starts[j - 1]) if j > 0 else None
    return j, float((starts[j] - stand) % half), previous


def run(config: FootPlacementConfig, first_seed: int, seeds: int, force: float = PUSH["push_force"]) -> dict[str, Any]:
    """:func:`falls_under_pushes` of FootPlacementPI with ``config``, pushed with ``force`` (N)."""
    return falls_under_pushes(foot_placement(config), first_seed, seeds, push_force=force)


def falls_under_pushes(spec: PolicySpec, first_seed: int, seeds: int, **env_kwargs: Any) -> dict[str, Any]:
    """Falls of ``seeds`` robots of ``spec`` in the push case (:data:`PUSH`, with ``env_kwargs``
    changed), and per fall the last push's time since the last switch (s) and since the push before
    it (s); how many robots had two pushes within :data:`CLOSE_PUSHES`; and the shares of the
    standing robots' steps (all but a fall's last) with a tilt past :data:`ROCKING_TILT` and with no
    foot in contact."""
    trajs = trajectories(spec, first_seed, seeds, "pushes", **{**PUSH, **env_kwargs})
    half = 0.5 * trajs[0].gait_period  # the swing duration (TrotGait.swing_duration), one gait for the batch
    steps = tilted = airborne = 0
    fallen, since_switch, since_push = [], [], []
    for i, traj in enumerate(trajs):
        ended = traj.fell or traj.physics_error
        up = slice(0, len(traj.time) - 1 if ended else None)
        tilt = np.abs(traj.rpy[up, :2]).max(axis=1)
        steps += len(tilt)
        tilted += int((tilt > ROCKING_TILT).sum())
        airborne += int((~traj.foot_contact[up].any(axis=1)).sum())
        if ended:
            _, switch, previous = push_behind(traj.push_starts, float(traj.time[-1]), traj.stand_duration, half)
            fallen.append(first_seed + i)
            since_switch.append(switch)
            since_push.append(previous)
    return {
        "falls": len(fallen),
        "seeds_fallen": fallen,
        "push_since_switch_s": since_switch,
        "push_since_previous_push_s": since_push,
        "robots_with_close_pushes": sum(bool(np.any(np.diff(t.push_starts) < CLOSE_PUSHES)) for t in trajs),
        "half_period_s": half,
        "tilted_share": tilted / max(steps, 1),
        "airborne_share": airborne / max(steps, 1),
    }


def run_fresh(
    config: FootPlacementConfig, first_seed: int, seeds: int, force: float = PUSH["push_force"]
) -> dict[str, Any]:
    """:func:`run` on fresh robots, with the fall rate's 95 % Wilson interval (``fall_rate_ci95``)."""
    out = run(config, first_seed, seeds, force)
    out["fall_rate_ci95"] = wilson(out["falls"], seeds)
    return out


SETTINGS = frozenset(k for name in VARIANTS for k in settings(name))
"""The keys of a row (and of a fresh run's ``settings``) that say how the controller was set."""


class Earlier:
    """An earlier run's results (``--reuse``): its rows and fresh runs with the same settings on the
    same seeds, taken over instead of run again; a row or run with other settings is run. The
    controller is deterministic, so this holds where the code those settings run has not changed
    since the earlier run: a new default gets a row of its own, and the rows before it pin theirs."""

    def __init__(self, path: Path | None, seeds: dict[str, list[int]], fresh_seeds: list[int]) -> None:
        old = json.loads(path.read_text()) if path else {}
        self.rows = old.get("rows", []) if old.get("seeds") == seeds else []
        self.runs = []
        if old.get("fresh", {}).get("seeds") == fresh_seeds:
            runs = [*old["fresh"].values(), *old.get("fresh_weaker_pushes_N", {}).values()]
            self.runs = [r for r in runs if isinstance(r, dict) and "settings" in r]
        if path:
            print(
                f"--reuse {path}: {len(self.rows)} rows and {len(self.runs)} fresh runs on the same seeds", flush=True
            )
        self.taken = 0

    def row(self, settings: dict[str, Any]) -> dict[str, Any] | None:
        for r in self.rows:
            if {k: v for k, v in r.items() if k in SETTINGS} == settings:
                self.taken += 1
                return {**r, "reused": True}
        return None

    def run(self, settings: dict[str, Any], force: float) -> dict[str, Any] | None:
        for r in self.runs:
            if r["settings"] == settings and r["push_force_N"] == force:
                self.taken += 1
                return {**r, "reused": True}
        return None


def fresh_run(name: str, earlier: Earlier, first_seed: int, seeds: int, force: float) -> dict[str, Any]:
    """:func:`run_fresh` of variant ``name`` pushed with ``force`` (N), or the earlier run of it; with
    its settings."""
    shown = settings(name)
    out = earlier.run(shown, force) or run_fresh(variant_config(name), first_seed, seeds, force)
    return {**out, "variant": name, "settings": shown, "push_force_N": force}


def _interval(r: dict[str, Any]) -> str:
    return "95 % Wilson interval {:.1%} to {:.1%}".format(*r["fall_rate_ci95"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=160)
    parser.add_argument("--tune-seed", type=int, default=5000)
    parser.add_argument("--tune-seed-2", type=int, default=6000)
    parser.add_argument("--check-seed", type=int, default=7000)
    parser.add_argument("--fresh-seed", type=int, default=12000)
    parser.add_argument("--fresh-seeds", type=int, default=480)
    parser.add_argument(
        "--reuse", type=Path, default=None, help="an earlier tune_push.json to take unchanged rows from"
    )
    args = parser.parse_args()
    sets = {"tuning": args.tune_seed, "tuning 2": args.tune_seed_2, "unseen": args.check_seed}
    fresh_seeds = [args.fresh_seed, args.fresh_seed + args.fresh_seeds - 1]
    earlier = Earlier(args.reuse, {k: [v, v + args.seeds - 1] for k, v in sets.items()}, fresh_seeds)
    rows = []
    default = FootPlacementConfig()
    rec = default.recovery
    for variant in VARIANTS:
        began = time.perf_counter()
        config = variant_config(variant)
        shown = settings(variant)
        row = earlier.row(shown)
        if row is None:
            row = dict(shown)
            for name, first in sets.items():
                row[name] = run(config, first, args.seeds)
            row["slow_max_rms_tilt_deg"] = slow_tilt(config, args.tune_seed)
            row["seconds"] = round(time.perf_counter() - began, 1)
        row["variant"] = variant
        falls = ", ".join(f"{k} {row[k]['falls']}" for k in sets)
        print(f"{variant}: falls {falls}; slow tilt {row['slow_max_rms_tilt_deg']:.2f}", flush=True)
        rows.append(row)
    fresh = {}
    force = PUSH["push_force"]
    for name in FRESH:
        fresh[name] = fresh_run(name, earlier, args.fresh_seed, args.fresh_seeds, force)
        print(f"fresh seeds, {name}: {fresh[name]['falls']} falls of {args.fresh_seeds}", flush=True)
    weaker = {}
    for force in WEAKER_PUSHES:
        r = weaker[f"{force:g}"] = fresh_run("defaults", earlier, args.fresh_seed, args.fresh_seeds, force)
        print(f"fresh seeds, the defaults, {force:g} N: {r['falls']} falls", flush=True)
    result = {
        "benchmark": "tune_push",
        "machine": machine(),
        "push": PUSH,
        "seeds": {k: [v, v + args.seeds - 1] for k, v in sets.items()},
        "default": {"lean_limit": default.pi.max_correction, "recovery": asdict(default.recovery)},
        "tip_over_lift_m": tip_over_lifts(),
        "early_push_s": EARLY_PUSH,
        "rows": rows,
        "fresh": {"seeds": fresh_seeds, **fresh},
        "fresh_weaker_pushes_N": weaker,
    }
    n = args.seeds
    half = rows[0]["tuning"]["half_period_s"]
    close_text = " and ".join(f"{rows[0][k]['robots_with_close_pushes']} of the {k} robots" for k in sets)
    md = [
        "# FootPlacementPI under 600 N × 0.1 s pushes every 2 s (paper's gait)",
        "",
        f"Falls of {n} robots per cell, tuning seeds {args.tune_seed}-{args.tune_seed + n - 1} and "
        f"{args.tune_seed_2}-{args.tune_seed_2 + n - 1} (unseen until the stance widening was chosen on them) "
        f"and unseen seeds {args.check_seed}-{args.check_seed + n - 1}; in brackets, the share of the falls whose last push came "
        f"within {EARLY_PUSH} s of a switch of the diagonal pairs (the hand-over and the early swing; "
        f"{EARLY_PUSH / half:.0%} of the half period), and how many of them came less than {CLOSE_PUSHES} s after "
        f"the push before (two pushes back to back, up to twice the impulse: the schedule draws one push at a "
        f"random time in each {PUSH['push_interval']:g} s, and {close_text} have two pushes that close). "
        f"Defaults: lean limit {default.pi.max_correction} rad, "
        f"{rec.lean_limit} rad for {rec.lean_hold} s after the IMU tilt passes "
        f"{rec.push_tilt} rad, brace on ({rec.brace_drop} m), feet {rec.widening_x} m further "
        f"ahead / behind and {rec.widening_y} m further out than the plan's stance, no step-out (a braced "
        f"foot set down {variant_config('step_out').recovery.brace_step_out} m further out to the side than where it "
        f"lifted), {rec.quick_steps} times the cadence for {rec.quick_hold:g} s after the IMU tilt passes "
        f"{rec.push_tilt} rad (the quick steps; 1 = off), the attitude PI's integral gain at "
        f"{rec.ki_scale:g} of its {default.pi.ki:g} /s while the quick steps run (the softer integral; 1 = off), "
        f"and a push seen also where every foot on the ground reads the body more than {rec.push_speed:g} m/s off "
        f"its planned velocity for {rec.push_speed_time:g} s, in the first {rec.push_speed_window:.0%} of a half "
        "period (the odometry trigger; 0 = off).",
        "",
        "The centre of mass's lift over the edge of the support, the energy per unit weight a push must "
        "bring to tip the robot over it: "
        + "; ".join(
            f"{k} edge {v['edge_m']:.2f} m out: {100 * v['lift_m']:.1f} cm, widened to {v['widened_edge_m']:.2f} m: "
            f"{100 * v['widened_lift_m']:.1f} cm"
            for k, v in result["tip_over_lift_m"].items()
        )
        + ".",
        "",
        f"The last column: the worst RMS roll or pitch of the undisturbed {SLOW['forward_speed']} m/s command "
        f"(seeds {args.tune_seed}-{args.tune_seed + SLOW_SEEDS - 1}; the ladder's floor is 2°).",
        "",
        "| lean limit (rad) | after a push (rad) | hold (s) | brace | widening x, y (m) | step-out (m) | quick steps "
        "| integral after a push | odometry trigger (m/s) | "
        + " | ".join(f"falls, {k}" for k in sets)
        + " | 0.1 m/s worst RMS tilt |",
        "|---|---|---|---|---|---|---|---|---|" + "---|" * len(sets) + "---|",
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
        widening = "{:g}, {:g}".format(*r["widening"]) if any(r["widening"]) else "-"
        always = f" (ki {r['ki']:g} /s throughout)" if "ki" in r else ""
        head = (
            f"| {r['lean_limit']:g} | {r['pushed_lean_limit']:g} | {hold} | {'on' if r['brace'] else 'off'} "
            f"| {widening} | {r['step_out']:g} | {r['quick']} | {r['ki_scale']:g}{always} "
            f"| {r['kick']:g} | "
        )
        md.append(head + " | ".join(cells) + " |")
    last = args.fresh_seed + args.fresh_seeds - 1
    md += [
        "",
        f"Fresh seeds {args.fresh_seed}-{last}, never tuned on (the step-out, the quick steps, the softer integral and the odometry "
        "trigger were tried first on push_falls.py's seeds 20000-20959, the softer integral also on 40000-40959, the trigger's "
        "threshold set on undisturbed seeds 20000-20239): "
        + "; ".join(
            f"{name}, {r['falls']}/{args.fresh_seeds} falls ({r['falls'] / args.fresh_seeds:.1%}; {_interval(r)}; "
            f"tilted past {ROCKING_TILT:g}° {r['tilted_share']:.2%} of the time, no foot down {r['airborne_share']:.2%})"
            for name, r in fresh.items()
        )
        + ". The defaults under weaker pushes on the same robots: "
        + "; ".join(
            f"{force} N × {PUSH['push_duration']:g} s, {r['falls']}/{args.fresh_seeds} falls ({_interval(r)})"
            for force, r in weaker.items()
        )
        + ".",
    ]
    taken = (
        sum(bool(r.get("reused")) for r in rows),
        sum(bool(r.get("reused")) for r in [*fresh.values(), *weaker.values()]),
    )
    if any(taken):
        md += [
            "",
            f"{taken[0]} of the {len(rows)} rows and {taken[1]} of the {len(fresh) + len(weaker)} fresh runs were taken over "
            "from an earlier run's results (`--reuse`: the same settings on the same seeds), not run again.",
        ]
    write_results("tune_push", result, md)


if __name__ == "__main__":
    main()
