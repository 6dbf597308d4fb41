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

import msgspec
import numpy as np
import pytest

from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.experts import make_expert, run_expert_episode
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim import make_task
from assistive_teleop.teleop.session import ForecastPolicy, Mode, SessionConfig, TeleopSession
from assistive_teleop.train.loop import train
from assistive_teleop.train.presets import TINY
from assistive_teleop.ui.app import TeleopApp
from assistive_teleop.ui.scene import wxyz

CHROMIUM = "/usr/bin/chromium"
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="needs Debian's chromium at /usr/bin/chromium"),
]
SHOTS = os.environ.get("ASSISTIVE_TELEOP_SCREENSHOTS")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(cond: Callable[[], bool], what: str, timeout: float = 60.0) -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if cond():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _pixels(png: bytes) -> np.ndarray:
    import cv2

    bgr = cv2.imdecode(np.frombuffer(png, dtype=np.uint8), cv2.IMREAD_COLOR)
    return bgr[:, :, ::-1].astype(np.int32)  # (H, W, 3) RGB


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
            ws: dict[str, object] = {}
            page.route_web_socket(re.compile(r"^ws://"), lambda route: ws.setdefault("server", route.connect_to_server()))
            page.goto(app.url)
            page.wait_for_selector("canvas", timeout=60_000)
            _wait(lambda: session.controller is not None, "the page to connect")
            _wait(lambda: len(session.rec) >= 30 and session.view().forecast_ee is not None, "robot steps")

            # ---- the scene and both paths are on screen -----------------------------------------------------
            for button in page.locator("[class*=Notification] button").all():
                button.dispatch_event("click")  # the "software WebGL rendering" notice of headless Chromium
            _wait(lambda: len(session.rec) >= 80, "the scene to fade in and the robot to move")
            session.pause()  # a still frame: nothing redraws while we compare screenshots
            time.sleep(2.0)
            shots["robot"] = page.screenshot()
            app.overlay.set_visible(False)
            time.sleep(1.0)
            no_paths = page.screenshot()
            app.overlay.set_visible(True)
            app.mj.set_visible(False)
            time.sleep(1.0)
            no_scene = page.screenshot()
            app.mj.set_visible(True)
            if SHOTS:
                Path(SHOTS).mkdir(parents=True, exist_ok=True)
                for name, png in (("robot", shots["robot"]), ("no_paths", no_paths), ("no_scene", no_scene)):
                    (Path(SHOTS) / f"check_{name}.png").write_bytes(png)
            full, bare, empty = _pixels(shots["robot"]), _pixels(no_paths), _pixels(no_scene)
            # the paths are drawn in EXECUTED_COLOR (yellow) and FORECAST_COLOR (blue)
            assert _yellowish(full) > _yellowish(bare) + 30, "no yellow executed path on screen"
            assert _bluish(full) > _bluish(bare) + 30, "no blue forecast path on screen"
            changed = np.mean(np.any(np.abs(full - empty) > 30, axis=-1))
            assert changed > 0.05, f"the MuJoCo scene covers only {changed:.1%} of the view"
            session.resume()

            # ---- take over, move the gizmo, hand back, save -------------------------------------------------
            page.get_by_role("button", name="Take over (T)").click()
            _wait(lambda: session.mode is Mode.HUMAN and app._gizmo is not None, "human mode with a gizmo")
            n_robot = len(session.rec)
            goal = session.view().target.copy()
            goal[:3] += [0.0, 0.04, 0.06]
            # What the page sends while the gizmo is dragged (viser's TransformControlsUpdateMessage).
            msg = {
                "type": "TransformControlsUpdateMessage",
                "name": "/target_gizmo",
                "wxyz": [float(x) for x in wxyz(goal[3:])],
                "position": [float(x) for x in goal[:3]],
                "owner": session.controller,
            }
            ws["server"].send(msgspec.msgpack.encode(msg))  # type: ignore[attr-defined]
            _wait(lambda: np.allclose(session.view().target[:3], goal[:3], atol=1e-6), "the arm target to reach it")
            page.get_by_role("button", name=re.compile(r"Gripper: close")).click()
            _wait(lambda: session.view().gripper_cmd == 1.0, "the gripper toggle")
            _wait(lambda: len(session.rec) >= n_robot + 25, "human steps")
            time.sleep(0.5)
            shots["human"] = page.screenshot()
            page.get_by_role("button", name="Hand back (H)").click()
            _wait(lambda: session.mode is Mode.ROBOT, "hand back")
            n_handback = len(session.rec)
            _wait(lambda: len(session.rec) >= n_handback + 10, "robot steps after hand-back")
            page.get_by_role("button", name="Save (S)").click()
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
    # the steps the test drove: the human target reached the gizmo pose and the gripper closed
    np.testing.assert_allclose(ep.action_vec[human[-1], :3], goal[:3], atol=1e-6)
    assert ep.action_vec[human[-1], 7] == 1.0
    assert ep.attrs["manual_time_s"] == pytest.approx(len(human) * 0.05)
