"""The ladder's reference scores shipped with the package, so a user's run computes only their policy.

``references/quick-v1.json``, ``standard-v1.json`` and ``full-v1.json`` hold the ``policies`` part of ``scores.json``
(schema :mod:`quadtrot_env.benchmark.scores`) for ``open-loop``, ``pi`` and ``foot-placement`` on
that suite, with the suite's fingerprint: references for another definition are not used.
Written by ``python -m quadtrot_env.benchmark.references [--suite NAME] [--workers N] [--run DIR]``,
which runs the ladder on the suite in ``DIR`` (default ``runs/references/NAME``; a run killed there
continues where it stopped when started again) and writes ``references/NAME-VERSION.json`` (a
suite without one runs the ladder in every benchmark run); ``quadtrot benchmark --rerun-references`` recomputes them in a run instead.
``--readme README.md`` (alone: no run) renders the README's scorecard from the shipped file
in its ``scorecard`` block (:mod:`quadtrot_env.markdown`).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from quadtrot_env.benchmark import scores as sc
from quadtrot_env.benchmark.policies import LADDER, resolve
from quadtrot_env.benchmark.report import scorecard
from quadtrot_env.benchmark.runner import RUN_FILE, machine, run_suite
from quadtrot_env.benchmark.suites import SUITE_NAMES, Suite, suite
from quadtrot_env.markdown import replace_block

FOLDER = Path(__file__).resolve().parent / "references"
BLOCK = "scorecard"
"""The README's block (:mod:`quadtrot_env.markdown`) that holds the scorecard."""


def path(s: Suite) -> Path:
    return FOLDER / f"{s.name}-{s.version}.json"


def load(s: Suite) -> dict[str, dict[str, Any]] | None:
    """The shipped ladder scores for ``s`` (``source`` ``"reference"``), or ``None`` where none
    ship for it or they were made for another definition (fingerprint) of it."""
    file = path(s)
    if s.episode_duration is not None or not file.exists():
        return None
    data = json.loads(file.read_text())
    if data["schema_version"] != sc.SCHEMA_VERSION or data["fingerprint"] != s.fingerprint():
        return None
    return {name: {**row, "source": "reference"} for name, row in data["policies"].items()}


def generate(s: Suite, workers: int = 1, run: Path | None = None) -> Path:
    """Run the ladder on ``s`` in ``run`` (continuing a run left there) and write its reference file;
    ``wall_s`` is this call's time (the time of a run done in one go)."""
    run = run or Path("runs") / "references" / s.name
    began = time.perf_counter()
    found = run_suite(s, [resolve(name) for name in LADDER], run, workers=workers, resume=(run / RUN_FILE).exists())
    data = {
        "schema": sc.SCHEMA,
        "schema_version": sc.SCHEMA_VERSION,
        "suite": s.name,
        "version": s.version,
        "fingerprint": s.fingerprint(),
        "policies": found,
        "machine": machine(),
        "wall_s": time.perf_counter() - began,
    }
    file = path(s)
    file.parent.mkdir(parents=True, exist_ok=True)
    file.write_text(json.dumps(data, indent=1) + "\n")
    return file


def readme_scorecard() -> list[str]:
    """The README's scorecard: the shipped ``quick`` references as :func:`~quadtrot_env.benchmark.report.scorecard`."""
    quick = suite("quick")
    found = load(quick)
    if found is None:
        raise ValueError(f"{path(quick)} is missing or made for another definition of the quick suite")
    return scorecard(found, quick.definition())


def render_readme(text: str) -> str:
    """``text`` with its ``scorecard`` block (:func:`quadtrot_env.markdown.replace_block`)
    replaced by :func:`readme_scorecard`."""
    return replace_block(text, BLOCK, readme_scorecard())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", choices=SUITE_NAMES, default="quick")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--run", type=Path, default=None, help="the run folder (default runs/references/SUITE)")
    parser.add_argument("--readme", type=Path, default=None, help="only render this README's scorecard")
    args = parser.parse_args(argv)
    if args.readme is not None:
        args.readme.write_text(render_readme(args.readme.read_text()))
        print(f"wrote the scorecard in {args.readme}")
        return
    print(f"wrote {generate(suite(args.suite), args.workers, args.run)}")


if __name__ == "__main__":
    main()
