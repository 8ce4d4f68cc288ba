"""``benchmarks.joystick_floors``: the floor checks on synthetic statistics with known answers, the
held-command and push-level episodes it runs, and one tiny run end to end (seconds)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks import joystick_floors as jf
from quadtrot_env.benchmark import policies, runner
from quadtrot_env.benchmark.suites import COMMANDS, FrontierSpec, suite


def _run(flat: float, hard: float, tilt: float, falls: int) -> dict:
    return {
        "raw_per_task": {"flat": flat, "hard": hard},
        "rms_tilt_deg_per_task": {"flat": tilt, "hard": tilt},
        "falls": falls,
        "episodes": 20,
    }


def _statistics() -> dict:
    fp = _run(0.20, 0.25, 1.0, 1) | {"scores": [1.0]}
    runs = [_run(0.17, 0.22, 1.08, 2), _run(0.15, 0.19, 1.05, 0)]  # seed_2 the better
    rl = {"scores": [1.1, 1.3], "per_run": runs}
    return {
        "tasks": ["flat", "hard"],
        "held_out_seeds": [9000, 9009],
        "methods": {"foot-placement": fp | {"per_run": [fp]}, "m": rl},
        "methods_from": {"m": ["seed_1", "seed_2"]},
    }


def test_the_best_agent_is_the_seed_with_the_highest_score():
    assert jf.best_agent(_statistics(), "m") == "seed_2"


def test_floor_checks_compare_the_agent_with_the_controller():
    held = {"seed_2": {"trot_fraction": 0.8}, "foot-placement": {"trot_fraction": 1.0}}
    frontier = {"seed_2": {"frontier_Ns": 75.0}, "foot-placement": {"frontier_Ns": 60.0}}
    checks = {c["floor"].split(":")[0]: c for c in jf.floor_checks(_statistics(), "m", "seed_2", held, frontier)}
    assert checks["tracking error, flat"]["value"] == pytest.approx(0.25) and checks["tracking error, flat"]["passed"]
    assert checks["tracking error, hard"]["value"] == pytest.approx(0.24) and checks["tracking error, hard"]["passed"]
    assert checks["RMS tilt, flat"]["value"] == pytest.approx(0.05) and checks["RMS tilt, flat"]["passed"]
    assert checks["falls"]["passed"] and checks["held commands"]["passed"]
    assert checks["push frontier"]["value"] == pytest.approx(1.25) and checks["push frontier"]["passed"]
    worse = jf.floor_checks(
        _statistics(),
        "m",
        "seed_1",
        {**held, "seed_1": {"trot_fraction": 0.79}},
        {**frontier, "seed_1": {"frontier_Ns": 74.9}},
    )
    assert [c["passed"] for c in worse] == [False, False, True, True, False, False, False]


def test_the_suites_hold_their_command_at_the_joystick_cadence():
    held = jf.held_suite(2)
    assert [c.kwargs["held_command"] for c in held.cells] == [list(c) for c in COMMANDS]
    assert {c.env_id for c in held.cells} == {"QuadTrotJoystick-v0"} and {c.floor for c in held.cells} == {"trot"}
    assert held.cells[0].seeds == (jf.HELD_SEEDS, jf.HELD_SEEDS + 1) and held.episode_duration == jf.EPISODE_DURATION
    pushes = jf.frontier_suite(3, 0.25)
    assert (
        pushes.frontier.axis("push").hardest == jf.MAX_PUSH_IMPULSE and pushes.frontier.env_id == "QuadTrotJoystick-v0"
    )
    half = runner._level_episodes(pushes, policies.resolve("pi"), "push", 0.5)
    assert len(half) == 3 and half[0].env_id == "QuadTrotJoystick-v0" and half[0].floor == "frontier"
    assert half[0].kwargs["push_force"] == pytest.approx(600.0)  # half of 120 N·s, over 0.1 s
    assert half[0].kwargs["held_command"] == [jf.BASE_SPEED, 0.0, 0.0]
    assert "push_force" not in runner._level_episodes(pushes, policies.resolve("pi"), "push", 0.0)[0].kwargs


def test_a_frontier_spec_names_its_env_and_axes():
    with pytest.raises(ValueError, match="frontier env_id must be"):
        FrontierSpec(("push",), (1,), env_id="Ant-v5")
    with pytest.raises(ValueError, match=r"hardest names axes \['slope_up'\]"):
        FrontierSpec(("push",), (1,), hardest={"slope_up": 20.0})
    assert "env_id" not in suite("full").frontier.definition()  # the shipped v1 suites keep their fingerprint


def test_a_tiny_run_writes_the_floors_and_resumes(tmp_path, monkeypatch):
    stats = _statistics()
    stats["methods"]["pi"] = stats["methods"]["foot-placement"]
    path = tmp_path / "stats.json"
    path.write_text(json.dumps(stats))
    monkeypatch.setattr(jf, "COMMANDS", ((0.3, 0.0, 0.0),))
    monkeypatch.setattr(jf, "EPISODE_DURATION", 1.5)
    agents = tmp_path / "agents" / "m"
    for seed in ("seed_1", "seed_2"):
        (agents / seed).mkdir(parents=True)
    monkeypatch.setattr(jf, "AGENT_ROOT", tmp_path / "agents")
    resolve = policies.resolve

    def stand_in(text: str) -> policies.PolicySpec:  # the PI stands in for each seed's agent
        return policies.classical("pi", name=Path(text).name) if "seed" in text else resolve(text)

    monkeypatch.setattr(jf.specs, "resolve", stand_in)
    argv = ["--statistics", str(path), "--method", "m", "--held-episodes", "1", "--frontier-seeds", "1"]
    argv += ["--tol", "1.0", "--out", str(tmp_path / "out"), "--run-dir", str(tmp_path / "run"), "--workers", "1"]
    result = jf.main(argv)
    assert result["agent"] == "seed_2" and result["gait_period_s"] == pytest.approx(0.45)
    assert set(result["held_commands"]) == {"foot-placement", "pi", "seed_1", "seed_2"}
    text = (tmp_path / "out" / "joystick_floors.md").read_text()
    assert text.startswith("# Joystick floors: m (seed_2) against FootPlacementPI")
    # the report names the options that changed the result, not where its files went
    assert (
        "Command: `python -m benchmarks.joystick_floors --method m --held-episodes 1 --frontier-seeds 1 --tol 1.0`"
        in text
    )
    assert sum(c["floor"] in text for c in result["floors"]) == len(result["floors"]) == 7
    kept = [(tmp_path / "run" / part / "episodes.jsonl").read_text() for part in ("held", "frontier")]
    again = jf.main([*argv, "--resume"])
    assert again["held_commands"] == result["held_commands"] and again["push_frontier"] == result["push_frontier"]
    assert [(tmp_path / "run" / part / "episodes.jsonl").read_text() for part in ("held", "frontier")] == kept
