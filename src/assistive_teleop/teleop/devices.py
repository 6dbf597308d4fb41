"""Operator input devices: the browser gizmo (always) and a 3Dconnexion SpaceMouse (when ``hidapi`` and one exist).

The browser is the portable device: viser's transform gizmo gives an absolute target pose (``gizmo_pose``).
A SpaceMouse gives velocities; ``SpaceMouseInput`` integrates them into the session's target at 20 Hz, its
left button toggles the gripper and its right button takes over / hands back. It is optional: ``open_spacemouse``
returns None when ``hid`` cannot be imported (``pip install assistive-teleop[spacemouse]``) or no device is
plugged in, and the app runs on the gizmo alone.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo
from assistive_teleop.errors import TeleopInputError

__all__ = ["SPACEMOUSE_VENDORS", "SpaceMouseInput", "gizmo_pose", "open_spacemouse", "parse_spacemouse_report"]

log = logging.getLogger(__name__)
FloatArray = NDArray[np.float64]
SPACEMOUSE_VENDORS = (0x256F, 0x046D)  # 3Dconnexion, and Logitech for the older 3Dconnexion devices
_FULL_SCALE = 350.0  # raw axis value at full deflection


def gizmo_pose(position: Any, wxyz: Any) -> FloatArray:
    """The target pose (7,: position + xyzw quaternion) of a viser gizmo's ``position`` and ``wxyz``.

    Malformed input (wrong length, non-numbers) raises ``TeleopInputError``; range checks are the session's.
    """
    try:
        p = np.asarray(position, dtype=np.float64).reshape(3)
        q = np.asarray(wxyz, dtype=np.float64).reshape(4)
    except (TypeError, ValueError) as e:
        raise TeleopInputError(f"gizmo pose must be 3 numbers + 4 numbers, got {position!r}, {wxyz!r}") from e
    return np.concatenate([p, np.roll(q, -1)])


def parse_spacemouse_report(report: bytes | list[int], state: FloatArray) -> int | None:
    """Update ``state`` (6,: translation, rotation in [-1, 1]) from one HID report; returns buttons if a button
    report. Report 1 carries translation (or all six axes on newer devices), 2 rotation, 3 buttons."""
    data = bytes(report)
    if len(data) < 2:
        return None

    def axes(buf: bytes) -> FloatArray:
        raw = np.frombuffer(buf[: 2 * (len(buf) // 2)], dtype="<i2").astype(np.float64)
        return np.clip(raw / _FULL_SCALE, -1.0, 1.0)

    kind = data[0]
    if kind == 1:
        a = axes(data[1:13])
        state[: len(a)] = a[:6]
    elif kind == 2:
        state[3:6] = axes(data[1:7])[:3]
    elif kind == 3:
        return int(data[1])
    return None


class SpaceMouseInput:
    """Reads a SpaceMouse in a thread and nudges ``session``'s target while a human drives."""

    def __init__(self, device: Any, session: Any, speed: float = 0.15, rot_speed: float = 0.8) -> None:
        self.device = device
        self.session = session
        self.speed, self.rot_speed = speed, rot_speed
        self.state = np.zeros(6)
        self._buttons = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="spacemouse", daemon=True)
        self._thread.start()

    def _apply(self, dt: float) -> None:
        from assistive_teleop.teleop.session import Mode

        v = self.session.view()
        if v.mode is not Mode.HUMAN or v.paused or not np.any(np.abs(self.state) > 0.05):
            return
        target = v.target.copy()
        target[:3] += self.state[:3] * self.speed * dt
        dq = geo.quat_from_rotvec(self.state[3:] * self.rot_speed * dt)
        target[3:] = geo.quat_multiply(dq, target[3:])
        try:
            self.session.set_target(target)
        except TeleopInputError as e:
            log.info("SpaceMouse target refused: %s", e)

    def _on_buttons(self, buttons: int) -> None:
        from assistive_teleop.teleop.session import Mode

        pressed = buttons & ~self._buttons
        self._buttons = buttons
        try:
            if pressed & 1:
                self.session.toggle_gripper()
            if pressed & 2:
                if self.session.view().mode is Mode.HUMAN:
                    self.session.hand_back()
                else:
                    self.session.take_over()
        except TeleopInputError as e:
            log.info("SpaceMouse button refused: %s", e)

    def _run(self) -> None:
        dt = 0.05
        while not self._stop.wait(dt):
            try:
                while True:
                    report = self.device.read(16)
                    if not report:
                        break
                    buttons = parse_spacemouse_report(report, self.state)
                    if buttons is not None:
                        self._on_buttons(buttons)
            except OSError as e:
                log.warning("SpaceMouse read failed (%s); it is ignored from now on", e)
                return
            self._apply(dt)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        with contextlib.suppress(OSError):
            self.device.close()


def open_spacemouse(session: Any) -> SpaceMouseInput | None:
    """A ``SpaceMouseInput`` on the first SpaceMouse found, or None (no ``hid`` module, or no device)."""
    try:
        import hid  # type: ignore[import-not-found,unused-ignore]
    except ImportError as e:
        log.info(
            "no SpaceMouse support (%s: bash scripts/bootstrap.sh --spacemouse, or pip install "
            "'assistive-teleop[spacemouse]'); using the browser gizmo",
            e,
        )
        return None
    try:
        found = [d for d in hid.enumerate() if d.get("vendor_id") in SPACEMOUSE_VENDORS]
        if not found:
            return None
        dev = hid.device()
        dev.open_path(found[0]["path"])
        dev.set_nonblocking(True)
    except (OSError, AttributeError) as e:
        log.warning("a SpaceMouse is present but could not be opened (%s); using the browser gizmo only", e)
        return None
    log.info("SpaceMouse: %s", found[0].get("product_string", "device"))
    return SpaceMouseInput(dev, session)
