"""``scores.json``: what a benchmark run found, in a versioned schema, and how episodes add up to it.

Schema ``quadtrot.benchmark.scores`` version 1 (:data:`SCHEMA`, :data:`SCHEMA_VERSION`); a change
that renames or removes a key, or changes a meaning, is a new version. Top level:

* ``schema``, ``schema_version``; ``quadtrot_version`` (the package's);
* ``suite``: the suite's definition (``name``, ``version``, ``episode_duration`` override or null,
  ``cells``: name, label, group, env_id, kwargs, seeds, floor, trace; ``frontier``: axes, seeds,
  tol, base_speed, or null) and its ``fingerprint`` (SHA-256 of the definition);
* ``policies``: by name, each ``{"spec", "kind", "source", "cells", "frontiers", "summary"}``:
  ``source`` is ``"run"`` (computed by this run) or ``"reference"`` (the shipped ladder scores);
  ``cells[cell]`` = ``episodes``, ``passes``, ``pass_rate`` (the cell's floor), ``falls``,
  ``fall_rate`` (falls and physics errors), ``trots``, ``trot_rate`` (the trot floors), and the
  means over the cell's episodes of ``rms_attitude_deg``, ``tracking_error_mps``,
  ``yaw_rate_error_radps``, ``mean_speed_mps`` (:data:`MEAN_METRICS`); ``frontiers[axis]`` =
  ``frontier`` (fraction of the axis), ``level`` (in ``unit``), ``status`` (``nominal_fails``,
  ``all_pass``, ``bracketed``), ``levels`` (each tried: ``fraction``, ``level``, ``pass_fraction``,
  ``survival``, ``passed``, and the survivors' ``mean_speed_mps`` along the slope and
  ``mean_yaw_rate_radps`` over the trot); ``summary`` = ``episodes``, ``pass_rate``, ``fall_rate``,
  ``trot_rate`` over every cell's episodes;
* ``seeds``: every seed the suite runs; ``machine`` and ``wall_s`` of this run (not part of the
  scores: they differ between machines and runs).

NaN (a metric with no samples, e.g. a gait metric of an episode too short for a gait cycle) is
written as JSON's ``NaN`` token, which Python's ``json`` reads back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

SCHEMA = "quadtrot.benchmark.scores"
SCHEMA_VERSION = 1
MEAN_METRICS = ("rms_attitude_deg", "tracking_error_mps", "yaw_rate_error_radps", "mean_speed_mps")
"""Per-cell means (see :func:`~quadtrot_env.evaluation.episode_metrics` for each)."""
CELL_KEYS = ("episodes", "passes", "pass_rate", "falls", "fall_rate", "trots", "trot_rate", *MEAN_METRICS)
TOP_KEYS = ("schema", "schema_version", "quadtrot_version", "suite", "policies", "seeds", "machine", "wall_s")
POLICY_KEYS = ("spec", "kind", "source", "cells", "frontiers", "summary")
SOURCES = ("run", "reference")


def cell_scores(metrics: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """The scores of one cell from its episodes' metrics (in seed order)."""
    n = len(metrics)
    falls = sum(bool(m["fell"] or m["physics_error"]) for m in metrics)
    passes = sum(bool(m["passes"]) for m in metrics)
    trots = sum(bool(m["trots"]) for m in metrics)
    out: dict[str, float] = {
        "episodes": n,
        "passes": passes,
        "pass_rate": passes / n,
        "falls": falls,
        "fall_rate": falls / n,
        "trots": trots,
        "trot_rate": trots / n,
    }
    for key in MEAN_METRICS:
        out[key] = float(np.mean([m[key] for m in metrics]))
    return out


def summary(cells: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    """Totals over every cell of one policy."""
    n = sum(c["episodes"] for c in cells.values())
    if n == 0:
        return {"episodes": 0, "pass_rate": math.nan, "fall_rate": math.nan, "trot_rate": math.nan}
    return {
        "episodes": n,
        "pass_rate": sum(c["passes"] for c in cells.values()) / n,
        "fall_rate": sum(c["falls"] for c in cells.values()) / n,
        "trot_rate": sum(c["trots"] for c in cells.values()) / n,
    }


def validate(scores: Any) -> None:
    """Raise ValueError naming the first key of ``scores`` that breaks the schema."""
    if not isinstance(scores, dict):
        raise ValueError(f"scores must be a JSON object; got {type(scores).__name__}")
    missing = [k for k in TOP_KEYS if k not in scores]
    if missing:
        raise ValueError(f"scores lack {missing}")
    if scores["schema"] != SCHEMA or scores["schema_version"] != SCHEMA_VERSION:
        raise ValueError(
            f"scores are {scores['schema']!r} version {scores['schema_version']!r}; "
            f"this reader knows {SCHEMA!r} version {SCHEMA_VERSION}"
        )
    suite = scores["suite"]
    for key in ("name", "version", "episode_duration", "cells", "frontier", "fingerprint"):
        if key not in suite:
            raise ValueError(f"scores['suite'] lacks {key!r}")
    cell_names = [c["name"] for c in suite["cells"]]
    for name, policy in scores["policies"].items():
        lacking = [k for k in POLICY_KEYS if k not in policy]
        if lacking:
            raise ValueError(f"scores['policies'][{name!r}] lacks {lacking}")
        if policy["source"] not in SOURCES:
            raise ValueError(
                f"scores['policies'][{name!r}]['source'] must be one of {SOURCES}; got {policy['source']!r}"
            )
        if list(policy["cells"]) != cell_names:
            raise ValueError(
                f"scores['policies'][{name!r}] has cells {list(policy['cells'])}; the suite has {cell_names}"
            )
        for cell, row in policy["cells"].items():
            lacking = [k for k in CELL_KEYS if k not in row]
            if lacking:
                raise ValueError(f"scores['policies'][{name!r}]['cells'][{cell!r}] lacks {lacking}")
        axes = list(suite["frontier"]["axes"]) if suite["frontier"] else []
        if sorted(policy["frontiers"]) != sorted(axes):
            raise ValueError(
                f"scores['policies'][{name!r}] has frontiers {sorted(policy['frontiers'])}; the suite {axes}"
            )
