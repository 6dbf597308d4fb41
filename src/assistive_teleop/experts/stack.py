"""Expert for task A: grasp the blue block from above, lift, carry over the orange block, lower, release."""

from __future__ import annotations

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.experts.base import CLOSE, OPEN, ScriptedExpert, Segment, closed_on_something, down_grasp_quat
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.stack import BLUE_HALF, ORANGE_HALF

__all__ = ["StackExpert"]


def _holding(task: Task, obj: FloatArray) -> bool:
    """The block sits between closed fingers.

    Held square, the gripper reads ~0.5; held across a corner (a grasp at the wrong yaw, as the models make)
    ~0.3; closed on nothing ~0.99, open ~0. At 0.35, the threshold this had before, a person who took over a
    block carried across its corner opened the gripper and dropped it (results/cpu/continual_v7/).
    """
    return closed_on_something(task) and float(np.linalg.norm(task.ee_pose()[:3] - obj[:3])) < 0.03


def _gap(blue: FloatArray, orange: FloatArray) -> tuple[float, float]:
    """(horizontal offset, height of the blue block's bottom over the orange block's top), metres."""
    return float(np.linalg.norm(blue[:2] - orange[:2])), float(blue[2] - BLUE_HALF - (orange[2] + ORANGE_HALF))


def _stacked(blue: FloatArray, orange: FloatArray) -> bool:
    """The blue block rests on the orange one: centred over its top and sitting on it (within 1 cm)."""
    xy, gap = _gap(blue, orange)
    return xy < ORANGE_HALF and abs(gap) < 0.01


def _just_above(blue: FloatArray, orange: FloatArray) -> bool:
    """The blue block is over the orange one's top, at most 3 cm above it: all that is left is to lower it."""
    xy, gap = _gap(blue, orange)
    return xy < ORANGE_HALF and -0.01 < gap < 0.03


class StackExpert(ScriptedExpert):
    def plan(self, task: Task) -> list[Segment]:
        r = self.rng
        hover = float(r.uniform(0.08, 0.14))
        lift = float(r.uniform(0.10, 0.16))
        grasp_dz = float(r.uniform(-0.004, 0.004))
        place_gap = float(r.uniform(0.003, 0.01))

        def blue(t: Task) -> FloatArray:
            return t.entity_poses()[0]

        def orange(t: Task) -> FloatArray:
            return t.entity_poses()[1]

        def grasp_quat(t: Task) -> FloatArray:
            return down_grasp_quat(t, float(geo.yaw_of(blue(t)[3:])))

        def above_blue(t: Task) -> FloatArray:
            b = blue(t)
            return np.concatenate([b[:3] + [0, 0, hover], grasp_quat(t)])

        def at_blue(t: Task) -> FloatArray:
            b = blue(t)
            return np.concatenate([b[:3] + [0, 0, grasp_dz], grasp_quat(t)])

        # Once grasped, keep the hand's orientation and place by the block's offset in the hand.
        def lifted(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([[ee[0], ee[1], orange(t)[2] + lift], ee[3:]])

        def above_orange(t: Task) -> FloatArray:
            o, ee, b = orange(t), t.ee_pose(), blue(t)
            offset = ee[:3] - b[:3]
            tgt = o[:3] + offset
            tgt[2] = o[2] + lift
            return np.concatenate([tgt, down_grasp_quat(t, float(geo.yaw_of(o[3:])))])

        def on_orange(t: Task) -> FloatArray:
            o, ee, b = orange(t), t.ee_pose(), blue(t)
            offset = ee[:3] - b[:3]
            tgt = o[:3] + offset
            tgt[2] = o[2] + ORANGE_HALF + BLUE_HALF + place_gap + offset[2]
            return np.concatenate([tgt, ee[3:]])

        def retreat(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([ee[:3] + [0, 0, 0.08], ee[3:]])

        fast, slow = float(r.uniform(0.2, 0.3)), float(r.uniform(0.06, 0.1))
        pick = [
            Segment("approach", above_blue, OPEN, speed=fast, tol=0.01, curve=0.04),
            Segment("descend", at_blue, OPEN, speed=slow, tol=0.005),
            Segment("grasp", at_blue, CLOSE, speed=slow, dwell=float(r.uniform(0.4, 0.7))),
        ]
        place = [
            Segment("lift", lifted, CLOSE, speed=slow * 1.5, tol=0.015, track=False),
            Segment("carry", above_orange, CLOSE, speed=fast, tol=0.01, curve=0.03),
            Segment("lower", on_orange, CLOSE, speed=slow, tol=0.006, timeout=1.0, track=False),
            Segment("release", on_orange, OPEN, speed=slow, dwell=float(r.uniform(0.3, 0.5)), timeout=0.5, track=False),
            Segment("retreat", retreat, OPEN, speed=slow, tol=0.02, timeout=1.0, track=False),
        ]
        b, o = blue(task), orange(task)
        holding = _holding(task, b)
        # Taking over with the block already stacked (the robot let go but its fingers still touch the block,
        # so the task is not yet solved): a person lets go if need be and withdraws, rather than picking the
        # block up again and placing it anew (results/cpu/continual_v6/).
        if _stacked(b, o):
            return place[-2:] if holding else place[-1:]
        # Held just above its place (the robot hovering there): lower, release, withdraw; lifting it back to
        # carrying height first is not what a person would do.
        if holding and _just_above(b, o):
            return place[-3:]
        return place if holding else pick + place
