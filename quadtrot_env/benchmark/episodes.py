"""One benchmark episode: a fresh env, the policy built for it, the metrics and the cell's floor.

An :class:`Episode` is plain data (the key, the env, its kwargs, the seed, the floor), so the same
function runs it in this process, a worker process or a Ray task, with the same result bit for
bit: every episode makes its own env and policy and resets with its own seed. A study that runs
many seeds of one setting runs them as one batch instead (:func:`run_batch`: one robot per seed
on the native vector env).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.frontier import along_slope, mean_yaw_rate, tracks

SETTLE = 2.0
"""Seconds of trot left out of the command floor's means (the body speeds up from standing)."""
TRACK_FRACTION, TRACK_FLOOR = 0.10, 0.05
"""The command floor's tolerance per component: ``max(10 % of the command, 0.05)`` (m/s, rad/s)."""
MAX_RMS_TILT_DEG = 2.0
"""The command floor's RMS roll and RMS pitch bound (deg)."""
SLOPE_PROGRESS = 0.80
"""The slope floor: progress along the slope at least this fraction of the command."""
TRACE_SECONDS = 6.0
"""How much of a trace episode the report keeps (the last seconds)."""


@dataclass(frozen=True)
class Episode:
    """One episode of one policy: ``key`` names it in the results (``policy|cell|seed``).

    ``trace`` keeps the last :data:`TRACE_SECONDS` in the record; ``trajectory`` keeps the whole
    :class:`~quadtrot_env.evaluation.Trajectory` (``record["trajectory"]``), for a study that
    measures more than the metrics (such a record is not JSON)."""

    key: str
    policy: policies.PolicySpec
    cell: str
    env_id: str
    kwargs: dict[str, Any]
    seed: int
    floor: str
    check_yaw: bool = False
    trace: bool = False
    trajectory: bool = False


def run(episode: Episode) -> dict[str, Any]:
    """Run ``episode``: ``{"key", "metrics", "trace"}`` (``trace`` ``None`` unless asked for), and
    ``"trajectory"`` where asked for."""
    import gymnasium as gym

    import controllers  # noqa: F401  (registers base_policy="pi" for residual agents)
    import quadtrot_env  # noqa: F401  (registers the envs)
    from quadtrot_env.evaluation import run_episode

    env = gym.make(episode.env_id, **policies.env_kwargs(episode.policy, episode.kwargs))
    try:
        traj = run_episode(env, policies.build(episode.policy, env), episode.seed)
        cfg, period = env.unwrapped.config, float(env.unwrapped.gait.period)
    finally:
        env.close()
    return _record(episode, traj, cfg, period)


def batch_key(episode: Episode) -> str:
    """What episodes must share to run in one batch (:func:`run_batch`): all but key, seed and what
    the record keeps."""
    return json.dumps(
        [repr(episode.policy), episode.cell, episode.env_id, episode.kwargs, episode.floor, episode.check_yaw],
        sort_keys=True,
        default=repr,
    )


def run_batch(episodes: Sequence[Episode]) -> list[dict[str, Any]]:
    """Episodes that differ only in their seed (:func:`batch_key`), one robot each of one native
    vector env (the env id's ``vector_entry_point``) with one policy: the records of :func:`run`, in
    order. A robot of the vector env walks the single env's episode bit for bit, so a classical
    controller's records equal :func:`run`'s (tested); a learned policy's actions come from one
    batched forward pass, which can differ from single rows in the last bits."""
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    import controllers  # noqa: F401  (registers base_policy="pi" for residual agents)
    import quadtrot_env  # noqa: F401  (registers the envs)
    from quadtrot_env.evaluation import vector_trajectories

    first = episodes[0]
    if len({batch_key(e) for e in episodes}) != 1:
        raise ValueError(f"a batch's episodes must differ only in their seed; {first.key!r} has others with it")
    make = load_env_creator(gym.spec(first.env_id).vector_entry_point)
    env = make(num_envs=len(episodes), **policies.env_kwargs(first.policy, first.kwargs))
    try:
        trajs = vector_trajectories(env, policies.build(first.policy, env), [e.seed for e in episodes])
        cfg, period = env.config, float(env.gait.period)
    finally:
        env.close()
    return [_record(e, traj, cfg, period) for e, traj in zip(episodes, trajs, strict=True)]


def _record(episode: Episode, traj: Any, cfg: Any, gait_period: float) -> dict[str, Any]:
    from quadtrot_env.evaluation import episode_metrics

    metrics = {k: float(v) for k, v in episode_metrics(traj).items()}
    metrics.update(_floor_metrics(traj, cfg, gait_period, metrics))
    metrics["passes"] = float(passes(episode.floor, metrics, episode.check_yaw))
    record = {"key": episode.key, "metrics": metrics, "trace": _trace(traj) if episode.trace else None}
    if episode.trajectory:
        record["trajectory"] = traj
    return record


def _floor_metrics(traj: Any, cfg: Any, gait_period: float, metrics: dict[str, float]) -> dict[str, float]:
    """What the floors read on top of ``metrics`` (:func:`~quadtrot_env.evaluation.episode_metrics`)."""
    from quadtrot_env.evaluation import trots

    t, command = traj.time, traj.command
    settled = t >= cfg.stand_duration + SETTLE
    trot = t >= cfg.stand_duration - 1e-9
    out: dict[str, float] = {}
    target = command[-1]  # the command in force at the end (fixed on QuadTrot-v0 and a held joystick)
    if settled.any():
        velocity = traj.velocity[settled].mean(axis=0)
        tolerance = np.maximum(TRACK_FRACTION * np.abs(target), TRACK_FLOOR)
        out["worst_error_over_tolerance"] = float(np.max(np.abs(velocity - target) / tolerance))
        out["settled_rms_roll_deg"] = float(np.sqrt(np.mean(traj.rpy[settled, 0] ** 2)))
        out["settled_rms_pitch_deg"] = float(np.sqrt(np.mean(traj.rpy[settled, 1] ** 2)))
        progress = velocity[0] / math.cos(math.radians(cfg.slope_deg))
        out["slope_progress"] = float(progress / target[0]) if target[0] else math.nan
    else:
        out |= dict.fromkeys(
            ("worst_error_over_tolerance", "settled_rms_roll_deg", "settled_rms_pitch_deg", "slope_progress"), math.nan
        )
    if trot.any():
        out["speed_along_slope_mps"] = along_slope(float(traj.velocity[trot, 0].mean()), cfg.slope_deg)
        out["mean_yaw_rate_radps"] = mean_yaw_rate(t[trot], traj.rpy[trot, 2], float(target[2]))
    else:
        out["speed_along_slope_mps"] = out["mean_yaw_rate_radps"] = math.nan
    out["command_speed_mps"], out["command_yaw_rate_radps"] = float(target[0]), float(target[2])
    out["trots"] = float(trots(metrics, gait_period))
    return out


def passes(floor: str, m: dict[str, float], check_yaw: bool = False) -> bool:
    """Whether one episode's metrics meet ``floor`` (:data:`~quadtrot_env.benchmark.suites.FLOORS`)."""
    survived = not (m["fell"] or m["physics_error"])
    if floor == "survive":
        return survived
    if floor == "trot":
        return bool(m["trots"])
    if floor == "command":
        tilt = max(m["settled_rms_roll_deg"], m["settled_rms_pitch_deg"])
        return survived and m["worst_error_over_tolerance"] <= 1.0 and tilt <= MAX_RMS_TILT_DEG
    if floor == "slope":
        return survived and m["slope_progress"] >= SLOPE_PROGRESS
    if floor == "frontier":
        return survived and tracks(
            m["speed_along_slope_mps"],
            m["mean_yaw_rate_radps"],
            m["command_speed_mps"],
            m["command_yaw_rate_radps"],
            check_yaw,
        )
    raise ValueError(f"unknown floor {floor!r}")


def _trace(traj: Any) -> dict[str, Any]:
    """The last :data:`TRACE_SECONDS` of the episode: time, command, velocity and foot contacts
    (one ``"0"``/``"1"`` string per leg), for the tracking trace and the gait diagram."""
    keep = traj.time >= traj.time[-1] - TRACE_SECONDS
    return {
        "time": [float(x) for x in traj.time[keep]],
        "command": traj.command[keep].tolist(),
        "velocity": traj.velocity[keep].tolist(),
        "contact": ["".join("1" if c else "0" for c in traj.foot_contact[keep, leg]) for leg in range(4)],
        "gait_period": float(traj.gait_period),
    }
