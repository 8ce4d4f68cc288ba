"""Failure frontiers: for every policy and stress axis, the hardest level it still walks at.

Usage: python -m benchmarks.bench_frontier [--policies pi ...] [--axes push ...] [--seeds 20]
[--first-seed 3000] [--tol 0.0625] [--base-speed 0.3] [--workers N] [--resume] [--run DIR] [--quick]
[--json] [--out DIR]

**What it measures.** For each policy (the classical ladder :data:`LADDER` and each shipped PPO
agent under ``benchmarks/agents/ppo_residual_push/seed_*``) and each stress axis (:func:`axes`),
the *frontier*: the largest level of the axis at which at least :data:`PASS_FRACTION` (90 %) of
the seeds *pass*. An episode passes when the robot

* **survives**: no fall (tilt, height or trunk/thigh contact termination) and no physics error over
  the whole episode (the default 9 s: 1 s stand-up, 8 s of trot, a push every 2 s of trot on the
  push axis), and
* **tracks** the command within :data:`TRACKING_TOLERANCE` (20 %) (:func:`~quadtrot_env.benchmark.frontier.tracks`): the mean, over
  the trot (``t >= stand_duration``), of the base velocity along the commanded heading, divided by
  ``cos(slope)`` so that it is the progress along the slope's surface, is within 20 % of the
  commanded speed; on the yaw-rate axis also the mean yaw rate over the trot (the commanded rate
  plus the change of the unwrapped heading error over the trot, divided by its duration) is within
  20 % of the commanded yaw rate. Zero commands get an absolute floor (:data:`SPEED_FLOOR`,
  :data:`YAW_RATE_FLOOR`) instead of 20 % of nothing.

**Levels.** Each axis (:class:`Axis`) runs from its nominal level (fraction 0; the base command on
flat ground with nothing added) to its hardest level (fraction 1), limited by
``quadtrot_env.config.FIELD_BOUNDS`` read at run time (the speed and yaw-rate axes end at the
bounds themselves). Every level is one batch of ``--seeds`` robots on the native vector env
(robot ``i`` = the single env reset with seed ``first_seed + i``): the frontiers run as a suite of
the benchmark runner (:mod:`quadtrot_env.benchmark.runner`, ``batch=True``), the same code as the
frontiers of ``quadtrot benchmark --suite full`` on this script's seeds, tolerance and policies.

**Bisection** (:func:`~quadtrot_env.benchmark.frontier.bisect_frontier`, on the fraction of the axis): the nominal level must pass,
else the frontier is 0 ("fails at nominal"); if the hardest level passes the frontier is the
hardest level ("≥ hardest"); otherwise the interval [last pass, first fail] is halved until it is
narrower than ``--tol`` (a fraction of the axis; default 1/16) and the last passing level is the
frontier. Bisection assumes pass/fail is monotone in the level; it need not be (a level can fail
between two that pass), so every level tried, with its survival and pass fractions, is in the
JSON, and the frontier is "a largest passing level found", not a proof that all easier levels pass.

**Base command.** Every axis but the speed axis walks at :data:`BASE_SPEED` (0.3 m/s, a 0.67 s
trot period; ``--base-speed`` changes it). At the paper's 0.1 m/s (T0 = 2 s) the 20 % band is
±2 cm/s (40 N·s pushes take the PI's mean from 0.107 to 0.066 m/s there), and 8 s hold only four
gait cycles; at 0.3 m/s they hold twelve, the band is ±6 cm/s, and the open loop and the PI both track
it on flat ground (0.29 m/s), so their nominal levels pass and the axes separate them. The shipped
agents were trained at 0.1 m/s: 0.3 m/s is outside their training distribution, which the table
shows (at nominal one of the five walks 22 % fast).

The shipped agents run on their training env configuration minus its world knobs (so
``base_policy="pi"``, their actions being residuals on the PI inside the env), with each axis's
knobs, as in ``benchmarks/rl_vs_pi.py``. Seeds start at 3000: never used for tuning or training
(gait 100-109, robustness 0-19, rl_vs_pi 2000-2019, training 1-5 and 1000-1004).

Writes ``benchmarks/results/frontier.{json,md,png}``. Every finished level is appended to the run
folder's ``episodes.jsonl`` at once, and ``--resume`` continues a killed run from there (for the
same seeds, tolerance, axes and policies). The run folder is a run artifact, not a result: by
default ``runs/frontier/`` (gitignored) when writing to ``benchmarks/results``, else ``run/`` in the
``--out`` folder; ``--run DIR`` overrides both.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from benchmarks.common import RESULTS, machine, write_results
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.frontier import (
    BASE_SPEED,
    PASS_FRACTION,
    SPEED_FLOOR,
    TRACKING_TOLERANCE,
    YAW_RATE_FLOOR,
    Axis,
    axes,
    within,
)
from quadtrot_env.benchmark.runner import run_suite
from quadtrot_env.benchmark.suites import FrontierSpec, Suite

# --- how it is run -----------------------------------------------------------------------------

DEFAULT_SEEDS = 20
FIRST_SEED = 3000
"""Test seeds from here: never used for tuning, training or the other benchmarks."""
DEFAULT_TOL = 1.0 / 16.0
"""Bisection stops when [last pass, first fail] is narrower than this fraction of the axis."""
QUICK_SEEDS = 2
QUICK_TOL = 0.5
QUICK_EPISODE = 3.0
"""``--quick``: seeds, tolerance (fraction of the axis) and episode length (s) of the smoke run."""
AGENT_ROOT = Path(__file__).resolve().parent / "agents" / "ppo_residual_push"
RUN_FOLDER = Path(__file__).resolve().parents[1] / "runs" / "frontier"
"""The run folder of a run that writes to ``benchmarks/results`` (``runs/`` is gitignored)."""
RUN_NAME = "run"
"""The run folder's name inside any other ``--out`` folder."""
NAME = "frontier"

# --- policies ----------------------------------------------------------------------------------

LADDER = {"open_loop": "open-loop", "pi": "pi", "foot_placement": "foot-placement"}
"""The classical ladder, easiest first: the table's name → the benchmark's."""


def policy_names() -> list[str]:
    """Every policy the script knows: the ladder, then one per shipped agent."""
    return [*LADDER, *(f"ppo_{p.name}" for p in sorted(AGENT_ROOT.glob("seed_*")))]


def policy_spec(name: str) -> policies.PolicySpec:
    """The runner's spec of ``name``: a ladder controller, or a shipped agent on its training env's
    own settings (``base_policy="pi"``: its actions are residuals on the PI) under each axis's."""
    if name in LADDER:
        return policies.classical(LADDER[name], name=name)
    spec = policies.resolve(str(AGENT_ROOT / name.removeprefix("ppo_")))
    return policies.PolicySpec(name, spec.kind, spec.target, spec.path, spec.config)


def frontier_suite(args: argparse.Namespace) -> Suite:
    """The frontiers of ``args`` as a suite of the benchmark runner (no cells)."""
    seeds = tuple(range(args.first_seed, args.first_seed + args.seeds))
    spec = FrontierSpec(tuple(args.axes), seeds, tol=args.tol, base_speed=args.base_speed)
    return Suite(NAME, (), spec, episode_duration=QUICK_EPISODE if args.quick else None)


# --- output ------------------------------------------------------------------------------------


def cell(record: dict[str, Any]) -> str:
    """A table cell: the frontier with its unit, ``≥`` when the hardest level passed, ``fails at
    nominal`` when even the nominal level failed."""
    if record["status"] == "nominal_fails":
        return "fails at nominal"
    value = f"{record['level']:.3g} {record['unit']}"
    return f"≥ {value}" if record["status"] == "all_pass" else value


def failure(record: dict[str, Any], axis: Axis, base_speed: float) -> str:
    """Why the level just beyond the frontier failed: falls, or what the survivors did (speed, or
    yaw rate on the yaw axis, against the command); ``—`` when the hardest level passed."""
    beyond = [lv for lv in record["levels"] if not lv["passed"] and lv["fraction"] >= record["frontier"]]
    if record["status"] == "all_pass" or not beyond:
        return "—"
    lv = min(beyond, key=lambda x: x["fraction"])
    where = f"at {lv['level']:.3g} {axis.unit}"
    if lv["survival"] < PASS_FRACTION:
        return f"{where}: falls ({lv['survival']:.0%} survive)"
    speed = lv["level"] if axis.knob == "forward_speed" else base_speed
    if axis.knob == "yaw_rate" and not within(lv["mean_yaw_rate_radps"], lv["level"], YAW_RATE_FLOOR):
        return f"{where}: turns {lv['mean_yaw_rate_radps']:.2f} rad/s ({lv['pass_fraction']:.0%} track)"
    return f"{where}: {lv['mean_speed_mps']:.2f} m/s for {speed:.3g} ({lv['pass_fraction']:.0%} track)"


def markdown(
    frontiers: dict[str, dict[str, dict[str, Any]]], axis_defs: dict[str, Axis], args: argparse.Namespace, wall_s: float
) -> list[str]:
    names, found = list(axis_defs), list(frontiers)
    header = ["| policy | " + " | ".join(axis_defs[n].label for n in names) + " |", "|---|" + "---|" * len(names)]
    seeds = f"seeds {args.first_seed}-{args.first_seed + args.seeds - 1}"
    lines = [
        f"# Failure frontiers ({args.seeds} {seeds}, base command {args.base_speed:g} m/s)",
        "",
        f"Largest level at which ≥ {PASS_FRACTION:.0%} of the seeds survive the episode (no fall, no physics "
        f"error) and track the command within {TRACKING_TOLERANCE:.0%} (mean speed along the commanded heading, "
        "along the slope's surface; on the yaw-rate axis also the mean yaw rate), found by bisection to "
        f"{args.tol:g} of each axis. ≥ = the hardest level tried passed. Axis ranges (nominal → hardest): "
        + ", ".join(f"{a.label} {a.nominal:g} → {a.hardest:g} {a.unit}" for a in axis_defs.values())
        + ".",
        "",
        *header,
    ]
    lines += [f"| {p} | " + " | ".join(cell(frontiers[p][n]) for n in names) + " |" for p in found]
    lines += [
        "",
        "Why the first level beyond the frontier failed (falls: fewer than 90 % survive; otherwise the "
        "survivors' mean speed against the command, or their yaw rate on the yaw-rate axis, and the "
        "fraction that survived and tracked):",
        "",
        *header,
    ]
    lines += [
        f"| {p} | " + " | ".join(failure(frontiers[p][n], axis_defs[n], args.base_speed) for n in names) + " |"
        for p in found
    ]
    # the levels run: one per (policy, axis, fraction), the nominal one (fraction 0) once per policy
    runs = {
        (p, n if lv["fraction"] else None, lv["fraction"])
        for p in found
        for n in names
        for lv in frontiers[p][n]["levels"]
    }
    levels = len(runs)
    lines += [
        "",
        f"{levels} levels of {args.seeds} episodes; this invocation {wall_s / 60:.1f} min on "
        f"{args.workers} worker(s) (the nominal level is run once per policy). Every level tried, with its "
        "survival and pass fractions, is in `frontier.json`.",
        "",
        "![frontier](frontier.png)",
        "",
        "Produced by `python -m benchmarks.bench_frontier`.",
    ]
    return lines


def plot(frontiers: dict[str, dict[str, dict[str, Any]]], axis_defs: dict[str, Axis], path: Path) -> None:
    """Heat map: rows policies, columns axes, colour = frontier as a fraction of the axis, text = level."""
    names, found = list(axis_defs), list(frontiers)
    grid = np.full((len(found), len(names)), np.nan)
    fig, ax = plt.subplots(figsize=(1.1 * len(names) + 2.5, 0.5 * len(found) + 1.6))
    for i, p in enumerate(found):
        for j, n in enumerate(names):
            r = frontiers[p][n]
            grid[i, j] = r["frontier"]
            text = {"nominal_fails": "fails at\nnominal", "all_pass": f"≥ {r['level']:.3g}"}.get(
                r["status"], f"{r['level']:.3g}"
            )
            color = "white" if r["frontier"] < 0.5 else "black"
            ax.text(j, i, text, ha="center", va="center", fontsize=7, color=color)
    image = ax.imshow(grid, cmap="viridis", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(names)), [f"{axis_defs[n].label}\n({axis_defs[n].unit})" for n in names], fontsize=8)
    ax.set_yticks(range(len(found)), found, fontsize=8)
    fig.colorbar(image, ax=ax, label="frontier, fraction of the axis")
    ax.set_title(
        f"Failure frontiers: ≥ {PASS_FRACTION:.0%} of seeds survive and track within {TRACKING_TOLERANCE:.0%} "
        "(colour: fraction of the axis from nominal to hardest)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --- main --------------------------------------------------------------------------------------


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="+", default=None, help=f"default: all of {policy_names()}")
    parser.add_argument("--axes", nargs="+", default=None, choices=list(axes()), help="default: all")
    parser.add_argument("--seeds", type=int, default=None, help=f"episodes per level (default {DEFAULT_SEEDS})")
    parser.add_argument("--first-seed", type=int, default=FIRST_SEED)
    parser.add_argument(
        "--tol", type=float, default=None, help=f"bisection tolerance, fraction of an axis (default {DEFAULT_TOL:g})"
    )
    parser.add_argument(
        "--base-speed",
        type=float,
        default=BASE_SPEED,
        help=f"forward speed (m/s) of every axis but the speed axis (default {BASE_SPEED:g}; the paper's gait is 0.1)",
    )
    parser.add_argument("--workers", type=int, default=1, help="local processes running the levels (default 1)")
    parser.add_argument("--resume", action="store_true", help="continue the run in the run folder")
    parser.add_argument(
        "--run",
        type=Path,
        default=None,
        help=f"run folder (default {RUN_FOLDER.relative_to(RUN_FOLDER.parents[1])} for benchmarks/results, "
        f"else {RUN_NAME}/ in --out)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke run: {QUICK_SEEDS} seeds, tol {QUICK_TOL:g}, "
        f"{QUICK_EPISODE:g} s episodes, written to a temporary folder",
    )
    parser.add_argument("--json", action="store_true", help="print the result JSON (default: the markdown table)")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default benchmarks/results)")
    args = parser.parse_args(argv)
    known = policy_names()
    args.policies = args.policies or known
    bad = sorted(set(args.policies) - set(known))
    if bad:
        parser.error(f"unknown policies {bad}; known: {known}")
    args.axes = args.axes or list(axes())
    args.seeds = args.seeds or (QUICK_SEEDS if args.quick else DEFAULT_SEEDS)
    args.tol = args.tol or (QUICK_TOL if args.quick else DEFAULT_TOL)
    if args.out is None:
        args.out = Path(tempfile.gettempdir()) / "frontier_quick" if args.quick else RESULTS
    if args.run is None:
        args.run = Path(tempfile.mkdtemp(prefix="frontier_quick_run_")) if args.quick else default_run(args.out)
    return args


def default_run(out: Path) -> Path:
    """Where a run writing its results to ``out`` keeps its episodes: never among the results."""
    return RUN_FOLDER if out.resolve() == RESULTS.resolve() else out / RUN_NAME


def run(args: argparse.Namespace) -> dict[str, Any]:
    began = time.perf_counter()
    suite = frontier_suite(args)
    specs = [policy_spec(p) for p in args.policies]
    scores = run_suite(suite, specs, args.run, workers=args.workers, resume=args.resume, batch=True)
    frontiers = {p: scores[p]["frontiers"] for p in args.policies}
    axis_defs = {n: suite.frontier.axis(n) for n in args.axes}
    wall = time.perf_counter() - began
    result = {
        "benchmark": NAME,
        "machine": machine(),
        "settings": {
            "seeds": args.seeds,
            "first_seed": args.first_seed,
            "tol": args.tol,
            "base_speed": args.base_speed,
            "episode_duration": suite.episode_duration,
        },
        "tracking_tolerance": TRACKING_TOLERANCE,
        "pass_fraction": PASS_FRACTION,
        "speed_floor_mps": SPEED_FLOOR,
        "yaw_rate_floor": YAW_RATE_FLOOR,
        "axes": {n: a.definition() for n, a in axis_defs.items()},
        "policies": {p: {"kind": s.kind, "target": s.target} for p, s in zip(args.policies, specs, strict=True)},
        "workers": args.workers,
        "wall_seconds_last_invocation": wall,
        "frontiers": frontiers,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    plot(frontiers, axis_defs, args.out / f"{NAME}.png")
    md = markdown(frontiers, axis_defs, args, wall)
    with contextlib.redirect_stdout(sys.stdout if args.json else io.StringIO()):  # write_results prints the JSON
        write_results(NAME, result, md, out_dir=args.out)
    if not args.json:
        print("\n".join(md))
    return result


def main(argv: list[str] | None = None) -> dict[str, Any]:
    return run(parse_args(argv))


if __name__ == "__main__":
    main()
