"""Env throughput against the physics limit, with Gymnasium's Ant-v5 as a peer. Prints JSON; writes results.

Usage: python benchmarks/bench_throughput.py [--steps 2000] [--repeats 30]

* ``env_zero``: ``QuadTrot-v0`` steps/s with the zero action (the open-loop trot), resets included.
* ``env_pi``: the same with the PI reference computing every action (policy + env).
* ``raw_physics``: the same model and state sequence stepped by bare ``mujoco.mj_step`` with the
  same substeps (``frame_skip``) and the joint targets the env sent, in the same process: the
  physics limit. ``overhead_ratio = env step time / raw physics time`` (floor ≤ 1.25).
* ``ant_v5``: Gymnasium's ``Ant-v5`` steps/s with a zero action, measured in the same run.
* ``step_parts_us``: each stage of the env's per-step Python path timed alone (warm caches, so
  they sum to less than the in-step overhead ``(env - raw) / steps``).

One core: BLAS threads pinned to 1. The env and raw-physics timings alternate in short rounds
(``--steps`` each, two episodes and a bit, resets included) and each keeps its best: on a shared
machine many short rounds find quiet spells that one long run would not. Every round's ratio,
and their median, are in the JSON too. The PI and Ant-v5 rates are the best of as many rounds. Writes
``benchmarks/results/throughput.{json,md}``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from common import machine, write_results  # noqa: E402

import quadtrot_env  # noqa: E402, F401  (registers QuadTrot-v0)
from controllers import PIAttitudeController  # noqa: E402


def time_env(env: gym.Env, steps: int, policy=None) -> tuple[float, np.ndarray]:
    """Seconds for ``steps`` env steps (resetting at episode ends) and the joint targets sent."""
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    zero = np.zeros(env.action_space.shape)
    state, start = None, np.ones(1, dtype=bool)
    ctrl = np.empty((steps, base.model.nu))
    t0 = time.perf_counter()
    for k in range(steps):
        if policy is None:
            action = zero
        else:
            action, state = policy.predict(obs, state, start)
            start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, _ = env.step(action)
        ctrl[k] = base.data.ctrl
        if terminated or truncated:
            obs, _ = env.reset(seed=k)
            state, start = None, np.ones(1, dtype=bool)
    return time.perf_counter() - t0, ctrl


def time_raw_physics(env: gym.Env, ctrl: np.ndarray, resets_every: int) -> float:
    """Seconds for bare ``mj_step`` over the same joint targets and substeps, from the same start."""
    base = env.unwrapped
    model = base.model
    data = mujoco.MjData(model)
    env.reset(seed=0)
    start_qpos, start_qvel = base.data.qpos.copy(), base.data.qvel.copy()
    n = base.frame_skip
    t0 = time.perf_counter()
    for k in range(len(ctrl)):
        if k % resets_every == 0:
            data.qpos[:], data.qvel[:] = start_qpos, start_qvel
            data.time = 0.0
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data, nstep=n)
    return time.perf_counter() - t0


def time_step_parts(env: gym.Env, calls: int = 20_000) -> dict[str, float]:
    """Microseconds per call of each stage of ``env.step`` around the physics, mid-trot."""
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape)
    for _ in range(300):  # into the trot: swing feet, contacts, commands
        env.step(zero)
    targets = env._foot_targets(zero)
    feet = np.zeros(4)
    parts = {
        "action check": lambda: env._validate_action(zero),
        "foot targets": lambda: env._foot_targets(zero),
        "IK": lambda: env.kinematics.solve(targets, out=env._q),
        "divergence check": env._physics_diverged,
        "contacts": lambda: env._floor_contacts(feet),
        "observation": lambda: env._get_obs(zero, feet),
        "reward + info": lambda: env._reward_and_info(zero, False, False, False),
    }
    out = {}
    for name, fn in parts.items():
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        out[name] = (time.perf_counter() - t0) / calls * 1e6
    return out


def best(fn, repeats: int) -> float:
    return min(fn() for _ in range(repeats))


def time_env_and_physics(env: gym.Env, steps: int, repeats: int) -> tuple[list[float], list[float]]:
    """Alternating rounds of the zero-action env and of bare ``mj_step`` over its joint targets."""
    episode = round(env.config.episode_duration / env.dt)
    t_env, t_raw = [], []
    for _ in range(repeats):
        seconds, ctrl = time_env(env, steps)
        t_env.append(seconds)
        t_raw.append(time_raw_physics(env, ctrl, episode))
    return t_env, t_raw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2_000)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    steps = args.steps

    env = gym.make("QuadTrot-v0").unwrapped  # no wrappers: the env's own cost
    runs_env, runs_raw = time_env_and_physics(env, steps, args.repeats)
    t_zero, t_raw = min(runs_env), min(runs_raw)
    ratios = [e / r for e, r in zip(runs_env, runs_raw, strict=True)]
    t_pi = best(lambda: time_env(env, steps, PIAttitudeController(env))[0], args.repeats)
    ant = gym.make("Ant-v5").unwrapped
    t_ant = best(lambda: time_env(ant, steps)[0], args.repeats)
    parts = time_step_parts(env)

    sps = {"env_zero": steps / t_zero, "env_pi": steps / t_pi, "raw_physics": steps / t_raw, "ant_v5": steps / t_ant}
    ratio = t_zero / t_raw
    result = {
        "benchmark": "throughput",
        "machine": machine(),
        "steps": steps,
        "frame_skip": env.frame_skip,
        "control_dt_s": env.dt,
        "steps_per_s": sps,
        "overhead_ratio": ratio,
        "overhead_ratio_runs": ratios,
        "overhead_ratio_median": float(np.median(ratios)),
        "overhead_ratio_with_pi": t_pi / t_raw,
        "real_time_factor": sps["env_zero"] * env.dt,
        "per_step_us": {"env_zero": t_zero / steps * 1e6, "raw_physics": t_raw / steps * 1e6},
        "python_overhead_us": (t_zero - t_raw) / steps * 1e6,
        "step_parts_us": parts,
        "floor": {"overhead_ratio_max": 1.25, "met": ratio <= 1.25},
    }
    md = [
        "# Throughput (one core)",
        "",
        "| what | steps/s | real-time factor |",
        "|---|---|---|",
        *(f"| {k} | {v:,.0f} | {v * env.dt:,.1f} |" for k, v in sps.items() if k != "ant_v5"),
        f"| Ant-v5 (peer, its own dt {ant.dt} s) | {sps['ant_v5']:,.0f} | {sps['ant_v5'] * ant.dt:,.1f} |",
        "",
        f"Env step / raw physics of its {env.frame_skip} substeps: **{ratio:.3f}×** (floor ≤ 1.25); "
        f"with the PI computing actions: {t_pi / t_raw:.3f}×. Median over the {len(ratios)} paired rounds: "
        f"{np.median(ratios):.3f}×.",
        "",
        f"Per step: env {t_zero / steps * 1e6:.1f} µs, raw physics {t_raw / steps * 1e6:.1f} µs, so "
        f"{(t_zero - t_raw) / steps * 1e6:.1f} µs around the physics. Its stages timed alone (warm caches):",
        "",
        "| stage | µs per call |",
        "|---|---|",
        *(f"| {k} | {v:.2f} |" for k, v in parts.items()),
        "",
        "Produced by `python benchmarks/bench_throughput.py`.",
    ]
    write_results("throughput", result, md)


if __name__ == "__main__":
    main()
