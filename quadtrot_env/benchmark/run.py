"""``quadtrot benchmark``: score policies against the ladder on a suite, write scores and a report.

Everything is checked before the first episode (the policies, the output folder, the Ray
address); then :func:`~quadtrot_env.benchmark.runner.run_suite` runs what is missing and
:mod:`~quadtrot_env.benchmark.report` writes ``report.md`` and ``report.html`` beside
``scores.json``. The ladder (``open-loop``, ``pi``, ``foot-placement``) comes from the shipped
references where they exist for the suite (``quick``, ``standard``, ``full``), else it runs with the policies.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from quadtrot_env.benchmark import references, report, runner
from quadtrot_env.benchmark import scores as sc
from quadtrot_env.benchmark.policies import LADDER, PolicySpec, resolve, resolve_all
from quadtrot_env.benchmark.suites import Suite

SCORES_FILE = "scores.json"


def plan(
    suite: Suite, specs: list[PolicySpec], rerun_references: bool
) -> tuple[list[PolicySpec], dict[str, dict[str, Any]]]:
    """The policies to run and the reference scores to take as they are."""
    shipped = None if rerun_references else references.load(suite)
    taken = {name: row for name, row in (shipped or {}).items() if name in LADDER}
    names = {s.name for s in specs}
    ladder = [resolve(name) for name in LADDER if name not in taken and name not in names]
    to_run = [s for s in specs if s.name not in taken] + ladder
    return to_run, taken


def run_benchmark(
    policy_args: list[str],
    suite: Suite,
    out: Path,
    *,
    workers: int = 1,
    resume: bool = False,
    use_ray: bool = False,
    ray_address: str | None = None,
    rerun_references: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the benchmark and write ``out/scores.json``, ``report.md``, ``report.html``; the scores."""
    began = time.perf_counter()
    specs = resolve_all(policy_args)
    runner.check_out(out, resume)
    if use_ray:
        runner.check_ray(ray_address)
    to_run, taken = plan(suite, specs, rerun_references)
    computed = runner.run_suite(
        suite, to_run, out, workers=workers, use_ray=use_ray, ray_address=ray_address, resume=resume, progress=progress
    )
    order = [s.name for s in specs] + [name for name in LADDER if name not in {s.name for s in specs}]
    both = {**taken, **computed}
    done = runner.read_records(out / runner.EPISODES_FILE)
    scores = {
        "schema": sc.SCHEMA,
        "schema_version": sc.SCHEMA_VERSION,
        "quadtrot_version": _version(),
        "suite": {**suite.definition(), "fingerprint": suite.fingerprint()},
        "policies": {name: both[name] for name in order},
        "seeds": suite.seeds(),
        "machine": runner.machine(),
        "wall_s": time.perf_counter() - began,
    }
    sc.validate(scores)
    (out / SCORES_FILE).write_text(json.dumps(scores, indent=1) + "\n")
    report.write(out, scores, runner.traces(suite, [s.name for s in to_run], done))
    return scores


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("quadtrot")
    except PackageNotFoundError:
        return "source tree (not installed)"
