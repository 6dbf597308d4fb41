"""Expert for task F: grasp the scratch tool's handle from above, carry it over the bed, touch the itch, dwell.

With the tool in the hand, every goal is a goal for the tool's *tip*: the tip's offset in the hand frame is
re-read from the scene each step, and the hand target is the tip target minus that offset rotated into the
target hand orientation. Each itch location has an approach: the horizontal direction the tool points in
(so its handle clears the rest of the body) and a downward pitch; the tip comes in along the skin normal.
"""

from __future__ import annotations

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.experts.base import CLOSE, DT, OPEN, ScriptedExpert, Segment
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.itch_scratch import (
    MATTRESS_TOP,
    TOOL_HANDLE_HALF,
    TOOL_HEAD_RADIUS,
    TOOL_TIP,
    ItchScratchTask,
)

__all__ = ["APPROACH", "RETRY_TURN", "ItchScratchExpert"]

_DOWN = np.array([1.0, 0.0, 0.0, 0.0])  # grip site pointing down, its x axis along world x
GRASP_FROM_TIP = 0.10  # m from the head centre to the grasp point along the handle
SAFE_Z = MATTRESS_TOP + 0.24  # carry height of the hand, above every body part with the tool below it
# The robot's pedestal (a cylinder of radius 0.18 m around x = -0.58, y = 0, its top near the tray) reaches under
# the tray's +y end: a hand across the handle there (its 0.2 m width along world x) lands on the pedestal. Grasp
# the handle no nearer to y = 0 than this, sliding the grasp towards the handle's end when the tool lies high.
GRASP_MAX_Y = -0.085
GRASP_MIN_LOCAL_X = -0.07  # m on the tool's x axis: the furthest along the handle the fingers may close
HAND_Z_RANGE = (MATTRESS_TOP + 0.03, SAFE_Z + 0.15)  # every hand goal stays in the reachable slab over the bed
CLOSED_EMPTY = 0.9  # gripper reading above this: the fingers closed on nothing (on the handle they read ~0.65)
HELD_DIST = 0.05  # m from the grip site to the grasp point on the handle: further, the tool is not in the hand
TIP_GAIN = 1.5  # 1/s, integral gain on the tip's error while touching the itch
TIP_CORRECTION_MAX = 0.04  # m per axis
# A person who sees the hand held up short of the itch tries once more from another angle. On dev scenes the
# assisted failures that reached the itch had a wrist joint at its limit and the hand 55-156 mm from where it
# was sent, where successes stay within 31 mm (results/cpu/itch_retry/); turning the tool and dipping it less frees
# the wrist in some of them.
STUCK_DIST = 0.04  # m from the commanded hand to the real one ..
STUCK_S = 1.0  # .. for this long, going to or at the itch: held up
RETRY_TURN = (30.0, -15.0)  # degrees added to the approach's yaw and pitch on the second try (once an episode)
# Taking over with the open hand down beside the handle (the model came down next to it), a person lifts the hand
# clear before moving over it: the approach's sweep at handle height pushed the tool off its tray onto the
# mattress, between the tray and the patient's thigh, where the hand no longer fits (results/cpu/itch_clear/).
CLEAR_BELOW = 0.05  # m above the grasp point: a hand lower than this ..
CLEAR_XY = 0.10  # m .. and this near the grasp point (horizontally) first rises to the approach's height

# Per itch location: (yaw of the tool's pointing direction in degrees, downward pitch in degrees).
# Yaw 0: the tool points away from the robot (handle towards it); yaw 90: it points towards the head.
APPROACH: dict[str, tuple[float, float]] = {
    "forehead": (0.0, 30.0),
    "chest": (0.0, 30.0),
    "belly": (0.0, 30.0),
    "left_knee": (0.0, 30.0),
    "right_shoulder": (0.0, 30.0),
    "left_upper_arm": (90.0, 30.0),
    "right_upper_arm": (0.0, 30.0),
    "right_elbow": (0.0, 30.0),
    "left_forearm": (90.0, 30.0),
    "right_forearm": (0.0, 30.0),
    "left_hand": (90.0, 30.0),
    "right_hand": (0.0, 30.0),
    "left_thigh": (90.0, 30.0),
    "right_thigh": (0.0, 30.0),
    "right_knee": (0.0, 30.0),
    "left_shin": (90.0, 30.0),
    "right_shin": (0.0, 30.0),
    "left_sole": (0.0, 0.0),  # the hand between the feet
    "right_sole": (0.0, 0.0),
}


def _as_itch(task: Task) -> ItchScratchTask:
    assert isinstance(task, ItchScratchTask), f"the itch expert drives itch_scratch, not {task.name}"
    return task


def _hand_quat(hand_yaw: float, tool_yaw: float, pitch: float) -> FloatArray:
    """A down-pointing hand at world ``hand_yaw`` (of its x axis), tilted so the held tool (pointing at world
    ``tool_yaw``) dips ``pitch`` radians: a rotation about the horizontal axis across the tool."""
    axis = np.array([-np.sin(tool_yaw), np.cos(tool_yaw), 0.0])
    return geo.quat_multiply(geo.quat_from_rotvec(axis * pitch), geo.quat_multiply(geo.quat_from_yaw(hand_yaw), _DOWN))


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


HOME_YAW = np.pi / 2  # the Panda's home hand yaw (x axis along world +y); the fingers close along the hand's x


def _holds_tool(task: ItchScratchTask, grasp_local: FloatArray) -> bool:
    """The handle sits between closed fingers: not fully closed, the grip site near the grasp point."""
    tool = task.tool_pose()
    grasp = tool[:3] + geo.quat_rotate(tool[3:], grasp_local)
    g = task.gripper_state()
    return 0.3 < g < CLOSED_EMPTY and float(np.linalg.norm(task.ee_pose()[:3] - grasp)) < HELD_DIST


_AFTER_GRASP = ("lift", "carry", "approach_itch", "touch", "scratch")


_AT_ITCH = ("approach_itch", "touch", "scratch")


class ItchScratchExpert(ScriptedExpert):
    _grasp_local: FloatArray = np.zeros(3)
    retried = False  # this expert has re-planned its approach to the itch after being held up (``RETRY_TURN``)
    _held_up_s = 0.0

    def act(self, task: Task) -> FloatArray:
        if self._held_up(task):
            self.retried = True
            self.reset(task)
        # A person who sees the grasp miss (or the tool slip) goes back and grasps it again; without this the
        # tip goals (itch minus the tip's offset in the hand) would steer the empty hand far off the bed.
        if (
            self.phase in _AFTER_GRASP
            and isinstance(task, ItchScratchTask)
            and not (self.phase == "lift" and self._p.elapsed < 0.3)  # the fingers are still settling
            and not _holds_tool(task, self._grasp_local)
        ):
            self.reset(task)
        return super().act(task)

    def _held_up(self, task: Task) -> bool:
        """The hand has stayed more than ``STUCK_DIST`` from its command for ``STUCK_S`` on the way to the itch
        (first time only): the arm cannot follow, typically a wrist joint at its limit."""
        if self.retried or self.phase not in _AT_ITCH or self._cmd is None:
            self._held_up_s = 0.0
            return False
        far = float(np.linalg.norm(self._cmd[:3] - task.ee_pose()[:3])) > STUCK_DIST
        self._held_up_s = self._held_up_s + DT if far else 0.0
        return self._held_up_s > STUCK_S

    def plan(self, task: Task) -> list[Segment]:
        t = _as_itch(task)
        r = self.rng
        yaw_deg, pitch_deg = APPROACH[t.itch]
        yaw = np.radians(yaw_deg + r.uniform(-8, 8))
        pitch = np.radians(max(0.0, pitch_deg + r.uniform(-5, 5))) if pitch_deg > 0 else 0.0
        if self.retried:
            yaw += np.radians(RETRY_TURN[0])
            pitch = max(0.0, pitch + np.radians(RETRY_TURN[1]))
        stand_off = float(r.uniform(0.05, 0.08))
        press = float(r.uniform(0.003, 0.006))  # m the tip aims past first contact
        hover = float(r.uniform(0.07, 0.11))
        grasp_dz = float(r.uniform(0.004, 0.008))

        # Fingers (the hand's x axis) across the handle; of the two such yaws take the one that leaves the
        # hand nearest its home yaw once the tool points along ``yaw``.
        tool_yaw0 = float(geo.yaw_of(t.tool_pose()[3:]))
        cands = [tool_yaw0 + np.pi / 2, tool_yaw0 - np.pi / 2]
        grasp_yaw = min(cands, key=lambda b: abs(_wrap(yaw - tool_yaw0 + b - HOME_YAW)))

        def grasp_quat(tk: Task) -> FloatArray:
            turn = float(geo.yaw_of(_as_itch(tk).tool_pose()[3:])) - tool_yaw0  # follow the tool if it turns
            return _hand_quat(_wrap(grasp_yaw + turn), 0.0, 0.0)

        tool0 = t.tool_pose()
        local = np.array([TOOL_TIP[0] - GRASP_FROM_TIP, 0.0, grasp_dz - (TOOL_HEAD_RADIUS - TOOL_HANDLE_HALF[2])])
        axis_y = float(geo.quat_rotate(tool0[3:], np.array([1.0, 0.0, 0.0]))[1])
        y0 = float((tool0[:3] + geo.quat_rotate(tool0[3:], local))[1])
        if axis_y > 0.5 and y0 > GRASP_MAX_Y:  # slide the grasp along the handle, away from the pedestal
            local[0] = max(GRASP_MIN_LOCAL_X, local[0] - (y0 - GRASP_MAX_Y) / axis_y)
        # Re-planned with the tool in the hand (the retry, a take-over mid-carry): it is held where it was grasped.
        # The slide above is for a tool lying on the tray; held high over the bed it would move the grasp point
        # off the hand, and the plan would open the hand to grasp the tool anew, over the patient.
        if _holds_tool(t, self._grasp_local):
            local = self._grasp_local
        self._grasp_local = local

        def grasp_point(tk: Task) -> FloatArray:
            tool = _as_itch(tk).tool_pose()
            return tool[:3] + geo.quat_rotate(tool[3:], local)

        def above_tool(tk: Task) -> FloatArray:
            return np.concatenate([grasp_point(tk) + [0, 0, hover], grasp_quat(tk)])

        # Near the robot's base the arm settles a centimetre or two short of a low target; like a person who
        # sees the offset, the descent corrects it (an integral on the horizontal error, at most 4 cm).
        correction = np.zeros(3)

        def at_tool(tk: Task) -> FloatArray:
            goal = grasp_point(tk)
            err = goal - tk.ee_pose()[:3]
            if float(np.linalg.norm(err[:2])) < 0.05:
                correction[:2] = np.clip(correction[:2] + 1.5 * DT * err[:2], -0.04, 0.04)
            return np.concatenate([goal + correction, grasp_quat(tk)])

        def lifted(tk: Task) -> FloatArray:
            ee = tk.ee_pose()
            return np.concatenate([[ee[0], ee[1], SAFE_Z], ee[3:]])

        def cleared(tk: Task) -> FloatArray:
            # Straight up from wherever the hand is: with a joint at its limit the arm drifts sideways as it
            # rises, and the segment ends once the hand is high enough, not when it is back over its start.
            ee = tk.ee_pose()
            return np.concatenate([ee[:2], [grasp_point(tk)[2] + hover], ee[3:]])

        ee0, grasp0 = t.ee_pose(), grasp_point(t)
        low = ee0[2] < grasp0[2] + CLEAR_BELOW and float(np.linalg.norm(ee0[:2] - grasp0[:2])) < CLEAR_XY

        def hand_for_tip(tk: Task, tip_goal: FloatArray) -> FloatArray:
            it = _as_itch(tk)
            ee = it.ee_pose()
            offset = geo.quat_rotate(geo.quat_conjugate(ee[3:]), it.tool_tip() - ee[:3])  # tip in the hand frame
            # The hand yaw that turns the tool's horizontal direction to ``yaw`` (for a level, down hand).
            phi0 = float(np.arctan2(*geo.quat_rotate(_DOWN, offset)[[1, 0]]))
            hand_q = _hand_quat(_wrap(yaw - phi0), yaw, pitch)
            hand = tip_goal - geo.quat_rotate(hand_q, offset)
            hand[2] = np.clip(hand[2], *HAND_Z_RANGE)
            return np.concatenate([hand, hand_q])

        def itch(tk: Task) -> tuple[FloatArray, FloatArray]:
            pose = _as_itch(tk).itch_pose()
            return pose[:3], geo.quat_rotate(pose[3:], np.array([0.0, 0.0, 1.0]))

        def over_itch(tk: Task) -> FloatArray:
            pos, n = itch(tk)
            tip = pos + n * (TOOL_HEAD_RADIUS + stand_off)
            goal = hand_for_tip(tk, tip)
            goal[2] = max(goal[2], SAFE_Z)
            return goal

        def near_itch(tk: Task) -> FloatArray:
            pos, n = itch(tk)
            return hand_for_tip(tk, pos + n * (TOOL_HEAD_RADIUS + stand_off))

        # Near the edge of the arm's reach the hand settles short of the goal, the tip hovering beside the itch;
        # a person sees it and pushes on: an integral on the tip's error (at most 4 cm per axis).
        tip_correction = np.zeros(3)

        def on_itch(tk: Task) -> FloatArray:
            pos, n = itch(tk)
            tip_goal = pos + n * (TOOL_HEAD_RADIUS - press)
            err = tip_goal - _as_itch(tk).tool_tip()
            if float(np.linalg.norm(err)) < 0.1:
                tip_correction[:] = np.clip(
                    tip_correction + TIP_GAIN * DT * err, -TIP_CORRECTION_MAX, TIP_CORRECTION_MAX
                )
            return hand_for_tip(tk, tip_goal + tip_correction)

        fast, slow = float(r.uniform(0.2, 0.3)), float(r.uniform(0.05, 0.08))
        clear = [Segment("clear", cleared, OPEN, speed=slow * 2, tol=0.01)] if low else []
        pick = [
            *clear,
            Segment("approach", above_tool, OPEN, speed=fast, tol=0.01, curve=0.03),
            Segment("descend", at_tool, OPEN, speed=slow, tol=0.005),
            Segment("grasp", at_tool, CLOSE, speed=slow, dwell=float(r.uniform(0.4, 0.6)), track=False),
            Segment("lift", lifted, CLOSE, speed=slow * 2, tol=0.02, track=False),
        ]
        scratch = [
            Segment("carry", over_itch, CLOSE, speed=fast, tol=0.015, curve=0.03),
            Segment("approach_itch", near_itch, CLOSE, speed=slow * 1.5, tol=0.008),
            Segment("touch", on_itch, CLOSE, speed=slow * 0.6, tol=0.004, timeout=0.3),
            Segment("scratch", on_itch, CLOSE, speed=slow * 0.6, dwell=2.0, timeout=0.3),
        ]
        return scratch if _holds_tool(t, local) else pick + scratch
