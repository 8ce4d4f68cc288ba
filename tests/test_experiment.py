"""The main job, ``quadtrot paper``: every file it promises, and the paper's floors on one seed."""

from __future__ import annotations

import json

import pytest

from quadtrot_env.cli import main

pytestmark = pytest.mark.slow  # the whole experiment with its video: about a minute and a half

STRAIGHTNESS = ("pi sideways drift <= 2 cm", "pi yaw change from 1 s <= 0.67 deg")
"""The paper's Fig. 21 and Fig. 20 floors (issue 12, item 4)."""


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--seeds", "1", "--out", str(out)]) == 0
    return out, json.loads((out / "metrics.json").read_text())


def test_paper_writes_plots_video_metrics_and_report(paper_run):
    out, metrics = paper_run
    for name in ("metrics.json", "report.md", "walk_pi.mp4", "fig_foot_heights.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    listed = [p.rsplit("/", 1)[-1] for p in metrics["files"]]
    assert all((out / name).is_file() for name in listed) and len(listed) >= 8
    assert set(metrics["summary"]) == {"pi", "paper_pi", "open_loop"} and metrics["seeds"] == [0]
    report = (out / "report.md").read_text()
    assert "max abs roll" in report and "paper" in report


def test_paper_floors_hold_and_are_reported_with_their_values(paper_run):
    _, metrics = paper_run
    floors = metrics["floors"]
    assert set(STRAIGHTNESS) <= set(floors) and len(floors) > len(STRAIGHTNESS)
    unmet = {k: f for k, f in floors.items() if not f["met"]}
    assert not unmet, unmet
    pi = metrics["summary"]["pi"]
    assert pi["max_abs_roll_deg"]["max"] <= 0.4 and pi["max_abs_pitch_deg"]["max"] <= 1.0
    assert floors["open-loop roll >= 2x pi"]["value"] == pytest.approx(
        metrics["summary"]["open_loop"]["max_abs_roll_deg"]["min"] / pi["max_abs_roll_deg"]["max"]
    )
