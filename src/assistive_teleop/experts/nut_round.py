"""Expert for task B: grasp the round nut by its handle, lift it over the peg, lower it down the peg, release."""

from __future__ import annotations

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.experts.base import CLOSE, OPEN, ScriptedExpert, Segment, closed_on_something, down_grasp_quat
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.nut_round import NutRoundTask

__all__ = ["NutRoundExpert"]

PEG_TOP_CLEARANCE = 0.05  # m the nut's centre rises above the peg's top before it moves over it
RELEASE_Z = 0.86  # m, nut-centre height at release: under robosuite's success height (table + 5 cm = 0.87)


LIFTED_Z = 0.85  # m, nut-centre height: above it the nut is off the table (it rests at 0.83)


def _holding(task: NutRoundTask) -> bool:
    """The nut is in the closed hand: by its handle, or (as the models grasp it) anywhere on its ring, lifted.

    The expert's own handle grasps read 0.39-0.61 and a hand closed on nothing 0.99. Before, only a grasp
    within 3 cm of the handle with the gripper above 0.3 counted: a person who took over a nut the model held
    by its ring (4 cm from the handle, reading 0.7) opened the hand to pick it anew and dropped it.
    """
    if not closed_on_something(task):
        return False
    ee = task.ee_pose()[:3]
    by_handle = float(np.linalg.norm(ee - task.handle_pose()[:3])) < 0.03
    centre = task.nut_centre()[:3]
    by_ring = centre[2] > LIFTED_Z and float(np.linalg.norm(ee - centre)) < 0.06
    return by_handle or by_ring


class NutRoundExpert(ScriptedExpert):
    def plan(self, task: Task) -> list[Segment]:
        assert isinstance(task, NutRoundTask), "NutRoundExpert drives the nut_round task"
        r = self.rng
        hover = float(r.uniform(0.06, 0.11))
        grasp_dz = float(r.uniform(0.0, 0.006))
        clearance = PEG_TOP_CLEARANCE + float(r.uniform(0.0, 0.04))

        def handle(t: Task) -> FloatArray:
            return task.handle_pose()

        def grasp_quat(t: Task) -> FloatArray:
            # Fingers (grip-site x) close across the handle's width, the nut's y axis.
            return down_grasp_quat(t, float(geo.yaw_of(handle(t)[3:])) + np.pi / 2, symmetry=np.pi)

        def above_handle(t: Task) -> FloatArray:
            return np.concatenate([handle(t)[:3] + [0, 0, hover], grasp_quat(t)])

        def at_handle(t: Task) -> FloatArray:
            return np.concatenate([handle(t)[:3] + [0, 0, grasp_dz], grasp_quat(t)])

        def peg_top(t: Task) -> float:
            return float(task.peg_pose()[2] + 0.1)

        def lifted(t: Task) -> FloatArray:
            ee, c = t.ee_pose(), task.nut_centre()
            return np.concatenate([[ee[0], ee[1], peg_top(t) + clearance + (ee[2] - c[2])], ee[3:]])

        def over_peg(t: Task) -> FloatArray:
            ee, c, p = t.ee_pose(), task.nut_centre(), task.peg_pose()
            tgt = p[:3] + (ee[:3] - c[:3])
            tgt[2] = peg_top(t) + clearance + (ee[2] - c[2])
            return np.concatenate([tgt, ee[3:]])

        def down_peg(t: Task) -> FloatArray:
            ee, c, p = t.ee_pose(), task.nut_centre(), task.peg_pose()
            tgt = p[:3] + (ee[:3] - c[:3])
            tgt[2] = RELEASE_Z + (ee[2] - c[2])
            return np.concatenate([tgt, ee[3:]])

        def retreat(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([[ee[0], ee[1], peg_top(t) + 0.05], ee[3:]])

        fast, slow = float(r.uniform(0.2, 0.3)), float(r.uniform(0.06, 0.1))
        pick = [
            Segment("approach", above_handle, OPEN, speed=fast, tol=0.01, curve=0.04),
            Segment("descend", at_handle, OPEN, speed=slow, tol=0.005, timeout=1.0),
            Segment("grasp", at_handle, CLOSE, speed=slow, dwell=float(r.uniform(0.4, 0.7)), track=False),
        ]
        place = [
            Segment("lift", lifted, CLOSE, speed=slow * 1.5, tol=0.015, track=False),
            Segment("carry", over_peg, CLOSE, speed=fast, tol=0.005, curve=0.03),
            Segment("lower", down_peg, CLOSE, speed=slow, tol=0.006, timeout=1.0),
            Segment("release", down_peg, OPEN, speed=slow, dwell=float(r.uniform(0.3, 0.5)), timeout=0.5, track=False),
            Segment("retreat", retreat, OPEN, speed=slow, tol=0.02, timeout=1.0, track=False),
        ]
        return place if _holding(task) else pick + place
