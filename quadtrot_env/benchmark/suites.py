"""The benchmark suites: which cells (a world, a command, a floor) on which held-out seeds.

Version ``v1``. Seeds start at 8000, used by nothing else in the project (tuning: 0-1, 10-19,
5000-6159, 20000-20959; training 1-5 and its evaluation 1000-1004; the other benchmarks 0-19,
100-109, 2000-2019, 3000-3019, 4000-4009, 7000-7159, 12000-12479, 24000-24049, 30000-30959,
50000-50959: ``docs/benchmarks.md``). A change to a cell or a seed is a new version.

* ``quick``: the paper protocol (flat, 0.1 m/s, 9 s), the ladder's six commands (10 s each) and
  the joystick on flat ground (20 s): minutes.
* ``standard``: plus the stress cells: 600 N pushes, ±10° slopes, low friction, rough ground, IMU
  noise and latency, payload, domain randomisation, the joystick under pushes + randomisation.
* ``full``: plus the failure frontiers (:mod:`quadtrot_env.benchmark.frontier`), bisected on
  their own seeds.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from quadtrot_env.benchmark.frontier import BASE_SPEED, Axis, axes
from quadtrot_env.config import SCENARIOS

VERSION = "v1"
SUITE_NAMES = ("quick", "standard", "full")
ENV = "QuadTrot-v0"
JOYSTICK = "QuadTrotJoystick-v0"

FLOORS = ("trot", "command", "survive", "slope", "frontier")
"""Per-episode floors a cell can judge by (:func:`quadtrot_env.benchmark.episodes.passes`):
``trot`` the trot floors; ``command`` the ladder's tracking floor (every velocity component within
``max(10 %, 0.05)`` of the command after 2 s of trot, RMS roll and pitch ≤ 2°); ``survive`` no fall
or physics error; ``slope`` progress along the slope ≥ 80 % of the command; ``frontier`` survive
and track within 20 % (the frontier's test)."""

PAPER_SEEDS = tuple(range(8000, 8010))
CELL_SEEDS = tuple(range(8000, 8005))
STRESS_SEEDS = tuple(range(8000, 8010))
FRONTIER_SEEDS = tuple(range(8100, 8110))
FRONTIER_TOL = 1.0 / 8.0
"""Frontier bisection stops when [last pass, first fail] is at most this fraction of the axis."""

COMMANDS = ((1.0, 0.0, 0.0), (0.5, 0.3, 0.0), (0.0, 0.0, 1.0), (-0.3, 0.0, 0.0), (0.6, 0.0, 0.6), (0.1, 0.0, 0.0))
"""The ladder's commands (vx m/s, vy m/s, ωz rad/s), as ``benchmarks/bench_ladder.py``."""
COMMAND_DURATION = 10.0
LADDER_PUSH = {"push_force": 600.0, "push_duration": 0.1, "push_interval": 2.0}
SLOPE_DEG, SLOPE_SPEED = 10.0, 0.3


@dataclass(frozen=True)
class Cell:
    """One cell: ``env_id`` made with ``kwargs``, an episode per seed, judged by ``floor``.
    ``trace``: the first seed's episode keeps its time series for the report's plots."""

    name: str
    label: str
    group: str
    env_id: str
    kwargs: Mapping[str, Any]
    seeds: tuple[int, ...]
    floor: str
    trace: bool = False

    def __post_init__(self) -> None:
        if self.floor not in FLOORS:
            raise ValueError(f"floor must be one of {FLOORS}; got {self.floor!r}")
        if not self.seeds:
            raise ValueError(f"cell {self.name!r} needs at least one seed")

    def definition(self) -> dict[str, Any]:
        return {**asdict(self), "kwargs": dict(self.kwargs), "seeds": list(self.seeds)}


@dataclass(frozen=True)
class FrontierSpec:
    """Frontiers: these axes bisected to ``tol`` on ``seeds`` at ``base_speed`` on ``env_id`` (the
    ``full`` suite's: ``QuadTrot-v0``; on the joystick the base command is held, at the joystick's
    cadence); ``hardest`` moves an axis's hardest level (axis name → level in its unit)."""

    axes: tuple[str, ...]
    seeds: tuple[int, ...]
    tol: float = FRONTIER_TOL
    base_speed: float = BASE_SPEED
    env_id: str = ENV
    hardest: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.env_id not in (ENV, JOYSTICK):
            raise ValueError(f"frontier env_id must be {ENV!r} or {JOYSTICK!r}; got {self.env_id!r}")
        unknown = sorted(set(self.hardest) - set(self.axes))
        if unknown:
            raise ValueError(f"hardest names axes {unknown} that are not among {list(self.axes)}")

    def axis(self, name: str) -> Axis:
        """Axis ``name`` at this base speed, with its ``hardest`` level if moved."""
        a = axes(self.base_speed)[name]
        return replace(a, hardest=float(self.hardest[name])) if name in self.hardest else a

    def base_kwargs(self) -> dict[str, Any]:
        """The base command as the env takes it."""
        if self.env_id == JOYSTICK:
            return {"held_command": [self.base_speed, 0.0, 0.0]}
        return {"forward_speed": self.base_speed}

    def definition(self) -> dict[str, Any]:
        out = {
            "axes": {name: self.axis(name).definition() for name in self.axes},
            "seeds": list(self.seeds),
            "tol": self.tol,
            "base_speed": self.base_speed,
        }
        if self.env_id != ENV:  # the v1 suites' fingerprints (and their shipped references) stay
            out["env_id"] = self.env_id
        return out


@dataclass(frozen=True)
class Suite:
    """A named, versioned set of cells (and frontiers). ``episode_duration`` (s) shortens every
    episode, for smoke tests; such a run is not comparable with the shipped references."""

    name: str
    cells: tuple[Cell, ...]
    frontier: FrontierSpec | None = None
    version: str = VERSION
    episode_duration: float | None = None

    def __post_init__(self) -> None:
        names = [c.name for c in self.cells]
        if len(set(names)) != len(names):
            raise ValueError(f"cell names must be unique; got {names}")
        if self.episode_duration is not None and not self.episode_duration > 0:
            raise ValueError(f"episode_duration must be > 0 s; got {self.episode_duration!r}")

    def shortened(self, episode_duration: float | None) -> Suite:
        """This suite with every episode ``episode_duration`` s long (``None``: as defined)."""
        return replace(self, episode_duration=episode_duration)

    def cell_kwargs(self, cell: Cell) -> dict[str, Any]:
        """The env kwargs of ``cell`` in this suite (with the duration override)."""
        out = dict(cell.kwargs)
        if self.episode_duration is not None:
            out["episode_duration"] = self.episode_duration
        return out

    def definition(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "version": self.version,
            "episode_duration": self.episode_duration,
            "cells": [c.definition() for c in self.cells],
            "frontier": self.frontier.definition() if self.frontier else None,
        }

    def fingerprint(self) -> str:
        """SHA-256 of :meth:`definition`: shipped references are valid for this fingerprint only."""
        return hashlib.sha256(json.dumps(self.definition(), sort_keys=True).encode()).hexdigest()

    def seeds(self) -> list[int]:
        """Every seed the suite runs, sorted."""
        out = {s for c in self.cells for s in c.seeds} | set(self.frontier.seeds if self.frontier else ())
        return sorted(out)


def _command_cell(command: tuple[float, float, float]) -> Cell:
    vx, vy, wz = command
    return Cell(
        f"cmd_{vx:g}_{vy:g}_{wz:g}",
        f"command ({vx:g}, {vy:g}, {wz:g})",
        "commands",
        ENV,
        {"forward_speed": vx, "lateral_speed": vy, "yaw_rate": wz, "episode_duration": COMMAND_DURATION},
        CELL_SEEDS,
        "command",
    )


def quick_cells() -> tuple[Cell, ...]:
    return (
        Cell("paper", "paper protocol (0.1 m/s, flat)", "paper", ENV, {}, PAPER_SEEDS, "trot", trace=True),
        *(_command_cell(c) for c in COMMANDS),
        Cell("joystick", "joystick, flat", "joystick", JOYSTICK, {}, CELL_SEEDS, "survive", trace=True),
    )


def stress_cells() -> tuple[Cell, ...]:
    def stress(name: str, label: str, kwargs: dict[str, Any], floor: str = "survive", env_id: str = ENV) -> Cell:
        return Cell(name, label, "stress", env_id, kwargs, STRESS_SEEDS, floor)

    return (
        stress("push_600N", "600 N × 0.1 s pushes every 2 s", dict(LADDER_PUSH)),
        stress(
            "slope_up",
            f"slope +{SLOPE_DEG:g}° at {SLOPE_SPEED} m/s",
            {"slope_deg": SLOPE_DEG, "forward_speed": SLOPE_SPEED},
            "slope",
        ),
        stress(
            "slope_down",
            f"slope −{SLOPE_DEG:g}° at {SLOPE_SPEED} m/s",
            {"slope_deg": -SLOPE_DEG, "forward_speed": SLOPE_SPEED},
            "slope",
        ),
        stress("low_friction", "low friction (μ 0.25-0.5)", {"scenario": "friction"}),
        stress("rough", "rough ground (3 cm)", {"scenario": "rough"}),
        stress("noisy_imu", "IMU noise, bias drift, 4 ms latency", {"scenario": "noisy_imu"}),
        stress("payload", "10 kg payload, offset ±0.1 m", {"scenario": "payload"}),
        stress("domain_randomization", "domain randomisation", {"domain_randomization": True}),
        stress(
            "joystick_push_dr",
            "joystick, pushes + randomisation",
            {**SCENARIOS["push"], "domain_randomization": True},
            env_id=JOYSTICK,
        ),
    )


def suite(name: str, episode_duration: float | None = None) -> Suite:
    """The suite ``name`` (``quick``, ``standard`` or ``full``) of version :data:`VERSION`."""
    if name not in SUITE_NAMES:
        raise ValueError(f"suite must be one of {SUITE_NAMES}; got {name!r}")
    cells = quick_cells() if name == "quick" else (*quick_cells(), *stress_cells())
    frontier = FrontierSpec(tuple(axes()), FRONTIER_SEEDS) if name == "full" else None
    return Suite(name, cells, frontier, episode_duration=episode_duration)
