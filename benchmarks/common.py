"""Plumbing shared by the benchmark scripts: machine info, writing JSON + markdown results, the
trot floors, and the episode loops (one policy's steps, scored episodes over seeds)."""

from __future__ import annotations

import json
import math
import os
import platform
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from tqdm import tqdm

from quadtrot_env.evaluation import meets_trot_floors  # noqa: F401  (the scripts import it from here)

if TYPE_CHECKING:  # the episode helpers import the env only when called: mutation.py needs none of it
    import gymnasium as gym

    from quadtrot_env.evaluation import Policy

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


def episode_steps(env: gym.Env, policy: Policy, seed: int) -> Iterator[tuple[np.ndarray, dict[str, Any], bool, bool]]:
    """One episode of ``policy`` (SB3's ``predict``, deterministic) from ``env.reset(seed=seed)``:
    yields ``(action, info, terminated, truncated)`` after each control step, until the episode ends."""
    obs, _ = env.reset(seed=seed)
    state, start = None, np.array([True])
    while True:
        action, state = policy.predict(obs, state, start)
        start = np.array([False])
        obs, _, terminated, truncated, info = env.step(action)
        yield action, info, terminated, truncated
        if terminated or truncated:
            return


def scored_episodes(
    env_kwargs: dict[str, Any], make_policy: Callable[[gym.Env], Policy], seeds: list[int], env_id: str = "QuadTrot-v0"
) -> list[dict[str, float]]:
    """:func:`~quadtrot_env.evaluation.score_episode` of ``make_policy(env)`` on one
    ``gym.make(env_id, **env_kwargs)`` for each of ``seeds`` in turn (the env closed after)."""
    import gymnasium as gym

    import quadtrot_env  # noqa: F401  (registers the envs)
    from quadtrot_env.evaluation import score_episode

    env = gym.make(env_id, **env_kwargs)
    try:
        policy = make_policy(env)
        return [score_episode(env, policy, s) for s in seeds]
    finally:
        env.close()
