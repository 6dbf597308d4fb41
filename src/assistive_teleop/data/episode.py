"""One recorded episode in memory: the unit the store writes, the sampler reads and the UI records."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry, spec
from assistive_teleop.errors import DatasetError

__all__ = ["Episode", "crop_before_takeover"]

# Every field with one row per step (``Episode.steps_from`` slices them all).
_PER_STEP = ("state_vec", "action_vec", "object_mask", "action_mode", "sim_states", "env_actions")


@dataclass
class Episode:
    """A demonstration of T control steps at 20 Hz.

    Step t holds the state observed *before* action t was executed (robomimic's convention).
    """

    task: str
    robot: str
    seed: int
    state_vec: NDArray[np.float64]  # (T, STATE_DIM)
    action_vec: NDArray[np.float64]  # (T, ACTION_DIM) absolute world-frame targets
    object_mask: NDArray[np.bool_]  # (T, NUM_SLOTS) slot presence per step
    action_mode: NDArray[np.int8]  # (T,) spec.ActionMode: -1 demo, 0 robot, 1 human
    sim_states: NDArray[np.float64]  # (T, S) simulator's flattened state, for exact replay
    env_actions: NDArray[np.float64]  # (T, A) the action the robosuite env received (robomimic `actions`)
    entity_extents: NDArray[np.float64]  # (NUM_SLOTS, 3) box sizes for the corner loss
    success: bool
    model_file: str = ""  # MJCF of the scene
    obs: dict[str, NDArray[Any]] = field(default_factory=dict)  # robomimic obs/<key> arrays, (T, ...)
    attrs: dict[str, Any] = field(default_factory=dict)  # extra per-demo attributes (JSON-able scalars)

    def __post_init__(self) -> None:
        self.validate()

    def __len__(self) -> int:
        return int(self.state_vec.shape[0])

    @property
    def duration_s(self) -> float:
        return len(self) / 20.0

    def steps_from(self, start: int) -> Episode:
        """The same episode from step ``start`` on: every per-step array (and ``obs``) sliced, attrs copied."""
        arrays = {name: getattr(self, name)[start:] for name in _PER_STEP}
        return replace(self, **arrays, obs={key: v[start:] for key, v in self.obs.items()}, attrs=dict(self.attrs))

    @property
    def human_steps(self) -> int:
        """Steps under human control: all of a manual demo, the interventions of an assisted one."""
        return int(np.sum(self.action_mode != spec.ActionMode.ROBOT))

    def validate(self) -> None:
        T = len(self)
        checks: list[tuple[str, tuple[int, ...], tuple[int, ...]]] = [
            ("state_vec", self.state_vec.shape, (T, spec.STATE_DIM)),
            ("action_vec", self.action_vec.shape, (T, spec.ACTION_DIM)),
            ("object_mask", self.object_mask.shape, (T, spec.NUM_SLOTS)),
            ("action_mode", self.action_mode.shape, (T,)),
            ("entity_extents", self.entity_extents.shape, (spec.NUM_SLOTS, 3)),
        ]
        for name, got, want in checks:
            if got != want:
                raise DatasetError(f"episode of task {self.task!r}: {name} has shape {got}, expected {want}")
        for name in ("sim_states", "env_actions"):
            arr = getattr(self, name)
            if arr.ndim != 2 or arr.shape[0] != T:
                raise DatasetError(f"episode of task {self.task!r}: {name} has shape {arr.shape}, expected ({T}, n)")
        if T == 0:
            raise DatasetError(f"episode of task {self.task!r} has no steps")
        if not (np.all(np.isfinite(self.state_vec)) and np.all(np.isfinite(self.action_vec))):
            raise DatasetError(f"episode of task {self.task!r} (seed {self.seed}) contains NaN or inf")
        bad = set(np.unique(self.action_mode).tolist()) - {-1, 0, 1}
        if bad:
            raise DatasetError(f"episode of task {self.task!r}: action_mode values {sorted(bad)} not in -1, 0, 1")


def crop_before_takeover(ep: Episode, context: int) -> Episode | None:
    """An assisted episode cut to start ``context`` steps before its first take-over; None if it has none.

    For learning from assisted episodes (``finetune --takeover-context``). A person's correction is then
    learned ``context`` steps into its window instead of at the episode step where it happened, which in
    assisted episodes is later than the demonstrations do the same thing: learned there, it taught the model
    to act later and fail (stack: auto 0.60 -> 0.05; cut to 60 steps of context: 0.80;
    results/cpu/continual_v9/). From another start model the cut gained no more than training on the demos alone
    (results/cpu/continual_v10/). ``context`` 0 cuts at the take-over: the windows' pasts then hold none of the
    robot's steps before it, on which the model's gripper forecasts were confidently wrong, and the correction
    is learned as a demonstration starting there (stack, from 0.70: 0.89 against 0.00-0.02 with 60 steps;
    results/cpu/continual_v14/). Episodes without a take-over, which hold only the robot's own timing, are
    dropped. Demonstrations (any step ``ActionMode.DEMO``, with or without the robot-mode steps of an expert's
    slips) are returned unchanged.

    The cut keeps the travel the end effector had covered before step k (``attrs["travel_start"]``, metres,
    read by ``data.windows``): its position tokens stay those of the full episode. Counted from the cut
    instead, a mid-task state near the object carried the tokens of an episode's first steps, which a rollout
    only shows at the start, far from it.
    """
    if context < 0:
        raise DatasetError(f"takeover context must be >= 0 steps, got {context}")
    mode = np.asarray(ep.action_mode)
    if np.any(mode == spec.ActionMode.DEMO):  # a demonstration (with or without slips of the expert's hand)
        return ep
    human = np.flatnonzero(mode == spec.ActionMode.HUMAN)
    if len(human) == 0:
        return None
    k = max(0, int(human[0]) - context)
    travel = geometry.cumulative_corner_distance(ep.state_vec[: k + 1, spec.STATE_EE_POSE], spec.EE_BOX_EXTENTS)
    start = float(ep.attrs.get("travel_start", 0.0)) + float(travel[-1])
    attrs = {**ep.attrs, "cropped_from": k, "travel_start": start}
    if int(attrs.get("success_step", -1)) >= 0:  # a success before the cut is not in the cut episode: -1
        attrs["success_step"] = max(int(attrs["success_step"]) - k, -1)
    cut = ep.steps_from(k)
    cut.attrs = attrs
    return cut
