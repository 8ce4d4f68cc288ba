"""README's and the docs' result tables are what their committed result files render."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from benchmarks import docs_tables
from quadtrot_env.markdown import replace_block

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", list(docs_tables.BLOCKS))
def test_the_block_is_rendered_from_the_committed_results(name: str) -> None:
    block = docs_tables.BLOCKS[name]
    text = (ROOT / block.file).read_text()
    rendered = replace_block(text, name, docs_tables.lines_of(name))
    assert rendered == text, f"block {name} of {block.file} is stale: render it: python -m benchmarks.docs_tables"


def test_check_names_a_stale_block_and_rendering_fixes_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    block = docs_tables.BLOCKS["speed"]
    monkeypatch.setattr(docs_tables, "BLOCKS", {"speed": block})
    for source in block.sources:
        (tmp_path / source).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / source, tmp_path / source)
    lines = docs_tables.lines_of("speed")
    typed = [line.replace("2,566", "2,600") for line in lines]
    assert typed != lines
    (tmp_path / block.file).write_text(replace_block("intro\n<!-- speed -->\n<!-- /speed -->\n", "speed", typed))
    assert docs_tables.main(["--check", "--root", str(tmp_path)]) == 1
    assert "stale: speed (README.md)" in capsys.readouterr().err
    assert docs_tables.main(["--root", str(tmp_path)]) == 0
    assert docs_tables.main(["--check", "--root", str(tmp_path)]) == 0
    assert "2,566" in (tmp_path / "README.md").read_text()


def test_a_block_without_its_markers_is_an_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(docs_tables, "BLOCKS", {"gait": docs_tables.BLOCKS["gait"]})
    (tmp_path / "benchmarks" / "results").mkdir(parents=True)
    shutil.copy(ROOT / "benchmarks/results/gait.json", tmp_path / "benchmarks/results/gait.json")
    (tmp_path / "README.md").write_text("no markers\n")
    with pytest.raises(ValueError, match="needs the lines <!-- gait -->"):
        docs_tables.main(["--check", "--root", str(tmp_path)])


def test_prose_is_wrapped_without_starting_a_line_as_markup() -> None:
    assert docs_tables.paragraph("a " * 60) == ["a " * 49 + "a", "a " * 9 + "a"]
    with pytest.raises(ValueError, match="markdown markup"):
        docs_tables.paragraph("x" * 99 + " - item")
    assert docs_tables._legs(1_000_000) == "10⁶"
    assert docs_tables._legs(4_096) == "4,096"
