"""numba's on-disk cache, made safe for kernels that read other modules.

numba caches each compiled function beside its source and drops that cache when *its own file*
changes. The machine code also freezes what the function read from other modules: their
constants (the named index tables of :mod:`quadtrot_env.layout`, e.g. the observation's field
offsets) and their compiled functions. numba does not notice when *those* files change, so a
kernel could keep running with a stale layout: reordering a field would silently change meaning.

The rule here: a kernel module lists the modules its compiled code reads in ``DEPENDS`` and ends
with :func:`guard`. The guard compares a hash of those modules' source, frozen into a tiny
compiled probe (cached with the module's other kernels), with the hash of the files as they are
now; on a mismatch every compiled function of the module is recompiled, and re-cached, on its next
call. Nothing else changes: with the cache current the guard costs one cached call at import, and
with ``NUMBA_DISABLE_JIT=1`` the probe is plain Python and always agrees.

Usage, at the end of a kernel module::

    DEPENDS = (rotations, observation)
    _DEPENDENCY_KEY = jit.dependency_key(*DEPENDS)

    @njit(cache=True)
    def _compiled_dependency_key() -> int:
        return _DEPENDENCY_KEY

    jit.guard(globals(), _compiled_dependency_key, _DEPENDENCY_KEY)
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType
from typing import Any

from numba.core.dispatcher import Dispatcher

KERNEL_MODULES = ("kinematics", "rewards", "rotations", "step_math")
"""The modules of this package with compiled (cached) kernels."""


def uncached_kernels() -> list[str]:
    """The kernel modules with no numba cache beside them yet: their first import and call compile
    (seconds). Cheap: looks at the cache's index files, imports nothing."""
    cache = Path(__file__).resolve().parent / "__pycache__"
    return [m for m in KERNEL_MODULES if not any(cache.glob(f"{m}.*.nbi"))]


def dependency_key(*modules: ModuleType) -> int:
    """A hash of the modules' source files, as a non-negative int64 (numba freezes it as a constant)."""
    digest = hashlib.sha256()
    for module in modules:
        digest.update(module.__name__.encode())
        digest.update(Path(module.__file__).read_bytes())
    return int.from_bytes(digest.digest()[:7], "little")


def guard(namespace: dict[str, Any], probe: Any, key: int) -> bool:
    """Recompile the compiled functions defined in ``namespace`` (a module's ``globals()``) when
    ``probe()`` returns another key than ``key``: their cache predates a change in a dependency.
    Returns whether it did."""
    if probe() == key:
        return False
    module = namespace["__name__"]
    for value in list(namespace.values()):
        if isinstance(value, Dispatcher) and value.py_func.__module__ == module:
            value.recompile()  # drops the stale cache; compiled afresh (and cached) when next called
    return True
