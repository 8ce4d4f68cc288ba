"""The ``quadtrot`` command: ``paper``, ``evaluate``, ``benchmark``, ``train``, ``export``, ``video``, ``figures``, ``render``.

Outputs go to ``quadtrot_out/`` (``paper``, ``benchmark``, ``figures``, ``video``, ``render``) and ``runs/``
(``train``) under the current folder unless ``--out`` says otherwise. A bad argument or input file
ends the command with one sentence naming it (exit status 2), not a traceback."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

DEFAULT_OUT = Path("quadtrot_out")
ENV_IDS = ("QuadTrot-v0", "QuadTrotJoystick-v0")
JOYSTICK_ENV_ID = ENV_IDS[1]


def _cmd_figures(args: argparse.Namespace) -> int:
    from quadtrot_env import figures

    result = figures.write_all(args.out)
    print(json.dumps(result, indent=2))
    return 0


PAPER_SUMMARY = ("rms_attitude_deg", "max_abs_roll_deg", "max_abs_pitch_deg", "forward_distance_m", "fell")
"""Columns of ``quadtrot paper``'s printed summary (``metrics.json`` and ``report.md`` have the rest)."""


def _cmd_paper(args: argparse.Namespace) -> int:
    _say_if_compiling()
    from quadtrot_env.experiment import run_paper_experiment

    seeds = list(range(args.seed, args.seed + args.seeds))
    result = run_paper_experiment(args.out, seeds=seeds, video=not args.no_video)
    out = Path(args.out).resolve()
    print(f"\nmeans over seeds {seeds[0]}-{seeds[-1]}:")
    print(f"{'policy':<24}" + "".join(f"{c:>20}" for c in PAPER_SUMMARY))
    for name, metrics in result["summary"].items():
        print(f"{name:<24}" + "".join(f"{metrics[c]['mean']:>20.3f}" for c in PAPER_SUMMARY))
    print(
        f"wrote {len(result['files'])} files to {out}: the report is {out / 'report.md'}, every number in metrics.json"
    )
    return 0


def _say_if_compiling() -> None:
    """The first run compiles the simulation kernels for several seconds: say so before it starts."""
    from quadtrot_env.jit import uncached_kernels

    if uncached_kernels():
        print("compiling the simulation kernels (numba; once, then cached) ...", flush=True)


def load_policy(spec: str, env_kwargs: dict[str, Any], env_id: str | None = None) -> tuple[Any, Any]:
    """``(env, policy)`` for ``pi``, ``open-loop``, ``foot-placement``, a path to a
    stable-baselines3 agent (its ``model.zip`` or folder, with the agent's ``env_kwargs.json``
    under ``env_kwargs``) or to an ONNX file from ``quadtrot export``. The env is ``env_id``, by
    default ``QuadTrot-v0`` for a classical policy and the one an agent was trained on.

    Loading a zip unpickles Python objects: only load files you trust.
    """
    import gymnasium as gym

    from quadtrot_env import ENV_ID

    classical = classical_policies()
    if spec in classical:
        env = gym.make(env_id or ENV_ID, **env_kwargs)
        return env, classical[spec](env)
    path = Path(spec)
    if path.suffix == ".onnx":
        from quadtrot_env.export import load_onnx_policy

        _require_export_extra("quadtrot evaluate --policy FILE.onnx")
        agent: Any = load_onnx_policy(path)
        return _agent_env(agent, env_kwargs, env_id), agent
    if not (path.is_dir() or (path.suffix == ".zip" and path.is_file())):
        raise SystemExit(
            f"--policy must be one of {sorted(classical)}, an SB3 agent .zip / folder or an .onnx export; got {spec!r}"
        )
    from quadtrot_env.agents import load_agent, require_rl_extra

    require_rl_extra("quadtrot evaluate --policy AGENT")
    agent = load_agent(path)
    return _agent_env(agent, env_kwargs, env_id), agent


def _agent_env(agent: Any, env_kwargs: dict[str, Any], env_id: str | None) -> Any:
    """The env an agent (SB3 or ONNX) acts in: its own kwargs and env id unless overridden."""
    import gymnasium as gym

    from quadtrot_env.config import SCENARIO_KNOBS

    own = agent.env_kwargs
    if "scenario" in env_kwargs:  # a new world: keep only the agent's own settings (base policy, rewards)
        own = {k: v for k, v in own.items() if k not in SCENARIO_KNOBS}
    return gym.make(env_id or agent.env_id, **{**own, **env_kwargs})


def classical_policies() -> dict[str, Any]:
    """The classical ladder by CLI name: constructors taking the env."""
    from controllers import FootPlacementPI, OpenLoopTrot, PIAttitudeController

    return {
        "open-loop": OpenLoopTrot,
        "open_loop": OpenLoopTrot,
        "pi": PIAttitudeController,
        "foot-placement": FootPlacementPI,
    }


SUMMARY_METRICS = (
    "rms_attitude_deg",
    "max_abs_roll_deg",
    "max_abs_pitch_deg",
    "heading_drift_deg",
    "forward_distance_m",
    "lateral_drift_m",
    "mean_speed_mps",
    "episode_return",
    "duration_s",
    "fell",
    "physics_error",
)
"""Rows of ``quadtrot evaluate``'s printed summary (the JSON has every metric)."""
TRACKING_METRICS = ("tracking_error_mps", "yaw_rate_error_radps")
"""Rows added to the summary on the joystick task."""


def summary_table(
    summary: dict[str, dict[str, float]], digits: int = 3, rows: tuple[str, ...] = SUMMARY_METRICS
) -> str:
    """A fixed-width table of mean, std, min and max per metric (``rows``), rounded to ``digits``."""
    lines = [f"{'metric':<22}" + "".join(f"{c:>12}" for c in ("mean", "std", "min", "max"))]
    for name in rows:
        s = summary[name]
        lines.append(f"{name:<22}" + "".join(f"{s[c]:>12.{digits}f}" for c in ("mean", "std", "min", "max")))
    return "\n".join(lines)


def _writable_file(path: Path) -> Path:
    """``path`` with its folder created, checked before any episode runs (an error after the
    work would lose it)."""
    if path.is_dir():
        raise SystemExit(f"--json {path}: is a folder; give a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SystemExit(f"--json {path}: cannot create its folder ({exc})") from None
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise SystemExit(f"--json {path}: not writable")
    return path


def _json_dict(text: str) -> dict[str, Any]:
    """``--env-kwargs``: a JSON object."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON ({exc.msg}): {text!r}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(
            f'must be a JSON object of gymnasium.make kwargs, like \'{{"scenario": "push"}}\'; got {text!r}'
        )
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1; got {value}")
    return value


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from quadtrot_env.evaluation import score_episode
    from quadtrot_env.experiment import summarize

    json_path = _writable_file(args.json) if args.json else None
    overrides = dict(args.env_kwargs)
    if args.scenario:
        overrides["scenario"] = args.scenario
    env, policy = load_policy(args.policy, overrides, args.env_id)
    cfg = env.unwrapped.config
    seeds = range(args.seed, args.seed + args.episodes)
    per_seed = [score_episode(env, policy, s) for s in tqdm(seeds, desc=f"evaluate {args.policy}", unit="ep")]
    result = {
        "policy": args.policy,
        "env_id": env.unwrapped.spec.id if env.unwrapped.spec else None,
        "env_kwargs": {k: v for k, v in vars(cfg).items() if k not in ("reward_scales", "randomization")},
        "seeds": list(seeds),
        "summary": summarize(per_seed),
        "per_seed": per_seed,
    }
    text = json.dumps(result, indent=2, default=str)
    if json_path is None:
        print(text)
    else:
        json_path.write_text(text + "\n")
    print(f"{args.policy}: {len(per_seed)} episode(s), seeds {seeds.start}-{seeds.stop - 1}")
    joystick = result["env_id"] == JOYSTICK_ENV_ID
    print(summary_table(result["summary"], rows=SUMMARY_METRICS + (TRACKING_METRICS if joystick else ())))
    if json_path is not None:
        print(f"wrote {json_path}")
    return 0


def _require_export_extra(what: str) -> None:
    """Exit with the install hint where the ``export`` extra is missing (instead of a traceback)."""
    from quadtrot_env.export import require_export_extra

    try:
        require_export_extra(what)
    except ImportError as exc:
        raise SystemExit(str(exc)) from None


def _cmd_export(args: argparse.Namespace) -> int:
    from quadtrot_env.agents import require_rl_extra
    from quadtrot_env.export import export_onnx

    require_rl_extra("quadtrot export")
    _require_export_extra("quadtrot export")
    result = export_onnx(args.agent, args.onnx)
    norm = "normalisation folded in" if result.normalized else "no normalisation"
    print(
        f"wrote {result.path}: {result.algo.upper()} policy for {result.env_id}, observation {result.obs_dim} "
        f"-> action {result.act_dim}, {norm}; max |action - SB3's| on {result.checked} observations "
        f"{result.max_abs_diff:.2g}"
    )
    return 0


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from quadtrot_env.benchmark.run import SCORES_FILE, run_benchmark
    from quadtrot_env.benchmark.suites import suite

    out = args.out if args.resume is None else args.resume
    if args.resume is not None and args.out is not None and args.out.resolve() != args.resume.resolve():
        raise SystemExit(f"--resume {args.resume} continues the run in that folder; drop --out {args.out}")
    out = out or DEFAULT_OUT / "benchmark"
    if args.ray is not None and args.workers > 1:
        raise SystemExit("--workers and --ray: choose one (Ray places the episodes on its own workers)")
    chosen = suite(args.suite, episode_duration=args.episode_duration)
    _say_if_compiling()
    try:
        scores = run_benchmark(
            args.policies,
            chosen,
            out,
            workers=args.workers,
            resume=args.resume is not None,
            use_ray=args.ray is not None,
            ray_address=args.ray or None,
            rerun_references=args.rerun_references,
        )
    except KeyboardInterrupt:
        print(f"\nstopped; the finished episodes are kept: add --resume {out} to the same command to go on")
        return 130
    print(f"{'policy':<24}{'source':>10}{'episodes':>10}{'pass rate':>11}{'fall rate':>11}{'trot rate':>11}")
    for name, p in scores["policies"].items():
        s = p["summary"]
        print(
            f"{name:<24}{p['source']:>10}{s['episodes']:>10}"
            f"{s['pass_rate']:>11.2f}{s['fall_rate']:>11.2f}{s['trot_rate']:>11.2f}"
        )
    print(f"wrote {out / SCORES_FILE}, {out / 'report.md'} and {out / 'report.html'} ({scores['wall_s']:.0f} s)")
    return 0


VIDEO_SUFFIXES = (".mp4", ".gif")


def _cmd_video(args: argparse.Namespace) -> int:
    from quadtrot_env.experiment import record_video

    classical = classical_policies()
    if args.policy not in classical:
        raise SystemExit(f"--policy must be one of {sorted(classical)}; got {args.policy!r}")
    if args.out.suffix not in VIDEO_SUFFIXES:
        raise SystemExit(f"--out {args.out}: name an .mp4 or .gif file (the suffix picks the format)")
    out = _writable_file(args.out)
    print(record_video(classical[args.policy], args.seed, out, args.env_kwargs, gif=out.suffix == ".gif"))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from quadtrot_env.rendering import render_robot_picture

    print(render_robot_picture(args.out))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="quadtrot", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("figures", help="write the paper's kinematics/trajectory figures (Figs. 9-13)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT / "figures")
    p.set_defaults(func=_cmd_figures)

    p = sub.add_parser("paper", help="run the paper's experiment: plots, video, metrics.json, report.md")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT / "paper")
    p.add_argument("--seeds", type=int, default=3, help="number of seeds (default 3)")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--no-video", action="store_true", help="skip the MP4")
    p.set_defaults(func=_cmd_paper)

    p = sub.add_parser("evaluate", help="score a policy over seeded episodes (QuadTrot-v0 or the joystick task)")
    p.add_argument(
        "--policy",
        default="pi",
        help="pi | open-loop | foot-placement | PATH.zip or agent folder (trusted files only) | FILE.onnx",
    )
    p.add_argument(
        "--env-id",
        choices=ENV_IDS,
        default=None,
        help="the task (default: QuadTrot-v0 for a classical policy, the one an agent was trained on)",
    )
    p.add_argument("--scenario", default=None, help="scenario preset (flat, push, payload, ...)")
    p.add_argument("--env-kwargs", type=_json_dict, default={}, help="JSON dict of extra gymnasium.make kwargs")
    p.add_argument("--episodes", type=_positive_int, default=5, help="number of episodes (at least 1)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, default=None, help="also write the result here")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("benchmark", help="score policies against the classical ladder on a suite; scores and a report")
    p.add_argument(
        "policies",
        nargs="+",
        metavar="POLICY",
        help="open-loop | pi | foot-placement | agent folder or .zip (trusted files only) | package.module:factory",
    )
    p.add_argument("--suite", choices=("quick", "standard", "full"), default="quick")
    p.add_argument("--out", type=Path, default=None, help="output folder (default quadtrot_out/benchmark)")
    p.add_argument("--workers", type=_positive_int, default=1, help="local worker processes (default 1)")
    p.add_argument("--resume", type=Path, default=None, metavar="DIR", help="continue the killed run in DIR")
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run the episodes as Ray tasks: a local Ray, or the cluster at ADDRESS (host:port or auto)",
    )
    p.add_argument(
        "--rerun-references", action="store_true", help="recompute the ladder instead of reading the shipped scores"
    )
    p.add_argument(
        "--episode-duration",
        type=float,
        default=None,
        help="cut every episode to this many seconds (a smoke test: not comparable, no references)",
    )
    p.set_defaults(func=_cmd_benchmark)

    sub.add_parser("train", help="train PPO/SAC with stable-baselines3 (see quadtrot train --help)")

    p = sub.add_parser("export", help="write an SB3 agent as one ONNX graph (normalisation and action scaling in it)")
    p.add_argument("agent", type=Path, help="agent or run folder, or model .zip (trusted files only)")
    p.add_argument("--onnx", type=Path, required=True, help="the .onnx file to write")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("video", help="record one episode of a classical policy (MP4, or GIF by the file name)")
    p.add_argument("--policy", default="foot-placement", help="pi | open-loop | foot-placement")
    p.add_argument(
        "--env-kwargs",
        type=_json_dict,
        default={},
        help='JSON dict of gymnasium.make kwargs, e.g. {"forward_speed": 1.0}',
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=DEFAULT_OUT / "walk.mp4")
    p.set_defaults(func=_cmd_video)

    p = sub.add_parser("render", help="render a picture of the robot (PNG)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT / "anymal_c.png")
    p.set_defaults(func=_cmd_render)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["train"]:  # its own parser: quadtrot train --help
        from quadtrot_env.train import main as train_main

        train_main(argv[1:])
        return 0
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, TypeError, FileNotFoundError) as exc:  # bad input named by the library: one sentence
        print(f"quadtrot {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
