"""RL agents against the classical controllers, with the statistics of Agarwal et al. (2021, rliable).

Usage: python -m benchmarks.rl_statistics [--env-id ID] [--methods NAME=DIR ...] [--episodes 10] [--workers 2]

A *method* is a folder of agents, one ``seed_*`` folder per training seed (default: every such
folder under ``benchmarks/agents`` whose agents are for ``--env-id``, ``QuadTrot-v0`` unless told).
All agents of a run must be for one env id; the *tasks* are
that env's cases (:data:`TASKS`), each with a raw score where lower is better (RMS tilt in deg on
``QuadTrot-v0``; tracking error ``e_v + 0.3·e_ω`` on the joystick, with ``e_v`` the mean planar
velocity error in m/s and ``e_ω`` the mean yaw-rate error in rad/s over the trot). The classical
controllers (open loop, PI, FootPlacementPI) run every task as rows beside the methods.

Every policy runs the same held-out episodes, seeds :data:`HELD_OUT_SEEDS` onward (training used
its ``--seed`` and the in-training evaluation seeds 1000-1004; see docs/benchmarks.md, "Seed splits").

Statistics (all from rliable):

* a method's score on a task is, per training seed, the mean over the held-out episodes of the raw
  score, normalised by the reference's (:data:`REFERENCE`, the PI): ``s = raw_ref / raw``, so the
  PI scores 1 and higher is better; ``scores`` in the JSON are the per-seed means over tasks;
* the aggregate is the interquartile mean (IQM) over the (training seed × task) matrix, with a
  95 % stratified-bootstrap percentile interval over training seeds (runs resampled within each
  task, :func:`interval`);
* a classical controller has no training seeds: its rows bootstrap over the held-out episodes;
* the probability of improvement ``P(method > controller)`` (Mann-Whitney over training seeds,
  averaged over tasks) with its interval, and performance profiles (fraction of runs above τ).

Writes ``benchmarks/results/{stem}.{json,md}`` and ``{stem}_{iqm,profile,curves}.png``, with the stem
of the env id (:data:`STEMS`); the curves are the in-training evaluations with the classical
controllers' scores on the same seeds as lines. :func:`readme_table` is the table
``python -m benchmarks.docs_tables`` renders from the JSON (blocks ``rl-statistics``, ``rl-statistics-joystick``).
Loading an SB3 agent unpickles Python objects: only load trusted files.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import RESULTS, machine, write_results
from quadtrot_env import ENV_ID, JOYSTICK_ENV_ID
from quadtrot_env.benchmark import policies as specs
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.policies import LADDER
from quadtrot_env.benchmark.runner import run_episodes

AGENT_ROOT = Path(__file__).resolve().parent / "agents"
STEMS = {ENV_ID: "rl_statistics", JOYSTICK_ENV_ID: "rl_statistics_joystick"}
"""Per env id, the stem of its result files and of its episodes file's folder."""
EPISODE_METRICS = ("score", "fell", "trots", "rms_attitude_deg")
"""What :func:`collect` keeps of every episode."""
HELD_OUT_SEEDS = 9000
"""First held-out seed (used by no tuning, training or other benchmark)."""
EPISODES = 10
REPS = 5000
"""Bootstrap replications of every interval."""
CI_SIZE = 0.95
BOOTSTRAP_SEED = 0
REFERENCE = "pi"
CLASSICAL = LADDER
"""The classical rows: the ladder, by CLI name."""
YAW_WEIGHT = 0.3
"""Weight of the yaw-rate error (rad/s) in the joystick's tracking score (1 rad/s ≈ 0.3 m/s)."""
PROFILE_TAUS = np.linspace(0.0, 2.0, 81)


def rms_tilt(m: dict[str, float]) -> float:
    return m["rms_attitude_deg"]


def tracking(m: dict[str, float]) -> float:
    return m["tracking_error_mps"] + YAW_WEIGHT * m["yaw_rate_error_radps"]


@dataclass(frozen=True)
class Task:
    """One case of the benchmark: env kwargs on top of the policy's own, and its raw score."""

    name: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    score: Callable[[dict[str, float]], float] = rms_tilt


HARD_JOYSTICK = {"push_force": 400.0, "push_duration": 0.1, "push_interval": 3.0, "domain_randomization": True}
TASKS: dict[str, tuple[Task, ...]] = {
    "QuadTrot-v0": (
        Task("flat", {"scenario": "flat"}),
        Task("push", {"scenario": "push"}),
        Task("payload", {"scenario": "payload"}),
        Task("push+payload", {"scenario": "push", "payload_mass": 10.0, "payload_offset": 0.1}),
    ),
    "QuadTrotJoystick-v0": (
        Task("flat", {}, tracking),
        Task("hard", HARD_JOYSTICK, tracking),
    ),
}
"""The cases of each env id; every policy runs each with the same seeds."""
SCORE_NAMES = {"QuadTrot-v0": "RMS tilt (deg)", "QuadTrotJoystick-v0": "tracking error e_v + 0.3·e_ω"}

# --- statistics (pure; tested on synthetic scores) ------------------------------------------------


def normalise(raw: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Lower-is-better raw scores ``(runs, tasks)`` as ``reference / raw`` per task (``reference``
    ``(tasks,)``): 1 is the reference, 2 is half its score; a raw score of 0 is refused."""
    raw = np.asarray(raw, dtype=np.float64)
    if np.any(raw <= 0) or np.any(np.asarray(reference) <= 0):
        raise ValueError(f"raw scores must be > 0 to normalise; got min {raw.min()} (reference {reference})")
    return np.asarray(reference, dtype=np.float64)[None, :] / raw


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean over every entry of ``scores`` (rliable's ``aggregate_iqm``)."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(np.asarray(scores, dtype=np.float64)))


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """``P(X > Y)`` of two ``(runs, tasks)`` matrices, averaged over tasks (rliable's)."""
    from rliable import metrics

    return float(metrics.probability_of_improvement(x, y))


def stratified_resample(matrix: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One stratified bootstrap resample of ``(runs, tasks)``: each task's runs drawn with
    replacement, independently of the other tasks (rliable's ``StratifiedBootstrap``)."""
    runs, tasks = matrix.shape
    return matrix[rng.integers(0, runs, size=(runs, tasks)), np.arange(tasks)]


def interval(fn: Callable[..., float], matrices: Sequence[np.ndarray], reps: int = REPS) -> tuple[float, list[float]]:
    """``fn(*matrices)`` and its 95 % stratified-bootstrap percentile interval (each matrix
    resampled on its own; seeded, so the same scores give the same interval).

    rliable's own ``get_interval_estimates`` cannot run on today's ``arch`` (its bootstrap passes
    ``random_state``, which arch no longer takes), so the resampling is done here, as rliable does it."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    mats = [np.asarray(m, dtype=np.float64) for m in matrices]
    boot = np.array([fn(*(stratified_resample(m, rng) for m in mats)) for _ in range(reps)])
    lo, hi = np.percentile(boot, [50 * (1 - CI_SIZE), 50 * (1 + CI_SIZE)])
    return float(fn(*mats)), [float(lo), float(hi)]


def profile(matrix: np.ndarray, reps: int = 500) -> tuple[np.ndarray, np.ndarray]:
    """Performance profile: the fraction of (run, task) scores above each of :data:`PROFILE_TAUS`
    (rliable's score distribution), and its 95 % interval ``(2, taus)``."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)

    def fractions(m: np.ndarray) -> np.ndarray:
        return (m.ravel()[:, None] > PROFILE_TAUS[None, :]).mean(axis=0)

    boot = np.array([fractions(stratified_resample(matrix, rng)) for _ in range(reps)])
    return fractions(matrix), np.percentile(boot, [50 * (1 - CI_SIZE), 50 * (1 + CI_SIZE)], axis=0)


# --- episodes ---------------------------------------------------------------------------------------


def methods_under(root: Path) -> dict[str, list[Path]]:
    """Every folder under ``root`` holding ``seed_*`` agent folders: method name → its agents."""
    found = {}
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        seeds = sorted(p for p in folder.glob("seed_*") if (p / "model.zip").is_file())
        if seeds:
            found[folder.name] = seeds
    return found


def env_ids(agents: Sequence[Path]) -> set[str]:
    """The env ids the agents were trained on (their ``env_id.txt``)."""
    from quadtrot_env.agents import ENV_ID_FILE

    return {(a / ENV_ID_FILE).read_text().strip() for a in agents}


def env_id_of(agents: Sequence[Path]) -> str:
    ids = env_ids(agents)
    if len(ids) != 1:
        raise ValueError(f"the agents are for different envs {sorted(ids)}; compare one env id at a time")
    (env_id,) = ids
    if env_id not in TASKS:
        raise ValueError(f"no tasks for env id {env_id!r}; known: {sorted(TASKS)}")
    return env_id


def task_episode(env_id: str, task_index: int, policy: str, seed: int) -> Episode:
    """One held-out episode of ``policy`` (a classical name or an agent folder) on a task, as
    ``quadtrot benchmark`` builds it (:mod:`quadtrot_env.benchmark.policies`: an agent keeps its
    own settings under the task's world)."""
    task = TASKS[env_id][task_index]
    key = f"{policy}|{task.name}|{seed}"
    return Episode(key, specs.resolve(policy), task.name, env_id, task.env_kwargs, seed, "survive")


def task_metrics(env_id: str, task_index: int, record: dict[str, Any]) -> dict[str, float]:
    """An episode's metrics with the task's raw ``score`` (``trots``: the runner's trot floors)."""
    m = record["metrics"]
    return m | {"score": TASKS[env_id][task_index].score(m)}


def run_episode(env_id: str, task_index: int, policy: str, seed: int) -> dict[str, float]:
    """:func:`task_metrics` of one :func:`task_episode`, on its own (a check or a test)."""
    (record,) = run_episodes([task_episode(env_id, task_index, policy, seed)], progress=False)
    return task_metrics(env_id, task_index, record)


def collect(env_id: str, policies: list[str], episodes: int, workers: int) -> dict[str, np.ndarray]:
    """Per policy, the episodes' ``(tasks, episodes)`` metric rows, as a dict of arrays by metric."""
    seeds = range(HELD_OUT_SEEDS, HELD_OUT_SEEDS + episodes)
    n_tasks = len(TASKS[env_id])
    jobs = [(t, p, s) for p in policies for t in range(n_tasks) for s in seeds]
    records = run_episodes([task_episode(env_id, *job) for job in jobs], workers, desc="episodes")
    rows = iter(task_metrics(env_id, t, r) for (t, _, _), r in zip(jobs, records, strict=True))
    out = {}
    for p in policies:
        grid = [[next(rows) for _ in seeds] for _ in range(n_tasks)]
        out[p] = {k: np.array([[m[k] for m in task] for task in grid]) for k in EPISODE_METRICS}
    return out


def episodes_file(env_id: str) -> Path:
    """Where the episodes' scores of an env id are kept (a run artifact), for ``--reuse``."""
    return Path("runs") / STEMS[env_id] / "episodes.json"


# --- learning curves ---------------------------------------------------------------------------------


def learning_curve(agent: Path, key: str) -> np.ndarray:
    """An agent's in-training evaluations ``(evals, 3)``: env steps, wall time (s), ``eval/agent_{key}``,
    from its run's ``progress.csv`` files (empty when it has none)."""
    from quadtrot_env.train import progress_files, read_progress

    rows = [r for r in read_progress(progress_files(agent)) if f"eval/agent_{key}" in r]
    return np.array(
        [[r["time/total_timesteps"], r.get("time/time_elapsed", np.nan), r[f"eval/agent_{key}"]] for r in rows]
    )


def common_evaluations(curves: Sequence[np.ndarray]) -> np.ndarray:
    """The evaluations every curve logged, matched on env steps: ``(evals, seeds, 3)`` (env steps,
    wall time, score), in step order. A run stopped and resumed can miss an evaluation another seed
    has, so position alone does not match them."""
    if not curves or any(len(c) == 0 for c in curves):
        return np.zeros((0, len(curves), 3))
    steps = sorted(set.intersection(*(set(c[:, 0].tolist()) for c in curves)))
    return np.array([[c[np.flatnonzero(c[:, 0] == s)[0]] for c in curves] for s in steps]).reshape(-1, len(curves), 3)


def time_to_beat(curves: Sequence[np.ndarray], reference: float) -> dict[str, float] | None:
    """When a method first beats ``reference`` (lower is better): the first evaluation (of those
    every seed logged) at which the IQM over training seeds of the logged score is below it, with
    that evaluation's env steps and median wall time over seeds; ``None`` when it never does (or
    nothing was logged)."""
    for at in common_evaluations(curves):
        if iqm(at[:, 2]) < reference:
            return {"env_steps": float(at[0, 0]), "wall_s": float(np.median(at[:, 1]))}
    return None


def iqm_curve(curves: Sequence[np.ndarray]) -> list[list[float]]:
    """``[env steps, IQM over seeds]`` at each evaluation every seed logged."""
    return [[float(at[0, 0]), iqm(at[:, 2])] for at in common_evaluations(curves)]


def second_half_change(curve: list[list[float]], start: float = 0.0) -> float | None:
    """Relative change of the IQM from the evaluation nearest half way from ``start`` (env steps:
    the last curriculum stage's first step) to the last evaluation, to the last (negative: still
    improving, for a lower-is-better score); ``None`` with fewer than two evaluations after ``start``."""
    curve = [c for c in curve if c[0] > start]
    if len(curve) < 2:
        return None
    steps = np.array([c[0] for c in curve])
    half = int(np.argmin(np.abs(steps - (start + steps[-1]) / 2)))
    if half == len(curve) - 1:
        return None
    return curve[-1][1] / curve[half][1] - 1.0


def stage_starts(agents: Sequence[str | Path]) -> list[list[int]]:
    """Per agent, the env steps at which its run began each curriculum stage after the first
    (``stages.json``; empty for a run of one stage). Seeds branched at their own agents
    (``--from-agent``) start their stages at different steps."""
    from quadtrot_env.train import read_stages

    return [[s["from_env_steps"] for s in read_stages(Path(a))[1:]] for a in agents]


def method_curves(env_id: str, methods: dict[str, list[str]]) -> dict[str, list[np.ndarray]]:
    """Per method, each agent's :func:`learning_curve` of the env id's in-training evaluation key."""
    from quadtrot_env.train_eval import EVAL_TASKS

    key = EVAL_TASKS[env_id].key
    return {name: [learning_curve(Path(a), key) for a in agents] for name, agents in methods.items()}


def curve_statistics(
    env_id: str,
    curves: dict[str, list[np.ndarray]],
    references: dict[str, float],
    stages: dict[str, list[list[int]]] | None = None,
) -> dict[str, Any]:
    """Per method with logged evaluations (``curves``: :func:`method_curves`), when its IQM first
    passes each classical controller's score on the in-training evaluation's own seeds
    (``references``, on the first curriculum stage's scenario, so read against each seed's
    first-stage evaluations only), its IQM curve, and how much each seed's score moved over the
    second half of its own last stage, with their median (``stages``: per method, each seed's
    :func:`stage_starts`; none: one stage)."""
    from quadtrot_env.train_eval import EVAL_TASKS

    key = EVAL_TASKS[env_id].key
    out = {}
    for name, runs in curves.items():
        if all(len(c) for c in runs):
            starts = (stages or {}).get(name) or [[] for _ in runs]
            first = [c[c[:, 0] <= s[0]] if s else c for c, s in zip(runs, starts, strict=True)]
            changes = [
                second_half_change(c[:, [0, 2]].tolist(), s[-1] if s else 0.0)
                for c, s in zip(runs, starts, strict=True)
            ]
            known = [c for c in changes if c is not None]
            out[name] = {
                "key": key,
                **{c: time_to_beat(first, ref) for c, ref in references.items()},
                "iqm_curve": iqm_curve(runs),
                "stage_starts": starts,
                "seed_second_half_changes": changes,
                "second_half_change": float(np.median(known)) if known else None,
            }
    return out


def eval_references(env_id: str, agent: str) -> dict[str, float]:
    """Each classical controller's in-training evaluation score (the default evaluation seeds, the
    agent's env of its first curriculum stage without its residual), the bar its learning curve is
    read against."""
    import gymnasium as gym

    from quadtrot_env.agents import load_agent
    from quadtrot_env.benchmark import policies
    from quadtrot_env.train import STAGES_FILE, read_stages
    from quadtrot_env.train_eval import DEFAULT_EVAL_EPISODES, EVAL_TASKS, eval_seeds

    task = EVAL_TASKS[env_id]
    # the scenario the curves start on: a staged run's first stage, else the agent's own (which
    # load_agent also finds in an rl-zoo3 folder)
    staged = (Path(agent) / STAGES_FILE).is_file()
    kwargs = read_stages(Path(agent))[0]["env_kwargs"] if staged else load_agent(agent).env_kwargs
    env = gym.make(env_id, **{**kwargs, "base_policy": "trot"})
    seeds = eval_seeds(DEFAULT_EVAL_EPISODES)
    try:
        return {c: task.score(env, policies.build(policies.resolve(c), env), seeds)[task.key] for c in CLASSICAL}
    finally:
        env.close()


def logged(methods: dict[str, list[str]]) -> bool:
    from quadtrot_env.train import progress_files

    return any(progress_files(Path(a)) for agents in methods.values() for a in agents)


def fingerprint(policy: str) -> str:
    """What a kept episode of ``policy`` is valid for (:func:`~quadtrot_env.benchmark.policies.fingerprint`:
    an agent by its files' bytes, a controller by name): after changing a controller's code, run
    without ``--reuse``."""
    kind = "classical" if policy in specs.LADDER else "agent"
    return specs.fingerprint(specs.PolicySpec(Path(policy).name, kind, policy))


def save_episodes(path: Path, episodes: dict[str, dict[str, np.ndarray]]) -> None:
    """Keep the episodes' scores, each policy's with its :func:`fingerprint`, before any statistics run."""
    path.parent.mkdir(parents=True, exist_ok=True)
    kept = {
        p: {"fingerprint": fingerprint(p), "rows": {k: v.tolist() for k, v in rows.items()}}
        for p, rows in episodes.items()
    }
    path.write_text(json.dumps(kept))


def load_episodes(path: Path, policies: list[str], episodes: int) -> dict[str, dict[str, np.ndarray]]:
    """The kept episodes of those ``policies`` whose fingerprint is unchanged and that ran
    ``episodes`` episodes per task (``--reuse``); the others are for :func:`collect` to run."""
    if not path.is_file():
        return {}
    kept = json.loads(path.read_text())
    out = {}
    for p in policies:
        entry = kept.get(p)
        if isinstance(entry, dict) and entry.get("fingerprint") == fingerprint(p):
            rows = {k: np.array(v) for k, v in entry["rows"].items()}
            if rows["score"].shape[1] == episodes:
                out[p] = rows
    return out


# --- the table --------------------------------------------------------------------------------------


def statistics(
    env_id: str, methods: dict[str, list[str]], episodes: dict[str, dict[str, np.ndarray]], reps: int = REPS
) -> dict[str, Any]:
    """The JSON of this benchmark from the episodes of :func:`collect` (classical names and agent
    folders as keys; ``methods`` groups the folders by method)."""
    reference = episodes[REFERENCE]["score"].mean(axis=1)  # (tasks,)
    groups = {name: [name] for name in CLASSICAL} | methods
    # a controller as one run: the reference over its per-task mean score (the PI's is exactly 1)
    single = {c: normalise(episodes[c]["score"].mean(axis=1)[None], reference) for c in CLASSICAL}
    out: dict[str, Any] = {}
    for name, runs in groups.items():
        classical = name in CLASSICAL
        if classical:  # no training seeds: the held-out episodes are the runs
            matrix = normalise(episodes[name]["score"].T, reference)
        else:
            matrix = normalise(np.stack([episodes[a]["score"].mean(axis=1) for a in runs]), reference)
        out[name] = {
            "kind": "classical" if classical else "rl",
            "training_seeds": 0 if classical else len(runs),
            "scores": (single[name] if classical else matrix).mean(axis=1).tolist(),
            "score_matrix": matrix.tolist(),
            **dict(zip(("iqm", "ci95"), interval(iqm, [matrix], reps), strict=True)),
            **_outcomes(env_id, [episodes[r] for r in runs]),
        }
        if not classical:
            out[name]["probability_of_improvement"] = {
                c: dict(
                    zip(("p", "ci95"), interval(probability_of_improvement, [matrix, single[c]], reps), strict=True)
                )
                for c in CLASSICAL
            }
    return {
        "task": env_id,
        "score": f"{REFERENCE}-normalised {SCORE_NAMES[env_id]}: raw_{REFERENCE} / raw (higher is better)",
        "tasks": [t.name for t in TASKS[env_id]],
        "held_out_seeds": [HELD_OUT_SEEDS, HELD_OUT_SEEDS + episodes[REFERENCE]["score"].shape[1] - 1],
        "bootstrap": {"reps": reps, "ci": CI_SIZE, "method": "stratified percentile", "seed": BOOTSTRAP_SEED},
        "methods": out,
    }


def _outcomes(env_id: str, runs: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Raw score and RMS tilt per task (means over runs and episodes), falls and the share of
    trotting episodes, and each run's own (``per_run``, in the order of ``runs``)."""
    names = [t.name for t in TASKS[env_id]]
    fell = np.concatenate([r["fell"].ravel() for r in runs])

    def per_task(key: str) -> dict[str, float]:
        return dict(zip(names, np.mean([r[key].mean(axis=1) for r in runs], axis=0).tolist(), strict=True))

    return {
        "raw_per_task": per_task("score"),
        "rms_tilt_deg_per_task": per_task("rms_attitude_deg"),
        "falls": int(fell.sum()),
        "episodes": int(fell.size),
        "trot_fraction": float(np.mean([r["trots"].mean() for r in runs])),
        "per_run": [_run_outcome(names, r) for r in runs],
    }


def _run_outcome(names: list[str], run: dict[str, np.ndarray]) -> dict[str, Any]:
    """One run's raw score and RMS tilt per task (means over its episodes) and its falls."""
    return {
        "raw_per_task": dict(zip(names, run["score"].mean(axis=1).tolist(), strict=True)),
        "rms_tilt_deg_per_task": dict(zip(names, run["rms_attitude_deg"].mean(axis=1).tolist(), strict=True)),
        "falls": int(run["fell"].sum()),
        "episodes": int(run["fell"].size),
    }


def markdown(result: dict[str, Any], methods: dict[str, list[str]], figures: Sequence[str]) -> list[str]:
    tasks, rows = result["tasks"], result["methods"]
    lo, hi = result["held_out_seeds"]
    lines = [
        f"# RL against the classical controllers on {result['task']} (rliable)",
        "",
        f"Score: {result['score']}; IQM over (run × task) with a 95 % stratified-bootstrap interval "
        f"({result['bootstrap']['reps']} resamples). Tasks: {', '.join(tasks)}. Held-out seeds {lo}-{hi}. "
        "RL runs are training seeds (each the mean over the held-out episodes); a classical "
        "controller has none, so its interval is over the held-out episodes.",
        "",
        "| policy | training seeds | IQM [95 % CI] | per-seed scores | falls | trots | "
        + " | ".join(f"raw {t}" for t in tasks)
        + " | "
        + " | ".join(f"RMS tilt {t} (deg)" for t in tasks)
        + " |",
        "|---" * (6 + 2 * len(tasks)) + "|",
    ]
    for name, row in rows.items():
        lo_ci, hi_ci = row["ci95"]
        seeds = ", ".join(f"{s:.3f}" for s in row["scores"])
        raw = " | ".join(f"{row['raw_per_task'][t]:.3f}" for t in tasks)
        tilt = " | ".join(f"{row['rms_tilt_deg_per_task'][t]:.2f}" for t in tasks)
        lines.append(
            f"| {name} | {row['training_seeds'] or '-'} | {row['iqm']:.3f} [{lo_ci:.3f}, {hi_ci:.3f}] | {seeds} | "
            f"{row['falls']}/{row['episodes']} | {100 * row['trot_fraction']:.0f} % | {raw} | {tilt} |"
        )
    lines += ["", "| method | P(method > controller) [95 % CI] |", "|---|---|"]
    for name, row in rows.items():
        for c, p in row.get("probability_of_improvement", {}).items():
            lines.append(f"| {name} vs {c} | {p['p']:.2f} [{p['ci95'][0]:.2f}, {p['ci95'][1]:.2f}] |")
    for name, t in result.get("time_to_beat", {}).items():
        if t is not None:
            lines.append(
                f"| {name}: first beats | " + "; ".join(_beat_text(c, t[c]) for c in CLASSICAL if c in t) + " |"
            )
            if t.get("second_half_change") is not None:
                last_steps, last = t["iqm_curve"][-1]
                staged = any(t.get("stage_starts") or [])
                half = "the second half of its last curriculum stage" if staged else "the second half"
                seeds = ", ".join("-" if c is None else f"{100 * c:+.1f}" for c in t["seed_second_half_changes"])
                lines.append(
                    f"| {name}: learning curve | IQM {last:.3f} at {last_steps:,.0f} env steps (the last evaluation "
                    f"every seed logged); each seed's score moved {seeds} % over {half}, median "
                    f"{100 * t['second_half_change']:+.1f} % |"
                )
    command = "python -m benchmarks.rl_statistics" + ("" if result["task"] == ENV_ID else f" --env-id {result['task']}")
    lines += ["", *(f"![{f}]({f})" for f in figures), "", f"Produced by `{command}`."]
    return lines


def _beat_text(controller: str, when: dict[str, float] | None) -> str:
    if when is None:
        return f"{controller} never (in-training evaluation IQM)"
    return f"{controller} at {when['env_steps']:,.0f} env steps ({when['wall_s'] / 60:.0f} min)"


LABELS = {"open-loop": "open loop", "pi": "PI", "foot-placement": "FootPlacementPI"}


def readme_table(result: dict[str, Any]) -> list[str]:
    """The README's table of a result: IQM, raw score per task, trotting episodes, falls, and each
    method's probability of improvement over the reference."""
    tasks = result["tasks"]
    head = f"| policy | IQM [95 % CI] | {' / '.join(tasks)} | episodes that trot | falls | P(> {LABELS[REFERENCE]}) |"
    lines = [head, "|---|---|---|---|---|---|"]
    digits = 3 if result["task"] == JOYSTICK_ENV_ID else 2  # tracking errors of 0.1 m/s, tilts of 1 deg
    for name, row in result["methods"].items():
        label = LABELS.get(name, f"{name}, {row['training_seeds']} seeds")
        raw = " / ".join(f"{row['raw_per_task'][t]:.{digits}f}" for t in tasks)
        p = row.get("probability_of_improvement", {}).get(REFERENCE)
        better = f"{p['p']:.2f} [{p['ci95'][0]:.2f}, {p['ci95'][1]:.2f}]" if p else "-"
        lines.append(
            f"| {label} | {row['iqm']:.3f} [{row['ci95'][0]:.3f}, {row['ci95'][1]:.3f}] | {raw} | "
            f"{100 * row['trot_fraction']:.0f} % | {row['falls']}/{row['episodes']} | {better} |"
        )
    return lines


def plot_iqm(result: dict[str, Any], path: Path) -> None:
    import matplotlib.pyplot as plt

    rows = result["methods"]
    names = list(rows)
    fig, ax = plt.subplots(figsize=(7, 0.5 + 0.45 * len(names)))
    for k, name in enumerate(names):
        lo, hi = rows[name]["ci95"]
        color = "tab:gray" if rows[name]["kind"] == "classical" else "tab:red"
        ax.barh(k, hi - lo, left=lo, height=0.6, color=color, alpha=0.35)
        ax.plot([rows[name]["iqm"]] * 2, [k - 0.3, k + 0.3], color=color, lw=2)
    ax.axvline(1.0, color="k", lw=0.8, ls=":")
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel(f"IQM of the {REFERENCE}-normalised score (95 % CI); {REFERENCE} = 1, higher is better")
    ax.set_title(f"{result['task']}: {', '.join(result['tasks'])}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_profiles(matrices: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    curves = {name: profile(m) for name, m in matrices.items()}
    point, ci = {k: v[0] for k, v in curves.items()}, {k: v[1] for k, v in curves.items()}
    fig, ax = plt.subplots(figsize=(7, 4))
    plot_utils.plot_performance_profiles(
        point, PROFILE_TAUS, performance_profile_cis=ci, ax=ax, xlabel=rf"{REFERENCE}-normalised score ($\tau$)"
    )
    ax.legend(ax.get_lines()[: len(point)], list(point), loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_curves(
    env_id: str,
    curves: dict[str, list[np.ndarray]],
    references: dict[str, float],
    path: Path,
    stages: dict[str, list[list[int]]] | None = None,
) -> None:
    """Each method's in-training evaluations (``curves``: :func:`method_curves`) against env steps
    (its seeds thin, their IQM thick) with each classical controller's score on the same evaluation
    seeds (the first curriculum stage's scenario) as a horizontal line, and a dotted vertical line
    where one of a method's seeds begins its next curriculum stage (``stages``)."""
    import matplotlib.pyplot as plt

    from quadtrot_env.train_eval import EVAL_TASKS

    key = EVAL_TASKS[env_id].key
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (name, runs) in enumerate(curves.items()):
        color = f"C{k}"
        for c in runs:
            if len(c):
                ax.plot(c[:, 0], c[:, 2], color=color, lw=0.6, alpha=0.4)
        curve = np.array(iqm_curve(runs))
        if len(curve):
            ax.plot(curve[:, 0], curve[:, 1], color=color, lw=2, label=name)
        starts = sorted({s for seed in (stages or {}).get(name, []) for s in seed})
        for i, start in enumerate(starts):
            ax.axvline(
                start, color=color, lw=1, ls=":", label=f"{name}: a seed's next curriculum stage" if not i else None
            )
    for k, (controller, score) in enumerate(references.items()):
        ax.axhline(score, color="k", lw=1, ls=("--", ":", "-.")[k % 3], label=LABELS.get(controller, controller))
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"in-training eval: {key}\n(lower is better)", fontsize=9)
    ax.set_title(f"{env_id}: learning curves (IQM over training seeds)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def agents_for(env_id: str, root: Path = AGENT_ROOT) -> dict[str, list[Path]]:
    """The methods under ``root`` whose agents are for ``env_id``."""
    return {name: agents for name, agents in methods_under(root).items() if env_ids(agents) == {env_id}}


def parse_methods(specs: Sequence[str] | None, env_id: str = ENV_ID) -> dict[str, list[Path]]:
    """``NAME=DIR`` pairs (DIR holds ``seed_*`` agents); every method under :data:`AGENT_ROOT` for
    ``env_id`` when none."""
    if not specs:
        return agents_for(env_id)
    out = {}
    for spec in specs:
        name, sep, folder = spec.partition("=")
        agents = sorted(p for p in Path(folder).glob("seed_*") if (p / "model.zip").is_file()) if sep else []
        if not agents:
            raise SystemExit(f"--methods {spec!r}: expected NAME=DIR with seed_*/model.zip agents under DIR")
        if name in CLASSICAL:
            raise SystemExit(f"--methods {spec!r}: {name!r} is a classical controller's name; pick another")
        out[name] = agents
    return out


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env-id", choices=sorted(STEMS), default=ENV_ID, help="the task (default %(default)s)")
    parser.add_argument(
        "--methods", nargs="*", help="NAME=DIR pairs (default: every method in benchmarks/agents for --env-id)"
    )
    parser.add_argument("--episodes", type=int, default=EPISODES, help="held-out episodes per task and policy")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--reps", type=int, default=REPS, help="bootstrap replications")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--episodes-file", type=Path, help="where the episodes' scores are kept (runs/{stem}/)")
    parser.add_argument(
        "--reuse", action="store_true", help="take the unchanged policies' episodes from --episodes-file; run the rest"
    )
    args = parser.parse_args(argv)
    if args.episodes < 2:
        parser.error(f"--episodes must be >= 2 (a bootstrap needs two); got {args.episodes}")
    paths = parse_methods(args.methods, args.env_id)
    if not paths:
        parser.error(f"no agents for {args.env_id} under {AGENT_ROOT}; name them with --methods NAME=DIR")
    env_id = env_id_of([a for agents in paths.values() for a in agents])
    stem, kept = STEMS[env_id], args.episodes_file or episodes_file(env_id)
    methods = {name: [str(a) for a in agents] for name, agents in paths.items()}
    policies = [*CLASSICAL, *(a for agents in methods.values() for a in agents)]
    episodes = load_episodes(kept, policies, args.episodes) if args.reuse else {}
    todo = [p for p in policies if p not in episodes]
    if args.reuse:
        print(f"--reuse {kept}: {len(episodes)} policies kept, {len(todo)} to run", file=sys.stderr)
    if todo:
        episodes |= collect(env_id, todo, args.episodes, args.workers)
        save_episodes(kept, episodes)
    result = statistics(env_id, methods, episodes, args.reps)
    figures = [f"{stem}_iqm.png", f"{stem}_profile.png"]
    args.out.mkdir(parents=True, exist_ok=True)
    if logged(methods):
        first = next(iter(methods.values()))[0]
        references = eval_references(env_id, first)
        curves = method_curves(env_id, methods)
        stages = {name: stage_starts(agents) for name, agents in methods.items()}
        result["time_to_beat"] = curve_statistics(env_id, curves, references, stages)
        result["eval_references"] = references
        figures.append(f"{stem}_curves.png")
        plot_curves(env_id, curves, references, args.out / figures[2], stages)
    result["machine"] = machine()
    result["methods_from"] = {name: [Path(a).name for a in agents] for name, agents in methods.items()}
    plot_iqm(result, args.out / figures[0])
    plot_profiles({k: np.array(v["score_matrix"]) for k, v in result["methods"].items()}, args.out / figures[1])
    write_results(stem, result, markdown(result, methods, figures), args.out)


if __name__ == "__main__":
    main()
