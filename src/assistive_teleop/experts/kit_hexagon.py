"""Expert for task C: grasp the hexagon across two flats, lift, turn it to the slot's yaw (mod 60°) over the
slot, line it up, lower it in while holding it, release."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.experts.base import CLOSE, OPEN, ExpertStyle, ScriptedExpert, Segment, down_grasp_quat
from assistive_teleop.experts.carry import hand_goal_for_object
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.kit_hexagon import BOARD_THICKNESS, HEX_HEIGHT, KitHexagonTask, hexagon_in_slot

__all__ = ["KitHexagonExpert"]

SIXTY = np.pi / 3


def _kit(task: Task) -> KitHexagonTask:
    assert isinstance(task, KitHexagonTask), f"KitHexagonExpert drives kit_hexagon, not {task.name}"
    return task


# Gripper reading of a real grasp: on two flats (7 cm) it reads 0.12; open, or jammed across two corners, < 0.04.
HELD_GRIPPER = 0.07


def _wedged(kit: KitHexagonTask) -> bool:
    """The hexagon hangs in the open hand: off any surface and at the fingers, without a grasp contact.

    It is 8.1 cm across its corners and the fingers open to 8 cm, so a hand that comes down on it at the wrong
    yaw can jam it between the open fingers (the models do). Then it rises with the hand, and an expert that
    planned "approach: above the hexagon" climbed after it without end, to 1.8 m (Table 1 scene 2000041).
    """
    h, ee = kit.hexagon_pose(), kit.ee_pose()
    raised = h[2] > kit.slot_pose()[2] + 0.015
    return bool(raised and np.linalg.norm(h[:3] - ee[:3]) < 0.05 and kit.gripper_state() < HELD_GRIPPER)


class KitHexagonExpert(ScriptedExpert):
    def __init__(
        self, rng: np.random.Generator | int = 0, style: ExpertStyle | None = None, slips: float = 0.0
    ) -> None:
        super().__init__(rng, style, slips)
        # The slot leaves 4 mm per side: a careful person steadies the hand (tremor is capped well below that).
        self.style.tremor = min(self.style.tremor, 0.0007)

    def plan(self, task: Task) -> list[Segment]:
        r = self.rng
        hover = float(r.uniform(0.07, 0.12))
        grasp_depth = float(r.uniform(0.011, 0.014))  # grip site below the hexagon's top face
        carry_gap = float(r.uniform(0.025, 0.045))  # hexagon's bottom above the board while carrying
        align_gap = float(r.uniform(0.006, 0.009))

        def hexagon(t: Task) -> FloatArray:
            return _kit(t).hexagon_pose()

        def slot(t: Task) -> FloatArray:
            return _kit(t).slot_pose()

        def grasp_quat(t: Task) -> FloatArray:
            # The fingers close along the grip site's x axis, which points along the gripper's yaw; the
            # hexagon's flat normals lie at its yaw + 30 deg (mod 60).
            return down_grasp_quat(t, float(geo.yaw_of(hexagon(t)[3:])) + SIXTY / 2, symmetry=SIXTY)

        def above_hex(t: Task) -> FloatArray:
            h = hexagon(t)
            return np.concatenate([h[:3] + [0, 0, HEX_HEIGHT / 2 + hover], grasp_quat(t)])

        def at_hex(t: Task) -> FloatArray:
            h = hexagon(t)
            return np.concatenate([h[:3] + [0, 0, HEX_HEIGHT / 2 - grasp_depth], grasp_quat(t)])

        def lifted(t: Task) -> FloatArray:
            ee, h = t.ee_pose(), hexagon(t)
            bottom = h[2] - HEX_HEIGHT / 2
            target_bottom = slot(t)[2] - HEX_HEIGHT / 2 + BOARD_THICKNESS + carry_gap
            return np.concatenate([ee[:2], [ee[2] + target_bottom - bottom], ee[3:]])

        def over_slot(gap: float) -> Callable[[Task], FloatArray]:
            def goal(t: Task) -> FloatArray:
                ee, h, s = t.ee_pose(), hexagon(t), slot(t)
                turn = float(geo.yaw_of(s[3:]) - geo.yaw_of(h[3:]))  # within +-30 deg: the pose is resolved
                target = s[:3] + [0, 0, BOARD_THICKNESS + gap]
                return hand_goal_for_object(ee, h, target, turn)

            return goal

        def seated(t: Task) -> FloatArray:
            return over_slot(0.002 - BOARD_THICKNESS)(t)

        def retreat(t: Task) -> FloatArray:
            ee = t.ee_pose()
            return np.concatenate([ee[:3] + [0, 0, 0.08], ee[3:]])

        fast, slow = float(r.uniform(0.2, 0.3)), float(r.uniform(0.06, 0.1))
        pick = [
            Segment("approach", above_hex, OPEN, speed=fast, tol=0.01, curve=0.04),
            Segment("descend", at_hex, OPEN, speed=slow, tol=0.004),
            Segment("grasp", at_hex, CLOSE, speed=slow, dwell=float(r.uniform(0.4, 0.7))),
        ]
        place = [
            Segment("lift", lifted, CLOSE, speed=slow * 1.5, tol=0.015, track=False),
            Segment("carry", over_slot(carry_gap), CLOSE, speed=fast, tol=0.01, rot_tol=0.1, curve=0.03),
            Segment("align", over_slot(align_gap), CLOSE, speed=slow * 0.5, tol=0.0015, rot_tol=0.03, timeout=2.0),
            Segment("insert", seated, CLOSE, speed=0.03, tol=0.003, timeout=1.0),
            Segment("release", seated, OPEN, speed=0.03, dwell=float(r.uniform(0.3, 0.5)), timeout=0.5, track=False),
            Segment("retreat", retreat, OPEN, speed=slow, tol=0.02, timeout=1.0, track=False),
        ]
        kit = _kit(task)
        # Jammed in the open hand, it goes where the hand goes: carry it to the slot as if held.
        held = _wedged(kit) or (kit.hexagon_grasped() and kit.gripper_state() > HELD_GRIPPER)
        # Taking over with the hexagon already seated: a person lets go if need be and withdraws; re-planning
        # from "lift" would pull it out of the slot and insert it again (the stack expert's fault of
        # results/cpu/continual_v6/).
        if hexagon_in_slot(kit.hexagon_pose(), kit.slot_pose()):
            return place[-2:] if held else place[-1:]
        return place if held else pick + place
