"""The joystick agents' floors against FootPlacementPI: trot floors at held commands and the
push-impulse frontier, both at the joystick's own cadence, with the tracking, fall and tilt floors
read from ``rl_statistics_joystick.json``.

Usage: python -m benchmarks.joystick_floors [--method ppo_joystick_pi] [--agent DIR] [--workers 2]
[--held-episodes 5] [--frontier-seeds 20] [--tol 0.0625] [--resume]

**Held commands.** Each of the ladder's six commands (:data:`COMMANDS`, as ``bench_ladder``) is
held for the whole episode on ``QuadTrotJoystick-v0`` (``held_command``): the gait keeps the
joystick's single period (0.45 s), the one the agents were trained at, where ``QuadTrot-v0`` would
pick each command's own cadence. Episodes are ``bench_gait``'s 9 s protocol (1 s stand-up, 8 s of
trot), flat ground, seeds :data:`HELD_SEEDS` onward; an episode trots when it meets every trot
floor of ``bench_gait`` (:func:`~quadtrot_env.evaluation.meets_trot_floors`). Every seed of the
method and the classical controllers run the same episodes.

**Push frontier.** The largest push impulse (N·s; 0.1 s pushes in a random horizontal direction,
one in every 2 s of trot) at which ≥ 90 % of :data:`FRONTIER_SEEDS` onward survive and track a held
0.3 m/s within 20 %, bisected to ``--tol`` of :data:`PUSH_AXIS` (0 → 120 N·s, twice
``bench_frontier``'s range, so that a frontier 1.25× FootPlacementPI's is inside it), the joystick
env and cadence for every policy; the tests are ``bench_frontier``'s
(:mod:`quadtrot_env.benchmark.frontier`).

**Floors** (issue "RL that earns its place"): the best agent of the method (highest mean
normalised score in ``rl_statistics_joystick.json``; ``--agent`` picks another) against
FootPlacementPI: tracking error ≥ 20 % lower on flat and hard, no more falls, RMS tilt at most 10 %
higher, every trot floor on ≥ 80 % of the held-command episodes, push frontier ≥ 1.25×.

Writes ``benchmarks/results/joystick_floors.{json,md}``; the episodes are appended to
``runs/joystick_floors/episodes.jsonl`` as each batch finishes and ``--resume`` reuses them.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import RESULTS, machine, write_results
from quadtrot_env import JOYSTICK_ENV_ID
from quadtrot_env.benchmark import policies as specs
from quadtrot_env.benchmark.episodes import Episode, passes
from quadtrot_env.benchmark.frontier import (
    BASE_SPEED,
    PASS_FRACTION,
    PUSH_DURATION,
    PUSH_INTERVAL,
    Axis,
    bisect_frontier,
)
from quadtrot_env.benchmark.runner import read_records, run_episodes
from quadtrot_env.benchmark.suites import COMMANDS

NAME = "joystick_floors"
AGENT_ROOT = Path(__file__).resolve().parent / "agents"
STATISTICS = RESULTS / "rl_statistics_joystick.json"
RUN_DIR = Path(__file__).resolve().parents[1] / "runs" / NAME
CONTROLLER = "foot-placement"
"""The controller the floors are against."""
DEFAULT_METHOD = "ppo_joystick_pi"
EPISODE_DURATION = 9.0
"""``bench_gait``'s protocol: 1 s stand-up and 8 s of trot."""
HELD_SEEDS = 9100
"""First seed of the held-command episodes (used by no tuning, training or other benchmark)."""
FRONTIER_SEEDS = 9200
"""First seed of the frontier episodes (likewise)."""
PUSH_AXIS = Axis(
    "push",
    "push",
    "N·s",
    "push_force",
    0.0,
    120.0,
    1.0 / PUSH_DURATION,
    {"push_duration": PUSH_DURATION, "push_interval": PUSH_INTERVAL},
)
FLOORS = {"tracking_reduction": 0.20, "tilt_increase": 0.10, "trot_fraction": 0.80, "frontier_ratio": 1.25}


def label(command: Sequence[float]) -> str:
    return "({:g}, {:g}, {:g})".format(*command)


# --- episodes -------------------------------------------------------------------------------------


def held_episodes(spec: specs.PolicySpec, n: int) -> list[Episode]:
    out = []
    for command in COMMANDS:
        kwargs = {"held_command": list(command), "episode_duration": EPISODE_DURATION}
        for seed in range(HELD_SEEDS, HELD_SEEDS + n):
            key = f"{spec.target}|held {label(command)}|{seed}"
            out.append(Episode(key, spec, f"held {label(command)}", JOYSTICK_ENV_ID, kwargs, seed, "trot"))
    return out


def level_episodes(spec: specs.PolicySpec, fraction: float, n: int) -> list[Episode]:
    kwargs = {
        "held_command": [BASE_SPEED, 0.0, 0.0],
        "episode_duration": EPISODE_DURATION,
        **PUSH_AXIS.env_kwargs(fraction),
    }
    cell = f"push {fraction!r}"
    return [
        Episode(f"{spec.target}|{cell}|{seed}", spec, cell, JOYSTICK_ENV_ID, kwargs, seed, "frontier")
        for seed in range(FRONTIER_SEEDS, FRONTIER_SEEDS + n)
    ]


class Records:
    """The finished episodes' metrics by key, appended to ``path`` batch by batch (``--resume``)."""

    def __init__(self, path: Path, resume: bool, workers: int) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not resume:
            path.write_text("")
        self.path, self.workers = path, workers
        self.done = {k: r["metrics"] for k, r in read_records(path).items()}

    def metrics(self, episodes: list[Episode], desc: str) -> list[dict[str, float]]:
        pending = [e for e in episodes if e.key not in self.done]
        if pending:
            records = run_episodes(pending, self.workers, desc=desc)
            with self.path.open("a") as sink:
                for r in records:
                    sink.write(json.dumps({"key": r["key"], "metrics": r["metrics"]}) + "\n")
                    self.done[r["key"]] = r["metrics"]
        return [self.done[e.key] for e in episodes]


# --- the two measurements ---------------------------------------------------------------------------


def held_trots(records: Records, spec: specs.PolicySpec, n: int) -> dict[str, Any]:
    """Per command and over all: episodes meeting every trot floor, and falls."""
    metrics = records.metrics(held_episodes(spec, n), f"held {spec.name}")
    per: dict[str, Any] = {}
    for i, command in enumerate(COMMANDS):
        ms = metrics[i * n : (i + 1) * n]
        per[label(command)] = {
            "trots": int(sum(m["trots"] for m in ms)),
            "falls": int(sum(m["fell"] or m["physics_error"] for m in ms)),
            "episodes": n,
            "min_swing_lift_mm": float(np.min([m["min_swing_lift_mm"] for m in ms])),
            "diagonal_agreement": float(np.mean([m["diagonal_agreement"] for m in ms])),
        }
    trots = sum(c["trots"] for c in per.values())
    return {
        "per_command": per,
        "trots": trots,
        "episodes": n * len(COMMANDS),
        "trot_fraction": trots / (n * len(COMMANDS)),
    }


def push_frontier(records: Records, spec: specs.PolicySpec, n: int, tol: float) -> dict[str, Any]:
    """The bisected push frontier (N·s) and every level tried."""
    levels: list[dict[str, Any]] = []

    def level_passes(fraction: float) -> bool:
        ms = records.metrics(level_episodes(spec, fraction, n), f"push {spec.name} {PUSH_AXIS.level(fraction):.1f} N·s")
        ok = [passes("frontier", m) for m in ms]
        survived = [not (m["fell"] or m["physics_error"]) for m in ms]
        levels.append(
            {"impulse_Ns": PUSH_AXIS.level(fraction), "survival": float(np.mean(survived)), "pass": float(np.mean(ok))}
        )
        return bool(np.mean(ok) >= PASS_FRACTION - 1e-12)

    b = bisect_frontier(level_passes, tol)
    return {"frontier_Ns": PUSH_AXIS.level(b.frontier), "status": b.status, "levels": levels}


# --- floors -----------------------------------------------------------------------------------------


def best_agent(statistics: dict[str, Any], method: str) -> str:
    """The seed folder name of the method's best training seed (highest mean normalised score)."""
    scores = statistics["methods"][method]["scores"]
    return statistics["methods_from"][method][int(np.argmax(scores))]


def _check(floor: str, agent: float, controller: float, value: float, passed: bool) -> dict[str, Any]:
    return {"floor": floor, "agent": agent, "controller": controller, "value": value, "passed": bool(passed)}


def floor_checks(
    statistics: dict[str, Any], method: str, agent: str, held: dict[str, Any], frontier: dict[str, Any]
) -> list[dict[str, Any]]:
    """Each floor: the agent's (seed folder ``agent`` of ``method``) measure, the controller's, the
    compared value and whether it passes."""
    run = statistics["methods"][method]["per_run"][statistics["methods_from"][method].index(agent)]
    fp = statistics["methods"][CONTROLLER]
    out = []
    for task in statistics["tasks"]:
        a, c = run["raw_per_task"][task], fp["raw_per_task"][task]
        out.append(
            _check(f"tracking error, {task}: ≥ 20 % lower", a, c, 1 - a / c, 1 - a / c >= FLOORS["tracking_reduction"])
        )
    for task in statistics["tasks"]:
        a, c = run["rms_tilt_deg_per_task"][task], fp["rms_tilt_deg_per_task"][task]
        out.append(
            _check(f"RMS tilt, {task}: ≤ 10 % higher (deg)", a, c, a / c - 1, a / c - 1 <= FLOORS["tilt_increase"])
        )
    a, c = run["falls"] / run["episodes"], fp["falls"] / fp["episodes"]
    out.append(_check("falls: no more (fraction of episodes)", a, c, a - c, a <= c))
    a, c = held[agent]["trot_fraction"], held[CONTROLLER]["trot_fraction"]
    out.append(_check("held commands: every trot floor on ≥ 80 %", a, c, a, a >= FLOORS["trot_fraction"]))
    a, c = frontier[agent]["frontier_Ns"], frontier[CONTROLLER]["frontier_Ns"]
    ratio = a / c if c > 0 else float("inf")
    out.append(_check("push frontier: ≥ 1.25× (N·s)", a, c, ratio, ratio >= FLOORS["frontier_ratio"]))
    return out


# --- the report -------------------------------------------------------------------------------------


def markdown(result: dict[str, Any]) -> list[str]:
    agent, held, frontier = result["agent"], result["held_commands"], result["push_frontier"]
    lines = [
        f"# Joystick floors: {result['method']} ({agent}) against FootPlacementPI",
        "",
        f"`QuadTrotJoystick-v0` at its single trot period ({result['gait_period_s']:g} s). Held commands: "
        f"{result['held_episodes']} episodes per command (seeds {HELD_SEEDS}-{HELD_SEEDS + result['held_episodes'] - 1}, "
        f"{EPISODE_DURATION:g} s, flat). Push frontier: held {BASE_SPEED:g} m/s, {result['frontier_seeds']} seeds "
        f"({FRONTIER_SEEDS}-{FRONTIER_SEEDS + result['frontier_seeds'] - 1}), ≥ {PASS_FRACTION:.0%} survive and track "
        f"within 20 %. Tracking, tilt and falls: `{STATISTICS.name}` (its held-out seeds "
        f"{result['statistics_seeds'][0]}-{result['statistics_seeds'][1]}).",
        "",
        "| floor | agent | FootPlacementPI | value | passed |",
        "|---|---|---|---|---|",
    ]
    for c in result["floors"]:
        lines.append(
            f"| {c['floor']} | {c['agent']:.3f} | {c['controller']:.3f} | {c['value']:+.3f} | {'yes' if c['passed'] else 'no'} |"
        )
    names = list(held)
    lines += ["", "Episodes meeting every trot floor per held command (falls in brackets):", ""]
    lines += ["| command (vx, vy, ωz) | " + " | ".join(names) + " |", "|---" * (1 + len(names)) + "|"]
    for command in map(label, COMMANDS):
        cells = []
        for n in names:
            c = held[n]["per_command"][command]
            cells.append(f"{c['trots']}/{c['episodes']}" + (f" ({c['falls']})" if c["falls"] else ""))
        lines.append(f"| {command} | " + " | ".join(cells) + " |")
    lines.append("| all | " + " | ".join(f"{100 * held[n]['trot_fraction']:.0f} %" for n in names) + " |")
    lines += ["", "| policy | push frontier (N·s) | levels tried: impulse → pass fraction |", "|---|---|---|"]
    for n, f in frontier.items():
        tried = ", ".join(f"{lv['impulse_Ns']:.1f} → {lv['pass']:.2f}" for lv in f["levels"])
        lines.append(f"| {n} | {'≥ ' if f['status'] == 'all_pass' else ''}{f['frontier_Ns']:.1f} | {tried} |")
    lines += ["", "Command: `python -m benchmarks.joystick_floors`", ""]
    return lines


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", default=DEFAULT_METHOD, help="a method of rl_statistics_joystick.json")
    parser.add_argument("--agent", help="a seed folder of the method (default: its best seed)")
    parser.add_argument("--held-episodes", type=int, default=5, help="episodes per held command")
    parser.add_argument("--frontier-seeds", type=int, default=20)
    parser.add_argument("--tol", type=float, default=0.0625, help="bisection tolerance (fraction of the axis)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--statistics", type=Path, default=STATISTICS)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--run-dir", type=Path, default=RUN_DIR, help="where the episodes are kept")
    parser.add_argument("--resume", action="store_true", help="reuse the episodes in --run-dir")
    args = parser.parse_args(argv)
    if args.held_episodes < 1 or args.frontier_seeds < 1:
        parser.error(
            f"--held-episodes and --frontier-seeds must be >= 1; got {args.held_episodes}, {args.frontier_seeds}"
        )
    if not args.statistics.is_file():
        parser.error(
            f"--statistics {args.statistics}: missing; run python -m benchmarks.rl_statistics --env-id {JOYSTICK_ENV_ID}"
        )
    return args


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    import gymnasium as gym

    args = parse_args(argv)
    statistics = json.loads(args.statistics.read_text())
    if args.method not in statistics.get("methods_from", {}):
        raise SystemExit(
            f"--method {args.method!r}: not in {args.statistics}; there: {sorted(statistics.get('methods_from', {}))}"
        )
    agent = args.agent or best_agent(statistics, args.method)
    folder = AGENT_ROOT / args.method / agent
    if agent not in statistics["methods_from"][args.method] or not folder.is_dir():
        raise SystemExit(f"--agent {agent!r}: not a seed of {args.method} in {args.statistics} and {AGENT_ROOT}")
    records = Records(args.run_dir / "episodes.jsonl", args.resume, args.workers)
    seeds = sorted(p for p in (AGENT_ROOT / args.method).glob("seed_*") if p.is_dir())
    held_specs = {CONTROLLER: specs.resolve(CONTROLLER), "pi": specs.resolve("pi")}
    held_specs |= {p.name: specs.resolve(str(p)) for p in seeds}
    held = {name: held_trots(records, spec, args.held_episodes) for name, spec in held_specs.items()}
    frontier = {
        name: push_frontier(records, held_specs[name], args.frontier_seeds, args.tol) for name in (CONTROLLER, agent)
    }
    result = {
        "env_id": JOYSTICK_ENV_ID,
        "method": args.method,
        "agent": agent,
        "gait_period_s": gym.make(JOYSTICK_ENV_ID).unwrapped.config.gait_period,
        "held_episodes": args.held_episodes,
        "frontier_seeds": args.frontier_seeds,
        "tol": args.tol,
        "statistics_seeds": statistics["held_out_seeds"],
        "floors": floor_checks(statistics, args.method, agent, held, frontier),
        "held_commands": held,
        "push_frontier": frontier,
        "machine": machine(),
    }
    write_results(NAME, result, markdown(result), args.out)
    return result


if __name__ == "__main__":
    main()
