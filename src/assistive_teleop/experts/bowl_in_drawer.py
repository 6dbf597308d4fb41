"""Expert for task E: grasp the bowl by its rim on the side facing the robot's way along the cabinet's width,
lift it above the drawer's walls, carry it over the open part of the top drawer, lower it onto the floor,
release and lift the hand away."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.experts.base import CLOSE, OPEN, ScriptedExpert, Segment, down_grasp_quat
from assistive_teleop.experts.carry import hand_goal_for_object, wrap_angle
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.bowl_in_drawer import BOWL_HEIGHT, BOWL_RIM_RADIUS, BowlInDrawerTask
from assistive_teleop.sim.cabinet import FRONT_HALF_Z, INTERIOR_CENTRE, X_FRONT

__all__ = ["BowlInDrawerExpert"]


def _task(task: Task) -> BowlInDrawerTask:
    assert isinstance(task, BowlInDrawerTask), f"BowlInDrawerExpert drives bowl_in_drawer, not {task.name}"
    return task


class BowlInDrawerExpert(ScriptedExpert):
    def plan(self, task: Task) -> list[Segment]:
        r = self.rng
        hover = float(r.uniform(0.07, 0.11))
        grasp_depth = float(r.uniform(0.011, 0.015))  # grip site below the rim
        clear = float(r.uniform(0.03, 0.05))  # bowl's base above the drawer's front panel while carrying
        carry_height = FRONT_HALF_Z - INTERIOR_CENTRE[2] + clear  # above the drawer's floor
        drop = float(r.uniform(0.004, 0.008))  # bowl's base above the floor when let go
        # Where in the drawer: along the open part, and shifted away from the hand so it clears the far wall.
        depth = float(r.uniform(0.07, 0.08))  # the open part is TOP_OPENING = 15 cm long, the bowl 10 cm wide
        side_shift = float(r.uniform(0.03, 0.05))

        t0 = _task(task)
        lateral = geo.quat_rotate(t0.drawer_pose("top")[3:], np.array([0.0, 1.0, 0.0]))
        base = np.array(
            t0.sim.data.body_xpos[t0.sim.model.body_name2id("robot0_base")][:2]
        )  # the robot's base: grasp the rim on the nearer side
        bowl0 = t0.bowl_pose()[:3]
        side = (
            lateral
            if np.linalg.norm(bowl0[:2] + lateral[:2] * 0.05 - base)
            < np.linalg.norm(bowl0[:2] - lateral[:2] * 0.05 - base)
            else -lateral
        )

        def bowl(t: Task) -> FloatArray:
            return _task(t).bowl_pose()

        def rim_point(t: Task) -> FloatArray:
            return bowl(t)[:3] + side * BOWL_RIM_RADIUS

        def grasp_quat(t: Task) -> FloatArray:
            # The fingers close along the grip site's x axis: radially across the wall.
            return down_grasp_quat(t, float(np.arctan2(side[1], side[0])), symmetry=np.pi)

        def above_rim(t: Task) -> FloatArray:
            p = rim_point(t)
            return np.concatenate([p + [0, 0, BOWL_HEIGHT / 2 + hover], grasp_quat(t)])

        def at_rim(t: Task) -> FloatArray:
            p = rim_point(t)
            return np.concatenate([p + [0, 0, BOWL_HEIGHT / 2 - grasp_depth], grasp_quat(t)])

        def drawer_spot(t: Task, height: float) -> FloatArray:
            """World point for the bowl's centre: in the open part of the drawer, ``height`` above its floor."""
            local = np.array([X_FRONT + depth, 0.0, INTERIOR_CENTRE[2] + BOWL_HEIGHT / 2 + height, 0, 0, 0, 1.0])
            spot = geo.pose_compose(_task(t).drawer_pose("top"), local)[:3]
            return spot - side * side_shift

        def lifted(t: Task) -> FloatArray:
            ee, b = t.ee_pose(), bowl(t)
            z = drawer_spot(t, carry_height)[2]
            return np.concatenate([ee[:2], [ee[2] + z - b[2]], ee[3:]])

        def over_drawer(height: float) -> Callable[[Task], FloatArray]:
            def goal(t: Task) -> FloatArray:
                ee, b = t.ee_pose(), bowl(t)
                turn = wrap_angle(float(np.arctan2(side[1], side[0]) - geo.yaw_of(ee[3:])), np.pi)
                return hand_goal_for_object(ee, b, drawer_spot(t, height), turn)

            return goal

        def retreat(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([ee[:3] + [0, 0, 0.1], ee[3:]])

        fast, slow = float(r.uniform(0.2, 0.3)), float(r.uniform(0.06, 0.1))
        pick = [
            Segment("approach", above_rim, OPEN, speed=fast, tol=0.01, curve=0.04),
            Segment("descend", at_rim, OPEN, speed=slow, tol=0.004),
            Segment("grasp", at_rim, CLOSE, speed=slow, dwell=float(r.uniform(0.4, 0.7))),
        ]
        place = [
            Segment("lift", lifted, CLOSE, speed=slow * 1.5, tol=0.015, track=False),
            Segment("carry", over_drawer(carry_height), CLOSE, speed=fast, tol=0.01, curve=0.03),
            Segment("lower", over_drawer(drop), CLOSE, speed=slow, tol=0.005, timeout=1.0),
            Segment(
                "release",
                over_drawer(drop),
                OPEN,
                speed=slow,
                dwell=float(r.uniform(0.3, 0.5)),
                timeout=0.5,
                track=False,
            ),
            Segment("retreat", retreat, OPEN, speed=slow, tol=0.02, timeout=1.0, track=False),
        ]
        return place if _task(task).bowl_grasped() else pick + place
