"""The forecast API: shapes and frames, agreement with the training windows, fixed-length path, fast path, errors."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from assistive_teleop import geometry, spec
from assistive_teleop.data.windows import WindowSampler, from_window_frame
from assistive_teleop.errors import ConfigError, SpecError
from assistive_teleop.forecast import Forecaster
from assistive_teleop.model import ForecastTransformer
from assistive_teleop.train.loop import batch_to_torch, train
from assistive_teleop.train.presets import TINY
from assistive_teleop.train.synthetic import synthetic_episode, synthetic_episodes


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fc") / "run"
    eps = synthetic_episodes(5)
    train(replace(TINY, eval_every=10), eps[:4], eps[4:], out, steps=20, progress=False)
    return out


def test_forecast_shapes_frames_and_gripper(run_dir: Path) -> None:
    fc = Forecaster.load(run_dir, fast=False)  # a run directory resolves to its best/ checkpoint
    assert (fc.past_steps, fc.future_steps) == (TINY.rollout_past, TINY.rollout_future)
    ep = synthetic_episode(50)
    h = fc.new_history()
    h.extend(ep.state_vec[:70], ep.action_vec[:70])
    f = fc.forecast(h)
    assert f.states.shape == (24, spec.STATE_DIM) and f.actions.shape == (24, spec.ACTION_DIM)
    assert f.start_step == 70 and f.past_steps == 40 and len(f) == 24
    np.testing.assert_allclose(np.linalg.norm(f.actions[:, 3:7], axis=1), 1.0, atol=1e-9)
    assert set(np.unique(f.actions[:, 7])) <= {0.0, 1.0}
    # The gripper state is the sigmoid of the network's logit at the same steps (read through the model itself).
    t, _, lengths = fc._inputs(h)
    with torch.inference_mode():
        logits = fc.model(t["state"], t["action"], t["tokens"], t["observed"])[0][0, lengths[0] : lengths[0] + 24]
    expected = torch.sigmoid(logits[:, spec.STATE_GRIPPER][:, 0]).double().numpy()
    np.testing.assert_allclose(f.gripper_prob, expected, atol=1e-5)
    # Absolute world frame: near the episode's own positions (within a metre), not near the window origin.
    assert np.linalg.norm(f.ee_positions.mean(0) - ep.state_vec[70:94, :3].mean(0)) < 1.0
    assert np.linalg.norm(f.ee_positions.mean(0)) > 0.5


def test_forecast_equals_the_model_on_the_same_training_window(run_dir: Path) -> None:
    fc = Forecaster.load(run_dir, fast=False)
    cfg = fc.model.cfg
    ep = synthetic_episode(51)
    start, past = 30, 40  # the history holds steps 0..69; the forecaster sees the last 40
    h = fc.new_history()
    h.extend(ep.state_vec[: start + past], ep.action_vec[: start + past])
    f = fc.forecast(h)
    sampler = WindowSampler([ep], past + 24, (1, past), cfg.position_resolution, cfg.num_position_tokens)
    b = sampler.make(np.array([0]), np.array([start]), np.array([past]))
    t = batch_to_torch(b, torch.device("cpu"))
    with torch.no_grad():
        s, a = fc.model(t["state"], t["action"], t["tokens"], t["observed"])
    s_w, a_w = from_window_frame(s[0, past:].double().numpy(), a[0, past:].double().numpy(), b.reference[0])
    np.testing.assert_allclose(f.actions[:, :3], a_w[:, :3], atol=1e-5)
    np.testing.assert_allclose(f.states[:, :3], s_w[:, :3], atol=1e-5)


def test_short_history_and_fixed_length_padding_agree_with_exact_length(run_dir: Path) -> None:
    fc = Forecaster.load(run_dir, fast=False)
    exact = Forecaster(fc.model, 40, 24, fast=False)
    exact._fixed_len = None  # run at exactly n + T_f steps
    ep = synthetic_episode(52)
    h = fc.new_history()
    h.extend(ep.state_vec[:7], ep.action_vec[:7])
    a, b = fc.forecast(h), exact.forecast(h)
    assert a.past_steps == 7
    np.testing.assert_allclose(a.actions, b.actions, atol=1e-5)


def test_fast_path_stays_close_to_fp32(run_dir: Path) -> None:
    slow, fast = Forecaster.load(run_dir, fast=False), Forecaster.load(run_dir, fast=True)
    ep = synthetic_episode(53)
    h = slow.new_history()
    h.extend(ep.state_vec[:80], ep.action_vec[:80])
    a, b = slow.forecast(h), fast.forecast(h)
    corners = geometry.box_corners
    err = np.linalg.norm(
        corners(a.actions[:, :7], spec.EE_BOX_EXTENTS) - corners(b.actions[:, :7], spec.EE_BOX_EXTENTS), axis=-1
    )
    assert err.mean() < 0.005  # metres; bf16 rounding only (the benchmark measures it on the paper size)
    if fast.bf16:  # the fast path runs a bf16 copy; the model it was given stays fp32, normaliser included
        assert all(p.dtype == torch.float32 for p in fast.model.parameters())
        assert all(b.dtype == torch.float32 for b in fast.model.normalizer.buffers())


def test_compiled_path_freezes_weights_and_matches_eager(run_dir: Path) -> None:
    eager = Forecaster.load(run_dir, fast=False)
    compiled = Forecaster.load(run_dir, fast=False, compile=True)
    ep = synthetic_episode(54)
    h = eager.new_history()
    h.extend(ep.state_vec[:60], ep.action_vec[:60])
    a, b = eager.forecast(h), compiled.forecast(h)
    np.testing.assert_allclose(b.states, a.states, atol=1e-4)
    np.testing.assert_allclose(b.actions, a.actions, atol=1e-4)
    import torch._inductor.config as inductor_config

    assert not inductor_config.freezing  # frozen only while the forecaster compiles and calls, not globally
    h.append(ep.state_vec[60], ep.action_vec[60])  # a longer history: the same fixed-length graph, no recompile
    np.testing.assert_allclose(compiled.forecast(h).actions, eager.forecast(h).actions, atol=1e-4)
    # A history shorter than T_p (the first seconds of an episode): the graph that predicts every step.
    short = eager.new_history()
    short.extend(ep.state_vec[:20], ep.action_vec[:20])
    np.testing.assert_allclose(compiled.forecast(short).states, eager.forecast(short).states, atol=1e-4)


def test_errors_for_bad_inputs_and_windows_that_do_not_fit(run_dir: Path) -> None:
    fc = Forecaster.load(run_dir, fast=False)
    with pytest.raises(ConfigError, match="empty history"):
        fc.forecast(fc.new_history())
    with pytest.raises(SpecError, match=r"state \(36,\)"):
        fc.new_history().append(np.zeros(35), np.zeros(8))
    with pytest.raises(SpecError, match="NaN"):
        fc.new_history().append(np.full(36, np.nan), np.zeros(8))
    with pytest.raises(ConfigError, match="index embedding"):
        Forecaster(ForecastTransformer(TINY.model), 50, 20)


def test_history_tracks_travel_from_the_episode_start() -> None:
    ep = synthetic_episode(54)
    h = Forecaster(ForecastTransformer(TINY.model), 40, 24).new_history()
    h.extend(ep.state_vec[:60], ep.action_vec[:60])
    _, _, travel = h.last(10)
    want = geometry.cumulative_corner_distance(ep.state_vec[:60, :7], spec.EE_BOX_EXTENTS)[-10:]
    np.testing.assert_allclose(travel, want, rtol=1e-9)
