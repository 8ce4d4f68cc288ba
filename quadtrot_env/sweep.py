"""``quadtrot train --seeds 1-5``: one training run per seed, one after another, on local worker
processes (``--workers N``) or as Ray tasks (``--ray [ADDRESS]``, the ``cluster`` extra).

Each seed runs the same ``quadtrot train`` command with ``--seed N`` in place of the sweep's
options, in a process of its own (so a crash or a kill costs one run, and every run keeps its own
folder under ``--out``, named with its seed as any run is). A stopped seed continues with
``quadtrot train --resume RUN_DIR`` like any run.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

SWEEP_OPTIONS = {"--seeds": True, "--workers": True, "--ray": None}
"""The sweep's own options and whether each takes a value (``None``: an optional one)."""
RUN_DIR_PREFIX = "run folder: "
"""What a seed's ``quadtrot train`` prints before its run folder, for the sweep to collect."""
MAX_SEEDS = 1000


def parse_seeds(spec: str) -> list[int]:
    """``"1-5"`` → ``[1, 2, 3, 4, 5]``; ``"1,3,7"`` and mixes (``"1-3,9"``); a ValueError naming ``spec``
    for anything else, a repeated seed, or more than :data:`MAX_SEEDS`."""
    seeds: list[int] = []
    try:
        for part in spec.split(","):
            lo, sep, hi = part.strip().partition("-")
            first, last = int(lo), int(hi) if sep else int(lo)
            if last < first:
                raise ValueError
            seeds += range(first, last + 1)
    except ValueError:
        raise ValueError(f"--seeds must be like 1-5 or 1,3,7 (non-negative integers); got {spec!r}") from None
    if len(set(seeds)) != len(seeds) or not 0 < len(seeds) <= MAX_SEEDS:
        raise ValueError(f"--seeds must name 1 to {MAX_SEEDS} distinct seeds; got {spec!r}")
    return seeds


def seed_argv(argv: Sequence[str], seed: int) -> list[str]:
    """``argv`` (a sweep's ``quadtrot train`` options) for one seed: the sweep's options dropped,
    ``--seed seed`` added."""
    out, k = [], 0
    while k < len(argv):
        name, _, inline = argv[k].partition("=")
        if name in SWEEP_OPTIONS:
            takes = SWEEP_OPTIONS[name]
            nxt = argv[k + 1] if k + 1 < len(argv) else None
            optional_value = takes is None and nxt is not None and not nxt.startswith("--")
            k += 1 + (1 if not inline and (takes or optional_value) else 0)
            continue
        out.append(argv[k])
        k += 1
    return [*out, "--seed", str(seed)]


def train_one(argv: list[str]) -> Path:
    """One seed's ``quadtrot train`` in a process of its own; its run folder. A failed run raises,
    naming its command."""
    cmd = [sys.executable, "-m", "quadtrot_env.cli", "train", *argv]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-5:]
        raise RuntimeError(f"`quadtrot train {' '.join(argv)}` failed ({done.returncode}): " + " | ".join(tail))
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith(RUN_DIR_PREFIX)]
    return Path(lines[-1].removeprefix(RUN_DIR_PREFIX))


def run_sweep(
    argv: Sequence[str], seeds: list[int], workers: int = 1, ray_address: str | None = None, *, use_ray: bool = False
) -> list[Path]:
    """Every seed's run (see the module docstring); their run folders, in seed order."""
    jobs = [seed_argv(argv, s) for s in seeds]
    if use_ray:
        return _on_ray(jobs, ray_address)
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:  # threads: each run is its own process
        return list(pool.map(train_one, jobs))


def _on_ray(jobs: list[list[str]], address: str | None) -> list[Path]:
    from quadtrot_env.benchmark.runner import check_ray

    check_ray(address)
    import ray

    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(train_one)
        return ray.get([task.remote(job) for job in jobs])
    finally:
        if started:
            ray.shutdown()
