"""Learned agents as policies: an SB3 model plus what it needs to act (obs normalisation, env kwargs).

An agent is found from any of: a ``quadtrot train`` run folder or its ``best/`` folder
(``model.zip``), a checkpoint (``checkpoints/model_N_steps.zip``), an rl-zoo3 run folder
(``QuadTrot-v0.zip`` or ``best_model.zip``) or checkpoint (``rl_model_N_steps.zip``). Its pieces are
looked up in the model's folder, then in its parents up to the run folder (:func:`find_agent_files`):

* VecNormalize statistics: a checkpoint's own ``{prefix}_vecnormalize_N_steps.pkl`` (SB3's
  CheckpointCallback), else ``vecnormalize.pkl`` or rl-zoo3's ``QuadTrot-v0/vecnormalize.pkl``;
* env kwargs: ``env_kwargs.json`` (the exact ``gymnasium.make("QuadTrot-v0", **kwargs)``), or
  the ``env_kwargs`` of rl-zoo3's ``QuadTrot-v0/args.yml``;
* whether it was trained with normalisation: ``normalize`` in ``hyperparams.yml`` or rl-zoo3's
  ``QuadTrot-v0/config.yml``;
* the env id it was trained on: ``env_id.txt`` (written with every agent folder since
  ``quadtrot train --env-id``), else the one entry of ``hyperparams.yml``, else ``QuadTrot-v0``
  (older agents and rl-zoo3 runs).

A missing piece is an error naming the files looked for: an agent is never run on inputs it was
not trained on.

**Security:** SB3 zips and VecNormalize pickles unpickle Python objects. Load only files you trust.
"""

from __future__ import annotations

import json
import pickle
import re
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadtrot_env import ENV_ID, JOYSTICK_ENV_ID
from quadtrot_env.zoo import load_yaml, normalizes_observations

RL_EXTRA_MODULES = ("yaml", "stable_baselines3", "torch")
"""What the ``rl`` extra installs (``pip install 'quadtrot[rl]'``)."""


def missing_rl_extra() -> list[str]:
    """The modules of the ``rl`` extra that are not installed."""
    import importlib.util

    return [name for name in RL_EXTRA_MODULES if importlib.util.find_spec(name) is None]


def require_rl_extra(what: str) -> None:
    """Exit with the install hint where the ``rl`` extra that ``what`` needs is missing (instead
    of a traceback)."""
    missing = missing_rl_extra()
    if missing:
        raise SystemExit(f"{what} needs the 'rl' extra: pip install 'quadtrot[rl]' (missing: {', '.join(missing)})")


MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
ENV_KWARGS_FILE = "env_kwargs.json"
ENV_ID_FILE = "env_id.txt"
HYPERPARAMS_FILE = "hyperparams.yml"
COMMAND_FILE = "command.txt"
ZOO_MODEL_FILES = (f"{ENV_ID}.zip", "best_model.zip")
"""rl-zoo3's final and best models in its run folder (its statistics are in ``QuadTrot-v0/``)."""
CHECKPOINT = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip$")
"""SB3 CheckpointCallback's model files, ``{prefix}_{N}_steps.zip``."""
AGENT_ENV_IDS = (ENV_ID, JOYSTICK_ENV_ID)
"""The envs an agent can have been trained on."""
MAX_PARENTS = 3
"""How far above the model's folder the run folder may be."""


@dataclass
class Agent:
    """An SB3 model with its observation normaliser, behind SB3's ``predict`` interface."""

    model: Any
    obs_rms: Any = None  # stable_baselines3.common.running_mean_std.RunningMeanStd
    clip_obs: float = 10.0
    epsilon: float = 1e-8
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    env_id: str = ENV_ID

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        scaled = (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = self.normalize(np.asarray(observation, dtype=np.float64))
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


@dataclass(frozen=True)
class AgentFiles:
    """An agent's pieces: its SB3 zip, its VecNormalize statistics (``None``: trained without) and
    its env kwargs and the env id it was trained on, as found by :func:`find_agent_files`."""

    model: Path
    vecnormalize: Path | None
    env_kwargs: dict[str, Any]
    env_id: str = ENV_ID


def load_agent(path: str | Path) -> Agent:
    """Load an agent from a run folder, ``best/`` folder, checkpoint or rl-zoo3 run (trusted files
    only; see the module doc). Raises FileNotFoundError naming whatever is missing."""
    files = find_agent_files(path)
    try:
        from stable_baselines3 import PPO, SAC
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise ImportError("loading an SB3 agent needs the 'rl' extra: pip install 'quadtrot[rl]'") from exc
    model = None
    for algo in (PPO, SAC):
        try:
            model = algo.load(files.model, device="cpu")
            break
        except (ValueError, KeyError, RuntimeError, TypeError, AttributeError):
            continue
    if model is None:
        raise ValueError(
            f"{files.model} is not a stable-baselines3 PPO or SAC model (its policy class is from "
            f"{saved_policy_module(files.model)})"
        )
    agent = Agent(model, env_kwargs=files.env_kwargs, env_id=files.env_id)
    if files.vecnormalize is not None:
        vecnorm = read_vecnormalize(files.vecnormalize)
        if vecnorm.norm_obs:
            agent.obs_rms, agent.clip_obs, agent.epsilon = vecnorm.obs_rms, vecnorm.clip_obs, vecnorm.epsilon
    return agent


def saved_policy_module(path: Path) -> str:
    """The module of the policy class an SB3 zip was saved with (``stable_baselines3.td3.policies``
    for TD3), read from the zip's ``data`` without unpickling; ``"an unreadable zip"`` if it has none."""
    try:
        with zipfile.ZipFile(path) as archive:
            return str(json.loads(archive.read("data"))["policy_class"]["__module__"])
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile):
        return "an unreadable zip"


def read_vecnormalize(path: Path) -> Any:
    """The VecNormalize object pickled at ``path`` (without a venv), or a ValueError naming the file."""
    try:
        with path.open("rb") as f:
            vecnorm = pickle.load(f)  # trusted files only
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, TypeError) as exc:
        raise ValueError(f"{path}: not readable VecNormalize statistics ({type(exc).__name__}: {exc})") from None
    if not hasattr(vecnorm, "obs_rms"):
        raise ValueError(f"{path}: not VecNormalize statistics (a {type(vecnorm).__name__})")
    return vecnorm


def find_agent_files(path: str | Path) -> AgentFiles:
    """Find an agent's model, statistics, env kwargs and env id (see the module doc for where)."""
    model = _model_file(Path(path))
    folders = search_folders(model.parent)
    where = ", ".join(str(f) for f in folders)
    env_kwargs = _env_kwargs(folders)
    if env_kwargs is None:
        raise FileNotFoundError(
            f"no env kwargs for {model}: looked for {ENV_KWARGS_FILE} or {ENV_ID}/args.yml in {where}"
        )
    stats, looked_for = _vecnormalize(model, folders)
    normalized = _trained_normalized(folders)
    if stats is None and normalized is not False:
        why = "it was trained with normalize" if normalized else f"no {HYPERPARAMS_FILE} says it was not"
        raise FileNotFoundError(
            f"no VecNormalize statistics for {model} ({why}): looked for {', '.join(looked_for)} in {where}"
        )
    return AgentFiles(model, stats, env_kwargs, _env_id(folders))


def search_folders(start: Path) -> list[Path]:
    """``start``, then its parents up to the run folder (the first with ``command.txt``,
    ``hyperparams.yml`` or an rl-zoo3 ``QuadTrot-v0/`` folder); just ``start`` if there is none."""
    chain = [start, *list(start.resolve().parents)[:MAX_PARENTS]]
    for i, folder in enumerate(chain):
        if _is_run_folder(folder):
            return chain[: i + 1]
    return [start]


def _is_run_folder(folder: Path) -> bool:
    markers = (COMMAND_FILE, HYPERPARAMS_FILE, f"{ENV_ID}/config.yml", f"{ENV_ID}/args.yml")
    return any((folder / m).is_file() for m in markers)


def _model_file(path: Path) -> Path:
    if path.is_file():
        return path
    if path.is_dir():
        for name in (MODEL_FILE, *ZOO_MODEL_FILES):
            if (path / name).is_file():
                return path / name
        raise FileNotFoundError(
            f"SB3 model not found in {path}: looked for {', '.join((MODEL_FILE, *ZOO_MODEL_FILES))}"
        )
    raise FileNotFoundError(f"SB3 model not found: {path}")


def _env_kwargs(folders: list[Path]) -> dict[str, Any] | None:
    for folder in folders:
        if (folder / ENV_KWARGS_FILE).is_file():
            return json.loads((folder / ENV_KWARGS_FILE).read_text())
        zoo_args = folder / ENV_ID / "args.yml"
        if zoo_args.is_file():
            return dict(load_yaml(zoo_args).get("env_kwargs") or {})
    return None


def _run_entry(path: Path) -> tuple[str, dict[str, Any]]:
    """The env id and hyperparameters of a run's ``hyperparams.yml`` (one entry, keyed by the id)."""
    entries = load_yaml(path)
    if not isinstance(entries, dict) or len(entries) != 1:
        raise ValueError(f"{path}: expected one entry keyed by the env id; got {entries!r:.200}")
    env_id, entry = next(iter(entries.items()))
    return str(env_id), dict(entry or {})


def _env_id(folders: list[Path]) -> str:
    """The env the agent was trained on; a ValueError where its files name one that is not a
    quadtrot env."""
    for folder in folders:
        for name, read in ((ENV_ID_FILE, _read_id), (HYPERPARAMS_FILE, lambda f: _run_entry(f)[0])):
            if (folder / name).is_file():
                env_id = read(folder / name)
                if env_id not in AGENT_ENV_IDS:
                    raise ValueError(
                        f"{folder / name} names env {env_id!r}, not a quadtrot env (one of {list(AGENT_ENV_IDS)})"
                    )
                return env_id
    return ENV_ID


def _read_id(path: Path) -> str:
    return path.read_text().strip()


def _trained_normalized(folders: list[Path]) -> bool | None:
    """Whether the run normalised observations, from its hyperparameters; ``None`` if unknown."""
    for folder in folders:
        if (folder / HYPERPARAMS_FILE).is_file():
            entry = _run_entry(folder / HYPERPARAMS_FILE)[1]
            return normalizes_observations(entry.get("normalize", False))
        if (folder / ENV_ID / "config.yml").is_file():
            return normalizes_observations(load_yaml(folder / ENV_ID / "config.yml").get("normalize", False))
    return None


def _vecnormalize(model: Path, folders: list[Path]) -> tuple[Path | None, list[str]]:
    """The statistics file for ``model`` and the names looked for: a checkpoint's own first, then
    the folder's (for a checkpoint: the run's, from the end of training)."""
    names = [VECNORMALIZE_FILE, f"{ENV_ID}/{VECNORMALIZE_FILE}"]
    match = CHECKPOINT.match(model.name)
    if match:
        own = model.with_name(f"{match['prefix']}_vecnormalize_{match['steps']}_steps.pkl")
        if own.is_file():
            return own, [own.name]
        names.insert(0, own.name)
    for folder in folders:
        for name in names[1:] if match else names:
            if (folder / name).is_file():
                if match:
                    warnings.warn(
                        f"{model}: no {names[0]} beside it; using {folder / name} (the run's statistics)", stacklevel=3
                    )
                return folder / name, names
    return None, names


def save_agent(folder: Path, model: Any, vecnorm: Any, env_kwargs: dict[str, Any], env_id: str = ENV_ID) -> None:
    """Write an agent folder: ``model.zip``, ``vecnormalize.pkl`` (if normalised), ``env_kwargs.json``
    and ``env_id.txt``."""
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / MODEL_FILE)
    if vecnorm is not None:
        vecnorm.save(str(folder / VECNORMALIZE_FILE))
    (folder / ENV_KWARGS_FILE).write_text(json.dumps(env_kwargs, indent=2) + "\n")
    (folder / ENV_ID_FILE).write_text(env_id + "\n")
