"""Offscreen pictures of a task's scene: ``render_scene(task, path)`` writes a PNG with MuJoCo's renderer.

MuJoCo picks its OpenGL backend when it is first imported, and robosuite asks for EGL, which needs a GPU.
The picture is therefore taken in a child process that imports MuJoCo with software rendering (OSMesa,
Debian package ``libosmesa6``): the current model (as a binary, so runtime changes such as a fixture's
randomised pose are kept) and state go to a temporary folder, the child renders and writes the PNG.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assistive_teleop.errors import SimulationError
from assistive_teleop.sim.base import Task

__all__ = ["FreeCamera", "render_scene"]


@dataclass(frozen=True)
class FreeCamera:
    """A camera orbiting ``lookat``: ``azimuth``/``elevation`` in degrees (MuJoCo's convention), metres."""

    lookat: tuple[float, float, float] = (0.0, 0.0, 0.85)
    distance: float = 1.5
    azimuth: float = 200.0  # looking from the far side of the table towards the robot, a little from the side
    elevation: float = -30.0


def render_scene(
    task: Task,
    path: str | Path,
    width: int = 640,
    height: int = 480,
    camera: str | FreeCamera | None = None,
    timeout_s: float = 120.0,
) -> Path:
    """Render the task's current scene to a PNG at ``path`` and return the path.

    ``camera`` is the name of a camera in the model (robosuite's ``frontview``, ``agentview``, ``birdview``,
    ...) or a ``FreeCamera``; the default is a ``FreeCamera()`` looking at the table.
    """
    if width <= 0 or height <= 0:
        raise SimulationError(f"render size must be positive, got {width}x{height}")
    import mujoco

    model = task.sim.model._model
    data = task.sim.data._data
    if isinstance(camera, str) and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise SimulationError(f"no camera {camera!r} in the {task.name} model; cameras: {', '.join(names)}")
    # The offscreen buffer must hold the picture (robosuite's models declare a small one).
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    cam = camera if camera is not None else FreeCamera()
    with tempfile.TemporaryDirectory(prefix="render_scene_") as tmp:
        model_path = Path(tmp) / "model.mjb"
        mujoco.mj_saveModel(model, str(model_path), None)
        np.savez(
            Path(tmp) / "state.npz",
            qpos=data.qpos,
            qvel=data.qvel,
            mocap_pos=data.mocap_pos,
            mocap_quat=data.mocap_quat,
        )
        cam_arg = (
            cam
            if isinstance(cam, str)
            else ",".join(str(v) for v in (*cam.lookat, cam.distance, cam.azimuth, cam.elevation))
        )
        env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
        cmd = [sys.executable, "-m", "assistive_teleop.sim.render", tmp, str(out), str(width), str(height), cam_arg]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout_s)
        if proc.returncode != 0:
            raise SimulationError(
                f"offscreen rendering failed ({proc.stderr.strip().splitlines()[-1:]}); it needs OSMesa "
                "(apt-get install libosmesa6)"
            )
    return out


def _render_child(folder: str, out: str, width: int, height: int, cam_arg: str) -> None:
    import mujoco
    from PIL import Image

    model = mujoco.MjModel.from_binary_path(str(Path(folder) / "model.mjb"))
    data = mujoco.MjData(model)
    state = np.load(Path(folder) / "state.npz")
    data.qpos[:], data.qvel[:] = state["qpos"], state["qvel"]
    data.mocap_pos[:], data.mocap_quat[:] = state["mocap_pos"], state["mocap_quat"]
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, height=height, width=width)
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    option.geomgroup[1] = 1  # visual geoms only; group 0 holds the collision copies
    if "," in cam_arg:
        x, y, z, dist, az, el = (float(v) for v in cam_arg.split(","))
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = (x, y, z)
        cam.distance, cam.azimuth, cam.elevation = dist, az, el
        renderer.update_scene(data, camera=cam, scene_option=option)
    else:
        renderer.update_scene(data, camera=cam_arg, scene_option=option)
    Image.fromarray(renderer.render()).save(out)
    renderer.close()


if __name__ == "__main__":
    _render_child(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5])
