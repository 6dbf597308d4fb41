"""The simulated operator: stands in for the person in assistive mode (paper §4.2, "Assistive Tele-op").

Like the paper's user it watches the *forecast*, not the future. It takes over when the forecast heads
somewhere wrong — the predicted grasp closes away from the object, the predicted release lets go away from the
goal, the predicted path leaves the workspace —
or when progress stalls (the arm frozen, or holding the object and not moving on). It then drives with the
task's scripted expert for a short nudge and hands control back to the model, which resumes from the real
past. Every step carries ``action_mode`` 0 (robot) or 1 (human).

The person is there to get a demonstration collected (paper §4.2: assistive success is completing the
demonstration), so it also keeps an eye on the clock: when the time left in the episode comes close to what
it would need to finish by hand, it takes over and finishes, and it does the same after ``give_up_after``
interventions.

The thresholds are parameters (``OperatorConfig``), set from the training seeds' behaviour, never tuned on
evaluation seeds.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.errors import ConfigError
from assistive_teleop.experts.base import CLOSED_ON_NOTHING, ScriptedExpert, Segment
from assistive_teleop.experts.rollout import EpisodeRecorder
from assistive_teleop.forecast.forecaster import Forecast
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim.base import CONTROL_FREQ, SuccessClock, Task
from assistive_teleop.teleop.help import AskForHelp

__all__ = [
    "AssistedResult",
    "OperatorConfig",
    "SimulatedOperator",
    "TakeoverReason",
    "override_fields",
    "record_assisted_episode",
    "run_assisted",
]

FloatArray = NDArray[np.float64]

# The table-top workspace a forecast must stay in (world frame, metres); robosuite tables sit at z = 0.8.
WORKSPACE_LOW = np.array([-0.45, -0.55, 0.78])
WORKSPACE_HIGH = np.array([0.45, 0.55, 1.45])


@dataclass(frozen=True)
class OperatorConfig:
    """When the simulated person intervenes, and for how long.

    Attributes:
        grasp_tolerance: m; a forecast close command whose predicted end-effector position is farther than
            this (plus half the largest extent of the object in slot 0) from where the operator's expert would
            grasp from the current scene is a grasp 'on nothing'. A close command while the hand was already
            commanded closed is holding, not grasping. The same reach judges a forecast *release* while the
            hand carries (the expert's plan from here starts closed): letting go farther than that from where
            the expert would let go drops the object short of its goal.
        lookahead_steps: how far into the forecast the operator reads, for that grasp or release and for leaving the
            workspace (a person reads the near future most carefully).
        stall_window_s, stall_distance: the arm moved less than ``stall_distance`` (m) in ``stall_window_s``.
        progress_timeout_s: the task's plan (what the expert would still have to do) has not got shorter
            for this long while the robot drove: it is wandering, not working.
        nudge_s, max_nudge_s: one intervention lasts at least ``nudge_s`` and until the expert has carried out
            the next gripper change of its plan (the grasp, or the release) — a person nudges past the hard
            part, then hands back — but no longer than ``max_nudge_s``. When that change was the plan's last
            (the object is placed and let go) the person does not hand back for the retreat: it finishes.
        hand_back_after_last_grasp: when the plan's last gripper change is a grasp (drinking, itch scratching:
            the carry comes after it), hand back after it instead of finishing. Measured on dev seeds
            3000000-19 with the shipped checkpoints before ``deadline_factor_helped``: drinking 20/20 either way,
            manual time 12.0 -> 8.3 s; itch scratching 17 -> 12 of 20 successes (the model, handed the tool,
            wanders off with it). With today's operator (session 36, 3000000-59) drinking falls 60 -> 41 of 60
            and its manual time rises 11.9 -> 13.2 s (``results/cpu/operator_sweep_dev/``, section 6). Off.
        nudge_from_here: the expert's plan at a take-over skips the waypoints that would be a detour from
            where the hand is (``ScriptedExpert.shortcut``): the block held above its place is lowered there,
            not lifted back to carrying height first. A nudge, as the paper's person gives, rather than a
            re-plan from scratch; see ``results/cpu/continual/README.md``, round 4. Off.
        cooldown_s: after a hand-back, forecast-based take-overs wait this long (stalls still count).
        workspace_low, workspace_high, workspace_margin: a forecast target outside this box, grown to hold every
            object of the task (``Task.entity_poses``) with ``workspace_margin`` (m) to spare, is 'leaving the
            workspace'. Measured on the experts' own commanded paths (dev seeds 3000000-05): itch scratching
            goes 4 cm past the table box and drinking 2 cm; with the objects taken in, only itch scratching
            still goes beyond, by up to 4 cm (the hand holds the tool behind its tracked tip).
        give_up_after: after this many interventions the operator finishes the episode itself, as a person
            would rather than fight the model.
        takeover_at: > 0: the operator does not judge at all; it lets the robot drive the episode's first
            ``takeover_at`` steps, then takes over for good and finishes with its expert (with
            ``nudge_from_here``, from where the hand is). Not a person's behaviour: a DAgger branch for
            collecting recovery data, the model's own history followed by the expert's way on from it
            (``collect --takeover-at``). 0: off.
        unlock_after_s, unlock_s, unlock_speed, lock_margin, lock_distance, lock_still, max_unlocks: while the
            person drives, a hand that has been *locked* for ``unlock_after_s`` (a joint of the arm within
            ``lock_margin`` rad of its limit, the hand more than ``lock_distance`` m from the pose it is sent to
            and moved less than ``lock_still`` m meanwhile: the model drove the arm into a corner of its joint
            space, which robosuite's OSC does not avoid) is backed out for ``unlock_s`` towards the hand's pose
            at the episode's start, at ``unlock_speed`` m/s; then the person re-plans. At most ``max_unlocks``
            times an episode. On dev scenes 3000000-29 with the shipped checkpoints, 7 of 19 assisted failures
            had such a lock and no success did; backing out gained 2 of 60 itch scratching dev scenes and lost 1
            (a false lock: the hand still for 1 s, the wrist at its limit, 15 steps before its carry arrived),
            and changed no other task's successes; nor did the rescues follow locks more than the loss did
            (``results/cpu/assist_failures_dev/``). Off (``unlock_after_s=0``); ``eval``/``collect`` use the
            defaults unless ``--operator`` changes them.
        deadline_factor, deadline_slack_s: the operator takes over for good once the steps left in the episode
            are fewer than ``deadline_factor`` x its expert's estimate of the time to finish from here
            (``ScriptedExpert.duration_s``) + ``deadline_slack_s``. Set from the experts' own episodes on
            training seeds 0-4, not on evaluation seeds: there the real time to finish, read every 2 s, was
            0.65-0.79 of the estimate (median) on six tasks and 1.15 on itch_scratch, at most 1.33 (1.70 on
            itch_scratch). ``deadline_factor=0`` turns the deadline off, also once the person has helped.
        deadline_factor_helped: > 0: the factor used instead of ``deadline_factor`` once the person has taken
            over at least once this episode. A scene the model needed help in is seldom clean (a hexagon askew in
            the hand, a nut pushed off its grasp), and from there the expert's first try often fails and it has
            to try again, which the estimate does not count. 0: ``deadline_factor`` throughout. Chosen on dev
            scenes with the shipped checkpoints (``results/cpu/operator_sweep_dev/``): over the seven tasks,
            3000000-29 went 191 -> 198 of 210 assisted successes (+8, -1) and 3000030-59 185 -> 195 (+11, -1),
            for 0.5-0.6 s more manual time an episode. On five of the tasks (150 episodes) 2.0 gained 2 and lost
            1; 4.0, which is the same as finishing after the first take-over (``give_up_after=1``), one kit scene
            more than 3.0 but never hands back. Raising ``deadline_factor`` itself instead took over stack's
            scenes the model solves alone (manual time 0.1 -> 5.9 s at 2.5).
    """

    grasp_tolerance: float = 0.03
    lookahead_steps: int = 40
    stall_window_s: float = 2.5
    stall_distance: float = 0.01
    progress_timeout_s: float = 8.0
    nudge_s: float = 1.5
    max_nudge_s: float = 8.0
    hand_back_after_last_grasp: bool = False
    nudge_from_here: bool = False
    cooldown_s: float = 1.5
    workspace_low: tuple[float, float, float] = tuple(WORKSPACE_LOW)
    workspace_high: tuple[float, float, float] = tuple(WORKSPACE_HIGH)
    workspace_margin: float = 0.1
    give_up_after: int = 4
    unlock_after_s: float = 0.0
    unlock_s: float = 2.0
    unlock_speed: float = 0.3
    lock_margin: float = 0.01
    lock_distance: float = 0.05
    lock_still: float = 0.01
    max_unlocks: int = 2
    deadline_factor: float = 1.25
    deadline_slack_s: float = 1.0
    deadline_factor_helped: float = 3.0
    takeover_at: int = 0

    def __post_init__(self) -> None:
        for name in (
            "grasp_tolerance",
            "stall_window_s",
            "stall_distance",
            "nudge_s",
            "progress_timeout_s",
            "max_nudge_s",
        ):
            if getattr(self, name) <= 0:
                raise ConfigError(f"OperatorConfig.{name} must be positive, got {getattr(self, name)}")
        if self.stall_window_s * CONTROL_FREQ < 2:
            raise ConfigError(
                f"OperatorConfig.stall_window_s must span at least two control steps ({2 / CONTROL_FREQ} s), got "
                f"{self.stall_window_s}"
            )
        if min(self.cooldown_s, self.workspace_margin) < 0:
            raise ConfigError("OperatorConfig.cooldown_s and workspace_margin must be >= 0")
        if not np.all(np.less(self.workspace_low, self.workspace_high)):
            raise ConfigError(
                f"OperatorConfig.workspace_low {self.workspace_low} must be below workspace_high "
                f"{self.workspace_high} on every axis"
            )
        if min(self.deadline_factor, self.deadline_slack_s, self.deadline_factor_helped) < 0:
            raise ConfigError("OperatorConfig.deadline_factor, deadline_slack_s, deadline_factor_helped must be >= 0")
        lock = (self.unlock_after_s, self.unlock_s, self.unlock_speed, self.lock_margin, self.lock_distance)
        if min(*lock, self.lock_still, self.max_unlocks) < 0:
            raise ConfigError("OperatorConfig's unlock_* and lock_* parameters must be >= 0")
        if self.takeover_at < 0:
            raise ConfigError(f"OperatorConfig.takeover_at must be >= 0 (0: off), got {self.takeover_at}")
        if self.lookahead_steps < 1 or self.give_up_after < 1:
            raise ConfigError("OperatorConfig.lookahead_steps and give_up_after must be >= 1")

    def with_overrides(self, overrides: Sequence[str]) -> OperatorConfig:
        """This config with ``FIELD=VALUE`` overrides (``eval --operator``), e.g. ``deadline_factor_helped=0``.

        Numbers, ``true``/``false``, and for the workspace corners three comma-separated numbers.
        """
        kinds = {f.name: _kind(getattr(self, f.name)) for f in fields(self)}
        values: dict[str, object] = {}
        for item in overrides:
            name, eq, text = _split_override(item)
            if not eq or name not in kinds:
                raise ConfigError(
                    f"operator override {item!r}: expected FIELD=VALUE with FIELD one of {', '.join(kinds)}"
                )
            try:
                values[name] = _parse_field(kinds[name], text.strip())
            except ValueError:
                raise ConfigError(f"operator override {item!r}: {name} takes {_EXPECTED[kinds[name]]}") from None
        try:
            return replace(self, **values)  # type: ignore[arg-type]
        except ConfigError as e:
            raise ConfigError(f"operator override(s) {' '.join(overrides)}: {e}") from None


def _split_override(item: str) -> tuple[str, str, str]:
    """``FIELD=VALUE`` as (field, "=", value); ``field-name`` is read as ``field_name``."""
    name, eq, text = item.partition("=")
    return name.strip().replace("-", "_"), eq, text


def override_fields(overrides: Sequence[str]) -> list[str]:
    """The ``OperatorConfig`` fields that ``FIELD=VALUE`` overrides name, in order."""
    return [_split_override(item)[0] for item in overrides]


_EXPECTED = {
    "bool": "true or false (or 1, 0)",
    "int": "a whole number",
    "float": "a finite number",
    "tuple": "three finite numbers, comma-separated (x,y,z in metres)",
}


def _kind(default: object) -> str:
    """How an override of a field with this default is parsed: bool, int, float, or tuple (a workspace corner)."""
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    return "tuple" if isinstance(default, tuple) else "float"


def _parse_field(kind: str, text: str) -> object:
    if kind == "bool":
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError(text)
        return text.lower() in ("true", "1")
    if kind == "int":
        return int(text)
    parts = [float(v) for v in text.split(",")]  # a float, or the workspace corners (three)
    if len(parts) != (1 if kind == "float" else 3) or not np.all(np.isfinite(parts)):
        raise ValueError(text)
    return parts[0] if kind == "float" else tuple(parts)


class TakeoverReason:
    BAD_GRASP = "forecast grasp away from the object"
    BAD_RELEASE = "forecast release away from the goal"
    LEAVES_WORKSPACE = "forecast leaves the workspace"
    STALL = "no progress"
    HELP = "robot asked for help"
    DEADLINE = "time running out"
    SCHEDULED = "scheduled take-over"


@dataclass
class SimulatedOperator:
    """Decides, step by step, whether the human drives; drives with the expert when it does.

    ``ask_for_help``: the robot's ask-for-help rule (``teleop.help.AskForHelp``); when set, the operator answers
    every request by taking over, like a person called by the app, even when the forecast looked fine to it.
    Requests are read where the operator reads forecasts (robot in control, after the hand-back cooldown) and
    counted in ``help_requests``. The forecaster must be built with ``uncertainty=True``, or it never asks.
    """

    task: Task
    expert: ScriptedExpert
    config: OperatorConfig = field(default_factory=OperatorConfig)
    in_control: bool = False
    interventions: int = 0
    reasons: list[str] = field(default_factory=list)
    ask_for_help: AskForHelp | None = None
    help_requests: int = 0
    _nudge_left: int = 0
    _nudge_steps: int = 0
    _milestone_segment: int = 0
    _last_milestone: bool = False
    _cooldown: int = 0
    _positions: deque[FloatArray] = field(default_factory=deque)
    _best_remaining: int = 1 << 30
    _since_progress: int = 0
    _steps: int = 0
    _finishing: bool = False
    last_command: float = 0.0  # the gripper command executed last step (the hand starts open)
    unlocks: int = 0  # how often the person backed a locked hand out this episode
    _home: FloatArray | None = None  # the hand's pose at the episode's start
    _locked: int = 0
    _locked_at: FloatArray | None = None  # where the hand was when the lock began
    _backing: int = 0

    @property
    def finishing(self) -> bool:
        """The operator has taken over for good (the deadline, or ``give_up_after`` interventions)."""
        return self._finishing

    def reset(self) -> None:
        self.in_control = False
        self.interventions = 0
        self.reasons = []
        self.help_requests = 0
        self._nudge_left = self._cooldown = 0
        self._positions = deque(maxlen=int(self.config.stall_window_s * CONTROL_FREQ))
        self._best_remaining, self._since_progress = 1 << 30, 0
        self._steps, self._finishing, self.last_command = 0, False, 0.0
        self.unlocks, self._home, self._locked, self._locked_at, self._backing = 0, self.task.ee_pose(), 0, None, 0

    # ---- judging a forecast -----------------------------------------------------------------------------------

    def judge(self, forecast: Forecast, steps_into_forecast: int = 0, plan: list[Segment] | None = None) -> str | None:
        """Why this forecast is wrong, or None if it looks fine. Only the part not yet executed is read.

        ``plan``: what the expert would do from the current scene (``_fresh_plan``); it says where a person
        would grasp. Built here when not given.
        """
        cfg = self.config
        actions = forecast.actions[steps_into_forecast:]
        # The table-top box, grown to take in every object of the task with a margin (an itch on the far sole
        # lies outside the table's box, and the path there is right).
        objects = self.task.entity_poses()[:, :3]
        low = np.minimum(cfg.workspace_low, objects.min(axis=0) - cfg.workspace_margin)
        high = np.maximum(cfg.workspace_high, objects.max(axis=0) + cfg.workspace_margin)
        targets = actions[: cfg.lookahead_steps, :3]  # the near future, which a person reads
        if np.any(targets < low) or np.any(targets > high):
            return TakeoverReason.LEAVES_WORKSPACE
        # The predicted gripper command, counting from the command executed last (an immediate switch is a
        # switch too). While the hand carries, the first open is a release; otherwise the first close is a
        # grasp. Where will the hand be when it switches, against where the person would do it?
        near = actions[: cfg.lookahead_steps]
        cmd = np.concatenate([[self.last_command > 0.5], near[:, 7] > 0.5])
        plan = self._fresh_plan() if plan is None else plan
        reach = cfg.grasp_tolerance + 0.5 * float(np.max(self.task.spec.entity_extents[0]))
        release = self._release_point(plan) if cmd[0] else None
        if release is not None:
            opens = np.nonzero(cmd[:-1] & ~cmd[1:])[0]
            if len(opens) and float(np.linalg.norm(near[int(opens[0]), :3] - release)) > reach:
                return TakeoverReason.BAD_RELEASE
            return None
        grasps = np.nonzero(cmd[1:] & ~cmd[:-1])[0]
        grasp = self._grasp_point(plan) if len(grasps) else None
        if grasp is None:  # no grasp forecast, or the plan from here grasps nothing (the object is in hand)
            return None
        if float(np.linalg.norm(near[int(grasps[0]), :3] - grasp)) > reach:
            return TakeoverReason.BAD_GRASP
        return None

    def _release_point(self, plan: list[Segment]) -> FloatArray | None:
        """Where the expert's plan from here lets go of what it carries, or None if it carries nothing.

        The expert carries when its plan from here starts with the hand closed (it saw the object in hand).
        """
        if not plan or plan[0].gripper <= 0.5:
            return None
        for seg in plan:
            if seg.gripper <= 0.5:
                return np.asarray(seg.goal(self.task)[:3], dtype=np.float64)
        return None  # it never lets go (e.g. the drinking mug is held to the mouth until the end)

    def _grasp_point(self, plan: list[Segment]) -> FloatArray | None:
        """Where the expert's plan from here first closes the hand after it was open, or None."""
        prev = self.last_command
        for seg in plan:
            if seg.gripper > 0.5 and prev <= 0.5:
                return np.asarray(seg.goal(self.task)[:3], dtype=np.float64)
            prev = seg.gripper
        return None

    def _fresh_plan(self) -> list[Segment]:
        """What the expert would do from the current scene, planned by a throwaway planner of its style.

        The planner has its own generator, so judging never perturbs the expert's style draws.
        """
        return type(self.expert)(rng=0, style=self.expert.style).plan(self.task)

    def _deadline(self, plan: list[Segment]) -> bool:
        """The steps left are fewer than the (padded) time the expert needs to finish ``plan``."""
        cfg = self.config
        if cfg.deadline_factor <= 0:
            return False
        helped = self.interventions > 0 and cfg.deadline_factor_helped > 0
        factor = cfg.deadline_factor_helped if helped else cfg.deadline_factor
        need_s = factor * self.expert.duration_s(self.task, plan) + cfg.deadline_slack_s
        return self.task.horizon - self._steps <= need_s * CONTROL_FREQ

    def _progress_stalled(self, plan: list[Segment]) -> bool:
        """The plan from here has not got shorter for ``progress_timeout_s`` of robot control."""
        if len(plan) < self._best_remaining:
            self._best_remaining, self._since_progress = len(plan), 0
        else:
            self._since_progress += 1
        return self._since_progress > self.config.progress_timeout_s * CONTROL_FREQ

    def _stalled(self) -> bool:
        q = self._positions
        if len(q) < (q.maxlen or 0):
            return False
        span = np.ptp(np.asarray(q), axis=0)
        return float(np.linalg.norm(span)) < self.config.stall_distance

    # ---- one step ------------------------------------------------------------------------------------------------

    def step(self, controller: ForecastController) -> tuple[FloatArray, int]:
        """The action for this step and who chose it (spec.ActionMode.ROBOT or HUMAN)."""
        self._positions.append(self.task.ee_pose()[:3])
        self._steps += 1
        if not self.in_control:
            reason = self._watch(controller)
            if reason is None:
                action = controller.act(self.task)
                self.last_command = float(action[7])
                return action, spec.ActionMode.ROBOT
            self._take_over(reason)
        action = self._drive(controller)
        self.last_command = float(action[7])
        return action, spec.ActionMode.HUMAN

    def _watch(self, controller: ForecastController) -> str | None:
        """While the robot drives: the reason to take over now, or None."""
        if self.config.takeover_at > 0:
            if self._steps <= self.config.takeover_at:
                return None
            self._finishing = True
            return TakeoverReason.SCHEDULED
        frozen = self._stalled()
        plan = self._fresh_plan()
        wandering = self._progress_stalled(plan)  # evaluated every step: it keeps the progress clock
        reason: str | None = TakeoverReason.STALL if frozen or wandering else None
        if self._deadline(plan):
            reason, self._finishing = TakeoverReason.DEADLINE, True
        if reason is None and self._cooldown <= 0 and len(controller.history) > 0:
            f = controller.forecast()
            k = len(controller.history) - f.start_step
            reason = self.judge(f, k, plan)
            if self.ask_for_help is not None and self.ask_for_help.asks(f, k):
                self.help_requests += 1
                reason = reason or TakeoverReason.HELP  # the operator's own reason, if it had one, comes first
        self._cooldown -= 1
        return reason

    def _drive(self, controller: ForecastController) -> FloatArray:
        """While the person drives: the expert's action; hands back once the nudge is done."""
        # A person who sees the object slip out of the hand, or the plan carried out and the task still not
        # done (a hexagon that did not go into its slot, a block that fell off), goes back and tries again.
        if self._backing > 0:
            return self._back_out()
        if self._lost_grip() or (self.expert.done and not self.task.success()):
            self._replan()
        action = self.expert.act(self.task)
        if self._hand_locked(action):
            self.unlocks += 1
            self._backing = max(1, int(self.config.unlock_s * CONTROL_FREQ))
        self._nudge_left -= 1
        self._nudge_steps += 1
        milestone = self.expert.segments_done > self._milestone_segment
        long_enough = self._nudge_left <= 0 and milestone
        too_long = self._nudge_steps >= self.config.max_nudge_s * CONTROL_FREQ
        if not (long_enough or too_long) or self._finishing:
            return action
        # Finish instead of handing back when the object is placed and let go (only the retreat is left), or
        # when there is no time left to hand back.
        if (long_enough and self._last_milestone) or self._deadline(self._fresh_plan()):
            self._finishing = True
        else:
            self.in_control = False  # hand back: the forecast resumes from the real past
            self._cooldown = int(self.config.cooldown_s * CONTROL_FREQ)
            self._positions.clear()
            controller.replan()
        return action

    def _hand_locked(self, action: FloatArray) -> bool:
        """The hand has been locked for ``unlock_after_s``: a joint at its limit, the hand far from ``action``."""
        cfg = self.config
        if cfg.unlock_after_s <= 0 or self._home is None or self.unlocks >= cfg.max_unlocks:
            return False
        ee = self.task.ee_pose()[:3]
        at_limit = float(np.min(self.task.arm_joint_margins())) < cfg.lock_margin
        far = float(np.linalg.norm(action[:3] - ee)) > cfg.lock_distance
        still = self._locked_at is not None and float(np.linalg.norm(ee - self._locked_at)) <= cfg.lock_still
        if at_limit and far and still:
            self._locked += 1
        else:  # a lock (re)starts here, or there is none: a hand that moves, if lagging, is not locked
            self._locked, self._locked_at = (1, ee) if at_limit and far else (0, None)
        if self._locked < cfg.unlock_after_s * CONTROL_FREQ:
            return False
        self._locked, self._locked_at = 0, None
        return True

    def _back_out(self) -> FloatArray:
        """One step of backing the hand out towards its start pose, the gripper held; re-plans at the end."""
        assert self._home is not None
        self._backing -= 1
        ee = self.task.ee_pose()[:3]
        to = self._home[:3] - ee
        step = self.config.unlock_speed / CONTROL_FREQ
        goal = ee + to * min(1.0, step / max(float(np.linalg.norm(to)), 1e-9))
        if self._backing == 0:
            self._replan()
        return spec.pack_action(np.concatenate([goal, self._home[3:]]), self.last_command)

    def _take_over(self, reason: str) -> None:
        self.in_control = True
        self.interventions += 1
        self.reasons.append(reason)
        self._finishing = self._finishing or self.interventions >= self.config.give_up_after
        self._nudge_left = int(self.config.nudge_s * CONTROL_FREQ)
        self._nudge_steps = 0
        self._replan()
        self._positions.clear()
        self._since_progress = 0

    def _replan(self) -> None:
        """The expert re-plans from the scene as it is now; the nudge lasts through the plan's next gripper
        change (the grasp, or the release): a person nudges past the hard part."""
        self.expert.reset(self.task, shortcut=self.config.nudge_from_here)
        segs = self.expert.segments
        changes = [i for i in range(1, len(segs)) if segs[i].gripper != segs[i - 1].gripper]
        self._milestone_segment = changes[0] if changes else len(segs) - 1
        # Past the plan's last gripper change the person finishes (for a release only the retreat is left), and
        # so too when the plan changes nothing (the nudge runs to its last segment).
        last_is_grasp = len(changes) == 1 and segs[changes[0]].gripper > 0.5
        self._last_milestone = len(changes) <= 1 and not (last_is_grasp and self.config.hand_back_after_last_grasp)

    def _lost_grip(self) -> bool:
        """The expert is carrying (a closed segment after a closed one) but the fingers closed on nothing."""
        segs, k = self.expert.segments, self.expert.segments_done
        if k >= len(segs) or segs[k].gripper <= 0.5 or (k > 0 and segs[k - 1].gripper <= 0.5):
            return False
        return self.task.gripper_state() > CLOSED_ON_NOTHING


@dataclass(frozen=True)
class AssistedResult:
    success: bool
    steps: int
    human_steps: int
    interventions: int
    reasons: tuple[str, ...]
    success_step: int | None
    help_requests: int = 0

    @property
    def manual_time_s(self) -> float:
        return self.human_steps / CONTROL_FREQ


def run_assisted(
    task: Task,
    controller: ForecastController,
    operator: SimulatedOperator,
    seed: int,
    on_step: Callable[[FloatArray, FloatArray, int], None] | None = None,
    settle_steps: int = 10,
) -> AssistedResult:
    """An assistive tele-op episode: the model drives, the simulated operator intervenes when it should."""
    state = task.reset(seed)
    controller.reset()
    operator.reset()
    human = 0
    clock = SuccessClock(settle_steps)
    t = 0
    for t in range(task.horizon):
        action, mode = operator.step(controller)
        human += mode == spec.ActionMode.HUMAN
        if on_step is not None:
            on_step(state, action, mode)
        controller.record(state, action)
        state = task.step(action)
        if clock.tick(task.success(), t + 1):
            break
    success = task.success()
    return AssistedResult(
        success=success,
        steps=t + 1,
        human_steps=int(human),
        interventions=operator.interventions,
        reasons=tuple(operator.reasons),
        success_step=clock.success_step if success else None,
        help_requests=operator.help_requests,
    )


def record_assisted_episode(
    task: Task, controller: ForecastController, operator: SimulatedOperator, seed: int
) -> Episode:
    """An assistive episode recorded for the episode store: per-step action_mode 0 (robot) / 1 (human).

    This is how the simulated operator stands in for a person collecting demonstrations in the app, e.g. to
    measure continual learning (collect assisted, fine-tune on what was collected, evaluate again).
    """
    rec = EpisodeRecorder(task)
    res = run_assisted(task, controller, operator, seed, on_step=rec.add)
    return rec.finish(
        res.success,
        manual_time_s=res.manual_time_s,
        interventions=res.interventions,
        success_step=-1 if res.success_step is None else res.success_step,
        assisted=True,
    )
