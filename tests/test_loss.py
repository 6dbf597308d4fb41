"""The corner loss: torch corners match geometry's, zero for equal poses and q vs -q, masks respected."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from assistive_teleop import geometry, spec
from assistive_teleop.errors import ConfigError
from assistive_teleop.model.loss import (
    LossConfig,
    box_corners,
    corner_distance,
    forecast_loss,
    forecast_offset,
    horizon_weight,
)


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    q = geometry.quat_canonical(rng.normal(size=(n, 4)))
    return np.concatenate([rng.uniform(-1, 1, (n, 3)), q], axis=1)


def test_torch_box_corners_match_geometry() -> None:
    rng = np.random.default_rng(0)
    poses = random_poses(rng, 50)
    ext = rng.uniform(0.01, 0.5, (50, 3))
    ours = box_corners(torch.from_numpy(poses), torch.from_numpy(ext)).numpy()
    np.testing.assert_allclose(ours, geometry.box_corners(poses, ext), atol=1e-12)


def test_unnormalised_quaternion_gives_the_corners_of_its_rotation() -> None:
    rng = np.random.default_rng(1)
    poses = random_poses(rng, 10)
    scaled = poses.copy()
    scaled[:, 3:] *= 3.7
    ext = torch.tensor([0.1, 0.2, 0.3], dtype=torch.float64)
    a = box_corners(torch.from_numpy(poses), ext)
    b = box_corners(torch.from_numpy(scaled), ext)
    torch.testing.assert_close(a, b)


def test_corner_distance_zero_for_equal_poses_and_for_q_vs_minus_q() -> None:
    rng = np.random.default_rng(2)
    poses = torch.from_numpy(random_poses(rng, 20))
    flipped = poses.clone()
    flipped[:, 3:] = -flipped[:, 3:]
    ext = torch.tensor(spec.EE_BOX_EXTENTS, dtype=torch.float64)
    assert torch.all(corner_distance(poses, poses, ext) == 0)
    assert torch.all(corner_distance(poses, flipped, ext) < 1e-12)


def test_corner_distance_positive_for_different_poses() -> None:
    rng = np.random.default_rng(3)
    a = torch.from_numpy(random_poses(rng, 20))
    ext = torch.tensor(spec.EE_BOX_EXTENTS, dtype=torch.float64)
    moved = a.clone()
    moved[:, 0] += 0.01
    assert torch.allclose(corner_distance(a, moved, ext), torch.full((20,), 0.01, dtype=torch.float64))
    rotated = a.clone()
    rotated[:, 3:] = torch.from_numpy(geometry.quat_multiply(a[:, 3:].numpy(), geometry.quat_from_yaw(0.1)))
    assert torch.all(corner_distance(a, rotated, ext) > 1e-3)


def _batch(B: int = 2, T: int = 10) -> dict[str, torch.Tensor]:
    rng = np.random.default_rng(4)
    state = np.zeros((B, T, spec.STATE_DIM))
    action = np.zeros((B, T, spec.ACTION_DIM))
    for j in range(B):
        state[j, :, spec.STATE_EE_POSE] = random_poses(rng, T)
        action[j, :, spec.ACTION_POSE] = random_poses(rng, T)
        state[j, :, spec.object_slice(0)] = random_poses(rng, T)
    state[..., 7] = rng.uniform(0, 1, (B, T))
    action[..., 7] = rng.integers(0, 2, (B, T))
    loss_mask = torch.zeros(B, T, dtype=torch.bool)
    loss_mask[:, 4:8] = True  # steps 0..3 observed, 8..9 padding
    object_mask = torch.zeros(B, T, spec.NUM_SLOTS, dtype=torch.bool)
    object_mask[..., 0] = True
    return {
        "state": torch.from_numpy(state).float(),
        "action": torch.from_numpy(action).float(),
        "loss_mask": loss_mask,
        "object_mask": object_mask,
        "extents": torch.full((B, spec.NUM_SLOTS, 3), 0.05),
    }


def _loss(pred_s: torch.Tensor, pred_a: torch.Tensor, b: dict[str, torch.Tensor], cfg: LossConfig) -> torch.Tensor:
    loss, _ = forecast_loss(
        pred_s, pred_a, b["state"], b["action"], b["loss_mask"], b["object_mask"], b["extents"], cfg
    )
    return loss


def _near_misses(b: dict[str, torch.Tensor], seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Predictions 5 cm-ish off the batch's targets (every term of the loss positive)."""
    rng = torch.Generator().manual_seed(seed)
    pred_s = b["state"] + 0.05 * torch.randn(b["state"].shape, generator=rng)
    pred_a = b["action"] + 0.05 * torch.randn(b["action"].shape, generator=rng)
    return pred_s, pred_a


def test_loss_counts_only_masked_real_steps_and_present_slots() -> None:
    b = _batch()
    pred_s, pred_a = b["state"].clone(), b["action"].clone()
    pred_s[..., 7], pred_a[..., 7] = 20.0 * (2 * b["state"][..., 7] - 1), 20.0 * (2 * b["action"][..., 7] - 1)
    base = _loss(pred_s, pred_a, b, LossConfig())
    # Anything on observed (0..3) or padding (8..9) steps, or in an empty slot, does not count.
    s2, a2 = pred_s.clone(), pred_a.clone()
    s2[:, [0, 1, 2, 3, 8, 9], :7] += 1.0
    a2[:, [0, 9], :7] += 1.0
    s2[..., spec.object_slice(2)] += 1.0
    assert torch.allclose(_loss(s2, a2, b, LossConfig()), base)
    # A masked real step does.
    s3 = pred_s.clone()
    s3[:, 5, 0] += 0.1
    assert _loss(s3, pred_a, b, LossConfig()) > base + 1e-3


def test_object_loss_switch_drops_the_object_terms() -> None:
    b = _batch()
    pred_s, pred_a = b["state"].clone(), b["action"].clone()
    pred_s[..., spec.object_slice(0)] += 0.2
    with_obj = _loss(pred_s, pred_a, b, LossConfig())
    without = _loss(pred_s, pred_a, b, LossConfig(object_loss=False))
    assert with_obj > without + 0.1


def test_gripper_weight_scales_bce_and_must_be_nonnegative() -> None:
    b = _batch()
    pred_s, pred_a = b["state"].clone(), b["action"].clone()  # pose terms 0; gripper logits = targets (not ideal)
    l0 = _loss(pred_s, pred_a, b, LossConfig(gripper_weight=0.0))
    l1 = _loss(pred_s, pred_a, b, LossConfig(gripper_weight=1.0))
    l2 = _loss(pred_s, pred_a, b, LossConfig(gripper_weight=2.0))
    assert l0 < 1e-6
    assert torch.allclose(l2 - l0, 2 * (l1 - l0))
    with pytest.raises(ConfigError, match="gripper_weight"):
        LossConfig(gripper_weight=-1.0)


def test_a_gripper_mask_weighs_only_the_gripper_terms() -> None:
    b = _batch()
    pred_s, pred_a = _near_misses(b, seed=1)
    m = b["loss_mask"].float()
    args = (b["state"], b["action"], b["loss_mask"], b["object_mask"], b["extents"], LossConfig())
    _, same = forecast_loss(pred_s, pred_a, *args, gripper_mask=m)
    _, none = forecast_loss(pred_s, pred_a, *args, gripper_mask=0 * m)
    _, half = forecast_loss(pred_s, pred_a, *args, gripper_mask=0.5 * m)
    for k in ("ee", "target", "objects"):
        assert torch.allclose(none[k], same[k]) and torch.allclose(half[k], same[k])
    assert same["cmd"] > 0 and none["cmd"] == 0 and torch.allclose(half["cmd"], 0.5 * same["cmd"])
    assert torch.allclose(half["gripper"], 0.5 * same["gripper"])


def test_an_action_factor_weighs_only_the_action_terms() -> None:
    b = _batch()
    pred_s, pred_a = _near_misses(b, seed=2)
    m = b["loss_mask"].float()
    args = (b["state"], b["action"], b["loss_mask"], b["object_mask"], b["extents"], LossConfig())
    _, plain = forecast_loss(pred_s, pred_a, *args)
    _, none = forecast_loss(pred_s, pred_a, *args, action_factor=torch.zeros_like(m))
    _, half = forecast_loss(pred_s, pred_a, *args, gripper_mask=0.5 * m, action_factor=torch.full_like(m, 0.5))
    for k in ("ee", "objects", "gripper"):
        assert torch.allclose(none[k], plain[k])
    assert plain["target"] > 0 and plain["cmd"] > 0 and none["target"] == 0 and none["cmd"] == 0
    assert torch.allclose(half["target"], 0.5 * plain["target"]) and torch.allclose(half["cmd"], 0.25 * plain["cmd"])


def test_a_float_mask_weighs_steps_and_zero_weight_steps_do_not_count() -> None:
    b = _batch()
    pred_s, pred_a = _near_misses(b, seed=0)
    weight = b["loss_mask"].float()
    weight[:, 6:8] = 0.0  # e.g. robot steps before a take-over
    only_4_5 = dict(b, loss_mask=weight > 0)
    assert torch.allclose(
        _loss(pred_s, pred_a, dict(b, loss_mask=weight), LossConfig()), _loss(pred_s, pred_a, only_4_5, LossConfig())
    )
    # Weight 2 on a step counts it twice: the same as that step appearing in two windows.
    weight2 = b["loss_mask"].float()
    weight2[:, 4] = 2.0
    twice = dict(b, loss_mask=torch.cat([b["loss_mask"], b["loss_mask"]]))
    twice["loss_mask"][2:] = False
    twice["loss_mask"][2:, 4] = True
    for k in ("state", "action", "object_mask", "extents"):
        twice[k] = torch.cat([b[k], b[k]])
    got = _loss(pred_s, pred_a, dict(b, loss_mask=weight2), LossConfig())
    want = _loss(torch.cat([pred_s, pred_s]), torch.cat([pred_a, pred_a]), twice, LossConfig())
    assert torch.allclose(got, want, atol=1e-6)


def test_horizon_weight_decays_from_the_forecast_point_and_is_off_at_zero() -> None:
    observed = torch.tensor([[True, True, False, False, False], [True, False, False, False, False]])
    w = horizon_weight(observed, tau=2.0)
    np.testing.assert_allclose(w[0].numpy(), [1, 1, 1, np.exp(-0.5), np.exp(-1.0)], rtol=1e-6)
    np.testing.assert_allclose(w[1].numpy(), [1, 1, np.exp(-0.5), np.exp(-1.0), np.exp(-1.5)], rtol=1e-6)
    assert torch.equal(horizon_weight(observed, tau=0.0), torch.ones(2, 5))
    assert forecast_offset(observed).tolist() == [[0, 0, 0, 1, 2], [0, 0, 1, 2, 3]]
    with pytest.raises(ConfigError, match="horizon_tau"):
        LossConfig(horizon_tau=-1.0)
