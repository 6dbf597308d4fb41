"""Expert for task D: come down on the bottom drawer's vertical bar handle from above, the fingers closing
across it sideways, pull straight out along the drawer's slide, let go and lift the hand away.

The hand stays pointing down the whole time (the robot's home orientation turned to the cabinet's yaw):
a level, forward-pointing hand would drive the Panda's wrist joints to their limits at a turned cabinet.
"""

from __future__ import annotations

import numpy as np

from assistive_teleop.experts.base import CLOSE, CLOSED_ON_NOTHING, OPEN, ScriptedExpert, Segment, down_grasp_quat
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.cabinet import HANDLE_HALF_LEN, CabinetTask
from assistive_teleop.sim.drawer_open import OPEN_THRESHOLD

__all__ = ["DrawerOpenExpert"]


def _cab(task: Task) -> CabinetTask:
    assert isinstance(task, CabinetTask), f"this expert drives a cabinet task, not {task.name}"
    return task


class DrawerOpenExpert(ScriptedExpert):
    drawer = "bottom"

    def plan(self, task: Task) -> list[Segment]:
        r = self.rng
        hover = float(r.uniform(0.06, 0.1))  # grip site above the bar's top end before coming down
        back = float(r.uniform(0.02, 0.04))
        grip_dz = float(r.uniform(-0.006, 0.0))  # grip site near the bar's middle (pads sit 3.6 mm above it)
        pull_to = float(r.uniform(OPEN_THRESHOLD + 0.025, 0.19))
        drawer = self.drawer

        def grasp_quat(t: Task) -> FloatArray:
            lat = _cab(t).lateral_direction()  # the fingers close along the grip site's x axis: sideways
            return down_grasp_quat(t, float(np.arctan2(lat[1], lat[0])), symmetry=np.pi)

        def above_handle(t: Task) -> FloatArray:
            c = _cab(t)
            h = c.handle_pose(drawer)
            # A little out from the cabinet, so the hand turns to the cabinet's yaw clear of its front.
            out = c.pull_direction() * back
            return np.concatenate([h[:3] + out + [0, 0, HANDLE_HALF_LEN[drawer] + hover], grasp_quat(t)])

        def at_handle(t: Task) -> FloatArray:
            h = _cab(t).handle_pose(drawer)
            return np.concatenate([h[:3] + [0, 0, grip_dz], grasp_quat(t)])

        def pulled(t: Task) -> FloatArray:
            c = _cab(t)
            h = c.handle_pose(drawer)
            still = pull_to - c.drawer_opening(drawer)  # the handle's remaining travel
            return np.concatenate([h[:3] + c.pull_direction() * still + [0, 0, grip_dz], grasp_quat(t)])

        def lifted_away(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([ee[:3] + [0, 0, HANDLE_HALF_LEN[drawer] + 0.06], ee[3:]])

        fast, slow = float(r.uniform(0.2, 0.3)), float(r.uniform(0.06, 0.1))
        segments = [
            Segment("approach", above_handle, OPEN, speed=fast, tol=0.01, curve=0.04),
            Segment("descend", at_handle, OPEN, speed=slow, tol=0.004),
            Segment("grasp", at_handle, CLOSE, speed=slow, dwell=float(r.uniform(0.4, 0.7))),
            Segment("pull", pulled, CLOSE, speed=float(r.uniform(0.08, 0.14)), tol=0.01, timeout=1.5),
            Segment("release", pulled, OPEN, speed=slow, dwell=float(r.uniform(0.3, 0.5)), timeout=0.5, track=False),
            Segment("lift_away", lifted_away, OPEN, speed=slow, tol=0.02, timeout=1.0, track=False),
        ]
        # Taking over with the bar already between closed fingers (they read ~0.8 on it): pull.
        grip = task.gripper_state()
        holding = (
            0.5 < grip < CLOSED_ON_NOTHING and float(np.linalg.norm(task.ee_pose()[:3] - at_handle(task)[:3])) < 0.02
        )
        return segments[3:] if holding else segments
