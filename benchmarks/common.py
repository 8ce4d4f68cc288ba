"""Plumbing shared by the benchmark scripts: machine info and writing JSON + markdown results."""

from __future__ import annotations

import json
import os
import platform
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from tqdm import tqdm

RESULTS = Path(__file__).resolve().parent / "results"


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


def parallel_map(fn: Callable[..., Any], jobs: list[tuple], workers: int, desc: str) -> list[Any]:
    """``[fn(*job) for job in jobs]`` with a progress bar, over ``workers`` processes (1 = in-process)."""
    columns = list(zip(*jobs, strict=True))
    if workers <= 1:
        return list(tqdm(map(fn, *columns), total=len(jobs), desc=desc))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(tqdm(pool.map(fn, *columns), total=len(jobs), desc=desc))


def write_results(name: str, result: dict[str, Any], markdown: list[str], out_dir: Path = RESULTS) -> Path:
    """Write ``{name}.json`` and ``{name}.md`` under ``out_dir``, print the JSON, return the md path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.json").write_text(json.dumps(result, indent=2) + "\n")
    md = out_dir / f"{name}.md"
    md.write_text("\n".join(markdown) + "\n")
    print(json.dumps(result, indent=2))
    return md
