"""Run a suite for some policies: the episodes, in this process, local workers or Ray tasks.

Every finished episode is appended to ``OUT/episodes.jsonl`` at once (one JSON line: key, metrics,
trace), so a killed run continues where it stopped (``resume``) at episode granularity. Episodes
run in any order on any worker; the scores are built from the records in the suite's order, so
they are the same bit for bit whatever the number of workers or the engine. The frontiers are
bisected in rounds: each round runs the next level of every unfinished axis (all its seeds), and
the levels tried follow from the records alone, so a resumed run asks for the same levels.

With ``batch`` the episodes that differ only in their seed (a cell's, a frontier level's) run as one
task on the native vector env (:func:`~quadtrot_env.benchmark.episodes.run_batch`), the way the
studies in ``benchmarks/`` run hundreds of seeds; the groups follow from the episode list alone.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import platform
import socket
import sys
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from quadtrot_env.benchmark import episodes as ep
from quadtrot_env.benchmark import scores as sc
from quadtrot_env.benchmark.frontier import PASS_FRACTION, Bisection, bisection_step
from quadtrot_env.benchmark.policies import PolicySpec, fingerprint
from quadtrot_env.benchmark.suites import Suite

EPISODES_FILE = "episodes.jsonl"
RUN_FILE = "run.json"
NOMINAL = "frontier_nominal"
"""Fraction 0 of every axis is the same world: one level for all of them."""
RAY_CONNECT_TIMEOUT = 5.0
"""Seconds a Ray head's port may take to answer before the address counts as dead."""


# --- the episodes of a suite -----------------------------------------------------------------------


def cell_episodes(suite: Suite, spec: PolicySpec) -> list[ep.Episode]:
    """Every episode of the suite's cells for ``spec``, in order."""
    return [
        ep.Episode(
            f"{spec.name}|{cell.name}|{seed}",
            spec,
            cell.name,
            cell.env_id,
            suite.cell_kwargs(cell),
            seed,
            cell.floor,
            trace=cell.trace and i == 0,
        )
        for cell in suite.cells
        for i, seed in enumerate(cell.seeds)
    ]


def _level_episodes(suite: Suite, spec: PolicySpec, axis: str, fraction: float) -> list[ep.Episode]:
    f = suite.frontier
    assert f is not None
    kwargs: dict[str, Any] = {**f.base_kwargs(), **f.axis(axis).env_kwargs(fraction)}
    if suite.episode_duration is not None:
        kwargs["episode_duration"] = suite.episode_duration
    cell = NOMINAL if fraction == 0.0 else f"frontier_{axis}_{fraction!r}"
    return [
        ep.Episode(f"{spec.name}|{cell}|{seed}", spec, cell, f.env_id, kwargs, seed, "frontier") for seed in f.seeds
    ]


def _level_result(records: list[dict[str, Any]], check_yaw: bool) -> dict[str, float]:
    metrics = [r["metrics"] for r in records]
    ok = [ep.passes("frontier", m, check_yaw) for m in metrics]
    pass_fraction = sum(ok) / len(ok)
    up = [m for m in metrics if not (m["fell"] or m["physics_error"])]
    return {
        "pass_fraction": pass_fraction,
        "survival": len(up) / len(metrics),
        "passed": bool(pass_fraction >= PASS_FRACTION - 1e-12),
        "mean_speed_mps": _mean([m["speed_along_slope_mps"] for m in up]),
        "mean_yaw_rate_radps": _mean([m["mean_yaw_rate_radps"] for m in up]),
    }


def _mean(values: list[float]) -> float:
    """The mean of the finite ``values`` (NaN where there are none)."""
    kept = [v for v in values if math.isfinite(v)]
    return sum(kept) / len(kept) if kept else math.nan


def frontier_state(
    suite: Suite, spec: PolicySpec, done: dict[str, dict[str, Any]]
) -> tuple[list[ep.Episode], dict[str, dict[str, Any]]]:
    """The episodes the frontiers of ``spec`` need next, and the finished frontiers (by axis)."""
    if suite.frontier is None:
        return [], {}
    needed: list[ep.Episode] = []
    finished: dict[str, dict[str, Any]] = {}
    for name in suite.frontier.axes:
        axis = suite.frontier.axis(name)
        tried: list[tuple[float, bool]] = []
        levels: list[dict[str, Any]] = []
        while True:
            step = bisection_step(tried, suite.frontier.tol)
            if isinstance(step, Bisection):
                finished[name] = _frontier_row(axis, step, levels)
                break
            level = _level_episodes(suite, spec, name, step)
            if any(e.key not in done for e in level):
                needed += [e for e in level if e.key not in done and e.key not in {n.key for n in needed}]
                break
            result = _level_result([done[e.key] for e in level], axis.knob == "yaw_rate")
            levels.append({"fraction": step, "level": axis.level(step), **result})
            tried.append((step, result["passed"]))
    return needed, finished


def _frontier_row(axis: Any, bisection: Bisection, levels: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "frontier": bisection.frontier,
        "level": axis.level(bisection.frontier),
        "unit": axis.unit,
        "label": axis.label,
        "status": bisection.status,
        "levels": levels,
    }


# --- engines --------------------------------------------------------------------------------------


def groups(episodes: Sequence[ep.Episode], batch: bool) -> list[list[ep.Episode]]:
    """The tasks: one episode each, or with ``batch`` the runs of consecutive episodes that can share
    a vector env (:func:`~quadtrot_env.benchmark.episodes.batch_key`)."""
    out: list[list[ep.Episode]] = []
    last = None
    for e in episodes:
        key = ep.batch_key(e) if batch else None
        if batch and out and key == last:
            out[-1].append(e)
        else:
            out.append([e])
        last = key
    return out


def run_group(episodes: Sequence[ep.Episode]) -> list[dict[str, Any]]:
    """The records of one task of :func:`groups` (a batch where it holds more than one episode)."""
    return ep.run_batch(episodes) if len(episodes) > 1 else [ep.run(episodes[0])]


def _serial(tasks: Sequence[list[ep.Episode]]) -> Iterator[list[dict[str, Any]]]:
    for task in tasks:
        yield run_group(task)


class Processes:
    """``workers`` local processes (spawned: MuJoCo's and numba's thread pools do not survive a fork)."""

    def __init__(self, workers: int) -> None:
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

    def __call__(self, tasks: Sequence[list[ep.Episode]]) -> Iterator[list[dict[str, Any]]]:
        futures = [self.pool.submit(run_group, t) for t in tasks]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        self.pool.shutdown(cancel_futures=True)


def run_episodes(
    episodes: Sequence[ep.Episode],
    workers: int = 1,
    desc: str = "episodes",
    progress: bool = True,
    batch: bool = False,
) -> list[dict[str, Any]]:
    """Each episode's record (:func:`~quadtrot_env.benchmark.episodes.run`), in the order of
    ``episodes`` whatever order they finish in, on ``workers`` local processes (1: this one); with
    ``batch``, the episodes that differ only in their seed share a vector env (:func:`groups`)."""
    from tqdm.auto import tqdm

    keys = [e.key for e in episodes]
    if len(set(keys)) != len(keys):
        raise ValueError(f"episode keys must be unique; {len(keys) - len(set(keys))} repeat")
    if workers < 1:
        raise ValueError(f"workers must be at least 1; got {workers}")
    tasks = groups(episodes, batch)
    engine = Processes(workers) if workers > 1 and len(tasks) > 1 else None
    done: dict[str, dict[str, Any]] = {}
    try:
        with tqdm(total=len(keys), desc=desc, disable=not progress) as bar:
            for records in (engine or _serial)(tasks):
                done.update((r["key"], r) for r in records)
                bar.update(len(records))
    finally:
        if engine is not None:
            engine.close()
    return [done[k] for k in keys]


def check_ray(address: str | None) -> None:
    """A ValueError, before any work, where Ray is missing or ``address`` (``host:port``, or
    ``ray://host:port``) does not answer; ``None`` (a local Ray) and ``"auto"`` are not probed."""
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        raise ValueError("--ray needs the 'cluster' extra: pip install 'quadtrot[cluster]'")
    if address in (None, "auto"):
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"Ray address must be host:port, ray://host:port or auto; got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT).close()
    except OSError as exc:
        raise ValueError(f"Ray address {address!r} does not answer ({exc})") from None


class Ray:
    """Episodes as Ray tasks: a local Ray for ``address=None``, else the cluster at ``address``."""

    def __init__(self, address: str | None) -> None:
        import ray

        self.ray = ray
        self.started = not ray.is_initialized()
        if self.started:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        self.task = ray.remote(num_cpus=1)(run_group)

    def __call__(self, tasks: Sequence[list[ep.Episode]]) -> Iterator[list[dict[str, Any]]]:
        pending = [self.task.remote(t) for t in tasks]
        try:
            while pending:
                ready, pending = self.ray.wait(pending, num_returns=1)
                yield self.ray.get(ready[0])
        finally:
            for ref in pending:
                self.ray.cancel(ref)

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


# --- the run folder -------------------------------------------------------------------------------


def check_out(out: Path, resume: bool) -> None:
    """``out`` exists or can be made, is writable, and holds no other run (unless resuming it)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file; give a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--out {out}: not writable ({exc})") from None
    if not resume and (out / EPISODES_FILE).exists():
        raise ValueError(f"{out} holds a run already: --resume {out} continues it, or give another --out")
    if resume and not (out / RUN_FILE).exists():
        raise ValueError(f"--resume {out}: no run there ({RUN_FILE} missing)")


def read_records(path: Path) -> dict[str, dict[str, Any]]:
    """The finished episodes in ``path`` by key; a line cut short by a kill (the last) is dropped."""
    out: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return out
    lines = path.read_text().splitlines()
    for i, line in enumerate(lines):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                break
            raise ValueError(f"{path}: line {i + 1} is not JSON") from None
        out[record["key"]] = record
    return out


def _manifest(suite: Suite, specs: Sequence[PolicySpec], batch: bool) -> dict[str, Any]:
    out: dict[str, Any] = {
        "suite": suite.name,
        "fingerprint": suite.fingerprint(),
        "policies": [[s.name, s.kind, s.target, fingerprint(s)] for s in specs],
    }
    if batch:  # a learned policy's batched actions can differ from single rows: a resume keeps the mode
        out["batch"] = True
    return out


def _start(out: Path, suite: Suite, specs: Sequence[PolicySpec], resume: bool, batch: bool) -> None:
    manifest = _manifest(suite, specs, batch)
    path = out / RUN_FILE
    if resume:
        earlier = json.loads(path.read_text())
        if earlier != manifest:
            raise ValueError(f"--resume {out}: that run was {earlier}; this one is {manifest}")
    else:
        path.write_text(json.dumps(manifest, indent=2) + "\n")


# --- the run --------------------------------------------------------------------------------------


def run_suite(
    suite: Suite,
    specs: Sequence[PolicySpec],
    out: Path,
    *,
    workers: int = 1,
    ray_address: str | None = None,
    use_ray: bool = False,
    resume: bool = False,
    progress: bool = True,
    batch: bool = False,
) -> dict[str, dict[str, Any]]:
    """Run every episode of ``suite`` for ``specs`` (skipping those ``out`` holds when ``resume``)
    and return each policy's scores (``{"cells", "frontiers", "summary"}`` by policy name); with
    ``batch``, a cell's or a frontier level's seeds run as one batch (:func:`groups`)."""
    from tqdm.auto import tqdm

    if workers < 1:
        raise ValueError(f"workers must be at least 1; got {workers}")
    check_out(out, resume)
    if use_ray:
        check_ray(ray_address)
    _start(out, suite, specs, resume, batch)
    done = read_records(out / EPISODES_FILE)
    engine: Any = Ray(ray_address) if use_ray else (Processes(workers) if workers > 1 else None)
    bar = tqdm(total=0, desc=f"benchmark {suite.name}", unit="ep", disable=not progress, dynamic_ncols=True)
    try:
        with (out / EPISODES_FILE).open("a") as sink:
            while True:
                pending = _pending(suite, specs, done)
                if not pending:
                    break
                bar.total += len(pending)
                bar.refresh()
                for records in (engine or _serial)(groups(pending, batch)):
                    for record in records:
                        sink.write(json.dumps(record) + "\n")
                        done[record["key"]] = record
                    sink.flush()
                    bar.update(len(records))
    finally:
        bar.close()
        if engine is not None:
            engine.close()
    return {s.name: policy_scores(suite, s, done) for s in specs}


def _pending(suite: Suite, specs: Sequence[PolicySpec], done: dict[str, dict[str, Any]]) -> list[ep.Episode]:
    out = []
    for spec in specs:
        out += [e for e in cell_episodes(suite, spec) if e.key not in done]
        out += frontier_state(suite, spec, done)[0]
    return out


def policy_scores(suite: Suite, spec: PolicySpec, done: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The scores of ``spec`` from the finished records (all of its episodes must be there)."""
    cells = {}
    for cell in suite.cells:
        cells[cell.name] = sc.cell_scores([done[f"{spec.name}|{cell.name}|{s}"]["metrics"] for s in cell.seeds])
    needed, frontiers = frontier_state(suite, spec, done)
    if needed:
        raise ValueError(f"{spec.name}: {len(needed)} frontier episodes are missing")
    return {
        "spec": spec.target,
        "kind": spec.kind,
        "source": "run",
        "cells": cells,
        "frontiers": frontiers,
        "summary": sc.summary(cells),
    }


def traces(suite: Suite, names: Iterable[str], done: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The kept time series by ``policy|cell`` (the first seed of each trace cell)."""
    out = {}
    for name in names:
        for cell in suite.cells:
            record = done.get(f"{name}|{cell.name}|{cell.seeds[0]}")
            if cell.trace and record and record.get("trace"):
                out[f"{name}|{cell.name}"] = record["trace"]
    return out


def machine() -> dict[str, Any]:
    import mujoco
    import numpy as np

    return {
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "cpus": multiprocessing.cpu_count(),
    }
