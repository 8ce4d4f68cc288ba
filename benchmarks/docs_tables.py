"""README's and the docs' result tables, rendered from the result files that hold their numbers.

Usage: python -m benchmarks.docs_tables [--check]

Every entry of :data:`BLOCKS` names a block of a markdown file (the lines between ``<!-- NAME -->``
and ``<!-- /NAME -->``, :mod:`quadtrot_env.markdown`), the result files it is written from and its
writer. The command rewrites every block from the committed results; ``--check`` writes nothing
and exits 1 naming the blocks whose committed text differs (a number edited by hand, or a benchmark
rerun without rendering). The writers only read JSON: rendering runs no benchmark.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadtrot_env.markdown import replace_block

ROOT = Path(__file__).resolve().parents[1]
RESULTS = "benchmarks/results"

Result = dict[str, Any]


@dataclass(frozen=True)
class Block:
    file: str
    """The markdown file, relative to the repository root."""
    sources: tuple[str, ...]
    """The result files it is written from, relative to the root, in the writer's argument order."""
    write: Callable[..., list[str]]
    """The loaded sources -> the block's lines."""


WIDTH = 100
"""The docs' line width for prose."""
_MARKUP_START = re.compile(r"([-+*#>|]|\d+[.)])( |$)")


def paragraph(text: str) -> list[str]:
    """``text`` wrapped at :data:`WIDTH`; a ValueError where a wrapped line would start as markdown
    markup (a list item, a heading, a quote), which would change how the paragraph renders."""
    lines = textwrap.wrap(text, width=WIDTH, break_long_words=False, break_on_hyphens=False)
    for line in lines[1:]:
        if _MARKUP_START.match(line):
            raise ValueError(f"a wrapped line would start as markdown markup: {line!r}")
    return lines


# --- throughput, training, kinematics, mutation ---------------------------------------------------


def _met(ok: bool) -> str:
    return "met" if ok else "missed"


def _batch_size(key: str) -> tuple[int, int]:
    """``"64x2"`` -> (64 robots, 2 threads)."""
    n, threads = key.split("x")
    return int(n), int(threads)


def _fastest(training: Result) -> str:
    """The recipe whose PPO runs the most env steps/s."""
    return max(training["recipes"], key=lambda r: training["recipes"][r]["ppo"]["env_steps_per_s"])


def readme_speed(throughput: Result, training: Result, kinematics: Result, mutation: Result) -> list[str]:
    """README's Speed table and the mutation score under it."""
    rate, floor = throughput["steps_per_s"], throughput["floor"]
    n, threads = _batch_size(floor["batch"])
    batch = throughput["batch"][floor["batch"]]
    shares = ", ".join(f"{100 * r['ratio']['zero']:.0f} % `{name}`" for name, r in training["recipes"].items())
    fast = _fastest(training)
    ppo = training["recipes"][fast]["ppo"]["env_steps_per_s"]
    workers = training["subproc"]["n_envs"]
    gym_make = (
        f"{throughput['gym_make_overhead_ratio']:.3f}× median (floor {floor['gym_make_overhead_ratio_max']:g}: "
        f"{_met(floor['gym_make_overhead_ratio_met'])}); unwrapped {throughput['overhead_ratio']:.3f}× best"
    )
    return [
        "| measurement | value |",
        "|---|---|",
        f"| `QuadTrot-v0` env steps/s, zero action, one core | {rate['env_zero']:,.0f} "
        f"({throughput['real_time_factor']:.0f}× real time) |",
        f"| same, with the PI computing every action | {rate['env_pi']:,.0f} |",
        f"| env step through `gym.make` / raw `mj_step` of the same physics | {gym_make} |",
        f"| batch of {n} (`make_vec`), {threads} threads | {batch['env_steps_per_s']:,.0f} steps/s, "
        f"{batch['speedup_vs_raw_single_thread']:.2f}× single-thread raw `mj_step` |",
        f"| SB3 PPO on the batch, share of the env's own steps/s (loaded machine) | {shares} "
        f"({ppo:,.0f} steps/s, {training['batch_speedup'][fast]:.2f}× {workers} workers) |",
        f"| batched IK, 10⁶ legs | {kinematics['floor']['measured']:,.0f} legs/s |",
        "",
        *paragraph(
            f"The tests kill {100 * mutation['score']:.1f} % of a sample of {mutation['mutants_tested']} mutants "
            "([mutation.md](benchmarks/results/mutation.md), `python -m benchmarks.mutation`). "
            "Details: [docs/performance.md](docs/performance.md)."
        ),
    ]


def one_robot(throughput: Result) -> list[str]:
    """docs/performance.md's one-robot table and the step's time split under it."""
    rate, floor = throughput["steps_per_s"], throughput["floor"]
    us = throughput["per_step_us"]
    return [
        "| measurement | value |",
        "|---|---|",
        f"| `QuadTrot-v0` env steps/s, zero action | {rate['env_zero']:,.0f} "
        f"({throughput['real_time_factor']:.1f}× real time) |",
        f"| same, with the PI computing every action | {rate['env_pi']:,.0f} |",
        f"| raw `mj_step` of the same model, state sequence and substeps | {rate['raw_physics']:,.0f} |",
        "| env step through `gym.make` (its wrappers) / raw physics, median over rounds | "
        f"**{throughput['gym_make_overhead_ratio']:.3f}×** (floor ≤ {floor['gym_make_overhead_ratio_max']:g}: "
        f"{_met(floor['gym_make_overhead_ratio_met'])}) |",
        f"| env step unwrapped / raw physics | {throughput['overhead_ratio']:.3f}× best, "
        f"{throughput['overhead_ratio_median']:.3f}× median |",
        f"| Gymnasium `Ant-v5`, same run (its own dt 0.05 s) | {rate['ant_v5']:,.0f} |",
        "",
        *paragraph(
            f"Per step the env spends {throughput['python_overhead_us']:.1f} µs around {us['raw_physics']:.1f} µs "
            "of physics; the ground-contact sensors the step reads contacts from cost "
            f"{100 * (throughput['contact_sensor_cost_ratio'] - 1):.1f} % of the physics."
        ),
    ]


def batch_table(throughput: Result) -> list[str]:
    """docs/performance.md's batch table: every size and thread count of the run, the floors' row in bold."""
    floor = throughput["floor"]
    lines = [
        "| robots | threads | env steps/s | × raw mj_step, 1 thread | around the physics |",
        "|---|---|---|---|---|",
    ]
    for key, b in sorted(throughput["batch"].items(), key=lambda kv: _batch_size(kv[0])):
        speedup = f"{b['speedup_vs_raw_single_thread']:.2f}×"
        around = f"{100 * b['around_physics_share']:.1f} %"
        if key == floor["batch"]:
            speedup = f"**{speedup}** (floor ≥ {floor['batch_speedup_min']:g}×)"
            around = f"**{around}** (floor ≤ {100 * floor['around_physics_share_max']:g} %)"
        n, threads = _batch_size(key)
        lines.append(f"| {n} | {threads} | {b['env_steps_per_s']:,.0f} | {speedup} | {around} |")
    return lines


def _recipe_shape(text: str) -> str:
    """``"64 robots × 64 steps = 4,096 samples/update, 10 epochs of 8 minibatches of 512"`` ->
    ``"64 robots × 64 steps, 10 epochs of 8 × 512"``."""
    m = re.fullmatch(r"(.+ steps) = .+, (\d+ epochs of \d+) minibatches of (\d+)", text)
    if m is None:
        raise ValueError(f"unexpected recipe summary: {text!r}")
    return f"{m[1]}, {m[2]} × {int(m[3]):,}"


def training_table(training: Result) -> list[str]:
    """docs/performance.md's training table: PPO against the batch env alone, per recipe."""
    noise = next(iter(training["recipes"].values()))["env_alone"]["noise_std"]
    lines = [
        "| recipe | batch env alone, zero action | PPO | **PPO / env alone** | env alone, the first policy's "
        f"action noise (σ {noise:.2f}) | PPO / that |",
        "|---|---|---|---|---|---|",
    ]
    for i, (name, r) in enumerate(training["recipes"].items()):
        alone = r["env_alone"]["env_steps_per_s"]
        unit = " env steps/s" if i == 0 else ""
        lines.append(
            f"| `{name}`: {_recipe_shape(r['recipe'])} | {alone['zero']:,.0f}{unit} | "
            f"{r['ppo']['env_steps_per_s']:,.0f} | **{100 * r['ratio']['zero']:.0f} %** | {alone['noise']:,.0f} | "
            f"{100 * r['ratio']['noise']:.0f} % |"
        )
    return lines


def training_breakdown(training: Result) -> list[str]:
    """docs/performance.md's table of where PPO's wall time goes, per recipe."""
    lines = [
        "| recipe | env step | VecMonitor + VecNormalize | policy forward | buffer, tensors, GAE, loop "
        "| gradient updates |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in training["recipes"].items():
        s = {k: f"{100 * v:.0f} %" for k, v in r["ppo"]["share"].items()}
        lines.append(
            f"| `{name}` | {s['env_step']} | {s['vec_wrappers']} | {s['inference']} | {s['buffer_and_loop']} "
            f"| **{s['update']}** |"
        )
    return lines


def subproc_sentence(training: Result) -> list[str]:
    """docs/performance.md's comparison with SB3's subprocess workers."""
    sub = training["subproc"]
    speedups = " and ".join(f"**{x:.2f}×** (`{name}`)" for name, x in training["batch_speedup"].items())
    return paragraph(
        f"Against {sub['n_envs']} `SubprocVecEnv` workers with `ppo.yml` ({sub['n_envs']} × 2,048 steps), "
        f"{sub['env_steps_per_s']:,.0f} env "
        f"steps/s in the same run, the batch trains {speedups} as fast (floor ≥ "
        f"{training['floor']['batch_speedup_min']:g}×): PPO collects in the training process, one policy call "
        f"for all robots per step, instead of {sub['n_envs']} workers behind pipes."
    )


def _legs(n: int) -> str:
    """1000000 -> ``10⁶``; other counts with thousands separators."""
    exponent = len(str(n)) - 1
    if n != 10**exponent or exponent < 2:
        return f"{n:,}"
    return "10" + str(exponent).translate(str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹"))


def kinematics_sentence(kinematics: Result) -> list[str]:
    """docs/performance.md's batched FK/IK rates and the env's one-step IK time."""
    big = max((r for r in kinematics["rows"] if r["model"].startswith("robot")), key=lambda r: r["batch_legs"])
    solve = kinematics["single_call_latency_us"]["robot_solve_4_legs_us (env fast path)"]
    return paragraph(
        "[kinematics.md](../benchmarks/results/kinematics.md), `python -m benchmarks.bench_kinematics`, one "
        "core: `RobotKinematics` (the exact FK/IK of any ANYmal-like MjModel, vectorised over `(..., 4, 3)`) "
        f"solves {big['ik_legs_per_s']:,.0f} legs/s of IK and {big['fk_legs_per_s']:,.0f} of FK in batches of "
        f"{_legs(big['batch_legs'])} legs; the env's compiled one-step path `RobotKinematics.solve` takes {solve:.1f} µs "
        "for four legs."
    )


METHOD_MODULES = (
    "quadtrot_env.kinematics",
    "quadtrot_env.gait",
    "controllers.pi_attitude",
    "controllers.balance",
    "controllers.foot_placement",
    "controllers.terrain",
)
"""The modules of the method, in the mutation paragraph's order."""
REPORT_MODULES = ("quadtrot_env.experiment", "quadtrot_env.figures", "quadtrot_env.rendering")
"""The report, figure and rendering modules: run only by the long tests mutation runs leave out."""


def _killed_of(mutation: Result, modules: Sequence[str]) -> tuple[int, int]:
    counts = [mutation["modules"].get(m, {"counts": {}})["counts"] for m in modules]
    return sum(c.get("killed", 0) for c in counts), sum(sum(c.values()) for c in counts)


def mutation_paragraph(mutation: Result) -> list[str]:
    """docs/performance.md's mutation score, its interval and the split by kind of module."""
    lo, hi = mutation["score_ci95"]
    method_killed, method = _killed_of(mutation, METHOD_MODULES)
    report_killed, report = _killed_of(mutation, REPORT_MODULES)
    return paragraph(
        "[mutation.md](../benchmarks/results/mutation.md), `python -m benchmarks.mutation` (protocol in "
        f"[benchmarks.md](benchmarks.md#mutation-do-the-tests-bite)): of a seeded uniform sample of "
        f"{mutation['mutants_tested']} of the {mutation['mutants_in_targets']:,} mutants of `quadtrot_env/` and "
        f"`controllers/`, the tests kill **{100 * mutation['score']:.1f} %** (95 % Wilson interval "
        f"{100 * lo:.1f}-{100 * hi:.1f} %). In the modules of the method (kinematics, gait, PI, balance, foot "
        f"placement, terrain) {method_killed} of {method} are killed; the report, figure and rendering modules "
        f"({report} mutants, {report_killed or 'none'} killed) are run only by the long `quadtrot paper` and "
        "video tests, which mutation runs leave out. The surviving mutants are listed by name in mutation.md "
        "(`mutmut show NAME` prints each change)."
    )


# --- gait -------------------------------------------------------------------------------------------

MODEL_LABELS = {"ours": "ours", "menagerie": "Menagerie"}
GAIT_LABELS = {"paper": "paper (0.1 m/s)"}
DETAILED = ("ours", "paper")
"""The (model, gait) row that also says how the plain PI and the open loop fail."""


def _gait_rows(gait: Result) -> dict[tuple[str, str], dict[str, Result]]:
    """(model, gait) -> policy -> cell, in the result's order."""
    rows: dict[tuple[str, str], dict[str, Result]] = {}
    for key, cell in gait["results"].items():
        model, g, policy = key.split(" | ")
        rows.setdefault((model, g), {})[policy] = cell
    return rows


def _met_of(cell: Result) -> str:
    text = f"{cell['trot_floors_met']}/{cell['episodes']}"
    return f"**{text}**" if cell["trot_floors_met"] == cell["episodes"] else text


def _span(lo: float, hi: float, fmt: str) -> str:
    a, b = format(lo, fmt), format(hi, fmt)
    return a if a == b else f"{a}-{b}"


def _row_label(model: str, g: str) -> str:
    return f"{MODEL_LABELS.get(model, model)}, {GAIT_LABELS.get(g, g)}"


def readme_gait(gait: Result) -> list[str]:
    """README's trot-floor table: per model and gait, the episodes of each policy that trot."""
    lines = [
        "| model, gait | PI reference: trot floors met | paper's plain PI | open loop |",
        "|---|---|---|---|",
    ]
    for (model, g), cells in _gait_rows(gait).items():
        pi, plain, open_loop = _met_of(cells["pi"]), _met_of(cells["paper_pi"]), _met_of(cells["open_loop"])
        if (model, g) == DETAILED:
            lift = {p: c["min_swing_lift_mm"]["mean"] for p, c in cells.items()}
            pi += f" (lowest swing {lift['pi']:.0f} mm, pairs {cells['pi']['diagonal_agreement']['mean']:.2f})"
            plain += f" (lowest swing {lift['paper_pi']:.0f} mm)"
            open_loop += f" ({lift['open_loop']:.0f} mm)"
        lines.append(f"| {_row_label(model, g)} | {pi} | {plain} | {open_loop} |")
    return lines


def reproduction_gait(gait: Result) -> list[str]:
    """docs/reproduction.md's trot table: the PI's gait measures per model and gait beside the others' floors."""
    lines = [
        "| model, gait | PI reference: trot floors met | lowest swing lift | duty | diagonal pairs | stance slip "
        "| paper's plain PI | open loop |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (model, g), cells in _gait_rows(gait).items():
        pi = cells["pi"]
        lift = _span(pi["min_swing_lift_mm"]["min"], pi["min_swing_lift_mm"]["max"], ".0f")
        duty = _span(pi["min_duty"]["min"], pi["max_duty"]["max"], ".2f")
        plain, open_loop = _met_of(cells["paper_pi"]), _met_of(cells["open_loop"])
        if (model, g) == DETAILED:
            p, o = cells["paper_pi"], cells["open_loop"]
            plain += (
                f" (hind lift {p['min_swing_lift_mm']['mean']:.0f} mm, pairs {p['diagonal_agreement']['mean']:.2f})"
            )
            open_loop += f" ({o['min_swing_lift_mm']['mean']:.0f} mm, {o['diagonal_agreement']['mean']:.2f})"
        lines.append(
            f"| {_row_label(model, g)} | {_met_of(pi)} | {lift} mm | {duty} | {pi['diagonal_agreement']['mean']:.2f} "
            f"| {100 * pi['stance_slip_median_mps']['mean']:.1f} cm/s | {plain} | {open_loop} |"
        )
    return lines


# --- push recovery -------------------------------------------------------------------------------

_NO_RECOVERY: dict[str, Any] = {
    "lean_limit": 0.17,
    "pushed_lean_limit": 0.17,
    "brace": False,
    "widening": [0.0, 0.0],
    "step_out": 0.0,
    "quick": 1,
    "ki_scale": 1.0,
    "kick": 0.0,
    "push_hold": 0.6,
    "ki": None,
}
_WIDER = {"widening": [0.05, 0.07]}
_BRACE = {"pushed_lean_limit": 0.1, "brace": True}
_STACK = {**_BRACE, **_WIDER}
PUSH_STEPS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("none (the PI's own limits)", {}),
    ("wider stance alone", _WIDER),
    ("brace + lower lean limit", _BRACE),
    ("brace + lower lean limit + wider stance", _STACK),
    ("+ quick steps (three-fold)", {**_STACK, "quick": 3}),
    ("+ softer integral", {**_STACK, "quick": 3, "ki_scale": 0.25}),
    ("+ odometry trigger", {**_STACK, "quick": 3, "ki_scale": 0.25, "kick": 0.45}),
    ("+ five-fold quick steps (the defaults)", {**_STACK, "quick": 5, "ki_scale": 0.25, "kick": 0.45}),
)
"""docs/controllers.md's steps of push recovery, each added on the one before, as changes to no recovery;
the last is the defaults."""


def _push_row(rows: list[Result], changes: dict[str, Any]) -> Result:
    settings = {**_NO_RECOVERY, **changes}
    found = [r for r in rows if all(r.get(k) == v for k, v in settings.items())]
    if len(found) != 1:
        raise ValueError(f"{len(found)} rows of tune_push.json have the settings {settings}")
    return found[0]


def push_recovery(tune_push: Result) -> list[str]:
    """docs/controllers.md's push-recovery evidence: falls per seed set and the undisturbed tilt, step by step."""
    lines = ["| push recovery | falls | worst undisturbed RMS tilt |", "|---|---|---|"]
    for i, (label, changes) in enumerate(PUSH_STEPS):
        row = _push_row(tune_push["rows"], changes)
        falls = " / ".join(str(row[s]["falls"]) for s in tune_push["seeds"])
        if i == len(PUSH_STEPS) - 1:
            label, falls = f"**{label}**", f"**{falls}**"
        lines.append(f"| {label} | {falls} | {row['slow_max_rms_tilt_deg']:.2f}° |")
    return lines


# --- blocks written by their own scripts, registered so that one command renders them all ------------


def scorecard(_: Result) -> list[str]:
    from quadtrot_env.benchmark.references import readme_scorecard

    return readme_scorecard()  # checks the file's suite fingerprint too


def rl_statistics(result: Result) -> list[str]:
    from benchmarks.rl_statistics import readme_table

    return readme_table(result)


def joystick_floors(result: Result) -> list[str]:
    from benchmarks.joystick_floors import readme_summary

    return paragraph(readme_summary(result))


def _results(*names: str) -> tuple[str, ...]:
    return tuple(f"{RESULTS}/{name}.json" for name in names)


BLOCKS: dict[str, Block] = {
    "scorecard": Block("README.md", ("quadtrot_env/benchmark/references/quick-v1.json",), scorecard),
    "rl-statistics": Block("docs/training.md", _results("rl_statistics"), rl_statistics),
    "rl-statistics-joystick": Block("README.md", _results("rl_statistics_joystick"), rl_statistics),
    "joystick-floors": Block("README.md", _results("joystick_floors"), joystick_floors),
    "gait": Block("README.md", _results("gait"), readme_gait),
    "speed": Block("README.md", _results("throughput", "training_throughput", "kinematics", "mutation"), readme_speed),
    "gait-measures": Block("docs/reproduction.md", _results("gait"), reproduction_gait),
    "push-recovery": Block("docs/controllers.md", _results("tune_push"), push_recovery),
    "one-robot": Block("docs/performance.md", _results("throughput"), one_robot),
    "batch": Block("docs/performance.md", _results("throughput"), batch_table),
    "training": Block("docs/performance.md", _results("training_throughput"), training_table),
    "training-breakdown": Block("docs/performance.md", _results("training_throughput"), training_breakdown),
    "subproc": Block("docs/performance.md", _results("training_throughput"), subproc_sentence),
    "kinematics": Block("docs/performance.md", _results("kinematics"), kinematics_sentence),
    "mutation": Block("docs/performance.md", _results("mutation"), mutation_paragraph),
}
"""Block name -> where it is, what it reads and who writes it."""


def lines_of(name: str, root: Path = ROOT) -> list[str]:
    """Block ``name``'s lines from the result files under ``root``."""
    block = BLOCKS[name]
    return block.write(*(json.loads((root / s).read_text()) for s in block.sources))


def render(root: Path = ROOT) -> dict[str, str]:
    """Every registered file under ``root`` (relative path -> text) with its blocks rendered."""
    texts: dict[str, str] = {}
    for name, block in BLOCKS.items():
        text = texts.get(block.file) or (root / block.file).read_text()
        texts[block.file] = replace_block(text, name, lines_of(name, root))
    return texts


def stale(root: Path = ROOT) -> list[str]:
    """The blocks whose committed text is not what their result files render."""
    out = []
    for name, block in BLOCKS.items():
        text = (root / block.file).read_text()
        if replace_block(text, name, lines_of(name, root)) != text:
            out.append(f"{name} ({block.file})")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 naming the stale blocks")
    parser.add_argument("--root", type=Path, default=ROOT, help="the repository (default %(default)s)")
    args = parser.parse_args(argv)
    if args.check:
        found = stale(args.root)
        for name in found:
            print(f"stale: {name}; render it: python -m benchmarks.docs_tables", file=sys.stderr)
        return 1 if found else 0
    for file, text in render(args.root).items():
        if (args.root / file).read_text() != text:
            (args.root / file).write_text(text)
            print(f"wrote {file}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
