"""SB3 PPO training throughput on the native batch, against the batch env's own rate, with where the time goes.

Usage: python -m benchmarks.bench_training [--steps 65536] [--rounds 4] [--recipes ppo_batch.yml ppo_batch_fast.yml]
    [--env-kwargs JSON] [--torch-threads 1] [--subproc]

For each recipe (an rl-zoo3 file of ``hyperparams/``, its ``QuadTrot-v0`` entry), in one process run:

* **PPO**: SB3 PPO with the recipe (VecNormalize included) on the batch for ``--steps`` env steps,
  in ``--rounds`` calls of ``learn``; env steps/s of its wall time;
* **the env alone**: a second :class:`quadtrot_env.sb3.BatchVecEnv` of the recipe's ``n_envs``
  robots, no learning, stepping the zero action (the issue's reference) and Gaussian actions of the
  recipe's first policy's spread (its action means start at ~0, its noise at ``exp(log_std_init)``,
  e^-3.5 ≈ 0.03), ``--steps / rounds / 4`` env steps of each right before and right after each round,
  so that a change of the machine's load moves both sides;
* their ratios, and PPO's wall time beyond the env alone's for the same env steps.

PPO's wall time is split into the env step (a :class:`~quadtrot_env.sb3.StepTimer` around the
batch), VecMonitor + VecNormalize (a second StepTimer around VecNormalize, less the first), the
policy's forward pass in ``collect_rollouts`` (torch forward hooks on the policy: the gradient
updates call ``evaluate_actions``, not ``forward``), the rest of the collection (observations to
tensors, action clipping, the rollout buffer, time-limit bootstrap values, GAE; the rollout's time
from callbacks at its start and end, less the three above) and the gradient updates (the rest of
``learn``). torch runs on one thread (``--torch-threads``): on a 2-core machine shared with other
jobs, torch's default of one thread per core spends most of an update spinning
(``benchmarks/results/archive/torch_threads/``).

``--subproc`` adds ``hyperparams/ppo.yml`` on 2 ``SubprocVecEnv`` workers (``quadtrot train --vec
subproc``), the batch's earlier comparison (floor: the batch ≥ 1.5× its env steps/s).
Writes ``benchmarks/results/training_throughput.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import RESULTS, machine, write_results

HYPERPARAMS = Path(__file__).resolve().parent.parent / "hyperparams"
QUADTROT = "quadtrot_env:QuadTrot-v0"  # the module prefix registers the env in the worker processes
RECIPES = ("ppo_batch.yml", "ppo_batch_fast.yml")
PARTS = ("env_step", "vec_wrappers", "inference", "buffer_and_loop", "update")
PART_NAMES = {
    "env_step": "env step (BatchVecEnv)",
    "vec_wrappers": "VecMonitor + VecNormalize",
    "inference": "policy forward (collection)",
    "buffer_and_loop": "buffer, tensors, GAE, loop",
    "update": "gradient updates",
}


def _rollout_timer() -> Any:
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


class ForwardTimer:
    """Wall seconds of a torch module's ``forward`` calls made through ``module(...)``, by hooks."""

    def __init__(self, module: Any):
        self.seconds, self.calls, self._start = 0.0, 0, 0.0
        self._hooks = [module.register_forward_pre_hook(self._pre), module.register_forward_hook(self._post)]

    def _pre(self, *_: Any) -> None:
        self._start = time.perf_counter()

    def _post(self, *_: Any) -> None:
        self.seconds += time.perf_counter() - self._start
        self.calls += 1

    def remove(self) -> None:
        for hook in self._hooks:
            hook.remove()


def breakdown(wall_s: float, collect_s: float, env_s: float, env_and_wrappers_s: float, inference_s: float) -> dict:
    """PPO's wall time in the :data:`PARTS`, seconds; they add up to ``wall_s``."""
    if not 0 <= env_s <= env_and_wrappers_s <= collect_s <= wall_s or not 0 <= inference_s <= collect_s:
        raise ValueError(
            "timings must nest (0 <= env <= env+wrappers <= collect <= wall, inference <= collect); got "
            f"{wall_s=}, {collect_s=}, {env_s=}, {env_and_wrappers_s=}, {inference_s=}"
        )
    return {
        "env_step": env_s,
        "vec_wrappers": env_and_wrappers_s - env_s,
        "inference": inference_s,
        "buffer_and_loop": collect_s - env_and_wrappers_s - inference_s,
        "update": wall_s - collect_s,
    }


def recipe(name: str, env_id: str = "QuadTrot-v0") -> dict[str, Any]:
    """The parsed ``env_id`` entry of ``hyperparams/<name>`` (or of the file ``name``)."""
    from quadtrot_env.run_plan import load_hyperparams

    path = Path(name) if Path(name).is_file() else HYPERPARAMS / name
    return load_hyperparams("ppo", env_id, path=path)


class EnvAlone:
    """The batch of ``n_envs`` robots stepping without learning: env steps and seconds added up, per action.

    ``zero``: the zero action. ``noise``: Gaussian actions of standard deviation ``noise_std`` (a
    recipe's ``exp(log_std_init)``: what its first policy samples around its near-zero mean), seeded.
    """

    ACTIONS = ("zero", "noise")

    def __init__(self, n_envs: int, env_kwargs: dict, noise_std: float):
        from quadtrot_env.sb3 import BatchVecEnv

        self.venv = BatchVecEnv(n_envs, env_kwargs)
        self.venv.seed(0)
        self.venv.reset()
        self.shape = (n_envs, *self.venv.action_space.shape)
        self.noise_std, self.rng = noise_std, np.random.default_rng(0)
        self.env_steps = dict.fromkeys(self.ACTIONS, 0)
        self.seconds = dict.fromkeys(self.ACTIONS, 0.0)
        for _ in range(10):  # warm-up
            self.venv.step(np.zeros(self.shape, dtype=np.float32))

    def run(self, env_steps: int) -> None:
        """``env_steps`` (rounded down to whole batch steps, at least one) of each kind of action."""
        calls = max(1, env_steps // self.venv.num_envs)
        for kind in self.ACTIONS:
            actions = np.zeros((calls, *self.shape), dtype=np.float32)
            if kind == "noise":
                actions = (self.noise_std * self.rng.standard_normal(actions.shape)).astype(np.float32)
            start = time.perf_counter()
            for a in actions:
                self.venv.step(a)
            self.seconds[kind] += time.perf_counter() - start
            self.env_steps[kind] += calls * self.venv.num_envs

    def rates(self) -> dict[str, float]:
        return {kind: self.env_steps[kind] / self.seconds[kind] for kind in self.ACTIONS}


def _ppo(hp: dict[str, Any], env_kwargs: dict, backend: str) -> tuple[Any, Any, Any, Any]:
    """The PPO model on the timed vector env, and its (inner, outer) step timers and forward timer."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecMonitor, VecNormalize

    from quadtrot_env.sb3 import BatchVecEnv, StepTimer

    hp = dict(hp)
    n_envs = hp.pop("n_envs")
    for key in ("n_timesteps", "policy", "env_kwargs"):
        hp.pop(key, None)
    normalize = hp.pop("normalize")
    if backend == "batch":
        base = BatchVecEnv(n_envs, env_kwargs)
        base.seed(0)
    else:
        base = make_vec_env(QUADTROT, n_envs=n_envs, seed=0, vec_env_cls=SubprocVecEnv, env_kwargs=env_kwargs)
    inner = StepTimer(base)
    outer = StepTimer(VecNormalize(VecMonitor(inner), **normalize))
    model = PPO("MlpPolicy", outer, seed=0, device="cpu", verbose=0, **hp)
    return model, inner, outer, ForwardTimer(model.policy)


def ppo_run(
    hp: dict[str, Any], env_kwargs: dict, steps: int, rounds: int = 1, backend: str = "batch"
) -> dict[str, Any]:
    """PPO with the parsed recipe ``hp`` for ``steps`` env steps, in ``rounds`` calls of ``learn`` (on the
    batch, the env alone runs ``steps / rounds / 2`` env steps before and after each): env steps/s, where
    PPO's time went, and the env alone's env steps/s."""
    model, inner, outer, forward = _ppo(hp, env_kwargs, backend)
    noise_std = float(np.exp(hp.get("policy_kwargs", {}).get("log_std_init", 0.0)))
    alone = EnvAlone(hp["n_envs"], env_kwargs, noise_std) if backend == "batch" else None
    timer = _rollout_timer()
    wall = 0.0
    for r in range(rounds):
        if alone is not None:
            alone.run(steps // rounds // 4)
        start = time.perf_counter()
        model.learn(total_timesteps=steps // rounds, callback=timer, reset_num_timesteps=r == 0)
        wall += time.perf_counter() - start
        if alone is not None:
            alone.run(steps // rounds // 4)
    forward.remove()
    outer.close()
    parts = breakdown(wall, timer.collect, inner.step_s, outer.step_s, forward.seconds)
    out = {
        "n_envs": hp["n_envs"],
        "env_steps": model.num_timesteps,
        "env_steps_per_s": model.num_timesteps / wall,
        "wall_s": wall,
        "seconds": parts,
        "share": {k: v / wall for k, v in parts.items()},
        "env_step_inside_env_steps_per_s": model.num_timesteps / inner.step_s,
        "forward_calls": forward.calls,
        "updates": model._n_updates,
    }
    if alone is not None:
        alone.venv.close()
        out["env_alone"] = {"noise_std": noise_std, "env_steps": alone.env_steps, "seconds": alone.seconds,
                            "env_steps_per_s": alone.rates()}  # fmt: skip
    return out


def recipe_summary(hp: dict[str, Any]) -> str:
    samples = hp["n_envs"] * hp["n_steps"]
    return (
        f"{hp['n_envs']} robots × {hp['n_steps']} steps = {samples:,} samples/update, "
        f"{hp['n_epochs']} epochs of {samples // hp['batch_size']} minibatches of {hp['batch_size']}"
    )


def compare(names: list[str], env_kwargs: dict, steps: int, rounds: int) -> dict[str, dict[str, Any]]:
    """Per recipe: the PPO run, the env alone around it, and their ratio."""
    out = {}
    for name in names:
        hp = recipe(name)
        run = ppo_run(hp, env_kwargs, steps, rounds)
        alone = run.pop("env_alone")
        out[name] = {
            "recipe": recipe_summary(hp),
            "env_alone": alone,
            "ppo": run,
            "ratio": {k: run["env_steps_per_s"] / v for k, v in alone["env_steps_per_s"].items()},
        }
    return out


def markdown(result: dict[str, Any]) -> list[str]:
    load = result["load_average_before_after"]
    md = [
        f"# SB3 PPO training throughput on the native batch ({result['steps']:,} env steps per run, one run)",
        "",
        f"Machine: {result['machine']['cpus']} CPUs, **shared with other agents' jobs** (load average "
        f"{load[0][0]:.1f} before, {load[1][0]:.1f} after); torch on {result['torch_threads']} thread(s); "
        f"`QuadTrot-v0`, env kwargs {json.dumps(result['env_kwargs'])}. The load moves the absolute rates "
        "between runs; the ratio to the env alone, measured around each round of each PPO run, less. It still "
        "reads high under load: other jobs slow the env's two simulation threads more than torch's one. "
        "Compare recipes within one run.",
        "",
        "| recipe | | env alone, zero action, env steps/s | PPO, env steps/s | **PPO / env alone** | "
        "env alone, the first policy's noise | PPO / that |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in result["recipes"].items():
        e, ratio = r["env_alone"], r["ratio"]
        md.append(
            f"| `{name}` | {r['recipe']} | {e['env_steps_per_s']['zero']:,.0f} | {r['ppo']['env_steps_per_s']:,.0f} | "
            f"**{100 * ratio['zero']:.0f} %** | {e['env_steps_per_s']['noise']:,.0f} (σ {e['noise_std']:.3f}) | "
            f"{100 * ratio['noise']:.0f} % |"
        )
    md += [
        "",
        "Where PPO's wall time goes (seconds, share):",
        "",
        "| recipe | " + " | ".join(PART_NAMES[p] for p in PARTS) + " | env step inside PPO, env steps/s |",
        "|---|" + "---|" * (len(PARTS) + 1),
    ]
    for name, r in result["recipes"].items():
        p = r["ppo"]
        cells = [f"{p['seconds'][k]:.1f} s ({100 * p['share'][k]:.0f} %)" for k in PARTS]
        md.append(f"| `{name}` | " + " | ".join(cells) + f" | {p['env_step_inside_env_steps_per_s']:,.0f} |")
    md += [
        "",
        "PPO's wall time beyond the env alone's time for the same env steps (zero action), and what it is:",
        "",
        "| recipe | wall | env alone, same steps | **beyond** | env step above the env alone | gradient updates | rest |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in result["recipes"].items():
        p = r["ppo"]
        alone = p["env_steps"] / r["env_alone"]["env_steps_per_s"]["zero"]
        env, update = p["seconds"]["env_step"] - alone, p["seconds"]["update"]
        beyond = p["wall_s"] - alone
        md.append(
            f"| `{name}` | {p['wall_s']:.1f} s | {alone:.1f} s | **{beyond:.1f} s** | {env:.1f} s | {update:.1f} s | "
            f"{beyond - env - update:.1f} s |"
        )
    if "subproc" in result:
        s = result["subproc"]
        md += [
            "",
            f"`ppo.yml` on 2 `SubprocVecEnv` workers: {s['env_steps_per_s']:,.0f} env steps/s; the batch "
            + "; ".join(f"`{k}` **{v:.2f}×**" for k, v in result["batch_speedup"].items())
            + f" (floor ≥ 1.5×: {'met' if result['floor']['met'] else 'not met'}).",
        ]
    md += ["", f"Produced by `{result['command']}`."]
    return md


def main() -> None:
    import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=65_536, help="env steps per PPO run (a multiple of the rollouts)")
    parser.add_argument("--recipes", nargs="+", default=list(RECIPES), help="rl-zoo3 files of hyperparams/")
    parser.add_argument("--env-kwargs", type=json.loads, default={}, help="QuadTrot-v0 kwargs (JSON)")
    parser.add_argument("--rounds", type=int, default=4, help="learn calls per run, the env alone around each")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--subproc", action="store_true", help="also ppo.yml on 2 SubprocVecEnv workers")
    parser.add_argument("--out", type=Path, default=RESULTS, help="folder of the results (default %(default)s)")
    args = parser.parse_args()
    for name in ("steps", "rounds", "torch_threads"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1; got {getattr(args, name)}")
    import torch

    import controllers  # noqa: F401  (registers base_policy="pi")

    torch.set_num_threads(args.torch_threads)
    load_before = os.getloadavg()
    result: dict[str, Any] = {
        "benchmark": "training_throughput",
        "machine": machine(),
        "steps": args.steps,
        "env_kwargs": args.env_kwargs,
        "rounds": args.rounds,
        "torch_threads": args.torch_threads,
        "recipes": compare(args.recipes, args.env_kwargs, args.steps, args.rounds),
    }
    if args.subproc:
        result["subproc"] = ppo_run(recipe("ppo.yml"), args.env_kwargs, args.steps, backend="subproc")
        result["batch_speedup"] = {
            k: r["ppo"]["env_steps_per_s"] / result["subproc"]["env_steps_per_s"] for k, r in result["recipes"].items()
        }
        result["floor"] = {"batch_speedup_min": 1.5, "met": all(s >= 1.5 for s in result["batch_speedup"].values())}
    result["load_average_before_after"] = [list(load_before), list(os.getloadavg())]
    extra = "" if args.steps == 65_536 else f" --steps {args.steps}"
    extra += "" if args.rounds == 4 else f" --rounds {args.rounds}"
    extra += "" if args.torch_threads == 1 else f" --torch-threads {args.torch_threads}"
    extra += "" if list(args.recipes) == list(RECIPES) else " --recipes " + " ".join(args.recipes)
    extra += f" --env-kwargs '{json.dumps(args.env_kwargs)}'" if args.env_kwargs else ""
    extra += " --subproc" if args.subproc else ""
    result["command"] = "python -m benchmarks.bench_training" + extra
    write_results("training_throughput", result, markdown(result), args.out)


if __name__ == "__main__":
    main()
