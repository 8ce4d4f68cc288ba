"""The paper's PI attitude controller (SPEC §5-6), as a reference policy in the env's action space.

Loop, every control step:

1. IMU roll/pitch (from the observation's gravity vector) → error ``e = -(roll, pitch)``.
2. PI with anti-windup (the integral is clamped so ``|ki·∫e| ≤ max_correction``) → a corrective
   rotation ``R_c = Rx(u_roll)·Ry(u_pitch)``.
3. Leg-vector method (SPEC §5): with feet on the ground the foot positions seen from the body are
   ``R^T·p_level``; commanding ``R_c^T·p_plan`` turns the body by ``R_c``. The compensation per leg
   is ``Δp = R_c^T·p_plan - p_plan``, added to the planned foot positions by the env.
4. Heading (not in the paper, which leaves yaw uncontrolled and so drifts): a PI on the IMU heading
   error gives a yaw-rate command ``ω``; the feet then carry a turning stride, ``Δp +=
   σ_i(t)·ω·Ts·(ẑ × p_nominal)`` with ``σ_i`` the foot's normalised stride (−½…½), so stance feet
   sweep the body round by ``ω·Ts`` per half cycle, the same way ``v0`` moves it forward.

Tuning (defaults, from the sweep in ``benchmarks/tune_pi.py``): on the shipped ANYmal C with
position actuators of stiffness 2000 N·m/rad and damping 20 N·m·s/rad at 100 Hz control. The
stiffness is high so the stance legs do not sag into the 40 mm swing clearance; at that stiffness
the leg-vector correction turns the body within a control step, so the loop is delay-limited. The
disturbance to reject is slow (the body tips about the support diagonal over each 1 s half cycle,
~3° open loop), so the loop is integral-heavy: ``kp = 1``, ``ki = 60`` 1/s on roll. Three details:

* the pitch loop (long fore-aft lever arms) has the smaller margin: with full gains it tips the
  robot on a 5° slope, at 0.5 m/s, or with 2 ms of IMU latency. Its gains are scaled by
  ``pitch_gain_scale = 0.3``, which still keeps pitch within ±1° on flat ground;
* ``kp`` ≥ 2 looks fine on the noise-free flat run but 0.001 rad of IMU noise or 2 ms of latency
  makes it oscillate (~10 Hz) and tip over: the flat run alone is a poor tuning target;
* during the stand-up from straight legs the gains are scaled by ``stand_gain_scale = 0.3`` (the
  loop gain is highest near full extension); the controller counts the episode time in its state.

The integral term is accumulated in output units (``I += ki·e·dt``, clamped to ``±max_correction``),
so a gain change never makes the output jump. A low-pass filter on the IMU error and a gyro (D)
term were both tried and both made things worse (phase lag; impact spikes).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from controllers.base import as_batch
from quadtrot_env import constants as C
from quadtrot_env.env import OBS_SLICES
from quadtrot_env.rotations import gravity_to_roll_pitch, rotation_xy

STATE_SIZE = 4
"""Columns of the controller state: integral terms (roll, pitch, yaw rate) and episode time."""


@dataclass(frozen=True)
class PIConfig:
    """Gains of :class:`PIAttitudeController` (angles in rad, rates in rad/s)."""

    kp: float = 1.0
    ki: float = 60.0
    max_correction: float = 0.17
    stand_gain_scale: float = 0.3
    pitch_gain_scale: float = 0.3
    heading_kp: float = 3.0
    heading_ki: float = 1.0
    max_yaw_rate: float = 0.3
    heading_control: bool = True

    def __post_init__(self) -> None:
        for name in (
            "kp",
            "ki",
            "max_correction",
            "stand_gain_scale",
            "pitch_gain_scale",
            "heading_kp",
            "heading_ki",
            "max_yaw_rate",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"PIConfig.{name} must be finite and >= 0; got {value!r}")


class PIAttitudeController:
    """Reference policy: the paper's PI attitude loop plus a heading correction.

    Args:
        env: a ``QuadTrot-v0`` env (wrapped or not); gait, nominal feet, ``dt`` and
            ``max_foot_offset`` are read from it.
        config: gains.

    ``predict(obs, state, episode_start)`` follows SB3: ``obs`` is ``(52,)`` or ``(n, 52)``;
    ``state`` is an ``(n, 4)`` array or ``None``: the integral terms (roll rad, pitch rad, yaw rate
    rad/s) and the episode time (s) of the observation; rows where ``episode_start`` is True are
    reset. Returns ``(action, state)``.
    """

    def __init__(self, env: gym.Env, config: PIConfig | None = None) -> None:
        base = env.unwrapped
        self.config = config or PIConfig()
        self.obs_size = int(np.prod(env.observation_space.shape))
        self.dt = float(base.dt)
        self.gait = base.gait
        self.nominal = np.asarray(base.nominal_feet, dtype=np.float64)
        self.max_offset = float(base.config.max_foot_offset)
        self.stand_duration = float(base.config.stand_duration)
        self._turn_dir = np.cross([0.0, 0.0, 1.0], self.nominal)  # ẑ × p_nominal, (4, 3)
        self._table = self._stride_table()

    def _stride_table(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The gait's offsets and stride fractions at every control step of one period, when the
        period is a whole number of steps (then a lookup replaces three quintic evaluations)."""
        steps = self.gait.period / self.dt
        if abs(steps - round(steps)) > 1e-9:
            return None
        t = np.arange(round(steps)) * self.dt
        return self.gait.offsets(t).position, self.gait.stride_fraction(t)

    def _stride(self, t_gait: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._table is None:
            return self.gait.offsets(t_gait).position, self.gait.stride_fraction(t_gait)
        positions, fractions = self._table
        k = np.rint(t_gait / self.dt).astype(np.intp) % len(fractions)
        return positions[k], fractions[k]

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, STATE_SIZE))

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        obs, single = as_batch(observation, self.obs_size)
        n, cfg = len(obs), self.config
        state = self.initial_state(n) if state is None else np.array(state, dtype=np.float64).reshape(n, STATE_SIZE)
        if episode_start is not None:
            state[np.asarray(episode_start, dtype=bool).reshape(n)] = 0.0

        roll_pitch = gravity_to_roll_pitch(obs[:, OBS_SLICES["gravity"]])
        heading = obs[:, OBS_SLICES["heading_error"]]
        error = -np.concatenate([roll_pitch, heading], axis=1)
        standing = state[:, 3:4] < self.stand_duration
        scale = np.where(standing, np.array([[cfg.stand_gain_scale, cfg.stand_gain_scale, 1.0]]), 1.0)
        limits = np.array([cfg.max_correction, cfg.max_correction, cfg.max_yaw_rate])
        pitch = cfg.pitch_gain_scale
        gains_i = np.array([cfg.ki, cfg.ki * pitch, cfg.heading_ki]) * scale
        gains_p = np.array([cfg.kp, cfg.kp * pitch, cfg.heading_kp]) * scale
        integral = np.clip(state[:, :3] + gains_i * error * self.dt, -limits, limits)
        u = np.clip(gains_p * error + integral, -limits, limits)
        state = np.concatenate([integral, state[:, 3:4] + self.dt], axis=1)

        sin_phi, cos_phi = obs[:, OBS_SLICES["phase"]].T
        t_gait = np.mod(np.arctan2(sin_phi, cos_phi) / (2 * np.pi), 1.0) * self.gait.period + self.dt
        stride, sigma = self._stride(t_gait)  # (n, 4, 3) offsets; (n, 4) place in the stride, −½…½
        p_plan = self.nominal + stride
        R_c = rotation_xy(u[:, 0], u[:, 1])  # (n, 3, 3)
        delta = np.einsum("nji,nlj->nli", R_c, p_plan) - p_plan  # R_c^T p per leg
        if cfg.heading_control:
            delta += (sigma * u[:, 2:3] * self.gait.swing_duration)[..., None] * self._turn_dir

        actions = np.clip(delta.reshape(n, C.N_JOINTS) / self.max_offset, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), state
