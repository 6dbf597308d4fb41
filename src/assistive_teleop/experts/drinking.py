"""Expert for task G: grasp the mug from the side, lift it, bring the straw's tip to the mouth and hold it.

The hand points horizontally (fingers closing across the mug, the hand's y axis up). Once the mug is held,
goals are goals for the straw's tip: its offset in the hand frame is re-read each step and the hand target is
the tip target minus that offset rotated into the target hand orientation. On the way the hand turns about
the vertical so that the straw leans towards the face.
"""

from __future__ import annotations

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.experts.base import CLOSE, OPEN, ScriptedExpert, Segment
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.drinking import MUG_HALF_HEIGHT, DrinkingTask

__all__ = ["DrinkingExpert", "side_grasp_quat"]

_ROBOT_BASE_XY = np.array([-0.56, 0.0])


def side_grasp_quat(yaw: float) -> FloatArray:
    """Hand pointing horizontally at world ``yaw``: z axis forward, y axis down, fingers (x) closing sideways.

    (With the y axis up instead the Panda's wrist runs into its joint limits over most of this workspace.)
    """
    from scipy.spatial.transform import Rotation

    z = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    y = np.array([0.0, 0.0, -1.0])
    x = np.cross(y, z)
    return geo.quat_canonical(Rotation.from_matrix(np.stack([x, y, z], axis=1)).as_quat())


def _as_drinking(task: Task) -> DrinkingTask:
    assert isinstance(task, DrinkingTask), f"the drinking expert drives drinking, not {task.name}"
    return task


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


class DrinkingExpert(ScriptedExpert):
    def plan(self, task: Task) -> list[Segment]:
        t = _as_drinking(task)
        r = self.rng
        back_off = float(r.uniform(0.09, 0.12))
        grasp_dz = float(r.uniform(0.005, 0.015))
        lift = float(r.uniform(0.12, 0.16))
        in_front = float(r.uniform(0.006, 0.012))  # m the tip stops short of the mouth, along the face normal
        pre = float(r.uniform(0.06, 0.09))

        mug0 = t.mug_pose()
        straw_yaw0 = float(geo.yaw_of(mug0[3:]))
        # The hand reaches the mouth pointing a little past the radial direction from the robot's base (the
        # Panda's wrist is comfortable there) and turns on the way by as much as the straw needs to lean
        # towards the face (+y), within 25 deg of it; the rest of the turn is taken at the grasp.
        mouth_rel = t.mouth_pose()[:2] - _ROBOT_BASE_XY
        final_yaw = float(np.arctan2(mouth_rel[1], mouth_rel[0])) + np.radians(10.0) + float(r.uniform(-0.08, 0.08))
        mug_rel = mug0[:2] - _ROBOT_BASE_XY
        natural_turn = final_yaw - float(np.arctan2(mug_rel[1], mug_rel[0]))
        ideal_turn = _wrap(np.pi / 2 - straw_yaw0)
        turn = float(np.clip(natural_turn, ideal_turn - np.radians(25), ideal_turn + np.radians(25)))
        grasp_yaw = final_yaw - turn
        final_q = side_grasp_quat(final_yaw)

        def mug(tk: Task) -> FloatArray:
            return _as_drinking(tk).mug_pose()

        def grasp_point(tk: Task) -> FloatArray:
            return mug(tk)[:3] + np.array([0.0, 0.0, grasp_dz])

        def behind_mug(tk: Task) -> FloatArray:
            fwd = np.array([np.cos(grasp_yaw), np.sin(grasp_yaw), 0.0])
            return np.concatenate([grasp_point(tk) - back_off * fwd, side_grasp_quat(grasp_yaw)])

        def at_mug(tk: Task) -> FloatArray:
            return np.concatenate([grasp_point(tk), side_grasp_quat(grasp_yaw)])

        def lifted(tk: Task) -> FloatArray:
            ee = tk.ee_pose()
            return np.concatenate([[ee[0], ee[1], 0.8 + 2 * MUG_HALF_HEIGHT + lift], ee[3:]])

        def hand_for_tip(tk: Task, tip_goal: FloatArray) -> FloatArray:
            d = _as_drinking(tk)
            ee = d.ee_pose()
            offset = geo.quat_rotate(geo.quat_conjugate(ee[3:]), d.straw_tip() - ee[:3])
            return np.concatenate([tip_goal - geo.quat_rotate(final_q, offset), final_q])

        def mouth(tk: Task) -> tuple[FloatArray, FloatArray]:
            pose = _as_drinking(tk).mouth_pose()
            return pose[:3], geo.quat_rotate(pose[3:], np.array([0.0, 0.0, 1.0]))

        def before_mouth(tk: Task) -> FloatArray:
            pos, n = mouth(tk)
            return hand_for_tip(tk, pos + n * (in_front + pre))

        def at_mouth(tk: Task) -> FloatArray:
            pos, n = mouth(tk)
            return hand_for_tip(tk, pos + n * in_front)

        fast, slow = float(r.uniform(0.18, 0.26)), float(r.uniform(0.05, 0.08))
        pick = [
            Segment("approach", behind_mug, OPEN, speed=fast, tol=0.01, curve=0.03),
            Segment("reach", at_mug, OPEN, speed=slow, tol=0.005),
            Segment("grasp", at_mug, CLOSE, speed=slow, dwell=float(r.uniform(0.4, 0.6))),
            Segment("lift", lifted, CLOSE, speed=slow * 1.5, tol=0.015, track=False),
        ]
        serve = [
            Segment("carry", before_mouth, CLOSE, speed=fast * 0.8, tol=0.012, curve=0.03),
            Segment("offer", at_mouth, CLOSE, speed=slow * 0.6, tol=0.004, timeout=0.5),
            Segment("hold", at_mouth, CLOSE, speed=slow * 0.6, dwell=2.0, timeout=0.5),
        ]
        # Closed on the mug the fingers read about 0.2 (it is wide), closed on nothing 1.
        holding = t.gripper_state() > 0.1 and float(np.linalg.norm(t.ee_pose()[:3] - t.mug_pose()[:3])) < 0.05
        return serve if holding else pick + serve
