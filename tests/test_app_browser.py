"""The app in real headless Chromium: scene and both paths drawn, take over, move the gizmo, hand back, save.

Set ``ASSISTIVE_TELEOP_SCREENSHOTS=DIR`` to keep the screenshots the test takes (the README's come from here).
"""

from __future__ import annotations

import os
import re
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.experts import make_expert, run_expert_episode
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim import make_task
from assistive_teleop.teleop.session import ForecastPolicy, Mode, SessionConfig, TeleopSession
from assistive_teleop.train.loop import train
from assistive_teleop.train.presets import TINY
from assistive_teleop.ui.app import GIZMO_SCALE, TeleopApp
from assistive_teleop.ui.scene import xyzw

CHROMIUM = "/usr/bin/chromium"
# A developer without Chromium skips this test; CI (.ci/run sets ASSISTIVE_TELEOP_REQUIRE_BROWSER=1) must not.
REQUIRE_BROWSER = os.environ.get("ASSISTIVE_TELEOP_REQUIRE_BROWSER") == "1"
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists() and not REQUIRE_BROWSER, reason="needs Debian's chromium at /usr/bin/chromium"
    ),
]
SHOTS = os.environ.get("ASSISTIVE_TELEOP_SCREENSHOTS")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _click(page: Any, name: str | re.Pattern[str]) -> None:
    """Click a panel button as a person would. The buttons send a websocket message, never a navigation, so the
    click does not wait for one: after Save the page loads the next scene, and on a loaded machine Playwright's
    wait for the navigation it thinks the click scheduled ran past its timeout after the click was done (CI)."""
    page.get_by_role("button", name=name).click(no_wait_after=True)


def _wait(cond: Callable[[], bool], what: str, timeout: float = 60.0) -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if cond():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _settled(read: Callable[[], np.ndarray], what: str, quiet: float = 1.0, timeout: float = 30.0) -> np.ndarray:
    """``read()`` once it has not changed for ``quiet`` seconds."""
    t_end = time.monotonic() + timeout
    value, since = read(), time.monotonic()
    while time.monotonic() < t_end:
        time.sleep(0.05)
        now = read()
        if not np.array_equal(now, value):
            value, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return value
    raise AssertionError(f"{what} did not settle within {timeout} s")


def _settled_screenshot(page, timeout: float = 20.0) -> bytes:
    """A screenshot once the page has finished redrawing: two in a row, half a second apart, are identical.

    Software WebGL on a loaded machine can take seconds to show a change; a fixed sleep made this test flaky.
    """
    last = page.screenshot()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        time.sleep(0.5)
        shot = page.screenshot()
        if shot == last:
            return shot
        last = shot
    return last


def _pixels(png: bytes) -> np.ndarray:
    import cv2

    bgr = cv2.imdecode(np.frombuffer(png, dtype=np.uint8), cv2.IMREAD_COLOR)
    return bgr[:, :, ::-1].astype(np.int32)  # (H, W, 3) RGB


def _project(camera, point: np.ndarray, box: dict[str, float]) -> tuple[float, float]:
    """Page coordinates of world ``point`` in the client's view (viser cameras: OpenCV axes, vertical fov)."""
    R = Rotation.from_quat(xyzw(camera.wxyz)).as_matrix()  # camera to world
    pc = R.T @ (np.asarray(point) - camera.position)
    f = 0.5 * box["height"] / np.tan(0.5 * camera.fov)
    return box["x"] + 0.5 * box["width"] + f * pc[0] / pc[2], box["y"] + 0.5 * box["height"] + f * pc[1] / pc[2]


def _yellowish(rgb: np.ndarray) -> int:
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(np.sum((r > 170) & (g > 120) & (r - b > 90) & (g - b > 60)))


def _bluish(rgb: np.ndarray) -> int:
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(np.sum((b > 150) & (b - r > 70) & (b - g > 30)))


@pytest.fixture(scope="module")
def task():
    t = make_task("stack", 0)
    yield t
    t.close()


@pytest.fixture(scope="module")
def forecaster(tmp_path_factory, task) -> Forecaster:
    """A tiny forecaster trained briefly (~10 s) on three stack demonstrations: a real one, just small."""
    eps = [run_expert_episode(task, make_expert("stack", s), s, max_steps=120) for s in (0, 1, 2)]
    out = tmp_path_factory.mktemp("tiny_app")
    train(TINY, eps[:2], eps[2:], out, steps=150, seed=0, record={"data_seeds": {"stack": [0, 1, 2]}}, progress=False)
    return Forecaster.load(out / "best")


def test_take_over_move_hand_back_save_in_chromium(task, forecaster, tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():  # only reached when CI requires the browser test
        pytest.fail(f"no Chromium at {CHROMIUM}: `bash scripts/bootstrap.sh --dev` installs it as root (apt-get)")
    out = tmp_path / "browser.hdf5"
    store = EpisodeStore.open(out, "a", env_args=task.env_args())
    policy = ForecastPolicy(ForecastController(forecaster, t_execute=10))
    session = TeleopSession(task, policy, store, out, SessionConfig(seed=5, auto_save=False))
    app = TeleopApp(session, port=_free_port(), shadows=False).start()
    shots: dict[str, bytes] = {}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=CHROMIUM,
                args=["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"],
            )
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            # Headless Chromium renders the scene in software: on a loaded 2-core machine a click's input events
            # wait behind frames for longer than Playwright's default 30 s (CI, twice, on different buttons).
            page.set_default_timeout(120_000)
            page.goto(app.url)
            page.wait_for_selector("canvas", timeout=60_000)
            _wait(lambda: session.controller is not None, "the page to connect")
            _wait(lambda: len(session.rec) >= 30 and session.view().forecast_ee is not None, "robot steps")

            # ---- the scene and both paths are on screen -----------------------------------------------------
            for button in page.locator("[class*=Notification] button").all():
                button.dispatch_event("click")  # the "software WebGL rendering" notice of headless Chromium
            _wait(lambda: len(session.rec) >= 80, "the scene to fade in and the robot to move")
            session.pause()  # a still frame: nothing redraws while we compare screenshots
            time.sleep(1.0)
            shots["robot"] = page.screenshot()
            # Both paths on their own: the robot and the ghost hidden (nothing can occlude), the camera close.
            v = session.view()
            assert v.forecast_ee is not None
            # Close on the forecast: the tiny test model's forecast is only a few centimetres long.
            centre = np.concatenate([v.forecast_ee, v.past_ee[-5:]]).mean(axis=0)
            camera = next(iter(app.server.get_clients().values())).camera
            camera.position = tuple(centre + np.array([0.05, -0.10, 0.08]))
            camera.look_at = tuple(centre)  # after position: setting the position moves look_at along
            app.mj.set_visible(False)
            app.ghost.frame.visible = False
            time.sleep(1.0)
            paths = _settled_screenshot(page)
            app.overlay.set_visible(False)
            time.sleep(1.0)
            nothing = _settled_screenshot(page)
            app.overlay.set_visible(True)
            app.mj.set_visible(True)
            app.ghost.frame.visible = True
            time.sleep(1.0)
            scene = _settled_screenshot(page)
            if SHOTS:
                Path(SHOTS).mkdir(parents=True, exist_ok=True)
                for name, png in (("paths", paths), ("nothing", nothing), ("scene", scene)):
                    (Path(SHOTS) / f"check_{name}.png").write_bytes(png)
            with_paths, without, full = _pixels(paths), _pixels(nothing), _pixels(scene)
            # the paths are drawn in EXECUTED_COLOR (yellow) and FORECAST_COLOR (blue)
            assert _yellowish(with_paths) > _yellowish(without) + 20, "no yellow executed path on screen"
            assert _bluish(with_paths) > _bluish(without) + 20, "no blue forecast path on screen"
            changed = np.mean(np.any(np.abs(full - with_paths) > 30, axis=-1))
            assert changed > 0.05, f"the MuJoCo scene covers only {changed:.1%} of the view"
            camera.position = tuple(app.server.initial_camera.position)
            camera.look_at = tuple(app.server.initial_camera.look_at)
            time.sleep(1.0)
            session.resume()

            # ---- take over, move the gizmo, hand back, save -------------------------------------------------
            _click(page, "Take over (T)")
            _wait(lambda: session.mode is Mode.HUMAN and app._gizmo is not None, "human mode with a gizmo")
            n_robot = len(session.rec)
            # Drag the gizmo's x arrow by 4 cm with the mouse, as a person would.
            start = session.view().target.copy()
            axis = Rotation.from_quat(start[3:]).as_matrix()[:, 0]  # the gizmo's x axis in the world
            box = page.locator("canvas").first.bounding_box()
            assert box is not None
            grab = start[:3] + 0.6 * GIZMO_SCALE * axis
            a = _project(camera, grab, box)
            b = _project(camera, grab + 0.04 * axis, box)
            page.mouse.move(*a)
            page.mouse.down()
            for k in range(1, 11):
                page.mouse.move(a[0] + (b[0] - a[0]) * k / 10, a[1] + (b[1] - a[1]) * k / 10)
                time.sleep(0.05)
            page.mouse.up()
            _wait(lambda: float((session._human_goal[:3] - start[:3]) @ axis) > 0.02, "the gizmo drag", timeout=30)
            # On a loaded machine the drag's last events can still be arriving: take the goal once it settles.
            goal = _settled(lambda: session._human_goal.copy(), "the gizmo goal")
            _wait(lambda: np.allclose(session.view().target[:3], goal[:3], atol=1e-6), "the arm target to reach it")
            if session.view().gripper_cmd == 1.0:  # the model had already commanded a close: open it first
                _click(page, re.compile(r"Gripper: open"))
                _wait(lambda: session.view().gripper_cmd == 0.0, "the gripper to open")
            _click(page, re.compile(r"Gripper: close"))
            _wait(lambda: session.view().gripper_cmd == 1.0, "the gripper toggle")
            _wait(lambda: len(session.rec) >= n_robot + 25, "human steps")
            time.sleep(0.5)
            shots["human"] = page.screenshot()
            _click(page, "Hand back (H)")
            _wait(lambda: session.mode is Mode.ROBOT, "hand back")
            n_handback = len(session.rec)
            _wait(lambda: len(session.rec) >= n_handback + 10, "robot steps after hand-back")
            _click(page, "Save (S)")
            _wait(lambda: session.saved == 1, "the save")
            browser.close()
    finally:
        app.stop()
        session.close()
        store.close()
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        for name, png in shots.items():
            (Path(SHOTS) / f"app_{name}.png").write_bytes(png)
    with EpisodeStore.open(out) as st:
        ep = st.read(0)
    modes = ep.action_mode
    assert set(modes.tolist()) == {0, 1}
    human = np.flatnonzero(modes == 1)
    assert human[0] >= 30 and len(human) >= 25 and modes[-1] == 0
    assert np.all(np.diff(human) == 1), "one intervention: its steps are contiguous"
    # the steps the test drove: the human target reached the dragged gizmo pose and the gripper closed
    np.testing.assert_allclose(ep.action_vec[human[-1], :3], goal[:3], atol=1e-6)
    assert ep.action_vec[human[-1], 7] == 1.0
    assert ep.attrs["manual_time_s"] == pytest.approx(len(human) * 0.05)
