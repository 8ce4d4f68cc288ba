"""``quadtrot benchmark``: the suites, the scores' schema, resume, workers, a user's factory, the errors.

Runs use a tiny suite (two cells, short episodes) so each test takes seconds; the real suites
are checked as definitions only.
"""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import pytest

from quadtrot_env.benchmark import episodes, policies, references, report, runner, suites
from quadtrot_env.benchmark import scores as sc
from quadtrot_env.benchmark.run import SCORES_FILE, run_benchmark
from quadtrot_env.cli import main

ROOT = Path(__file__).resolve().parents[1]
DURATION = 1.3


def tiny(frontier: bool = False) -> suites.Suite:
    """Two quick cells (the paper's and the joystick's, both traced), one seed each, 1.3 s episodes."""
    quick = {c.name: c for c in suites.quick_cells()}
    cells = tuple(
        suites.Cell(c.name, c.label, c.group, c.env_id, c.kwargs, c.seeds[:1], c.floor, c.trace)
        for c in (quick["paper"], quick["joystick"])
    )
    front = suites.FrontierSpec(("push",), (8100,), tol=0.5) if frontier else None
    return suites.Suite("tiny", cells, front, episode_duration=DURATION)


def dumped(scores: dict) -> str:
    """The scores as text (NaN equals NaN there, unlike in dicts)."""
    return json.dumps(scores, sort_keys=True)


# --- the suites -------------------------------------------------------------------------------------


def _documented_seeds() -> set[int]:
    """Every seed in docs/benchmarks.md's seed-split table (other than the benchmark's own rows)."""
    text = (ROOT / "docs" / "benchmarks.md").read_text()
    table = text.split("## Seed splits", 1)[1].split("## ", 1)[0]
    out: set[int] = set()
    for line in table.splitlines():
        if not line.startswith("| ") or "quadtrot benchmark" in line:
            continue
        for a, b in re.findall(r"(\d+)-(\d+)", line.split("|")[1]):
            out |= set(range(int(a), int(b) + 1))
    return out


def test_the_suites_grow_from_quick_to_full_on_held_out_seeds() -> None:
    quick, standard, full = (suites.suite(n) for n in suites.SUITE_NAMES)
    assert [c.name for c in standard.cells[: len(quick.cells)]] == [c.name for c in quick.cells]
    assert {c.group for c in quick.cells} == {"paper", "commands", "joystick"}
    assert len(standard.cells) == len(quick.cells) + 9 and standard.frontier is None
    assert full.cells == standard.cells and full.frontier is not None and len(full.frontier.axes) == 9
    assert all(s.version == "v1" for s in (quick, standard, full))
    used = _documented_seeds()
    assert len(used) > 2000  # the table was read
    assert not set(full.seeds()) & used, sorted(set(full.seeds()) & used)


def test_the_fingerprint_follows_the_definition() -> None:
    quick = suites.suite("quick")
    assert quick.fingerprint() == suites.suite("quick").fingerprint()
    assert quick.shortened(2.0).fingerprint() != quick.fingerprint()
    assert suites.suite("standard").fingerprint() != quick.fingerprint()


def test_bad_suite_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="suite must be one of"):
        suites.suite("huge")
    with pytest.raises(ValueError, match="episode_duration must be > 0"):
        suites.suite("quick", episode_duration=0.0)
    with pytest.raises(ValueError, match="floor must be one of"):
        suites.Cell("x", "x", "g", suites.ENV, {}, (8000,), "fast")


@pytest.mark.parametrize("name", ["quick", "standard", "full"])
def test_the_shipped_references_are_for_the_suite_as_defined(name: str) -> None:
    quick = suites.suite(name)
    data = json.loads(references.path(quick).read_text())
    assert data["fingerprint"] == quick.fingerprint(), (
        f"regenerate: python -m quadtrot_env.benchmark.references --suite {name}"
    )
    loaded = references.load(quick)
    assert loaded is not None and list(loaded) == list(policies.LADDER)
    assert references.load(quick.shortened(1.0)) is None
    names = [c.name for c in quick.cells]
    for row in loaded.values():
        assert row["source"] == "reference" and list(row["cells"]) == names
        assert all(set(sc.CELL_KEYS) <= set(cell) for cell in row["cells"].values())
        assert list(row["frontiers"]) == list(quick.frontier.axes if quick.frontier else ())


# --- the floors -----------------------------------------------------------------------------------


def test_the_floors_judge_one_episode() -> None:
    base = {"fell": 0.0, "physics_error": 0.0, "trots": 1.0}
    assert episodes.passes("survive", base) and not episodes.passes("survive", {**base, "fell": 1.0})
    command = {**base, "worst_error_over_tolerance": 0.9, "settled_rms_roll_deg": 1.0, "settled_rms_pitch_deg": 1.9}
    assert episodes.passes("command", command)
    assert not episodes.passes("command", {**command, "worst_error_over_tolerance": 1.1})
    assert not episodes.passes("command", {**command, "settled_rms_pitch_deg": 2.1})
    assert episodes.passes("slope", {**base, "slope_progress": 0.8})
    assert not episodes.passes("slope", {**base, "slope_progress": 0.79})
    front = {**base, "speed_along_slope_mps": 0.25, "mean_yaw_rate_radps": 0.1}
    front |= {"command_speed_mps": 0.3, "command_yaw_rate_radps": 0.0}
    assert episodes.passes("frontier", front) and not episodes.passes("frontier", front, check_yaw=True)


# --- runs -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("serial")
    found = runner.run_suite(tiny(frontier=True), [policies.resolve("pi")], out, progress=False)
    return out, found


def test_two_workers_score_as_one_bit_for_bit(serial: tuple[Path, dict], tmp_path: Path) -> None:
    _, one = serial
    two = runner.run_suite(tiny(frontier=True), [policies.resolve("pi")], tmp_path, workers=2, progress=False)
    assert dumped(two) == dumped(one)
    assert one["pi"]["frontiers"]["push"]["levels"][0]["fraction"] == 0.0


def test_resume_runs_only_the_missing_episodes(
    serial: tuple[Path, dict], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out, whole = serial
    lines = (out / runner.EPISODES_FILE).read_text().splitlines()
    assert len(lines) >= 3  # two cells and the frontier's levels
    (tmp_path / runner.RUN_FILE).write_text((out / runner.RUN_FILE).read_text())
    (tmp_path / runner.EPISODES_FILE).write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # killed mid-line
    ran: list[str] = []
    real = episodes.run
    monkeypatch.setattr(episodes, "run", lambda e: ran.append(e.key) or real(e))
    resumed = runner.run_suite(tiny(frontier=True), [policies.resolve("pi")], tmp_path, resume=True, progress=False)
    assert dumped(resumed) == dumped(whole)
    assert len(ran) == len(lines) - 1 and json.loads(lines[0])["key"] not in ran
    with pytest.raises(ValueError, match="holds a run already"):
        runner.run_suite(tiny(), [policies.resolve("pi")], tmp_path, progress=False)
    with pytest.raises(ValueError, match="that run was"):
        runner.run_suite(tiny(), [policies.resolve("pi")], tmp_path, resume=True, progress=False)


def test_a_batch_scores_as_single_episodes_bit_for_bit(tmp_path: Path) -> None:
    """Two seeds per cell and frontier level: with ``batch`` each runs as one vector env (also on
    two workers), and the scores equal one fresh single env per episode; a resume keeps the mode."""
    quick = {c.name: c for c in suites.quick_cells()}
    cells = tuple(
        suites.Cell(c.name, c.label, c.group, c.env_id, c.kwargs, c.seeds[:2], c.floor, c.trace)
        for c in (quick["paper"], quick["joystick"])
    )
    two = suites.Suite("tiny2", cells, suites.FrontierSpec(("push",), (8100, 8101), tol=0.5), episode_duration=1.6)
    specs = [policies.resolve("foot-placement")]
    single = runner.run_suite(two, specs, tmp_path / "single", progress=False)
    batched = runner.run_suite(two, specs, tmp_path / "batched", progress=False, batch=True)
    workers = runner.run_suite(two, specs, tmp_path / "workers", workers=2, progress=False, batch=True)
    assert dumped(batched) == dumped(single) == dumped(workers)
    assert [len(g) for g in runner.groups(runner.cell_episodes(two, specs[0]), batch=True)] == [2, 2]
    with pytest.raises(ValueError, match="that run was"):
        runner.run_suite(two, specs, tmp_path / "batched", resume=True, progress=False)
    a, b = runner.cell_episodes(two, specs[0])[1:3]  # the paper's second seed, the joystick's first
    with pytest.raises(ValueError, match="differ only in their seed"):
        episodes.run_batch([a, b])


def test_the_report_shows_the_frontiers(serial: tuple[Path, dict], tmp_path: Path) -> None:
    _, found = serial
    suite = tiny(frontier=True)
    scores = {
        "schema": sc.SCHEMA,
        "schema_version": sc.SCHEMA_VERSION,
        "quadtrot_version": "test",
        "suite": {**suite.definition(), "fingerprint": suite.fingerprint()},
        "policies": found,
        "seeds": suite.seeds(),
        "machine": runner.machine(),
        "wall_s": 1.0,
    }
    sc.validate(scores)
    report.write(tmp_path, scores, {})
    md = (tmp_path / "report.md").read_text()
    assert "## Frontiers (seeds 8100-8100)" in md and "(plots/frontiers.png)" in md
    assert (tmp_path / "plots" / "frontiers.png").stat().st_size > 1000


FACTORY = """
from controllers import PIAttitudeController


def make(env):
    return PIAttitudeController(env)


def not_a_policy():
    return 42
"""


@pytest.fixture
def user_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "user"
    folder.mkdir()
    (folder / "my_policy.py").write_text(textwrap.dedent(FACTORY))
    monkeypatch.chdir(folder)
    return folder


def test_a_factory_from_a_temp_folder_scores_like_the_policy_it_builds(user_module: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    scores = run_benchmark(["my_policy:make"], tiny(), out, progress=False)
    sc.validate(json.loads((out / SCORES_FILE).read_text()))
    assert list(scores["policies"]) == ["my_policy:make", *policies.LADDER]
    assert all(p["source"] == "run" for p in scores["policies"].values())  # no references for a shortened suite
    mine, pi = scores["policies"]["my_policy:make"], scores["policies"]["pi"]
    assert dumped(mine["cells"]) == dumped(pi["cells"])  # the factory builds the PI: the same episodes
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 3 and 'src="http' not in page
    md = (out / "report.md").read_text()
    assert "held-out seeds 8000 (never" in md and "my_policy:make" in md
    assert {p.stem.split("_")[0] for p in (out / "plots").glob("*.png")} == {"bars", "tracking", "gait"}


def test_seed_ranges_are_written_compactly() -> None:
    assert report.seed_ranges([8000, 8001, 8002, 8100, 8102, 8103]) == "8000-8002, 8100, 8102-8103"
    assert report.seed_ranges(suites.suite("full").seeds()) == "8000-8009, 8100-8109"


def test_the_schema_check_names_what_is_wrong() -> None:
    with pytest.raises(ValueError, match="scores lack"):
        sc.validate({"schema": sc.SCHEMA})
    with pytest.raises(ValueError, match="version 2"):
        sc.validate(dict.fromkeys(sc.TOP_KEYS, None) | {"schema": sc.SCHEMA, "schema_version": 2})


# --- errors before any work ------------------------------------------------------------------------


def test_policy_errors(user_module: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown policy 'pid'"):
        policies.resolve("pid")
    with pytest.raises(ValueError, match="cannot import 'no_such_module'"):
        policies.resolve("no_such_module:make")
    with pytest.raises(ValueError, match="has no callable 'missing'"):
        policies.resolve("my_policy:missing")
    with pytest.raises(ValueError, match="returned int, not an object with SB3's predict"):
        policies.resolve("my_policy:not_a_policy")
    with pytest.raises(ValueError, match=r"policy\.onnx"):
        policies.resolve(str(tmp_path / "policy.onnx"))  # no such file: refused before any work
    with pytest.raises(ValueError, match="named twice"):
        policies.resolve_all(["pi", "pi"])


def test_an_agent_for_another_env_is_refused(tmp_path: Path) -> None:
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    model = sb3.PPO("MlpPolicy", gym.make("CartPole-v1"), n_steps=64, device="cpu")
    model.save(tmp_path / "model.zip")
    (tmp_path / "env_kwargs.json").write_text("{}")
    (tmp_path / "hyperparams.yml").write_text("QuadTrot-v0:\n  policy: MlpPolicy\n  normalize: false\n")
    with pytest.raises(ValueError, match="an agent for another env"):
        policies.resolve(str(tmp_path))


def test_an_unwritable_out_is_refused_before_any_episode(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ValueError, match="not writable"):
        run_benchmark(["pi"], tiny(), blocker / "out", progress=False)
    with pytest.raises(ValueError, match="is a file"):
        run_benchmark(["pi"], tiny(), blocker, progress=False)


def test_a_ray_address_that_does_not_answer_is_refused(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    with pytest.raises(ValueError, match="does not answer"):
        run_benchmark(["pi"], tiny(), tmp_path / "out", use_ray=True, ray_address="127.0.0.1:9", progress=False)
    assert not (tmp_path / "out" / runner.EPISODES_FILE).exists()
    with pytest.raises(ValueError, match="host:port"):
        runner.check_ray("nowhere")


def test_the_cli_says_what_is_wrong_in_one_sentence(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["benchmark", "pid", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "quadtrot benchmark: error: unknown policy 'pid'" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_the_readme_scorecard_is_rendered_from_the_shipped_references() -> None:
    text = (ROOT / "README.md").read_text()
    assert references.render_readme(text) == text, (
        "render it: python -m quadtrot_env.benchmark.references --readme README.md"
    )
    with pytest.raises(ValueError, match="needs the lines"):
        references.render_readme("no markers")


def test_a_shipped_agent_runs_on_its_own_settings_under_each_cell() -> None:
    pytest.importorskip("stable_baselines3")
    spec = policies.resolve(str(ROOT / "benchmarks" / "agents" / "ppo_residual_push" / "seed_1"))
    assert (spec.name, spec.kind) == ("seed_1", "agent")
    kwargs = policies.env_kwargs(spec, {"forward_speed": 1.0})
    assert kwargs["base_policy"] == "pi" and kwargs["forward_speed"] == 1.0
    assert "payload_mass" not in kwargs and "scenario" not in kwargs  # its training world stays behind


def test_the_cli_refuses_conflicting_flags(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="choose one"):
        main(["benchmark", "pi", "--ray", "--workers", "2", "--out", str(tmp_path / "a")])
    with pytest.raises(SystemExit, match="drop --out"):
        main(["benchmark", "pi", "--resume", str(tmp_path / "a"), "--out", str(tmp_path / "b")])


def test_a_policy_s_fingerprint_follows_its_content(tmp_path: Path) -> None:
    """A resumed run refuses an agent reshipped under the same path: the manifest holds its bytes' hash."""
    folder = tmp_path / "seed_1"
    folder.mkdir()
    (folder / "model.zip").write_bytes(b"first")
    spec = policies.PolicySpec("seed_1", "agent", str(folder))
    first = policies.fingerprint(spec)
    assert policies.fingerprint(spec) == first
    (folder / "model.zip").write_bytes(b"reshipped")
    assert policies.fingerprint(spec) != first
    pi, tuned = policies.classical("pi"), policies.classical("pi", {"kp": 2.0})
    assert policies.fingerprint(pi) == policies.fingerprint(policies.resolve("pi")) != policies.fingerprint(tuned)
    out = tmp_path / "run"
    out.mkdir()
    runner._start(out, tiny(), [spec], resume=False, batch=False)
    (folder / "model.zip").write_bytes(b"again")
    with pytest.raises(ValueError, match="that run was"):
        runner._start(out, tiny(), [spec], resume=True, batch=False)
