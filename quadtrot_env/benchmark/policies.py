"""What ``quadtrot benchmark POLICY`` accepts, resolved (and checked) before any episode runs.

A POLICY is one of:

* a classical name: ``open-loop``, ``pi``, ``foot-placement`` (the ladder);
* a ``quadtrot train`` / rl-zoo3 agent folder or ``.zip`` (:mod:`quadtrot_env.agents`): it runs on
  its training env's own settings (base policy, control rate, action scale) under each cell's world
  and command;
* ``package.module:factory``: a callable returning an object with SB3's ``predict``; it is called
  with the cell's env (a ``gymnasium`` env) if it takes an argument, else with none. The current
  folder is on the import path.

* an ONNX file written by ``quadtrot export`` (:mod:`quadtrot_env.export`; the ``export``
  extra): like an agent, on its training env's own settings.

A study in ``benchmarks/`` also runs a classical controller with settings other than its defaults
(:func:`classical`, a spec's ``config``).

A resolved :class:`PolicySpec` is plain data, so it travels to worker processes and Ray tasks,
which build the policy there (:func:`build`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import inspect
import json
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

LADDER = ("open-loop", "pi", "foot-placement")
"""The classical ladder, easiest first, by CLI name."""
AGENT_OWN_KNOBS = ("base_policy", "reward_scales", "frame_skip", "max_foot_offset", "observe_odometry")
"""The agent's training settings kept under every cell (what it acts through and observes); the cell
sets the rest."""
KINDS = ("classical", "agent", "onnx", "factory")


@dataclass(frozen=True)
class PolicySpec:
    """A policy by ``kind`` and ``target`` (name, agent path or ``module:factory``), shown as
    ``name``; ``path`` is the import path a worker needs for a factory; ``config`` a classical
    controller's settings changed from its defaults (:func:`classical`)."""

    name: str
    kind: str
    target: str
    path: tuple[str, ...] = ()
    config: Mapping[str, Any] = field(default_factory=dict)


def _classical() -> dict[str, Any]:
    from controllers import FootPlacementPI, OpenLoopTrot, PIAttitudeController

    return dict(zip(LADDER, (OpenLoopTrot, PIAttitudeController, FootPlacementPI), strict=True))


def _classical_config(target: str, changes: Mapping[str, Any]) -> Any:
    """The controller config of ``changes`` on ``target``'s defaults; ``None`` (the defaults) for none."""
    from controllers import FootPlacementConfig, PIConfig

    if not changes:
        return None
    if target not in ("pi", "foot-placement"):
        raise ValueError(f"policy {target!r} has no settings to change; got {dict(changes)}")
    try:
        return PIConfig(**changes) if target == "pi" else FootPlacementConfig.from_dict(changes)
    except TypeError as exc:  # a field the config does not have
        raise ValueError(f"policy {target!r}: {exc}") from None


def classical(target: str, config: Mapping[str, Any] | None = None, name: str | None = None) -> PolicySpec:
    """A ladder controller (``target``, one of :data:`LADDER`) with ``config`` changed from its
    defaults: ``PIConfig`` fields for ``pi``, :meth:`~controllers.FootPlacementConfig.from_dict`'s
    nested changes for ``foot-placement``. Checked here: a bad field fails before any episode runs."""
    if target not in LADDER:
        raise ValueError(f"a classical policy is one of {list(LADDER)}; got {target!r}")
    changes = dict(config or {})
    _classical_config(target, changes)
    return PolicySpec(name or target, "classical", target, config=changes)


def resolve(text: str) -> PolicySpec:
    """The :class:`PolicySpec` of a POLICY argument, checked: a ValueError names what is wrong."""
    if not isinstance(text, str) or not text:
        raise ValueError(f"a policy must be a non-empty string; got {text!r}")
    if text in LADDER:
        return PolicySpec(text, "classical", text)
    path = Path(text)
    if path.suffix == ".onnx":
        spec = PolicySpec(path.stem, "onnx", str(path.resolve()))
        _check_onnx(spec)
        return spec
    if path.is_dir() or (path.suffix == ".zip" and path.is_file()):
        spec = PolicySpec(path.resolve().name if path.is_dir() else path.stem, "agent", str(path.resolve()))
        _check_agent(spec)
        return spec
    if ":" in text and not path.exists():
        spec = PolicySpec(text, "factory", text, (os.getcwd(),))
        _check_factory(spec)
        return spec
    raise ValueError(
        f"unknown policy {text!r}: give one of {list(LADDER)}, an agent folder or .zip, or package.module:factory"
    )


def resolve_all(texts: list[str]) -> list[PolicySpec]:
    """:func:`resolve` of each, with unique names."""
    specs = [resolve(t) for t in texts]
    names = [s.name for s in specs]
    doubled = sorted({n for n in names if names.count(n) > 1})
    if doubled:
        raise ValueError(f"policies named twice: {doubled}")
    return specs


def fingerprint(spec: PolicySpec) -> str:
    """What a kept episode of ``spec`` is valid for: SHA-256 of an agent's or an ONNX file's bytes
    (so a reshipped agent under the same path is not taken for the old one), a classical
    controller's name and settings, a factory's target. Code is not in it: a changed controller
    or factory under the same name fingerprints the same."""
    from quadtrot_env.agents import ENV_KWARGS_FILE, MODEL_FILE, VECNORMALIZE_FILE

    content = (MODEL_FILE, VECNORMALIZE_FILE, ENV_KWARGS_FILE)  # the files whose bytes make an agent
    digest = hashlib.sha256(f"{spec.kind}|{spec.target}|{json.dumps(dict(spec.config), sort_keys=True)}".encode())
    path = Path(spec.target)
    files = [path / n for n in content] if path.is_dir() else [path] if spec.kind in ("agent", "onnx") else []
    for f in files:
        if f.is_file():
            digest.update(f.name.encode() + f.read_bytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=8)
def _agent(target: str) -> Any:
    from quadtrot_env.agents import load_agent

    try:
        import torch

        torch.set_num_threads(1)  # a small MLP: the physics has the cores
    except ImportError:
        pass
    return load_agent(target)


def _observation_size(env_kwargs: dict[str, Any]) -> int:
    """The observation size of the env an agent (or its export) was trained in."""
    from quadtrot_env.observation import observation_layout

    return observation_layout(bool(env_kwargs.get("observe_odometry", False))).size


def _check_agent(spec: PolicySpec) -> None:
    from quadtrot_env.agents import AGENT_ENV_IDS, missing_rl_extra

    missing = missing_rl_extra()
    if missing:
        raise ValueError(f"policy {spec.target!r}: an agent needs the 'rl' extra (missing: {', '.join(missing)})")
    agent = _agent(spec.target)
    if agent.env_id not in AGENT_ENV_IDS:
        raise ValueError(f"policy {spec.target!r}: an agent for {agent.env_id!r}; the benchmark runs {AGENT_ENV_IDS}")
    obs = getattr(agent.model, "observation_space", None)
    act = getattr(agent.model, "action_space", None)
    size = _observation_size(agent.env_kwargs)
    if getattr(obs, "shape", None) != (size,) or getattr(act, "shape", None) != (12,):
        raise ValueError(
            f"policy {spec.target!r}: an agent for another env (observations {getattr(obs, 'shape', None)}, "
            f"actions {getattr(act, 'shape', None)}; its env kwargs give ({size},) and (12,))"
        )


@functools.lru_cache(maxsize=8)
def _onnx(target: str) -> Any:
    from quadtrot_env.export import load_onnx_policy

    return load_onnx_policy(target)


def _check_onnx(spec: PolicySpec) -> None:
    from quadtrot_env.agents import AGENT_ENV_IDS

    try:
        policy = _onnx(spec.target)
    except (ImportError, OSError, ValueError) as exc:
        raise ValueError(f"policy {spec.target!r}: {exc}") from None
    if policy.env_id not in AGENT_ENV_IDS:
        raise ValueError(f"policy {spec.target!r}: exported for {policy.env_id!r}; the benchmark runs {AGENT_ENV_IDS}")
    shape, size = policy.session.get_inputs()[0].shape, _observation_size(policy.env_kwargs)
    if shape[-1] != size:
        raise ValueError(f"policy {spec.target!r}: observations of {shape[-1]}; its env kwargs give {size}")


def _own_settings(spec: PolicySpec) -> dict[str, Any]:
    """An agent's or an exported agent's training settings kept under every cell."""
    source = _agent(spec.target) if spec.kind == "agent" else _onnx(spec.target)
    return {k: v for k, v in source.env_kwargs.items() if k in AGENT_OWN_KNOBS}


def _factory(spec: PolicySpec) -> Any:
    for entry in spec.path:
        if entry not in sys.path:
            sys.path.insert(0, entry)
    module_name, _, attr = spec.target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"policy {spec.target!r}: cannot import {module_name!r} ({exc})") from None
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise ValueError(f"policy {spec.target!r}: {module_name} has no callable {attr!r}")
    return factory


def _call_factory(factory: Any, env: Any) -> Any:
    try:
        takes_env = bool(inspect.signature(factory).parameters)
    except (TypeError, ValueError):
        takes_env = True
    return factory(env) if takes_env else factory()


def _check_factory(spec: PolicySpec) -> None:
    """Build the policy once on a short flat episode and take one action: a factory that does not
    return a policy fails here, not in a worker an hour in."""
    import gymnasium as gym

    import quadtrot_env  # noqa: F401  (registers the envs)

    env = gym.make("QuadTrot-v0", episode_duration=0.1)
    try:
        policy = _call_factory(_factory(spec), env)
        if not callable(getattr(policy, "predict", None)):
            raise ValueError(
                f"policy {spec.target!r}: the factory returned {type(policy).__name__}, not an object with SB3's predict"
            )
        obs, _ = env.reset(seed=0)
        out = policy.predict(obs, state=None, episode_start=np.ones(1, dtype=bool), deterministic=True)
        action = np.asarray(out[0] if isinstance(out, tuple) else out)
        if action.shape != env.action_space.shape:
            raise ValueError(
                f"policy {spec.target!r}: predict returned an action of shape {action.shape}; "
                f"expected {env.action_space.shape}"
            )
    finally:
        env.close()


def env_kwargs(spec: PolicySpec, cell_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env kwargs of ``spec`` on a cell: the cell's, under an agent's own settings."""
    if spec.kind not in ("agent", "onnx"):
        return dict(cell_kwargs)
    return {**_own_settings(spec), **cell_kwargs}


def build(spec: PolicySpec, env: Any) -> Any:
    """The policy of ``spec`` for ``env`` (in whatever process runs the episode)."""
    if spec.kind == "classical":
        config = _classical_config(spec.target, spec.config)
        controller = _classical()[spec.target]
        return controller(env) if config is None else controller(env, config)
    if spec.kind == "agent":
        return _agent(spec.target)
    if spec.kind == "onnx":
        return _onnx(spec.target)
    if spec.kind == "factory":
        return _call_factory(_factory(spec), env)
    raise ValueError(f"policy kind must be one of {KINDS}; got {spec.kind!r}")
