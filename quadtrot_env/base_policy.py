"""The policies a residual action adds to (``base_policy``): a registry that the controllers fill.

The env core never imports :mod:`controllers` (the layers run application → controllers → env core
→ kernels). A base policy is a factory ``setup -> policy`` (the policy has SB3's ``predict`` and
runs on a :class:`~quadtrot_env.pipeline.TrotSetup` as on an env), registered under a name by the
package that defines it: importing :mod:`controllers` registers ``"pi"``, the paper's PI reference,
and ``"foot-placement"``, FootPlacementPI.
``"trot"`` is built in: no base policy, the action adds to the plain quintic trot.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

TROT = "trot"
"""The built-in base: the plain trot (no controller underneath the action)."""

_FACTORIES: dict[str, Callable[[Any], Any]] = {}


def register_base_policy(name: str, factory: Callable[[Any], Any]) -> None:
    """Make ``base_policy=name`` build ``factory(setup)`` under the residual action. Registering a
    name again replaces its factory (a module imported twice registers the same class)."""
    if not isinstance(name, str) or not name or name == TROT:
        raise ValueError(f"a base policy name must be a non-empty string other than {TROT!r}; got {name!r}")
    if not callable(factory):
        raise TypeError(f"the factory of base policy {name!r} must be callable; got {type(factory).__name__}")
    _FACTORIES[name] = factory


def base_policy_names() -> tuple[str, ...]:
    """Every name ``base_policy`` takes now: ``"trot"`` and the registered ones."""
    return (TROT, *sorted(_FACTORIES))


def check_base_policy(name: Any) -> str:
    """``name`` if it is a registered base policy, else a ValueError that lists them and says how
    the classical ones get registered."""
    if isinstance(name, str) and (name == TROT or name in _FACTORIES):
        return name
    raise ValueError(
        f"base_policy must be one of {base_policy_names()}; got {name!r} (the classical controllers "
        "register theirs, 'pi' among them, when imported: `import controllers`)"
    )


def make_base_policy(name: str, setup: Any) -> Any | None:
    """The base policy ``name`` built for ``setup``; ``None`` for the plain trot."""
    check_base_policy(name)
    return None if name == TROT else _FACTORIES[name](setup)
