"""The documentation holds together: README length, links, the results index, the commands named.

Fast and without simulation: these read the markdown files and the source tree only.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
RESULTS = ROOT / "benchmarks" / "results"
RESULTS_INDEX = RESULTS / "README.md"
MAX_README_LINES = 200

DOCS = sorted(
    [README, ROOT / "CHANGELOG.md", RESULTS_INDEX, *(ROOT / "docs").glob("*.md")],
    key=lambda p: str(p),
)
"""The files whose links and commands are checked."""

FENCE = re.compile(r"^```.*?^```", re.S | re.M)
MD_LINK = re.compile(r"!?\[(?:[^\[\]]|\\\[|\\\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HTML_LINK = re.compile(r"""<(?:img|a)\b[^>]*?\b(?:src|href)\s*=\s*["']([^"']+)["']""", re.I)
INLINE_CODE = re.compile(r"`([^`\n]+)`")
BENCHMARK_MODULE = re.compile(r"python\s+-m\s+benchmarks\.([a-z_][a-z0-9_]*)")
BENCHMARK_SCRIPT = re.compile(r"python\s+benchmarks/([a-z_][a-z0-9_]*)\.py")
CLI_COMMAND = re.compile(r"(?:^|[\s;&|(`])quadtrot[ \t]+([a-z][a-z0-9-]*)")


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def relative_links(text: str) -> list[str]:
    """Every relative link target of a markdown text (markdown and HTML links, code blocks left
    out), without its ``#anchor``."""
    text = FENCE.sub("", text)
    targets = MD_LINK.findall(text) + HTML_LINK.findall(text)
    out = []
    for target in targets:
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # http(s), mailto, ... and links within the page
        path = target.split("#", 1)[0]
        if path:
            out.append(path)
    return out


def code_text(text: str) -> str:
    """The code of a markdown text: its fenced blocks and inline code spans, one per line."""
    blocks = [m.group(0) for m in FENCE.finditer(text)]
    spans = INLINE_CODE.findall(FENCE.sub("", text))
    return "\n".join(blocks + spans)


def cli_subcommands() -> set[str]:
    """The subcommands ``quadtrot_env/cli.py`` declares (read from its source: no import)."""
    source = (ROOT / "quadtrot_env" / "cli.py").read_text(encoding="utf-8")
    return set(re.findall(r"add_parser\(\s*[\"']([\w-]+)[\"']", source))


def test_docs_exist() -> None:
    for name in ("controllers", "benchmarks", "reproduction", "training", "performance"):
        assert (ROOT / "docs" / f"{name}.md").is_file(), f"docs/{name}.md is missing"
    assert (ROOT / "CHANGELOG.md").is_file()
    assert RESULTS_INDEX.is_file()


def test_readme_is_short() -> None:
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= MAX_README_LINES, f"README.md has {len(lines)} lines, more than {MAX_README_LINES}"


def test_readme_keeps_the_test_command_block() -> None:
    """``.ci/run`` runs the bash block between the test-command markers: it must be there, once."""
    text = README.read_text(encoding="utf-8")
    block = re.findall(r"<!-- test-command -->\n```bash\n(.+?)\n```\n<!-- /test-command -->", text, re.S)
    assert len(block) == 1, "README.md needs exactly one ```bash block between the test-command markers"
    assert "pytest" in block[0]


def test_link_extraction_sees_links() -> None:
    """The checks below only mean something if links are found: a broken one must be reported."""
    text = 'See [a](docs/a.md#x), ![img](b.png), <img src="c.gif">, [web](https://x.org), [in](#here).\n'
    text += "```\n[not](in/code.md)\n```\n"
    assert relative_links(text) == ["docs/a.md", "b.png", "c.gif"]


@pytest.mark.parametrize("doc", DOCS, ids=_rel)
def test_relative_links_point_to_files(doc: Path) -> None:
    links = relative_links(doc.read_text(encoding="utf-8"))
    broken = [link for link in links if not (doc.parent / link).exists()]
    assert not broken, f"{_rel(doc)} links to missing files: {broken}"


def _index_targets() -> set[Path]:
    """The files the results index lists as headline results (its part before the archive)."""
    text = RESULTS_INDEX.read_text(encoding="utf-8").split("\n## Archive", 1)[0]
    return {(RESULTS / link).resolve() for link in relative_links(text)}


def test_results_index_lists_existing_files() -> None:
    listed = [p for p in _index_targets() if p.parent == RESULTS]
    assert listed, "benchmarks/results/README.md lists no results"
    missing = sorted(_rel(p) for p in listed if not p.is_file())
    assert not missing, f"benchmarks/results/README.md lists missing results: {missing}"


def test_results_index_lists_every_result() -> None:
    listed = _index_targets()
    unlisted = sorted(p.name for p in RESULTS.glob("*.json") if p.resolve() not in listed)
    assert not unlisted, f"results not listed in benchmarks/results/README.md: {unlisted}"


def test_results_index_names_each_command() -> None:
    """Every row of the index's table names the command that produced its result."""
    text = RESULTS_INDEX.read_text(encoding="utf-8").split("\n## Archive", 1)[0]
    rows = [line for line in text.splitlines() if line.startswith("| [")]
    assert rows
    for row in rows:
        assert BENCHMARK_MODULE.search(row) or CLI_COMMAND.search(row), f"no command in: {row}"


@pytest.mark.parametrize("doc", DOCS, ids=_rel)
def test_named_commands_exist(doc: Path) -> None:
    code = code_text(doc.read_text(encoding="utf-8"))
    modules = set(BENCHMARK_MODULE.findall(code)) | set(BENCHMARK_SCRIPT.findall(code))
    missing = sorted(
        m
        for m in modules
        if not (ROOT / "benchmarks" / f"{m}.py").is_file() and not (ROOT / "benchmarks" / m / "__init__.py").is_file()
    )
    assert not missing, f"{_rel(doc)} names benchmark modules that do not exist: {missing}"
    subcommands = cli_subcommands()
    assert subcommands, "no subcommands found in quadtrot_env/cli.py"
    unknown = sorted(set(CLI_COMMAND.findall(code)) - subcommands)
    assert not unknown, f"{_rel(doc)} names quadtrot subcommands that do not exist: {unknown}"
