"""Scripted experts: closed-loop waypoint planners in end-effector space with human-like variation.

An expert is a list of ``Segment``s planned from the *current* scene (so it can start mid-episode, which is
how the simulated operator takes over). Each segment's goal is re-read from the scene every step, so the
expert tracks objects that move. The commanded target moves towards the goal with a trapezoidal speed
profile; the seed sets the person's tempo, the curvature of approach paths, small pauses and a slow hand
tremor, so demonstrations vary the way tele-operated ones do.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.errors import ConfigError
from assistive_teleop.sim.base import CONTROL_FREQ, Task

__all__ = [
    "CLOSE",
    "CLOSED_ON_NOTHING",
    "OPEN",
    "ExpertStyle",
    "ScriptedExpert",
    "Segment",
    "closed_on_something",
    "down_grasp_quat",
]

FloatArray = NDArray[np.float64]
DT = 1.0 / CONTROL_FREQ
OPEN, CLOSE = 0.0, 1.0
# A gripper reading above this: the fingers closed on nothing (they read 0.97-0.99 then). Closed on the tasks'
# objects the grip reads at most 0.91 (the bowl's rim), measured on training seeds 0-2 of every task.
CLOSED_ON_NOTHING = 0.95


def closed_on_something(task: Task, at_least: float = 0.2) -> bool:
    """The fingers are closed on an object: the gripper reads between ``at_least`` and 0.9 (open ~0, closed on
    nothing ~0.99). Held across a corner or by an odd part, objects read as little as 0.3 (stack, nut)."""
    return at_least < task.gripper_state() < 0.9


# Slips of the hand for recovery data (``ScriptedExpert(slips=...)``): how often per second of free-space
# motion, and over how long each pushes the hand off its path.
SLIP_RATE = 0.5
SLIP_S = 0.4
# A nudge's plan (``ScriptedExpert.shortcut``) goes straight to a waypoint the hand is within this of (m).
NEAR_GOAL = 0.025


@dataclass
class Segment:
    """Move the end effector to ``goal(task)`` holding ``gripper``, then wait ``dwell`` seconds."""

    name: str
    goal: Callable[[Task], FloatArray]  # world target pose (7,), re-evaluated every step
    gripper: float
    speed: float = 0.25  # m/s cruise speed of the commanded target
    tol: float = 0.006  # m: the segment ends when the real end effector is this close to the goal
    rot_tol: float = 0.08  # rad
    dwell: float = 0.0  # s to wait once there (e.g. while the fingers close)
    curve: float = 0.0  # m: peak sideways bow of the path (human-like approach), 0 for a straight line
    track: bool = True  # re-read the goal every step; False freezes it at the segment's start (EE-relative goals)
    timeout: float = 2.0  # s at the goal: stop waiting for tolerance and move on (contact can block arrival)


@dataclass
class ExpertStyle:
    """The seed's 'person': tempo, path curvature, pauses, tremor. Drawn once per episode."""

    tempo: float = 1.0  # multiplies every cruise speed
    curve_scale: float = 0.0  # m, scale of approach-path bows
    pause_prob: float = 0.0  # chance of a short hesitation after a segment
    tremor: float = 0.0  # m, std of the slow positional wobble of the hand
    accel: float = 0.8  # m/s^2 of the commanded target

    @classmethod
    def draw(cls, rng: np.random.Generator) -> ExpertStyle:
        return cls(
            tempo=float(rng.uniform(0.7, 1.3)),
            curve_scale=float(rng.uniform(0.0, 0.05)),
            pause_prob=float(rng.uniform(0.0, 0.35)),
            tremor=float(rng.uniform(0.0, 0.0015)),
            accel=float(rng.uniform(0.5, 1.0)),
        )


@dataclass
class _Progress:
    index: int = 0
    start_pose: FloatArray | None = None
    elapsed: float = 0.0
    at_goal: float = 0.0
    arrived_for: float = 0.0
    pause_left: float = 0.0
    goal: FloatArray | None = None
    curve_dir: FloatArray = field(default_factory=lambda: np.zeros(3))


class ScriptedExpert(ABC):
    """Base class: subclasses implement ``plan(task)``; ``act(task)`` streams smooth absolute targets."""

    def __init__(
        self, rng: np.random.Generator | int = 0, style: ExpertStyle | None = None, slips: float = 0.0
    ) -> None:
        """``slips``: m, the size of the hand's slips during free-space moves (0: none). A slip pushes the
        commanded hand off its path over ``SLIP_S``, about ``SLIP_RATE`` times per second of approach or carry
        (segments with a ``curve``), and the expert then corrects from wherever the hand is: DART-style
        recovery data (Laskey et al. 2017) for a model that must react, not replay. Slips have their own
        generator, so an expert without them draws exactly what it drew before they existed. ``slipping`` says
        whether the last ``act`` pushed the hand off its path (``run_expert_episode`` records those steps as
        ``ActionMode.ROBOT``: behaviour not to learn, whose correction is)."""
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.style = style if style is not None else ExpertStyle.draw(self.rng)
        if slips < 0:
            raise ConfigError(f"slips must be >= 0 (metres), got {slips}")
        self.slips = slips
        self._slip_rng = np.random.default_rng(self.rng.integers(1 << 31)) if slips > 0 else None
        self._slip_left = 0
        self._slip_velocity = np.zeros(3)
        self.slipping = False
        self.segments: list[Segment] = []
        self._p = _Progress()
        self._cmd: FloatArray | None = None
        self._speed = 0.0
        self._tremor = np.zeros(3)

    @abstractmethod
    def plan(self, task: Task) -> list[Segment]:
        """The segments that finish the task from the current scene (they may skip what is already done)."""

    def reset(self, task: Task, shortcut: bool = False) -> None:
        """(Re)plan from the current scene; call at the start of an episode or when taking over mid-episode.

        ``shortcut``: continue from where the hand is instead of from the plan's first waypoint, as a person
        nudging the robot would (see ``shortcut``).
        """
        self.segments = self.plan(task)
        if shortcut:
            self.segments = self.shortcut(task, self.segments)
        self._cmd = task.ee_pose()
        self._speed = 0.0
        self._start_segment(task, 0)

    @staticmethod
    def shortcut(task: Task, segments: list[Segment]) -> list[Segment]:
        """``segments`` without the leading waypoints that would be a detour from where the hand is now.

        Among the leading segments with the same gripper command, skip to the last one, k, whose goal the hand
        is already closer to than the waypoint before it (goal k-1) is, and which it sees from above (its
        horizontal offset no larger than its height above the goal, so the straight way there comes down on
        it rather than sweeping sideways through it) or is within ``NEAR_GOAL`` of. Taking over with the block
        held a few centimetres above its place, the plan lowers it there instead of lifting it back to carrying
        height first; held a centimetre above it and a centimetre to the side, it moves it there directly. It reads each
        leading goal once, so a goal with a correction integral (itch scratching's) takes one step of it early.
        """
        if len(segments) < 2:
            return segments
        ee = task.ee_pose()[:3]
        first = 0
        for k in range(1, len(segments)):
            if segments[k].gripper != segments[0].gripper:
                break
            goal, before = segments[k].goal(task)[:3], segments[k - 1].goal(task)[:3]
            d = ee - goal
            dist = float(np.linalg.norm(d))
            from_above = float(np.linalg.norm(d[:2])) <= float(d[2])
            if (from_above or dist < NEAR_GOAL) and dist < float(np.linalg.norm(before - goal)):
                first = k
        return segments[first:]

    def duration_s(self, task: Task, segments: list[Segment]) -> float:
        """About how long ``segments`` (a plan from the current scene) take this expert, in seconds.

        Each segment: its path from the previous goal at this expert's cruise speed, plus its dwell. Goals are
        read from the scene as it is now, so the estimate is rough once objects will have moved; the operator
        uses it with a safety factor.
        """
        pos, total = task.ee_pose()[:3], 0.0
        for seg in segments:
            goal = seg.goal(task)[:3]
            total += float(np.linalg.norm(goal - pos)) / (seg.speed * self.style.tempo) + seg.dwell
            pos = goal
        return total

    @property
    def done(self) -> bool:
        return self._p.index >= len(self.segments)

    @property
    def segments_done(self) -> int:
        """How many segments of the current plan are finished."""
        return self._p.index

    @property
    def phase(self) -> str:
        return self.segments[self._p.index].name if not self.done else "done"

    def _start_segment(self, task: Task, index: int) -> None:
        self._p = _Progress(index=index, start_pose=None if self._cmd is None else self._cmd.copy())
        if index < len(self.segments) and self.segments[index].curve > 0:
            d = self.rng.normal(size=3)
            d[2] = abs(d[2])  # bow upwards or sideways, never into the table
            self._p.curve_dir = d / (np.linalg.norm(d) + 1e-9)

    def act(self, task: Task) -> FloatArray:
        """The next absolute action (8,) for ``task``."""
        if self._cmd is None:
            self.reset(task)
        assert self._cmd is not None
        self.slipping = False
        if self.done:
            return spec.pack_action(self._cmd, self.segments[-1].gripper if self.segments else OPEN)
        seg = self.segments[self._p.index]
        p = self._p
        p.elapsed += DT
        if p.goal is None or seg.track:
            p.goal = seg.goal(task)
        goal = p.goal
        if p.pause_left > 0:  # a hesitation: hold the commanded pose
            p.pause_left -= DT
            return self._emit(seg)
        self._slip(seg)
        # Cruise towards the goal with bounded acceleration and deceleration (trapezoidal profile).
        to_goal = goal[:3] - self._cmd[:3]
        dist = float(np.linalg.norm(to_goal))
        v_max = seg.speed * self.style.tempo
        v_stop = np.sqrt(2 * self.style.accel * dist)  # speed from which we can still stop at the goal
        self._speed = min(v_max, v_stop, self._speed + self.style.accel * DT)
        step = min(dist, self._speed * DT)
        if dist > 1e-9:
            self._cmd[:3] += to_goal / dist * step
        # Orientation: cover the remaining angle in proportion to the remaining distance (at least 1.5 rad/s).
        frac = 1.0 if dist < 1e-6 else min(1.0, max(step / dist, 1.5 * DT))
        self._cmd[3:] = geo.quat_slerp(self._cmd[3:], goal[3:], frac)
        # Arrival is judged on the real end effector, not the command.
        ee = task.ee_pose()
        pos_err = float(np.linalg.norm(ee[:3] - goal[:3]))
        rot_err = float(np.linalg.norm(geo.quat_to_rotvec(geo.quat_multiply(geo.quat_conjugate(goal[3:]), ee[3:]))))
        # The command is at the goal (tracked goals jitter by a fraction of a mm): wait for the arm, then dwell.
        if dist < 5e-4:
            p.at_goal += DT
            if (pos_err < seg.tol and rot_err < seg.rot_tol) or p.at_goal > seg.timeout:
                p.arrived_for += DT
        if p.arrived_for > 0 and p.arrived_for >= seg.dwell:
            if self.rng.random() < self.style.pause_prob:
                p.pause_left = float(self.rng.uniform(0.1, 0.5))
            self._start_segment(task, p.index + 1)
            self._p.pause_left = p.pause_left
        return self._emit(seg, goal)

    def _slip(self, seg: Segment) -> None:
        """Start or continue a slip of the commanded hand (only in free-space moves, see ``__init__``)."""
        if self._slip_rng is None:
            return
        assert self._cmd is not None
        if self._slip_left <= 0 and seg.curve > 0 and self._slip_rng.random() < SLIP_RATE * DT:
            d = self._slip_rng.normal(size=3)
            d[2] = abs(d[2])  # sideways or up, never into the table
            size = self.slips * float(self._slip_rng.uniform(0.5, 1.0))
            self._slip_left = round(SLIP_S / DT)
            self._slip_velocity = d / (np.linalg.norm(d) + 1e-9) * size / self._slip_left
        if self._slip_left > 0 and seg.curve > 0:  # a slip ends with its segment: never near contact
            self._cmd[:3] += self._slip_velocity
            self._slip_left -= 1
            self.slipping = True
        else:
            self._slip_left = 0

    def _emit(self, seg: Segment, goal: FloatArray | None = None) -> FloatArray:
        assert self._cmd is not None
        out = self._cmd.copy()
        if seg.curve > 0 and goal is not None and self._p.start_pose is not None:
            # Bow the path sideways: a sine bump over the fraction of the segment covered.
            total = np.linalg.norm(goal[:3] - self._p.start_pose[:3]) + 1e-9
            s = 1.0 - np.linalg.norm(goal[:3] - self._cmd[:3]) / total
            out[:3] += self._p.curve_dir * seg.curve * self.style.curve_scale / 0.05 * np.sin(np.pi * np.clip(s, 0, 1))
        if self.style.tremor > 0:
            self._tremor = 0.9 * self._tremor + self.rng.normal(scale=self.style.tremor * np.sqrt(1 - 0.81), size=3)
            out[:3] += self._tremor
        return spec.pack_action(out, seg.gripper)


def down_grasp_quat(task: Task, yaw: float, symmetry: float = np.pi / 2) -> FloatArray:
    """A top-down grip-site orientation at world ``yaw`` (mod ``symmetry``), nearest the gripper's current yaw.

    The gripper's 'down' orientation is the one the robot starts in; yaw is added about world z.
    """
    down = _DOWN_QUAT
    cur_yaw = float(geo.yaw_of(geo.quat_multiply(task.ee_pose()[3:], geo.quat_conjugate(down))))
    k = np.round((cur_yaw - yaw) / symmetry)
    best = yaw + k * symmetry
    return geo.quat_multiply(geo.quat_from_yaw(best), down)


# Grip site pointing straight down (the Panda's home orientation, squared up): x axis along world x, z axis
# pointing down; the fingers close along the site's x axis, i.e. world x at yaw 0.
_DOWN_QUAT = geo.quat_canonical(np.array([1.0, 0.0, 0.0, 0.0]))
