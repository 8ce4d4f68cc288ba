"""Env throughput against the physics limit, one robot and a batch, with Gymnasium's Ant-v5 as a peer.

Usage: python -m benchmarks.bench_throughput [--steps 2000] [--repeats 30] [--batch-steps 300]
                                             [--batch-repeats 3] [--sizes 1 8 64 256] [--threads 1 2]

One robot (``QuadTrot-v0``, BLAS threads pinned to 1):

* ``env_zero``: steps/s with the zero action (the open-loop trot), resets included.
* ``env_pi``: the same with the PI reference computing every action (policy + env).
* ``raw_physics``: the same model and state sequence stepped by bare ``mujoco.mj_step`` with the
  same substeps (``frame_skip``) and the joint targets the env sent, in the same process: the
  physics limit. ``overhead_ratio = env step time / raw physics time`` (floor ≤ 1.2), for the env
  unwrapped and, ``gym_make_overhead_ratio`` (median over rounds), as ``gymnasium.make`` returns it
  (``OrderEnforcing`` and ``PassiveEnvChecker`` around it), the way a user steps it. The model
  is the env's, ground-contact sensors included (the env reads its contacts through them);
  ``raw_physics_without_contact_sensors`` replays the same steps on the model without them.
* ``ant_v5``: Gymnasium's ``Ant-v5`` steps/s with a zero action, measured in the same run.
* ``step_parts_us``: each stage of the step pipeline around the physics timed alone (warm caches,
  so they sum to less than the in-step overhead ``(env - raw) / steps``).

The env and raw-physics timings alternate in short rounds (``--steps`` each, two episodes and a
bit, resets included) and each keeps its best: on a shared machine many short rounds find quiet
spells that one long run would not. Every round's ratio, and their median, are in the JSON too.

A batch (``gymnasium.make_vec("QuadTrot-v0", num_envs=N)``, the native vector env on
``mujoco.batch.Batch``): for every size N of ``--sizes`` and thread count of ``--threads``, env
steps/s (robot-steps per second of wall time) over ``--batch-steps`` steps of the zero-action trot
after 100 steps of warm-up, best of ``--batch-repeats`` rounds (sizes and thread counts alternate
within each round), and the share of each step spent outside ``Batch.step`` (Python and kernels
around the physics). The same trot work on one thread: up to 16 of the batch's robots are
replayed from their state at the start of the timed window (``mj_setState``) by bare
``mj_step`` on one ``MjData`` each, with the joint targets the batch sent, in the same round.
Floors: a batch of 64 on 2 threads reaches ≥ 1.7× that single-thread raw ``mj_step`` rate, and
spends ≤ 5 % of its step around the physics.

Writes ``benchmarks/results/throughput.{json,md}``.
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

import quadtrot_env  # noqa: E402, F401  (registers QuadTrot-v0)
from benchmarks.common import machine, write_results  # noqa: E402
from controllers import PIAttitudeController  # noqa: E402
from quadtrot_env import rewards, step_math  # noqa: E402
from quadtrot_env.info import step_info  # noqa: E402
from quadtrot_env.kinematics import solve_rows  # noqa: E402
from quadtrot_env.model import load_model  # noqa: E402
from quadtrot_env.physics import BatchPhysics  # noqa: E402
from quadtrot_env.vector import QuadTrotVectorEnv  # noqa: E402
from quadtrot_env.world import edit_ground  # noqa: E402

OVERHEAD_FLOOR = 1.2
"""Most an env step may cost against the raw physics of its substeps (env time / mj_step time)."""
RAW_REPLAY_ROBOTS = 16
"""Robots of a batch replayed on one thread to measure the single-thread raw rate of the same work."""
BATCH_WARMUP = 100
"""Batch steps before the timed window (out of the first second of stand-up, into the trot)."""


# --- one robot ---------------------------------------------------------------------------------


def time_env(env: gym.Env, steps: int, policy=None) -> tuple[float, np.ndarray]:
    """Seconds for ``steps`` env steps (resetting at episode ends) and the joint targets sent."""
    obs, _ = env.reset(seed=0)
    core = env.unwrapped
    zero = np.zeros(env.action_space.shape)
    state, start = None, np.ones(1, dtype=bool)
    ctrl = np.empty((steps, core.model.nu))
    t0 = time.perf_counter()
    for k in range(steps):
        if policy is None:
            action = zero
        else:
            action, state = policy.predict(obs, state, start)
            start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, _ = env.step(action)
        ctrl[k] = core.data.ctrl
        if terminated or truncated:
            obs, _ = env.reset(seed=k)
            state, start = None, np.ones(1, dtype=bool)
    return time.perf_counter() - t0, ctrl


def time_raw_physics(env: gym.Env, ctrl: np.ndarray, resets_every: int, model: mujoco.MjModel | None = None) -> float:
    """Seconds for bare ``mj_step`` over the same joint targets and substeps, from the same start
    (on ``model``, the env's own by default)."""
    core = env.unwrapped
    model = core.model if model is None else model
    data = mujoco.MjData(model)
    env.reset(seed=0)
    start_qpos, start_qvel = core.data.qpos.copy(), core.data.qvel.copy()
    n = core.frame_skip
    t0 = time.perf_counter()
    for k in range(len(ctrl)):
        if k % resets_every == 0:
            data.qpos[:], data.qvel[:] = start_qpos, start_qvel
            data.time = 0.0
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data, nstep=n)
    return time.perf_counter() - t0


def model_without_contact_sensors(env: gym.Env) -> mujoco.MjModel:
    """The env's model as it was before the ground-contact sensors (same dynamics)."""
    core = env.unwrapped
    cfg = core.config
    model = load_model(core.model_path, edit=lambda spec: edit_ground(spec, cfg.slope_deg, cfg.terrain_amplitude))
    for name in (
        "opt.timestep",
        "actuator_gainprm",
        "actuator_biasprm",
        "actuator_forcerange",
        "actuator_forcelimited",
    ):
        if name.startswith("opt."):
            setattr(model.opt, name[4:], getattr(core.model.opt, name[4:]))
        else:
            getattr(model, name)[:] = getattr(core.model, name)
    return model


def time_step_parts(env: gym.Env, calls: int = 20_000) -> dict[str, float]:
    """Microseconds per call of each stage of the step pipeline around the physics, mid-trot."""
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape)
    for _ in range(300):  # into the trot: swing feet, contacts, commands
        env.step(zero)
    p, setup = env.pipeline, env.setup
    ph = p.physics
    actions, rows = zero[None], p.all_rows
    kin = setup.kinematics
    ids = p.actuators  # the pipeline writes its joint targets through a slice when the ids run on
    consecutive = len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids)))
    actuators = slice(int(ids[0]), int(ids[0]) + len(ids)) if consecutive else ids
    parts = {
        "action check": lambda: step_math.clip_actions(actions, p.action, rows),
        "foot targets": lambda: step_math.foot_targets(
            setup.plan_feet,
            setup.turn_sigma,
            setup.turn_directions,
            p.commands,
            p.counters,
            p.action,
            setup.params,
            rows,
            p.targets,
        ),
        "IK": lambda: solve_rows(p.targets, kin._ik_table, rows, p.q, p.outcome),
        "set joint targets": lambda: ph.ctrl.__setitem__((slice(None), actuators), p.q.reshape(1, -1)),
        "observe (divergence, contacts, IMU, observation, motion, termination)": lambda: step_math.observe(
            ph.qpos,
            ph.qvel,
            ph.warnings,
            ph.time,
            ph.sensordata,
            p.imu_mid,
            p.index,
            setup.params,
            p.low,
            p.high,
            p.heading0,
            p.commands,
            p.action,
            p.counters.copy(),
            p.imu_ring,
            p.imu_bias,
            p.imu_noise,
            p.imu_faults,
            rows,
            p.obs.copy(),
            p.motion.copy(),
            p.base_pos.copy(),
            p.report_time.copy(),
            p.contact.copy(),
            p.foot_force.copy(),
            p.v_command.copy(),
            p.outcome.copy(),
        ),
        "feet (speed, clearance, air time)": lambda: step_math.feet(
            ph.geom_xpos,
            p.foot_geoms,
            p.foot_radius,
            p.contact,
            setup.params,
            rows,
            p.last_feet.copy(),
            p.air_time.copy(),
            p.feet.copy(),
        ),
        "planned swing": lambda: step_math.planned_swing(setup.plan_swing, p.counters, p.swing, p.swing_f),
        "rewards": lambda: rewards.reward_terms(
            p.motion,
            p.v_command,
            p.action,
            p.last_action,
            ph.actuator_force,
            p.actuators,
            p.contact,
            p.swing_f,
            p.feet,
            p.distance,
            setup.params,
            setup.reward_scales,
            p.outcome,
            rows,
            p.terms,
            p.reward,
        ),
        "info dict": lambda: step_info(p, env.data.geom_xpos[env.world.ids.foot_geoms], 0),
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


def time_env_and_physics(
    made: gym.Env, steps: int, repeats: int
) -> tuple[list[float], list[float], list[float], list[float]]:
    """Alternating rounds of the zero-action env as ``gymnasium.make`` returns it (``made``, its
    wrappers included), of the same env unwrapped, of bare ``mj_step`` over its joint targets, and
    of the same on the model without the contact sensors."""
    env = made.unwrapped
    episode = round(env.config.episode_duration / env.dt)
    plain = model_without_contact_sensors(env)
    t_made, t_env, t_raw, t_plain = [], [], [], []
    for _ in range(repeats):
        t_made.append(time_env(made, steps)[0])
        seconds, ctrl = time_env(env, steps)
        t_env.append(seconds)
        t_raw.append(time_raw_physics(env, ctrl, episode))
        t_plain.append(time_raw_physics(env, ctrl, episode, plain))
    return t_made, t_env, t_raw, t_plain


# --- a batch -----------------------------------------------------------------------------------


class _TimedPhysics:
    """Wraps a BatchPhysics' step to add up the seconds spent in ``Batch.step``."""

    def __init__(self, physics: BatchPhysics) -> None:
        self.physics, self.seconds = physics, 0.0
        self._step = physics.step
        physics.step = self.step

    def step(self, nstep: int, ids=None) -> None:
        t0 = time.perf_counter()
        self._step(nstep, ids)
        self.seconds += time.perf_counter() - t0


def time_batch(n: int, threads: int, steps: int) -> dict[str, float]:
    """One round of a batch of ``n`` robots on ``threads`` threads: env steps/s over ``steps`` steps
    of the zero-action trot (after warm-up), the share of the step around the physics, and the
    single-thread raw ``mj_step`` rate of up to 16 of its robots replayed on the same targets."""
    env = QuadTrotVectorEnv(num_envs=n, num_threads=threads)
    env.reset(seed=0)
    zero = np.zeros((n, 12))
    for _ in range(BATCH_WARMUP):
        env.step(zero)
    k = min(n, RAW_REPLAY_ROBOTS)
    batch = env.physics.batch
    start = batch.state[:k].copy()
    ctrl = np.empty((steps, k, env.model.nu))
    timer = _TimedPhysics(env.physics)
    t0 = time.perf_counter()
    for s in range(steps):
        env.step(zero)
        ctrl[s] = env.physics.ctrl[:k]
    wall = time.perf_counter() - t0
    # the same robot-steps on one thread, bare mj_step on one MjData per robot
    model, frame_skip = env.model, env.setup.frame_skip
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    datas = [mujoco.MjData(model) for _ in range(k)]
    for i, data in enumerate(datas):
        mujoco.mj_setState(model, data, start[i], spec)
    t1 = time.perf_counter()
    for s in range(steps):
        for i, data in enumerate(datas):
            data.ctrl[:] = ctrl[s, i]
            mujoco.mj_step(model, data, nstep=frame_skip)
    raw = time.perf_counter() - t1
    env.close()
    return {
        "env_steps_per_s": n * steps / wall,
        "around_physics_share": (wall - timer.seconds) / wall,
        "around_physics_us_per_step": (wall - timer.seconds) / steps * 1e6,
        "raw_single_thread_steps_per_s": k * steps / raw,
    }


def batch_scaling(sizes: list[int], threads: list[int], steps: int, repeats: int) -> dict[str, dict[str, float]]:
    """Best round of :func:`time_batch` for every (size, threads), the rounds interleaved."""
    runs: dict[str, list[dict[str, float]]] = {f"{n}x{t}": [] for n in sizes for t in threads}
    for _ in range(repeats):
        for n in sizes:
            for t in threads:
                runs[f"{n}x{t}"].append(time_batch(n, t, steps))
    out = {}
    for key, rounds in runs.items():
        top = max(rounds, key=lambda r: r["env_steps_per_s"])
        out[key] = {
            **top,
            "raw_single_thread_steps_per_s": max(r["raw_single_thread_steps_per_s"] for r in rounds),
            "around_physics_share_median": float(np.median([r["around_physics_share"] for r in rounds])),
            "rounds": len(rounds),
        }
        out[key]["speedup_vs_raw_single_thread"] = (
            out[key]["env_steps_per_s"] / out[key]["raw_single_thread_steps_per_s"]
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2_000)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--batch-steps", type=int, default=300)
    parser.add_argument("--batch-repeats", type=int, default=3)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 64, 256])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    steps = args.steps
    load_before = os.getloadavg()

    made = gym.make("QuadTrot-v0")  # as a user makes it, Gymnasium's wrappers included
    env = made.unwrapped
    runs_made, runs_env, runs_raw, runs_plain = time_env_and_physics(made, steps, args.repeats)
    t_zero, t_raw, t_plain = min(runs_env), min(runs_raw), min(runs_plain)
    ratios = [e / r for e, r in zip(runs_env, runs_raw, strict=True)]
    made_ratios = [m / r for m, r in zip(runs_made, runs_raw, strict=True)]
    made_ratio = float(np.median(made_ratios))
    t_pi = best(lambda: time_env(env, steps, PIAttitudeController(env))[0], args.repeats)
    ant = gym.make("Ant-v5").unwrapped
    t_ant = best(lambda: time_env(ant, steps)[0], args.repeats)
    parts = time_step_parts(env)
    scaling = batch_scaling(args.sizes, args.threads, args.batch_steps, args.batch_repeats)

    sps = {"env_zero": steps / t_zero, "env_pi": steps / t_pi, "raw_physics": steps / t_raw, "ant_v5": steps / t_ant}
    sps["raw_physics_without_contact_sensors"] = steps / t_plain
    ratio = t_zero / t_raw
    key64 = "64x2" if "64x2" in scaling else max(scaling, key=lambda k: scaling[k]["env_steps_per_s"])
    b64 = scaling[key64]
    floors = {
        "overhead_ratio_max": OVERHEAD_FLOOR,
        "overhead_ratio_met": ratio <= OVERHEAD_FLOOR,
        "gym_make_overhead_ratio_max": OVERHEAD_FLOOR,
        "gym_make_overhead_ratio_met": made_ratio <= OVERHEAD_FLOOR,
        "batch_speedup_min": 1.7,
        "batch": key64,
        "batch_speedup": b64["speedup_vs_raw_single_thread"],
        "batch_speedup_met": b64["speedup_vs_raw_single_thread"] >= 1.7,
        "around_physics_share_max": 0.05,
        "around_physics_share": b64["around_physics_share"],
        "around_physics_share_met": b64["around_physics_share"] <= 0.05,
    }
    result = {
        "benchmark": "throughput",
        "machine": machine(),
        "load_average_before_after": [list(load_before), list(os.getloadavg())],
        "steps": steps,
        "frame_skip": env.frame_skip,
        "control_dt_s": env.dt,
        "steps_per_s": sps,
        "overhead_ratio": ratio,
        "overhead_ratio_runs": ratios,
        "overhead_ratio_median": float(np.median(ratios)),
        "overhead_ratio_with_pi": t_pi / t_raw,
        "gym_make_overhead_ratio": made_ratio,
        "gym_make_overhead_ratio_runs": made_ratios,
        "contact_sensor_cost_ratio": t_raw / t_plain,
        "real_time_factor": sps["env_zero"] * env.dt,
        "per_step_us": {"env_zero": t_zero / steps * 1e6, "raw_physics": t_raw / steps * 1e6},
        "python_overhead_us": (t_zero - t_raw) / steps * 1e6,
        "step_parts_us": parts,
        "batch_steps": args.batch_steps,
        "batch": scaling,
        "floor": floors,
    }
    md = [
        "# Throughput",
        "",
        f"Machine: {os.cpu_count()} CPUs; load average {load_before[0]:.1f} before, {os.getloadavg()[0]:.1f} after "
        "(other jobs share the machine: best-of-rounds numbers).",
        "",
        "## One robot (one core)",
        "",
        "| what | steps/s | real-time factor |",
        "|---|---|---|",
        *(f"| {k} | {v:,.0f} | {v * env.dt:,.1f} |" for k, v in sps.items() if k != "ant_v5"),
        f"| Ant-v5 (peer, its own dt {ant.dt} s) | {sps['ant_v5']:,.0f} | {sps['ant_v5'] * ant.dt:,.1f} |",
        "",
        f"An env step as `gymnasium.make` returns the env (its wrappers included) / raw physics of its "
        f"{env.frame_skip} substeps, median over {len(made_ratios)} paired rounds: **{made_ratio:.3f}×** "
        f"(floor ≤ {OVERHEAD_FLOOR}, {'met' if floors['gym_make_overhead_ratio_met'] else 'not met'}).",
        "",
        f"The env unwrapped / raw physics: **{ratio:.3f}×** best round (floor ≤ {OVERHEAD_FLOOR}); "
        f"with the PI computing actions: {t_pi / t_raw:.3f}×. Median over the {len(ratios)} paired rounds: "
        f"{np.median(ratios):.3f}×. The raw physics includes the ground-contact sensors the env reads its "
        f"contacts from; they cost {100 * (t_raw / t_plain - 1):+.1f} % of the physics without them.",
        "",
        f"Per step: env {t_zero / steps * 1e6:.1f} µs, raw physics {t_raw / steps * 1e6:.1f} µs, so "
        f"{(t_zero - t_raw) / steps * 1e6:.1f} µs around the physics. Its stages timed alone (warm caches):",
        "",
        "| stage | µs per call |",
        "|---|---|",
        *(f"| {k} | {v:.2f} |" for k, v in parts.items()),
        "",
        f"## A batch (`gymnasium.make_vec`, {args.batch_steps} steps of the zero-action trot, best of "
        f"{args.batch_repeats} rounds)",
        "",
        "| robots | threads | env steps/s | × single-thread raw mj_step | around the physics |",
        "|---|---|---|---|---|",
        *(
            f"| {k.split('x')[0]} | {k.split('x')[1]} | {v['env_steps_per_s']:,.0f} | "
            f"{v['speedup_vs_raw_single_thread']:.2f}× | {100 * v['around_physics_share']:.1f} % "
            f"({v['around_physics_us_per_step']:.0f} µs) |"
            for k, v in scaling.items()
        ),
        "",
        f"Single-thread raw `mj_step` of the same robot-steps (up to {RAW_REPLAY_ROBOTS} robots replayed from "
        f"their state, same targets): {b64['raw_single_thread_steps_per_s']:,.0f} steps/s in the {key64} rounds. "
        f"Floors: batch of 64 on 2 threads ≥ 1.7× that rate: **{b64['speedup_vs_raw_single_thread']:.2f}×** "
        f"({'met' if floors['batch_speedup_met'] else 'not met'}); ≤ 5 % of its step around the physics: "
        f"**{100 * b64['around_physics_share']:.1f} %** ({'met' if floors['around_physics_share_met'] else 'not met'}).",
        "",
        "Produced by `python -m benchmarks.bench_throughput`.",
    ]
    write_results("throughput", result, md)


if __name__ == "__main__":
    main()
