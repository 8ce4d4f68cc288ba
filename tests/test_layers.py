"""The import graph runs one way: application → controllers → env core → kernels.

Each module of ``quadtrot_env`` and ``controllers`` has a layer below; a module may import only from
its own layer or the ones under it (read from the source with ``ast``, lazy imports inside
functions included). A subpackage (``quadtrot_env.benchmark``) has one layer for all its modules.
A new module must be given a layer here.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("kernels", "env core", "controllers", "application")
MODULE_LAYER: dict[str, str] = {
    # kernels: tables, pure maths and compiled step functions, data-only configs
    **dict.fromkeys(
        (
            "base_policy",
            "config",
            "constants",
            "gait",
            "jit",
            "kinematics",
            "layout",
            "observation",
            "odometry",
            "rewards",
            "rotations",
            "step_math",
            "tables",
            "validation",
        ),
        "kernels",
    ),
    # env core: MuJoCo worlds, the step pipeline, the envs and what measures their episodes
    **dict.fromkeys(
        (
            "__init__",
            "display",
            "env",
            "episode_draws",
            "evaluation",
            "info",
            "joystick",
            "model",
            "physics",
            "pipeline",
            "rendering",
            "sb3",
            "vector",
            "world",
        ),
        "env core",
    ),
    # application: what a user runs (CLI, the paper's experiment, training and its agents)
    **dict.fromkeys(
        (
            "agents",
            "benchmark",
            "cli",
            "experiment",
            "export",
            "figures",
            "markdown",
            "run_plan",
            "sweep",
            "train",
            "train_eval",
            "widen",
            "zoo",
        ),
        "application",
    ),
}


def _layer(module: str) -> str:
    """The layer of a dotted module name inside the project."""
    if module == "controllers" or module.startswith("controllers."):
        return "controllers"
    name = module.split(".")[1] if "." in module else "__init__"
    if name not in MODULE_LAYER:
        raise AssertionError(f"quadtrot_env.{name} has no layer in tests/test_layers.py")
    return MODULE_LAYER[name]


def _imports(path: Path) -> set[str]:
    """Project modules ``path`` imports anywhere in its body (``from quadtrot_env import x`` counts
    as ``quadtrot_env.x`` where ``x`` is a module, else as the package)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] in ("quadtrot_env", "controllers")}
        elif (
            isinstance(node, ast.ImportFrom)
            and node.module
            and node.module.split(".")[0]
            in (
                "quadtrot_env",
                "controllers",
            )
        ):
            if node.module == "quadtrot_env":
                for a in node.names:
                    sub = ROOT / "quadtrot_env" / f"{a.name}.py"
                    found.add(f"quadtrot_env.{a.name}" if sub.is_file() else "quadtrot_env")
            else:
                found.add(node.module)
    return found


def _modules() -> list[tuple[str, Path]]:
    out = []
    for package in ("quadtrot_env", "controllers", *_subpackages()):
        for path in sorted((ROOT / package.replace(".", "/")).glob("*.py")):
            out.append((package if path.stem == "__init__" else f"{package}.{path.stem}", path))
    return out


def _subpackages() -> list[str]:
    return [f"quadtrot_env.{p.parent.name}" for p in sorted((ROOT / "quadtrot_env").glob("*/__init__.py"))]


@pytest.mark.parametrize(("module", "path"), _modules(), ids=[m for m, _ in _modules()])
def test_a_module_imports_only_its_own_layer_or_lower(module: str, path: Path) -> None:
    own = LAYERS.index(_layer(module))
    upward = sorted(m for m in _imports(path) if LAYERS.index(_layer(m)) > own)
    assert not upward, f"{module} ({LAYERS[own]}) imports {upward} from a layer above it"


def test_every_module_has_a_layer() -> None:
    stems = {p.stem for p in (ROOT / "quadtrot_env").glob("*.py")} | {p.split(".")[1] for p in _subpackages()}
    assert stems == set(MODULE_LAYER), (sorted(stems - set(MODULE_LAYER)), sorted(set(MODULE_LAYER) - stems))


def test_the_layer_check_sees_an_upward_import(tmp_path: Path) -> None:
    bad = tmp_path / "pipeline.py"
    bad.write_text("def f():\n    from controllers.pi_attitude import PIAttitudeController\n")
    assert "controllers.pi_attitude" in _imports(bad)
    assert LAYERS.index(_layer("controllers.pi_attitude")) > LAYERS.index(_layer("quadtrot_env.pipeline"))


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300, check=False
    )


@pytest.mark.slow
def test_the_env_runs_without_the_controllers_and_a_residual_on_the_pi_asks_for_them() -> None:
    """Making and stepping the envs imports no controller; ``base_policy="pi"`` without them is a
    clear error, and Gymnasium's ``"controllers:QuadTrot-v0"`` imports them first."""
    result = _python(
        "import sys, gymnasium as gym, numpy as np, quadtrot_env\n"
        "env = gym.make('QuadTrot-v0', episode_duration=0.5); env.reset(seed=0); env.step(np.zeros(12))\n"
        "vec = gym.make_vec('QuadTrotJoystick-v0', num_envs=2); vec.reset(seed=0)\n"
        "assert not [m for m in sys.modules if m.split('.')[0] == 'controllers'], 'controllers imported'\n"
        "try:\n"
        "    gym.make('QuadTrot-v0', base_policy='pi')\n"
        "except ValueError as e:\n"
        "    print('ERROR', e)\n"
        "env = gym.make('controllers:QuadTrot-v0', base_policy='pi', episode_duration=0.5)\n"
        "env.reset(seed=0); env.step(np.zeros(12)); print('OK')\n"
    )
    assert result.returncode == 0, result.stderr
    assert "ERROR base_policy must be one of ('trot',); got 'pi'" in result.stdout
    assert "import controllers" in result.stdout and result.stdout.rstrip().endswith("OK")
