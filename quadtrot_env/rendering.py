"""Still pictures of the robot from MuJoCo's offscreen renderer."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from quadtrot_env.model import load_model

PICTURE_SIZE = (960, 540)


def render_robot_picture(out: str | Path, xml_file: str | Path | None = None) -> Path:
    """Render the robot standing in its walking posture to a PNG; returns the path."""
    import imageio.v2 as imageio

    model = load_model(xml_file)
    data = mujoco.MjData(model)
    key = model.key("home").id if model.nkey else None
    if key is not None:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    width, height = PICTURE_SIZE
    model.vis.global_.offwidth, model.vis.global_.offheight = (
        max(width, model.vis.global_.offwidth),
        max(height, model.vis.global_.offheight),
    )
    camera = mujoco.MjvCamera()
    camera.lookat[:] = data.xpos[model.body("base").id] - np.array([0.0, 0.0, 0.2])
    camera.distance, camera.azimuth, camera.elevation = 2.2, 140.0, -15.0
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera)
        pixels = renderer.render()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(path, pixels)
    return path
