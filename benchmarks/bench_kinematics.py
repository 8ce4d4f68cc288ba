"""FK / IK throughput and latency of quadtrot's kinematics. Prints JSON; writes benchmarks/results/.

Usage: python -m benchmarks.bench_kinematics [--quick]

Throughput is in legs per second (one IK solution = one leg's three joint angles), on one core
(BLAS/OpenMP threads pinned to 1; numpy's elementwise kernels are single-threaded anyway).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.common import machine, write_results  # noqa: E402
from quadtrot_env.kinematics import PAPER_LEG, RobotKinematics, geometric_ik, mdh_fk  # noqa: E402
from quadtrot_env.model import load_model  # noqa: E402

BATCHES_LEGS = (4, 1_000, 1_000_000)


def _best_time(fn, min_time: float) -> float:
    """Best of repeated timings (s per call), repeating for at least ``min_time`` seconds."""
    fn()
    best, spent = float("inf"), 0.0
    while spent < min_time:
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best, spent = min(best, dt), spent + dt
    return best


def robot_samples(kin: RobotKinematics, n_robots: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = np.zeros((n_robots, 4, 3))
    q[..., 0] = rng.uniform(-0.3, 0.3, (n_robots, 4))
    q[..., 1] = rng.uniform(-0.5, 0.5, (n_robots, 4))
    q[..., 2] = rng.uniform(0.4, 1.4, (n_robots, 4)) * kin.knee_sign * kin.axis_sign[:, 2]
    return q, kin.foot_positions(q)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter timing loops")
    args = parser.parse_args()
    min_time = 0.2 if args.quick else 1.0
    rng = np.random.default_rng(0)
    kin = RobotKinematics.from_model(load_model())
    rows = []
    for legs in BATCHES_LEGS:
        q, p = robot_samples(kin, max(1, legs // 4), rng)
        n = q.shape[0] * 4
        t_fk = _best_time(lambda q=q: kin.foot_positions(q), min_time)
        t_ik = _best_time(lambda p=p: kin.inverse(p), min_time)
        ok = bool(np.all(kin.inverse(p).success))
        rows.append(
            {
                "model": "robot (ANYmal C, exact)",
                "batch_legs": n,
                "fk_legs_per_s": n / t_fk,
                "ik_legs_per_s": n / t_ik,
                "fk_call_s": t_fk,
                "ik_call_s": t_ik,
                "ik_all_success": ok,
            }
        )
        qp = np.stack([rng.uniform(-1, 1, legs), rng.uniform(0.2, 0.8, legs), -rng.uniform(0.3, 1.5, legs)], axis=-1)
        pp = mdh_fk(qp, PAPER_LEG)[..., :3, 3]
        t_fk = _best_time(lambda qp=qp: mdh_fk(qp, PAPER_LEG), min_time)
        t_ik = _best_time(lambda pp=pp: geometric_ik(pp, PAPER_LEG, "elbow"), min_time)
        rows.append(
            {
                "model": "paper leg (MDH)",
                "batch_legs": legs,
                "fk_legs_per_s": legs / t_fk,
                "ik_legs_per_s": legs / t_ik,
                "fk_call_s": t_fk,
                "ik_call_s": t_ik,
            }
        )
    p4 = robot_samples(kin, 1, rng)[1][0]
    single = {
        "robot_fk_4_legs_us": rows[0]["fk_call_s"] * 1e6,
        "robot_ik_4_legs_us": rows[0]["ik_call_s"] * 1e6,
        "robot_solve_4_legs_us (env fast path)": _best_time(lambda: kin.solve(p4), min_time) * 1e6,
        "paper_fk_1_leg_us": _best_time(lambda: mdh_fk(np.array([0.5, 0.5, -1.0])), min_time) * 1e6,
        "paper_ik_1_leg_us": _best_time(lambda: geometric_ik(np.array([0.0, 0.5, 0.05])), min_time) * 1e6,
    }
    big = next(r for r in rows if r["model"].startswith("robot") and r["batch_legs"] == 1_000_000)
    result = {
        "benchmark": "kinematics",
        "machine": machine(),
        "rows": rows,
        "single_call_latency_us": single,
        "floor": {"ik_legs_per_s_at_1e6": 1e6, "measured": big["ik_legs_per_s"], "met": big["ik_legs_per_s"] >= 1e6},
    }
    lines = ["# Kinematics throughput", "", "| model | batch (legs) | FK legs/s | IK legs/s |", "|---|---|---|---|"]
    lines += [
        f"| {r['model']} | {r['batch_legs']:,} | {r['fk_legs_per_s']:,.0f} | {r['ik_legs_per_s']:,.0f} |" for r in rows
    ]
    lines += [
        "",
        "Single-call latency (µs): " + ", ".join(f"{k} {v:.1f}" for k, v in single.items()),
        "",
        f"Machine: {result['machine']['platform']}; produced by `python -m benchmarks.bench_kinematics`.",
    ]
    write_results("kinematics", result, lines)


if __name__ == "__main__":
    main()
