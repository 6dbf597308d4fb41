"""The fixed-length, task-agnostic state and action vectors (paper §3.1) and their pack/unpack by name.

State (36): ``ee_pose`` (7: world position + xyzw quaternion of the grip site), ``gripper`` (1, 0 open .. 1
closed), ``objects`` (4 slots x 7: each entity's pose in the end-effector frame). A task with fewer entities
zero-fills the rest and carries a presence mask.

Action (8): ``target_pose`` (7: absolute world-frame target of the grip site) + ``gripper_cmd`` (1, 1 = close).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from assistive_teleop.errors import SpecError

__all__ = [
    "ACTION_DIM",
    "ACTION_GRIPPER",
    "ACTION_POSE",
    "EE_BOX_EXTENTS",
    "NUM_SLOTS",
    "OBJECT_QUAT_REF",
    "POSE_DIM",
    "STATE_DIM",
    "STATE_EE_POSE",
    "STATE_GRIPPER",
    "STATE_OBJECTS",
    "ActionMode",
    "TaskSpec",
    "object_slice",
    "pack_action",
    "pack_state",
    "unpack_action",
    "unpack_state",
]

FloatArray = NDArray[np.float64]

POSE_DIM = 7
NUM_SLOTS = 4  # J in the paper

STATE_EE_POSE = slice(0, 7)
STATE_GRIPPER = slice(7, 8)
STATE_OBJECTS = slice(8, 8 + POSE_DIM * NUM_SLOTS)
STATE_DIM = 8 + POSE_DIM * NUM_SLOTS  # 36

ACTION_POSE = slice(0, 7)
ACTION_GRIPPER = slice(7, 8)
ACTION_DIM = 8

# Sign convention of the object slots' relative quaternions. An upright object seen from a gripper that points
# down is a half-turn about a horizontal axis: w ~ 0, where the w >= 0 rule flips the sign from step to step
# (and the model's inputs jump). Object slots are therefore signed into the hemisphere of this reference, a
# half-turn about the horizontal diagonal, which keeps them continuous for any gripper yaw within +-90 degrees
# of the diagonal. Everything else follows the w >= 0 rule.
OBJECT_QUAT_REF = (0.7071067811865476, 0.7071067811865476, 0.0, 0.0)

# Extents (full side lengths, metres) of the fixed box around the end effector whose corners drive the
# positional token and the end-effector corner loss. About the size of the Panda's hand.
EE_BOX_EXTENTS = (0.1, 0.1, 0.1)

# The paper's rollout (§4.2): forecast actions executed per forward pass before the next forecast (T_e). The
# default of every loop that runs a forecaster; `--t-execute` changes it (results/cpu/t_execute/).
T_EXECUTE = 10


class ActionMode:
    """Who produced a step's action, as Sirius records it (`action_mode` in the episode store)."""

    DEMO = -1  # a whole demonstration by the expert or a person at the controls (manual tele-op)
    ROBOT = 0  # the forecaster drove
    HUMAN = 1  # a human intervention during assistive tele-op


def object_slice(slot: int) -> slice:
    """The slice of object slot ``slot`` (0-based) in the state vector."""
    if not 0 <= slot < NUM_SLOTS:
        raise SpecError(f"object slot {slot} out of range: there are {NUM_SLOTS} slots (0..{NUM_SLOTS - 1})")
    start = STATE_OBJECTS.start + POSE_DIM * slot
    return slice(start, start + POSE_DIM)


@dataclass(frozen=True)
class TaskSpec:
    """What every task declares about itself: its entities (object slots), their boxes and its limits."""

    name: str
    description: str
    entities: tuple[str, ...]  # slot order; len <= NUM_SLOTS
    entity_extents: tuple[tuple[float, float, float], ...]  # full box side lengths per entity, metres
    horizon: int  # control steps (20 Hz) before the episode is cut
    randomisation: str
    finetune_demos: int  # default number of fine-tuning demonstrations (paper Table 1)
    robot: str = "Panda"
    extra: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.entities) > NUM_SLOTS:
            raise SpecError(f"task {self.name!r} has {len(self.entities)} entities; at most {NUM_SLOTS} fit")
        if len(self.entity_extents) != len(self.entities):
            raise SpecError(
                f"task {self.name!r}: {len(self.entities)} entities but {len(self.entity_extents)} box extents"
            )

    @property
    def object_mask(self) -> NDArray[np.bool_]:
        """(NUM_SLOTS,) True for the slots this task fills."""
        mask = np.zeros(NUM_SLOTS, dtype=bool)
        mask[: len(self.entities)] = True
        return mask

    @property
    def slot_extents(self) -> FloatArray:
        """(NUM_SLOTS, 3) box extents per slot; empty slots get a unit-free placeholder of 0.05 m."""
        ext = np.full((NUM_SLOTS, 3), 0.05)
        for i, e in enumerate(self.entity_extents):
            ext[i] = e
        return ext


def _check_last_dim(name: str, x: NDArray[np.floating], n: int) -> None:
    if x.shape[-1] != n:
        raise SpecError(f"{name} must have last dimension {n}, got shape {x.shape}")


def pack_state(
    ee_pose: NDArray[np.floating],
    gripper: float | NDArray[np.floating],
    objects_rel: NDArray[np.floating] | None = None,
) -> FloatArray:
    """Build a state vector (36,) from the EE pose (7,), gripper state and up to NUM_SLOTS relative poses (k, 7).

    Empty slots are zero-filled; the caller keeps the presence mask (``TaskSpec.object_mask``).
    """
    ee_pose = np.asarray(ee_pose, dtype=np.float64)
    _check_last_dim("ee_pose", ee_pose, POSE_DIM)
    out = np.zeros(STATE_DIM)
    out[STATE_EE_POSE] = ee_pose
    out[STATE_GRIPPER] = gripper
    if objects_rel is not None:
        objects_rel = np.asarray(objects_rel, dtype=np.float64).reshape(-1, POSE_DIM)
        if len(objects_rel) > NUM_SLOTS:
            raise SpecError(f"{len(objects_rel)} object poses given; at most {NUM_SLOTS} slots")
        out[STATE_OBJECTS.start : STATE_OBJECTS.start + objects_rel.size] = objects_rel.ravel()
    return out


def unpack_state(state: NDArray[np.floating]) -> dict[str, NDArray[np.floating]]:
    """Split state vectors (..., 36) into ``ee_pose`` (..., 7), ``gripper`` (..., 1), ``objects`` (..., 4, 7)."""
    state = np.asarray(state)
    _check_last_dim("state", state, STATE_DIM)
    return {
        "ee_pose": state[..., STATE_EE_POSE],
        "gripper": state[..., STATE_GRIPPER],
        "objects": state[..., STATE_OBJECTS].reshape(*state.shape[:-1], NUM_SLOTS, POSE_DIM),
    }


def pack_action(target_pose: NDArray[np.floating], gripper_cmd: float) -> FloatArray:
    """Build an action vector (8,) from an absolute world-frame target pose (7,) and a gripper command."""
    target_pose = np.asarray(target_pose, dtype=np.float64)
    _check_last_dim("target_pose", target_pose, POSE_DIM)
    out = np.empty(ACTION_DIM)
    out[ACTION_POSE] = target_pose
    out[ACTION_GRIPPER] = gripper_cmd
    return out


def unpack_action(action: NDArray[np.floating]) -> dict[str, NDArray[np.floating]]:
    """Split action vectors (..., 8) into ``target_pose`` (..., 7) and ``gripper_cmd`` (..., 1)."""
    action = np.asarray(action)
    _check_last_dim("action", action, ACTION_DIM)
    return {"target_pose": action[..., ACTION_POSE], "gripper_cmd": action[..., ACTION_GRIPPER]}
