"""SB3 PPO training throughput: the native batch against worker processes, with Ant-v5 as a peer. Prints JSON; writes results.

Usage: python -m benchmarks.bench_training [--steps 131072] [--n-envs 2] [--batch-envs 64] [--peers]

Every run trains PPO with the hyperparameters of ``hyperparams/ppo.yml`` (VecNormalize included;
``n_steps`` is per env, so the gradient work per env step is the same at any number of envs) for
``--steps`` env steps, in the same process run, and reports env steps per second of wall time,
and where the time goes: collecting rollouts (env steps, policy inference, buffer) against the
gradient updates, timed by callbacks at each rollout's start and end.

* ``subproc``: ``--n-envs`` ``SubprocVecEnv`` workers (one process per env, steps over pipes),
  the way ``quadtrot train --vec subproc`` runs.
* ``batch``: ``--batch-envs`` robots in one ``mujoco.batch.Batch`` in the training process
  (:class:`quadtrot_env.sb3.BatchVecEnv`), the way ``quadtrot train --vec batch`` runs.

Both on QuadTrot-v0's default config and on the shipped agent's (push + payload,
``base_policy="pi"``). Floor: the batch reaches ≥ 1.5× the env steps/s of the 2-worker run.
torch runs the updates on one thread (``--torch-threads``): on a 2-core machine shared with
other jobs, torch's default of one thread per core spends most of an update spinning (measured:
60 s instead of 0.7 s for one 8,192-sample update).
``--peers`` adds the earlier table: both QuadTrot configs and Gymnasium's Ant-v5 on
``SubprocVecEnv`` at 40,960 steps.
Writes ``benchmarks/results/training_throughput.{json,md}``.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from benchmarks.common import machine, write_results

AGENT_KWARGS = {"scenario": "push", "payload_mass": 10.0, "payload_offset": 0.1, "base_policy": "pi"}
QUADTROT = "quadtrot_env:QuadTrot-v0"  # the module prefix registers the env in the worker processes


def _timing_callback() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class RolloutTimer(BaseCallback):
        """Seconds spent collecting rollouts (the rest of ``learn`` is the updates)."""

        def __init__(self) -> None:
            super().__init__()
            self.collect, self._start = 0.0, 0.0

        def _on_rollout_start(self) -> None:
            self._start = time.perf_counter()

        def _on_rollout_end(self) -> None:
            self.collect += time.perf_counter() - self._start

        def _on_step(self) -> bool:
            return True

    return RolloutTimer()


def ppo_run(env_id: str, env_kwargs: dict, steps: int, n_envs: int, backend: str) -> dict[str, float]:
    """One PPO run of ``steps`` env steps; env steps/s and the collection/update split."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecMonitor, VecNormalize

    from quadtrot_env.run_plan import load_hyperparams

    hp = load_hyperparams("ppo")
    for key in ("n_envs", "n_timesteps", "policy", "env_kwargs"):
        hp.pop(key, None)
    normalize = hp.pop("normalize")
    if backend == "batch":
        from quadtrot_env.sb3 import BatchVecEnv

        venv = VecMonitor(BatchVecEnv(n_envs, env_kwargs))
        venv.seed(0)
    else:
        venv = make_vec_env(env_id, n_envs=n_envs, seed=0, vec_env_cls=SubprocVecEnv, env_kwargs=env_kwargs)
    venv = VecNormalize(venv, **normalize)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **hp)
    timer = _timing_callback()
    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=timer)
    elapsed = time.perf_counter() - start
    venv.close()
    return {
        "env_steps": model.num_timesteps,
        "env_steps_per_s": model.num_timesteps / elapsed,
        "wall_s": elapsed,
        "collect_s": timer.collect,
        "update_s": elapsed - timer.collect,
        "collect_env_steps_per_s": model.num_timesteps / timer.collect,
    }


def main() -> None:
    import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=131_072, help="env steps per run (a multiple of the rollouts)")
    parser.add_argument("--n-envs", type=int, default=2, help="SubprocVecEnv workers")
    parser.add_argument("--batch-envs", type=int, default=64, help="robots of the batch")
    parser.add_argument("--peers", action="store_true", help="also the SubprocVecEnv table with Ant-v5")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch intra-op threads for the updates")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(args.torch_threads)
    load_before = os.getloadavg()
    configs = {"default": {}, "agent (push+payload, base_policy=pi)": AGENT_KWARGS}
    runs: dict[str, dict[str, dict[str, float]]] = {}
    for name, kwargs in configs.items():
        runs[name] = {
            f"subproc x{args.n_envs}": ppo_run(QUADTROT, kwargs, args.steps, args.n_envs, "subproc"),
            f"batch x{args.batch_envs}": ppo_run(QUADTROT, kwargs, args.steps, args.batch_envs, "batch"),
        }
    speedups = {
        name: r[f"batch x{args.batch_envs}"]["env_steps_per_s"] / r[f"subproc x{args.n_envs}"]["env_steps_per_s"]
        for name, r in runs.items()
    }
    result: dict[str, Any] = {
        "benchmark": "training_throughput",
        "machine": machine(),
        "load_average_before_after": [list(load_before), list(os.getloadavg())],
        "steps": args.steps,
        "n_envs": args.n_envs,
        "batch_envs": args.batch_envs,
        "torch_threads": args.torch_threads,
        "ppo": runs,
        "batch_speedup": speedups,
        "floor": {"batch_speedup_min": 1.5, "met": all(s >= 1.5 for s in speedups.values())},
    }
    md = [
        f"# SB3 PPO training throughput ({args.steps:,} env steps per run, same run, `hyperparams/ppo.yml`)",
        "",
        f"Machine: {os.cpu_count()} CPUs; load average {load_before[0]:.1f} before, {os.getloadavg()[0]:.1f} after; "
        f"torch on {args.torch_threads} thread(s).",
        "",
        "| config | vector env | env steps/s (wall) | collecting | gradient updates | collection alone, env steps/s |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        for vec, v in r.items():
            md.append(
                f"| {name} | {vec} | {v['env_steps_per_s']:,.0f} | {v['collect_s']:.1f} s "
                f"({100 * v['collect_s'] / v['wall_s']:.0f} %) | {v['update_s']:.1f} s | {v['collect_env_steps_per_s']:,.0f} |"
            )
    md += [
        "",
        "Batch / subproc env steps/s: "
        + "; ".join(f"{name} **{s:.2f}×**" for name, s in speedups.items())
        + f" (floor ≥ 1.5×: {'met' if result['floor']['met'] else 'not met'}).",
    ]
    if args.peers:
        steps = 40_960
        peers = {
            "QuadTrot-v0 (base_policy=pi, push+payload)": ppo_run(
                QUADTROT, AGENT_KWARGS, steps, args.n_envs, "subproc"
            ),
            "QuadTrot-v0 (default)": ppo_run(QUADTROT, {}, steps, args.n_envs, "subproc"),
            "Ant-v5": ppo_run("Ant-v5", {}, steps, args.n_envs, "subproc"),
        }
        result["ppo_env_steps_per_s"] = {k: v["env_steps_per_s"] for k, v in peers.items()}
        md += [
            "",
            f"Peers ({args.n_envs} SubprocVecEnv workers, {steps:,} steps each):",
            "",
            "| env | env steps/s (wall, rollouts + updates) |",
            "|---|---|",
            *(f"| {k} | {v['env_steps_per_s']:,.0f} |" for k, v in peers.items()),
        ]
    md += ["", "Produced by `python -m benchmarks.bench_training`" + (" --peers" if args.peers else "") + "."]
    write_results("training_throughput", result, md)


if __name__ == "__main__":
    main()
