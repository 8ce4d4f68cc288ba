"""Rendering on a machine without a display, with no MUJOCO_GL set (run in clean subprocesses)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from quadtrot_env import display

HEADLESS_SCRIPT = """
import os
import gymnasium as gym
import quadtrot_env
from gymnasium.utils.env_checker import check_env

print("MUJOCO_GL", os.environ.get("MUJOCO_GL"))
env = gym.make("QuadTrot-v0", render_mode="rgb_array", width=64, height=48)
env.reset(seed=0)
frame = env.render()
assert frame.shape == (48, 64, 3) and frame.std() > 5, frame.std()
try:
    gym.make("QuadTrot-v0", render_mode="human")
except RuntimeError as exc:
    print("human:", exc)
check_env(gym.make("QuadTrot-v0", episode_duration=0.5).unwrapped)  # render modes included
print("check_env passed")
"""


def _headless_env() -> dict[str, str]:
    return {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")
    }


@pytest.fixture(scope="module")
def offscreen_backend() -> str:
    backend = display.headless_gl_backend(_headless_env())
    if backend is None:
        pytest.skip("neither libEGL nor libOSMesa loads here: no offscreen rendering to test")
    return backend


def test_backend_choice_respects_the_user_and_a_display(monkeypatch):
    assert display.headless_gl_backend({"MUJOCO_GL": "glfw"}) is None
    if sys.platform.startswith("linux"):
        assert display.headless_gl_backend({"DISPLAY": ":0"}) is None
        assert display.headless_gl_backend({"WAYLAND_DISPLAY": "wayland-0"}) is None
        monkeypatch.setattr(display, "_loads", lambda names: names == display.OSMESA_LIBRARIES)
        assert display.headless_gl_backend({}) == "osmesa"  # EGL missing: OSMesa
        monkeypatch.setattr(display, "_loads", lambda names: False)
        assert display.headless_gl_backend({}) is None
        env: dict[str, str] = {}
        assert display.select_gl_backend(env) is None and env == {}


@pytest.mark.slow
def test_offscreen_rendering_works_with_no_display_and_no_mujoco_gl(offscreen_backend, tmp_path):
    out = subprocess.run(
        [sys.executable, "-c", HEADLESS_SCRIPT], env=_headless_env(), cwd=tmp_path, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"MUJOCO_GL {offscreen_backend}" in out.stdout
    assert "human: render_mode='human' needs a display" in out.stdout  # an exception, not a SIGABRT
    assert "check_env passed" in out.stdout


@pytest.mark.slow
def test_render_command_works_headless_and_writes_outside_docs(offscreen_backend, tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "quadtrot_env.cli", "render"],
        env=_headless_env(),
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    picture = tmp_path / "quadtrot_out" / "anymal_c.png"
    assert picture.stat().st_size > 10_000 and not (tmp_path / "docs").exists()
    assert (tmp_path / out.stdout.strip()).resolve() == picture.resolve()
