"""benchmarks/bench_frontier.py: the bisection on synthetic pass/fail functions and the tracking
measure on hand-made numbers (no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks import bench_frontier
from quadtrot_env.config import QuadTrotConfig

bf = bench_frontier


@pytest.mark.parametrize("edge", [0.05, 0.3, 0.5, 0.71, 0.999])
@pytest.mark.parametrize("tol", [0.25, 1 / 16, 0.01])
def test_bisection_finds_a_monotone_frontier_within_tol(edge: float, tol: float) -> None:
    result = bf.bisect_frontier(lambda x: x <= edge, tol)
    assert result.status == "bracketed"
    assert result.frontier <= edge  # the frontier always passes
    assert edge - result.frontier <= tol
    assert result.tried[:2] == (0.0, 1.0)
    # halving [0, 1] to tol takes ceil(log2(1 / tol)) steps after the two ends
    assert len(result.tried) == 2 + math.ceil(math.log2(1 / tol) - 1e-12)


def test_bisection_nominal_fails_tries_nothing_else() -> None:
    calls: list[float] = []

    def fails(x: float) -> bool:
        calls.append(x)
        return False

    result = bf.bisect_frontier(fails, 0.1)
    assert (result.frontier, result.status, result.tried) == (0.0, "nominal_fails", (0.0,))
    assert calls == [0.0]


def test_bisection_everything_passes_stops_at_the_hardest_level() -> None:
    result = bf.bisect_frontier(lambda x: True, 0.1)
    assert (result.frontier, result.status, result.tried) == (1.0, "all_pass", (0.0, 1.0))


def test_bisection_only_nominal_passes() -> None:
    result = bf.bisect_frontier(lambda x: x == 0.0, 0.1)
    assert result.status == "bracketed"
    assert result.frontier == 0.0
    assert result.tried[2:] == (0.5, 0.25, 0.125, 0.0625)  # halving down to the tolerance


@pytest.mark.parametrize("tol", [0.0, -0.1, 1.5])
def test_bisection_rejects_bad_tolerances(tol: float) -> None:
    with pytest.raises(ValueError, match="tol"):
        bf.bisect_frontier(lambda x: True, tol)


def test_speed_tracking_is_twenty_percent_of_the_command() -> None:
    assert bf.tracks(0.25, 0.0, 0.3, 0.0, check_yaw=False)  # 16.7 % slow
    assert bf.tracks(0.35, 0.0, 0.3, 0.0, check_yaw=False)  # 16.7 % fast
    assert not bf.tracks(0.23, 0.0, 0.3, 0.0, check_yaw=False)  # 23 % slow
    assert not bf.tracks(0.37, 0.0, 0.3, 0.0, check_yaw=False)  # 23 % fast
    assert not bf.tracks(-0.3, 0.0, 0.3, 0.0, check_yaw=False)  # sliding back
    assert not bf.tracks(float("nan"), 0.0, 0.3, 0.0, check_yaw=False)


def test_yaw_tracking_only_on_the_yaw_axis_and_with_a_floor_at_zero() -> None:
    assert bf.tracks(0.3, 0.0, 0.3, 0.5, check_yaw=False)  # yaw ignored off the yaw axis
    assert not bf.tracks(0.3, 0.0, 0.3, 0.5, check_yaw=True)
    assert bf.tracks(0.3, 0.45, 0.3, 0.5, check_yaw=True)  # 10 % short
    assert not bf.tracks(0.3, 0.35, 0.3, 0.5, check_yaw=True)  # 30 % short
    assert not bf.tracks(0.2, 0.5, 0.3, 0.5, check_yaw=True)  # turns but too slow
    assert bf.tracks(0.3, 0.015, 0.3, 0.0, check_yaw=True)  # zero command: absolute floor
    assert not bf.tracks(0.3, 0.03, 0.3, 0.0, check_yaw=True)
    assert bf.within(0.01, 0.0, bf.SPEED_FLOOR) and not bf.within(0.03, 0.0, bf.SPEED_FLOOR)


def test_mean_yaw_rate_from_the_heading_error_across_the_wrap() -> None:
    t = np.linspace(1.0, 9.0, 801)
    # commanded 0.2 rad/s, the robot turns at 0.25: the error grows 0.05 rad/s and wraps past 180°
    error = np.degrees((0.05 * (t - 1.0) + 3.0 + np.pi) % (2 * np.pi) - np.pi)
    assert np.ptp(error) > 300  # it does wrap
    assert bf.mean_yaw_rate(t, error, 0.2) == pytest.approx(0.25, abs=1e-9)
    assert math.isnan(bf.mean_yaw_rate(t[:1], error[:1], 0.2))


def test_progress_along_the_slope() -> None:
    assert bf.along_slope(0.3, 0.0) == pytest.approx(0.3)
    assert bf.along_slope(0.3, 60.0) == pytest.approx(0.6)
    assert bf.along_slope(0.3, -60.0) == pytest.approx(0.6)


def test_trot_means_ignore_the_stand_up_and_what_follows_a_fall() -> None:
    dt, stand = 0.1, 1.0
    times = np.arange(1, 31) * dt
    rows = []
    for k, t in enumerate(times):
        live = np.array([True, k < 20])  # robot 1's episode ends at step 19
        v = np.array([0.0 if t < stand else 0.3, 0.0 if t < stand else (0.2 if k < 20 else 9.0)])
        rows.append((live, np.full(2, t), v, np.zeros(2)))
    speed, yaw = bf._trot_means(rows, stand, 0.1, 0.0)
    assert speed == pytest.approx([0.3, 0.2])
    assert yaw == pytest.approx([0.1, 0.1])


def test_axes_follow_the_config_bounds() -> None:
    axes = bf.axes()
    assert set(axes) == {
        "push", "slope_up", "slope_down", "terrain", "friction", "speed", "yaw_rate", "imu_latency", "payload"
    }  # fmt: skip
    assert axes["speed"].hardest == bf.FIELD_BOUNDS["forward_speed"].high
    assert axes["yaw_rate"].hardest == bf.FIELD_BOUNDS["yaw_rate"].high
    assert axes["push"].env_kwargs(0.5)["push_force"] == pytest.approx(0.5 * bf.MAX_PUSH_IMPULSE / bf.PUSH_DURATION)
    assert axes["slope_down"].env_kwargs(1.0)["slope_deg"] == -bf.MAX_SLOPE
    assert axes["friction"].env_kwargs(1.0)["friction"] == (bf.MIN_FRICTION, bf.MIN_FRICTION)
    assert axes["friction"].level(0.0) == bf.NOMINAL_FRICTION
    for axis in axes.values():  # every level is a valid config
        for fraction in (0.0, 0.5, 1.0):
            QuadTrotConfig.from_kwargs(**{"forward_speed": bf.BASE_SPEED, **axis.env_kwargs(fraction)})


def test_the_checkpoint_is_a_run_artifact_kept_out_of_the_results(tmp_path) -> None:
    default = bf.parse_args([]).checkpoint
    assert default == bf.RUN_CHECKPOINT and default.parts[-3:] == ("runs", "frontier", "checkpoint.jsonl")
    assert bf.RESULTS.resolve() not in default.resolve().parents
    assert bf.parse_args(["--out", str(tmp_path)]).checkpoint == tmp_path / bf.CHECKPOINT_NAME
    assert bf.parse_args(["--quick"]).checkpoint.parent == bf.parse_args(["--quick"]).out
    chosen = tmp_path / "elsewhere" / "c.jsonl"
    assert bf.parse_args(["--checkpoint", str(chosen)]).checkpoint == chosen


def test_resume_skips_the_frontiers_already_in_the_checkpoint(tmp_path, monkeypatch) -> None:
    found: list[tuple[str, str]] = []

    def fake_frontier(spec, axis, settings, on_level, cache):
        found.append((spec.name, axis.name))
        return {"key": settings.key(spec.name, axis), "policy": spec.name, "axis": axis.name, "seconds": 1.0}

    monkeypatch.setattr(bf, "find_frontier", fake_frontier)
    monkeypatch.setattr(bf, "plot", lambda *args: None)
    monkeypatch.setattr(bf, "markdown", lambda *args: [])
    checkpoint = tmp_path / "runs" / "checkpoint.jsonl"
    argv = ["--policies", "open_loop", "--out", str(tmp_path / "out"), "--checkpoint", str(checkpoint)]
    bf.main([*argv, "--axes", "push"])
    assert found == [("open_loop", "push")] and len(bf.read_checkpoint(checkpoint)) == 1
    result = bf.main([*argv, "--axes", "push", "slope_up", "--resume"])
    assert found == [("open_loop", "push"), ("open_loop", "slope_up")]  # push came from the checkpoint
    assert set(result["frontiers"]["open_loop"]) == {"push", "slope_up"}
    assert [r["axis"] for r in bf.read_checkpoint(checkpoint)] == ["push", "slope_up"]
    assert not (tmp_path / "out" / bf.CHECKPOINT_NAME).exists()
    bf.main([*argv, "--axes", "push"])  # without --resume it runs again
    assert found[-1] == ("open_loop", "push")
