"""quadtrot_env.markdown: result tables written between named markers."""

from __future__ import annotations

import pytest

from quadtrot_env.markdown import replace_block


def test_replace_block_swaps_only_the_lines_between_the_markers():
    text = "intro\n<!-- t -->\nold 1\nold 2\n<!-- /t -->\nafter\n"
    assert replace_block(text, "t", ["new"]) == "intro\n<!-- t -->\nnew\n<!-- /t -->\nafter\n"
    assert replace_block(replace_block(text, "t", ["new"]), "t", ["new"]) == replace_block(text, "t", ["new"])


@pytest.mark.parametrize("text", ["no markers", "<!-- t -->\nonly the start", "<!-- /t -->\n<!-- t -->\n"])
def test_replace_block_names_the_markers_it_needs(text):
    with pytest.raises(ValueError, match="<!-- t --> and <!-- /t -->"):
        replace_block(text, "t", [])
