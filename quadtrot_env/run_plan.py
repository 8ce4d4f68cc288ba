"""What a ``quadtrot train`` run trains, settled before anything is written: the command-line
arguments (checked, each refusal naming the option and its allowed values), the rl-zoo3
hyperparameters they select, and the :class:`RunPlan` built from both (or read back from a run
folder by ``--resume``)."""

from __future__ import annotations

import argparse
import json
import math
import shlex
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from quadtrot_env import ENV_ID, JOYSTICK_ENV_ID
from quadtrot_env.agents import COMMAND_FILE, ENV_KWARGS_FILE, HYPERPARAMS_FILE, missing_rl_extra
from quadtrot_env.train_eval import DEFAULT_EVAL_EPISODES, EVAL_FIRST_SEED, MAX_EVAL_EPISODES
from quadtrot_env.zoo import load_yaml, parse_hyperparams

DESCRIPTION = (
    "Train a stable-baselines3 agent (PPO or SAC) on QuadTrot-v0 or QuadTrotJoystick-v0, with "
    "checkpoints, held-out evaluation against the classical reference, and --resume."
)
"""``quadtrot train --help``'s description."""
RUN_KEYS = ("n_envs", "n_timesteps", "env_kwargs", "stagger_starts")
"""Entries of a hyperparams.yml that describe the run rather than the algorithm's constructor
(``stagger_starts``: :class:`~quadtrot_env.sb3.BatchVecEnv`'s, off where absent)."""
VEC_BACKENDS = ("auto", "batch", "subproc")
"""``--vec`` choices; ``batch`` is the default, the faster (``benchmarks/bench_training.py``), and
``auto`` a name for it (runs started with it resume)."""
ENV_IDS = (ENV_ID, JOYSTICK_ENV_ID)
"""``--env-id`` choices."""


def hyperparams_dir() -> Path:
    """``hyperparams/`` of the repository, installed as ``quadtrot_env/hyperparams``."""
    here = Path(__file__).resolve().parent
    installed = here / "hyperparams"
    return installed if (installed / "ppo.yml").is_file() else here.parent / "hyperparams"


def hyperparams_file(algo: str, path: Path | None = None) -> Path:
    """The YAML a run reads: ``hyperparams/{algo}.yml`` by default; ``path`` as given where it is a
    file, else, for a bare name (``ppo_batch.yml``), the shipped file of that name."""
    if path is None:
        return hyperparams_dir() / f"{algo}.yml"
    if Path(path).is_file():
        return Path(path)
    shipped = hyperparams_dir() / Path(path).name
    if Path(path).name == str(path) and shipped.is_file():
        return shipped
    names = sorted(f.name for f in hyperparams_dir().glob("*.yml"))
    raise FileNotFoundError(f"hyperparams file {path} not found; the shipped ones are {names} (give a name or a path)")


def raw_hyperparams(algo: str, env_id: str = ENV_ID, path: Path | None = None) -> dict[str, Any]:
    """The entry for ``env_id`` in ``hyperparams/{algo}.yml`` (or ``path``, see
    :func:`hyperparams_file`) as written."""
    file = hyperparams_file(algo, path)
    entries = load_yaml(file)
    if not isinstance(entries, dict) or env_id not in entries:
        have = sorted(entries) if isinstance(entries, dict) else []
        raise KeyError(f"{file} has no entry for {env_id}; it has {have}")
    return dict(entries[env_id])


def load_hyperparams(algo: str, env_id: str = ENV_ID, path: Path | None = None) -> dict[str, Any]:
    """The rl-zoo3 style entry for ``env_id`` in ``hyperparams/{algo}.yml``, with its string-valued
    ``policy_kwargs`` / ``normalize`` parsed without eval (:func:`quadtrot_env.zoo.parse_expression`)
    and ``lin_`` schedules made (:func:`quadtrot_env.zoo.parse_schedule`)."""
    file = hyperparams_file(algo, path)
    return parse_hyperparams(raw_hyperparams(algo, env_id, file), str(file))


def build_parser(defaults: bool = True) -> argparse.ArgumentParser:
    """The parser; ``defaults=False`` leaves the options that were not given out of the namespace."""
    missing = missing_rl_extra()
    hint = f"Needs the 'rl' extra (missing: {', '.join(missing)}): pip install 'quadtrot[rl]'." if missing else None
    p = argparse.ArgumentParser(prog="quadtrot train", description=DESCRIPTION, epilog=hint)

    def d(value: Any) -> Any:
        return value if defaults else argparse.SUPPRESS

    p.add_argument("--algo", choices=("ppo", "sac"), default=d("ppo"))
    p.add_argument("--env-id", choices=ENV_IDS, default=d(ENV_ID), help="the task (default %(default)s)")
    p.add_argument("--seed", type=int, default=d(0))
    p.add_argument(
        "--seeds",
        default=d(None),
        help="a training-seed sweep, e.g. 1-5 or 1,3,7: one run per seed, each in its own process and folder",
    )
    p.add_argument("--workers", type=int, default=d(1), help="with --seeds: runs at a time on this machine")
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=d(None),
        metavar="ADDRESS",
        help="with --seeds: the runs as Ray tasks (a local Ray, or the cluster at ADDRESS; the cluster extra)",
    )
    p.add_argument(
        "--n-envs", type=int, default=d(None), help="parallel envs (robots of one batch, or worker processes)"
    )
    p.add_argument(
        "--vec",
        choices=VEC_BACKENDS,
        default=d("batch"),
        help="batch (default): the n envs in one mujoco.batch.Batch in this process (BatchVecEnv); subproc: one "
        "worker process per env (SubprocVecEnv; DummyVecEnv for 1); auto: the same as batch",
    )
    p.add_argument("--timesteps", type=float, default=d(None), help="override n_timesteps of the YAML")
    p.add_argument("--env-kwargs", type=json.loads, default=d({}), help="JSON dict for gymnasium.make")
    p.add_argument("--hyperparams", type=Path, default=d(None), help="YAML file (default hyperparams/{algo}.yml)")
    p.add_argument(
        "--out",
        type=Path,
        default=d(Path("runs")),
        help="folder of the run folders (default runs/ under the current one)",
    )
    p.add_argument("--eval-freq", type=int, default=d(50_000), help="env steps between evaluations (0 = off)")
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=d(DEFAULT_EVAL_EPISODES),
        help=f"1 to {MAX_EVAL_EPISODES}, seeds from {EVAL_FIRST_SEED}",
    )
    p.add_argument("--checkpoint-freq", type=int, default=d(200_000), help="env steps between checkpoints")
    p.add_argument("--no-progress", action="store_true", default=d(False), help="hide SB3's progress bar")
    p.add_argument("--resume", type=Path, default=d(None), help="run folder of a stopped run to continue (trusted)")
    p.add_argument("--init-from", type=Path, default=d(None), help="agent to start a new run from (trusted)")
    p.add_argument(
        "--stage-env-kwargs",
        type=json.loads,
        default=d(None),
        help="with --resume: a curriculum stage, these env kwargs (JSON, merged over the run's) from the resume "
        "point on; recorded in the run's stages.json",
    )
    p.add_argument(
        "--from-agent",
        action="store_true",
        default=d(False),
        help="with --resume and --timesteps: branch the run from its shipped or best agent (PPO), setting "
        "its later checkpoints and logs aside",
    )
    p.add_argument(
        "--torch-threads",
        type=int,
        default=d(1),
        help="torch's CPU threads (default 1: the MLPs are small, and extra threads fight the simulation for "
        "the cores; on 2 cores torch's default made one PPO update take 60 s instead of 0.7 s)",
    )
    return p


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    return build_parser().parse_args(argv)


@dataclass(frozen=True)
class RunPlan:
    """What a run trains, settled before anything is written (and read back by ``--resume``)."""

    algo: str
    seed: int
    n_envs: int
    total: int
    hyperparams: dict[str, Any]  # the rl-zoo3 entry as written, with this run's n_envs / n_timesteps
    env_kwargs: dict[str, Any]
    checkpoint_freq: int
    eval_freq: int
    eval_episodes: int
    vec: str = "batch"
    env_id: str = ENV_ID

    @property
    def backend(self) -> str:
        """The vector env the run steps: ``batch`` or ``subproc``."""
        return "subproc" if self.vec == "subproc" else "batch"

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RunPlan:
        """The run ``args`` ask for. Its total is whole collection rounds (:func:`round_total`);
        ``hyperparams.yml`` records that total, the steps that run."""
        try:
            raw = raw_hyperparams(args.algo, args.env_id, path=args.hyperparams)
        except (KeyError, FileNotFoundError) as err:
            raise SystemExit(f"--hyperparams: {err.args[0]}") from None
        n_envs = int(raw.get("n_envs", 1) if args.n_envs is None else args.n_envs)
        asked = int(raw["n_timesteps"] if args.timesteps is None else args.timesteps)
        total = round_total(args.algo, raw, n_envs, asked)
        env_kwargs = {**(raw.get("env_kwargs") or {}), **args.env_kwargs}
        hp = {**raw, "n_envs": n_envs, "n_timesteps": total}
        _check_stagger(hp, args.vec)
        return cls(args.algo, args.seed, n_envs, total, hp, env_kwargs, *_freqs(args), vec=args.vec, env_id=args.env_id)

    @classmethod
    def from_run(cls, run_dir: Path) -> RunPlan:
        """The plan of the run in ``run_dir``: its command, hyperparams.yml and env_kwargs.json."""
        missing = [n for n in (COMMAND_FILE, HYPERPARAMS_FILE, ENV_KWARGS_FILE) if not (run_dir / n).is_file()]
        if missing:
            raise SystemExit(f"--resume {run_dir}: not a quadtrot train run folder (no {', '.join(missing)})")
        original = parse_args(_original_argv(run_dir))
        hp = raw_hyperparams(original.algo, original.env_id, path=run_dir / HYPERPARAMS_FILE)
        env_kwargs = json.loads((run_dir / ENV_KWARGS_FILE).read_text())
        return cls(
            original.algo,
            original.seed,
            int(hp["n_envs"]),
            int(hp["n_timesteps"]),
            hp,
            env_kwargs,
            *_freqs(original),
            vec=original.vec,
            env_id=original.env_id,
        )

    def model_kwargs(self) -> dict[str, Any]:
        """The algorithm's constructor arguments (expression strings parsed; run keys dropped)."""
        hp = parse_hyperparams({k: v for k, v in self.hyperparams.items() if k not in RUN_KEYS}, HYPERPARAMS_FILE)
        hp.pop("normalize", None)
        hp.pop("policy", None)
        return hp

    @property
    def stagger_starts(self) -> bool:
        """Whether the batch cuts each robot's first episode at a random step (``BatchVecEnv``)."""
        return bool(self.hyperparams.get("stagger_starts", False))

    @property
    def policy(self) -> str:
        return str(self.hyperparams.get("policy", "MlpPolicy"))

    @property
    def normalize(self) -> dict[str, Any] | None:
        """VecNormalize's arguments, or ``None`` without normalisation."""
        value = parse_hyperparams(self.hyperparams, HYPERPARAMS_FILE).get("normalize", False)
        return (value if isinstance(value, dict) else {}) if value else None


def _check_stagger(hyperparams: dict[str, Any], vec: str) -> None:
    """``stagger_starts`` is a bool, and only the batch (which resets one robot alone) has it."""
    value = hyperparams.get("stagger_starts", False)
    if not isinstance(value, bool):
        raise SystemExit(f"--hyperparams: stagger_starts must be true or false; got {value!r}")
    if value and vec == "subproc":
        raise SystemExit("--hyperparams: stagger_starts needs --vec batch (SB3's SubprocVecEnv cannot reset one env)")


def round_total(algo: str, hyperparams: dict[str, Any], n_envs: int, asked: int) -> int:
    """The env steps a run asked for ``asked`` steps trains: SB3 collects whole rounds (PPO: a
    rollout of ``n_steps × n_envs``; SAC: one step of every env), so a total is rounded up to
    whole rounds. Refuses (SystemExit) a total below one round, which SB3 would silently
    stretch to a whole rollout."""
    round_ = int(hyperparams.get("n_steps", 2048)) * n_envs if algo == "ppo" else n_envs
    if asked < round_:
        raise SystemExit(
            f"--timesteps {asked} is less than one {algo.upper()} collection round ({round_} env steps"
            + (f" = n_steps {round_ // n_envs} x n_envs {n_envs}" if algo == "ppo" else "")
            + f"); ask for at least {round_}, or fewer --n-envs"
        )
    total = math.ceil(asked / round_) * round_
    if total != asked:
        print(f"--timesteps {asked}: training {total} env steps (whole rounds of {round_})")
    return total


def check_args(args: argparse.Namespace) -> None:
    """Refuse (SystemExit, naming the option and its allowed values) options that SB3 would
    otherwise take as something else: a zero total as 'use the YAML's', a zero checkpoint
    frequency as 'every step'."""
    at_least = {"timesteps": 1, "n_envs": 1, "checkpoint_freq": 1, "eval_freq": 0, "torch_threads": 1}
    for name, low in at_least.items():
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value >= low and value == int(value)):
            raise SystemExit(f"--{name.replace('_', '-')} must be a whole number >= {low}; got {value:g}")
    if args.stage_env_kwargs is not None:
        if args.resume is None:
            raise SystemExit(
                "--stage-env-kwargs starts a curriculum stage of a run: give the run with --resume RUN_DIR"
            )
        if not isinstance(args.stage_env_kwargs, dict) or not args.stage_env_kwargs:
            raise SystemExit(f"--stage-env-kwargs must be a non-empty JSON object; got {args.stage_env_kwargs!r}")
    if args.from_agent and (args.resume is None or args.timesteps is None):
        raise SystemExit(
            "--from-agent branches a run from its agent: give the run with --resume RUN_DIR and its new --timesteps"
        )
    if not 1 <= args.eval_episodes <= MAX_EVAL_EPISODES:
        raise SystemExit(f"--eval-episodes must be in [1, {MAX_EVAL_EPISODES}]; got {args.eval_episodes}")


def check_sweep_args(args: argparse.Namespace, given: dict[str, Any] | None) -> None:
    """A sweep's options make sense together: ``--workers`` and ``--ray`` only with ``--seeds``, not
    both; ``--seeds`` neither with ``--resume`` (resume each run on its own) nor with ``--seed``
    (``given``: the options given, when known)."""
    sweep = args.seeds is not None
    if not sweep and (args.ray is not None or args.workers != 1):
        raise SystemExit("--workers and --ray are for a seed sweep: add --seeds, e.g. --seeds 1-5")
    if args.workers < 1:
        raise SystemExit(f"--workers must be a whole number >= 1; got {args.workers}")
    if sweep and args.ray is not None and args.workers != 1:
        raise SystemExit("--workers and --ray: choose one (Ray places the runs on its own workers)")
    if sweep and args.resume is not None:
        raise SystemExit("--seeds and --resume: resume each seed's run on its own (quadtrot train --resume RUN_DIR)")
    if sweep and given is not None and "seed" in given:
        raise SystemExit("--seeds and --seed: give one (--seeds runs each of its seeds)")


def _freqs(args: argparse.Namespace) -> tuple[int, int, int]:
    return args.checkpoint_freq, args.eval_freq, args.eval_episodes


def _original_argv(run_dir: Path) -> list[str]:
    """The arguments of the command that started the run (the first line of ``command.txt``)."""
    line = (run_dir / COMMAND_FILE).read_text().splitlines()[0]
    words = shlex.split(line)
    return words[2:] if words[:2] == ["quadtrot", "train"] else words


def resume_conflicts(argv: list[str], run_dir: Path, run: RunPlan) -> list[str]:
    """The options in ``argv`` (a ``--resume`` command) that ask for something else than the run's."""
    given = vars(build_parser(defaults=False).parse_args(argv))
    asked = parse_args(argv)
    asked.algo = given.get("algo", run.algo)
    asked.env_id = given.get("env_id", run.env_id)
    asked.hyperparams = given.get("hyperparams", run_dir / HYPERPARAMS_FILE)  # the run's, unless another is named
    plan = RunPlan.from_args(asked)
    option_field = {"timesteps": "total", "hyperparams": "hyperparams"} | {f.name: f.name for f in fields(RunPlan)}
    out = []
    # not what the run was (--timesteps with --resume raises its total: train.py checks it)
    runtime_only = {"resume", "no_progress", "torch_threads", "stage_env_kwargs", "timesteps", "from_agent"}
    for dest in sorted(set(given) - runtime_only):
        if dest == "out":
            same = (asked.out / run_dir.name).resolve() == run_dir.resolve()
            mine, theirs = asked.out, run_dir.parent
        elif dest == "init_from":
            same, mine, theirs = False, asked.init_from, "a run that already has its weights"
        else:
            name = option_field[dest]
            mine, theirs = getattr(plan, name), getattr(run, name)
            same = mine == theirs
        if not same:
            out.append(
                f"--{dest.replace('_', '-')} {json.dumps(mine, default=str)} (the run has {json.dumps(theirs, default=str)})"
            )
    return out
