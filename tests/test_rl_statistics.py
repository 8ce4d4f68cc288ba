"""benchmarks.rl_statistics on synthetic scores with known answers (no episodes run)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rliable")

from benchmarks import rl_statistics as rs

REPS = 500


def test_normalise_divides_the_reference_by_the_raw_score():
    raw = np.array([[1.0, 4.0], [2.0, 8.0]])
    np.testing.assert_allclose(rs.normalise(raw, np.array([2.0, 4.0])), [[2.0, 1.0], [1.0, 0.5]])
    with pytest.raises(ValueError, match="> 0"):
        rs.normalise(np.array([[0.0, 1.0]]), np.array([1.0, 1.0]))


def test_iqm_is_the_mean_of_the_middle_half():
    # 8 entries: the IQM drops the lowest two and highest two
    scores = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0], [6.0, 100.0]])
    assert rs.iqm(scores) == pytest.approx(np.mean([2.0, 3.0, 4.0, 5.0]))


def test_interval_contains_the_point_and_collapses_on_identical_runs():
    spread = np.random.default_rng(0).normal(1.0, 0.1, size=(10, 3))
    point, (lo, hi) = rs.interval(rs.iqm, [spread], reps=REPS)
    assert lo < point < hi and point == pytest.approx(rs.iqm(spread))
    assert rs.interval(rs.iqm, [np.full((5, 3), 1.3)], reps=REPS) == (1.3, [1.3, 1.3])


def test_interval_is_reproducible_and_narrows_with_more_runs():
    rng = np.random.default_rng(1)
    few, many = rng.normal(size=(4, 2)), rng.normal(size=(64, 2))
    assert rs.interval(rs.iqm, [few], reps=REPS) == rs.interval(rs.iqm, [few], reps=REPS)
    width = [np.diff(rs.interval(rs.iqm, [m], reps=REPS)[1])[0] for m in (few, many)]
    assert width[1] < width[0]


def test_stratified_resample_keeps_each_task_in_its_column():
    matrix = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0]])
    boot = rs.stratified_resample(matrix, np.random.default_rng(0))
    assert boot.shape == matrix.shape
    assert set(boot[:, 0]) <= {1.0, 2.0, 3.0} and set(boot[:, 1]) <= {10.0, 20.0, 30.0}


def test_probability_of_improvement_known_cases():
    better, worse = np.full((5, 2), 2.0), np.full((1, 2), 1.0)
    assert rs.probability_of_improvement(better, worse) == pytest.approx(1.0)
    assert rs.probability_of_improvement(worse, better) == pytest.approx(0.0)
    assert rs.probability_of_improvement(better, better[:1]) == pytest.approx(0.5)
    # 3 of 4 seeds beat the controller on task 0, 1 of 4 on task 1: P = (0.75 + 0.25) / 2
    mixed = np.array([[2.0, 0.0], [2.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    assert rs.probability_of_improvement(mixed, np.ones((1, 2))) == pytest.approx(0.5)
    p, (lo, hi) = rs.interval(rs.probability_of_improvement, [mixed[:, :1], np.ones((1, 1))], reps=REPS)
    assert p == pytest.approx(0.75) and lo <= p <= hi and lo < hi


def test_profile_counts_scores_above_each_tau():
    matrix = np.array([[0.5, 1.5], [1.0, 2.5]])
    point, ci = rs.profile(matrix, reps=50)
    for tau, frac in zip(rs.PROFILE_TAUS, point, strict=True):
        assert frac == np.mean(matrix > tau)
    assert ci.shape == (2, len(rs.PROFILE_TAUS)) and np.all(ci[0] <= point) and np.all(point <= ci[1])


def _episodes(score: np.ndarray, fell: float = 0.0, tilt: float = 1.0) -> dict[str, np.ndarray]:
    return {
        "score": score,
        "fell": np.full_like(score, fell),
        "trots": np.ones_like(score),
        "rms_attitude_deg": np.full_like(score, tilt),
    }


def test_statistics_table_reproduces_from_its_own_scores():
    """Two tasks, 4 held-out episodes; the PI scores (1, 2) raw, a method of 5 seeds half of that."""
    tasks = len(rs.TASKS["QuadTrot-v0"])
    pi = np.tile(np.arange(1.0, tasks + 1)[:, None], (1, 4))
    episodes = {
        "pi": _episodes(pi),
        "open-loop": _episodes(4 * pi),
        "foot-placement": _episodes(pi, fell=1.0, tilt=2.5),
    }
    agents = [f"seed_{k}" for k in range(5)]
    for k, a in enumerate(agents):
        episodes[a] = _episodes(pi / (2.0 + 0.1 * k))
    result = rs.statistics("QuadTrot-v0", {"m": agents}, episodes, reps=REPS)
    rows = result["methods"]
    assert rows["pi"]["iqm"] == pytest.approx(1.0) and rows["pi"]["scores"] == [pytest.approx(1.0)]
    assert rows["open-loop"]["iqm"] == pytest.approx(0.25)
    assert rows["foot-placement"]["falls"] == rows["foot-placement"]["episodes"] == 4 * tasks
    assert rows["foot-placement"]["rms_tilt_deg_per_task"] == dict.fromkeys(result["tasks"], 2.5)
    m = rows["m"]
    assert m["kind"] == "rl" and m["training_seeds"] == 5
    np.testing.assert_allclose(m["scores"], [2.0, 2.1, 2.2, 2.3, 2.4])
    assert m["iqm"] == pytest.approx(rs.iqm(np.array(m["score_matrix"])))
    assert m["ci95"][0] <= m["iqm"] <= m["ci95"][1] and m["ci95"][0] >= 2.0
    assert m["probability_of_improvement"]["pi"]["p"] == pytest.approx(1.0)
    for k, run in enumerate(m["per_run"]):  # each seed's own raw scores: the PI's over 2 + 0.1·k
        assert run["raw_per_task"] == pytest.approx(
            dict(zip(result["tasks"], np.arange(1.0, tasks + 1) / (2 + 0.1 * k), strict=True))
        )
    assert rows["foot-placement"]["per_run"][0]["falls"] == 4 * tasks
    assert set(result) >= {"task", "score", "tasks", "held_out_seeds", "methods"}
    assert result["held_out_seeds"] == [rs.HELD_OUT_SEEDS, rs.HELD_OUT_SEEDS + 3]


def test_markdown_names_every_row():
    tasks = len(rs.TASKS["QuadTrot-v0"])
    one = np.ones((tasks, 2))
    episodes = {name: _episodes(one) for name in rs.CLASSICAL} | {"s1": _episodes(one), "s2": _episodes(one / 2)}
    result = rs.statistics("QuadTrot-v0", {"m": ["s1", "s2"]}, episodes, reps=REPS)
    text = "\n".join(rs.markdown(result, {"m": ["s1", "s2"]}, []))
    for name in (*rs.CLASSICAL, "m", "m vs pi"):
        assert f"| {name} " in text


def test_bad_method_specs_are_refused(tmp_path):
    with pytest.raises(SystemExit, match="NAME=DIR"):
        rs.parse_methods([str(tmp_path)])
    (tmp_path / "seed_1").mkdir()
    (tmp_path / "seed_1" / "model.zip").write_bytes(b"")
    with pytest.raises(SystemExit, match="classical"):
        rs.parse_methods([f"pi={tmp_path}"])
    assert rs.parse_methods([f"mine={tmp_path}"]) == {"mine": [tmp_path / "seed_1"]}


def test_time_to_beat_reads_the_iqm_over_seeds():
    steps = np.array([1e5, 2e5, 3e5, 4e5])
    walls = steps / 1000.0

    def curve(values):
        return np.column_stack([steps, walls, values])

    # seeds cross 1.0 at the 2nd, 3rd, 3rd, 3rd evaluation and never: the IQM (the middle three) at the 3rd
    curves = [
        curve(v) for v in ([2, 0.9, 0.8, 0.7], [2, 2, 0.9, 0.8], [2, 2, 0.9, 0.8], [2, 2, 0.9, 0.9], [2, 2, 2, 2])
    ]
    assert rs.time_to_beat(curves, 1.0) == {"env_steps": 3e5, "wall_s": 300.0}
    assert rs.time_to_beat(curves, 0.1) is None
    assert rs.time_to_beat([], 1.0) is None
    # a resumed run missed the 3rd evaluation: the seeds are matched on env steps, not position
    gapped = [curves[0], *(np.delete(c, 2, axis=0) for c in curves[1:4]), curves[4]]
    assert rs.time_to_beat(gapped, 1.0) == {"env_steps": 4e5, "wall_s": 400.0}
    assert [c[0] for c in rs.iqm_curve(gapped)] == [1e5, 2e5, 4e5]


def test_second_half_change_compares_the_last_iqm_with_the_one_at_half_the_steps():
    curve = [[1e5, 2.0], [2e5, 1.0], [3e5, 0.95], [4e5, 0.9]]
    assert rs.second_half_change(curve) == pytest.approx(0.9 / 1.0 - 1.0)
    assert rs.second_half_change(curve[:1]) is None


def test_a_curriculum_stage_splits_the_curve_statistics(tmp_path):
    """Evaluations after a stage start are on a harder scenario: the time to beat reads the first
    stage's only (its references' scenario) and the second-half change the last stage's only."""
    import json

    runs = []
    for k in (1, 2):
        run = tmp_path / f"seed_{k}"
        run.mkdir()
        stages = [{"from_env_steps": 0, "env_kwargs": {}}, {"from_env_steps": 4000, "env_kwargs": {"push_force": 900}}]
        (run / "stages.json").write_text(json.dumps(stages))
        runs.append(run)
    assert rs.stage_starts(runs) == [[4000], [4000]]
    assert rs.stage_starts([tmp_path / "unstaged"]) == [[]]
    # stage 1 never gets below 0.5; stage 2 (harder) starts high and improves by a fifth
    curve = np.array(
        [
            [s, s / 100, v]
            for s, v in zip(range(1000, 9000, 1000), [0.9, 0.7, 0.6, 0.6, 1.2, 1.0, 1.0, 0.8], strict=True)
        ]
    )
    stats = rs.curve_statistics(
        "QuadTrotJoystick-v0", {"m": [curve, curve]}, {"pi": 0.5, "open-loop": 0.8}, {"m": [[4000], [4000]]}
    )
    assert stats["m"]["pi"] is None  # the 0.8 of the harder stage would not count either
    assert stats["m"]["open-loop"] == {"env_steps": 2000.0, "wall_s": 20.0}
    assert stats["m"]["second_half_change"] == pytest.approx(0.8 / 1.0 - 1.0)  # half way through 4000-8000
    assert stats["m"]["stage_starts"] == [[4000], [4000]]
    assert rs.second_half_change([[1e5, 2.0], [2e5, 1.0]], start=2e5) is None
    # a seed branched at its own agent: its stage starts at 2000, its first stage is 1000-2000 only,
    # so a score of 0.65, which both first stages pass at 3000, is never passed on it
    both = rs.curve_statistics("QuadTrotJoystick-v0", {"m": [curve, curve]}, {"c": 0.65}, {"m": [[4000], [4000]]})
    assert both["m"]["c"] == {"env_steps": 3000.0, "wall_s": 30.0}
    stats = rs.curve_statistics("QuadTrotJoystick-v0", {"m": [curve, curve]}, {"c": 0.65}, {"m": [[4000], [2000]]})
    assert stats["m"]["c"] is None
    # its second-half change reads 2000-8000 (half way at 5000: 1.2 -> 0.8), the other 4000-8000
    assert stats["m"]["seed_second_half_changes"] == pytest.approx([0.8 / 1.0 - 1.0, 0.8 / 1.2 - 1.0])
    assert stats["m"]["second_half_change"] == pytest.approx(np.median([0.8 - 1.0, 0.8 / 1.2 - 1.0]))


def test_learning_curve_from_a_progress_csv(tmp_path):
    (tmp_path / "progress.csv").write_text(
        "time/total_timesteps,time/time_elapsed,eval/agent_rms_attitude_deg\n1000,10,2.5\n2000,20,\n3000,30,1.5\n"
    )
    np.testing.assert_array_equal(rs.learning_curve(tmp_path, "rms_attitude_deg"), [[1000, 10, 2.5], [3000, 30, 1.5]])
    # resumed at the 2000-step checkpoint: the continuation's clock starts at 0 and is carried on
    (tmp_path / "resumed_2000_steps").mkdir()
    (tmp_path / "resumed_2000_steps" / "progress.csv").write_text(
        "time/total_timesteps,time/time_elapsed,eval/agent_rms_attitude_deg\n3000,12,1.2\n4000,22,1.0\n"
    )
    np.testing.assert_array_equal(
        rs.learning_curve(tmp_path, "rms_attitude_deg"), [[1000, 10, 2.5], [3000, 32, 1.2], [4000, 42, 1.0]]
    )


def test_episodes_are_kept_and_reused_while_the_policy_is_unchanged(tmp_path):
    path = tmp_path / "episodes.json"
    agent = tmp_path / "seed_1"
    agent.mkdir()
    (agent / "model.zip").write_bytes(b"first")
    episodes = {"pi": _episodes(np.array([[0.1, 0.2], [0.3, 0.4]])), str(agent): _episodes(np.ones((2, 2)))}
    rs.save_episodes(path, episodes)
    back = rs.load_episodes(path, ["pi", str(agent), "open-loop"], episodes=2)
    assert set(back) == {"pi", str(agent)}  # open-loop was never run: it is left to run
    for k, v in episodes["pi"].items():
        np.testing.assert_array_equal(back["pi"][k], v)
    assert rs.load_episodes(path, ["pi"], episodes=3) == {}  # another number of episodes
    (agent / "model.zip").write_bytes(b"reshipped")
    assert set(rs.load_episodes(path, ["pi", str(agent)], episodes=2)) == {"pi"}
    assert rs.load_episodes(tmp_path / "missing.json", ["pi"], episodes=2) == {}


def _agent(folder, env_id: str) -> None:
    folder.mkdir(parents=True)
    (folder / "model.zip").write_bytes(b"")
    (folder / "env_id.txt").write_text(env_id + "\n")


def test_methods_are_found_per_env_id(tmp_path):
    _agent(tmp_path / "tilt" / "seed_1", "QuadTrot-v0")
    _agent(tmp_path / "joy" / "seed_1", "QuadTrotJoystick-v0")
    _agent(tmp_path / "joy" / "seed_2", "QuadTrotJoystick-v0")
    assert rs.agents_for("QuadTrotJoystick-v0", tmp_path) == {"joy": [tmp_path / "joy" / f"seed_{k}" for k in (1, 2)]}
    assert list(rs.agents_for("QuadTrot-v0", tmp_path)) == ["tilt"]
    assert rs.episodes_file("QuadTrotJoystick-v0").parent.name == "rl_statistics_joystick"


def test_learning_curves_are_drawn_with_the_controllers_as_lines(tmp_path):
    pytest.importorskip("matplotlib")
    for k in (1, 2):
        run = tmp_path / f"seed_{k}"
        run.mkdir()
        (run / "progress.csv").write_text(
            "time/total_timesteps,time/time_elapsed,eval/agent_tracking_error_mps\n"
            f"1000,10,{0.3 / k}\n2000,20,{0.2 / k}\n"
        )
    out = tmp_path / "curves.png"
    curves = rs.method_curves("QuadTrotJoystick-v0", {"m": [str(tmp_path / "seed_1"), str(tmp_path / "seed_2")]})
    assert [len(c) for c in curves["m"]] == [2, 2]
    rs.plot_curves("QuadTrotJoystick-v0", curves, {"pi": 0.25}, out)
    assert out.stat().st_size > 1000
