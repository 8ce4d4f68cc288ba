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
one in every 2 s of trot) at which ≥ 90 % of the seeds from :data:`FRONTIER_SEEDS` survive and
track a held 0.3 m/s within 20 %, bisected to ``--tol`` of the push axis, here 0 →
:data:`MAX_PUSH_IMPULSE` N·s, on the joystick env and cadence for both policies: a frontier of
``quadtrot benchmark``'s runner (:class:`~quadtrot_env.benchmark.suites.FrontierSpec`).

**Floors** (issue "RL that earns its place"): the best agent of the method (highest mean
normalised score in ``rl_statistics_joystick.json``; ``--agent`` picks another) against
FootPlacementPI: tracking error ≥ 20 % lower on flat and hard, no more falls, RMS tilt at most 10 %
higher, every trot floor on ≥ 80 % of the held-command episodes, push frontier ≥ 1.25×.

Both are suites of the benchmark runner (:func:`~quadtrot_env.benchmark.runner.run_suite`), run in
``runs/joystick_floors/{held,frontier}/``: every episode is kept as it finishes and ``--resume``
continues a run that stopped. Writes ``benchmarks/results/joystick_floors.{json,md}``.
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
from quadtrot_env.benchmark.frontier import BASE_SPEED, PASS_FRACTION
from quadtrot_env.benchmark.runner import run_suite
from quadtrot_env.benchmark.suites import COMMANDS, Cell, FrontierSpec, Suite
from quadtrot_env.joystick import CommandSampler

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
MAX_PUSH_IMPULSE = 120.0
"""Hardest push of the frontier here (N·s): twice ``bench_frontier``'s, so that 1.25× a frontier
found there is inside the axis."""
FLOORS = {"tracking_reduction": 0.20, "tilt_increase": 0.10, "trot_fraction": 0.80, "frontier_ratio": 1.25}


def label(command: Sequence[float]) -> str:
    return "({:g}, {:g}, {:g})".format(*command)


# --- the two suites -------------------------------------------------------------------------------


def held_suite(episodes: int) -> Suite:
    """The ladder's six commands, each held for a whole episode on the joystick, ``episodes`` seeds each."""
    seeds = tuple(range(HELD_SEEDS, HELD_SEEDS + episodes))
    cells = tuple(
        Cell(f"held {label(c)}", f"held {label(c)}", "held", JOYSTICK_ENV_ID, {"held_command": list(c)}, seeds, "trot")
        for c in COMMANDS
    )
    return Suite(f"{NAME}_held", cells, episode_duration=EPISODE_DURATION)


def frontier_suite(seeds: int, tol: float) -> Suite:
    """The push axis (to :data:`MAX_PUSH_IMPULSE`) at a held :data:`BASE_SPEED` on the joystick."""
    frontier = FrontierSpec(
        ("push",),
        tuple(range(FRONTIER_SEEDS, FRONTIER_SEEDS + seeds)),
        tol,
        BASE_SPEED,
        JOYSTICK_ENV_ID,
        {"push": MAX_PUSH_IMPULSE},
    )
    return Suite(f"{NAME}_frontier", (), frontier, episode_duration=EPISODE_DURATION)


def held_trots(scores: dict[str, Any]) -> dict[str, Any]:
    """One policy's held-command cells: per command and over all, episodes meeting every trot floor."""
    per = {
        label(c): {k: scores["cells"][f"held {label(c)}"][k] for k in ("trots", "falls", "episodes")} for c in COMMANDS
    }
    trots, n = sum(c["trots"] for c in per.values()), sum(c["episodes"] for c in per.values())
    return {"per_command": per, "trots": trots, "episodes": n, "trot_fraction": trots / n}


def push_frontier(scores: dict[str, Any]) -> dict[str, Any]:
    f = scores["frontiers"]["push"]
    levels = [
        {"impulse_Ns": lv["level"], "survival": lv["survival"], "pass": lv["pass_fraction"]} for lv in f["levels"]
    ]
    return {"frontier_Ns": f["level"], "status": f["status"], "levels": levels}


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
    lines += ["", "| policy | push frontier (N·s) | levels tried: impulse → survive / pass fraction |", "|---|---|---|"]
    for n, f in frontier.items():
        tried = ", ".join(f"{lv['impulse_Ns']:.1f} → {lv['survival']:.2f} / {lv['pass']:.2f}" for lv in f["levels"])
        lines.append(f"| {n} | {'≥ ' if f['status'] == 'all_pass' else ''}{f['frontier_Ns']:.1f} | {tried} |")
    lines += ["", f"Command: `{result.get('command', 'python -m benchmarks.joystick_floors')}`", ""]
    return lines


def readme_summary(result: dict[str, Any]) -> str:
    """The README's sentence of a result: each floor's measure against FootPlacementPI's, met or not."""
    f = {c["floor"].split(":")[0]: c for c in result["floors"]}

    def mark(c: dict[str, Any]) -> str:
        return "met" if c["passed"] else "**not met**"

    track = [f[k] for k in f if k.startswith("tracking error")]
    tilt = [f[k] for k in f if k.startswith("RMS tilt")]
    held, push, falls = f["held commands"], f["push frontier"], f["falls"]
    return (
        f"**Floors of its best seed ({result['agent']}) against FootPlacementPI** "
        f"([joystick_floors.md](benchmarks/results/joystick_floors.md), `python -m benchmarks.joystick_floors`): "
        "tracking error "
        + ", ".join(
            f"{100 * c['value']:.1f} % lower {c['floor'].split(',')[1].split(':')[0].strip()} ({mark(c)})"
            for c in track
        )
        + " (floor 20 %); RMS tilt "
        + ", ".join(f"{c['agent']:.2f}° against {c['controller']:.2f}° ({mark(c)})" for c in tilt)
        + "; "
        f"falls {100 * falls['agent']:.0f} % against {100 * falls['controller']:.0f} % ({mark(falls)}); "
        f"every trot floor on {100 * held['agent']:.0f} % of the ladder's six commands held at the joystick cadence "
        f"(FootPlacementPI {100 * held['controller']:.0f} %; floor 80 %: {mark(held)}); push frontier "
        f"{push['agent']:.1f} N·s against {push['controller']:.1f} (×{push['value']:.2f}; floor 1.25×: {mark(push)})."
    )


RESULT_OPTIONS = ("method", "agent", "held_episodes", "frontier_seeds", "tol")
"""The options that change the result (the others say where files go and how fast it runs)."""


def command_line(args: argparse.Namespace) -> str:
    """The command that gives this result: the script with each result option not at its default."""
    defaults = vars(build_parser().parse_args([]))
    given = [
        f"--{name.replace('_', '-')} {getattr(args, name)}"
        for name in RESULT_OPTIONS
        if getattr(args, name) != defaults[name]
    ]
    return " ".join(["python -m benchmarks.joystick_floors", *given])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", default=DEFAULT_METHOD, help="a method of rl_statistics_joystick.json")
    parser.add_argument("--agent", help="a seed folder of the method (default: its best seed)")
    parser.add_argument("--held-episodes", type=int, default=5, help="episodes per held command")
    parser.add_argument("--frontier-seeds", type=int, default=20)
    parser.add_argument("--tol", type=float, default=0.0625, help="bisection tolerance (fraction of the axis)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--statistics", type=Path, default=STATISTICS)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--run-dir", type=Path, default=RUN_DIR, help="where the episodes are kept (held/, frontier/)")
    parser.add_argument("--resume", action="store_true", help="continue the run in --run-dir")
    return parser


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = build_parser()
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
    seeds = sorted(p for p in (AGENT_ROOT / args.method).glob("seed_*") if p.is_dir())
    held_specs = [specs.resolve(CONTROLLER), specs.resolve("pi"), *(specs.resolve(str(p)) for p in seeds)]
    by_name = {spec.name: spec for spec in held_specs}
    run = {"workers": args.workers, "resume": args.resume}
    held_scores = run_suite(held_suite(args.held_episodes), held_specs, args.run_dir / "held", **run)
    held = {name: held_trots(s) for name, s in held_scores.items()}
    pushed = [by_name[CONTROLLER], by_name[agent]]
    frontier_scores = run_suite(frontier_suite(args.frontier_seeds, args.tol), pushed, args.run_dir / "frontier", **run)
    frontier = {name: push_frontier(s) for name, s in frontier_scores.items()}
    result = {
        "env_id": JOYSTICK_ENV_ID,
        "method": args.method,
        "agent": agent,
        "gait_period_s": CommandSampler().period(),  # the joystick's single trot period
        "held_episodes": args.held_episodes,
        "frontier_seeds": args.frontier_seeds,
        "tol": args.tol,
        "statistics_seeds": statistics["held_out_seeds"],
        "command": command_line(args),
        "floors": floor_checks(statistics, args.method, agent, held, frontier),
        "held_commands": held,
        "push_frontier": frontier,
        "machine": machine(),
    }
    write_results(NAME, result, markdown(result), args.out)
    return result


if __name__ == "__main__":
    main()
