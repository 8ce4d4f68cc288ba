"""Named FootPlacementPI settings: the variants of ``benchmarks/variants.json``.

Each entry of the file is ``name → {"description": ..., "config": changes}``, the changes from
:class:`~controllers.FootPlacementConfig`'s defaults as :meth:`~controllers.FootPlacementConfig.from_dict`
takes them (``pi`` and ``recovery`` nested). The benchmarks and tests name a variant instead of
spelling out its fields, so the earlier stages of the controller stay runnable by name.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

from controllers import FootPlacementConfig

VARIANTS_FILE = Path(__file__).with_name("variants.json")


@cache
def _variants() -> dict[str, dict[str, Any]]:
    return json.loads(VARIANTS_FILE.read_text())


def variant_names() -> tuple[str, ...]:
    """Every variant in the file, in its order."""
    return tuple(_variants())


def variant_changes(name: str) -> dict[str, Any]:
    """The config changes of variant ``name`` (a fresh copy, nested as in the file)."""
    if name not in _variants():
        raise KeyError(f"no variant {name!r} in {VARIANTS_FILE.name}; known: {', '.join(_variants())}")
    return json.loads(json.dumps(_variants()[name]["config"]))


def variant_description(name: str) -> str:
    variant_changes(name)  # a KeyError naming the known variants
    return _variants()[name]["description"]


def variant_config(name: str) -> FootPlacementConfig:
    """:class:`~controllers.FootPlacementConfig` of variant ``name``."""
    return FootPlacementConfig.from_dict(variant_changes(name))
