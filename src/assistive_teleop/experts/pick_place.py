"""Expert for task P: grasp the object across its narrow side, lift it over the bin wall, drop it in its compartment."""

from __future__ import annotations

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.experts.base import CLOSE, OPEN, ScriptedExpert, Segment, down_grasp_quat
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.pick_place import BIN_DEPTH, OBJECT_EXTENTS, PickPlaceTask

__all__ = ["PickPlaceExpert"]

DROPPED_DIST = 0.08  # m between grip site and object centre: the object is no longer in the hand
CARRY_Z = 1.08  # m, grip-site height for the carry: the tallest object (cereal) clears the bin walls
# Per object: (yaw of the fingers' closing axis in the object's frame, its symmetry, grasp height over the origin).
# Fingers close along the grip site's x axis on both Panda and Sawyer; they close across the narrow side.
_GRASP = {
    "Milk": (0.0, np.pi / 2, 0.02),
    "Bread": (np.pi / 2, np.pi, 0.0),
    "Cereal": (np.pi / 2, np.pi, 0.02),
    "Can": (0.0, np.pi / 2, 0.0),
}


def _holding(task: PickPlaceTask) -> bool:
    """The object sits between closed fingers (and is not lying at the bottom of the source bin)."""
    obj = task.object_pose()
    # Open reads ~0 on both robots; Sawyer closed on the 5 cm can reads 0.29.
    return task.gripper_state() > 0.15 and float(np.linalg.norm(task.ee_pose()[:3] - obj[:3])) < 0.05


class PickPlaceExpert(ScriptedExpert):
    def act(self, task: Task) -> FloatArray:
        # A person who sees the object slip out of the hand on the way goes back and grasps it again; without
        # this the carry goal (bin + hand-to-object offset) would chase the hand's growing offset.
        if (
            self.phase in ("carry", "lower")
            and isinstance(task, PickPlaceTask)
            and float(np.linalg.norm(task.ee_pose()[:3] - task.object_pose()[:3])) > DROPPED_DIST
        ):
            self.reset(task)
        return super().act(task)

    def plan(self, task: Task) -> list[Segment]:
        assert isinstance(task, PickPlaceTask), "PickPlaceExpert drives the pick_place task"
        r = self.rng
        name = task.object_name
        yaw_off, symmetry, grasp_dz = _GRASP[name]
        grasp_dz += float(r.uniform(-0.005, 0.005))
        hover = float(r.uniform(0.08, 0.13))
        carry_z = CARRY_Z + float(r.uniform(0.0, 0.04))
        drop_gap = float(r.uniform(0.01, 0.03))  # m between the object's bottom and the bin floor at release
        half_h = OBJECT_EXTENTS[name][2] / 2

        def obj(t: Task) -> FloatArray:
            return task.object_pose()

        def grasp_quat(t: Task) -> FloatArray:
            if name == "Can":  # a cylinder: any yaw grips, keep the hand's
                return down_grasp_quat(t, float(geo.yaw_of(t.ee_pose()[3:])), symmetry=np.pi / 2)
            return down_grasp_quat(t, float(geo.yaw_of(obj(t)[3:])) + yaw_off, symmetry=symmetry)

        def above_obj(t: Task) -> FloatArray:
            o = obj(t)
            return np.concatenate([o[:3] + [0, 0, max(hover, half_h + 0.03)], grasp_quat(t)])

        def at_obj(t: Task) -> FloatArray:
            o = obj(t)
            return np.concatenate([o[:3] + [0, 0, grasp_dz], grasp_quat(t)])

        def lifted(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([[ee[0], ee[1], carry_z], ee[3:]])

        def above_bin(t: Task) -> FloatArray:
            ee, o, b = t.ee_pose(), obj(t), task.bin_pose()
            tgt = b[:3] + (ee[:3] - o[:3])
            tgt[2] = carry_z
            return np.concatenate([tgt, ee[3:]])

        def in_bin(t: Task) -> FloatArray:
            ee, o, b = t.ee_pose(), obj(t), task.bin_pose()
            floor = b[2] - BIN_DEPTH / 2
            tgt = b[:3] + (ee[:3] - o[:3])
            # Lower until the object's bottom is drop_gap above the floor (body origin ~ box centre).
            tgt[2] = floor + half_h + drop_gap + (ee[2] - o[2])
            return np.concatenate([tgt, ee[3:]])

        def retreat(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([[ee[0], ee[1], carry_z], ee[3:]])

        fast, slow = float(r.uniform(0.22, 0.32)), float(r.uniform(0.07, 0.11))
        pick = [
            Segment("approach", above_obj, OPEN, speed=fast, tol=0.012, curve=0.04),
            Segment("descend", at_obj, OPEN, speed=slow, tol=0.006, timeout=1.0),
            Segment("grasp", at_obj, CLOSE, speed=slow, dwell=float(r.uniform(0.5, 0.8)), track=False),
        ]
        place = [
            Segment("lift", lifted, CLOSE, speed=slow * 1.5, tol=0.02, track=False),
            Segment("carry", above_bin, CLOSE, speed=fast, tol=0.015, curve=0.04),
            Segment("lower", in_bin, CLOSE, speed=slow * 1.5, tol=0.01, timeout=1.0, track=False),
            Segment("release", in_bin, OPEN, speed=slow, dwell=float(r.uniform(0.3, 0.5)), timeout=0.5, track=False),
            Segment("retreat", retreat, OPEN, speed=slow * 1.5, tol=0.02, timeout=1.0, track=False),
        ]
        return place if _holding(task) else pick + place
