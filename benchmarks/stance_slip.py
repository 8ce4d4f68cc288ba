"""Where in its stance a foot slips: contact and foot speed by the phase of the planned stance.

Usage: python -m benchmarks.stance_slip [--seeds 3] [--first-seed 4500] [--workers 2]

The ladder's trot floors fail on fast trots on the median stance slip (and on the diagonal pairs),
for the PI and FootPlacementPI alike. This locates it: for each of the ladder's commands, each
policy, and each fifth of the planned stance (time since the plan's touch-down over that stance's
length), the share of feet in contact with the floor and the median horizontal speed of the feet in
contact (from the foot-sphere centres, as the trot floors' slip), over the gait metrics' window;
also the share of the planned swing spent in contact. From the simulator state, seeds 4500 on (not
the ladder's, never tuned on). Writes ``benchmarks/results/stance_slip.{json,md}``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from benchmarks.bench_ladder import PARTS, case_name, ladder_episode
from benchmarks.common import machine, write_results
from quadtrot_env.benchmark.runner import run_episodes
from quadtrot_env.evaluation import Trajectory, gait_window

BINS = 5
"""Stance phases reported: fifths of the planned stance."""
SLIDING = 0.05
"""Foot speed (m/s) above which a foot in contact counts as sliding: the trot floors' stance slip
on fast trots."""
POLICIES = ("pi", "foot_placement")


def stance_runs(stance: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` sample indices of each whole run of ``True`` in ``stance`` (one foot's
    planned stance): runs cut by the window's ends are left out."""
    edges = np.diff(stance.astype(np.int8))
    starts, stops = np.flatnonzero(edges == 1) + 1, np.flatnonzero(edges == -1) + 1
    return [(int(a), int(stops[stops > a][0])) for a in starts if (stops > a).any()]


def stance_profile(traj: Trajectory, bins: int = BINS) -> dict[str, list[float] | float]:
    """``contact`` and ``slip_median_mps`` per ``bins``-th of the planned stance (every foot's whole
    stances in :func:`~quadtrot_env.evaluation.gait_window`), and ``swing_contact``, the share of
    planned swing samples in contact. A bin with no foot in contact has slip NaN. Over the whole
    stance: ``sliding_load`` and ``holding_load``, the median normal force (share of the robot's
    weight) on feet in contact moving faster and slower than :data:`SLIDING` (NaN where none)."""
    keep = gait_window(traj)
    t, contact, swing = traj.time[keep], traj.foot_contact[keep], traj.planned_swing[keep]
    xy = traj.foot_pos[keep, :, :2]
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=-1) / np.diff(t)[:, None]  # (T-1, 4): into sample j+1
    phase = np.full(contact.shape, -1, dtype=np.int64)
    for leg in range(contact.shape[1]):
        for a, b in stance_runs(~swing[:, leg]):
            phase[a:b, leg] = np.minimum((np.arange(b - a) * bins) // (b - a), bins - 1)
    held = np.zeros_like(contact)
    held[1:] = contact[1:] & contact[:-1]  # in contact at both ends of the step that reaches it
    moved = np.vstack([np.zeros((1, contact.shape[1])), speed])
    share, slip = [], []
    for k in range(bins):
        sel = phase == k
        share.append(float(contact[sel].mean()) if sel.any() else float("nan"))
        down = sel & held
        slip.append(float(np.median(moved[down])) if down.any() else float("nan"))
    in_stance = (phase >= 0) & held
    load = traj.foot_force[keep] / traj.weight
    fast = in_stance & (moved > SLIDING)
    slow = in_stance & (moved <= SLIDING)
    return {
        "contact": share,
        "slip_median_mps": slip,
        "sliding_load": float(np.median(load[fast])) if fast.any() else float("nan"),
        "holding_load": float(np.median(load[slow])) if slow.any() else float("nan"),
        "swing_contact": float(contact[swing].mean()) if swing.any() else float("nan"),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=4500)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1; got {args.seeds}")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    todo = [
        ladder_episode(kw, p, s, f"{case_name(kw)}, {p}|{s}")
        for kw in PARTS["commands"]
        for p in POLICIES
        for s in seeds
    ]
    records = run_episodes(todo, args.workers, "stance slip")
    rows: dict[str, dict[str, Any]] = {}
    for e, record in zip(todo, records, strict=True):
        rows.setdefault(e.key.split("|")[0], {"episodes": []})["episodes"].append(
            {"seed": e.seed, **stance_profile(record["trajectory"])}
        )
    for row in rows.values():
        eps = row["episodes"]
        for key in ("contact", "slip_median_mps"):
            row[key] = np.nanmean([ep[key] for ep in eps], axis=0).tolist()
        for key in ("swing_contact", "sliding_load", "holding_load"):
            row[key] = float(np.nanmean([ep[key] for ep in eps])) if any(np.isfinite(ep[key]) for ep in eps) else None
    md = [
        "# Stance slip by the phase of the planned stance",
        "",
        f"`python -m benchmarks.stance_slip`, seeds {seeds[0]}-{seeds[-1]}, the ladder's commands. Cell: share of the "
        f"feet in contact / median speed of the feet in contact (cm/s), per {BINS}th of the planned stance (means over "
        "the seeds); then the share of the planned swing in contact, and the median normal load (share of the "
        f"robot's weight) on the stance feet sliding faster than {SLIDING * 100:.0f} cm/s and on those holding.",
        "",
        "| command, policy | "
        + " | ".join(f"stance {k + 1}/{BINS}" for k in range(BINS))
        + " | swing in contact | load sliding / holding |",
        "|---|" + "---|" * (BINS + 2),
    ]
    for key, row in rows.items():
        cells = [f"{c:.0%} / {s * 100:.1f}" for c, s in zip(row["contact"], row["slip_median_mps"], strict=True)]
        loads = " / ".join("-" if row[k] is None else f"{row[k]:.2f}" for k in ("sliding_load", "holding_load"))
        md.append(f"| {key} | " + " | ".join(cells) + f" | {row['swing_contact']:.0%} | {loads} |")
    result = {"machine": machine(), "seeds": seeds, "bins": BINS, "rows": rows}
    write_results("stance_slip", result, md)


if __name__ == "__main__":
    main()
