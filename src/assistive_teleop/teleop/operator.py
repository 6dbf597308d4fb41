"""The simulated operator: stands in for the person in assistive mode (paper §4.2, "Assistive Tele-op").

Like the paper's user it watches the *forecast*, not the future. It takes over when the forecast heads
somewhere wrong — the predicted grasp closes away from the object, the predicted path leaves the workspace —
or when progress stalls (the arm frozen, or holding the object and not moving on). It then drives with the
task's scripted expert for a short nudge and hands control back to the model, which resumes from the real
past. Every step carries ``action_mode`` 0 (robot) or 1 (human).

The thresholds are parameters (``OperatorConfig``), set from the training seeds' behaviour, never tuned on
evaluation seeds.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.errors import ConfigError
from assistive_teleop.experts.base import ScriptedExpert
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
            this (plus half the object's largest extent) from the object in slot 0 is a grasp 'on nothing'.
        lookahead_steps: how far into the forecast the operator reads, for that grasp and for leaving the
            workspace (a person reads the near future most carefully).
        stall_window_s, stall_distance: the arm moved less than ``stall_distance`` (m) in ``stall_window_s``.
        progress_timeout_s: the task's plan (what the expert would still have to do) has not got shorter
            for this long while the robot drove: it is wandering, not working.
        nudge_s, max_nudge_s: one intervention lasts at least ``nudge_s`` and until the expert has carried out
            the next gripper change of its plan (the grasp, or the release) — a person nudges past the hard
            part, then hands back — but no longer than ``max_nudge_s``.
        cooldown_s: after a hand-back, forecast-based take-overs wait this long (stalls still count).
        workspace_low, workspace_high: a forecast target outside this box is 'leaving the workspace'.
        give_up_after: after this many interventions the operator finishes the episode itself, as a person
            would rather than fight the model.
    """

    grasp_tolerance: float = 0.03
    lookahead_steps: int = 40
    stall_window_s: float = 2.5
    stall_distance: float = 0.01
    progress_timeout_s: float = 8.0
    nudge_s: float = 1.5
    max_nudge_s: float = 8.0
    cooldown_s: float = 1.5
    workspace_low: tuple[float, float, float] = tuple(WORKSPACE_LOW)
    workspace_high: tuple[float, float, float] = tuple(WORKSPACE_HIGH)
    give_up_after: int = 4

    def __post_init__(self) -> None:
        for name in ("grasp_tolerance", "stall_window_s", "stall_distance", "nudge_s"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"OperatorConfig.{name} must be positive, got {getattr(self, name)}")
        if self.lookahead_steps < 1 or self.give_up_after < 1:
            raise ConfigError("OperatorConfig.lookahead_steps and give_up_after must be >= 1")


class TakeoverReason:
    BAD_GRASP = "forecast grasp away from the object"
    LEAVES_WORKSPACE = "forecast leaves the workspace"
    STALL = "no progress"
    HELP = "robot asked for help"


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
    _cooldown: int = 0
    _positions: deque[FloatArray] = field(default_factory=deque)
    _best_remaining: int = 1 << 30
    _since_progress: int = 0

    def reset(self) -> None:
        self.in_control = False
        self.interventions = 0
        self.reasons = []
        self.help_requests = 0
        self._nudge_left = self._cooldown = 0
        self._positions = deque(maxlen=int(self.config.stall_window_s * CONTROL_FREQ))
        self._best_remaining, self._since_progress = 1 << 30, 0

    # ---- judging a forecast -----------------------------------------------------------------------------------

    def judge(self, forecast: Forecast, steps_into_forecast: int = 0) -> str | None:
        """Why this forecast is wrong, or None if it looks fine. Only the part not yet executed is read."""
        cfg = self.config
        actions = forecast.actions[steps_into_forecast:]
        low, high = np.asarray(cfg.workspace_low), np.asarray(cfg.workspace_high)
        targets = actions[: cfg.lookahead_steps, :3]  # the near future, which a person reads
        if np.any(targets < low) or np.any(targets > high):
            return TakeoverReason.LEAVES_WORKSPACE
        # The first predicted open -> close command switch (or an immediate close while the hand is open):
        # where will the hand be when the fingers close?
        near = actions[: cfg.lookahead_steps]
        cmd = near[:, 7] > 0.5
        switches = np.nonzero(cmd[1:] & ~cmd[:-1])[0] + 1
        if cmd[0] and self.task.gripper_state() < 0.3:
            switches = np.concatenate([[0], switches])
        if len(switches):
            k = int(switches[0])
            obj = self.task.entity_poses()[0]
            reach = cfg.grasp_tolerance + 0.5 * float(np.max(self.task.spec.entity_extents[0]))
            if float(np.linalg.norm(near[k, :3] - obj[:3])) > reach:
                return TakeoverReason.BAD_GRASP
        return None

    def _progress_stalled(self) -> bool:
        """The plan from here has not got shorter for ``progress_timeout_s`` of robot control."""
        # A throwaway planner with its own generator, so judging never perturbs the expert's style draws.
        remaining = len(type(self.expert)(rng=0, style=self.expert.style).plan(self.task))
        if remaining < self._best_remaining:
            self._best_remaining, self._since_progress = remaining, 0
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
        task = self.task
        self._positions.append(task.ee_pose()[:3])
        if self.in_control:
            action = self.expert.act(task)
            self._nudge_left -= 1
            self._nudge_steps += 1
            milestone = self.expert.segments_done > self._milestone_segment
            long_enough = self._nudge_left <= 0 and milestone
            too_long = self._nudge_steps >= self.config.max_nudge_s * CONTROL_FREQ
            if (long_enough or too_long) and self.interventions < self.config.give_up_after:
                self.in_control = False  # hand back: the forecast resumes from the real past
                self._cooldown = int(self.config.cooldown_s * CONTROL_FREQ)
                self._positions.clear()
                controller.replan()
            return action, spec.ActionMode.HUMAN
        frozen = self._stalled()
        wandering = self._progress_stalled()  # evaluated every step: it keeps the progress clock
        reason: str | None = TakeoverReason.STALL if frozen or wandering else None
        if reason is None and self._cooldown <= 0 and len(controller.history) > 0:
            f = controller.forecast()
            k = len(controller.history) - f.start_step
            reason = self.judge(f, k)
            if self.ask_for_help is not None and self.ask_for_help.asks(f, k):
                self.help_requests += 1
                reason = reason or TakeoverReason.HELP  # the operator's own reason, if it had one, comes first
        self._cooldown -= 1
        if reason is not None:
            self._take_over(reason)
            return self.step(controller)
        return controller.act(task), spec.ActionMode.ROBOT

    def _take_over(self, reason: str) -> None:
        self.in_control = True
        self.interventions += 1
        self.reasons.append(reason)
        self._nudge_left = int(self.config.nudge_s * CONTROL_FREQ)
        self._nudge_steps = 0
        self.expert.reset(self.task)  # re-plan from the scene as it is now
        # A person nudges past the hard part: through the plan's next gripper change (the grasp, or the release).
        segs = self.expert.segments
        changes = [i for i in range(1, len(segs)) if segs[i].gripper != segs[0].gripper]
        self._milestone_segment = changes[0] if changes else len(segs) - 1
        self._positions.clear()
        self._since_progress = 0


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
