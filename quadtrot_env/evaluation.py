"""Roll out a policy and score an episode the way the paper reports it (SPEC §7).

Every metric is measured from the simulator state (``info``), not from the policy's inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np


class Policy(Protocol):
    """Anything with SB3's ``predict``: classical controllers and SB3 models alike."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


@dataclass(frozen=True)
class Trajectory:
    """One episode, sampled every control step. Angles in deg, positions in m (world frame)."""

    time: np.ndarray  # (T,)
    rpy: np.ndarray  # (T, 3) roll, pitch, heading error
    base_pos: np.ndarray  # (T, 3)
    forward_velocity: np.ndarray  # (T,)
    reward: np.ndarray  # (T,)
    fell: bool
    physics_error: bool
    ik_clamped_steps: int
    heading_axes: np.ndarray  # (2, 2) world xy -> (forward, lateral) at reset


def run_episode(env: gym.Env, policy: Policy, seed: int, frames: list[np.ndarray] | None = None) -> Trajectory:
    """Run one episode from ``env.reset(seed=seed)`` to its end; optionally collect rendered frames."""
    obs, _ = env.reset(seed=seed)
    state, start = None, np.ones(1, dtype=bool)
    rows, rewards, clamped = [], [], 0
    info: dict[str, Any] = {}
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        rows.append(
            [
                info["time"],
                info["roll_deg"],
                info["pitch_deg"],
                info["yaw_deg"],
                *info["base_pos"],
                info["forward_velocity"],
            ]
        )
        rewards.append(reward)
        clamped += int(info["ik_clamped"])
        if frames is not None:
            frames.append(env.render())
        if terminated or truncated:
            break
    arr = np.asarray(rows)
    return Trajectory(
        time=arr[:, 0],
        rpy=arr[:, 1:4],
        base_pos=arr[:, 4:7],
        forward_velocity=arr[:, 7],
        reward=np.asarray(rewards),
        fell=bool(info.get("fell", False)),
        physics_error=bool(info.get("physics_error", False)),
        ik_clamped_steps=clamped,
        heading_axes=env.unwrapped._heading_axes.copy(),
    )


def episode_metrics(traj: Trajectory, stand_duration: float, gait_period: float) -> dict[str, float]:
    """The paper's numbers for one episode.

    Windows: attitude over ``t ≥ stand + T0/2`` (after the first half cycle of trot); distances
    over the trot (from ``t = stand``). Heading drift is the mean heading error over the last gait
    cycle (the per-step yaw wobble averages out), lateral drift the final sideways displacement.
    """
    t = traj.time
    settled = t >= stand_duration + gait_period / 2
    trot = t >= stand_duration
    last_cycle = t >= t[-1] - gait_period
    if not settled.any():
        settled = np.ones_like(t, dtype=bool)
    local = (traj.base_pos[:, :2] - traj.base_pos[0, :2]) @ traj.heading_axes.T  # (forward, lateral)
    i0 = int(np.argmax(trot)) if trot.any() else 0
    roll, pitch, yaw = (traj.rpy[settled, k] for k in range(3))
    return {
        "max_abs_roll_deg": float(np.max(np.abs(roll))),
        "max_abs_pitch_deg": float(np.max(np.abs(pitch))),
        "rms_roll_deg": float(np.sqrt(np.mean(roll**2))),
        "rms_pitch_deg": float(np.sqrt(np.mean(pitch**2))),
        "rms_attitude_deg": float(np.sqrt(np.mean(roll**2 + pitch**2))),
        "max_abs_yaw_deg": float(np.max(np.abs(yaw))),
        "heading_drift_deg": float(abs(np.mean(traj.rpy[last_cycle, 2]))),
        "forward_distance_m": float(local[-1, 0] - local[i0, 0]),
        "lateral_drift_m": float(abs(local[-1, 1] - local[i0, 1])),
        "max_abs_lateral_m": float(np.max(np.abs(local[trot, 1] - local[i0, 1]))) if trot.any() else 0.0,
        "height_mean_m": float(np.mean(traj.base_pos[settled, 2])),
        "height_std_m": float(np.std(traj.base_pos[settled, 2])),
        "mean_speed_mps": float(np.mean(traj.forward_velocity[trot])) if trot.any() else 0.0,
        "episode_return": float(np.sum(traj.reward)),
        "duration_s": float(t[-1]),
        "fell": float(traj.fell),
        "physics_error": float(traj.physics_error),
    }
