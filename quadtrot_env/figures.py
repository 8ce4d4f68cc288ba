"""The paper's kinematics and trajectory figures (Figs. 9-13), written as PNGs.

* Figs. 9-11: a planned foot path in the paper leg's base frame {0} against IK → FK of it, per axis.
* Fig. 12: one foot's x and z position and velocity over a gait cycle.
* Fig. 13: the foot path in the sagittal plane (x forward, z up).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from quadtrot_env.gait import TrotGait
from quadtrot_env.kinematics import PAPER_LEG, PaperLeg, geometric_ik, mdh_fk

PAPER_LEG_HEIGHT = 0.52
"""Distance (m) from the paper leg's base to the foot along its y0 axis in the walking posture."""

SAMPLES_PER_CYCLE = 400
FIGURE_DPI = 120


def save_figure(fig: plt.Figure, path: Path) -> Path:
    """Lay out, write as PNG and close ``fig``; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=FIGURE_DPI)
    plt.close(fig)
    return path


def paper_leg_path(gait: TrotGait, t: np.ndarray, leg_index: int = 0, height: float = PAPER_LEG_HEIGHT) -> np.ndarray:
    """A planned foot path in the paper leg's frame {0}, ``(len(t), 3)`` (m).

    With θ1 = 90° the leg hangs along +y0 and z0 points forward, so a body-frame offset
    ``(dx, dy, dz)`` maps to ``(dy, height - dz, dx)`` in {0}.
    """
    off = gait.offsets(t).position[:, leg_index]
    return np.stack([off[:, 1], height - off[:, 2], off[:, 0]], axis=-1)


def ik_check(gait: TrotGait, leg: PaperLeg = PAPER_LEG) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Plan → IK → FK over one cycle; returns ``(t, planned, reproduced, max_error_m)``."""
    t = np.linspace(0.0, gait.period, SAMPLES_PER_CYCLE)
    planned = paper_leg_path(gait, t)
    ik = geometric_ik(planned, leg, branch="elbow")
    reproduced = mdh_fk(ik.q, leg)[:, :3, 3]
    return t, planned, reproduced, float(np.max(np.linalg.norm(reproduced - planned, axis=-1)))


def write_ik_figures(gait: TrotGait, out_dir: Path) -> tuple[list[Path], float]:
    """Figs. 9-11: planned vs IK→FK foot path in x0, y0, z0. Returns the paths and the max error."""
    t, planned, reproduced, err = ik_check(gait)
    paths = []
    for k, (axis, fig_no) in enumerate(zip("xyz", (9, 10, 11), strict=True)):
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.plot(t, planned[:, k] * 1000, lw=3, alpha=0.5, label="planned")
        ax.plot(t, reproduced[:, k] * 1000, "k--", lw=1, label="IK → FK")
        ax.set(
            xlabel="t (s)",
            ylabel=f"{axis}0 (mm)",
            title=f"Fig. {fig_no}: foot {axis} in the leg frame (max error {err:.1e} m)",
        )
        ax.legend()
        paths.append(save_figure(fig, out_dir / f"fig{fig_no}_ik_check_{axis}.png"))
    return paths, err


def write_trajectory_figures(gait: TrotGait, out_dir: Path, leg_index: int = 0) -> list[Path]:
    """Figs. 12-13: foot x/z position and velocity over a cycle, and the foot path."""
    t = np.linspace(0.0, gait.period, SAMPLES_PER_CYCLE)
    plan = gait.offsets(t)
    pos, vel = plan.position[:, leg_index], plan.velocity[:, leg_index]
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for col, (k, name) in enumerate(((0, "x"), (2, "z"))):
        axes[0, col].plot(t, pos[:, k] * 1000)
        axes[0, col].set(ylabel=f"{name} (mm)", title=f"foot {name} position")
        axes[1, col].plot(t, vel[:, k] * 1000)
        axes[1, col].set(xlabel="t (s)", ylabel=f"v{name} (mm/s)", title=f"foot {name} velocity")
    fig.suptitle(
        f"Fig. 12: quintic swing / linear stance (T0={gait.period} s, h={gait.step_height * 1000:.0f} mm, s={gait.step_length * 1000:.0f} mm)"
    )
    p12 = save_figure(fig, out_dir / "fig12_foot_position_velocity.png")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(pos[:, 0] * 1000, pos[:, 2] * 1000)
    ax.set(xlabel="x (mm, body frame)", ylabel="z (mm)", title="Fig. 13: foot path over one cycle", aspect="equal")
    p13 = save_figure(fig, out_dir / "fig13_foot_path.png")
    return [p12, p13]


def write_all(out_dir: str | Path, gait: TrotGait | None = None) -> dict[str, object]:
    """Write Figs. 9-13 into ``out_dir``; returns the file list and the IK check's max error."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    gait = gait or TrotGait()
    ik_paths, err = write_ik_figures(gait, out)
    return {"files": [str(p) for p in ik_paths + write_trajectory_figures(gait, out)], "ik_check_max_error_m": err}
