"""The paper's experiment (SPEC §7): the trot with and without PI attitude control.

Writes into one folder: roll / pitch / yaw comparison plots (paper Figs. 18-20), the body-centre
path (Fig. 21), the kinematics and foot-trajectory figures (Figs. 9-13), an MP4 of the controlled
walk rendered by MuJoCo, ``metrics.json`` and ``report.md`` with our numbers beside the paper's.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from tqdm.auto import tqdm

from quadtrot_env import ENV_ID, figures
from quadtrot_env.evaluation import Policy, Trajectory, episode_metrics, run_episode

PAPER_RESULTS = {
    "controlled_roll_bound_deg": 0.4,
    "controlled_pitch_bound_deg": 1.0,
    "uncontrolled_extra_roll_deg": 7.373,
    "uncontrolled_extra_pitch_deg": 3.231,
    "uncontrolled_extra_yaw_deg": 0.6731,
}
"""Numbers the paper reports (SPEC §7), printed beside ours in the report."""

VIDEO_FPS = 25
VIDEO_SIZE = (640, 360)

PolicyFactory = Callable[[gym.Env], Policy]


def policy_factories() -> dict[str, PolicyFactory]:
    """The experiment's policies, by report name: the reference PI (the paper's loop plus what a
    real trot needs), the paper's plain PI on the same trot, and the open-loop trot."""
    from controllers import OpenLoopTrot, PIAttitudeController, PIConfig

    return {
        "pi": PIAttitudeController,
        "paper_pi": lambda env: PIAttitudeController(env, PIConfig.paper()),
        "open_loop": OpenLoopTrot,
    }


POLICY_LABELS = {"pi": "PI reference", "paper_pi": "paper's plain PI", "open_loop": "open loop"}


def evaluate(
    factory: PolicyFactory, seeds: Sequence[int], env_kwargs: dict[str, Any] | None = None, desc: str = ""
) -> tuple[list[dict[str, float]], Trajectory]:
    """Run one episode per seed; returns per-seed metrics and the first seed's trajectory."""
    env = gym.make(ENV_ID, **(env_kwargs or {}))
    policy = factory(env)
    metrics, first = [], None
    for seed in tqdm(seeds, desc=desc or "episodes", unit="ep", leave=False):
        traj = run_episode(env, policy, seed)
        first = first or traj
        metrics.append(episode_metrics(traj))
    env.close()
    assert first is not None
    return metrics, first


def summarize(per_seed: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Mean, std, min and max over seeds of every metric."""
    keys = per_seed[0].keys()
    return {
        k: {
            "mean": float(np.mean([m[k] for m in per_seed])),
            "std": float(np.std([m[k] for m in per_seed])),
            "min": float(np.min([m[k] for m in per_seed])),
            "max": float(np.max([m[k] for m in per_seed])),
        }
        for k in keys
    }


def plot_attitude(trajs: dict[str, Trajectory], out_dir: Path) -> list[Path]:
    """Figs. 18-20: roll, pitch and yaw with vs without attitude control."""
    paths = []
    for k, (name, fig_no) in enumerate((("roll", 18), ("pitch", 19), ("yaw", 20))):
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for label, traj in trajs.items():
            ax.plot(traj.time, traj.rpy[:, k], label=POLICY_LABELS.get(label, label))
        ax.axvline(1.0, color="0.6", ls=":", lw=1)
        ax.set(
            xlabel="t (s)",
            ylabel=f"{name} (deg)",
            title=f"Fig. {fig_no}: body {name}, with vs without attitude control",
        )
        ax.legend()
        paths.append(figures.save_figure(fig, out_dir / f"fig{fig_no}_{name}.png"))
    return paths


def plot_body_path(trajs: dict[str, Trajectory], out_dir: Path) -> Path:
    """Fig. 21: body-centre x, y, z (world frame, relative to the start in x and y)."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for label, traj in trajs.items():
        rel = traj.base_pos - np.array([*traj.base_pos[0, :2], 0.0])
        for k, axis in enumerate("xyz"):
            axes[k].plot(traj.time, rel[:, k], label=POLICY_LABELS.get(label, label))
            axes[k].set(ylabel=f"{axis} (m)")
    axes[0].set_title("Fig. 21: body-centre path")
    axes[-1].set(xlabel="t (s)")
    axes[0].legend()
    return figures.save_figure(fig, out_dir / "fig21_body_path.png")


def plot_foot_heights(trajs: dict[str, Trajectory], out_dir: Path) -> Path:
    """Foot-centre heights (world z) of every foot, one panel per policy, with contacts shaded."""
    from quadtrot_env import constants as C

    fig, axes = plt.subplots(len(trajs), 1, figsize=(8, 2.4 * len(trajs)), sharex=True, squeeze=False)
    for ax, (label, traj) in zip(axes[:, 0], trajs.items(), strict=True):
        for i, leg in enumerate(C.LEG_NAMES):
            (line,) = ax.plot(traj.time, traj.foot_pos[:, i, 2] * 1000, lw=1, label=leg)
            down = np.where(traj.foot_contact[:, i], -4.0 - 3.0 * i, np.nan)
            ax.plot(traj.time, down, lw=3, color=line.get_color())
        ax.set(ylabel="foot z (mm)", title=f"{POLICY_LABELS.get(label, label)}: foot heights (bars: in contact)")
        ax.axvline(1.0, color="0.6", ls=":", lw=1)
    axes[0, 0].legend(ncol=4, fontsize=8)
    axes[-1, 0].set(xlabel="t (s)")
    return figures.save_figure(fig, out_dir / "fig_foot_heights.png")


def record_video(
    factory: PolicyFactory, seed: int, path: Path, env_kwargs: dict[str, Any] | None = None, gif: bool = False
) -> Path:
    """Render one episode with MuJoCo's offscreen renderer and write it as MP4 (or, smaller and
    at half the size and frame rate, as a looping GIF that a README shows inline)."""
    import imageio.v2 as imageio

    width, height = (VIDEO_SIZE[0] // 2, VIDEO_SIZE[1] // 2) if gif else VIDEO_SIZE
    env = gym.make(ENV_ID, render_mode="rgb_array", width=width, height=height, **(env_kwargs or {}))
    policy = factory(env)
    fps = VIDEO_FPS / 2 if gif else VIDEO_FPS
    every = max(1, round(1.0 / (fps * env.unwrapped.dt)))
    obs, _ = env.reset(seed=seed)
    state, start = None, np.ones(1, dtype=bool)
    steps = env.spec.max_episode_steps or 900
    options = {"duration": 1000 / fps, "loop": 0} if gif else {"fps": fps, "macro_block_size": 8}
    with imageio.get_writer(path, **options) as writer:
        for i in tqdm(range(steps), desc="video", unit="step", leave=False):
            action, state = policy.predict(obs, state=state, episode_start=start)
            start = np.zeros(1, dtype=bool)
            obs, _, terminated, truncated, _ = env.step(action)
            if i % every == 0:
                writer.append_data(env.render())
            if terminated or truncated:
                break
    env.close()
    return path


def _fmt(s: dict[str, float], unit: str = "", digits: int = 3) -> str:
    return f"{s['mean']:.{digits}f} ± {s['std']:.{digits}f}{unit} (max {s['max']:.{digits}f})"


GAIT_ROWS = (
    ("min_swing_lift_mm", "lowest swing lift above stance (mm)", 0),
    ("min_duty", "contact duty, lowest foot", 2),
    ("max_duty", "contact duty, highest foot", 2),
    ("diagonal_agreement", "diagonal pairs in the same contact state", 2),
    ("stance_slip_median_mps", "median stance-foot slip (m/s)", 3),
    ("swing_load_fraction", "largest mean swing-foot load / weight", 3),
)
ATTITUDE_ROWS = (
    "max_abs_roll_deg",
    "max_abs_pitch_deg",
    "rms_roll_deg",
    "rms_pitch_deg",
    "max_abs_yaw_deg",
    "max_yaw_change_deg",
    "heading_drift_deg",
    "forward_distance_m",
    "lateral_drift_m",
    "max_sideways_m",
    "start_line_offset_m",
    "lateral_sway_m",
    "height_mean_m",
    "height_std_m",
    "fell",
)


def write_report(out_dir: Path, results: dict[str, Any]) -> Path:
    """``report.md``: our measured numbers beside the paper's."""
    summary = results["summary"]
    pi, _ol = summary["pi"], summary["open_loop"]
    extra = results["uncontrolled_minus_controlled_deg"]
    n = results["n_seeds"]
    names = list(summary)
    header = "| metric | " + " | ".join(POLICY_LABELS.get(k, k) for k in names) + " |"
    rule = "|---" * (len(names) + 1) + "|"
    lines = [
        "# QuadTrot-v0: the paper's experiment",
        "",
        f"ANYmal C (quadtrot's MJCF), {n} seeds ({results['seeds'][0]}…{results['seeds'][-1]}), 9 s: 1 s stand-up, then the "
        "trot with T0 = 2 s, h = 40 mm, s = 100 mm (v0 = 0.1 m/s), with a load-transfer window of "
        f"{results['handover_s']:.2f} s at each switch of the diagonal pairs. Attitude figures are measured from the "
        "simulator state after the first half cycle of trot (t ≥ 2 s); the gait over the whole gait cycles after it, "
        "from MuJoCo's contacts. Produced by `quadtrot paper`.",
        "",
        "## Beside the paper",
        "",
        "| quantity | paper | quadtrot (mean ± std over seeds, max) |",
        "|---|---|---|",
        f"| with control: max abs roll | within ±{PAPER_RESULTS['controlled_roll_bound_deg']}° | {_fmt(pi['max_abs_roll_deg'], '°')} |",
        f"| with control: max abs pitch | within ±{PAPER_RESULTS['controlled_pitch_bound_deg']}° | {_fmt(pi['max_abs_pitch_deg'], '°')} |",
        f"| without − with control: max abs roll | {PAPER_RESULTS['uncontrolled_extra_roll_deg']}° | {extra['roll']:.3f}° |",
        f"| without − with control: max abs pitch | {PAPER_RESULTS['uncontrolled_extra_pitch_deg']}° | {extra['pitch']:.3f}° |",
        f"| without − with control: max abs yaw | {PAPER_RESULTS['uncontrolled_extra_yaw_deg']}° | {extra['yaw']:.3f}° |",
        "",
        "The paper's yaw row compares its uncontrolled run with its controlled one, which does not steer; ours "
        "steers (the heading loop), so the row reads the heading loop's effect, not the attitude loop's. The open "
        "loop here also drags its hind feet (see the gait table), which props the body up: an uncontrolled trot "
        "that does not drag tips further.",
        "",
        "## The gait (what the feet do)",
        "",
        header,
        rule,
    ]
    for key, label, digits in GAIT_ROWS:
        lines.append(f"| {label} | " + " | ".join(_fmt(summary[k][key], digits=digits) for k in names) + " |")
    lines += [
        "",
        "Lift = the foot centre's peak height in each planned swing above its median height in contact (the loaded "
        "rubber foot sinks about 19 mm); duty = fraction of time in contact; slip = horizontal speed of feet in "
        "contact; swing load = mean normal force on a foot while the plan has it in the air.",
        "",
        "## Attitude and path",
        "",
        header,
        rule,
    ]
    for key in ATTITUDE_ROWS:
        lines.append(f"| {key} | " + " | ".join(_fmt(summary[k][key]) for k in names) + " |")
    lines += [
        "",
        "Definitions: heading drift = |mean heading error over the last gait cycle|; max yaw change = max |yaw(t) − "
        "yaw(1 s)| for t ≥ 2 s; lateral drift = final sideways displacement along the reset heading; max sideways = "
        "how far the gait-cycle average of the lateral position strays after t = 2 s (drift); start line offset = "
        "how far that average strays, from the first step on, from the start line (the line through the position at "
        "t = 1 s along the heading then); lateral sway = half the peak-to-peak of the deliberate weave about that average (the body keeps its centre of mass over each "
        "support diagonal); forward distance over the 8 s of trot.",
        "",
        "## Floors (worst seed)",
        "",
        "| floor | value | met |",
        "|---|---|---|",
        *[f"| {k} | {v['value']:.3f} | {'yes' if v['met'] else 'NO'} |" for k, v in results["floors"].items()],
        "",
        "## Controller",
        "",
        f"PI: `{results['pi_config']}`; actuators: stiffness {results['env_config']['actuator_kp']} N·m/rad, "
        f"damping {results['env_config']['actuator_kv']} N·m·s/rad, limit {results['env_config']['torque_limit']} N·m, "
        f"control at {1 / results['dt']:.0f} Hz. See `controllers/pi_attitude.py` for what each addition to the "
        "paper's loop does and why. Without the heading loop the heading error's max over the run is "
        f"{results['heading_off']['max_abs_yaw_deg']['mean']:.3f}° and its last-cycle mean "
        f"{results['heading_off']['heading_drift_deg']['mean']:.3f}° (with it: {pi['max_abs_yaw_deg']['mean']:.3f}° "
        f"and {pi['heading_drift_deg']['mean']:.3f}°).",
        "",
        "## Files",
        "",
        *[f"- `{Path(f).name}`" for f in results["files"]],
        "",
        f"Machine: {platform.platform()}, Python {platform.python_version()}.",
    ]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


FLOORS = {
    "pi max abs roll <= 0.4 deg": ("pi", "max_abs_roll_deg", "max", lambda v: v <= 0.4),
    "pi max abs pitch <= 1.0 deg": ("pi", "max_abs_pitch_deg", "max", lambda v: v <= 1.0),
    "pi forward distance >= 0.72 m (0.8 m - 10 %)": ("pi", "forward_distance_m", "min", lambda v: v >= 0.72),
    "pi forward distance <= 0.88 m (0.8 m + 10 %)": ("pi", "forward_distance_m", "max", lambda v: v <= 0.88),
    "no fall (pi)": ("pi", "fell", "max", lambda v: v == 0),
    "pi every swing lifts >= 30 mm": ("pi", "min_swing_lift_mm", "min", lambda v: v >= 30.0),
    "pi contact duty >= 0.40 (every foot)": ("pi", "min_duty", "min", lambda v: v >= 0.40),
    "pi contact duty <= 0.65 (every foot)": ("pi", "max_duty", "max", lambda v: v <= 0.65),
    "pi diagonal pairs agree >= 75 %": ("pi", "diagonal_agreement", "min", lambda v: v >= 0.75),
    "pi median stance slip <= 2 cm/s": ("pi", "stance_slip_median_mps", "max", lambda v: v <= 0.02),
    "pi yaw change from 1 s <= 0.67 deg": ("pi", "max_yaw_change_deg", "max", lambda v: v <= 0.67),
    "pi sideways drift <= 2 cm": ("pi", "max_sideways_m", "max", lambda v: v <= 0.02),
    "pi heading drift <= 0.67 deg": ("pi", "heading_drift_deg", "max", lambda v: v <= 0.67),
    "no fall (open loop)": ("open_loop", "fell", "max", lambda v: v == 0),
}
"""The floors on the default flat experiment, each checked on its worst seed."""


def check_floors(summary: dict[str, dict[str, dict[str, float]]]) -> dict[str, dict[str, Any]]:
    """Each floor with its worst-seed value and whether it holds; plus open loop ≥ 2× PI's excursions."""
    out = {}
    for name, (policy, key, worst, ok) in FLOORS.items():
        value = summary[policy][key][worst]
        out[name] = {"value": value, "met": bool(ok(value))}
    for axis in ("roll", "pitch"):
        key = f"max_abs_{axis}_deg"
        ratio = summary["open_loop"][key]["min"] / summary["pi"][key]["max"]
        out[f"open-loop {axis} >= 2x pi"] = {"value": ratio, "met": bool(ratio >= 2.0)}
    return out


def run_paper_experiment(out_dir: str | Path, seeds: Sequence[int] = (0, 1, 2), video: bool = True) -> dict[str, Any]:
    """Run the whole experiment; returns what ``metrics.json`` holds."""
    from controllers import PIAttitudeController, PIConfig

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    factories = policy_factories()
    per_seed, trajs = {}, {}
    for name, factory in tqdm(factories.items(), desc="paper experiment", unit="policy"):
        per_seed[name], trajs[name] = evaluate(factory, seeds, desc=name)
    no_heading, _ = evaluate(
        lambda e: PIAttitudeController(e, PIConfig(heading_control=False)), seeds, desc="pi without heading"
    )
    summary = {name: summarize(m) for name, m in per_seed.items()}
    files = [*plot_attitude(trajs, out), plot_body_path(trajs, out), plot_foot_heights(trajs, out)]
    files += [Path(f) for f in figures.write_all(out)["files"]]
    if video:
        files.append(record_video(factories["pi"], seeds[0], out / "walk_pi.mp4"))
    env = gym.make(ENV_ID)
    results: dict[str, Any] = {
        "env_id": ENV_ID,
        "seeds": list(seeds),
        "n_seeds": len(seeds),
        "dt": env.unwrapped.dt,
        "handover_s": env.unwrapped.gait.handover,
        "env_config": {k: v for k, v in vars(env.unwrapped.config).items() if k != "reward_scales"},
        "pi_config": vars(PIConfig()),
        "per_seed": per_seed,
        "summary": summary,
        "heading_off": summarize(no_heading),
        "uncontrolled_minus_controlled_deg": {
            axis: summary["open_loop"][f"max_abs_{axis}_deg"]["mean"] - summary["pi"][f"max_abs_{axis}_deg"]["mean"]
            for axis in ("roll", "pitch", "yaw")
        },
        "paper": PAPER_RESULTS,
        "floors": check_floors(summary),
        "files": [str(f) for f in files],
    }
    env.close()
    (out / "metrics.json").write_text(json.dumps(results, indent=2, default=str))
    results["files"].append(str(write_report(out, results)))
    results["files"].append(str(out / "metrics.json"))
    return results
