"""What the falls FootPlacementPI has left under the ladder's pushes look like. Prints JSON; writes results.

Usage: python -m benchmarks.push_falls [--first-seed 20000] [--seeds 960] [--variant NAME] [--config JSON --name NAME] [--sweep]
[--cadence] [--false-alarms] [--trace SEED --start S]

The ladder's push case (600 N × 0.1 s every 2 s at the paper's gait, :data:`tune_push.PUSH`) on
``--seeds`` robots of one native vector env, seeds never used by ``tune_push.py`` or the ladder.
For every fall, from the push schedule drawn at reset and the controller's own state: the last
push before the fall (which one of the episode, its time since the last switch of the diagonal
pairs, its direction in the world frame, 0° = the walking direction +x, 90° = left), whether the
stance widening was on when it came (:mod:`controllers.push_recovery` widens only after a push is
seen, for ``widen_hold`` s), the time since the push before
it, how long the robot took to fall, and how it fell (roll and pitch at the end: *side* where the
roll is more than twice the pitch, *front/back* the other way round, else *diagonal*).
``--variant`` starts from a named variant of ``benchmarks/variants.json`` instead of the defaults,
and ``--config`` changes :class:`~controllers.FootPlacementConfig` fields on top (JSON, the ``pi``
and ``recovery`` fields nested, e.g. ``'{"recovery": {"quick_steps": 3}}'``), written under ``--name``. Writes ``benchmarks/results/push_falls.{json,md}``.
``--sweep`` instead runs every variant of :data:`SWEEP` on the same robots and writes only their
fall counts, to ``push_falls_sweep.{json,md}``: how much the count moves with the gains.
``--cadence`` instead runs the PI reference and FootPlacementPI without its quick steps and its
softer integral after a push (:data:`CADENCE_VARIANT`: the plan's own cadence throughout) under the same pushes at the paper's 0.1 m/s
on trots of every period of :data:`CADENCE_PERIODS` (the paper's step length shortened to keep the
speed, ``s = v·T0/2``, and the stance depth of :func:`~quadtrot_env.gait.stance_depth_for_period`),
on the same robots, and writes their fall counts to ``push_falls_cadence.{json,md}``: what the
paper's slow cadence costs, and why FootPlacementPI steps faster after a push.
``--false-alarms`` instead runs FootPlacementPI with and without its leg-odometry push trigger
(``push_speed``), and with it armed all through the half period, on undisturbed robots (:data:`FALSE_ALARM_CASES`: the paper's gait, the
robustness scenarios but the push at it, and the other slow straight trots) and writes, per case,
on how many robots the trigger fired, on how many the push recovery started (from either
trigger), and how many fell, to ``push_falls_false_alarms.{json,md}``: what the trigger costs where
no push comes.
``--trace SEED`` follows one robot (with ``--config``'s changes) every :data:`TRACE_EVERY` steps from
run time ``--start`` to its fall or the episode's end (that step too): tilt, the feet in contact against the plan's
stance, the brace, each foot's height and its vertical offset, written to
``push_falls_trace_{SEED}.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np
from tqdm import tqdm

from benchmarks.common import machine, wilson, write_results
from benchmarks.tune_push import CLOSE_PUSHES, EARLY_PUSH, PUSH, falls_under_pushes, foot_placement, push_behind
from benchmarks.variants import variant_changes, variant_config
from controllers import FootPlacementConfig, FootPlacementPI
from controllers.push_recovery import RecoveryStatus
from quadtrot_env import constants as C
from quadtrot_env.benchmark.policies import classical
from quadtrot_env.evaluation import fall_times, vector_episode
from quadtrot_env.gait import stance_depth_for_period
from quadtrot_env.vector import QuadTrotVectorEnv

SWEEP: tuple[dict[str, Any], ...] = (
    {},
    {"recovery": {"brace_step_out": 0.08}},
    {"max_placement": 0.06},
    {"raibert_gain": 0.1, "max_placement": 0.06},
    {"recovery": {"push_tilt": 0.05}},
    {"recovery": {"brace_progress": 0.5}},
    {"recovery": {"brace_until": 0.7}},
    {"recovery": {"brace_drop": 0.008}},
)
"""``--sweep``'s rows, FootPlacementConfig changes (:meth:`~controllers.FootPlacementConfig.from_dict`)
on top of :data:`SWEEP_BASE`: the brace's step-out; the Raibert placement's range doubled (and its
gain); the tilt trigger at 3° instead of 4°; the brace starting later in a swing, holding longer,
or at a smaller sink."""
SWEEP_BASE = "no_quick_steps"
"""The variant (``benchmarks/variants.json``) every row of ``--sweep`` starts from: the plan's own
cadence, without the quick steps (and so without the softer integral and the odometry trigger)."""
FALSE_ALARM_CASES: dict[str, dict[str, Any]] = {
    "the paper's gait": {},
    **{name: {"scenario": name} for name in ("payload", "slope", "rough", "friction", "noisy_imu")},
    "domain randomization": {"domain_randomization": True},
    "trot in place (0 m/s)": {"forward_speed": 0.0},
    "0.2 m/s (1 s trot)": {"forward_speed": 0.2},
    "-0.2 m/s (1 s trot)": {"forward_speed": -0.2},
}
"""``--false-alarms``' undisturbed cases (env kwargs): every slow straight trot the trigger is armed on."""
FALSE_ALARM_CONFIGS = {
    "defaults": variant_config("defaults"),
    "armed all through the half period": variant_config("kick_armed_throughout"),
    "without the odometry trigger": variant_config("no_odometry_trigger"),
}
"""``--false-alarms``' controllers: the defaults, the trigger without its window, and without the trigger."""
CADENCE_PERIODS = (2.0, 1.0, 0.6, 0.45)
"""``--cadence``'s trot periods (s): the paper's 2 s, then faster, down to the 1 m/s trot's 0.45 s."""
CADENCE_VARIANT = "no_quick_steps"
CADENCE_CONFIG = variant_config(CADENCE_VARIANT)
"""``--cadence``'s FootPlacementPI: the plan's own cadence throughout (and so without the softer
integral, which goes with the quick steps)."""
PAPER_SPEED = 0.1
"""The paper's walking speed (m/s): ``--cadence`` keeps it at every period."""
TRACE_EVERY = 2
"""``--trace`` writes every this many control steps."""
DOMINANT = 2.0
"""A fall is *side* (or *front/back*) where its final roll is this many times its pitch (or the reverse)."""


class WideningRecorder:
    """FootPlacementPI, recording after each step whether each robot's stance widening is on, which
    robots the odometry trigger has fired on and which the push recovery has started on so far, and
    keeping the step's action and state (for ``--trace``)."""

    def __init__(self, policy: FootPlacementPI) -> None:
        self.policy = policy
        self.widened: list[np.ndarray] = []
        self.kicked: np.ndarray | None = None
        self.recovering: np.ndarray | None = None
        self.action: np.ndarray | None = None
        self.state: np.ndarray | None = None
        self.status: RecoveryStatus | None = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        action, state = self.policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        status = self.policy.recovery_status(state)
        widened, kicked, recovering = status.widen_left > 0, status.odometry_push, status.recovering
        self.widened.append(widened)
        self.kicked = kicked if self.kicked is None else self.kicked | kicked
        self.recovering = recovering if self.recovering is None else self.recovering | recovering
        self.action, self.state, self.status = action, state, status
        return action, state


def merged(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """FootPlacementConfig changes ``base`` with ``changes`` on top (``pi`` and ``recovery`` merged field by field)."""
    out = {**base, **changes}
    for name in ("pi", "recovery"):
        if name in base and name in changes:
            out[name] = {**base[name], **changes[name]}
    return out


def fall_mode(roll: float, pitch: float) -> str:
    if abs(roll) > DOMINANT * abs(pitch):
        return "side"
    if abs(pitch) > DOMINANT * abs(roll):
        return "front/back"
    return "diagonal"


def run(first_seed: int, seeds: int, config: FootPlacementConfig | None = None) -> dict[str, Any]:
    env = QuadTrotVectorEnv(num_envs=seeds, **PUSH)
    recorder = WideningRecorder(FootPlacementPI(env, config))
    obs, _ = env.reset(seed=first_seed)
    p = env.pipeline  # the schedule, read before a fallen robot's auto-reset draws a new one
    starts, forces, counts = p.push_starts.copy(), p.push_forces.copy(), p.push_counts.copy()
    half, stand, dt = env.gait.swing_duration, env.config.stand_duration, env.dt
    fell_at = np.full(seeds, np.nan)
    final = np.zeros((seeds, 2))
    for alive, info, terminated, _ in vector_episode(env, recorder, obs):
        now = alive & terminated
        fell_at = np.where(now, info["time"], fell_at)
        final[now] = np.stack([info["roll_deg"], info["pitch_deg"]], axis=1)[now]
    env.close()
    widened = np.array(recorder.widened)  # (steps, n), after each step
    falls = []
    for i in np.flatnonzero(np.isfinite(fell_at)):
        s = starts[i, : counts[i]]
        j, since_switch, since_previous = push_behind(s, fell_at[i], stand, half)
        step = round(s[j] / dt) - 1  # the step before the push began (pushes start after the stand-up)
        falls.append(
            {
                "seed": first_seed + int(i),
                "fell_s": round(float(fell_at[i]), 3),
                "push": j + 1,
                "push_s": round(float(s[j]), 3),
                "push_since_switch_s": round(since_switch, 3),
                "push_direction_deg": round(math.degrees(math.atan2(forces[i, j, 1], forces[i, j, 0]))),
                "widened_at_push": bool(widened[step, i]),
                "since_previous_push_s": None if since_previous is None else round(since_previous, 3),
                "push_to_fall_s": round(float(fell_at[i] - s[j]), 3),
                "final_roll_deg": round(float(final[i, 0]), 1),
                "final_pitch_deg": round(float(final[i, 1]), 1),
                "mode": fall_mode(final[i, 0], final[i, 1]),
            }
        )
    return {"falls": falls, "half_period_s": half}


def summary(falls: list[dict[str, Any]], seeds: int) -> dict[str, Any]:
    k = len(falls)
    gaps = [f["since_previous_push_s"] for f in falls]
    return {
        "falls": k,
        "fall_rate_ci95": wilson(k, seeds),
        "not_widened_at_push": sum(not f["widened_at_push"] for f in falls),
        "first_push": sum(f["push"] == 1 for f in falls),
        "close_to_previous_push": sum(g is not None and g < CLOSE_PUSHES for g in gaps),
        "early_in_swing": sum(f["push_since_switch_s"] < EARLY_PUSH for f in falls),
        "modes": {m: sum(f["mode"] == m for f in falls) for m in ("side", "front/back", "diagonal")},
        "push_to_fall_s": [
            min((f["push_to_fall_s"] for f in falls), default=None),
            max((f["push_to_fall_s"] for f in falls), default=None),
        ],
    }


def _header(name: str, first_seed: int, seeds: int) -> dict[str, Any]:
    """The fields every results file of this script starts with."""
    return {"benchmark": name, "machine": machine(), "push": PUSH, "seeds": [first_seed, first_seed + seeds - 1]}


def sweep(first_seed: int, seeds: int) -> None:
    """``--sweep``: the falls of every variant of :data:`SWEEP` on the same robots."""
    rows = []
    for changes in tqdm(SWEEP, desc="push_falls sweep"):
        falls = run(first_seed, seeds, FootPlacementConfig.from_dict(merged(variant_changes(SWEEP_BASE), changes)))[
            "falls"
        ]
        rows.append({"config_changes": changes, "falls": len(falls), "seeds_fallen": [f["seed"] for f in falls]})
    result = {**_header("push_falls_sweep", first_seed, seeds), "base_changes": SWEEP_BASE, "rows": rows}
    write_results("push_falls_sweep", result, sweep_report(result))


def sweep_report(result: dict[str, Any]) -> list[str]:
    """The markdown of ``--sweep``'s ``result``."""
    first_seed, last = result["seeds"]
    seeds = last - first_seed + 1
    md = [
        "# FootPlacementPI's falls under 600 N × 0.1 s pushes every 2 s: how they move with its settings",
        "",
        f"`python -m benchmarks.push_falls --sweep`, {seeds} robots, seeds {first_seed}-{last}, each row the same "
        f"robots, without the quick steps and the softer integral after a push ({result['base_changes']} in every "
        "row; the sweep came first).",
        "",
        "| FootPlacementConfig changes | falls | 95 % Wilson interval |",
        "|---|---|---|",
    ]
    for r in result["rows"]:
        lo, hi = wilson(r["falls"], seeds)
        md.append(f"| {r['config_changes'] or 'the defaults'} | {r['falls']}/{seeds} | {lo:.1%} to {hi:.1%} |")
    return md


def cadence_gait(period: float) -> dict[str, float]:
    """Env kwargs of a trot of ``period`` (s) at :data:`PAPER_SPEED`."""
    return {
        "gait_period": period,
        "step_length": PAPER_SPEED * period / 2,
        "stance_depth": stance_depth_for_period(period),
    }


def cadence(first_seed: int, seeds: int) -> None:
    """``--cadence``: the PI's and FootPlacementPI's (without the quick steps) falls at every period of
    :data:`CADENCE_PERIODS`."""
    specs = {"pi": classical("pi"), "foot_placement": foot_placement(CADENCE_CONFIG)}
    rows = []
    for period in tqdm(CADENCE_PERIODS, desc="push_falls cadence"):
        gait = cadence_gait(period)
        row: dict[str, Any] = {"gait": gait}
        for name, spec in specs.items():
            out = falls_under_pushes(spec, first_seed, seeds, **gait)
            gaps = out["push_since_previous_push_s"]
            row[name] = {
                "falls": out["falls"],
                "close_to_previous_push": sum(g is not None and g < CLOSE_PUSHES for g in gaps),
                "seeds_fallen": out["seeds_fallen"],
            }
        rows.append(row)
    result = {
        **_header("push_falls_cadence", first_seed, seeds),
        "speed_mps": PAPER_SPEED,
        "foot_placement_variant": CADENCE_VARIANT,
        "foot_placement_config_changes": variant_changes(CADENCE_VARIANT),
        "rows": rows,
    }
    write_results("push_falls_cadence", result, cadence_report(result))


def cadence_report(result: dict[str, Any]) -> list[str]:
    """The markdown of ``--cadence``'s ``result``."""
    first_seed, last = result["seeds"]
    seeds = last - first_seed + 1
    md = [
        "# Falls under 600 N × 0.1 s pushes every 2 s at the paper's 0.1 m/s, by trot period",
        "",
        f"`python -m benchmarks.push_falls --cadence`, {seeds} robots, seeds {first_seed}-{last}, each cell the "
        f"same robots; step length {PAPER_SPEED:g} m/s × period / 2. The 2 s row is the paper's gait (the "
        "ladder's push case). FootPlacementPI runs without its quick steps and its softer integral after a push "
        f"({result['foot_placement_config_changes']}), on the plan's own cadence; "
        "its brace and stance widening act only on periods of "
        f"{FootPlacementConfig().recovery.min_period:g} s or more. In brackets, the 95 % Wilson interval and "
        f"how many of the falls came from a push less than {CLOSE_PUSHES} s after the one before (pushes come at "
        f"a random time in each {PUSH['push_interval']:g} s, so two can nearly add up).",
        "",
        "| period (s) | step length (m) | PI falls | FootPlacementPI falls |",
        "|---|---|---|---|",
    ]
    for r in result["rows"]:
        cells = []
        for name in ("pi", "foot_placement"):
            k = r[name]["falls"]
            lo, hi = wilson(k, seeds)
            cells.append(f"{k}/{seeds} ({lo:.1%} to {hi:.1%}; {r[name]['close_to_previous_push']} close)")
        md.append(f"| {r['gait']['gait_period']:g} | {r['gait']['step_length']:g} | {' | '.join(cells)} |")
    return md


def false_alarms(first_seed: int, seeds: int) -> None:
    """``--false-alarms``: each config of :data:`FALSE_ALARM_CONFIGS` on every undisturbed case of
    :data:`FALSE_ALARM_CASES`, the same robots throughout."""
    rows = []
    for case, kwargs in tqdm(FALSE_ALARM_CASES.items(), desc="push_falls false alarms"):
        row: dict[str, Any] = {"case": case, "env_kwargs": kwargs}
        for name, config in FALSE_ALARM_CONFIGS.items():
            env = QuadTrotVectorEnv(num_envs=seeds, **kwargs)
            recorder = WideningRecorder(FootPlacementPI(env, config))
            obs, _ = env.reset(seed=first_seed)
            fell = np.isfinite(fall_times(env, recorder, obs))
            env.close()
            row[name] = {
                "trigger_fired": int(recorder.kicked.sum()),
                "recovery_started": int(recorder.recovering.sum()),
                "falls": int(fell.sum()),
            }
        rows.append(row)
    result = {**_header("push_falls_false_alarms", first_seed, seeds), "push": None, "rows": rows}
    write_results("push_falls_false_alarms", result, false_alarm_report(result))


def false_alarm_report(result: dict[str, Any]) -> list[str]:
    """The markdown of ``--false-alarms``' ``result``."""
    first_seed, last = result["seeds"]
    seeds = last - first_seed + 1
    default = FootPlacementConfig().recovery
    md = [
        "# FootPlacementPI's push triggers where no push comes",
        "",
        f"`python -m benchmarks.push_falls --false-alarms`, {seeds} undisturbed robots per case, seeds "
        f"{first_seed}-{last}, the same robots in every cell. Per case: on how many robots the leg odometry's push "
        f"trigger fired (every foot on the ground {default.push_speed:g} m/s off the plan for "
        f"{default.push_speed_time:g} s, in the first {default.push_speed_window:.0%} of a half period), on how many the "
        f"push recovery (lower lean limit, widening, quick steps) started from either trigger (the other: the IMU tilt "
        f"past {default.push_tilt:g} rad), and how many fell; with the defaults, with the trigger armed all through "
        "the half period (`push_speed_window=1`), and with the trigger off (`push_speed=0`).",
        "",
        "| case | trigger fired | recovery started | falls | armed throughout: fired | started | falls "
        "| without the trigger: started | falls |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        d, wide, off = (r[name] for name in FALSE_ALARM_CONFIGS)
        md.append(
            f"| {r['case']} | {d['trigger_fired']}/{seeds} | {d['recovery_started']}/{seeds} | {d['falls']} "
            f"| {wide['trigger_fired']}/{seeds} | {wide['recovery_started']}/{seeds} | {wide['falls']} "
            f"| {off['recovery_started']}/{seeds} | {off['falls']} |"
        )
    return md


def trace(seed: int, start: float, changes: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """``--trace``: one robot of the push case, step by step (module doc), FootPlacementConfig's
    ``changes`` applied; the result and its report."""
    env = QuadTrotVectorEnv(num_envs=1, **PUSH)
    recorder = WideningRecorder(FootPlacementPI(env, FootPlacementConfig.from_dict(changes)))
    obs, _ = env.reset(seed=seed)
    p = env.pipeline
    pushes = [
        {"at_s": round(float(t), 3), "force_N": [round(float(f), 1) for f in force[:2]]}
        for t, force in zip(p.push_starts[0, : p.push_counts[0]], p.push_forces[0, : p.push_counts[0]], strict=True)
    ]
    rows = []
    for k, (_, info, terminated, truncated) in enumerate(vector_episode(env, recorder, obs), start=1):
        t = float(info["time"][0])
        done = bool(terminated[0] or truncated[0])
        if t >= start - 1e-9 and (k % TRACE_EVERY == 0 or done):
            rows.append(
                {
                    "t_s": round(t, 3),
                    "roll_deg": round(float(info["roll_deg"][0]), 1),
                    "pitch_deg": round(float(info["pitch_deg"][0]), 1),
                    "contact": info["foot_contact"][0].astype(int).tolist(),
                    "planned_stance": (~info["planned_swing"][0]).astype(int).tolist(),
                    "braced": recorder.status.braced[0].astype(int).tolist(),
                    "foot_z_cm": np.round(100 * info["foot_pos"][0, :, 2], 1).tolist(),
                    "offset_z_cm": np.round(
                        100 * env.config.max_foot_offset * recorder.action[0, 2::3].astype(float), 1
                    ).tolist(),
                }
            )
    env.close()
    result = {
        "benchmark": "push_falls_trace",
        "machine": machine(),
        "seed": seed,
        "config_changes": changes,
        "pushes": pushes,
        "fell": bool(info["fell"][0]),
        "rows": rows,
    }
    md = [
        f"# FootPlacementPI under the ladder's pushes, seed {seed}, step by step",
        "",
        f"`python -m benchmarks.push_falls --trace {seed} --start {start:g}`"
        + (f" with FootPlacementConfig changes {changes}" if changes else "")
        + f": pushes (start s, force N in x, y) {[(q['at_s'], q['force_N']) for q in pushes]}; "
        + ("fell" if result["fell"] else "did not fall")
        + f" at {round(t, 3)} s. Per foot ({', '.join(C.LEG_NAMES)}): 1 = in contact, in the plan's stance, "
        "braced; the height of the foot sphere's centre (cm, world; the floor is at 0) and the foot's vertical "
        "offset in the action (cm, + up).",
        "",
        "| t (s) | roll, pitch (deg) | contact | plan's stance | braced | foot z (cm) | offset z (cm) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        md.append(
            f"| {r['t_s']:.2f} | {r['roll_deg']}, {r['pitch_deg']} | {r['contact']} | {r['planned_stance']} | "
            f"{r['braced']} | {r['foot_z_cm']} | {r['offset_z_cm']} |"
        )
    return result, md


def falls_report(result: dict[str, Any], half_period: float) -> list[str]:
    """The markdown of a plain run's ``result`` (``half_period``: the gait's, s)."""
    first_seed, last = result["seeds"]
    stats, changes = result["summary"], result["config_changes"]
    k, n = stats["falls"], last - first_seed + 1
    lo, hi = stats["fall_rate_ci95"]
    md = [
        "# FootPlacementPI's falls under 600 N × 0.1 s pushes every 2 s (paper's gait)",
        "",
        f"`python -m benchmarks.push_falls`, seeds {first_seed}-{last}"
        + (f", FootPlacementConfig changes {changes}" if changes else ", FootPlacementConfig's defaults")
        + f": {k} falls of {n} ({k / n:.1%}; 95 % Wilson interval {lo:.1%} to {hi:.1%})."
        + (" Of the falls:" if k else ""),
    ]
    if not k:
        return md
    md += [
        "",
        f"* {stats['not_widened_at_push']} came from a push that found the stance not widened "
        f"({stats['first_push']} from the episode's first push);",
        f"* {stats['close_to_previous_push']} from a push less than {CLOSE_PUSHES} s after the one before;",
        f"* {stats['early_in_swing']} from a push within {EARLY_PUSH} s of a switch of the diagonal pairs "
        f"(the hand-over and the early swing, {EARLY_PUSH / half_period:.0%} of the half period);",
        "* by how the robot went over (final roll against pitch): "
        + ", ".join(f"{m} {c}" for m, c in stats["modes"].items())
        + f"; {stats['push_to_fall_s'][0]}-{stats['push_to_fall_s'][1]} s after the push.",
        "",
        "| seed | push | at (s) | since switch (s) | direction (deg) | widened | since previous (s) | to fall (s) | roll, pitch at the end (deg) | mode |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for f in result["falls"]:
        gap = "-" if f["since_previous_push_s"] is None else f"{f['since_previous_push_s']:.2f}"
        md.append(
            f"| {f['seed']} | {f['push']} | {f['push_s']:.2f} | {f['push_since_switch_s']:.2f} | "
            f"{f['push_direction_deg']} | {'yes' if f['widened_at_push'] else 'no'} | {gap} | "
            f"{f['push_to_fall_s']:.2f} | {f['final_roll_deg']}, {f['final_pitch_deg']} | {f['mode']} |"
        )
    return md


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first-seed", type=int, default=20000)
    parser.add_argument("--seeds", type=int, default=960)
    parser.add_argument(
        "--config", type=json.loads, default={}, help="FootPlacementConfig changes (JSON, pi and recovery nested)"
    )
    parser.add_argument("--variant", default=None, help="a variant of benchmarks/variants.json to start from")
    parser.add_argument("--name", default="push_falls", help="results file name")
    parser.add_argument("--sweep", action="store_true", help="run the variants of SWEEP instead")
    parser.add_argument("--cadence", action="store_true", help="run both controllers at every trot period")
    parser.add_argument("--false-alarms", action="store_true", help="count the push triggers on undisturbed robots")
    parser.add_argument("--trace", type=int, default=None, metavar="SEED", help="follow one robot step by step")
    parser.add_argument("--start", type=float, default=0.0, help="--trace: run time (s) to start writing at")
    args = parser.parse_args()
    if args.variant is not None:
        args.config = merged(variant_changes(args.variant), args.config)
    if args.trace is not None:
        write_results(f"push_falls_trace_{args.trace}", *trace(args.trace, args.start, args.config))
        return
    if args.sweep:
        sweep(args.first_seed, args.seeds)
        return
    if args.cadence:
        cadence(args.first_seed, args.seeds)
        return
    if args.false_alarms:
        false_alarms(args.first_seed, args.seeds)
        return
    out = run(args.first_seed, args.seeds, FootPlacementConfig.from_dict(args.config))
    stats = summary(out["falls"], args.seeds)
    result = {
        **_header("push_falls", args.first_seed, args.seeds),
        "config_changes": args.config,
        "summary": stats,
        "falls": out["falls"],
    }
    write_results(args.name, result, falls_report(result, out["half_period_s"]))


if __name__ == "__main__":
    main()
