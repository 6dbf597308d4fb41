"""The T_s window sampler: window frame, padding masks, T_p range, tokens from the episode start, statistics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from assistive_teleop import geometry, spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.windows import (
    StepWeights,
    WindowSampler,
    episode_travel,
    from_window_frame,
    step_weights,
    to_window_frame,
    window_statistics,
)
from assistive_teleop.errors import ConfigError, DatasetError
from assistive_teleop.train.synthetic import synthetic_episode, synthetic_episodes

RES, NTOK = 0.05, 1024


def test_window_frame_round_trip_and_reference_is_identity() -> None:
    ep = synthetic_episode(0)
    ref = ep.state_vec[30, spec.STATE_EE_POSE]
    s, a = to_window_frame(ep.state_vec[:50], ep.action_vec[:50], ref)
    np.testing.assert_allclose(s[30, spec.STATE_EE_POSE], [0, 0, 0, 0, 0, 0, 1], atol=1e-12)
    np.testing.assert_array_equal(s[:, 7:], ep.state_vec[:50, 7:])  # gripper and EE-relative objects unchanged
    s2, a2 = from_window_frame(s, a, ref)
    np.testing.assert_allclose(s2[:, :3], ep.state_vec[:50, :3], atol=1e-12)
    np.testing.assert_allclose(
        geometry.box_corners(a2[:, :7], spec.EE_BOX_EXTENTS),
        geometry.box_corners(ep.action_vec[:50, :7], spec.EE_BOX_EXTENTS),
        atol=1e-12,
    )


def test_windows_of_long_episodes_respect_past_range_and_have_future_steps() -> None:
    sampler = WindowSampler(synthetic_episodes(5), 100, (10, 60), RES, NTOK)
    b = sampler.sample(64, np.random.default_rng(0))
    assert b.state.shape == (64, 100, spec.STATE_DIM) and b.action.shape == (64, 100, spec.ACTION_DIM)
    assert np.all((b.past_len >= 10) & (b.past_len <= 60))
    np.testing.assert_array_equal(b.observed.sum(1), b.past_len)
    assert np.all(b.valid)  # every synthetic episode is longer than 100 steps
    assert np.all(b.loss_mask.sum(1) == 100 - b.past_len)
    # The last observed step is the window frame's origin.
    last = b.state[np.arange(64), b.past_len - 1, :7]
    np.testing.assert_allclose(last, np.tile([0, 0, 0, 0, 0, 0, 1], (64, 1)), atol=1e-6)


def test_short_episodes_are_padded_and_padding_never_counts() -> None:
    ep = synthetic_episode(1)
    n = len(ep)
    sampler = WindowSampler([ep], n + 50, (1, n + 40), RES, NTOK)
    b = sampler.sample(32, np.random.default_rng(1))
    np.testing.assert_array_equal(b.valid.sum(1), np.full(32, n))
    assert not np.any(b.loss_mask[:, n:])
    assert np.all(b.past_len <= n - 1)  # at least one real future step
    assert np.all(b.state[:, n:] == 0) and not np.any(b.object_mask[:, n:])


def test_padded_start_waits_at_the_first_state_and_shifts_the_clock() -> None:
    ep = synthetic_episode(3)
    sampler = WindowSampler([ep], 80, (1, 60), RES, NTOK, pad_start=30)
    plain = sampler.make(np.array([0]), np.array([0]), np.array([40]))
    b = sampler.make(np.array([0]), np.array([0]), np.array([40]), pad=np.array([12]))
    # 12 steps of holding at the first state, then the episode; the same steps seen 12 window steps later.
    world_s, world_a = from_window_frame(b.state[0], b.action[0], b.reference[0])
    np.testing.assert_allclose(world_s[:13, :7], np.tile(ep.state_vec[0, :7], (13, 1)), atol=1e-9)
    np.testing.assert_allclose(world_a[:12, :7], np.tile(ep.state_vec[0, :7], (12, 1)), atol=1e-9)  # hold
    np.testing.assert_array_equal(b.action[0, :12, 7], np.full(12, ep.action_vec[0, 7], dtype=np.float32))
    np.testing.assert_array_equal(b.tokens[0, :13], np.zeros(13))  # no travel while waiting
    np.testing.assert_allclose(
        world_s[12:], from_window_frame(plain.state[0], plain.action[0], plain.reference[0])[0][:68], atol=1e-6
    )
    assert b.start[0] == -12 and np.all(b.valid)
    # Sampling draws the wait per window, 0 .. pad_start; validation-style samplers never pad.
    drawn = sampler.sample(256, np.random.default_rng(0))
    waits = -np.minimum(drawn.start, 0)
    assert waits.max() <= 30 and len(np.unique(waits)) > 10
    assert np.all(WindowSampler([ep], 80, (1, 60), RES, NTOK).sample(64, np.random.default_rng(0)).start >= 0)
    with pytest.raises(ConfigError, match="pad_start"):
        WindowSampler([ep], 80, (1, 60), RES, NTOK, pad_start=-1)


def _object_positions_in_world(state: np.ndarray, ep: Episode) -> np.ndarray:
    """(T, J, 3) world positions of the present object slots of world-frame states (T, 36)."""
    rel = state[:, spec.STATE_OBJECTS].reshape(len(state), spec.NUM_SLOTS, spec.POSE_DIM)[..., :3]
    quat = np.repeat(state[:, None, 3:7], spec.NUM_SLOTS, axis=1)
    return (state[:, None, :3] + geometry.quat_rotate(quat, rel))[:, ep.object_mask[0]]


def test_drifted_past_moves_the_hand_and_its_targets_off_the_path_and_leaves_the_objects_and_the_future() -> None:
    ep = synthetic_episode(3)
    sampler = WindowSampler([ep], 80, (1, 60), RES, NTOK, drift_past=0.05, drift_ramp=10)
    first = np.array([0]), np.array([20]), np.array([30])  # episode 0, window at step 20, T_p = 30
    plain = sampler.make(*first)
    delta = np.array([[0.03, 0.0, -0.01]])
    b = sampler.make(*first, drift=delta, ramp=np.array([5]))
    s0, a0 = from_window_frame(plain.state[0], plain.action[0], plain.reference[0])
    s1, a1 = from_window_frame(b.state[0], b.action[0], b.reference[0])
    # The last 5 observed steps drift by 1/5 .. 5/5 of delta; the steps before and the whole future do not.
    share = np.zeros(80)
    share[25:30] = np.arange(1, 6) / 5
    for x1, x0 in ((s1, s0), (a1, a0)):
        np.testing.assert_allclose(x1[:, :3] - x0[:, :3], share[:, None] * delta, atol=1e-6)
        np.testing.assert_allclose(x1[:, 3:7], x0[:, 3:7], atol=1e-6)
    np.testing.assert_allclose(b.reference[0, :3], ep.state_vec[49, :3] + delta[0], atol=1e-9)  # the EE at T_p - 1
    # The objects stayed where they were: seen from the drifted hand, they are at the same world positions.
    np.testing.assert_allclose(_object_positions_in_world(s1, ep), _object_positions_in_world(s0, ep), atol=1e-5)
    assert np.abs(b.state[0, 25:30, spec.STATE_OBJECTS] - plain.state[0, 25:30, spec.STATE_OBJECTS]).max() > 0.01
    np.testing.assert_array_equal(b.tokens, plain.tokens)
    np.testing.assert_array_equal(b.state[0, :, spec.object_slice(3)], 0.0)  # empty slots stay empty


def test_drift_is_drawn_for_half_the_windows_up_to_its_length_and_never_while_the_gripper_is_closed() -> None:
    ep = synthetic_episode(3)
    sampler = WindowSampler([ep], 80, (1, 60), RES, NTOK, drift_past=0.05, drift_ramp=10)
    rng = np.random.default_rng(0)
    n = 4000
    c = rng.integers(1, len(ep), size=n)  # first predicted step
    past = np.minimum(c, rng.integers(1, 61, size=n))
    drift, ramp = sampler._draw_drift(np.zeros(n, np.int64), c, past, rng)
    length = np.linalg.norm(drift, axis=1)
    assert length.max() <= 0.05 and np.all((ramp >= 1) & (ramp <= np.minimum(10, past)))
    closed = np.array([np.any(ep.action_vec[max(ci - r, 0) : ci, 7] >= 0.5) for ci, r in zip(c, ramp, strict=True)])
    assert closed.any() and not np.any(length[closed] > 0)
    assert 0.4 < np.mean(length[~closed] > 0) < 0.6
    # Sampled windows' pasts are drifted (their observed states are not the demonstration's); futures never.
    drawn = sampler.sample(64, np.random.default_rng(1))
    again = sampler.make(np.zeros(64, np.int64), drawn.start, drawn.past_len)
    moved = np.abs(from_window_frame(drawn.state, drawn.action, drawn.reference)[0][..., :3]
                   - from_window_frame(again.state, again.action, again.reference)[0][..., :3]) > 1e-6  # fmt: skip
    assert moved[drawn.observed].any() and not moved[drawn.valid & ~drawn.observed].any()
    with pytest.raises(ConfigError, match="drift_past"):
        WindowSampler([ep], 80, (1, 60), RES, NTOK, drift_past=-0.01)


def test_tokens_count_travel_from_the_episode_start() -> None:
    ep = synthetic_episode(2)
    sampler = WindowSampler([ep], 50, (5, 40), RES, NTOK)
    b = sampler.make(np.array([0]), np.array([100]), np.array([20]))
    travel = episode_travel(ep.state_vec[:, :7])
    np.testing.assert_array_equal(b.tokens[0], geometry.position_tokens(travel[100:150], RES, NTOK))
    assert b.tokens[0, 0] > 0  # not restarted at the window's start


def test_bad_data_and_bad_ranges_raise_project_errors() -> None:
    short = synthetic_episode(3)
    one_step = type(short)(**{**short.__dict__, **{k: getattr(short, k)[:1] for k in (
        "state_vec", "action_vec", "object_mask", "action_mode", "sim_states", "env_actions")}})  # fmt: skip
    with pytest.raises(DatasetError, match="no usable episodes"):
        WindowSampler([one_step], 50, (1, 40), RES, NTOK)
    with pytest.raises(ConfigError, match="past_range"):
        WindowSampler([short], 50, (1, 50), RES, NTOK)


def test_statistics_are_finite_positive_and_ignore_empty_slots() -> None:
    sampler = WindowSampler(synthetic_episodes(4), 100, (1, 80), RES, NTOK)
    st = window_statistics(sampler, 128)
    assert all(np.all(np.isfinite(v)) for v in st.values())
    assert np.all(st["state_std"] > 0) and np.all(st["action_std"] > 0)
    empty = spec.object_slice(3)
    np.testing.assert_array_equal(st["state_mean"][empty], 0.0)
    np.testing.assert_array_equal(st["state_std"][empty], 1.0)
    assert st["state_std"][0] > 0.01  # the EE moves in the window frame


def test_step_weights_drop_the_robot_steps_before_each_take_over_and_weigh_up_the_human_ones() -> None:
    R, H, D = spec.ActionMode.ROBOT, spec.ActionMode.HUMAN, spec.ActionMode.DEMO
    cfg = StepWeights(human=3.0, pre_intervention_s=0.5, control_hz=20.0)  # 10 steps
    mode = np.array([R] * 30 + [H] * 10 + [R] * 4 + [H] * 5 + [R] * 20, dtype=np.int8)
    w = step_weights(mode, cfg)
    np.testing.assert_array_equal(w[:20], 1.0)
    np.testing.assert_array_equal(w[20:30], 0.0)  # the 10 steps before the first take-over
    np.testing.assert_array_equal(w[30:40], 3.0)
    np.testing.assert_array_equal(w[40:44], 0.0)  # a short robot stretch: only it, not the human steps before
    np.testing.assert_array_equal(w[44:49], 3.0)
    np.testing.assert_array_equal(w[49:], 1.0)  # handed back and finished: kept
    np.testing.assert_array_equal(step_weights(np.full(50, D, np.int8), cfg), 1.0)
    only_people = step_weights(mode, StepWeights(human=2.0, robot=0.0))
    np.testing.assert_array_equal(only_people, np.where(mode == H, 2.0, 0.0))
    # Only the first 0.2 s (4 steps) of each intervention: the rest of the 10-step one weighs 0.
    nudged = step_weights(mode, dataclasses.replace(cfg, nudge_s=0.2))
    np.testing.assert_array_equal(nudged[30:34], 3.0)
    np.testing.assert_array_equal(nudged[34:40], 0.0)
    np.testing.assert_array_equal(nudged[44:48], 3.0)
    np.testing.assert_array_equal(nudged[48], 0.0)
    np.testing.assert_array_equal(np.delete(nudged, np.r_[34:40, 48]), np.delete(w, np.r_[34:40, 48]))
    with pytest.raises(ConfigError):
        StepWeights(human=-1.0)
    # Only the interventions of at most 0.25 s (5 steps): the 10-step one weighs 0 in full, the 5-step one not.
    short = step_weights(mode, dataclasses.replace(cfg, max_intervention_s=0.25))
    np.testing.assert_array_equal(short[30:40], 0.0)
    np.testing.assert_array_equal(short[44:49], 3.0)
    np.testing.assert_array_equal(np.delete(short, np.r_[30:40]), np.delete(w, np.r_[30:40]))
    with pytest.raises(ConfigError):
        StepWeights(nudge_s=-1.0)
    # A limit shorter than one control step still filters (every intervention is longer), and so does a nudge.
    tiny = step_weights(mode, dataclasses.replace(cfg, max_intervention_s=0.01, nudge_s=0.01))
    np.testing.assert_array_equal(tiny[mode == H], 0.0)
    first_step = step_weights(mode, dataclasses.replace(cfg, nudge_s=0.01))
    np.testing.assert_array_equal(first_step[[30, 31, 44, 45]], [3, 0, 3, 0])
    with pytest.raises(ConfigError):
        StepWeights(max_intervention_s=-1.0)


def _assisted(seed: int) -> Episode:
    """A synthetic episode driven by the robot for its first half and by a person for the second."""
    ep = synthetic_episode(seed)
    mode = np.full(len(ep), spec.ActionMode.ROBOT, np.int8)
    mode[len(ep) // 2 :] = spec.ActionMode.HUMAN
    return dataclasses.replace(ep, action_mode=mode)


def test_sampled_windows_carry_the_step_weights() -> None:
    ep = _assisted(2)
    n, mode = len(ep), ep.action_mode
    cfg = StepWeights(human=2.0, pre_intervention_s=1.0)
    b = WindowSampler([ep], n + 10, (1, 5), RES, NTOK, cfg).make(np.array([0]), np.array([0]), np.array([3]))
    np.testing.assert_array_equal(b.weight[0, :n], step_weights(mode, cfg))
    assert np.all(b.weight[0, n:] == 0)  # padding
    assert np.all(b.loss_weight[0, :3] == 0)  # observed past
    assert np.all(b.loss_weight[0, n // 2 - 20 : n // 2] == 0) and np.all(b.loss_weight[0, n // 2 : n] == 2.0)
    plain = WindowSampler([ep], n + 10, (1, 5), RES, NTOK, None).make(np.array([0]), np.array([0]), np.array([3]))
    np.testing.assert_array_equal(plain.loss_weight, plain.loss_mask.astype(np.float32))
    np.testing.assert_array_equal(b.gripper_loss_weight, b.loss_weight)  # the factor is 1 by default


def test_stop_at_ignored_cuts_each_window_future_at_its_first_step_of_weight_zero() -> None:
    ep = _assisted(2)  # robot for the first half, then a person; the 20 steps before the take-over weigh 0
    n = len(ep)
    cfg = StepWeights(human=2.0, pre_intervention_s=1.0, stop_at_ignored=True)
    sampler = WindowSampler([ep, synthetic_episode(3)], n + 10, (1, n - 1), RES, NTOK, cfg)
    # Forecast point before the ignored stretch: the robot's steps up to it count, the person's after it not.
    early = sampler.make(np.array([0]), np.array([0]), np.array([3]))
    np.testing.assert_array_equal(early.loss_weight[0, 3 : n // 2 - 20], 1.0)
    assert np.all(early.loss_weight[0, n // 2 - 20 :] == 0)
    # Forecast point inside it: nothing counts. At the take-over: the person's steps count.
    inside = sampler.make(np.array([0]), np.array([0]), np.array([n // 2 - 10]))
    assert np.all(inside.loss_weight == 0)
    at = sampler.make(np.array([0]), np.array([0]), np.array([n // 2]))
    np.testing.assert_array_equal(at.loss_weight[0, n // 2 : n], 2.0)
    # A demonstration (every step weight 1) is unaffected; so is everything with the switch off.
    demo = sampler.make(np.array([1]), np.array([0]), np.array([3]))
    np.testing.assert_array_equal(demo.loss_weight, demo.loss_mask.astype(np.float32))
    off = WindowSampler([ep], n + 10, (1, n - 1), RES, NTOK, StepWeights(human=2.0, pre_intervention_s=1.0))
    assert off.make(np.array([0]), np.array([0]), np.array([3])).loss_weight[0, n // 2 : n].min() == 2.0


def test_collected_gripper_factor_scales_the_gripper_weight_of_assisted_steps_only() -> None:
    demo = synthetic_episode(3)
    assisted = _assisted(4)
    cfg = StepWeights(human=2.0, pre_intervention_s=0.0, collected_gripper=0.25)
    sampler = WindowSampler([demo, assisted], 300, (1, 5), RES, NTOK, cfg)
    b = sampler.make(np.array([0, 1]), np.array([0, 0]), np.array([3, 3]))
    np.testing.assert_array_equal(b.gripper_loss_weight[0], b.loss_weight[0])  # the demonstration: unchanged
    np.testing.assert_allclose(b.gripper_loss_weight[1], 0.25 * b.loss_weight[1])
    assert b.loss_weight[1].max() == 2.0  # the pose losses keep the step weights
    with pytest.raises(ConfigError):
        StepWeights(collected_gripper=-0.5)
    learn_states = WindowSampler([demo, assisted], 300, (1, 5), RES, NTOK, StepWeights(collected_action=0.0))
    f = learn_states.make(np.array([0, 1]), np.array([0, 0]), np.array([3, 3])).action_factor
    assert np.all(f[0] == 1.0) and np.all(f[1] == 0.0)  # the demonstration's actions count, the assisted not
    with pytest.raises(ConfigError):
        StepWeights(collected_action=-1.0)


def test_windows_say_who_acted_robot_zero_expert_one() -> None:
    ep, assisted = synthetic_episode(5), _assisted(5)
    n, mode = len(ep), assisted.action_mode
    sampler = WindowSampler([ep, assisted], n + 10, (1, 5), RES, NTOK)
    b = sampler.make(np.array([0, 1]), np.array([0, 0]), np.array([3, 3]))
    assert np.all(b.actor[0] == 1)  # a demonstration: the expert throughout
    np.testing.assert_array_equal(b.actor[1, :n], (mode != spec.ActionMode.ROBOT).astype(np.int64))
    assert np.all(b.actor[1, n:] == 1)  # padding (never in the loss)


def test_forecast_anchored_windows_start_where_a_rollout_would() -> None:
    ep = synthetic_episode(6)
    n = len(ep)
    assert n > 64 + 30  # longer than the window, as most task demonstrations are than the cpu preset's
    sampler = WindowSampler([ep], 64, (10, 30), RES, NTOK, anchor="forecast")
    b = sampler.sample(4000, np.random.default_rng(0))
    forecast_point = b.start + b.past_len
    # A window with less than the shortest past drawn (10) starts at the episode's first step, as a rollout's.
    assert np.all(b.start[b.past_len < 10] == 0) and np.any(b.past_len < 10)
    # T_p is the drawn P cut to the steps that exist: below 10 only where the forecast point c is below 10.
    assert np.all((b.past_len < 10) == (forecast_point < 10))
    assert np.all(b.past_len[forecast_point < 10] == forecast_point[forecast_point < 10])
    # Where the whole drawn past fits, T_p ~ U(10, 30): every value shows up, near uniformly.
    drawn = b.past_len[forecast_point >= 30]
    counts = np.bincount(drawn, minlength=31)[10:31]
    assert counts.min() > 0.5 * len(drawn) / 21 and counts.max() < 1.5 * len(drawn) / 21
    assert b.past_len.min() == 1 and b.past_len.max() == 30
    assert forecast_point.min() == 1 and forecast_point.max() == n - 1  # every step can be the first predicted
    # "start" anchoring gives windows that begin mid-episode with a short past, which a rollout never shows.
    uniform = WindowSampler([ep], 64, (10, 30), RES, NTOK).sample(4000, np.random.default_rng(0))
    assert np.any((uniform.start > 0) & (uniform.past_len < 30))
    with pytest.raises(ConfigError, match="anchor"):
        WindowSampler([ep], 64, (10, 30), RES, NTOK, anchor="middle")  # type: ignore[arg-type]


def test_human_runs_finds_each_intervention() -> None:
    from assistive_teleop.data.windows import human_runs as interventions

    R, H, D = spec.ActionMode.ROBOT, spec.ActionMode.HUMAN, spec.ActionMode.DEMO
    mode = np.array([R] * 5 + [H] * 3 + [R] * 2 + [H] * 4, dtype=np.int8)
    assert interventions(mode) == [(5, 3), (10, 4)]
    assert interventions(np.array([H, H, R], dtype=np.int8)) == [(0, 2)]
    assert interventions(np.full(6, D, dtype=np.int8)) == []
