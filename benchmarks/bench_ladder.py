"""The classical ladder on the omnidirectional commands, pushes and slopes (issue 12's floors).

Usage: python -m benchmarks.bench_ladder [--seeds 10] [--first-seed 4000] [--workers 2] [--parts commands push slope]
[--policies ...] [--foot-placement JSON --name NAME]

Policies: ``OpenLoopTrot`` → ``PIAttitudeController`` (the reference) → ``FootPlacementPI``, each
with SB3's ``predict``, on the same seeds (4000 on by default; docs/benchmarks.md says which seeds
chose what). Everything is measured from the simulator state in ``info``:

* **commands**: flat ground, each of :data:`COMMANDS` for :data:`COMMAND_DURATION` s. Over
  ``t ≥ stand + 2 s`` (after the trot has come up to speed): mean forward and lateral velocity
  along the commanded heading and mean yaw rate, against the command; RMS roll and pitch; the
  gait from MuJoCo's contacts (:func:`quadtrot_env.evaluation.gait_metrics`, whole gait cycles
  after the first half cycle of trot). Floor per episode: no fall, every component within
  ``max(10 % of the command, 0.05)``, RMS roll and pitch ≤ 2°, and the trot floors
  (:func:`benchmarks.common.meets_trot_floors`: every swing ≥ 30 mm, duty per foot in
  [0.40, 0.65], diagonal pairs in the same contact state ≥ 75 %, median stance slip ≤ 2 cm/s at
  the paper's 2 s period and ≤ 5 cm/s on faster trots).
* **push**: the paper's gait with 600 N × 0.1 s pushes every 2 s in a random horizontal
  direction (9 s). Floor: no fall.
* **slope**: ±10° at 0.3 m/s (9 s). Progress along the slope = mean horizontal forward velocity
  over ``t ≥ stand + 2 s`` divided by ``cos(slope)``. Floor: ≥ 80 % of the command, no fall.

Writes ``benchmarks/results/ladder.{json,md}``; ``--foot-placement JSON`` runs FootPlacementPI with
those :class:`~controllers.FootPlacementConfig` fields changed and writes
``benchmarks/results/archive/{NAME}.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from benchmarks.common import ARCHIVE, RESULTS, ladder_spec, machine, meets_trot_floors, write_results
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.episodes import (
    MAX_RMS_TILT_DEG,
    SETTLE,
    SLOPE_PROGRESS,
    TRACK_FLOOR,
    TRACK_FRACTION,
    Episode,
)
from quadtrot_env.benchmark.runner import run_episodes
from quadtrot_env.benchmark.suites import COMMAND_DURATION, COMMANDS, LADDER_PUSH, SLOPE_DEG, SLOPE_SPEED
from quadtrot_env.evaluation import Trajectory, max_stance_slip

POLICIES = dict(zip(("open_loop", "pi", "foot_placement"), policies.LADDER, strict=True))
"""The table's policy names and the ladder's (:mod:`quadtrot_env.benchmark.policies`)."""
TROT_KEYS = ("min_swing_lift_mm", "min_duty", "max_duty", "diagonal_agreement", "stance_slip_median_mps")

PARTS = {
    "commands": [
        {"forward_speed": c[0], "lateral_speed": c[1], "yaw_rate": c[2], "episode_duration": COMMAND_DURATION}
        for c in COMMANDS
    ],
    "push": [LADDER_PUSH],
    "slope": [{"slope_deg": s, "forward_speed": SLOPE_SPEED} for s in (SLOPE_DEG, -SLOPE_DEG)],
}


def ladder_episode(
    kwargs: dict[str, Any], policy: str, seed: int, key: str = "", changes: dict[str, Any] | None = None
) -> Episode:
    """One episode of ``policy`` (a key of :data:`POLICIES`) on a case, keeping its trajectory;
    ``changes``: FootPlacementConfig fields changed for the foot-placement policy."""
    spec = ladder_spec(policy, POLICIES[policy], changes)
    return Episode(key, spec, case_name(kwargs), "QuadTrot-v0", kwargs, seed, "survive", trajectory=True)


def episodes(
    parts: list[str], names: list[str], seeds: list[int], changes: dict[str, Any] | None = None
) -> list[Episode]:
    """Every (part, case, policy, seed) episode, keyed ``part|case|policy|seed``."""
    return [
        ladder_episode(kwargs, p, s, f"{part}|{i}|{p}|{s}", changes)
        for part in parts
        for i, kwargs in enumerate(PARTS[part])
        for p in names
        for s in seeds
    ]


def command_of(kwargs: dict[str, Any], metrics: dict[str, float]) -> np.ndarray:
    """The episode's command (vx, vy, ωz) as the env sets it: ``forward_speed`` or, without it, the
    gait's own speed (the record's ``command_speed_mps``)."""
    forward = kwargs.get("forward_speed", metrics["command_speed_mps"])
    return np.array([forward, kwargs.get("lateral_speed", 0.0), metrics["command_yaw_rate_radps"]])


def measures(kwargs: dict[str, Any], record: dict[str, Any]) -> dict[str, float]:
    """One episode's measures (see the module doc) from its runner record."""
    traj: Trajectory = record["trajectory"]
    m = record["metrics"]
    command = command_of(kwargs, m)
    late = traj.time >= traj.stand_duration + SETTLE
    if not late.any():
        late = np.zeros_like(late)
        late[-1] = True
    velocity = np.array(
        [traj.forward_velocity[late].mean(), traj.lateral_velocity[late].mean(), traj.yaw_rate[late].mean()]
    )
    roll, pitch = traj.rpy[late, 0], traj.rpy[late, 1]
    tolerance = np.maximum(TRACK_FRACTION * np.abs(command), TRACK_FLOOR)
    return {
        "fell": float(traj.fell or traj.physics_error),
        "duration_s": float(traj.time[-1]),
        "vx": float(velocity[0]),
        "vy": float(velocity[1]),
        "wz": float(velocity[2]),
        "worst_error_over_tolerance": float(np.max(np.abs(velocity - command) / tolerance)),
        "rms_roll_deg": float(np.sqrt(np.mean(roll**2))),
        "rms_pitch_deg": float(np.sqrt(np.mean(pitch**2))),
        "slope_progress": float(velocity[0] / math.cos(math.radians(kwargs.get("slope_deg", 0.0))) / command[0])
        if command[0]
        else 0.0,
        "max_slip_mps": max_stance_slip(traj.gait_period),
        "physics_error": float(traj.physics_error),
        **{k: m[k] for k in TROT_KEYS},
    }


def episode(kwargs: dict[str, Any], policy: str, seed: int) -> dict[str, float]:
    """One episode's measures, on its own (a check or a test)."""
    (record,) = run_episodes([ladder_episode(kwargs, policy, seed)], progress=False)
    return measures(kwargs, record)


def trots(m: dict[str, float]) -> bool:
    """The trot floors (:func:`benchmarks.common.meets_trot_floors`) of one episode."""
    return meets_trot_floors(m, m["max_slip_mps"])


def meets(part: str, m: dict[str, float]) -> bool:
    """The issue's floor for one episode of ``part``: on the commands also the trot floors."""
    if m["fell"]:
        return False
    if part == "commands":
        tracks = m["worst_error_over_tolerance"] <= 1.0
        return tracks and max(m["rms_roll_deg"], m["rms_pitch_deg"]) <= MAX_RMS_TILT_DEG and trots(m)
    if part == "slope":
        return m["slope_progress"] >= SLOPE_PROGRESS
    return True


def case_name(kwargs: dict[str, Any]) -> str:
    if "lateral_speed" in kwargs:
        return f"cmd ({kwargs['forward_speed']:g}, {kwargs['lateral_speed']:g}, {kwargs['yaw_rate']:g})"
    if "slope_deg" in kwargs:
        return f"slope {kwargs['slope_deg']:+g} deg at {SLOPE_SPEED} m/s"
    return "push 600 N x 0.1 s every 2 s"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=4000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--parts", nargs="+", choices=sorted(PARTS), default=list(PARTS))
    parser.add_argument("--policies", nargs="+", choices=sorted(POLICIES), default=list(POLICIES))
    parser.add_argument("--foot-placement", type=json.loads, default={}, help="FootPlacementConfig fields to change")
    parser.add_argument(
        "--name", default=None, help="archive the results as NAME (needed with --foot-placement; any seeds)"
    )
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1; got {args.seeds}")
    if args.foot_placement and not args.name:
        parser.error("--foot-placement needs --name (its results go to benchmarks/results/archive/NAME.*)")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    todo = episodes(args.parts, args.policies, seeds, args.foot_placement)
    records = run_episodes(todo, args.workers, "ladder")
    table: dict[str, dict[str, Any]] = {}
    for e, record in zip(todo, records, strict=True):
        part, _, p, _ = e.key.split("|")
        s, m = e.seed, measures(e.kwargs, record)
        row = table.setdefault(case_name(e.kwargs), {"part": part}).setdefault(p, {"episodes": []})
        row["episodes"].append({"seed": s, **m, "meets_floor": meets(part, m)})
    for row in table.values():
        for p in args.policies:
            eps = row[p]["episodes"]
            row[p]["meets_floor"] = f"{sum(e['meets_floor'] for e in eps)}/{len(eps)}"
            row[p]["falls"] = int(sum(e["fell"] for e in eps))
            row[p]["trot_floors_met"] = f"{sum(trots(e) for e in eps)}/{len(eps)}"
            row[p]["diagonal_agreement_min"] = float(np.min([e["diagonal_agreement"] for e in eps]))
            for k in (
                "vx",
                "vy",
                "wz",
                "rms_roll_deg",
                "rms_pitch_deg",
                "slope_progress",
                "worst_error_over_tolerance",
                *TROT_KEYS,
            ):
                row[p][f"{k}_mean"] = float(np.mean([e[k] for e in eps]))
    result = {"machine": machine(), "seeds": seeds, "policies": args.policies, "table": table}
    default_seeds = (args.seeds, args.first_seed) == (parser.get_default("seeds"), parser.get_default("first_seed"))
    variant = "" if default_seeds else f" --seeds {args.seeds} --first-seed {args.first_seed}"
    if args.foot_placement:
        result["foot_placement"] = args.foot_placement
        variant += f" --foot-placement '{json.dumps(args.foot_placement)}'"
    if args.name:
        variant += f" --name {args.name}"
    md = [
        "# Classical ladder: commands, pushes, slopes",
        "",
        f"`python -m benchmarks.bench_ladder{variant}`, seeds {seeds[0]}-{seeds[-1]}. Cell: episodes meeting "
        "the floor; in brackets the mean measure (commands: mean (vx, vy, ωz), the larger RMS tilt, episodes meeting "
        "the trot floors and the lowest share of time the diagonal pairs agree; slope: progress / command; push: falls).",
        "",
        "| case | " + " | ".join(args.policies) + " |",
        "|---|" + "---|" * len(args.policies),
    ]
    for name, row in table.items():
        cells = []
        for p in args.policies:
            r = row[p]
            if row["part"] == "commands":
                tilt = max(r["rms_roll_deg_mean"], r["rms_pitch_deg_mean"])
                extra = (
                    f"({r['vx_mean']:.2f}, {r['vy_mean']:.2f}, {r['wz_mean']:.2f}); tilt {tilt:.1f}°; "
                    f"trot {r['trot_floors_met']}, pairs ≥ {r['diagonal_agreement_min']:.2f}"
                )
            elif row["part"] == "slope":
                extra = f"progress {r['slope_progress_mean']:.2f}"
            else:
                extra = f"{r['falls']} falls"
            cells.append(f"{r['meets_floor']} [{extra}]")
        md.append(f"| {name} | " + " | ".join(cells) + " |")
    write_results(args.name or "ladder", result, md, ARCHIVE if args.name else RESULTS)


if __name__ == "__main__":
    main()
