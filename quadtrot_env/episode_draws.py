"""What a scenario draws per episode: the push schedule, the trunk's mass properties (with a
payload), the terrain heights, and the :class:`Episode` that holds one robot's draws.

Terrain: a ``terrain`` heightfield of side :data:`TERRAIN_SIZE`, whose heights (0 to 1, scaled by
the amplitude) sit on a geom lowered by half the amplitude, so the terrain's mean height is the
flat ground's; :class:`Terrain` holds that convention for the geom and for
:meth:`~quadtrot_env.world.World.ground_height`. The order of the draws at a reset is
:meth:`~quadtrot_env.world.World.new_episode`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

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

    @staticmethod
    def count(force: float, interval: float, t0: float, t_end: float) -> int:
        """Pushes in an episode: one per whole ``interval`` between ``t0`` and ``t_end`` (0 without force)."""
        return max(math.floor((t_end - t0) / interval), 0) if force > 0 else 0

    @classmethod
    def empty(cls) -> PushSchedule:
        return cls(starts=np.zeros(0), forces=np.zeros((0, 3)), duration=0.0)

    @classmethod
    def sample(
        cls,
        rng: np.random.Generator,
        force: float,
        duration: float,
        interval: float,
        t0: float,
        t_end: float,
        force_min: float | None = None,
    ) -> PushSchedule:
        """``force`` (N) in every push, or a magnitude drawn uniformly in ``[force_min, force]`` per
        push (drawn after the times and directions, so that ``None`` leaves the stream as it was)."""
        k = cls.count(force, interval, t0, t_end)
        starts = t0 + interval * np.arange(k) + rng.uniform(0.0, interval - duration, size=k)
        angle = rng.uniform(0.0, 2 * math.pi, size=k)
        magnitude = force if force_min is None else rng.uniform(force_min, force, size=k)[:, None]
        forces = magnitude * np.stack([np.cos(angle), np.sin(angle), np.zeros(k)], axis=-1)
        return cls(starts=starts, forces=forces, duration=duration)

    def force_at(self, t: float) -> np.ndarray | None:
        """Force (N) acting at time ``t``, or ``None`` between pushes (the step kernel's
        :func:`~quadtrot_env.step_math.apply_pushes` is the compiled form of this)."""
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
    def of(cls, model: Any, body: int) -> BodyInertia:
        return cls(
            float(model.body_mass[body]),
            model.body_ipos[body].copy(),
            model.body_inertia[body].copy(),
            model.body_iquat[body].copy(),
        )

    def write(self, fields: Any, body: int) -> None:
        """Write into ``fields``: an MjModel, or one simulation's fields of a batch."""
        fields.body_mass[body] = self.mass
        fields.body_ipos[body] = self.ipos
        fields.body_inertia[body] = self.inertia
        fields.body_iquat[body] = self.iquat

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


@dataclass(frozen=True)
class Terrain:
    """A seeded, smooth heightfield of peak-to-peak ``amplitude`` (m), centred on the start.

    Heights are stored in ``[0, 1]`` and scaled by ``amplitude``; the geom sits at
    :attr:`base_z` ``= -amplitude/2``, so the ground height at a point is
    ``base_z + amplitude·h`` (mean about 0, the flat ground's level).
    """

    amplitude: float

    @property
    def base_z(self) -> float:
        """Height (m) of the heightfield geom: heights 0 lie here."""
        return -self.amplitude / 2

    @property
    def samples(self) -> int:
        """Heights per side."""
        return round(TERRAIN_SIZE / TERRAIN_CELL) + 1

    def add_to(self, spec: mujoco.MjSpec) -> None:
        """Add the ``terrain`` heightfield (all heights 0 until :meth:`sample` fills it) and its geom."""
        n = self.samples
        size = [TERRAIN_SIZE / 2, TERRAIN_SIZE / 2, self.amplitude, 0.05]
        spec.add_hfield(name="terrain", size=size, nrow=n, ncol=n, userdata=[0.0] * (n * n))
        spec.worldbody.add_geom(
            name="terrain",
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname="terrain",
            pos=[0.0, 0.0, self.base_z],
            rgba=[0.35, 0.4, 0.45, 1.0],
        )

    @staticmethod
    def sample(rng: np.random.Generator, nrow: int, ncol: int) -> np.ndarray:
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

    @staticmethod
    def heights_at(grid: np.ndarray, half_size: tuple[float, float], xy: np.ndarray) -> np.ndarray:
        """The stored heights (0 to 1) of ``grid (nrow, ncol)`` nearest to world points ``(k, 2)``;
        the ground is ``base_z + amplitude·h`` there (:meth:`~quadtrot_env.world.World.ground_height`)."""
        rx, ry = half_size
        n, k = grid.shape
        col = np.clip(np.round((xy[:, 0] + rx) / (2 * rx) * (k - 1)).astype(int), 0, k - 1)
        row = np.clip(np.round((xy[:, 1] + ry) / (2 * ry) * (n - 1)).astype(int), 0, n - 1)
        return grid[row, col]


def sample_terrain(rng: np.random.Generator, nrow: int, ncol: int) -> np.ndarray:
    """:meth:`Terrain.sample` (heights in ``[0, 1]``)."""
    return Terrain.sample(rng, nrow, ncol)


def draw(rng: np.random.Generator, bounds: tuple[float, float] | None, default: float) -> float:
    """A uniform draw in ``bounds``, or ``default`` for a knob that is not randomised."""
    return float(rng.uniform(*bounds)) if bounds is not None else default


def happens(rng: np.random.Generator, probability: float) -> bool:
    """Whether an episode gets a scenario part it has with ``probability``; draws only below 1, so
    an episode whose parts always happen draws what it did before these knobs existed."""
    return probability >= 1.0 or bool(rng.uniform() < probability)


@dataclass(frozen=True)
class Episode:
    """One robot's episode, drawn at reset (fields in draw order; ``None``: not drawn, as built)."""

    body: BodyInertia | None  # trunk mass properties with the payload
    friction: float | None  # foot-ground sliding friction
    actuator_kp: float | None  # actuator stiffness (N·m/rad)
    imu_latency: float | None  # s; None keeps the config's
    terrain: np.ndarray | None  # heights (nrow, ncol) in [0, 1]
    joint_noise: np.ndarray  # (12,) start joint angles (rad)
    pushes: PushSchedule
