"""The ``quadtrot`` command line: evaluate's outputs and arguments, video, render's default, train's help."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from quadtrot_env.cli import build_parser, main


def test_evaluate_writes_json_into_a_new_folder_and_prints_a_table(tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "eval.json"
    args = ["evaluate", "--policy", "open-loop", "--episodes", "1", "--json", str(out)]
    assert main([*args, "--env-kwargs", json.dumps({"episode_duration": 12.0})]) == 0
    result = json.loads(out.read_text())
    assert result["summary"]["duration_s"]["mean"] == pytest.approx(12.0)  # the kwargs' episode length, not 9 s
    printed = capsys.readouterr().out
    table = printed[printed.index("metric") :].splitlines()
    assert table[0].split() == ["metric", "mean", "std", "min", "max"]
    row = next(line.split() for line in table if line.startswith("duration_s"))
    assert row == ["duration_s", "12.000", "0.000", "12.000", "12.000"]
    assert f"wrote {out}" in printed


def test_evaluate_checks_its_output_and_episodes_before_any_work(tmp_path, capsys, monkeypatch):
    import quadtrot_env.evaluation

    def no_work(*args, **kwargs):
        raise AssertionError("an episode ran before the arguments were checked")

    monkeypatch.setattr(quadtrot_env.evaluation, "run_episode", no_work)
    (tmp_path / "a_file").write_text("")
    with pytest.raises(SystemExit, match=r"--json .*a_file/x.json: cannot create its folder"):
        main(["evaluate", "--policy", "open-loop", "--json", str(tmp_path / "a_file" / "x.json")])
    with pytest.raises(SystemExit, match="is a folder"):
        main(["evaluate", "--policy", "open-loop", "--json", str(tmp_path)])
    for episodes in ("0", "-3"):
        with pytest.raises(SystemExit) as exit_info:
            main(["evaluate", "--episodes", episodes])
        assert exit_info.value.code == 2
        assert f"--episodes: must be at least 1; got {episodes}" in capsys.readouterr().err
    from quadtrot_env.cli import _writable_file

    (tmp_path / "old.json").write_text("{}")  # an earlier result is overwritten, not refused
    assert _writable_file(tmp_path / "old.json") == tmp_path / "old.json"


def test_a_command_is_required(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([])
    assert exit_info.value.code == 2 and "required: command" in capsys.readouterr().err


def test_render_writes_to_quadtrot_out_by_default():
    assert build_parser().parse_args(["render"]).out == Path("quadtrot_out/anymal_c.png")


@pytest.mark.parametrize("missing", ["yaml", "stable_baselines3"])
def test_train_without_the_rl_extra_shows_the_install_hint(missing, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, missing, None)  # `import missing` now raises ImportError
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])
    assert exit_info.value.code == 0
    assert "pip install 'quadtrot[rl]'" in capsys.readouterr().out
    with pytest.raises(SystemExit, match=rf"pip install 'quadtrot\[rl\]' \(missing: {missing}\)"):
        main(["train", "--timesteps", "10"])


def test_video_records_a_gif_and_an_mp4_of_a_classical_policy(tmp_path, capsys):
    import imageio.v2 as imageio

    kwargs = json.dumps({"forward_speed": 0.5, "episode_duration": 0.6})
    gif, mp4 = tmp_path / "walk.gif", tmp_path / "walk.mp4"
    assert main(["video", "--policy", "foot-placement", "--env-kwargs", kwargs, "--out", str(gif)]) == 0
    frames = imageio.mimread(gif)
    assert len(frames) == 8 and frames[0].shape[:2] == (180, 320)  # 0.6 s at 12.5 fps, half size
    assert main(["video", "--policy", "pi", "--env-kwargs", kwargs, "--out", str(mp4)]) == 0
    assert mp4.stat().st_size > 0 and str(mp4) in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--policy must be one of"):
        main(["video", "--policy", "ppo", "--out", str(tmp_path / "x.gif")])


def test_evaluate_runs_the_foot_placement_controller(tmp_path):
    out = tmp_path / "fp.json"
    args = ["evaluate", "--policy", "foot-placement", "--episodes", "1", "--json", str(out)]
    assert main([*args, "--env-kwargs", json.dumps({"forward_speed": 0.4, "episode_duration": 3.0})]) == 0
    assert json.loads(out.read_text())["summary"]["fell"]["max"] == 0.0


def test_evaluate_scores_a_classical_policy_on_the_joystick_with_its_tracking(tmp_path, capsys):
    out = tmp_path / "joy.json"
    args = ["evaluate", "--policy", "foot-placement", "--env-id", "QuadTrotJoystick-v0", "--episodes", "1"]
    assert main([*args, "--env-kwargs", json.dumps({"episode_duration": 3.0}), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["env_id"] == "QuadTrotJoystick-v0"
    assert 0.0 <= result["summary"]["tracking_error_mps"]["mean"] < 1.0
    table = capsys.readouterr().out
    assert "tracking_error_mps" in table and "yaw_rate_error_radps" in table


def test_bad_inputs_end_in_one_sentence_not_a_traceback(tmp_path, capsys):
    for kwargs in ("[1, 2]", "{not json"):
        with pytest.raises(SystemExit) as exit_info:
            main(["evaluate", "--env-kwargs", kwargs])
        assert exit_info.value.code == 2 and "--env-kwargs" in capsys.readouterr().err
    with pytest.raises(SystemExit, match=r"--out .*walk: name an .mp4 or .gif file"):
        main(["video", "--out", str(tmp_path / "walk")])
    agent = tmp_path / "agent"
    agent.mkdir()
    (agent / "model.zip").write_bytes(b"PK")
    (agent / "env_kwargs.json").write_text("{}")
    (agent / "env_id.txt").write_text("Ant-v5\n")
    (agent / "hyperparams.yml").write_text("QuadTrot-v0:\n  normalize: false\n")
    assert main(["evaluate", "--policy", str(agent)]) == 2
    assert "names env 'Ant-v5', not a quadtrot env" in capsys.readouterr().err
    assert main(["evaluate", "--env-kwargs", json.dumps({"gait_perod": 2.0})]) == 2
    assert "unknown QuadTrot-v0 argument(s) ['gait_perod']" in capsys.readouterr().err


def test_paper_prints_a_short_summary_and_where_the_report_is(tmp_path, capsys, monkeypatch):
    import quadtrot_env.experiment

    def tiny(out, seeds, video):
        metrics = {c: {"mean": 0.5} for c in ("rms_attitude_deg", "max_abs_roll_deg", "max_abs_pitch_deg")}
        summary = {name: {**metrics, "forward_distance_m": {"mean": 0.8}, "fell": {"mean": 0.0}} for name in ("pi",)}
        return {"summary": summary, "files": ["a", "b"]}

    monkeypatch.setattr(quadtrot_env.experiment, "run_paper_experiment", tiny)
    assert main(["paper", "--out", str(tmp_path), "--no-video"]) == 0
    printed = capsys.readouterr().out
    assert len(printed.splitlines()) < 10 and str(tmp_path / "report.md") in printed
    row = next(line.split() for line in printed.splitlines() if line.startswith("pi "))
    assert row == ["pi", "0.500", "0.500", "0.500", "0.800", "0.000"]


def test_help_lists_every_command_and_train_help_reads_whole():
    top = build_parser().format_help()
    for command in ("paper", "evaluate", "benchmark", "train", "video", "figures", "render"):
        assert command in top
    from quadtrot_env.run_plan import build_parser as train_parser

    text = train_parser().format_help()
    assert "--resume." in " ".join(text.split()) and "pip install" not in text  # the extra is installed here
    assert train_parser().parse_args([]).vec == "batch"
