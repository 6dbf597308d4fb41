"""Goals for carrying a held object: where the hand must go so that the object lands at a target."""

from __future__ import annotations

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.sim.base import FloatArray

__all__ = ["hand_goal_for_object", "wrap_angle"]


def wrap_angle(angle: float, period: float = 2 * np.pi) -> float:
    """``angle`` wrapped into [-period/2, period/2)."""
    return float((angle + period / 2) % period - period / 2)


def hand_goal_for_object(ee: FloatArray, obj_pos: FloatArray, target_pos: FloatArray, turn: float = 0.0) -> FloatArray:
    """Hand pose (7,) that puts a rigidly held object's point ``obj_pos`` at ``target_pos`` after the hand
    turns by ``turn`` rad about world z.

    The object's offset from the hand turns with the hand: target = hand + Rz(turn) (obj - ee). Re-evaluated
    every step from the current scene, the goal is a fixed point of the motion (the remaining turn shrinks as
    the hand turns), and a slip of the object in the fingers is corrected on the way.
    """
    rz = geo.quat_from_yaw(turn)
    offset = geo.quat_rotate(rz, obj_pos[:3] - ee[:3])
    return np.concatenate([target_pos[:3] - offset, geo.quat_multiply(rz, ee[3:])])
