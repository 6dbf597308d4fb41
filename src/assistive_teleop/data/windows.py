"""The T_s window sampler: episode windows in the window frame, with past/future, padding masks and tokens.

A window covers T_s consecutive steps of one episode. Its first T_p steps are the observed past; the rest
are the future to forecast. Poses are expressed in the *window frame*, the end-effector pose at step
T_p - 1 (the last observed one), which is defined the same way in training and at rollout:

- the end-effector pose of the state and the target pose of the action become relative to that pose;
- the gripper state, the gripper command and the object poses (already relative to the end effector at
  their own step) are unchanged.

Episodes shorter than T_s are padded at the end; ``valid`` marks the real steps so that padding never
counts in the loss; ``weight`` scales each step's loss by who controlled it (``StepWeights``, after Sirius).
Position tokens quantise the cumulative corner distance of the end-effector box counted from the episode's
first step (``geometry.position_tokens``); an episode cut from a longer one (``crop_before_takeover``) starts
from the travel it had covered there (``attrs["travel_start"]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry, spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.errors import ConfigError, DatasetError

__all__ = [
    "StepWeights",
    "WindowBatch",
    "WindowSampler",
    "episode_travel",
    "from_window_frame",
    "step_weights",
    "to_window_frame",
    "window_statistics",
]

F64 = NDArray[np.float64]


def episode_travel(ee_poses: NDArray[np.floating], start: float = 0.0) -> F64:
    """Cumulative corner distance n_t (metres, before quantisation) of the end-effector box, (T,)."""
    return geometry.cumulative_corner_distance(ee_poses, spec.EE_BOX_EXTENTS, start=start)


@dataclass(frozen=True)
class StepWeights:
    """Loss weight of each step by who controlled it (Sirius, Liu et al. 2022, for assisted episodes).

    Demonstration steps (``ActionMode.DEMO``) weigh 1 and the robot's own steps ``robot`` (0 learns from
    demonstrations and interventions only, as HG-DAgger does). Human interventions weigh ``human``: they are
    the corrections the model lacked. The last ``pre_intervention_s`` seconds of robot control before each
    take-over weigh 0: that is the behaviour the person stepped in to stop (a grasp heading for the wrong
    place, a stall). The simulated operator takes over after at most 8 s without progress, hence 10 s by
    default. ``collected_gripper`` further multiplies the gripper losses (state and command BCE) on every
    step of an assisted episode, to learn the collected paths without their gripper timing. Pure
    demonstrations are unaffected.

    ``collected_action`` likewise multiplies the two action losses (target pose, gripper command) on every
    step of an assisted episode: 0 learns where the collected episodes went (their states) but not the
    actions the robot was commanded there.

    ``nudge_s`` (0: off): only the first ``nudge_s`` seconds of each intervention are learned; later human steps
    weigh 0. A long intervention is the person doing the task over from wherever the robot left it; its first
    seconds are the correction of what the robot did wrong.

    ``max_intervention_s`` (0: off): an intervention longer than this weighs 0 in full; only the short ones are
    learned. In stack, most of the person's steps were a few long interventions that did the whole task over
    after the robot dropped or missed the block, and the short ones finished a placement the robot hovered over
    (results/cpu/continual_v13/).

    ``stop_at_ignored``: a window's future counts only up to its first real step of weight 0. What follows a
    step that is not learned from (the behaviour the person stepped in to stop) happened because of it, and a
    forecast made before it should not learn it: without this, a window whose past ends before a stall learns
    the person's correction at the far end of the stall, i.e. that the hand is still where it stalled seconds
    later (results/cpu/continual_v6/).
    """

    human: float = 2.0
    pre_intervention_s: float = 10.0
    robot: float = 1.0
    collected_gripper: float = 1.0
    control_hz: float = 20.0
    stop_at_ignored: bool = False
    collected_action: float = 1.0
    nudge_s: float = 0.0
    max_intervention_s: float = 0.0

    def __post_init__(self) -> None:
        low = min(
            self.human,
            self.robot,
            self.pre_intervention_s,
            self.collected_gripper,
            self.collected_action,
            self.nudge_s,
            self.max_intervention_s,
        )
        if low < 0 or self.control_hz <= 0:
            raise ConfigError(f"StepWeights must be non-negative (control_hz positive), got {self}")


def human_runs(action_mode: NDArray[np.integer]) -> list[tuple[int, int]]:
    """(first step, length) of each run of human steps (``ActionMode.HUMAN``): the interventions."""
    human = np.asarray(action_mode) == spec.ActionMode.HUMAN
    edges = np.flatnonzero(np.diff(np.r_[0, human.astype(np.int8), 0]))
    return [(int(a), int(b - a)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def step_weights(action_mode: NDArray[np.integer], cfg: StepWeights) -> NDArray[np.float32]:
    """Per-step loss weights (T,) of one episode from its ``action_mode`` (see ``StepWeights``)."""
    mode = np.asarray(action_mode)
    w = np.ones(mode.shape, dtype=np.float32)
    w[mode == spec.ActionMode.ROBOT] = cfg.robot
    w[mode == spec.ActionMode.HUMAN] = cfg.human
    pre = round(cfg.pre_intervention_s * cfg.control_hz)
    nudge = max(1, round(cfg.nudge_s * cfg.control_hz))  # at least the first step when on
    for t, n in human_runs(mode):  # every run of human steps, a take-over or an episode that starts with one
        lo = t  # a take-over: the robot's last `pre` steps before it weigh 0
        while lo > 0 and t - lo < pre and mode[lo - 1] == spec.ActionMode.ROBOT:
            lo -= 1
        w[lo:t] = 0.0
        if cfg.nudge_s > 0:
            w[t + nudge : t + n] = 0.0
        if cfg.max_intervention_s > 0 and n > cfg.max_intervention_s * cfg.control_hz:
            w[t : t + n] = 0.0
    return w


def to_window_frame(
    state: NDArray[np.floating], action: NDArray[np.floating], reference: NDArray[np.floating]
) -> tuple[F64, F64]:
    """World-frame states (..., T, 36) and actions (..., T, 8) into the frame of ``reference`` (..., 7)."""
    ref = np.asarray(reference, dtype=np.float64)[..., None, :]  # (..., 1, 7)
    s = np.array(state, dtype=np.float64)
    a = np.array(action, dtype=np.float64)
    s[..., spec.STATE_EE_POSE] = geometry.relative_pose(ref, s[..., spec.STATE_EE_POSE])
    a[..., spec.ACTION_POSE] = geometry.relative_pose(ref, a[..., spec.ACTION_POSE])
    return s, a


def from_window_frame(
    state: NDArray[np.floating], action: NDArray[np.floating], reference: NDArray[np.floating]
) -> tuple[F64, F64]:
    """The inverse of ``to_window_frame``; predicted quaternions are normalised (w >= 0) on the way."""
    ref = np.asarray(reference, dtype=np.float64)[..., None, :]  # (..., 1, 7)
    s = np.array(state, dtype=np.float64)
    a = np.array(action, dtype=np.float64)
    s[..., spec.STATE_EE_POSE] = geometry.pose_compose(ref, s[..., spec.STATE_EE_POSE])
    a[..., spec.ACTION_POSE] = geometry.pose_compose(ref, a[..., spec.ACTION_POSE])
    return s, a


@dataclass
class WindowBatch:
    """B windows of T steps (numpy; the trainer moves them to torch)."""

    state: NDArray[np.float32]  # (B, T, 36) window frame, zero on padding
    action: NDArray[np.float32]  # (B, T, 8) window frame, zero on padding
    tokens: NDArray[np.int64]  # (B, T) quantised cumulative corner distance
    observed: NDArray[np.bool_]  # (B, T) t < T_p: the inputs the model may see
    valid: NDArray[np.bool_]  # (B, T) real steps (False on padding past the episode's end)
    object_mask: NDArray[np.bool_]  # (B, T, NUM_SLOTS) present object slots
    extents: NDArray[np.float32]  # (B, NUM_SLOTS, 3) object box sizes
    reference: NDArray[np.float64]  # (B, 7) world pose of the window frame (EE at T_p - 1)
    past_len: NDArray[np.int64]  # (B,) T_p
    start: NDArray[np.int64]  # (B,) the episode step of each window's first step (< 0 in a padded wait)
    weight: NDArray[np.float32]  # (B, T) per-step loss weight (StepWeights), 0 on padding
    gripper_factor: NDArray[np.float32]  # (B, T) extra factor on the gripper losses (StepWeights.collected_gripper)
    action_factor: NDArray[np.float32]  # (B, T) extra factor on the action losses (StepWeights.collected_action)
    actor: NDArray[np.int64]  # (B, T) who acted: 0 the robot, 1 the expert (demonstration or intervention)

    @property
    def loss_mask(self) -> NDArray[np.bool_]:
        """(B, T) the steps the loss covers: future (t >= T_p) and real."""
        return self.valid & ~self.observed

    @property
    def loss_weight(self) -> NDArray[np.float32]:
        """(B, T) ``loss_mask`` times each step's weight: what the loss averages with."""
        return (self.loss_mask * self.weight).astype(np.float32)

    @property
    def gripper_loss_weight(self) -> NDArray[np.float32]:
        """(B, T) ``loss_weight`` times ``gripper_factor``: what the gripper losses are summed with."""
        return (self.loss_weight * self.gripper_factor).astype(np.float32)

    def __len__(self) -> int:
        return int(self.state.shape[0])


class WindowSampler:
    """Samples training windows from a list of episodes, uniformly over their time steps.

    Args:
        episodes: the episodes (any split); each needs at least 2 steps (one past, one future).
        window: T_s, steps per window.
        past_range: (min, max) of T_p, sampled uniformly (inclusive) and capped so that at least one real
            future step remains. The paper uses (1, 350) with T_s = 400.
        token_resolution, num_tokens: the position-token quantisation (``ModelConfig``).
        weights: per-step loss weights by who controlled (default ``StepWeights()``; None: all 1).
        anchor: where a window starts. ``"start"``: uniformly in [0, L - T_s], then T_p ~ U(past_range).
            ``"forecast"``: as the rollout places it. The forecast point c (the first step to predict) is drawn
            uniformly over the episode, P ~ U(past_range), T_p = min(c, P), and the window starts at c - T_p.
            A window with fewer than P past steps then always starts at the episode's first step, as every
            rollout window does until T_p steps have been executed. With "start", an episode longer than
            T_s gives windows that start mid-episode with a short past, which a rollout never shows the model.
        pad_start: each sampled window's episode first waits a random 0 .. ``pad_start`` steps at its first
            state (holding: target = that pose, gripper command as at its first step; no travel). The
            demonstrations then no longer tell the model *when* things happen: a model that has learned to
            close the gripper at the step the demonstrations usually did (results/cpu/clock_stack/) cannot
            read that step off the window index any more. Validation windows are never padded.
        drift_past: metres; half of the sampled windows (beyond the paper, after ChauffeurNet's perturbed
            histories, Bansal et al. 2018) see a past whose end effector drifted off the demonstration: over
            its last 1 .. ``drift_ramp`` observed steps the hand and its commanded targets move linearly away,
            to a random offset of up to this length at step T_p - 1 (any direction), and the objects, which
            stayed where they were, are seen from there. The future is left as the demonstration went on, so
            the model learns to come back to it, where a rollout's own drifted history otherwise shows it a
            past the demonstrations never had (results/cpu/closed_loop_drift/). Only a past whose drifted
            steps all command the gripper open is drifted, so that no held object is seen as left behind.
            The position tokens keep the demonstration's travel. Validation windows are never drifted; 0: off.
        drift_ramp: the most steps over which ``drift_past`` builds up (drawn per window, capped at T_p).
    """

    def __init__(
        self,
        episodes: Sequence[Episode],
        window: int,
        past_range: tuple[int, int],
        token_resolution: float,
        num_tokens: int,
        weights: StepWeights | None = StepWeights(),
        anchor: Literal["start", "forecast"] = "start",
        pad_start: int = 0,
        drift_past: float = 0.0,
        drift_ramp: int = 10,
    ) -> None:
        if anchor not in ("start", "forecast"):
            raise ConfigError(f"anchor must be 'start' or 'forecast', got {anchor!r}")
        if pad_start < 0:
            raise ConfigError(f"pad_start must be >= 0, got {pad_start}")
        if not (np.isfinite(drift_past) and drift_past >= 0) or drift_ramp < 1:
            raise ConfigError(f"drift_past must be >= 0 m and drift_ramp >= 1 step, got {drift_past}, {drift_ramp}")
        self.anchor, self.pad_start = anchor, pad_start
        self.drift_past, self.drift_ramp = float(drift_past), int(drift_ramp)
        lo, hi = past_range
        if window < 2:
            raise ConfigError(f"window (T_s) must be at least 2 steps, got {window}")
        if not 1 <= lo <= hi < window:
            raise ConfigError(f"past_range {past_range} must satisfy 1 <= min <= max < window ({window})")
        usable = [ep for ep in episodes if len(ep) >= 2]
        if not usable:
            raise DatasetError(
                f"no usable episodes: {len(episodes)} given, none with at least 2 steps; record longer episodes"
            )
        self.window, self.past_range = window, (lo, hi)
        self.token_resolution, self.num_tokens = token_resolution, num_tokens
        self.lengths = np.array([len(ep) for ep in usable], dtype=np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(self.lengths)[:-1]])
        self._state = np.concatenate([ep.state_vec for ep in usable]).astype(np.float64)
        self._action = np.concatenate([ep.action_vec for ep in usable]).astype(np.float64)
        self._travel = np.concatenate(
            [
                episode_travel(ep.state_vec[:, spec.STATE_EE_POSE], start=float(ep.attrs.get("travel_start", 0.0)))
                for ep in usable
            ]
        )
        self._objmask = np.concatenate([ep.object_mask for ep in usable]).astype(bool)
        self._extents = np.stack([ep.entity_extents for ep in usable]).astype(np.float32)  # (E, J, 3)
        self._weight = np.concatenate(
            [
                np.ones(len(ep), np.float32) if weights is None else step_weights(ep.action_mode, weights)
                for ep in usable
            ]
        )
        collected = np.concatenate([ep.action_mode != spec.ActionMode.DEMO for ep in usable])
        gripper, action = (1.0, 1.0) if weights is None else (weights.collected_gripper, weights.collected_action)
        self._gripper_factor = np.where(collected, gripper, 1.0).astype(np.float32)
        self._action_factor = np.where(collected, action, 1.0).astype(np.float32)
        self._actor = np.concatenate([ep.action_mode != spec.ActionMode.ROBOT for ep in usable]).astype(np.int64)
        self.stop_at_ignored = weights is not None and weights.stop_at_ignored

    @property
    def num_episodes(self) -> int:
        return len(self.lengths)

    def sample(self, batch_size: int, rng: np.random.Generator) -> WindowBatch:
        """``batch_size`` random windows; episodes are drawn in proportion to their length."""
        ep = rng.choice(self.num_episodes, size=batch_size, p=self.lengths / self.lengths.sum())
        pad = rng.integers(0, self.pad_start + 1, size=batch_size)  # (B,) steps of waiting before step 0
        L = self.lengths[ep] + pad
        if self.anchor == "forecast":
            c = rng.integers(1, L)  # (B,) first predicted step: 1 .. L - 1
            past = np.minimum(c, rng.integers(self.past_range[0], self.past_range[1] + 1, size=batch_size))  # (B,)
            start = c - past
        else:
            start = rng.integers(0, np.maximum(L - self.window, 0) + 1)  # (B,)
            n_real = np.minimum(self.window, L - start)  # (B,)
            hi = np.minimum(self.past_range[1], n_real - 1)
            lo = np.minimum(self.past_range[0], hi)
            past = rng.integers(lo, hi + 1)  # (B,)
        drift, ramp = self._draw_drift(ep, start - pad + past, past, rng) if self.drift_past > 0 else (None, None)
        return self.make(ep, start, past, pad, drift, ramp)

    def _draw_drift(
        self, ep: NDArray[np.int64], c: NDArray[np.int64], past: NDArray[np.int64], rng: np.random.Generator
    ) -> tuple[F64, NDArray[np.int64]]:
        """Per window, the world-frame drift (B, 3) at step T_p - 1 and its ramp (B,) (``drift_past``): zero for
        half of them and for those whose drifted steps (episode steps c - ramp .. c - 1) do not all command
        the gripper open."""
        B = len(ep)
        ramp = np.minimum(rng.integers(1, self.drift_ramp + 1, size=B), past)  # (B,)
        direction = rng.normal(size=(B, 3))
        direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
        length = rng.uniform(0.0, self.drift_past, size=B) * (rng.random(B) < 0.5)  # (B,)
        k = np.arange(self.drift_ramp)[None, :]  # (1, R)
        step = np.clip(c[:, None] - 1 - k, 0, self.lengths[ep][:, None] - 1)  # (B, R) the ramp's steps, backwards
        closing = self._action[self.offsets[ep][:, None] + step, spec.ACTION_GRIPPER.start] >= 0.5  # (B, R)
        held = (closing & (k < ramp[:, None])).any(1)  # (B,)
        return direction * np.where(held, 0.0, length)[:, None], ramp

    def make(
        self,
        ep: NDArray[np.int64],
        start: NDArray[np.int64],
        past: NDArray[np.int64],
        pad: NDArray[np.int64] | None = None,
        drift: NDArray[np.floating] | None = None,
        ramp: NDArray[np.int64] | None = None,
    ) -> WindowBatch:
        """The windows of episodes ``ep`` starting at ``start`` with T_p = ``past`` (all (B,)); ``pad``: steps
        of waiting put before each episode's first step (``pad_start``), counted in ``start``; ``drift`` (B, 3)
        and ``ramp`` (B,): each past's drift at step T_p - 1 and the steps it builds up over (``drift_past``)."""
        T = self.window
        pad = np.zeros_like(ep) if pad is None else pad
        L = self.lengths[ep][:, None]  # (B, 1)
        t = np.arange(T)[None, :]  # (1, T)
        step = start[:, None] + t - pad[:, None]  # (B, T) episode step; negative while waiting
        valid = step < L  # (B, T)
        idx = self.offsets[ep][:, None] + np.clip(step, 0, L - 1)  # (B, T) clamped gather
        states, actions = self._state[idx], self._action[idx]  # (B, T, 36), (B, T, 8)
        waiting = step < 0  # (B, T)
        if waiting.any():  # hold: the target is the first pose (the gripper command stays the first step's)
            actions = actions.copy()
            actions[..., spec.ACTION_POSE] = np.where(
                waiting[..., None], states[..., spec.STATE_EE_POSE], actions[..., spec.ACTION_POSE]
            )
        if drift is not None and ramp is not None:
            states, actions = _drifted_past(states, actions, self._objmask[idx], past, drift, ramp)
        ref = states[np.arange(len(ep)), past - 1, spec.STATE_EE_POSE]  # (B, 7) the EE at T_p - 1
        state, action = to_window_frame(states, actions, ref)  # (B, T, 36), (B, T, 8)
        state[~valid] = 0.0
        action[~valid] = 0.0
        tokens = geometry.position_tokens(self._travel[idx], self.token_resolution, self.num_tokens)  # (B, T)
        weight = np.where(valid, self._weight[idx], 0.0).astype(np.float32)  # (B, T)
        if self.stop_at_ignored:  # the future counts up to its first real step of weight 0
            ignored = valid & (t >= past[:, None]) & (weight == 0.0)  # (B, T)
            first = np.where(ignored.any(1), ignored.argmax(1), T)  # (B,)
            weight[t >= first[:, None]] = 0.0
        return WindowBatch(
            state=state.astype(np.float32),
            action=action.astype(np.float32),
            tokens=tokens,
            observed=t < past[:, None],
            valid=valid,
            object_mask=self._objmask[idx] & valid[..., None],
            extents=self._extents[ep],
            reference=ref,
            past_len=past.astype(np.int64),
            start=(start - pad).astype(np.int64),
            weight=weight,
            gripper_factor=self._gripper_factor[idx],
            action_factor=self._action_factor[idx],
            actor=np.where(valid, self._actor[idx], 1),
        )


def _drifted_past(
    states: F64,
    actions: F64,
    object_mask: NDArray[np.bool_],
    past: NDArray[np.int64],
    drift: NDArray[np.floating],
    ramp: NDArray[np.int64],
) -> tuple[F64, F64]:
    """World-frame windows (B, T, 36), (B, T, 8) whose hand and targets drift linearly over each past's last
    ``ramp`` steps to ``drift`` (B, 3) at step T_p - 1; the objects stay put, so their poses in the end-effector
    frame move the other way. The future is unchanged."""
    t = np.arange(states.shape[1])[None, :]  # (1, T)
    share = np.clip((t - (past - ramp)[:, None] + 1) / ramp[:, None], 0.0, 1.0) * (t < past[:, None])  # (B, T)
    shift = share[..., None] * np.asarray(drift, dtype=np.float64)[:, None, :]  # (B, T, 3)
    states, actions = states.copy(), actions.copy()
    states[..., 0:3] += shift
    actions[..., 0:3] += shift
    seen = geometry.quat_rotate(geometry.quat_conjugate(states[..., 3:7]), shift)  # (B, T, 3) in the EE frame
    for j in range(spec.NUM_SLOTS):
        pos = spec.object_slice(j).start
        states[..., pos : pos + 3] -= seen * object_mask[..., j : j + 1]
    return states, actions


def window_statistics(sampler: WindowSampler, num_windows: int = 512, seed: int = 0) -> dict[str, F64]:
    """Mean and std of window-frame states and actions over the real steps of sampled windows.

    Object slots count only where present; a dimension that never varies gets std 1e-3 (not 0). These are
    the normalisation statistics stored in the checkpoint.
    """
    rng = np.random.default_rng(seed)
    chunks = [sampler.sample(min(64, num_windows - i), rng) for i in range(0, num_windows, 64)]
    states = np.concatenate([b.state[b.valid] for b in chunks]).astype(np.float64)  # (N, 36)
    actions = np.concatenate([b.action[b.valid] for b in chunks]).astype(np.float64)  # (N, 8)
    present = np.concatenate([b.object_mask[b.valid] for b in chunks])  # (N, J)
    w = np.ones_like(states)
    w[:, spec.STATE_OBJECTS] = np.repeat(present, spec.POSE_DIM, axis=1)
    count = w.sum(0)
    s_mean = np.where(count > 0, (w * states).sum(0) / np.maximum(count, 1), 0.0)
    s_var = np.where(count > 1, (w * (states - s_mean) ** 2).sum(0) / np.maximum(count, 1), 1.0)
    return {
        "state_mean": s_mean,
        "state_std": np.maximum(np.sqrt(s_var), 1e-3),
        "action_mean": actions.mean(0),
        "action_std": np.maximum(actions.std(0), 1e-3),
    }
