"""Failure frontiers (:mod:`quadtrot_env.benchmark.frontier`, run by ``benchmarks/bench_frontier.py``):
the bisection on synthetic pass/fail functions and the tracking measure on hand-made numbers; the
script's run folder and resume, on a tiny run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks import bench_frontier
from quadtrot_env.benchmark import episodes
from quadtrot_env.benchmark import frontier as bf
from quadtrot_env.config import FIELD_BOUNDS, QuadTrotConfig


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


def test_axes_follow_the_config_bounds() -> None:
    axes = bf.axes()
    assert set(axes) == {
        "push", "slope_up", "slope_down", "terrain", "friction", "speed", "yaw_rate", "imu_latency", "payload"
    }  # fmt: skip
    assert axes["speed"].hardest == FIELD_BOUNDS["forward_speed"].high
    assert axes["yaw_rate"].hardest == FIELD_BOUNDS["yaw_rate"].high
    assert axes["push"].env_kwargs(0.5)["push_force"] == pytest.approx(0.5 * bf.MAX_PUSH_IMPULSE / bf.PUSH_DURATION)
    assert axes["slope_down"].env_kwargs(1.0)["slope_deg"] == -bf.MAX_SLOPE
    assert axes["friction"].env_kwargs(1.0)["friction"] == (bf.MIN_FRICTION, bf.MIN_FRICTION)
    assert axes["friction"].level(0.0) == bf.NOMINAL_FRICTION
    for axis in axes.values():  # every level is a valid config
        for fraction in (0.0, 0.5, 1.0):
            QuadTrotConfig.from_kwargs(**{"forward_speed": bf.BASE_SPEED, **axis.env_kwargs(fraction)})


def test_the_run_folder_is_a_run_artifact_kept_out_of_the_results(tmp_path) -> None:
    default = bench_frontier.parse_args([]).run
    assert default == bench_frontier.RUN_FOLDER and default.parts[-2:] == ("runs", "frontier")
    assert bench_frontier.RESULTS.resolve() not in default.resolve().parents
    assert bench_frontier.parse_args(["--out", str(tmp_path)]).run == tmp_path / bench_frontier.RUN_NAME
    chosen = tmp_path / "elsewhere"
    assert bench_frontier.parse_args(["--run", str(chosen)]).run == chosen


def test_a_resumed_run_reads_its_levels_back_and_runs_none_again(tmp_path, monkeypatch) -> None:
    """A smoke run (2 seeds, 3 s episodes) of the open loop's push axis as batches of the runner,
    then ``--resume`` of it: the same frontiers from the run folder, not one episode run again."""
    argv = ["--quick", "--policies", "open_loop", "--axes", "push", "--out", str(tmp_path / "out")]
    argv += ["--run", str(tmp_path / "run")]
    first = bench_frontier.main(argv)
    row = first["frontiers"]["open_loop"]["push"]
    assert row["status"] in ("nominal_fails", "all_pass", "bracketed") and row["levels"][0]["fraction"] == 0.0
    assert {"survival", "pass_fraction", "mean_speed_mps"} <= set(row["levels"][0])
    assert (tmp_path / "out" / "frontier.md").exists() and (tmp_path / "out" / "frontier.png").exists()
    ran: list[str] = []
    monkeypatch.setattr(episodes, "run_batch", lambda todo: ran.append(todo[0].key) or [])
    again = bench_frontier.main([*argv, "--resume"])
    assert again["frontiers"] == first["frontiers"] and not ran
    with pytest.raises(ValueError, match="holds a run already"):
        bench_frontier.main(argv)
