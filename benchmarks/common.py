"""Plumbing shared by the benchmark scripts: machine info, writing JSON + markdown results, the
trot floors and small statistics. Their single-robot episodes run through the benchmark runner
(:mod:`quadtrot_env.benchmark.runner`)."""

from __future__ import annotations

import json
import math
import os
import platform
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from quadtrot_env.benchmark import policies
from quadtrot_env.evaluation import meets_trot_floors  # noqa: F401  (the scripts import it from here)

RESULTS = Path(__file__).resolve().parent / "results"
"""The headline results (indexed in ``results/README.md``)."""
ARCHIVE = RESULTS / "archive"
"""Investigations kept for the record: the default output of the sweeps and variants."""


def machine() -> dict[str, Any]:
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "cpus": os.cpu_count(),
    }


def mean_std(runs: list[dict[str, float]], keys: tuple[str, ...]) -> dict[str, float]:
    """``{key}_mean`` and ``{key}_std`` over episodes for each metric in ``keys``."""
    out = {}
    for k in keys:
        values = np.array([r[k] for r in runs])
        out[f"{k}_mean"], out[f"{k}_std"] = float(values.mean()), float(values.std())
    return out


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval (``z`` = 1.96: 95 %) of a proportion ``k / n``; unlike ``p ± z·se`` it
    stays inside [0, 1] and gives 0 of ``n`` an upper bound above 0. (0, 1) for ``n = 0``."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def write_results(name: str, result: dict[str, Any], markdown: list[str], out_dir: Path = RESULTS) -> Path:
    """Write ``{name}.json`` and ``{name}.md`` under ``out_dir``, print the JSON, return the md path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.json").write_text(json.dumps(result, indent=2) + "\n")
    md = out_dir / f"{name}.md"
    md.write_text("\n".join(markdown) + "\n")
    print(json.dumps(result, indent=2))
    return md


def ladder_spec(name: str, target: str, foot_placement: dict[str, Any] | None = None) -> policies.PolicySpec:
    """The ladder controller ``target`` (one of :data:`quadtrot_env.benchmark.policies.LADDER`) shown
    as ``name``; ``foot_placement``: FootPlacementConfig fields changed, for the foot-placement rung
    only (a variant run of ``bench_ladder`` or ``bench_robustness``)."""
    config = foot_placement if target == "foot-placement" else None
    return policies.classical(target, config, name=name)
