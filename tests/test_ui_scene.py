"""The MuJoCo → viser scene, the overlays and the panel, without a browser (inline MJCF + a real viser server)."""

from __future__ import annotations

import logging
import socket
import sys

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from assistive_teleop.errors import TeleopInputError
from assistive_teleop.teleop.devices import gizmo_pose, open_spacemouse, parse_spacemouse_report
from assistive_teleop.ui.scene import ForecastOverlay, MujocoScene, _tube, gripper_switches, scene_geoms, wxyz, xyzw

MJCF = """
<mujoco>
  <asset>
    <material name="red" rgba="0.9 0.1 0.1 1"/>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" group="1" rgba="0.3 0.3 0.3 1"/>
    <geom name="wall_back" type="box" size="1 0.01 0.5" pos="0 1 0.5" group="1"/>
    <body name="block" pos="0.1 0.2 0.3">
      <freejoint/>
      <geom name="block_col" type="box" size="0.02 0.03 0.04" group="0"/>
      <geom name="block_vis" type="box" size="0.02 0.03 0.04" group="1" material="red"/>
    </body>
    <body name="ball" pos="0 0 0.5">
      <geom name="ball_vis" type="sphere" size="0.05" group="1" rgba="0 0 1 1"/>
      <geom name="cap_vis" type="capsule" size="0.01 0.05" pos="0.1 0 0" group="1" rgba="0 1 0 0.5"/>
      <geom name="tet_vis" type="mesh" mesh="tet" group="1" rgba="1 1 0 1"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture()
def model_data():
    m = mujoco.MjModel.from_xml_string(MJCF)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def test_visual_geoms_only_with_their_colours_and_sizes(model_data) -> None:
    m, _ = model_data
    geoms = {g.name: g for g in scene_geoms(m)}
    assert set(geoms) == {"floor", "block_vis", "ball_vis", "cap_vis", "tet_vis"}  # no collision geom, no wall
    assert geoms["block_vis"].rgba == pytest.approx((0.9, 0.1, 0.1, 1.0))  # the material's colour
    assert geoms["ball_vis"].rgba == pytest.approx((0.0, 0.0, 1.0, 1.0))
    box = geoms["block_vis"].vertices
    np.testing.assert_allclose(box.max(axis=0) - box.min(axis=0), [0.04, 0.06, 0.08], atol=1e-6)
    ball = geoms["ball_vis"].vertices
    np.testing.assert_allclose(np.linalg.norm(ball, axis=1), 0.05, atol=1e-6)
    tet = geoms["tet_vis"]
    assert len(tet.faces) == m.mesh_facenum[0] and len(tet.vertices) == m.mesh_vertnum[0]
    assert geoms["cap_vis"].rgba[3] == pytest.approx(0.5)
    # all geoms when a model has no visual group
    assert {g.name for g in scene_geoms(m, groups=(5,), hide=())} >= {"block_col", "wall_back"}


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_scene_updates_only_moved_bodies(model_data) -> None:
    import viser

    m, d = model_data
    server = viser.ViserServer(host="127.0.0.1", port=_port(), verbose=False)
    try:
        sc = MujocoScene(server.scene, m)
        assert sc.body_ids == [0, 1, 2]
        assert sc.update(d.xpos, d.xquat) == 3  # first draw places every body
        assert sc.update(d.xpos, d.xquat) == 0  # nothing moved: nothing sent
        d.qpos[0] += 0.05  # the free block slides
        mujoco.mj_forward(m, d)
        assert sc.update(d.xpos, d.xquat) == 1
        np.testing.assert_allclose(sc.frames[1].position, d.xpos[1], atol=1e-6)
        overlay = ForecastOverlay(server.scene)
        overlay.set_past(np.array([[0, 0, 1.0]]))
        pts = np.stack([np.linspace(0, 0.3, 20), np.zeros(20), np.full(20, 1.0)], axis=1)
        grip = (np.arange(20) >= 10).astype(float)
        overlay.set_forecast(pts, grip, current_grip=0.0, spread=np.full(20, 0.01))
        assert overlay.future.points.shape == (19, 2, 3)
        assert len(overlay._marks) == 2  # one "close" mark: a sphere and its label
        np.testing.assert_allclose(overlay._marks[0].position, pts[10], atol=1e-6)
        assert overlay._tube is not None
        overlay.set_forecast(None, None, 0.0)
        assert not overlay.future.visible and not overlay._marks
        # A long episode's path, then the next episode's first steps: the same line, updated in place, and
        # nothing of the old path left (the padding is zero-length segments at the new path's end).
        long = np.stack([np.linspace(0, 0.5, 100), np.zeros(100), np.full(100, 1.0)], axis=1)
        overlay.set_past(long)
        line = overlay.past
        fresh = long[:3] + [0.0, 0.2, 0.0]
        overlay.set_past(fresh)
        assert overlay.past is line
        seg = overlay.past.points
        np.testing.assert_allclose(seg[:2], np.stack([fresh[:-1], fresh[1:]], axis=1), atol=1e-6)
        np.testing.assert_allclose(seg[2:], np.broadcast_to(fresh[-1], seg[2:].shape), atol=1e-6)
    finally:
        server.stop()


def test_gripper_switches_and_tube() -> None:
    assert gripper_switches(np.array([0, 0, 1, 1, 0.0]), current=0.0) == [(2, True), (4, False)]
    assert gripper_switches(np.array([1, 1.0]), current=0.0) == [(0, True)]
    assert gripper_switches(np.array([1, 1.0]), current=1.0) == []
    pts = np.stack([np.linspace(0, 1, 5), np.zeros(5), np.zeros(5)], axis=1)
    verts, faces = _tube(pts, np.full(5, 0.1), sides=8)
    assert verts.shape == (40, 3) and faces.shape == (2 * 4 * 8, 3)
    np.testing.assert_allclose(np.linalg.norm(verts[:, 1:], axis=1), 0.1, atol=1e-6)  # radius about the x axis


def test_gizmo_pose_is_xyzw_and_malformed_input_refused() -> None:
    q = Rotation.from_euler("xyz", [0.3, -0.2, 1.0]).as_quat()  # xyzw
    pose = gizmo_pose([0.1, 0.2, 0.9], wxyz(q))
    np.testing.assert_allclose(pose, np.r_[0.1, 0.2, 0.9, q])
    np.testing.assert_allclose(xyzw(wxyz(q)), q)
    with pytest.raises(TeleopInputError, match="3 numbers"):
        gizmo_pose([0.1, 0.2], [1, 0, 0, 0])
    with pytest.raises(TeleopInputError, match="3 numbers"):
        gizmo_pose(["a", 0, 0], [1, 0, 0, 0])


def test_spacemouse_reports_and_absence() -> None:
    state = np.zeros(6)
    report = bytes([1]) + np.array([350, -175, 0, 0, 0, 700], dtype="<i2").tobytes()
    assert parse_spacemouse_report(report, state) is None
    np.testing.assert_allclose(state, [1.0, -0.5, 0, 0, 0, 1.0])
    assert parse_spacemouse_report(bytes([3, 2]), state) == 2
    assert open_spacemouse(session=None) is None  # no hid module or no device here: the app runs without


def test_without_hidapi_the_app_says_how_to_get_spacemouse_support(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setitem(sys.modules, "hid", None)  # `import hid` raises ImportError
    with caplog.at_level(logging.INFO, logger="assistive_teleop.teleop.devices"):
        assert open_spacemouse(session=None) is None
    assert "bootstrap.sh --spacemouse" in caplog.text


def test_framing_keeps_the_scene_in_view_and_left_of_the_panel() -> None:
    from assistive_teleop.ui.scene import framing

    # The drinking scene: the hand at its start, the cup, and the figure's mouth far out in +y.
    pts = np.array([[-0.10, 0.02, 1.00], [0.04, 0.10, 0.98], [0.00, 0.57, 1.06]])
    position, look_at = framing(pts)
    forward = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    rel = pts - position
    depth, across = rel @ forward, rel @ right
    assert np.all(depth > 0.5)  # in front of the camera, not inside the scene
    assert np.all(np.abs(across / depth) < np.tan(np.radians(35)))  # within the view
    assert np.mean(across / depth) < -0.05  # left of the view's centre: clear of the panel on the right


def test_the_app_offers_exactly_the_tasks_there_are() -> None:
    from typing import get_args

    from assistive_teleop.sim import TASK_NAMES
    from assistive_teleop.ui.app import TaskName

    assert get_args(TaskName) == TASK_NAMES
