"""Run-time pieces of the scenarios: pushes, payload, terrain, friction, IMU faults, randomisation.

The presets themselves are :data:`quadtrot_env.config.SCENARIOS`; everything here draws from the
env's seeded ``np_random`` at reset, so a seed fixes the whole episode.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from quadtrot_env.rotations import quat_multiply, rotation_y_quat, rotvec_to_quat

TERRAIN_SIZE = 4.0
"""Side (m) of the square heightfield, centred on the start."""
TERRAIN_CELL = 0.04
"""Heightfield resolution (m)."""
TERRAIN_SMOOTHING = 0.12
"""Length scale (m) of the Gaussian smoothing of the terrain's white noise."""


# --- pushes ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class PushSchedule:
    """Horizontal pushes on the trunk: one per ``interval`` s of trot, at a random time in it.

    ``starts`` (s) and ``forces`` ``(k, 3)`` (N, world frame) are drawn at reset.
    """

    starts: np.ndarray
    forces: np.ndarray
    duration: float

    @classmethod
    def empty(cls) -> PushSchedule:
        return cls(starts=np.zeros(0), forces=np.zeros((0, 3)), duration=0.0)

    @classmethod
    def sample(
        cls, rng: np.random.Generator, force: float, duration: float, interval: float, t0: float, t_end: float
    ) -> PushSchedule:
        k = max(math.floor((t_end - t0) / interval), 0) if force > 0 else 0
        starts = t0 + interval * np.arange(k) + rng.uniform(0.0, interval - duration, size=k)
        angle = rng.uniform(0.0, 2 * math.pi, size=k)
        forces = force * np.stack([np.cos(angle), np.sin(angle), np.zeros(k)], axis=-1)
        return cls(starts=starts, forces=forces, duration=duration)

    def force_at(self, t: float) -> np.ndarray | None:
        """Force (N) acting at time ``t``, or ``None`` between pushes."""
        if len(self.starts) == 0:
            return None
        i = int(np.searchsorted(self.starts, t, side="right")) - 1
        if i >= 0 and t < self.starts[i] + self.duration:
            return self.forces[i]
        return None


# --- mass properties ---------------------------------------------------------------------------


@dataclass(frozen=True)
class BodyInertia:
    """Mass properties of one body as MuJoCo stores them (principal axes)."""

    mass: float
    ipos: np.ndarray  # (3,) CoM in the body frame, m
    inertia: np.ndarray  # (3,) principal moments, kg m²
    iquat: np.ndarray  # (4,) principal axes in the body frame

    @classmethod
    def of(cls, model: mujoco.MjModel, body: int) -> BodyInertia:
        return cls(
            float(model.body_mass[body]),
            model.body_ipos[body].copy(),
            model.body_inertia[body].copy(),
            model.body_iquat[body].copy(),
        )

    def write(self, model: mujoco.MjModel, body: int) -> None:
        model.body_mass[body] = self.mass
        model.body_ipos[body] = self.ipos
        model.body_inertia[body] = self.inertia
        model.body_iquat[body] = self.iquat

    def scaled(self, factor: float) -> BodyInertia:
        return BodyInertia(self.mass * factor, self.ipos, self.inertia * factor, self.iquat)

    def with_point_mass(self, mass: float, position: np.ndarray) -> BodyInertia:
        """This body plus a point mass (kg) at ``position`` (m, body frame): exact parallel-axis sum."""
        if mass <= 0:
            return self
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, self.iquat)
        R = R.reshape(3, 3)
        total = self.mass + mass
        com = (self.mass * self.ipos + mass * position) / total
        tensor = R @ np.diag(self.inertia) @ R.T + _shift(self.mass, self.ipos - com) + _shift(mass, position - com)
        moments, axes = np.linalg.eigh(tensor)
        if np.linalg.det(axes) < 0:
            axes[:, 0] *= -1
        iquat = np.empty(4)
        mujoco.mju_mat2Quat(iquat, axes.reshape(-1))
        return BodyInertia(total, com, moments, iquat)


def _shift(mass: float, r: np.ndarray) -> np.ndarray:
    """Inertia of a point mass at ``r`` about the origin (parallel-axis term)."""
    return mass * (float(r @ r) * np.eye(3) - np.outer(r, r))


# --- terrain -----------------------------------------------------------------------------------


def edit_ground(spec: mujoco.MjSpec, slope_deg: float, terrain_amplitude: float) -> None:
    """Shape the ground of ``spec`` before compiling: a ``terrain`` heightfield (flat until
    :func:`sample_terrain` fills it) when ``terrain_amplitude > 0``, then every worldbody geom
    tilted uphill along +x by ``slope_deg`` (static geoms are placed once, at compile time)."""
    if terrain_amplitude > 0:
        add_terrain(spec, terrain_amplitude)
    if slope_deg:
        tilt = rotation_y_quat(-math.radians(slope_deg))
        for geom in spec.worldbody.geoms:
            geom.quat = quat_multiply(tilt, np.asarray(geom.quat, dtype=np.float64))


def add_terrain(spec: mujoco.MjSpec, amplitude: float) -> None:
    """Add a ``terrain`` heightfield geom (all zero heights) to ``spec``."""
    n = round(TERRAIN_SIZE / TERRAIN_CELL) + 1
    size = [TERRAIN_SIZE / 2, TERRAIN_SIZE / 2, amplitude, 0.05]
    spec.add_hfield(name="terrain", size=size, nrow=n, ncol=n, userdata=[0.0] * (n * n))
    spec.worldbody.add_geom(
        name="terrain",
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname="terrain",
        pos=[0.0, 0.0, -amplitude / 2],
        rgba=[0.35, 0.4, 0.45, 1.0],
    )


def sample_terrain(rng: np.random.Generator, nrow: int, ncol: int) -> np.ndarray:
    """Smooth random heights in ``[0, 1]``, ``(nrow, ncol)``: white noise, Gaussian-smoothed, rescaled."""
    noise = rng.standard_normal((nrow, ncol))
    sigma = TERRAIN_SMOOTHING / TERRAIN_CELL
    x = np.arange(-3 * math.ceil(sigma), 3 * math.ceil(sigma) + 1)
    kernel = np.exp(-0.5 * (x / sigma) ** 2)
    kernel /= kernel.sum()

    def smooth(a: np.ndarray) -> np.ndarray:
        return np.convolve(np.pad(a, len(x) // 2, mode="wrap"), kernel, mode="valid")

    field = np.apply_along_axis(smooth, 0, np.apply_along_axis(smooth, 1, noise))
    field -= field.min()
    return field / max(field.max(), 1e-12)


# --- IMU ---------------------------------------------------------------------------------------


class ImuModel:
    """Faults on the IMU readings: white noise, a random-walk orientation bias, and latency.

    ``read(quat, gyro)`` returns the (possibly delayed, noisy) orientation quaternion and gyro.
    Latency here is a whole number of control steps (the env reads the sensors part-way through
    a step for the rest). Idle (all zero) it passes readings through.
    """

    def __init__(self, noise: float, gyro_noise: float, bias_drift: float, latency_steps: int, dt: float) -> None:
        self.noise, self.gyro_noise, self.bias_drift, self.dt = noise, gyro_noise, bias_drift, dt
        self._rng = np.random.default_rng(0)
        self._bias = np.zeros(3)
        self.set_latency_steps(latency_steps)

    def set_latency_steps(self, steps: int) -> None:
        self.latency_steps = steps
        self.idle = self.noise == 0 and self.gyro_noise == 0 and self.bias_drift == 0 and steps == 0
        self._buffer: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=steps + 1)

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._bias = np.zeros(3)
        self._buffer = deque(maxlen=self.latency_steps + 1)

    def read(self, quat: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.idle:
            return quat, gyro
        q, w = quat.copy(), gyro.copy()
        if self.bias_drift > 0:
            self._bias += self._rng.normal(0.0, self.bias_drift * math.sqrt(self.dt), size=3)
        tilt = self._bias + (self._rng.normal(0.0, self.noise, size=3) if self.noise > 0 else 0.0)
        if np.any(tilt):
            q = quat_multiply(q, rotvec_to_quat(tilt))
        if self.gyro_noise > 0:
            w = w + self._rng.normal(0.0, self.gyro_noise, size=3)
        self._buffer.append((q, w))
        return self._buffer[0]
