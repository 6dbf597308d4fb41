"""The README's screenshots of the app: the shipped checkpoint driving a task, then the person driving.

    .venv/bin/python scripts/screenshots.py [--task stack] [--out docs]

Starts the app in-process on a scratch store, opens it in headless Chromium (Debian's, /usr/bin/chromium),
lets the robot drive for a few seconds, pauses it (the panel then says HELD) and saves ``<out>/app.png``
(both paths drawn) and
``<out>/app_human.png`` (after Take over). Writes nothing else.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.sim import make_task
from assistive_teleop.teleop.session import Mode, SessionConfig, TeleopSession, load_forecast_policy
from assistive_teleop.ui.app import TeleopApp


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="stack")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("docs"))
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--robot-seconds", type=float, default=3.0)
    args = ap.parse_args()
    task = make_task(args.task, args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "shots.hdf5"
        store = EpisodeStore.open(path, "a", env_args=task.env_args())
        session = TeleopSession(
            task,
            load_forecast_policy(None, task=args.task),
            store,
            path,
            SessionConfig(seed=args.seed, auto_save=False),
        )
        app = TeleopApp(session, port=8093, shadows=False).start()
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(
                    executable_path=args.chromium, args=["--headless", "--no-sandbox", "--disable-gpu"]
                )
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.goto(app.url)
                page.wait_for_selector("canvas", timeout=60_000)
                t0 = time.time()
                while session.controller is None and time.time() - t0 < 60:
                    time.sleep(0.1)
                session.pause()  # hold the robot while the scene fades in (software WebGL is slow)
                time.sleep(10.0)
                for button in page.locator("[class*=Notification] button").all():
                    button.dispatch_event("click")  # headless Chromium's "software WebGL" notice
                session.resume()
                while session.view().elapsed_s < args.robot_seconds and time.time() - t0 < 120:
                    time.sleep(0.05)
                session.pause()  # a still frame: a screenshot takes seconds with software WebGL
                time.sleep(2.0)
                args.out.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(args.out / "app.png"))
                session.resume()
                # The button as a person clicks it (dispatched: the panel redraws at 20 Hz, and Playwright's
                # click() waits for the element to stop changing).
                page.get_by_role("button", name="Take over (T)").dispatch_event("click")
                while session.mode is not Mode.HUMAN and time.time() - t0 < 180:
                    time.sleep(0.1)
                time.sleep(2.0)
                page.screenshot(path=str(args.out / "app_human.png"))
                browser.close()
        finally:
            app.stop()
            session.close()
            store.close()
    task.close()
    print(f"wrote {args.out / 'app.png'} and {args.out / 'app_human.png'}")


if __name__ == "__main__":
    main()
