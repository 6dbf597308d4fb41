"""The forecaster's loss (paper §3.2): corner L2 for poses, BCE for the gripper, on masked real steps only."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from assistive_teleop import spec
from assistive_teleop.errors import ConfigError

__all__ = [
    "LossConfig",
    "box_corners",
    "corner_distance",
    "forecast_loss",
    "forecast_offset",
    "horizon_weight",
    "quat_matrix",
]

# The eight corners of a unit box as signs, (8, 3), in the order of geometry.box_corners.
_CORNER_SIGNS = torch.tensor(
    [[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)], dtype=torch.float32
)


@dataclass(frozen=True)
class LossConfig:
    """Weights of the loss terms. ``object_loss=False`` drops the object corner terms (the paper's ablation)."""

    gripper_weight: float = 1.0  # λ on BCE(gripper state) + BCE(gripper command)
    object_loss: bool = True
    # Beyond the paper (0: off, the paper's uniform weights). A future step k steps after the forecast point
    # weighs exp(-k / horizon_tau) in training: the rollout executes only a forecast's first T_e actions, while
    # under uniform weights the far future, where the demonstrations disagree most, takes most of the gradient.
    horizon_tau: float = 0.0

    def __post_init__(self) -> None:
        if self.gripper_weight < 0:
            raise ConfigError(f"LossConfig.gripper_weight must be >= 0, got {self.gripper_weight}")
        if self.horizon_tau < 0:
            raise ConfigError(f"LossConfig.horizon_tau must be >= 0 steps (0: off), got {self.horizon_tau}")


def horizon_weight(observed: torch.Tensor, tau: float) -> torch.Tensor:
    """(B, T) exp(-k / tau) at each future step, k = 0 at the window's first unobserved step; 1 on the past.

    ``observed`` (B, T) bool marks the past (t < T_p). ``tau`` <= 0 gives all ones (the paper's weights).
    """
    if tau <= 0:
        return torch.ones(observed.shape, device=observed.device)
    return torch.exp(-forecast_offset(observed) / tau)


def forecast_offset(observed: torch.Tensor) -> torch.Tensor:
    """(B, T) float: how many steps each future step lies after the forecast point (0 at the first); 0 on the
    past. ``observed`` (B, T) bool marks the past."""
    return ((~observed).float().cumsum(-1) - 1.0).clamp_min(0.0)


def quat_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (..., 3, 3) of unit quaternions q (..., 4) in xyzw order.

    One matrix per pose rotates all eight corners: 3x faster (forward + backward) than rotating each corner
    with two cross products.
    """
    x, y, z, w = q.unbind(-1)
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    rows = (1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy))  # fmt: skip
    return torch.stack(rows, dim=-1).reshape(*q.shape[:-1], 3, 3)


def box_corners(pose: torch.Tensor, extents: torch.Tensor) -> torch.Tensor:
    """Corners (..., 8, 3) of boxes with full side lengths ``extents`` (..., 3) at poses (..., 7).

    The quaternion is normalised first (a predicted one need not be unit); q and -q give the same corners.
    The torch twin of ``geometry.box_corners``.
    """
    half = 0.5 * extents.unsqueeze(-2)  # (..., 1, 3)
    local = _CORNER_SIGNS.to(pose.device, pose.dtype) * half  # (..., 8, 3)
    rot = quat_matrix(F.normalize(pose[..., 3:7], dim=-1, eps=1e-8))  # (..., 3, 3)
    return pose[..., None, :3] + local @ rot.transpose(-1, -2)  # (..., 8, 3)


def corner_distance(pred: torch.Tensor, target: torch.Tensor, extents: torch.Tensor) -> torch.Tensor:
    """Mean over the 8 corners of the Euclidean distance between predicted and true box corners, (...,) metres."""
    return torch.linalg.vector_norm(box_corners(pred, extents) - box_corners(target, extents), dim=-1).mean(-1)


def forecast_loss(
    pred_state: torch.Tensor,
    pred_action: torch.Tensor,
    state: torch.Tensor,
    action: torch.Tensor,
    loss_mask: torch.Tensor,
    object_mask: torch.Tensor,
    extents: torch.Tensor,
    cfg: LossConfig,
    gripper_mask: torch.Tensor | None = None,
    action_factor: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """L = L_ee + L_target + sum_i L_obj_i + λ (BCE_gripper + BCE_cmd), each averaged over the masked real steps.

    Args:
        pred_state, pred_action: (B, T, 36), (B, T, 8) model outputs (window frame, gripper entries are logits).
        state, action: (B, T, 36), (B, T, 8) ground truth in the same frame.
        loss_mask: (B, T) bool, True on steps T_p..T_s that are real (not padding past the episode's end).
        object_mask: (B, T, NUM_SLOTS) bool, True where an object slot is present.
        extents: (B, NUM_SLOTS, 3) object box sizes (full side lengths, metres).
        gripper_mask: (B, T) what the two gripper terms sum with instead of ``loss_mask`` (still divided by the
            sum of ``loss_mask``); None: ``loss_mask``.
        action_factor: (B, T) an extra factor on the two action terms (target pose, gripper command); None: 1.

    Returns the scalar loss and its detached terms (``ee``, ``target``, ``objects``, ``gripper``, ``cmd``).
    """
    pred_state, pred_action = pred_state.float(), pred_action.float()
    state, action = state.float(), action.float()
    m = loss_mask.float()  # (B, T)
    n = m.sum().clamp_min(1.0)
    ee_ext = torch.tensor(spec.EE_BOX_EXTENTS, device=state.device)  # (3,)

    ee = corner_distance(pred_state[..., spec.STATE_EE_POSE], state[..., spec.STATE_EE_POSE], ee_ext)  # (B, T)
    target = corner_distance(pred_action[..., spec.ACTION_POSE], action[..., spec.ACTION_POSE], ee_ext)  # (B, T)
    B, T, _ = state.shape
    obj_pred = pred_state[..., spec.STATE_OBJECTS].reshape(B, T, spec.NUM_SLOTS, spec.POSE_DIM)
    obj_true = state[..., spec.STATE_OBJECTS].reshape(B, T, spec.NUM_SLOTS, spec.POSE_DIM)
    obj = corner_distance(obj_pred, obj_true, extents[:, None])  # (B, T, J)
    obj = (obj * object_mask.float()).sum(-1)  # (B, T): sum over present slots
    grip = F.binary_cross_entropy_with_logits(
        pred_state[..., spec.STATE_GRIPPER], state[..., spec.STATE_GRIPPER].clamp(0, 1), reduction="none"
    ).squeeze(-1)  # (B, T)
    cmd = F.binary_cross_entropy_with_logits(
        pred_action[..., spec.ACTION_GRIPPER], action[..., spec.ACTION_GRIPPER].clamp(0, 1), reduction="none"
    ).squeeze(-1)  # (B, T)

    gm = m if gripper_mask is None else gripper_mask.float()
    af = torch.ones_like(m) if action_factor is None else action_factor.float()
    terms = {k: (v * m).sum() / n for k, v in {"ee": ee, "objects": obj}.items()}
    terms["target"] = (target * m * af).sum() / n
    terms["gripper"] = (grip * gm).sum() / n
    terms["cmd"] = (cmd * gm * af).sum() / n
    loss = terms["ee"] + terms["target"] + cfg.gripper_weight * (terms["gripper"] + terms["cmd"])
    if cfg.object_loss:
        loss = loss + terms["objects"]
    return loss, {k: v.detach() for k, v in terms.items()}
