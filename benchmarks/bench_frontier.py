"""Failure frontiers: for every policy and stress axis, the hardest level it still walks at.

Usage: python -m benchmarks.bench_frontier [--policies pi ...] [--axes push ...] [--seeds 20]
[--first-seed 3000] [--tol 0.0625] [--base-speed 0.3] [--resume] [--checkpoint PATH] [--quick] [--json]
[--out DIR]

**What it measures.** For each policy (the classical ladder :data:`LADDER` and each shipped PPO
agent under ``benchmarks/agents/ppo_residual_push/seed_*``) and each stress axis (:func:`axes`),
the *frontier*: the largest level of the axis at which at least :data:`PASS_FRACTION` (90 %) of
the seeds *pass*. An episode passes when the robot

* **survives**: no fall (tilt, height or trunk/thigh contact termination) and no physics error over
  the whole episode (the default 9 s: 1 s stand-up, 8 s of trot, a push every 2 s of trot on the
  push axis), and
* **tracks** the command within :data:`TRACKING_TOLERANCE` (20 %) (:func:`tracks`): the mean, over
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
(robot ``i`` = the single env reset with seed ``first_seed + i``).

**Bisection** (:func:`bisect_frontier`, on the fraction of the axis): the nominal level must pass,
else the frontier is 0 ("fails at nominal"); if the hardest level passes the frontier is the
hardest level ("≥ hardest"); otherwise the interval [last pass, first fail] is halved until it is
narrower than ``--tol`` (a fraction of the axis; default 1/16) and the last passing level is the
frontier. Bisection assumes pass/fail is monotone in the level; it need not be (a level can fail
between two that pass), so every level tried, with its survival and tracking fractions, is in the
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

Writes ``benchmarks/results/frontier.{json,md,png}``; every finished (policy, axis) frontier is
appended to a checkpoint as soon as it is found, and ``--resume`` skips those already there (for
the same seeds, tolerance and axis definition). The checkpoint is a run artifact, not a result: by
default ``runs/frontier/checkpoint.jsonl`` (gitignored) when writing to ``benchmarks/results``,
else ``checkpoint.jsonl`` in the ``--out`` folder; ``--checkpoint PATH`` overrides both.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import json
import math
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)
from benchmarks.common import RESULTS, machine, write_results
from controllers import FootPlacementPI, OpenLoopTrot, PIAttitudeController
from quadtrot_env.benchmark.frontier import (  # noqa: F401  (defined in the package, re-exported here)
    BASE_SPEED,
    MAX_IMU_LATENCY,
    MAX_PAYLOAD,
    MAX_PUSH_IMPULSE,
    MAX_SLOPE,
    MAX_TERRAIN,
    MIN_FRICTION,
    NOMINAL_FRICTION,
    PASS_FRACTION,
    PAYLOAD_OFFSET,
    PUSH_DURATION,
    PUSH_INTERVAL,
    SPEED_FLOOR,
    TRACKING_TOLERANCE,
    YAW_RATE_FLOOR,
    Axis,
    Bisection,
    along_slope,
    axes,
    bisect_frontier,
    mean_yaw_rate,
    tracks,
    within,
)
from quadtrot_env.config import FIELD_BOUNDS, SCENARIO_KNOBS  # noqa: F401  (FIELD_BOUNDS: tests read it here)
from quadtrot_env.evaluation import Policy, vector_episode
from quadtrot_env.vector import QuadTrotVectorEnv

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
RUN_CHECKPOINT = Path(__file__).resolve().parents[1] / "runs" / "frontier" / "checkpoint.jsonl"
"""The checkpoint of a run that writes to ``benchmarks/results`` (``runs/`` is gitignored)."""
CHECKPOINT_NAME = "checkpoint.jsonl"
"""The checkpoint's name inside any other ``--out`` folder."""
NAME = "frontier"

# --- policies ----------------------------------------------------------------------------------

LADDER: dict[str, Callable[[Any], Policy]] = {
    "open_loop": OpenLoopTrot,
    "pi": PIAttitudeController,
    "foot_placement": FootPlacementPI,
}
"""The classical ladder, easiest first: name → constructor taking the (vector) env."""


@dataclass(frozen=True)
class PolicySpec:
    """A policy to test: how to build it for an env, and the env kwargs it needs under the axis's."""

    name: str
    build: Callable[[Any], Policy]
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)


@functools.lru_cache(maxsize=8)
def _agent(path: str) -> Any:
    import torch

    from quadtrot_env.agents import load_agent

    torch.set_num_threads(1)  # a tiny MLP; the physics has the cores
    return load_agent(path)


def agent_spec(path: Path) -> PolicySpec:
    """A shipped agent: its training env kwargs minus the world knobs (so ``base_policy="pi"``)."""
    agent = _agent(str(path))
    base = {k: v for k, v in agent.env_kwargs.items() if k not in SCENARIO_KNOBS}
    return PolicySpec(f"ppo_{path.name}", lambda env: agent, base)


def policy_names() -> list[str]:
    """Every policy the script knows: the ladder, then one per shipped agent."""
    return [*LADDER, *(f"ppo_{p.name}" for p in sorted(AGENT_ROOT.glob("seed_*")))]


def policy_spec(name: str) -> PolicySpec:
    if name in LADDER:
        return PolicySpec(name, LADDER[name])
    return agent_spec(AGENT_ROOT / name.removeprefix("ppo_"))


# --- one level: a batch of seeds ---------------------------------------------------------------


@dataclass(frozen=True)
class Level:
    """One level tried: where on the axis, the fractions of seeds that survived and that survived
    and tracked (the pass fraction), the survivors' mean speed and yaw rate, when it was stopped
    (``stopped_s``: too many falls to pass, so ``survival`` is an upper bound; ``None``: ran to the
    end), whether it reused an earlier run (``cached``) and its run time."""

    fraction: float
    level: float
    survival: float
    tracking: float
    passed: bool
    mean_speed_mps: float
    mean_yaw_rate: float
    stopped_s: float | None
    cached: bool
    seconds: float


@dataclass(frozen=True)
class Batch:
    """Per robot of one batch: survived the episode, mean speed along the slope and mean yaw rate
    over the trot, and the batch's commands; ``stopped_s``: the time at which the batch was stopped
    because more robots had fallen than a passing level allows (``None``: it ran to the end)."""

    survived: np.ndarray
    speed: np.ndarray
    yaw_rate: np.ndarray
    command_speed: float
    command_yaw_rate: float
    stopped_s: float | None = None


def run_batch(
    spec: PolicySpec, kwargs: Mapping[str, Any], seeds: int, first_seed: int, max_falls: int | None = None
) -> Batch:
    """Robots ``first_seed ... first_seed + seeds - 1`` of one level, one episode each, in one vector
    env; stopped early once more than ``max_falls`` robots have fallen (the level has failed)."""
    env = QuadTrotVectorEnv(num_envs=seeds, **{**spec.env_kwargs, **kwargs})
    try:
        policy = spec.build(env)
        obs, _ = env.reset(seed=first_seed)
        survived = np.ones(seeds, dtype=bool)
        stopped: float | None = None
        rows: list[tuple[np.ndarray, ...]] = []
        for alive, info, terminated, truncated in vector_episode(env, policy, obs):
            rows.append((alive, info["time"], info["forward_velocity"], info["heading_error_deg"]))
            survived &= ~(alive & terminated)
            if max_falls is not None and (~survived).sum() > max_falls and (alive & ~(terminated | truncated)).any():
                stopped = float(np.max(info["time"]))
                break
        cfg = env.config
        speed, yaw = _trot_means(rows, cfg.stand_duration, cfg.yaw_rate, cfg.slope_deg)
        return Batch(survived, speed, yaw, float(env.gait.speed), float(cfg.yaw_rate), stopped)
    finally:
        env.close()


def _trot_means(
    rows: list[tuple[np.ndarray, ...]], stand: float, yaw_rate: float, slope_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per robot: mean speed along the slope and mean yaw rate over its trot (``t >= stand``) until
    its episode ended."""
    live, t, v, heading = (np.array([r[k] for r in rows]) for k in range(4))  # each (T, n)
    speed, yaw = np.full(live.shape[1], np.nan), np.full(live.shape[1], np.nan)
    for i in range(live.shape[1]):
        keep = live[:, i] & (t[:, i] >= stand - 1e-9)
        if keep.any():
            speed[i] = along_slope(float(v[keep, i].mean()), slope_deg)
            yaw[i] = mean_yaw_rate(t[keep, i], heading[keep, i], yaw_rate)
    return speed, yaw


def max_falls(seeds: int) -> int:
    """The most falls a passing level can have: more, and fewer than :data:`PASS_FRACTION` pass."""
    return math.floor(seeds * (1.0 - PASS_FRACTION) + 1e-9)


def evaluate_level(
    spec: PolicySpec,
    axis: Axis,
    fraction: float,
    settings: Settings,
    cache: dict[str, Batch],
) -> Level:
    """Run one level (or reuse ``cache``: the nominal level is one run for all axes) and judge it:
    it passes when ≥ :data:`PASS_FRACTION` of the seeds survive and track."""
    began = time.perf_counter()
    kwargs = {**settings.base_kwargs(), **axis.env_kwargs(fraction)}
    key = json.dumps([spec.name, kwargs], sort_keys=True)
    cached = key in cache
    if not cached:
        cache[key] = run_batch(spec, kwargs, settings.seeds, settings.first_seed, max_falls(settings.seeds))
    b = cache[key]
    check_yaw = axis.knob == "yaw_rate"
    ok = np.array(
        [
            bool(b.survived[i]) and tracks(b.speed[i], b.yaw_rate[i], b.command_speed, b.command_yaw_rate, check_yaw)
            for i in range(settings.seeds)
        ]
    )
    return Level(
        fraction=fraction,
        level=axis.level(fraction),
        survival=float(b.survived.mean()),
        tracking=float(ok.mean()),
        passed=bool(ok.mean() >= PASS_FRACTION - 1e-12),
        mean_speed_mps=_survivor_mean(b.speed, b.survived),
        mean_yaw_rate=_survivor_mean(b.yaw_rate, b.survived),
        stopped_s=b.stopped_s,
        cached=cached,
        seconds=time.perf_counter() - began,
    )


def _survivor_mean(values: np.ndarray, survived: np.ndarray) -> float:
    """Mean over the robots that survived (NaN if none did)."""
    kept = values[survived & np.isfinite(values)]
    return float(kept.mean()) if kept.size else math.nan


# --- one frontier, the checkpoint --------------------------------------------------------------


@dataclass(frozen=True)
class Settings:
    """What a frontier depends on besides the policy and the axis (part of the checkpoint key)."""

    seeds: int
    first_seed: int
    tol: float
    base_speed: float
    episode_duration: float | None

    def base_kwargs(self) -> dict[str, Any]:
        out: dict[str, Any] = {"forward_speed": self.base_speed}
        if self.episode_duration is not None:
            out["episode_duration"] = self.episode_duration
        return out

    def key(self, policy: str, axis: Axis) -> dict[str, Any]:
        return {
            "policy": policy,
            "axis": axis.definition(),
            **asdict(self),
            "tracking_tolerance": TRACKING_TOLERANCE,
            "pass_fraction": PASS_FRACTION,
        }


def find_frontier(
    spec: PolicySpec, axis: Axis, settings: Settings, on_level: Callable[[Level], None], cache: dict[str, Batch]
) -> dict[str, Any]:
    """Bisect ``axis`` for ``spec``; the record written to the checkpoint and the JSON."""
    levels: list[Level] = []

    def passes(fraction: float) -> bool:
        level = evaluate_level(spec, axis, fraction, settings, cache)
        levels.append(level)
        on_level(level)
        return level.passed

    result = bisect_frontier(passes, settings.tol)
    failed = [lv.level for lv in levels if not lv.passed and lv.fraction > result.frontier]
    return {
        "key": settings.key(spec.name, axis),
        "policy": spec.name,
        "axis": axis.name,
        "unit": axis.unit,
        "status": result.status,
        "frontier_fraction": result.frontier,
        "frontier_level": axis.level(result.frontier),
        "first_fail_level": min(failed, key=lambda x: abs(x - axis.nominal)) if failed else None,
        "levels": [asdict(lv) for lv in levels],
        "seconds": float(sum(lv.seconds for lv in levels)),
    }


def read_checkpoint(path: Path) -> list[dict[str, Any]]:
    """The records in ``path`` (a torn last line from an interrupted write is skipped)."""
    if not path.is_file():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def append_checkpoint(path: Path, record: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()


# --- output ------------------------------------------------------------------------------------


def cell(record: dict[str, Any]) -> str:
    """A table cell: the frontier with its unit, ``≥`` when the hardest level passed, ``fails at
    nominal`` when even the nominal level failed."""
    if record["status"] == "nominal_fails":
        return "fails at nominal"
    value = f"{record['frontier_level']:.3g} {record['unit']}"
    return f"≥ {value}" if record["status"] == "all_pass" else value


def failure(record: dict[str, Any], axis: Axis, base_speed: float) -> str:
    """Why the level just beyond the frontier failed: falls, or what the survivors did (speed, or
    yaw rate on the yaw axis, against the command); ``—`` when the hardest level passed."""
    beyond = [lv for lv in record["levels"] if not lv["passed"] and lv["fraction"] >= record["frontier_fraction"]]
    if record["status"] == "all_pass" or not beyond:
        return "—"
    lv = min(beyond, key=lambda x: x["fraction"])
    where = f"at {lv['level']:.3g} {axis.unit}"
    if lv["survival"] < PASS_FRACTION:
        bound = "≤ " if lv["stopped_s"] is not None else ""  # a stopped batch: more might have fallen
        return f"{where}: falls ({bound}{lv['survival']:.0%} survive)"
    speed = lv["level"] if axis.knob == "forward_speed" else base_speed
    if axis.knob == "yaw_rate" and not within(lv["mean_yaw_rate"], lv["level"], YAW_RATE_FLOOR):
        return f"{where}: turns {lv['mean_yaw_rate']:.2f} rad/s ({lv['tracking']:.0%} track)"
    return f"{where}: {lv['mean_speed_mps']:.2f} m/s for {speed:.3g} ({lv['tracking']:.0%} track)"


def markdown(
    records: dict[tuple[str, str], dict[str, Any]],
    policies: list[str],
    axis_defs: dict[str, Axis],
    settings: Settings,
    wall_s: float,
) -> list[str]:
    names = [a for a in axis_defs if any((p, a) in records for p in policies)]
    seeds = f"seeds {settings.first_seed}-{settings.first_seed + settings.seeds - 1}"
    lines = [
        f"# Failure frontiers ({settings.seeds} {seeds}, base command {settings.base_speed:g} m/s)",
        "",
        f"Largest level at which ≥ {PASS_FRACTION:.0%} of the seeds survive the episode (no fall, no physics "
        f"error) and track the command within {TRACKING_TOLERANCE:.0%} (mean speed along the commanded heading, "
        "along the slope's surface; on the yaw-rate axis also the mean yaw rate), found by bisection to "
        f"{settings.tol:g} of each axis. ≥ = the hardest level tried passed. Axis ranges (nominal → hardest): "
        + ", ".join(f"{a.label} {a.nominal:g} → {a.hardest:g} {a.unit}" for a in (axis_defs[n] for n in names))
        + ".",
        "",
        "| policy | " + " | ".join(axis_defs[n].label for n in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for p in policies:
        cells = [cell(records[(p, n)]) if (p, n) in records else "—" for n in names]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Why the first level beyond the frontier failed (falls: fewer than 90 % survive, ≤ where the batch was "
        "stopped once too many had fallen; otherwise the survivors' mean speed against the command, or "
        "their yaw rate on the yaw-rate axis, and the fraction that tracked):",
        "",
        "| policy | " + " | ".join(axis_defs[n].label for n in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for p in policies:
        cells = [
            failure(records[(p, n)], axis_defs[n], settings.base_speed) if (p, n) in records else "—" for n in names
        ]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    levels = sum(len(r["levels"]) for r in records.values())
    lines += [
        "",
        f"{levels} levels of {settings.seeds} episodes, {sum(r['seconds'] for r in records.values()) / 60:.1f} min "
        "of runs in all (the sum over levels; the nominal level is run once per policy). Every level tried, with "
        "its survival and tracking fractions, is in `frontier.json`.",
        "",
        "![frontier](frontier.png)",
        "",
        "Produced by `python -m benchmarks.bench_frontier`.",
    ]
    return lines


def plot(
    records: dict[tuple[str, str], dict[str, Any]], policies: list[str], axis_defs: dict[str, Axis], path: Path
) -> None:
    """Heat map: rows policies, columns axes, colour = frontier as a fraction of the axis, text = level."""
    names = [a for a in axis_defs if any((p, a) in records for p in policies)]
    grid = np.full((len(policies), len(names)), np.nan)
    fig, ax = plt.subplots(figsize=(1.1 * len(names) + 2.5, 0.5 * len(policies) + 1.6))
    for i, p in enumerate(policies):
        for j, n in enumerate(names):
            r = records.get((p, n))
            if r is None:
                continue
            grid[i, j] = r["frontier_fraction"]
            text = {"nominal_fails": "fails at\nnominal", "all_pass": f"≥ {r['frontier_level']:.3g}"}.get(
                r["status"], f"{r['frontier_level']:.3g}"
            )
            ax.text(
                j,
                i,
                text,
                ha="center",
                va="center",
                fontsize=7,
                color="white" if r["frontier_fraction"] < 0.5 else "black",
            )
    image = ax.imshow(grid, cmap="viridis", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(names)), [f"{axis_defs[n].label}\n({axis_defs[n].unit})" for n in names], fontsize=8)
    ax.set_yticks(range(len(policies)), policies, fontsize=8)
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
    parser.add_argument("--resume", action="store_true", help="skip (policy, axis) pairs in the checkpoint")
    parser.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help=f"resume checkpoint (default {RUN_CHECKPOINT.relative_to(RUN_CHECKPOINT.parents[2])} for "
        f"benchmarks/results, else {CHECKPOINT_NAME} in --out)",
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
    if args.checkpoint is None:
        args.checkpoint = default_checkpoint(args.out)
    return args


def default_checkpoint(out: Path) -> Path:
    """Where a run writing its results to ``out`` keeps its checkpoint: never among the results."""
    return RUN_CHECKPOINT if out.resolve() == RESULTS.resolve() else out / CHECKPOINT_NAME


def run(args: argparse.Namespace) -> dict[str, Any]:
    began = time.perf_counter()
    settings = Settings(args.seeds, args.first_seed, args.tol, args.base_speed, QUICK_EPISODE if args.quick else None)
    axis_defs = {n: a for n, a in axes(args.base_speed).items() if n in args.axes}
    checkpoint = args.checkpoint
    done = {json.dumps(r["key"], sort_keys=True): r for r in read_checkpoint(checkpoint)} if args.resume else {}
    records: dict[tuple[str, str], dict[str, Any]] = {}
    cache: dict[str, Batch] = {}
    pairs = [(p, a) for p in args.policies for a in axis_defs]
    bar = tqdm(pairs, desc=NAME, file=sys.stderr)
    for p, a in bar:
        key = json.dumps(settings.key(p, axis_defs[a]), sort_keys=True)
        if key in done:
            records[(p, a)] = done[key]
            continue
        spec = policy_spec(p)

        def show(level: Level, p: str = p, a: str = a) -> None:
            bar.set_postfix_str(f"{p} {a} {level.level:.3g}: {level.tracking:.0%} {'pass' if level.passed else 'fail'}")

        records[(p, a)] = find_frontier(spec, axis_defs[a], settings, show, cache)
        append_checkpoint(checkpoint, records[(p, a)])
    wall = time.perf_counter() - began
    result = {
        "benchmark": NAME,
        "machine": machine(),
        "settings": asdict(settings),
        "tracking_tolerance": TRACKING_TOLERANCE,
        "pass_fraction": PASS_FRACTION,
        "speed_floor_mps": SPEED_FLOOR,
        "yaw_rate_floor": YAW_RATE_FLOOR,
        "axes": {n: a.definition() for n, a in axis_defs.items()},
        "policies": {p: dict(policy_spec(p).env_kwargs) for p in args.policies},
        "wall_seconds_last_invocation": wall,
        "level_seconds_total": float(sum(r["seconds"] for r in records.values())),
        "frontiers": {p: {a: records[(p, a)] for a in axis_defs} for p in args.policies},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    plot(records, args.policies, axis_defs, args.out / f"{NAME}.png")
    md = markdown(records, args.policies, axis_defs, settings, wall)
    with contextlib.redirect_stdout(sys.stdout if args.json else io.StringIO()):  # write_results prints the JSON
        write_results(NAME, result, md, out_dir=args.out)
    if not args.json:
        print("\n".join(md))
    return result


def main(argv: list[str] | None = None) -> dict[str, Any]:
    return run(parse_args(argv))


if __name__ == "__main__":
    main()
