"""The forecasting transformer: no leak from future inputs, config validation, a tiny model overfits."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from assistive_teleop import spec
from assistive_teleop.data.windows import WindowSampler
from assistive_teleop.errors import CheckpointError, ConfigError
from assistive_teleop.model import ForecastTransformer, LossConfig, ModelConfig, Normalizer, forecast_loss
from assistive_teleop.train.loop import batch_to_torch
from assistive_teleop.train.synthetic import synthetic_episodes

TINY = ModelConfig(n_layer=2, n_head=2, n_embd=32, block_size=64)


def _inputs(B: int = 2, T: int = 50, past: int = 20, seed: int = 0) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(seed)
    state = torch.randn(B, T, 36, generator=g)
    action = torch.randn(B, T, 8, generator=g)
    tokens = torch.randint(0, 1024, (B, T), generator=g)
    observed = torch.arange(T)[None].expand(B, T) < past
    return state, action, tokens, observed


@pytest.mark.parametrize(("causal", "extras"), [(True, False), (False, False), (True, True)])
def test_masked_future_inputs_cannot_leak(causal: bool, extras: bool) -> None:
    torch.manual_seed(0)
    cfg = replace(TINY, causal=causal, use_offset_embedding=extras, object_pointer=extras)
    model = ForecastTransformer(cfg).eval()
    for part in (model.offset_emb, model.pointer):  # no-ops at initialisation: give them weights, as if trained
        if part is not None:
            torch.nn.init.normal_(part.weight)
    state, action, tokens, observed = _inputs()
    out = model(state, action, tokens, observed)
    future = ~observed
    s2, a2, t2 = state.clone(), action.clone(), tokens.clone()
    s2[future] = torch.randn_like(s2[future]) * 100
    a2[future] = torch.randn_like(a2[future]) * 100
    t2[future] = 7
    out2 = model(s2, a2, t2, observed)
    assert torch.equal(out[0], out2[0]) and torch.equal(out[1], out2[1])
    # Observing one more step does change the forecast (the test above could not pass vacuously).
    out3 = model(s2, a2, t2, observed | (torch.arange(50) == 20))
    assert not torch.allclose(out[0][:, 21:], out3[0][:, 21:])


def test_causal_predictions_before_a_step_ignore_inputs_after_it() -> None:
    torch.manual_seed(0)
    model = ForecastTransformer(TINY).eval()
    state, action, tokens, observed = _inputs(past=40)
    out = model(state, action, tokens, observed)[0]
    s2 = state.clone()
    s2[:, 30:] += 1.0
    out2 = model(s2, action, tokens, observed)[0]
    assert torch.equal(out[:, :30], out2[:, :30])
    assert not torch.allclose(out[:, 30:40], out2[:, 30:40])


@pytest.mark.parametrize("causal", [True, False])
def test_predicting_only_the_future_gives_the_same_numbers(causal: bool) -> None:
    torch.manual_seed(0)
    model = ForecastTransformer(replace(TINY, causal=causal)).eval()
    state, action, tokens, observed = _inputs(past=20)
    full_s, full_a = model(state, action, tokens, observed)
    part_s, part_a = model(state, action, tokens, observed, predict_from=20)
    assert part_s.shape == (2, 30, 36) and part_a.shape == (2, 30, 8)
    torch.testing.assert_close(part_s, full_s[:, 20:], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(part_a, full_a[:, 20:], rtol=1e-5, atol=1e-5)
    with pytest.raises(ConfigError, match="predict_from"):
        model(state, action, tokens, observed, predict_from=50)


def test_residual_objects_start_from_the_last_observed_step_and_do_not_leak() -> None:
    from assistive_teleop import spec

    torch.manual_seed(0)
    model = ForecastTransformer(replace(TINY, residual_objects=True)).eval()
    state, action, tokens, observed = _inputs(past=20)
    out = model(state, action, tokens, observed)[0]
    objects = spec.STATE_OBJECTS
    # At initialisation the outputs are small: each future step's objects sit near the last observed value.
    near = (out[:, 20:, objects] - state[:, 19:20, objects]).abs().mean()
    assert near < 0.2 * (out[:, 20:, objects] - state[:, 20:, objects]).abs().mean()
    s2 = state.clone()
    s2[:, 20:] += 5.0  # the future's inputs: still no way in
    assert torch.equal(out, model(s2, action, tokens, observed)[0])
    s3 = state.clone()
    s3[:, 19, objects] += 1.0  # the last observed step: the objects' forecast follows it (as an input too, a little)
    moved = model(s3, action, tokens, observed)[0][:, 20:, objects]
    torch.testing.assert_close(moved, out[:, 20:, objects] + 1.0, atol=1e-3, rtol=0)


@pytest.mark.parametrize(("decay", "ramp"), [(0.5, 0), (1.0, 0), (0.0, 0), (0.9, 4)])
def test_residual_ee_carries_the_last_observed_motion_on_and_does_not_leak(decay: float, ramp: int) -> None:
    torch.manual_seed(0)
    rng = np.random.default_rng(0)  # a dataset's statistics: the mean is what a carried-on position replaces
    stats = [rng.normal(size=36), rng.uniform(0.5, 2, 36), rng.normal(size=8), rng.uniform(0.5, 2, 8)]
    plain = ForecastTransformer(TINY, Normalizer(*stats)).eval()
    cfg = replace(TINY, residual_ee=True, residual_ee_decay=decay, residual_ee_ramp=ramp)
    model = ForecastTransformer(cfg, Normalizer(*stats)).eval()
    model.load_state_dict(plain.state_dict())
    state, action, tokens, observed = _inputs(past=20)
    observed[1, 7:] = False  # rows with different T_p: 20 and 7
    s_out, a_out = model(state, action, tokens, observed)
    p_s, p_a = plain(state, action, tokens, observed)
    nrm = plain.normalizer
    for out, base, x, mean in ((s_out, p_s, state, nrm.state_mean), (a_out, p_a, action, nrm.action_mean)):
        for row, tp in ((0, 20), (1, 7)):
            v = x[row, tp - 1, :3] - x[row, tp - 2, :3]
            for k in (1, 2, 5, 30):
                gain = k if decay == 1.0 else sum(decay**i for i in range(1, k + 1))
                carried = x[row, tp - 1, :3] + gain * v
                scale = min(1.0, k / ramp) if ramp else 1.0  # x std x (the same network output):
                want = carried + scale * (base[row, tp - 1 + k, :3] - mean[:3])
                torch.testing.assert_close(out[row, tp - 1 + k, :3], want, atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(out[row, :tp], base[row, :tp])  # the past: unchanged
        torch.testing.assert_close(out[..., 3:], base[..., 3:])  # orientations, gripper, objects: unchanged
    s2, a2 = state.clone(), action.clone()
    s2[0, 20:] += 5.0  # the future's inputs: no way in
    a2[0, 20:] += 5.0
    s2[1, 7:] += 5.0
    a2[1, 7:] += 5.0
    assert torch.equal(s_out, model(s2, a2, tokens, observed)[0])
    one = observed.clone()
    one[0, 1:] = False  # T_p = 1: no velocity, the future starts at the one observed position
    scale = (torch.arange(1, 50)[:, None] / ramp).clamp(max=1.0) if ramp else 1.0
    start = scale * (plain(state, action, tokens, one)[0][0, 1:, :3] - nrm.state_mean[:3]) + state[0, 0, :3]
    torch.testing.assert_close(model(state, action, tokens, one)[0][0, 1:, :3], start)


def test_without_past_actions_the_forecast_reads_only_the_past_states() -> None:
    torch.manual_seed(0)
    plain = ForecastTransformer(TINY).eval()
    blind = ForecastTransformer(replace(TINY, past_actions=False)).eval()
    blind.load_state_dict(plain.state_dict())
    state, action, tokens, observed = _inputs(past=20)
    other = action + torch.randn_like(action)  # other past actions (a different earlier forecast)
    assert torch.equal(blind(state, action, tokens, observed)[0], blind(state, other, tokens, observed)[0])
    assert not torch.allclose(plain(state, action, tokens, observed)[0], plain(state, other, tokens, observed)[0])
    moved = state.clone()
    moved[:, 19, :3] += 0.5  # the past states still count
    assert not torch.allclose(blind(state, action, tokens, observed)[0], blind(moved, action, tokens, observed)[0])


def test_index_embedding_tells_masked_steps_apart() -> None:
    torch.manual_seed(0)
    state, action, tokens, observed = _inputs()
    # Both bidirectional: under causal attention masked steps differ anyway (they see different prefixes).
    with_idx = ForecastTransformer(replace(TINY, causal=False)).eval()(state, action, tokens, observed)[0]
    no_idx = ForecastTransformer(replace(TINY, use_index_embedding=False, causal=False)).eval()
    out = no_idx(state, action, tokens, observed)[0]
    # Bidirectional and without the index embedding, identical zero inputs give identical outputs.
    assert torch.allclose(out[:, 30], out[:, 40])
    assert not torch.allclose(with_idx[:, 30], with_idx[:, 40])


def test_window_longer_than_block_size_is_refused() -> None:
    model = ForecastTransformer(TINY)
    with pytest.raises(ConfigError, match="block_size 64"):
        model(*_inputs(T=65))


def test_config_is_validated_and_round_trips() -> None:
    with pytest.raises(ConfigError, match="not divisible by n_head"):
        ModelConfig(n_embd=100, n_head=8)
    with pytest.raises(ConfigError, match="n_layer must be positive"):
        ModelConfig(n_layer=0)
    with pytest.raises(ConfigError, match="residual_ee_decay must be in"):
        ModelConfig(residual_ee=True, residual_ee_decay=1.5)
    with pytest.raises(ConfigError, match="residual_ee_ramp must be"):
        ModelConfig(residual_ee=True, residual_ee_ramp=-1)
    assert ModelConfig.from_dict(TINY.to_dict()) == TINY
    d = TINY.to_dict()
    del d["n_head"]
    with pytest.raises(CheckpointError, match="n_head"):
        ModelConfig.from_dict(d)


def test_paper_size_parameter_count_and_shapes() -> None:
    model = ForecastTransformer(ModelConfig())
    # 6 blocks of 12 d^2 + embeddings/decoders; the paper does not state a count, this pins ours.
    assert 4.5e6 < model.num_params() < 5.5e6
    s, a = model(*_inputs(B=1, T=400, past=250))
    assert s.shape == (1, 400, 36) and a.shape == (1, 400, 8)


def test_tiny_model_overfits_a_handful_of_windows() -> None:
    torch.manual_seed(0)
    eps = synthetic_episodes(4)
    sampler = WindowSampler(eps, 64, (8, 48), TINY.position_resolution, TINY.num_position_tokens)
    batch = batch_to_torch(sampler.sample(6, np.random.default_rng(0)), torch.device("cpu"))
    from assistive_teleop.data.windows import window_statistics
    from assistive_teleop.model import Normalizer

    model = ForecastTransformer(TINY, Normalizer(**window_statistics(sampler, 64)))
    opt = torch.optim.AdamW(model.parameters(), lr=5e-3)
    cfg = LossConfig()

    def loss_now() -> torch.Tensor:
        s, a = model(batch["state"], batch["action"], batch["tokens"], batch["observed"])
        loss, _ = forecast_loss(
            s, a, batch["state"], batch["action"], batch["loss_mask"], batch["object_mask"], batch["extents"], cfg
        )
        return loss

    first = float(loss_now().detach())
    for _ in range(150):
        opt.zero_grad()
        loss = loss_now()
        loss.backward()
        opt.step()
    last = float(loss_now().detach())
    assert last < 0.1 * first, (first, last)


def test_offset_embedding_starts_as_a_no_op_and_tells_each_step_how_far_ahead_it_is() -> None:
    from assistive_teleop.train.loop import with_added_parts

    torch.manual_seed(0)
    plain = ForecastTransformer(TINY).eval()
    grown = with_added_parts(plain, "use_offset_embedding").eval()
    assert grown.cfg.use_offset_embedding and not plain.cfg.use_offset_embedding and grown.offset_emb is not None
    state, action, tokens, observed = _inputs(past=20)
    assert torch.equal(plain(state, action, tokens, observed)[0], grown(state, action, tokens, observed)[0])
    # After training: a step's embedding depends on t - T_p, the same wherever the window puts the forecast point.
    with torch.no_grad():
        grown.offset_emb.weight.copy_(torch.arange(2 * TINY.block_size, dtype=torch.float32)[:, None].expand(-1, 16))
    seen: list[torch.Tensor] = []
    grown.offset_emb.register_forward_hook(lambda m, i, o: seen.append(o[..., 0] - TINY.block_size) and None)
    grown(state, action, tokens, observed)
    assert torch.equal(seen[0][0], torch.arange(50.0) - 20)  # -20 .. -1 observed, 0 = the first forecast step
    assert with_added_parts(grown, "use_offset_embedding") is grown  # nothing to add


def test_object_pointer_starts_as_a_no_op_and_points_at_the_last_observed_object() -> None:
    from assistive_teleop.train.loop import with_added_parts

    torch.manual_seed(0)
    plain = ForecastTransformer(TINY).eval()
    grown = with_added_parts(plain, "object_pointer").eval()
    assert grown.pointer is not None
    state, action, tokens, observed = _inputs(past=20)
    state[:, :, 22:29] = 0.0  # slot 2 absent (zero-filled)
    with torch.no_grad():
        before, after = plain(state, action, tokens, observed), grown(state, action, tokens, observed)
    assert torch.equal(before[0], after[0]) and torch.equal(before[1], after[1])
    width = 1 + 4 * spec.NUM_SLOTS

    def point_at(*logits: float) -> None:  # gate fully open; the slots' logits as given; offsets 0
        with torch.no_grad():
            grown.pointer.weight.zero_()
            grown.pointer.bias.zero_()
            grown.pointer.bias.view(2, width)[:, 0] = 20.0
            grown.pointer.bias.view(2, width)[:, 1 : 1 + spec.NUM_SLOTS] = torch.tensor(logits)

    point_at(0.0, 50.0, 0.0, 0.0)  # object slot 1, seen at the last observed step (19)
    s_out, a_out = grown(state, action, tokens, observed)
    seen = state[:, 19, spec.object_slice(1)][:, :3]  # (B, 3)
    assert torch.allclose(s_out[..., :3], seen[:, None].expand_as(s_out[..., :3]), atol=1e-5)
    assert torch.allclose(a_out[..., :3], s_out[..., :3]) and torch.equal(s_out[..., 3:], before[0][..., 3:])
    moved = state.clone()
    moved[:, 19, spec.object_slice(1).start] += 0.05  # the object is seen 5 cm further along x: so is the forecast
    assert torch.allclose(grown(moved, action, tokens, observed)[0][..., 0], s_out[..., 0] + 0.05, atol=1e-5)
    point_at(0.0, 0.0, 50.0, 0.0)  # slot 2 is absent: no weight however large its logit; the others share it
    s_out = grown(state, action, tokens, observed)[0]
    slots = state[:, 19, spec.STATE_OBJECTS].reshape(2, spec.NUM_SLOTS, 7)[:, [0, 1, 3], :3]  # present slots
    assert torch.allclose(s_out[..., :3], slots.mean(1)[:, None].expand_as(s_out[..., :3]), atol=1e-5)
    state[..., spec.STATE_OBJECTS] = 0.0  # no object at all: the free path, whatever the pointer says
    with torch.no_grad():
        assert torch.equal(grown(state, action, tokens, observed)[0], plain(state, action, tokens, observed)[0])


def test_pointer_in_object_frame_turns_each_offset_with_its_object() -> None:
    torch.manual_seed(0)
    framed = ForecastTransformer(replace(TINY, object_pointer=True, pointer_in_object_frame=True)).eval()
    window = ForecastTransformer(replace(TINY, object_pointer=True)).eval()
    window.load_state_dict(framed.state_dict())
    state, action, tokens, observed = _inputs(past=20)
    width = 1 + 4 * spec.NUM_SLOTS
    with torch.no_grad():  # gate open, all weight on slot 1, its offset 0.1 m along x (POINTER_OFFSET_SCALE 0.1)
        for m in (framed, window):
            m.pointer.weight.zero_()
            m.pointer.bias.zero_()
            m.pointer.bias.view(2, width)[:, 0] = 20.0
            m.pointer.bias.view(2, width)[:, 2] = 50.0
            m.pointer.bias.view(2, width)[:, 1 + spec.NUM_SLOTS + 3] = 1.0
    quarter = torch.tensor([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])  # 90 deg about z (xyzw)
    slot = spec.object_slice(1)
    state[:, :, slot.start + 3 : slot.stop] = 2.0 * quarter  # not unit: the model normalises it
    seen = state[:, 19, slot][:, :3]
    with torch.no_grad():
        s_framed, a_framed = framed(state, action, tokens, observed)
        s_window = window(state, action, tokens, observed)[0]
    turned = seen + torch.tensor([0.0, 0.1, 0.0])  # the object's x axis points along the window's y
    assert torch.allclose(s_framed[..., :3], turned[:, None].expand_as(s_framed[..., :3]), atol=1e-5)
    assert torch.allclose(a_framed[..., :3], s_framed[..., :3], atol=1e-6)
    assert torch.allclose(
        s_window[..., :3], (seen + torch.tensor([0.1, 0.0, 0.0]))[:, None].expand_as(s_window[..., :3]), atol=1e-5
    )
    with pytest.raises(ConfigError, match="needs object_pointer"):
        replace(TINY, pointer_in_object_frame=True)


def test_actor_embedding_reads_masked_steps_only_and_starts_as_a_no_op() -> None:
    from assistive_teleop.train.loop import with_added_parts

    torch.manual_seed(0)
    plain = ForecastTransformer(TINY).eval()
    grown = with_added_parts(plain, "condition_on_actor").eval()
    assert grown.cfg.condition_on_actor and not plain.cfg.condition_on_actor
    state, action, tokens, observed = _inputs()
    robot = torch.zeros_like(tokens)
    # Zero-initialised: a model that gains the embedding forecasts exactly as before, whoever acts.
    assert torch.equal(plain(state, action, tokens, observed)[0], grown(state, action, tokens, observed, robot)[0])
    assert grown.actor_emb is not None
    torch.nn.init.normal_(grown.actor_emb.weight)  # as after training
    expert = grown(state, action, tokens, observed)[0]  # None: the expert everywhere (what a forecast asks for)
    assert torch.equal(expert, grown(state, action, tokens, observed, torch.ones_like(tokens))[0])
    past_robot = torch.where(observed, 0, 1)  # who acted in the past is not read
    assert torch.equal(expert, grown(state, action, tokens, observed, past_robot)[0])
    assert not torch.allclose(expert[:, 20:], grown(state, action, tokens, observed, robot)[0][:, 20:])


def test_configs_written_before_the_actor_field_still_load() -> None:
    d = TINY.to_dict()
    del d["condition_on_actor"]
    assert ModelConfig.from_dict(d) == TINY
