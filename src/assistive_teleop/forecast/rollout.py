"""The rollout engine (paper §4.2): forecast from the last T_p steps, execute T_e actions, observe, repeat.

``ForecastController`` is what robot mode means everywhere — autonomous evaluation, the simulated operator's
assistive episodes and the browser app. The actions executed are the model's own predictions; the states fed
back are the simulator's real ones. Whoever acts (robot or human), the step goes into the same history, so
after a hand-back the forecast resumes from the real past.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import spec
from assistive_teleop.errors import ConfigError
from assistive_teleop.forecast.forecaster import Forecast, Forecaster, History
from assistive_teleop.sim.base import SuccessClock, Task

__all__ = ["ForecastController", "RolloutResult", "run_autonomous"]

FloatArray = NDArray[np.float64]


class ForecastController:
    """Robot mode: one forward pass every ``t_execute`` steps, the forecast's first actions executed in turn.

    ``gripper_check`` (metres; None: off, the paper's loop): beyond the paper, a forecast's gripper change
    (close or open) is executed only if the scene looks the way that forecast expected at this step, i.e.
    every present entity is within ``gripper_check`` of where the forecast put it relative to the hand.
    Otherwise the gripper keeps its command and the next step forecasts afresh from the real state. The
    reason (results/cpu/clock_stack/): the models close at about the step the demonstrations did, believing
    the block is 3 mm away when the hand is still 28 mm short of it.

    ``through_event`` (steps; None: off, the paper's loop): beyond the paper, once T_e of a forecast's actions
    have run, the forecast stays in force through its first gripper change if that change lies within its first
    ``through_event`` steps; the next forward pass comes the step after it. The reason
    (results/cpu/t_execute/): each re-plan tends to put the next grasp or release as far ahead as the last one
    did, so with T_e = 10 the event slides along with time and is never executed.
    """

    def __init__(
        self,
        forecaster: Forecaster,
        t_execute: int = spec.T_EXECUTE,
        gripper_check: float | None = None,
        through_event: int | None = None,
    ) -> None:
        if not 1 <= t_execute <= forecaster.future_steps:
            raise ConfigError(f"t_execute must be in 1..T_f={forecaster.future_steps}, got {t_execute}")
        if gripper_check is not None and not gripper_check > 0:
            raise ConfigError(f"gripper_check must be a positive distance in metres or None, got {gripper_check}")
        if through_event is not None and not t_execute < through_event <= forecaster.future_steps:
            raise ConfigError(
                f"through_event must be in t_execute+1..T_f = {t_execute + 1}..{forecaster.future_steps} "
                f"or None, got {through_event}"
            )
        self.forecaster = forecaster
        self.t_execute = t_execute
        self.gripper_check = gripper_check
        self.through_event = through_event
        self.history: History = forecaster.new_history()
        self.last_forecast: Forecast | None = None
        self._event: int | None = None  # index of the last forecast's first gripper change, if any
        self.forward_passes = 0
        self.gripper_holds = 0  # gripper changes held back by the check, this episode

    def reset(self) -> None:
        """Start a new episode: empty history, no forecast."""
        self.history = self.forecaster.new_history()
        self.last_forecast = None
        self.forward_passes = 0
        self.gripper_holds = 0

    def replan(self) -> None:
        """Forecast afresh at the next ``act`` (after a hand-back, or when the scene changed)."""
        self.last_forecast = None

    def _forecast_is_stale(self) -> bool:
        f = self.last_forecast
        if f is None:
            return True
        executed = len(self.history) - f.start_step
        if executed < self.t_execute:
            return False
        event, through = self._event, self.through_event
        if event is None or through is None:
            return True
        return not executed <= event < through  # stays in force up to and through an upcoming gripper change

    def forecast(self) -> Forecast:
        """The current forecast, refreshed when T_e of its actions have been executed (or, with
        ``through_event``, the step after its gripper change)."""
        if self._forecast_is_stale():
            f = self.forecaster.forecast(self.history)
            g = spec.ACTION_GRIPPER.start
            changes = np.flatnonzero(f.actions[:, g] != self.history.last(1)[1][0, g])
            self.last_forecast, self._event = f, (int(changes[0]) if changes.size else None)
            self.forward_passes += 1
        assert self.last_forecast is not None
        return self.last_forecast

    def act(self, task: Task) -> FloatArray:
        """The robot's next action (8,). Before any history exists, the arm holds its pose for one step."""
        if len(self.history) == 0:
            return task.hold_action()
        f = self.forecast()
        k = len(self.history) - f.start_step
        action = f.actions[k].copy()
        if self.gripper_check is None:
            return action
        g = spec.ACTION_GRIPPER.start
        previous = self.history.last(1)[1][0, g]
        if action[g] != previous and self._surprise(f.states[k], task.observe(), task.object_mask) > self.gripper_check:
            action[g] = previous
            self.gripper_holds += 1
            self.replan()
        return action

    @staticmethod
    def _surprise(expected: FloatArray, observed: FloatArray, present: NDArray[np.bool_]) -> float:
        """How far (m) the present entities are from where the forecast put them relative to the hand."""
        if not present.any():
            return 0.0
        slots = (spec.NUM_SLOTS, spec.POSE_DIM)
        e = expected[spec.STATE_OBJECTS].reshape(slots)[present, :3]
        o = observed[spec.STATE_OBJECTS].reshape(slots)[present, :3]
        return float(np.max(np.linalg.norm(e - o, axis=-1)))

    def record(self, state: FloatArray, action: FloatArray) -> None:
        """Append an executed step (the state observed before ``action``), whoever chose the action."""
        self.history.append(state, action)


@dataclass(frozen=True)
class RolloutResult:
    """What an autonomous rollout did. ``success``: solved at the end (``SuccessClock``: it held for the settle
    steps, or it holds at the horizon)."""

    success: bool
    steps: int
    forward_passes: int
    success_step: int | None


def run_autonomous(
    task: Task,
    controller: ForecastController,
    seed: int,
    max_steps: int | None = None,
    on_step: Callable[[FloatArray, FloatArray, int], None] | None = None,
    settle_steps: int = 10,
) -> RolloutResult:
    """Reset ``task`` to ``seed`` and let the forecaster drive until success (+ settle) or the horizon.

    ``on_step(state, action, mode)`` is called for every executed step (e.g. an ``EpisodeRecorder``).
    """
    state = task.reset(seed)
    controller.reset()
    horizon = max_steps if max_steps is not None else task.horizon
    clock = SuccessClock(settle_steps)
    t = 0
    for t in range(horizon):
        action = controller.act(task)
        if on_step is not None:
            on_step(state, action, spec.ActionMode.ROBOT)
        controller.record(state, action)
        state = task.step(action)
        if clock.tick(task.success(), t + 1):
            break
    success = task.success()
    return RolloutResult(success, t + 1, controller.forward_passes, clock.success_step if success else None)
