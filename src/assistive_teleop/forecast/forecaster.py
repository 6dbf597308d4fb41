"""The forecast API: load a checkpoint, keep an episode's history, forecast T_f future states and actions.

This is all that the rollout loop, the simulated operator and the browser app see of the model::

    fc = Forecaster.load("runs/stack/best")
    history = fc.new_history()
    history.append(state, action)      # per executed step: the state observed before the action, the action
    f = fc.forecast(history)           # Forecast: f.actions[:T_e] go to Task.step, f.states to the UI

Step k of a forecast is episode step ``len(history) + k``: the step whose state the caller has just observed
(and not yet appended) comes first. Actions come back as absolute world-frame targets with a {0, 1} gripper
command, ready for ``Task.step``; states as in ``spec.py`` with the gripper state as a probability.

Uncertainty (``Forecaster(..., uncertainty=True)``): the same moment is also forecast from shorter,
more recent parts of the history (by default the last 90% and 75% of the observed steps), in the same batched
forward pass. Where the model is sure, forgetting older context changes little; where it is not, the
forecasts part. ``Forecast.spread`` (T_f,) is, per step, the largest distance (m) between the end-effector
position forecast from a truncated history and the one forecast from the full history (the path that is
executed and drawn), so it reads directly as the radius of a tube around that path;
``Forecast.command_disagreement`` (T_f,) is the fraction of truncated forecasts whose gripper command
differs. One model, no dropout or ensemble needed; with ``uncertainty=False`` the forward pass is unchanged.
"""

from __future__ import annotations

import contextlib
import copy
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from assistive_teleop import geometry, spec
from assistive_teleop.data.windows import from_window_frame, to_window_frame
from assistive_teleop.errors import ConfigError, SpecError
from assistive_teleop.model.network import ForecastTransformer
from assistive_teleop.train.checkpoint import checkpoint_dir, load_checkpoint
from assistive_teleop.train.loop import bf16_supported

__all__ = ["Forecast", "Forecaster", "History"]


@dataclass(frozen=True)
class Forecast:
    """T_f forecast steps, starting at episode step ``start_step``."""

    states: NDArray[np.float64]  # (T_f, 36) world-frame EE pose, gripper probability, EE-relative objects
    actions: NDArray[np.float64]  # (T_f, 8) absolute world-frame target pose + gripper command in {0, 1}
    gripper_prob: NDArray[np.float64]  # (T_f,) P(gripper closed)
    command_prob: NDArray[np.float64]  # (T_f,) P(close command)
    start_step: int
    past_steps: int  # how many observed steps the model saw
    latency_s: float
    spread: NDArray[np.float64] | None = None  # (T_f,) m; None unless the forecaster estimates uncertainty
    command_disagreement: NDArray[np.float64] | None = None  # (T_f,) in [0, 1]; None likewise

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    @property
    def ee_positions(self) -> NDArray[np.float64]:
        """(T_f, 3) forecast end-effector positions (world frame), e.g. for drawing."""
        return self.states[:, :3]

    def max_spread(self, start: int = 0, steps: int | None = None) -> float | None:
        """The largest ``spread`` (m) over forecast steps ``start .. start + steps - 1``; None without spread."""
        if self.spread is None:
            return None
        part = self.spread[start : None if steps is None else start + steps]
        return float(np.max(part)) if len(part) else 0.0


class History:
    """One episode's observed (state, action) pairs and the running cumulative corner distance.

    Kept in arrays that double when full, so that ``last`` is a slice, not a stack of per-step arrays (the
    forecaster reads 250 steps of it every 10 steps).
    """

    def __init__(self, capacity: int = 512) -> None:
        self._n = 0
        self._states = np.zeros((capacity, spec.STATE_DIM))
        self._actions = np.zeros((capacity, spec.ACTION_DIM))
        self._travel = np.zeros(capacity)

    def __len__(self) -> int:
        return self._n

    def append(self, state: NDArray[np.floating], action: NDArray[np.floating]) -> None:
        """Record one executed step: the state (36,) observed before the action (8,) that was executed."""
        s = np.asarray(state, dtype=np.float64)
        a = np.asarray(action, dtype=np.float64)
        if s.shape != (spec.STATE_DIM,) or a.shape != (spec.ACTION_DIM,):
            raise SpecError(
                f"History.append needs a state ({spec.STATE_DIM},) and an action ({spec.ACTION_DIM},), "
                f"got {s.shape} and {a.shape}"
            )
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(a))):
            raise SpecError("History.append got NaN or inf in the state or action")
        n = self._n
        if n == len(self._states):
            self._states, self._actions, self._travel = (
                np.concatenate([x, np.zeros_like(x)]) for x in (self._states, self._actions, self._travel)
            )
        travel = 0.0
        if n > 0:
            prev = self._states[n - 1, spec.STATE_EE_POSE]
            step = geometry.corner_distance_steps(np.stack([prev, s[spec.STATE_EE_POSE]]), spec.EE_BOX_EXTENTS)
            travel = self._travel[n - 1] + float(step[1])
        self._states[n], self._actions[n], self._travel[n] = s, a, travel
        self._n = n + 1

    def extend(self, states: NDArray[np.floating], actions: NDArray[np.floating]) -> None:
        for s, a in zip(states, actions, strict=True):
            self.append(s, a)

    def last(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """States (n, 36), actions (n, 8) and cumulative corner distance (n,) of the last n steps (copies)."""
        lo = max(self._n - n, 0)
        return self._states[lo : self._n].copy(), self._actions[lo : self._n].copy(), self._travel[lo : self._n].copy()


class Forecaster:
    """A trained forecaster ready for rollout.

    Args:
        model: the network (from a checkpoint).
        past_steps, future_steps: T_p and T_f; their sum must fit the model's block size.
        fast: inference mode + bf16 where the CPU/GPU supports it: a bf16 copy of the network's weights (so no
            per-call weight casts) run under autocast; normalisation stays fp32.
        compile: additionally ``torch.compile`` the network with frozen weights (pays at the paper size; the
            first call compiles, about 10 s there).
        uncertainty: also forecast from truncated histories (one batched pass) and report ``Forecast.spread``.
        truncations: the fractions of the observed past the extra forecasts keep (most recent steps), each in
            (0, 1).
    """

    def __init__(
        self,
        model: ForecastTransformer,
        past_steps: int,
        future_steps: int,
        *,
        fast: bool = True,
        compile: bool = False,
        device: str | torch.device = "cpu",
        uncertainty: bool = False,
        truncations: tuple[float, ...] = (0.9, 0.75),
    ) -> None:
        if uncertainty and (not truncations or not all(0.0 < f < 1.0 for f in truncations)):
            raise ConfigError(f"truncations must be fractions in (0, 1), at least one; got {truncations}")
        if past_steps < 1 or future_steps < 1:
            raise ConfigError(f"past_steps and future_steps must be >= 1, got {past_steps}, {future_steps}")
        if past_steps + future_steps > model.cfg.block_size:
            raise ConfigError(
                f"T_p + T_f = {past_steps} + {future_steps} exceeds the model's block_size {model.cfg.block_size} "
                "(the index embedding); use a shorter past or horizon"
            )
        self.device = torch.device(device)
        self.model = model.to(self.device).eval()
        self.past_steps, self.future_steps = past_steps, future_steps
        self.uncertainty, self.truncations = uncertainty, tuple(truncations)
        self.bf16 = fast and bf16_supported(self.device)
        net = self.model
        if self.bf16:  # measured at the paper size: -25% latency against autocast over fp32 weights
            net = copy.deepcopy(self.model)
            for name, child in net.named_children():
                if name != "normalizer":
                    child.to(torch.bfloat16)
        self._net: Any = torch.compile(net, dynamic=False) if compile else net
        self._compiled = compile
        # With causal attention, trailing masked steps change nothing before them, so every call can use
        # one fixed length (one compiled graph); bidirectional attention needs the exact length.
        self._fixed_len = past_steps + future_steps if model.cfg.causal else None

    @classmethod
    def load(cls, path: str | Path, **kwargs: Any) -> Forecaster:
        """Load a checkpoint directory (or a training run directory holding ``best/``)."""
        path = checkpoint_dir(path)
        ck = load_checkpoint(path)
        kwargs.setdefault("past_steps", ck.rollout_past)
        kwargs.setdefault("future_steps", ck.rollout_future)
        return cls(ck.model, **kwargs)

    def new_history(self) -> History:
        return History()

    def _past_lengths(self, n: int) -> list[int]:
        """The observed steps of each window in the batch: n first, then the distinct truncations."""
        if not self.uncertainty:
            return [n]
        shorter = sorted({max(1, round(n * f)) for f in self.truncations} - {n}, reverse=True)
        return [n, *shorter]

    def _inputs(self, history: History) -> tuple[dict[str, torch.Tensor], NDArray[np.float64], list[int]]:
        n = min(len(history), self.past_steps)
        if n == 0:
            raise ConfigError("cannot forecast from an empty history: append at least one observed step")
        states, actions, travel = history.last(n)
        reference = states[-1, spec.STATE_EE_POSE]  # (7,) the window frame: EE at T_p - 1, shared by all rows
        s, a = to_window_frame(states, actions, reference)  # (n, 36), (n, 8)
        cfg = self.model.cfg
        tok = geometry.position_tokens(travel, cfg.position_resolution, cfg.num_position_tokens)  # (n,)
        lengths = self._past_lengths(n)
        B, L = len(lengths), self._fixed_len or n + self.future_steps
        state = np.zeros((B, L, spec.STATE_DIM), dtype=np.float32)
        action = np.zeros((B, L, spec.ACTION_DIM), dtype=np.float32)
        tokens = np.zeros((B, L), dtype=np.int64)
        for b, m in enumerate(lengths):  # row b sees the most recent m steps, starting at window index 0
            state[b, :m], action[b, :m], tokens[b, :m] = s[n - m :], a[n - m :], tok[n - m :]
        observed = np.arange(L)[None] < np.asarray(lengths)[:, None]  # (B, L)
        t = {
            "state": torch.from_numpy(state).to(self.device),  # (B, L, 36)
            "action": torch.from_numpy(action).to(self.device),  # (B, L, 8)
            "tokens": torch.from_numpy(tokens).to(self.device),  # (B, L)
            "observed": torch.from_numpy(observed).to(self.device),  # (B, L)
        }
        return t, reference, lengths

    def forecast(self, history: History) -> Forecast:
        """Forecast the next T_f steps from the last T_p steps of ``history``."""
        t0 = time.perf_counter()
        t, reference, lengths = self._inputs(history)
        n = lengths[0]
        # Only the future is needed: the last block computes it alone. A compiled network gets one graph per
        # distinct value, so there it is used once the history fills the window (every later call).
        first = min(lengths) if n == self.past_steps or not self._compiled else 0
        ctx = torch.autocast(self.device.type, dtype=torch.bfloat16) if self.bf16 else contextlib.nullcontext()
        with torch.inference_mode(), ctx, self._frozen():
            pred_s, pred_a = self._net(
                t["state"], t["action"], t["tokens"], t["observed"], predict_from=first
            )  # (B, L - first, 36), (B, L - first, 8)
        fut = slice(n - first, n - first + self.future_steps)
        s = pred_s[0, fut].float().cpu().numpy().astype(np.float64)  # (T_f, 36)
        a = pred_a[0, fut].float().cpu().numpy().astype(np.float64)  # (T_f, 8)
        spread = disagreement = None
        if self.uncertainty:
            spread, disagreement = self._spread(pred_s, pred_a, [m - first for m in lengths])
        grip = 1.0 / (1.0 + np.exp(-s[:, spec.STATE_GRIPPER][:, 0]))
        cmd = 1.0 / (1.0 + np.exp(-a[:, spec.ACTION_GRIPPER][:, 0]))
        s, a = from_window_frame(s, a, reference)
        objects = s[:, spec.STATE_OBJECTS].reshape(-1, spec.NUM_SLOTS, spec.POSE_DIM)
        q = objects[..., 3:]
        objects[..., 3:] = np.where(np.linalg.norm(q, axis=-1, keepdims=True) > 1e-6, q, [0.0, 0.0, 0.0, 1.0])
        objects[..., 3:] = geometry.quat_canonical(objects[..., 3:])
        s[:, spec.STATE_OBJECTS] = objects.reshape(-1, spec.NUM_SLOTS * spec.POSE_DIM)
        s[:, spec.STATE_GRIPPER] = grip[:, None]
        a[:, spec.ACTION_GRIPPER] = (cmd > 0.5)[:, None].astype(np.float64)
        return Forecast(
            states=s,
            actions=a,
            gripper_prob=grip,
            command_prob=cmd,
            start_step=len(history),
            past_steps=n,
            latency_s=time.perf_counter() - t0,
            spread=spread,
            command_disagreement=disagreement,
        )

    def _frozen(self) -> contextlib.AbstractContextManager[None]:
        """Compile with the weights frozen into the graph as constants (oneDNN pre-packs them). Paper preset,
        2 cores, back to back: 13.6 -> 10.6 ms per forward. Safe here: a forecaster's weights never change.
        (``torch.compile(options={"freezing": True})`` is silently ignored; the inductor config must be set
        when the first call compiles.)"""
        if not self._compiled:
            return contextlib.nullcontext()
        import torch._inductor.config as inductor_config

        return inductor_config.patch(freezing=True)

    def _spread(
        self, pred_s: torch.Tensor, pred_a: torch.Tensor, lengths: list[int]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per-step spread (T_f,) m and gripper-command disagreement (T_f,) of the truncated rows vs row 0.

        ``lengths``: where each row's forecast starts in ``pred_s`` / ``pred_a``.

        All rows share the window frame (a rigid transform of the world), so distances are taken there.
        """
        T, dev = self.future_steps, pred_s.device
        idx = torch.as_tensor(lengths, device=dev)[:, None] + torch.arange(T, device=dev)  # (B, T_f)
        pos = torch.take_along_dim(pred_s[..., :3].float(), idx[..., None], dim=1)  # (B, T_f, 3)
        g = spec.ACTION_GRIPPER.start
        cmd = torch.take_along_dim(pred_a[..., g].float(), idx, dim=1) > 0.0  # (B, T_f) logit > 0: close
        if len(lengths) == 1:  # a one-step history has nothing to truncate
            return np.zeros(T), np.zeros(T)
        gap = torch.linalg.vector_norm(pos[1:] - pos[:1], dim=-1)  # (B-1, T_f)
        dis = (cmd[1:] != cmd[:1]).float().mean(0)  # (T_f,)
        return gap.amax(0).cpu().numpy().astype(np.float64), dis.cpu().numpy().astype(np.float64)
