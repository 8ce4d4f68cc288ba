"""Roll out a policy and score an episode: the paper's attitude numbers (SPEC §7) and the gait.

Every metric is measured from the simulator state (``info``), not from the policy's inputs: base
pose and velocity from the free joint, foot contacts and normal forces from MuJoCo's contact list,
foot positions from the foot geoms.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from quadtrot_env import constants as C
from quadtrot_env.gait import PERIOD_RANGE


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
    lateral_velocity: np.ndarray  # (T,) along the commanded heading's left (m/s)
    yaw_rate: np.ndarray  # (T,) (rad/s)
    velocity_error: np.ndarray  # (T, 2) |planar velocity - command| (m/s), |yaw rate - command| (rad/s)
    reward: np.ndarray  # (T,)
    foot_pos: np.ndarray  # (T, 4, 3) foot-sphere centres
    foot_contact: np.ndarray  # (T, 4) bool
    foot_force: np.ndarray  # (T, 4) normal contact force (N)
    planned_swing: np.ndarray  # (T, 4) bool: the plan has the foot in the air
    fell: bool
    physics_error: bool
    ik_clamped_steps: int
    heading_axes: np.ndarray  # (2, 2) world xy -> (forward, lateral) at reset
    stand_duration: float
    gait_period: float
    weight: float  # robot weight (N), for load fractions
    velocity: np.ndarray | None = None  # (T, 3) forward, lateral velocity (m/s, heading frame), yaw rate (rad/s)
    command: np.ndarray | None = None  # (T, 3) the command tracked (vx, vy m/s, ωz rad/s); 0 while standing
    push_starts: np.ndarray | None = None  # (P,) the onsets (s, run time) of the pushes drawn at reset


def run_episode(env: gym.Env, policy: Policy, seed: int, frames: list[np.ndarray] | None = None) -> Trajectory:
    """Run one episode from ``env.reset(seed=seed)`` to its end; optionally collect rendered frames."""
    obs, _ = env.reset(seed=seed)
    push_starts = _push_starts(env.unwrapped.pipeline, 0)
    state, start = None, np.ones(1, dtype=bool)
    rows, rewards, foot_rows, errors, motion, clamped = [], [], [], [], [], 0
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
                info["heading_error_deg"],
                *info["base_pos"],
                info["forward_velocity"],
                info["lateral_velocity"],
                info["yaw_rate"],
            ]
        )
        command = info["command"]
        errors.append(
            (
                np.hypot(info["forward_velocity"] - command[0], info["lateral_velocity"] - command[1]),
                abs(info["yaw_rate"] - command[2]),
            )
        )
        foot_rows.append((info["foot_pos"], info["foot_contact"], info["foot_force"], info["planned_swing"]))
        motion.append((info["forward_velocity"], info["lateral_velocity"], info["yaw_rate"], *command))
        rewards.append(reward)
        clamped += int(info["ik_clamped"])
        if frames is not None:
            frames.append(env.render())
        if terminated or truncated:
            break
    arr = np.asarray(rows)
    core = env.unwrapped
    return Trajectory(
        time=arr[:, 0],
        rpy=arr[:, 1:4],
        base_pos=arr[:, 4:7],
        forward_velocity=arr[:, 7],
        lateral_velocity=arr[:, 8],
        yaw_rate=arr[:, 9],
        velocity_error=np.asarray(errors, dtype=np.float64).reshape(-1, 2),
        reward=np.asarray(rewards),
        foot_pos=np.array([f[0] for f in foot_rows]),
        foot_contact=np.array([f[1] for f in foot_rows], dtype=bool),
        foot_force=np.array([f[2] for f in foot_rows]),
        planned_swing=np.array([f[3] for f in foot_rows], dtype=bool),
        fell=bool(info.get("fell", False)),
        physics_error=bool(info.get("physics_error", False)),
        ik_clamped_steps=clamped,
        heading_axes=core.heading_axes.copy(),
        stand_duration=float(core.config.stand_duration),
        gait_period=float(core.gait.period),
        weight=float(np.sum(core.model.body_mass) * -core.model.opt.gravity[2]),
        velocity=np.asarray(motion, dtype=np.float64)[:, :3],
        command=np.asarray(motion, dtype=np.float64)[:, 3:],
        push_starts=push_starts,
    )


def _push_starts(pipeline: Any, i: int) -> np.ndarray:
    """Robot ``i``'s push onsets (s), as drawn at its reset."""
    return pipeline.push_starts[i, : pipeline.push_counts[i]].copy()


def vector_trajectories(env: Any, policy: Policy, seed: int | list[int]) -> list[Trajectory]:
    """One episode per robot of a native vector env (``QuadTrotVectorEnv`` or the joystick's) from
    ``env.reset(seed=seed)``, as :func:`run_episode` records it: robot ``i``'s trajectory is the
    single env's with seed ``seed + i`` (or ``seed[i]`` for a list; the vector env's robots are
    the single env's, bit for bit). A robot's samples end with its episode; the batch runs until
    every episode has ended."""
    obs, _ = env.reset(seed=seed)
    n = env.num_envs
    pushes = [_push_starts(env.pipeline, i) for i in range(n)]  # before an auto-reset draws new ones
    gravity = -env.model.opt.gravity[2]
    weights = [float(np.sum(env.physics.fields_of(i).body_mass) * gravity) for i in range(n)]  # set at reset
    axes = [env.pipeline.heading_axes(i).copy() for i in range(n)]
    steps: list[tuple[np.ndarray, np.ndarray, dict[str, Any]]] = []
    for alive, reward, info, _, _ in _vector_steps(env, policy, obs):
        steps.append((alive, reward, {k: np.asarray(info[k]) for k in _TRAJECTORY_INFO}))
    alive = np.array([s[0] for s in steps])  # (T, n)
    reward = np.array([s[1] for s in steps])
    info = {k: np.array([s[2][k] for s in steps]) for k in _TRAJECTORY_INFO}  # each (T, n, ...)
    out = []
    for i in range(n):
        keep = alive[:, i]
        last = int(np.flatnonzero(keep)[-1])
        row = {k: v[keep, i] for k, v in info.items()}
        command = row["command"]
        out.append(
            Trajectory(
                time=row["time"],
                rpy=np.stack([row["roll_deg"], row["pitch_deg"], row["heading_error_deg"]], axis=1),
                base_pos=row["base_pos"],
                forward_velocity=row["forward_velocity"],
                lateral_velocity=row["lateral_velocity"],
                yaw_rate=row["yaw_rate"],
                velocity_error=np.stack(
                    [
                        np.hypot(row["forward_velocity"] - command[:, 0], row["lateral_velocity"] - command[:, 1]),
                        np.abs(row["yaw_rate"] - command[:, 2]),
                    ],
                    axis=1,
                ),
                reward=reward[keep, i],
                foot_pos=row["foot_pos"],
                foot_contact=row["foot_contact"].astype(bool),
                foot_force=row["foot_force"],
                planned_swing=row["planned_swing"].astype(bool),
                fell=bool(info["fell"][last, i]),
                physics_error=bool(info["physics_error"][last, i]),
                ik_clamped_steps=int(row["ik_clamped"].sum()),
                heading_axes=axes[i],
                stand_duration=float(env.config.stand_duration),
                gait_period=float(env.gait.period),
                weight=weights[i],
                velocity=np.stack([row["forward_velocity"], row["lateral_velocity"], row["yaw_rate"]], axis=1),
                command=command.astype(np.float64),
                push_starts=pushes[i],
            )
        )
    return out


_TRAJECTORY_INFO = (
    "time",
    "roll_deg",
    "pitch_deg",
    "heading_error_deg",
    "base_pos",
    "forward_velocity",
    "lateral_velocity",
    "yaw_rate",
    "command",
    "foot_pos",
    "foot_contact",
    "foot_force",
    "planned_swing",
    "ik_clamped",
    "fell",
    "physics_error",
)
"""The step info :func:`vector_trajectories` keeps (what :func:`run_episode` reads)."""


def _vector_steps(
    env: Any, policy: Policy, obs: np.ndarray
) -> Iterator[tuple[np.ndarray, np.ndarray, dict[str, Any], np.ndarray, np.ndarray]]:
    """:func:`vector_episode` with each step's rewards: ``(alive, reward, info, terminated, truncated)``."""
    n = len(obs)
    state, start = None, np.ones(n, dtype=bool)
    alive = np.ones(n, dtype=bool)
    for _ in range(env.max_episode_steps):
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(n, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        yield alive.copy(), reward, info, terminated, truncated
        alive &= ~(terminated | truncated)
        if not alive.any():
            return


def vector_episode(
    env: Any, policy: Policy, obs: np.ndarray
) -> Iterator[tuple[np.ndarray, dict[str, Any], np.ndarray, np.ndarray]]:
    """One episode per robot of a native vector env just reset (``obs`` from its ``reset``), a
    control step at a time: yields ``(alive, info, terminated, truncated)``, ``alive (n,)`` being
    the robots whose episode was still on before the step. Ends once every robot's episode has
    ended (a robot's episode after its auto-reset is not followed) or after ``max_episode_steps``."""
    for alive, _, info, terminated, truncated in _vector_steps(env, policy, obs):
        yield alive, info, terminated, truncated


def fall_times(env: Any, policy: Policy, obs: np.ndarray) -> np.ndarray:
    """The run time (s) at which each robot of :func:`vector_episode` fell, NaN where it did not."""
    fell_at = np.full(len(obs), np.nan)
    for alive, info, terminated, _ in vector_episode(env, policy, obs):
        fell_at = np.where(alive & terminated, info["time"], fell_at)
    return fell_at


def score_episode(env: gym.Env, policy: Policy, seed: int) -> dict[str, float]:
    """:func:`episode_metrics` of one :func:`run_episode`."""
    return episode_metrics(run_episode(env, policy, seed))


GAIT_KEYS: tuple[str, ...] = (
    *(f"{name}_{leg}" for name in ("lift_mm", "duty", "swing_load_N") for leg in C.LEG_NAMES),
    "min_swing_lift_mm",
    "diagonal_agreement",
    "stance_slip_median_mps",
    "stance_slip_p95_mps",
    "swing_load_fraction",
    "min_duty",
    "max_duty",
)
"""Keys of :func:`gait_metrics`."""


def gait_window(traj: Trajectory) -> np.ndarray:
    """Samples counted by the gait metrics: whole gait cycles from ``stand + T0/2`` (after the first
    half cycle of trot, as the paper's attitude window), so every foot is weighed over full strides."""
    t, T0 = traj.time, traj.gait_period
    start = traj.stand_duration + T0 / 2
    cycles = int(np.floor((t[-1] - start) / T0 + 1e-9))
    if cycles < 1:
        return t >= start
    return (t >= start - 1e-9) & (t < start + cycles * T0 - 1e-9)


def gait_metrics(traj: Trajectory) -> dict[str, float]:
    """What the feet do, from MuJoCo's contacts and foot positions, over :func:`gait_window`.

    Per foot (``_LF`` ... ``_RH``): ``lift_mm`` (highest foot-centre height above the foot's median
    height in contact), ``duty`` (fraction of the window in contact), ``swing_load_N`` (mean normal
    force while the plan has the foot in the air). Over all feet: ``min_swing_lift_mm`` (the lowest
    of every single planned swing's peak above stance height: a foot that drags in one swing shows
    here), ``diagonal_agreement`` (fraction of time LF and RH, and RF and LH, are each in the same
    contact state), ``stance_slip_median_mps`` / ``stance_slip_p95_mps`` (horizontal speed of feet
    in contact, from position differences), ``swing_load_fraction`` (the highest swing load over
    the robot's weight).
    """
    keep = gait_window(traj)
    if keep.sum() < 3:
        return dict.fromkeys(GAIT_KEYS, float("nan"))
    z = traj.foot_pos[keep, :, 2]
    contact, swing, force = traj.foot_contact[keep], traj.planned_swing[keep], traj.foot_force[keep]
    out: dict[str, float] = {}
    stance_height = np.array([np.median(z[contact[:, i], i]) if contact[:, i].any() else np.nan for i in range(4)])
    for i, leg in enumerate(C.LEG_NAMES):
        out[f"lift_mm_{leg}"] = float((z[:, i].max() - stance_height[i]) * 1000)
        out[f"duty_{leg}"] = float(contact[:, i].mean())
        out[f"swing_load_N_{leg}"] = float(force[swing[:, i], i].mean()) if swing[:, i].any() else 0.0
    out["min_swing_lift_mm"] = _min_swing_lift(z, swing, stance_height)
    pair_a, pair_b = (tuple(C.LEG_NAMES.index(n) for n in pair) for pair in C.DIAGONAL_PAIRS)
    agree = (contact[:, pair_a[0]] == contact[:, pair_a[1]]) & (contact[:, pair_b[0]] == contact[:, pair_b[1]])
    out["diagonal_agreement"] = float(agree.mean())
    xy = traj.foot_pos[keep, :, :2]
    dt = np.diff(traj.time[keep])[:, None]
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=-1) / dt
    both = contact[1:] & contact[:-1]
    slip = speed[both]
    out["stance_slip_median_mps"] = float(np.median(slip)) if slip.size else float("nan")
    out["stance_slip_p95_mps"] = float(np.percentile(slip, 95)) if slip.size else float("nan")
    out["swing_load_fraction"] = max(out[f"swing_load_N_{leg}"] for leg in C.LEG_NAMES) / traj.weight
    duties = [out[f"duty_{leg}"] for leg in C.LEG_NAMES]
    out["min_duty"], out["max_duty"] = float(min(duties)), float(max(duties))
    return out


def _min_swing_lift(z: np.ndarray, swing: np.ndarray, stance_height: np.ndarray) -> float:
    """The lowest peak (mm above stance height) of any single complete planned swing."""
    lowest = np.inf
    for i in range(z.shape[1]):
        edges = np.diff(swing[:, i].astype(np.int8))
        starts, ends = np.flatnonzero(edges == 1) + 1, np.flatnonzero(edges == -1) + 1
        for a in starts:
            after = ends[ends > a]
            if after.size:
                lowest = min(lowest, float(z[a : after[0], i].max() - stance_height[i]))
    return lowest * 1000 if np.isfinite(lowest) else float("nan")


def _sideways(t: np.ndarray, lateral: np.ndarray, period: float) -> dict[str, float]:
    """Drift of the cycle-averaged lateral position, and the sway about it (see :func:`episode_metrics`)."""
    if t.size < 3:
        return {"max_sideways_m": 0.0, "lateral_sway_m": 0.0}
    n = max(round(period / float(np.median(np.diff(t)))), 1)
    if lateral.size <= n:
        return {"max_sideways_m": float(np.ptp(lateral)), "lateral_sway_m": 0.0}
    mean = np.convolve(lateral, np.ones(n) / n, mode="valid")
    weave = lateral[n // 2 : n // 2 + mean.size] - mean
    return {"max_sideways_m": float(np.max(np.abs(mean - mean[0]))), "lateral_sway_m": float(np.ptp(weave) / 2)}


def start_line_offset(t: np.ndarray, local: np.ndarray, heading_deg: np.ndarray, stand: float, period: float) -> float:
    """How far (m) the gait-cycle average of the base's position strays sideways from the start
    line, the line through its position at ``t = stand`` along its heading then: the largest
    ``|n̂·(p̄(t) - p(stand))|`` over the trot, ``p̄`` the moving average of the position over one
    period (which removes the deliberate weave), ``n̂`` the start heading's left. ``local (T, 2)``:
    positions (m) in the reset heading's axes; ``heading_deg (T,)``: the heading in those axes."""
    trot = t >= stand
    if not trot.any():
        return 0.0
    i0 = int(np.argmax(trot))
    yaw = np.radians(heading_deg[i0])
    side = (local[trot] - local[i0]) @ np.array([-np.sin(yaw), np.cos(yaw)])
    n = max(round(period / float(np.median(np.diff(t)))), 1) if t.size > 1 else 1
    if side.size <= n:
        return float(np.max(np.abs(side)))
    return float(np.max(np.abs(np.convolve(side, np.ones(n) / n, mode="valid"))))


def episode_metrics(traj: Trajectory) -> dict[str, float]:
    """The paper's numbers for one episode, plus the gait (:func:`gait_metrics`).

    Windows: attitude over ``t ≥ stand + T0/2`` (after the first half cycle of trot); distances
    over the trot (from ``t = stand``). Heading drift is the mean heading error over the last gait
    cycle (the per-step yaw wobble averages out), lateral drift the final sideways displacement.
    Tracking (over the trot): the mean planar velocity error against the command (m/s, heading
    frame) and the mean yaw-rate error (rad/s), as :func:`~quadtrot_env.train_eval.tracking_score`.
    Straightness, for ``t ≥ stand + 1 s``: ``max_yaw_change_deg`` = max |yaw(t) - yaw(stand)|;
    ``max_sideways_m`` = how far the gait-cycle average of the lateral position (a moving average
    over one period, which removes the deliberate weave of the body) strays from its first value:
    drift, not sway; ``lateral_sway_m`` = half the peak-to-peak of the weave itself. From the first
    step: ``start_line_offset_m`` (:func:`start_line_offset`), the same average's distance from the
    start line through the position at ``t = stand`` along the heading then.
    """
    t = traj.time
    stand, period = traj.stand_duration, traj.gait_period
    settled = t >= stand + period / 2
    trot = t >= stand
    last_cycle = t >= t[-1] - period
    if not settled.any():
        settled = np.ones_like(t, dtype=bool)
    local = (traj.base_pos[:, :2] - traj.base_pos[0, :2]) @ traj.heading_axes.T  # (forward, lateral)
    i0 = int(np.argmax(trot)) if trot.any() else 0
    late = t >= stand + 1.0
    roll, pitch, yaw = (traj.rpy[settled, k] for k in range(3))
    out = {
        "max_abs_roll_deg": float(np.max(np.abs(roll))),
        "max_abs_pitch_deg": float(np.max(np.abs(pitch))),
        "rms_roll_deg": float(np.sqrt(np.mean(roll**2))),
        "rms_pitch_deg": float(np.sqrt(np.mean(pitch**2))),
        "rms_attitude_deg": float(np.sqrt(np.mean(roll**2 + pitch**2))),
        "max_abs_yaw_deg": float(np.max(np.abs(yaw))),
        "heading_drift_deg": float(abs(np.mean(traj.rpy[last_cycle, 2]))),
        "max_yaw_change_deg": float(np.max(np.abs(traj.rpy[late, 2] - traj.rpy[i0, 2]))) if late.any() else 0.0,
        "forward_distance_m": float(local[-1, 0] - local[i0, 0]),
        "lateral_drift_m": float(abs(local[-1, 1] - local[i0, 1])),
        "max_abs_lateral_m": float(np.max(np.abs(local[trot, 1] - local[i0, 1]))) if trot.any() else 0.0,
        **_sideways(t[late], local[late, 1], period),
        "start_line_offset_m": start_line_offset(t, local, traj.rpy[:, 2], stand, period),
        "height_mean_m": float(np.mean(traj.base_pos[settled, 2])),
        "height_std_m": float(np.std(traj.base_pos[settled, 2])),
        "mean_speed_mps": float(np.mean(traj.forward_velocity[trot])) if trot.any() else 0.0,
        "tracking_error_mps": float(np.mean(traj.velocity_error[trot, 0])) if trot.any() else 0.0,
        "yaw_rate_error_radps": float(np.mean(traj.velocity_error[trot, 1])) if trot.any() else 0.0,
        "episode_return": float(np.sum(traj.reward)),
        "duration_s": float(t[-1]),
        "fell": float(traj.fell),
        "physics_error": float(traj.physics_error),
    }
    out.update(gait_metrics(traj))
    return out


TROT_MIN_SWING_LIFT_MM = 30.0
"""Every planned swing lifts its foot at least this far above its stance height (mm)."""
TROT_DUTY_RANGE = (0.40, 0.65)
"""Contact duty allowed for every foot."""
TROT_MIN_DIAGONAL_AGREEMENT = 0.75
"""Least fraction of the time each diagonal pair is in one contact state."""
TROT_MAX_SLIP_SLOW, TROT_MAX_SLIP_FAST = 0.02, 0.05
"""Median stance slip allowed (m/s): on the paper's 2 s trot, and on faster trots."""


def max_stance_slip(gait_period: float) -> float:
    """The trot floors' median stance slip allowed (m/s) on a trot of ``gait_period`` (s): the
    cadence, not the forward speed, sets it (a turn or a sideways walk in place trots fast)."""
    return TROT_MAX_SLIP_SLOW if gait_period >= PERIOD_RANGE[1] - 1e-9 else TROT_MAX_SLIP_FAST


def meets_trot_floors(m: dict[str, float], max_slip: float) -> bool:
    """The trot floors of one episode's metrics (issue "The trot must be a trot"): no fall or
    divergence, every swing clears 30 mm above stance, contact duty per foot in [0.40, 0.65],
    diagonal pairs in the same contact state ≥ 75 % of the time, median stance slip ≤ ``max_slip``
    (m/s; 0.02 on the paper's 2 s trot, 0.05 on faster ones: :func:`max_stance_slip`)."""
    low, high = TROT_DUTY_RANGE
    return bool(
        not (m["fell"] or m["physics_error"])
        and m["min_swing_lift_mm"] >= TROT_MIN_SWING_LIFT_MM
        and m["min_duty"] >= low
        and m["max_duty"] <= high
        and m["diagonal_agreement"] >= TROT_MIN_DIAGONAL_AGREEMENT
        and m["stance_slip_median_mps"] <= max_slip
    )


def trots(m: dict[str, float], gait_period: float) -> bool:
    """:func:`meets_trot_floors` of one episode's metrics on a trot of ``gait_period`` (s), with
    that cadence's slip floor (:func:`max_stance_slip`)."""
    return meets_trot_floors(m, max_stance_slip(gait_period))
