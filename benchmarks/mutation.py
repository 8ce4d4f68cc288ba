"""Mutation testing of ``quadtrot_env/`` and ``controllers/`` with mutmut. Prints JSON; writes results.

Usage: python -m benchmarks.mutation [--targets GLOB ...] [--sample 120] [--seed 0] [--max-children 2]

mutmut (``pip install mutmut``; configured in ``pyproject.toml`` under ``[tool.mutmut]``) copies the
package into ``mutants/``, makes small changes to the source one at a time (an operator, a constant,
a comparison, a dropped argument...), and runs the tests that cover the changed function on each
(``-m "not slow"``: the long and subprocess-based tests are left out). A mutant is *killed* when a
test fails (or times out), *survived* when every test passes; a mutant no test runs counts as not
killed. Score = killed / mutants, as mutmut counts it.

The targets hold thousands of mutants and a surviving one costs a run of every test that covers its
function (tens of seconds here), so by default the score is *estimated* from a uniform random
sample of them (``--sample N --seed S``; ``--sample 0`` runs them all), with a 95 % Wilson interval.
Each run first regenerates the mutants of the current source; mutmut then runs the tests once,
recording which tests cover which function (minutes).

Targets are mutmut mutant-name globs: ``controllers.pi_attitude*`` is every mutant of that module,
``quadtrot_env.*`` the whole env package. Functions compiled with numba (``@njit``: the reward terms, the batched step
kernels) are decorated, and mutmut does not mutate decorated functions; their formulas are pinned by
``tests/test_rewards.py`` and ``tests/test_step_math.py`` instead. mutmut keeps its results in
``mutants/``, so a stopped run resumes where it was; ``--report-only`` rewrites the report from them.

Writes ``benchmarks/results/mutation.{json,md}``: per module, the counts and the score, and the
surviving mutants by name (``mutmut show NAME`` prints the change).
"""

from __future__ import annotations

import argparse
import fnmatch
import random
import shutil
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS, machine, wilson, write_results

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TARGETS = ("controllers.*", "quadtrot_env.*")
"""Everything mutmut can mutate in the two packages."""
CORE_TARGETS = (
    "controllers.*",
    "quadtrot_env.gait*",
    "quadtrot_env.kinematics*",
    "quadtrot_env.evaluation*",
    "quadtrot_env.rotations*",
)
"""The paper's method and the metrics the benchmark reports (``--targets core``)."""
KILLED = ("killed", "timeout", "caught by type check")
NO_MUTANT = "quadtrot_generate_only_no_such_mutant"
"""A name that matches no mutant: ``mutmut run`` with it only generates them."""


def mutmut() -> str:
    exe = shutil.which("mutmut", path=str(Path(sys.executable).parent)) or shutil.which("mutmut")
    if exe is None:
        raise SystemExit('mutmut is not installed: pip install ".[mutation]"')
    return exe


def run_mutmut(names: list[str], max_children: int, check: bool = True) -> None:
    cmd = [mutmut(), "run", "--max-children", str(max_children), *names]
    print("$", " ".join(cmd[:4]), f"<{len(names)} mutant names>", file=sys.stderr)
    done = subprocess.run(cmd, cwd=ROOT, capture_output=not check)
    if check and done.returncode != 0:
        raise SystemExit(f"mutmut run failed with exit code {done.returncode}")


def generate() -> dict[str, str]:
    """Generate the mutants of the current source and return their statuses. Always done first:
    mutmut numbers a function's mutants in order, so a name can mean another change once the code
    has changed. (mutmut generates them, then stops with "nothing matches": that is expected.)"""
    run_mutmut([NO_MUTANT], 1, check=False)
    return read_statuses()


def read_statuses() -> dict[str, str]:
    """``{mutant name: status}`` for every mutant mutmut has generated so far."""
    out = subprocess.run([mutmut(), "results", "--all", "true"], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"mutmut results failed: {out.stderr.strip()}")
    statuses = {}
    for line in out.stdout.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            statuses[name] = status
    if not statuses:
        raise SystemExit("no mutation results in mutants/: run without --report-only first")
    return statuses


def matching(statuses: dict[str, str], targets: list[str]) -> list[str]:
    return sorted(k for k in statuses if any(fnmatch.fnmatch(k, t) for t in targets))


def draw(names: list[str], sample: int, seed: int) -> list[str]:
    """A seeded uniform sample of ``sample`` names (all of them for 0)."""
    if sample == 0 or sample >= len(names):
        return names
    return sorted(random.Random(seed).sample(names, sample))


def _version() -> str:
    from importlib.metadata import version

    return version("mutmut")


def module_of(mutant: str) -> str:
    """``quadtrot_env.gait.x_TrotGait__mutmut_3`` -> ``quadtrot_env.gait``."""
    return ".".join(mutant.split(".")[:2])


def summarise(statuses: dict[str, str], names: list[str], info: dict[str, Any]) -> dict[str, Any]:
    chosen = {k: statuses[k] for k in names}
    by_module: dict[str, Counter] = defaultdict(Counter)
    survivors: dict[str, list[str]] = defaultdict(list)
    for name, status in sorted(chosen.items()):
        by_module[module_of(name)][status] += 1
        if status == "survived":
            survivors[module_of(name)].append(name)
    modules = {module: {"counts": dict(c), "score": _score(c)} for module, c in sorted(by_module.items())}
    total = sum(by_module.values(), Counter())
    return info | {
        "mutants_tested": _tested(total),
        "counts": dict(total),
        "score": _score(total),
        "score_ci95": wilson(_killed(total), _tested(total)),
        "modules": modules,
        "survivors": dict(survivors),
        "machine": machine(),
    }


def _tested(counts: Counter) -> int:
    return sum(n for s, n in counts.items() if s not in ("skipped", "not checked"))


def _killed(counts: Counter) -> int:
    return sum(counts[s] for s in KILLED)


def _score(counts: Counter) -> float | None:
    return _killed(counts) / _tested(counts) if _tested(counts) else None


def markdown(result: dict[str, Any]) -> list[str]:
    def pct(x: float | None) -> str:
        return "—" if x is None else f"{100 * x:.1f} %"

    md = [
        "# Mutation testing (mutmut)",
        "",
        f"Targets: `{' '.join(result['targets'])}`: {result['mutants_in_targets']} mutants",
    ]
    md += [
        f"(mutmut {result['mutmut']}); tested: a uniform sample of {result['mutants_tested']} (seed {result['seed']}).",
        "",
    ]
    md += ["| module | mutants | killed | survived | no tests | other | score |", "|---|---|---|---|---|---|---|"]
    for module, row in result["modules"].items():
        c = Counter(row["counts"])
        other = sum(c.values()) - _killed(c) - c["survived"] - c["no tests"]
        md.append(
            f"| `{module}` | {sum(c.values())} | {_killed(c)} | {c['survived']} | {c['no tests']} | {other} | {pct(row['score'])} |"
        )
    lo, hi = result["score_ci95"]
    md += [
        "",
        f"**Score: {pct(result['score'])}** (95 % Wilson interval {pct(lo)} to {pct(hi)}): killed or timed out / "
        "mutants tested; a mutant that no test runs counts as not killed.",
        "",
    ]
    md += ["Surviving mutants (`mutmut show NAME` prints each change):", ""]
    for module, names in result["survivors"].items():
        md.append(f"- `{module}`: " + ", ".join(f"`{n.split('.', 2)[2]}`" for n in names))
    md += ["", "Produced by `python -m benchmarks.mutation`."]
    return md


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--targets", nargs="+", default=list(DEFAULT_TARGETS), help="mutmut mutant-name globs, or 'core'"
    )
    parser.add_argument("--sample", type=int, default=120, help="mutants drawn at random (0: all)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample")
    parser.add_argument("--max-children", type=int, default=2, help="mutants tested in parallel")
    parser.add_argument("--report-only", action="store_true", help="only rewrite the report from mutants/")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.max_children < 1 or args.sample < 0:
        parser.error(f"--max-children must be >= 1 and --sample >= 0, got {args.max_children}, {args.sample}")
    targets = list(CORE_TARGETS) if args.targets == ["core"] else args.targets
    statuses = read_statuses() if args.report_only else generate()
    names = matching(statuses, targets)
    if not names:
        parser.error(f"no mutants match --targets {' '.join(targets)}")
    sample = draw(names, args.sample, args.seed)
    if not args.report_only:
        run_mutmut(sample, args.max_children)
        statuses = read_statuses()
    info = {"targets": targets, "mutants_in_targets": len(names), "seed": args.seed, "mutmut": _version()}
    result = summarise(statuses, sample, info)
    write_results("mutation", result, markdown(result), out_dir=args.out)
    return result


if __name__ == "__main__":
    main()
