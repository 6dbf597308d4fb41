"""Per-dimension affine normalisation of the model's state and action vectors, kept in fp32 and in the checkpoint."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from assistive_teleop import spec
from assistive_teleop.errors import CheckpointError

__all__ = ["Normalizer"]


class Normalizer(nn.Module):
    """x_norm = (x - mean) / std for states (36) and actions (8), in the window frame.

    The gripper dimensions are left as they are (mean 0, std 1): the decoder's gripper outputs are logits for a
    BCE loss, not normalised values. Arithmetic is always fp32, also under bf16 autocast (docs/DESIGN.md lessons).
    The statistics live in the checkpoint's config.json (the buffers are not saved with the weights).
    """

    state_mean: torch.Tensor
    state_std: torch.Tensor
    action_mean: torch.Tensor
    action_std: torch.Tensor

    def __init__(
        self,
        state_mean: NDArray[np.floating] | None = None,
        state_std: NDArray[np.floating] | None = None,
        action_mean: NDArray[np.floating] | None = None,
        action_std: NDArray[np.floating] | None = None,
    ) -> None:
        super().__init__()
        S, A = spec.STATE_DIM, spec.ACTION_DIM
        values = {
            "state_mean": np.zeros(S) if state_mean is None else state_mean,
            "state_std": np.ones(S) if state_std is None else state_std,
            "action_mean": np.zeros(A) if action_mean is None else action_mean,
            "action_std": np.ones(A) if action_std is None else action_std,
        }
        for name, v in values.items():
            t = torch.as_tensor(np.asarray(v, dtype=np.float32).copy())
            want = S if name.startswith("state") else A
            if t.shape != (want,):
                raise CheckpointError(f"normaliser {name} has shape {tuple(t.shape)}, expected ({want},)")
            if not torch.all(torch.isfinite(t)):
                raise CheckpointError(f"normaliser {name} contains NaN or inf")
            if name.endswith("std") and torch.any(t <= 0):
                raise CheckpointError(f"normaliser {name} has non-positive entries; std must be > 0")
            self.register_buffer(name, t, persistent=False)
        # Gripper dimensions pass through unchanged (logits at the output).
        self.state_mean[spec.STATE_GRIPPER] = 0.0
        self.state_std[spec.STATE_GRIPPER] = 1.0
        self.action_mean[spec.ACTION_GRIPPER] = 0.0
        self.action_std[spec.ACTION_GRIPPER] = 1.0

    def normalize_state(self, x: torch.Tensor) -> torch.Tensor:
        return (x.float() - self.state_mean) / self.state_std

    def unnormalize_state(self, x: torch.Tensor) -> torch.Tensor:
        return x.float() * self.state_std + self.state_mean

    def normalize_action(self, x: torch.Tensor) -> torch.Tensor:
        return (x.float() - self.action_mean) / self.action_std

    def unnormalize_action(self, x: torch.Tensor) -> torch.Tensor:
        return x.float() * self.action_std + self.action_mean

    def to_dict(self) -> dict[str, list[float]]:
        return {k: getattr(self, k).tolist() for k in ("state_mean", "state_std", "action_mean", "action_std")}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Normalizer:
        keys = ("state_mean", "state_std", "action_mean", "action_std")
        missing = [k for k in keys if k not in d]
        if missing:
            raise CheckpointError(f"normalisation stats are missing field(s) {missing}")
        return cls(*(np.asarray(d[k], dtype=np.float64) for k in keys))
