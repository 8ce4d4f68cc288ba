"""SB3 PPO training throughput on QuadTrot-v0 beside Ant-v5, same run, same settings. Prints JSON; writes results.

Usage: python benchmarks/bench_training.py [--steps 40960] [--n-envs 2]

Both envs train with the PPO hyperparameters of ``hyperparams/ppo.yml`` (VecNormalize, SubprocVecEnv
with ``--n-envs`` workers); QuadTrot-v0 in the shipped agent's configuration (push + payload,
``base_policy="pi"``). Reports env steps per second of wall time, rollouts and updates included.
Writes ``benchmarks/results/training_throughput.{json,md}``.
"""

from __future__ import annotations

import argparse
import time

from common import machine, write_results


def ppo_steps_per_s(env_id: str, env_kwargs: dict, steps: int, n_envs: int) -> float:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

    from quadtrot_env.train import load_hyperparams

    hp = load_hyperparams("ppo")
    for key in ("n_envs", "n_timesteps", "policy", "env_kwargs"):
        hp.pop(key, None)
    normalize = hp.pop("normalize")
    venv = make_vec_env(env_id, n_envs=n_envs, seed=0, vec_env_cls=SubprocVecEnv, env_kwargs=env_kwargs)
    venv = VecNormalize(venv, **normalize)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **hp)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    elapsed = time.perf_counter() - start
    venv.close()
    return model.num_timesteps / elapsed


def main() -> None:
    import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40_960)
    parser.add_argument("--n-envs", type=int, default=2)
    args = parser.parse_args()
    agent_kwargs = {"scenario": "push", "payload_mass": 10.0, "payload_offset": 0.1, "base_policy": "pi"}
    quadtrot = "quadtrot_env:QuadTrot-v0"  # the module prefix registers the env in the worker processes
    sps = {
        "QuadTrot-v0 (base_policy=pi, push+payload)": ppo_steps_per_s(quadtrot, agent_kwargs, args.steps, args.n_envs),
        "QuadTrot-v0 (default)": ppo_steps_per_s(quadtrot, {}, args.steps, args.n_envs),
        "Ant-v5": ppo_steps_per_s("Ant-v5", {}, args.steps, args.n_envs),
    }
    result = {"benchmark": "training_throughput", "machine": machine(), "steps": args.steps, "n_envs": args.n_envs}
    result["ppo_env_steps_per_s"] = sps
    md = [
        f"# SB3 PPO training throughput ({args.n_envs} SubprocVecEnv workers, {args.steps:,} steps each, same run)",
        "",
        "| env | env steps/s (wall, rollouts + updates) |",
        "|---|---|",
        *(f"| {k} | {v:,.0f} |" for k, v in sps.items()),
        "",
        "Produced by `python benchmarks/bench_training.py`.",
    ]
    write_results("training_throughput", result, md)


if __name__ == "__main__":
    main()
