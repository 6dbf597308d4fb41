"""Run a scripted expert on a task and record the episode (the manual tele-op baseline)."""

from __future__ import annotations

import numpy as np

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.experts.base import ScriptedExpert
from assistive_teleop.sim.base import SuccessClock, Task

__all__ = ["EpisodeRecorder", "run_expert_episode"]


class EpisodeRecorder:
    """Accumulates steps (state observed before the action, the action, who acted) into an ``Episode``."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self.states: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.env_actions: list[np.ndarray] = []
        self.sim_states: list[np.ndarray] = []
        self.modes: list[int] = []

    def __len__(self) -> int:
        return len(self.states)

    def add(self, state: np.ndarray, action: np.ndarray, mode: int) -> None:
        """Record a step about to be executed: the state observed now (36,), the action (8,), who chose it."""
        self.states.append(np.asarray(state, dtype=np.float64).copy())
        self.sim_states.append(self.task.get_sim_state())
        self.actions.append(np.asarray(action, dtype=np.float64).copy())
        self.env_actions.append(self.task._to_robosuite(self.actions[-1]))
        self.modes.append(mode)

    def step(self, action: np.ndarray, mode: int) -> np.ndarray:
        """Record the current state, execute ``action`` on the task, return the new state."""
        self.add(self.task.observe(), action, mode)
        return self.task.step(action)

    def finish(self, success: bool, **attrs: object) -> Episode:
        t = self.task
        n = len(self.states)
        return Episode(
            task=t.name,
            robot=t.robot,
            seed=t.seed,
            state_vec=np.asarray(self.states),
            action_vec=np.asarray(self.actions),
            object_mask=np.tile(t.object_mask, (n, 1)),
            action_mode=np.asarray(self.modes, dtype=np.int8),
            sim_states=np.asarray(self.sim_states),
            env_actions=np.asarray(self.env_actions),
            entity_extents=t.spec.slot_extents,
            success=bool(success),
            model_file=t.model_xml(),
            attrs=dict(attrs),
        )


def run_expert_episode(
    task: Task,
    expert: ScriptedExpert,
    seed: int,
    max_steps: int | None = None,
    settle_steps: int = 10,
) -> Episode:
    """Reset ``task`` to ``seed``, let ``expert`` drive until success (+ ``settle_steps``) or the horizon.

    Every step is ``ActionMode.DEMO`` except those where the expert's hand slipped off its path
    (``ScriptedExpert(slips=...)``), which are ``ActionMode.ROBOT``, the mode of steps not to learn from:
    ``train --robot-weight 0 --stop-at-ignored`` then learns the corrections after the slips, not the slips.
    """
    task.reset(seed)
    expert.reset(task)
    rec = EpisodeRecorder(task)
    horizon = max_steps if max_steps is not None else task.horizon
    clock = SuccessClock(settle_steps)
    while len(rec) < horizon:
        action = expert.act(task)  # a slip of the hand (``ScriptedExpert.slipping``) is not the expert's intent
        rec.step(action, spec.ActionMode.ROBOT if expert.slipping else spec.ActionMode.DEMO)
        if clock.tick(task.success(), len(rec)):
            break
    success = task.success()
    return rec.finish(
        success,
        manual_time_s=len(rec) / 20.0,
        success_step=-1 if clock.success_step is None else clock.success_step,
        **task.episode_attrs(),
    )
