"""The forecast API: load a checkpoint, keep an episode's history, forecast T_f future states and actions.

This is all that the rollout loop, the simulated operator and the browser app see of the model::

    fc = Forecaster.load("runs/stack/best")
    history = fc.new_history()
    history.append(state, action)      # per executed step: the state observed before the action, the action
    f = fc.forecast(history)           # Forecast: f.actions[:T_e] go to Task.step, f.states to the UI

Step k of a forecast is episode step ``len(history) + k``: the step whose state the caller has just observed
(and not yet appended) comes first. Actions come back as absolute world-frame targets with a {0, 1} gripper
command, ready for ``Task.step``; states as in ``spec.py`` with the gripper state as a probability.
"""

from __future__ import annotations

import contextlib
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
from assistive_teleop.train.checkpoint import load_checkpoint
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

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    @property
    def ee_positions(self) -> NDArray[np.float64]:
        """(T_f, 3) forecast end-effector positions (world frame), e.g. for drawing."""
        return self.states[:, :3]


class History:
    """One episode's observed (state, action) pairs and the running cumulative corner distance."""

    def __init__(self) -> None:
        self._states: list[NDArray[np.float64]] = []
        self._actions: list[NDArray[np.float64]] = []
        self._travel: list[float] = []

    def __len__(self) -> int:
        return len(self._states)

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
        if self._states:
            prev = self._states[-1][spec.STATE_EE_POSE]
            step = geometry.corner_distance_steps(np.stack([prev, s[spec.STATE_EE_POSE]]), spec.EE_BOX_EXTENTS)
            self._travel.append(self._travel[-1] + float(step[1]))
        else:
            self._travel.append(0.0)
        self._states.append(s)
        self._actions.append(a)

    def extend(self, states: NDArray[np.floating], actions: NDArray[np.floating]) -> None:
        for s, a in zip(states, actions, strict=True):
            self.append(s, a)

    def last(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """States (n, 36), actions (n, 8) and cumulative corner distance (n,) of the last n steps."""
        return np.stack(self._states[-n:]), np.stack(self._actions[-n:]), np.asarray(self._travel[-n:])


class Forecaster:
    """A trained forecaster ready for rollout.

    Args:
        model: the network (from a checkpoint).
        past_steps, future_steps: T_p and T_f; their sum must fit the model's block size.
        fast: inference mode + bf16 autocast where the CPU/GPU supports it (normalisation stays fp32).
        compile: additionally ``torch.compile`` the network (pays at the paper size; the first call compiles).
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
    ) -> None:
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
        self.bf16 = fast and bf16_supported(self.device)
        self._net: Any = torch.compile(self.model, dynamic=False) if compile else self.model
        # With causal attention, trailing masked steps change nothing before them, so every call can use
        # one fixed length (one compiled graph); bidirectional attention needs the exact length.
        self._fixed_len = past_steps + future_steps if model.cfg.causal else None

    @classmethod
    def load(cls, path: str | Path, **kwargs: Any) -> Forecaster:
        """Load a checkpoint directory (or a training run directory holding ``best/``)."""
        path = Path(path)
        if not (path / "config.json").is_file() and (path / "best" / "config.json").is_file():
            path = path / "best"
        ck = load_checkpoint(path)
        kwargs.setdefault("past_steps", ck.rollout_past)
        kwargs.setdefault("future_steps", ck.rollout_future)
        return cls(ck.model, **kwargs)

    def new_history(self) -> History:
        return History()

    def _inputs(self, history: History) -> tuple[dict[str, torch.Tensor], NDArray[np.float64], int]:
        n = min(len(history), self.past_steps)
        if n == 0:
            raise ConfigError("cannot forecast from an empty history: append at least one observed step")
        states, actions, travel = history.last(n)
        reference = states[-1, spec.STATE_EE_POSE]  # (7,) the window frame: EE at T_p - 1
        s, a = to_window_frame(states, actions, reference)  # (n, 36), (n, 8)
        L = self._fixed_len or n + self.future_steps
        state = np.zeros((1, L, spec.STATE_DIM), dtype=np.float32)
        action = np.zeros((1, L, spec.ACTION_DIM), dtype=np.float32)
        tokens = np.zeros((1, L), dtype=np.int64)
        state[0, :n], action[0, :n] = s, a
        cfg = self.model.cfg
        tokens[0, :n] = geometry.position_tokens(travel, cfg.position_resolution, cfg.num_position_tokens)
        observed = np.arange(L)[None] < n  # (1, L)
        t = {
            "state": torch.from_numpy(state).to(self.device),  # (1, L, 36)
            "action": torch.from_numpy(action).to(self.device),  # (1, L, 8)
            "tokens": torch.from_numpy(tokens).to(self.device),  # (1, L)
            "observed": torch.from_numpy(observed).to(self.device),  # (1, L)
        }
        return t, reference, n

    def forecast(self, history: History) -> Forecast:
        """Forecast the next T_f steps from the last T_p steps of ``history``."""
        t0 = time.perf_counter()
        t, reference, n = self._inputs(history)
        ctx = torch.autocast(self.device.type, dtype=torch.bfloat16) if self.bf16 else contextlib.nullcontext()
        with torch.inference_mode(), ctx:
            pred_s, pred_a = self._net(t["state"], t["action"], t["tokens"], t["observed"])  # (1, L, 36), (1, L, 8)
        fut = slice(n, n + self.future_steps)
        s = pred_s[0, fut].float().cpu().numpy().astype(np.float64)  # (T_f, 36)
        a = pred_a[0, fut].float().cpu().numpy().astype(np.float64)  # (T_f, 8)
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
        )
