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
