"""rl-zoo3 file formats, read without ``eval`` and without unsafe YAML.

rl-zoo3 hyperparameter files write some values as Python expressions in strings, e.g.
``policy_kwargs: "dict(log_std_init=-3.5, activation_fn=nn.ELU, net_arch=[64, 64])"``, and rl-zoo3
itself evaluates them. :func:`parse_expression` reads the same strings with :mod:`ast` instead:
only ``dict(...)`` calls with keyword arguments, ``{...}`` dicts with string keys, lists, tuples,
numbers, strings, ``True``/``False``/``None`` and ``nn.<activation>`` names (:data:`ACTIVATIONS`,
resolved to the ``torch.nn`` class) are accepted; anything else is a ValueError. rl-zoo3's linear
schedules, ``learning_rate: lin_3e-4`` (and ``clip_range``), decay from the value to 0 over the run's
steps (:data:`SCHEDULE_KEYS`, :func:`parse_schedule`). rl-zoo3's saved
``config.yml`` / ``args.yml`` (OrderedDicts dumped as Python objects) load with :func:`load_yaml`.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path
from typing import Any

ACTIVATIONS = (
    *("CELU", "ELU", "GELU", "Hardtanh", "Identity", "LeakyReLU", "Mish"),
    *("ReLU", "SELU", "SiLU", "Sigmoid", "Softplus", "Softsign", "Tanh"),
)
"""``torch.nn`` classes a hyperparameter string may name (as ``nn.X``, ``th.nn.X`` or ``torch.nn.X``)."""

EXPRESSION_KEYS = ("policy_kwargs", "normalize", "replay_buffer_kwargs")
"""Hyperparameters whose string values are expressions (the rest are taken as written)."""

SCHEDULE_KEYS = ("learning_rate", "clip_range")
"""Hyperparameters that may be written as rl-zoo3's ``lin_<value>`` schedule."""
SCHEDULE_PREFIX = "lin_"

_NN_PREFIXES = (("nn",), ("th", "nn"), ("torch", "nn"))


def parse_expression(text: str, what: str) -> Any:
    """The value of an rl-zoo3 hyperparameter string, parsed without ``eval`` (see the module doc).

    Raises:
        ValueError: the string is not such an expression; the message names ``what`` and the
            offending part.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{what}: {text!r} is not a Python expression ({exc.msg})") from None
    return _value(tree.body, what, text)


def _value(node: ast.expr, what: str, text: str) -> Any:
    if isinstance(node, ast.Constant) and (node.value is None or isinstance(node.value, (bool, int, float, str))):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        operand = _value(node.operand, what, text)
        if isinstance(operand, (int, float)) and not isinstance(operand, bool):
            return -operand if isinstance(node.op, ast.USub) else operand
    elif isinstance(node, (ast.List, ast.Tuple)):
        items = [_value(item, what, text) for item in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    elif isinstance(node, ast.Dict) and all(
        isinstance(k, ast.Constant) and isinstance(k.value, str) for k in node.keys
    ):
        return {k.value: _value(v, what, text) for k, v in zip(node.keys, node.values, strict=True)}
    elif _is_dict_call(node):
        return {kw.arg: _value(kw.value, what, text) for kw in node.keywords}
    elif isinstance(node, ast.Attribute) and _dotted(node.value) in _NN_PREFIXES and node.attr in ACTIVATIONS:
        import torch

        return getattr(torch.nn, node.attr)
    raise ValueError(
        f"{what}: {ast.unparse(node)!r} is not allowed in {text!r}; allowed: dict(key=value, ...), "
        f"lists, tuples, numbers, strings, True/False/None and nn.X for X in {', '.join(ACTIVATIONS)}"
    )


def _is_dict_call(node: ast.expr) -> bool:
    return (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "dict"
        and not node.args
        and all(kw.arg is not None for kw in node.keywords)
    )


def _dotted(node: ast.expr) -> tuple[str, ...]:
    """``("th", "nn")`` for the expression ``th.nn``; ``()`` for anything but plain names."""
    if isinstance(node, ast.Name):
        return (node.id,)
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return (*head, node.attr) if head else ()
    return ()


def parse_hyperparams(entry: dict[str, Any], where: str) -> dict[str, Any]:
    """An rl-zoo3 hyperparameter entry with its expression strings parsed (:data:`EXPRESSION_KEYS`)
    and its ``lin_`` schedules made (:func:`parse_schedule`); a YAML mapping may name its
    ``activation_fn`` as ``nn.X`` too."""
    out = dict(entry)
    for key in EXPRESSION_KEYS:
        value = out.get(key)
        if isinstance(value, str):
            out[key] = parse_expression(value, f"{where}: {key}")
        elif isinstance(value, dict) and isinstance(value.get("activation_fn"), str):
            out[key] = {**value, "activation_fn": parse_expression(value["activation_fn"], f"{where}: {key}")}
    for key in SCHEDULE_KEYS:
        if key in out:
            out[key] = parse_schedule(out[key], f"{where}: {key}")
    return out


def parse_schedule(value: Any, what: str) -> Any:
    """``value`` as written, or for rl-zoo3's ``"lin_<x>"`` an SB3 schedule that falls linearly from
    ``x`` at the start of the run to 0 at its last step (SB3's progress, the run's total steps).

    Raises:
        ValueError: a string that is not ``lin_`` and a positive number; the message names ``what``.
    """
    if not isinstance(value, str):
        return value
    try:
        start = float(value.removeprefix(SCHEDULE_PREFIX)) if value.startswith(SCHEDULE_PREFIX) else math.nan
    except ValueError:
        start = math.nan
    if not (math.isfinite(start) and start > 0):
        raise ValueError(
            f"{what}: {value!r} is neither a number nor a schedule 'lin_<x>' with x a positive number "
            "(YAML reads 3e-4 as a string: write !!float 3e-4 or 3.0e-4)"
        )
    from stable_baselines3.common.utils import LinearSchedule  # picklable, so checkpoints keep it

    return LinearSchedule(start=start, end=0.0, end_fraction=1.0)


def normalizes_observations(normalize: Any) -> bool:
    """Whether an rl-zoo3 ``normalize`` value (bool, parsed dict, or its string) normalises observations."""
    if isinstance(normalize, str):
        normalize = parse_expression(normalize, "normalize")
    if isinstance(normalize, dict):
        return bool(normalize.get("norm_obs", True))
    return bool(normalize)


def load_yaml(path: Path) -> Any:
    """A YAML file through PyYAML's safe loader, plus rl-zoo3's ``python/object/apply`` OrderedDicts
    (read as plain dicts); any other Python tag is an error naming the file."""
    import yaml

    class ZooLoader(yaml.SafeLoader):
        pass

    def ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[Any, Any]:
        (pairs,) = loader.construct_sequence(node, deep=True)
        return dict(pairs)

    ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", ordered_dict)
    try:
        return yaml.load(path.read_text(), Loader=ZooLoader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not a readable YAML file ({exc})") from None
