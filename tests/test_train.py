"""Training: checkpoints (save -> load, bad ones), resume after interruption, time budget, DDP, the CLI."""

from __future__ import annotations

import json
import os
import socket
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from safetensors.torch import load_file, save_file

from assistive_teleop import spec
from assistive_teleop.errors import CheckpointError, ConfigError
from assistive_teleop.model import ForecastTransformer, Normalizer
from assistive_teleop.train.checkpoint import load_checkpoint, save_checkpoint
from assistive_teleop.train.loop import train
from assistive_teleop.train.presets import TINY
from assistive_teleop.train.synthetic import synthetic_episodes

EPISODES = synthetic_episodes(6)
TRAIN, VALID = EPISODES[:5], EPISODES[5:]


def _inputs(T: int = 40) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(0)
    observed = torch.arange(T)[None] < 25
    return torch.randn(1, T, 36, generator=g), torch.randn(1, T, 8, generator=g), torch.zeros(1, T).long(), observed


def _saved_model(tmp_path: Path) -> tuple[ForecastTransformer, Path]:
    torch.manual_seed(0)
    norm = Normalizer(state_mean=torch.rand(36).numpy(), state_std=1 + torch.rand(36).numpy())
    model = ForecastTransformer(TINY.model, norm).eval()
    path = save_checkpoint(tmp_path / "ck", model, 40, 24, {"seed": 0})
    return model, path


def test_save_then_load_gives_identical_outputs(tmp_path: Path) -> None:
    model, path = _saved_model(tmp_path)
    ck = load_checkpoint(path)
    a, b = model(*_inputs()), ck.model(*_inputs())
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])
    assert (ck.rollout_past, ck.rollout_future) == (40, 24)
    assert not any(p.suffix == ".pkl" or p.suffix == ".pt" for p in path.iterdir())


def test_bad_checkpoints_raise_checkpoint_errors_naming_the_problem(tmp_path: Path) -> None:
    _, path = _saved_model(tmp_path)
    cfg_file = path / "config.json"
    good = json.loads(cfg_file.read_text())

    with pytest.raises(CheckpointError, match="not a forecaster checkpoint"):
        load_checkpoint(tmp_path / "nowhere")

    bad = json.loads(json.dumps(good))
    del bad["model"]["n_layer"]
    cfg_file.write_text(json.dumps(bad))
    with pytest.raises(CheckpointError, match="n_layer"):
        load_checkpoint(path)

    bad = json.loads(json.dumps(good))
    del bad["normalization"]["state_std"]
    cfg_file.write_text(json.dumps(bad))
    with pytest.raises(CheckpointError, match="state_std"):
        load_checkpoint(path)

    bad = json.loads(json.dumps(good))
    bad["model"]["n_embd"] = 64
    cfg_file.write_text(json.dumps(bad))
    with pytest.raises(CheckpointError, match=r"tensor '.*' has shape"):
        load_checkpoint(path)

    cfg_file.write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_checkpoint(path)

    cfg_file.write_text(json.dumps(good))
    weights = load_file(str(path / "model.safetensors"))
    del weights["state_head.bias"]
    save_file(weights, str(path / "model.safetensors"))
    with pytest.raises(CheckpointError, match=r"state_head\.bias"):
        load_checkpoint(path)


def test_resume_after_interruption_matches_an_uninterrupted_run(tmp_path: Path) -> None:
    preset = replace(TINY, eval_every=5, checkpoint_every=5)
    whole = train(preset, TRAIN, VALID, tmp_path / "whole", steps=10, progress=False)
    train(preset, TRAIN, VALID, tmp_path / "split", steps=5, progress=False)  # "killed" after 5 steps
    resumed = train(preset, TRAIN, VALID, tmp_path / "split", steps=10, progress=False)
    assert whole.steps == resumed.steps == 10
    assert not (tmp_path / "whole" / "steps").exists()  # no step checkpoints unless keep_every asks
    a = load_file(str(tmp_path / "whole" / "last" / "model.safetensors"))
    b = load_file(str(tmp_path / "split" / "last" / "model.safetensors"))
    assert all(torch.equal(a[k], b[k]) for k in a)
    rec = json.loads((tmp_path / "split" / "best" / "config.json").read_text())["training"]
    assert rec["seed"] == 0 and "final_losses" in rec and rec["steps"] >= 5
    assert rec["loss"] == {"gripper_weight": preset.loss.gripper_weight, "object_loss": True, "horizon_tau": 0.0}
    # Each checkpoint's validation losses are those of its own weights: best/ at its step, last/ at the final one.
    for name, step in (("best", whole.best_step), ("last", 10)):
        rec = json.loads((tmp_path / "whole" / name / "config.json").read_text())["training"]
        (h,) = [h for h in whole.history if h["step"] == step]
        assert rec["valid_step"] == step
        assert {k: v for k, v in rec["final_losses"].items() if k != "train"} == {
            k: v for k, v in h.items() if k.startswith("valid_")
        }


def test_keep_every_keeps_each_steps_weights_across_a_resume(tmp_path: Path) -> None:
    preset = replace(TINY, eval_every=4, checkpoint_every=3)
    whole = train(preset, TRAIN, VALID, tmp_path / "whole", steps=8, progress=False, keep_every=2)
    train(preset, TRAIN, VALID, tmp_path / "split", steps=3, progress=False, keep_every=2)  # "killed" after 3
    train(preset, TRAIN, VALID, tmp_path / "split", steps=8, progress=False, keep_every=2)
    kept = sorted(p.name for p in (tmp_path / "split" / "steps").iterdir())
    assert kept == ["step_000002", "step_000004", "step_000006", "step_000008"]
    for name in kept:
        a = load_file(str(tmp_path / "whole" / "steps" / name / "model.safetensors"))
        b = load_file(str(tmp_path / "split" / "steps" / name / "model.safetensors"))
        assert all(torch.equal(a[k], b[k]) for k in a)
        assert not (tmp_path / "split" / "steps" / name / "optimizer.safetensors").exists()
    final = load_file(str(tmp_path / "whole" / "last" / "model.safetensors"))
    step8 = load_file(str(tmp_path / "whole" / "steps" / "step_000008" / "model.safetensors"))
    assert all(torch.equal(final[k], step8[k]) for k in final)
    rec = json.loads((tmp_path / "whole" / "steps" / "step_000004" / "config.json").read_text())["training"]
    (h,) = [h for h in whole.history if h["step"] == 4]
    assert rec["steps"] == rec["valid_step"] == 4 and rec["final_losses"]["valid_loss"] == h["valid_loss"]
    with pytest.raises(ConfigError, match="keep_every"):
        train(preset, TRAIN, VALID, tmp_path / "bad", steps=2, progress=False, keep_every=-1)


def test_resuming_into_another_model_or_a_damaged_state_says_so(tmp_path: Path) -> None:
    preset = replace(TINY, eval_every=5, checkpoint_every=5)
    train(preset, TRAIN, VALID, tmp_path / "run", steps=5, progress=False)
    with pytest.raises(CheckpointError, match=r"belongs to a run of another model.*object_pointer"):
        train(preset, TRAIN, VALID, tmp_path / "run", steps=10, progress=False, object_pointer=True)
    state = tmp_path / "run" / "last" / "train_state.json"
    full = json.loads(state.read_text())
    state.write_text(json.dumps({k: v for k, v in full.items() if k != "rng"}))
    with pytest.raises(CheckpointError, match=r"lacks \['rng'\]"):
        train(preset, TRAIN, VALID, tmp_path / "run", steps=10, progress=False)
    state.write_text("{cut off")
    with pytest.raises(CheckpointError, match="cannot be resumed"):
        train(preset, TRAIN, VALID, tmp_path / "run", steps=10, progress=False)


def test_time_budget_stops_training(tmp_path: Path) -> None:
    r = train(TINY, TRAIN, VALID, tmp_path / "run", steps=100_000, time_budget_s=1.0, progress=False)
    assert r.stopped_by == "time budget" and r.steps < 100_000
    # Its final weights were validated too (they may be the best), whatever the step it stopped at.
    assert r.history[-1]["step"] == r.steps
    # Counted in CPU seconds of this process (equal compute for jobs sharing a machine): also stops.
    t0 = time.process_time()
    r = train(
        TINY, TRAIN, VALID, tmp_path / "cpu", steps=100_000, time_budget_s=1.0, budget_clock="cpu", progress=False
    )
    assert r.stopped_by == "time budget" and time.process_time() - t0 >= 1.0
    with pytest.raises(ConfigError, match="budget_clock"):
        train(TINY, TRAIN, VALID, tmp_path / "x", steps=10, time_budget_s=1.0, budget_clock="gpu", progress=False)  # type: ignore[arg-type]
    assert (tmp_path / "run" / "best" / "model.safetensors").is_file()


def test_early_stopping_counts_validations_without_improvement_and_patience_0_turns_it_off(tmp_path: Path) -> None:
    from assistive_teleop.train.presets import Schedule

    # A rate so small that no weight moves: every validation after the first is no improvement.
    frozen = Schedule(lr_start=1e-12, lr_end=1e-12, decay_steps=1)
    preset = replace(TINY, schedule=frozen, eval_every=1, checkpoint_every=1000, patience=2)
    r = train(preset, TRAIN, VALID, tmp_path / "early", steps=8, progress=False)
    assert (r.stopped_by, r.steps) == ("early stopping", 3)
    r = train(replace(preset, patience=0), TRAIN, VALID, tmp_path / "all", steps=8, progress=False)
    assert (r.stopped_by, r.steps) == ("steps", 8)
    with pytest.raises(ConfigError, match="patience"):
        replace(preset, patience=-1)


def test_schedule_that_follows_the_budget_anneals_when_the_time_is_up(tmp_path: Path) -> None:
    from assistive_teleop.train.checkpoint import load_checkpoint
    from assistive_teleop.train.presets import Schedule

    s = Schedule(lr_start=1e-3, lr_end=1e-5, decay_steps=1_000_000, follow_budget=True)
    assert s.lr(10, 0.5) == pytest.approx(5.05e-4) and s.lr(10, 1.2) == pytest.approx(1e-5)
    assert s.lr(10) == pytest.approx(s.lr(10, 0.0), rel=1e-4)  # no budget: the step schedule
    assert Schedule(lr_start=1e-3, lr_end=1e-5, decay_steps=100).lr(10, 0.9) == pytest.approx(9.01e-4)
    preset = replace(TINY, schedule=s, eval_every=1000, checkpoint_every=1000)
    threads = torch.get_num_threads()
    # One thread, as reproduce trains: on a loaded machine two threads' waiting counts as CPU time too (measured:
    # 7 steps in the 3 CPU-seconds with 2 threads beside two other jobs, 112 with one).
    torch.set_num_threads(1)
    try:
        r = train(
            preset, TRAIN, VALID, tmp_path / "run", steps=100_000, time_budget_s=3.0, budget_clock="cpu", progress=False
        )
    finally:
        torch.set_num_threads(threads)
    rec = load_checkpoint(tmp_path / "run" / "last").training
    assert r.stopped_by == "time budget" and r.steps >= 10
    # The last step ran close to the end rate, although the step schedule had barely begun.
    assert rec["last_lr"] < 0.25 * s.lr_start and rec["schedule"]["follow_budget"] is True


def test_train_command_learning_rate_options() -> None:
    from assistive_teleop.model.loss import LossConfig
    from assistive_teleop.train.command import FinetuneCommand, TrainCommand, _with_schedule, preset_for
    from assistive_teleop.train.presets import CPU, finetune_preset

    def train_cmd(**kw: object) -> TrainCommand:
        return TrainCommand(data=(Path("x.hdf5"),), out=Path("out"), **kw)  # type: ignore[arg-type]

    assert _with_schedule(CPU, train_cmd()).schedule == CPU.schedule
    s = _with_schedule(CPU, train_cmd(lr=1e-3, lr_end=1e-5, decay_over="budget", time_budget_min=12.0)).schedule
    assert (s.lr_start, s.lr_end, s.follow_budget, s.decay_steps) == (1e-3, 1e-5, True, CPU.schedule.decay_steps)
    with pytest.raises(ConfigError, match="--time-budget-min"):
        _with_schedule(CPU, train_cmd(decay_over="budget"))
    with pytest.raises(ConfigError, match="--lr-end"):
        _with_schedule(CPU, train_cmd(lr_end=0.0))
    # The other flags that shape the preset: windows as the rollout's, the embedding ablations.
    p = preset_for(train_cmd(window_anchor="forecast", past_range=(20, 20), rollout_past=20, index_embedding=False))
    assert (p.window_anchor, p.past_range, p.rollout_past) == ("forecast", (20, 20), 20)
    assert not p.model.use_index_embedding and p.model.use_position_token
    assert preset_for(train_cmd(residual_objects=True)).model.residual_objects
    p = preset_for(train_cmd(drift_past=0.05, drift_ramp=20))
    assert (p.drift_past, p.drift_ramp) == (0.05, 20) and preset_for(train_cmd()).drift_past == 0.0
    w = preset_for(train_cmd(nudge_s=2.0, max_intervention_s=3.0, human_weight=1.5, robot_weight=0.0)).step_weights
    assert (w.nudge_s, w.max_intervention_s, w.human, w.robot) == (2.0, 3.0, 1.5, 0.0)
    assert preset_for(train_cmd()).loss.gripper_weight == CPU.loss.gripper_weight
    assert preset_for(train_cmd(horizon_tau=20.0)).loss == LossConfig(horizon_tau=20.0)
    with pytest.raises(ConfigError, match="horizon_tau"):
        preset_for(train_cmd(horizon_tau=-1.0))
    assert preset_for(train_cmd(gripper_weight=0.05, object_loss=False)).loss == LossConfig(0.05, object_loss=False)
    with pytest.raises(ConfigError, match="gripper_weight"):
        preset_for(train_cmd(gripper_weight=-1.0))
    with pytest.raises(ConfigError, match="--init keeps"):
        preset_for(train_cmd(init=Path("c"), position_token=False))
    with pytest.raises(ConfigError, match="rollout T_p"):
        preset_for(train_cmd(rollout_past=0))
    assert preset_for(train_cmd()).patience == CPU.patience
    assert preset_for(train_cmd(patience=0)).patience == 0
    # Fine-tuning: constant by default; --lr-end makes it decay over the run's steps.
    ft = FinetuneCommand(init=Path("c"), data=(Path("x.hdf5"),), out=Path("o"), lr=1e-4, lr_end=1e-6, steps=300)
    s = _with_schedule(finetune_preset(CPU, ft.lr), ft).schedule
    assert (s.lr_start, s.lr_end, s.decay_steps, s.follow_budget) == (1e-4, 1e-6, 300, False)


def test_horizon_tau_weighs_the_training_loss_and_leaves_validation_uniform(tmp_path: Path) -> None:
    from assistive_teleop.model.loss import LossConfig
    from assistive_teleop.train.loop import _fixed_windows, _loss, batch_to_torch, evaluate

    near = replace(TINY, loss=LossConfig(horizon_tau=3.0))
    r = train(TINY, TRAIN, VALID, tmp_path / "run", steps=4, progress=False)
    assert r.model is not None
    batches = _fixed_windows(VALID, TINY, 16, seed=0)
    assert evaluate(r.model, batches, near) == evaluate(r.model, batches, TINY)
    # The error over the first T_e forecast steps, which a rollout executes, by hand.
    from assistive_teleop import spec

    err = sum_near = 0.0
    for b in batches:
        t = batch_to_torch(b, torch.device("cpu"))
        with torch.no_grad():
            pred = _loss(r.model, t, TINY, False)[2]
        k = np.cumsum(~b.observed, axis=1) - 1
        sel = b.loss_mask & (k < spec.T_EXECUTE)
        err += float(np.linalg.norm(pred.numpy()[..., :3] - b.state[..., :3], axis=-1)[sel].sum())
        sum_near += sel.sum()
    assert evaluate(r.model, batches, TINY)["ee_ade_near"] == pytest.approx(err / sum_near, rel=1e-5)
    t = batch_to_torch(batches[0], torch.device("cpu"))
    with torch.no_grad():
        assert not torch.allclose(_loss(r.model, t, near, False)[0], _loss(r.model, t, TINY, False)[0])
    # Trained with it, the same seed and data give other weights.
    r2 = train(near, TRAIN, VALID, tmp_path / "near", steps=4, progress=False)
    assert r2.model is not None
    w1, w2 = r.model.state_dict(), r2.model.state_dict()
    assert any(not torch.equal(w1[k], w2[k]) for k in w1)


def _ddp_worker(rank: int, port: int, out: str) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank), WORLD_SIZE="2")
    torch.set_num_threads(1)
    preset = replace(TINY, eval_every=4, checkpoint_every=4)
    r = train(preset, TRAIN, VALID, Path(out) / "run", steps=8, seed=3, progress=False)
    assert r.model is not None and r.steps == 8
    # Each rank dumps the weights it holds in memory after training.
    weights = {k: v.detach().contiguous() for k, v in r.model.state_dict().items()}
    save_file(weights, str(Path(out) / f"rank{rank}.safetensors"))
    assert not dist.is_initialized()  # train destroyed the group it started, before the interpreter's exit


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_ddp_two_gloo_processes_end_with_equal_weights(tmp_path: Path) -> None:
    mp.spawn(_ddp_worker, args=(_free_port(), str(tmp_path)), nprocs=2, join=True)
    run = json.loads((tmp_path / "run" / "last" / "config.json").read_text())["training"]
    assert run["world_size"] == 2
    a = load_file(str(tmp_path / "rank0.safetensors"))
    b = load_file(str(tmp_path / "rank1.safetensors"))
    assert all(torch.equal(a[k], b[k]) for k in a)
    # ... and they trained: the weights moved away from the checkpoint's initialisation at step 0.
    single = train(replace(TINY, eval_every=4, checkpoint_every=4), TRAIN, VALID, tmp_path / "one", steps=8, seed=3,
                   progress=False)  # fmt: skip
    assert single.model is not None
    assert any(not torch.equal(a[k], single.model.state_dict()[k]) for k in a)  # ranks saw different windows


def test_train_and_finetune_commands_read_stores_and_record_their_data(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from assistive_teleop.cli import main
    from assistive_teleop.data.store import EpisodeStore
    from assistive_teleop.train.checkpoint import file_sha256

    store = tmp_path / "demos.hdf5"
    with EpisodeStore.open(store, "a") as st:
        for ep in synthetic_episodes(11, seed=5):
            st.append(ep)
    out = tmp_path / "run"
    main(["train", "--preset", "cpu", "--data", str(store), "--out", str(out), "--steps", "2", "--threads", "1"])
    rec = json.loads((out / "best" / "config.json").read_text())["training"]
    assert rec["data"] == [{"path": str(store), "sha256": file_sha256(store)}]
    assert rec["valid_episodes"] == 1 and rec["train_episodes"] == 10  # demo 9 is the store's 'valid' split
    assert rec["steps"] == 2 and rec["command"].startswith("assistive-teleop train --data")
    assert "--object-loss" in rec["command"].split() and "True" not in rec["command"].split()
    ft = tmp_path / "ft"
    main(["finetune", "--init", str(out / "best"), "--data", str(store), "--out", str(ft), "--steps", "1"])
    rec = json.loads((ft / "best" / "config.json").read_text())["training"]
    assert rec["preset"] == "cpu-finetune" and rec["init"] == str(out / "best")
    actor = tmp_path / "ft_actor"  # a model without the who-acts embedding gains it when fine-tuned with it
    main(["finetune", "--init", str(out / "best"), "--data", str(store), "--out", str(actor), "--steps", "1",
          "--condition-on-actor"])  # fmt: skip
    assert load_checkpoint(actor / "best").model.cfg.condition_on_actor
    assert "--condition-on-actor" in json.loads((actor / "best" / "config.json").read_text())["training"]["command"]
    ahead = tmp_path / "ft_offset"  # likewise the offset-from-the-forecast-point embedding, with a λ of its own
    main(["finetune", "--init", str(actor / "best"), "--data", str(store), "--out", str(ahead), "--steps", "1",
          "--offset-embedding", "--object-pointer", "--gripper-weight", "0.05"])  # fmt: skip
    grown = load_checkpoint(ahead / "best")
    assert (
        grown.model.cfg.use_offset_embedding and grown.model.cfg.object_pointer and grown.model.cfg.condition_on_actor
    )
    assert json.loads((ahead / "best" / "config.json").read_text())["training"]["loss"]["gripper_weight"] == 0.05
    framed = tmp_path / "ft_framed"  # the pointer in each object's frame: gained by a model without a pointer
    main(["finetune", "--init", str(actor / "best"), "--data", str(store), "--out", str(framed), "--steps", "1",
          "--pointer-in-object-frame"])  # fmt: skip
    cfg = load_checkpoint(framed / "best").model.cfg
    assert cfg.object_pointer and cfg.pointer_in_object_frame
    carried = tmp_path / "ft_residual_ee"  # switched to forecasting the EE as carried on from the last step
    main(["finetune", "--init", str(framed / "best"), "--data", str(store), "--out", str(carried), "--steps", "1",
          "--residual-ee", "--residual-ee-ramp", "20", "--no-past-actions"])  # fmt: skip
    switched = replace(cfg, residual_ee=True, residual_ee_ramp=20, past_actions=False)
    assert load_checkpoint(carried / "best").model.cfg == switched
    with pytest.raises(SystemExit):  # the ramp alone: refused, with the project's error
        main(["finetune", "--init", str(framed / "best"), "--data", str(store), "--out", str(tmp_path / "r"),
              "--residual-ee-ramp", "20"])  # fmt: skip
    assert "pass --residual-ee as well" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="already points in the window frame"):  # not by one whose pointer learned
        train(TINY, TRAIN, VALID, tmp_path / "x", init=ahead / "best", steps=1, pointer_in_object_frame=True)
    with pytest.raises(SystemExit) as exit_info:  # the CLI prints the project error, no traceback
        main(["train", "--data", str(tmp_path / "missing.hdf5"), "--out", str(tmp_path / "x")])
    assert exit_info.value.code == 2
    assert "missing.hdf5 does not exist" in capsys.readouterr().err


def test_best_checkpoint_metric_must_be_a_validation_metric():
    import dataclasses

    from assistive_teleop.errors import ConfigError
    from assistive_teleop.train.presets import CPU

    assert CPU.select_metric == "ee_ade"
    with pytest.raises(ConfigError, match="select_metric 'accuracy' is not one of"):
        dataclasses.replace(CPU, select_metric="accuracy")


@pytest.mark.slow
def test_the_train_command_runs_under_torchrun_with_two_gloo_processes(tmp_path: Path) -> None:
    import subprocess
    import sys

    from assistive_teleop.data.store import EpisodeStore

    store = tmp_path / "demos.hdf5"
    with EpisodeStore.open(store, "a") as st:
        for ep in synthetic_episodes(11, seed=7):
            st.append(ep)
    bin_dir = Path(sys.executable).parent
    out = tmp_path / "run"
    launcher = [str(bin_dir / "torchrun"), "--standalone", "--nproc-per-node", "2"]
    train_cmd = ["train", "--preset", "cpu", "--data", str(store), "--out", str(out), "--steps", "3", "--threads", "1"]
    cmd = [*launcher, str(bin_dir / "assistive-teleop"), *train_cmd]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rec = json.loads((out / "best" / "config.json").read_text())["training"]
    assert rec["world_size"] == 2 and rec["steps"] == 3


def test_schedules_decay_warm_up_and_fine_tuning_rates() -> None:
    from assistive_teleop.train.presets import CPU, PAPER, Schedule, finetune_preset

    s = Schedule(lr_start=1e-4, lr_end=5e-5, decay_steps=100)
    assert s.lr(0) == 1e-4 and s.lr(50) == pytest.approx(7.5e-5) and s.lr(100) == s.lr(10_000) == 5e-5
    w = Schedule(lr_start=1e-4, lr_end=1e-4, decay_steps=1, warmup_steps=10)
    assert w.lr(0) == pytest.approx(1e-5) and w.lr(4) == pytest.approx(5e-5) and w.lr(9) == w.lr(500) == 1e-4
    assert finetune_preset(PAPER).schedule.lr(0) == pytest.approx(5e-5)  # the paper's fine-tuning rate
    assert finetune_preset(CPU).schedule.lr(0) == pytest.approx(1.5e-4)  # scaled like the cpu preset's 3e-4
    ft = finetune_preset(CPU, lr=5e-5, warmup_steps=100)
    assert ft.schedule.lr(0) == pytest.approx(5e-7) and ft.schedule.lr(99) == pytest.approx(5e-5)
    with pytest.raises(ConfigError):
        finetune_preset(CPU, lr=0.0)


def test_finetune_collected_learns_the_corrections_cut_at_the_takeover(tmp_path: Path, tiny_checkpoint: Path) -> None:
    from assistive_teleop.cli import main
    from assistive_teleop.data.store import EpisodeStore
    from assistive_teleop.train.command import COLLECTED_TAKEOVER_CONTEXT, finetune_collected

    demos, collected, robot_only = tmp_path / "demos.hdf5", tmp_path / "collected.hdf5", tmp_path / "robot.hdf5"
    with EpisodeStore.open(demos, "a") as st:
        for ep in synthetic_episodes(3, seed=1):
            st.append(ep)
    assisted = synthetic_episodes(4, seed=2)
    for i, ep in enumerate(assisted):
        ep.action_mode = np.zeros(len(ep), dtype=np.int8)  # the robot drove ...
        if i % 2 == 0:
            ep.action_mode[COLLECTED_TAKEOVER_CONTEXT + 5 :] = spec.ActionMode.HUMAN  # ... and the person took over
    for path, eps in ((collected, assisted), (robot_only, assisted[1::2])):
        with EpisodeStore.open(path, "a") as st:
            for ep in eps:
                st.append(ep)
    main(["train", "--preset", "cpu", "--data", str(demos), "--out", str(tmp_path / "run"), "--steps", "1"])
    new = finetune_collected(tmp_path / "run" / "best", collected, minutes=0.03, out=tmp_path / "ft")
    assert new == tmp_path / "ft" / "last"  # the final weights, on which rounds 12-14 in results/ were measured
    load_checkpoint(new)  # a whole checkpoint the app can load (raises otherwise)
    rec = json.loads((new / "config.json").read_text())["training"]
    assert [d["path"] for d in rec["data"]] == [str(collected), str(demos)]
    assert rec["init"] == str(tmp_path / "run" / "best") and rec["preset"] == "cpu-finetune"
    assert f"--takeover-context {COLLECTED_TAKEOVER_CONTEXT}" in rec["command"]
    assert "--robot-weight 0.0" in rec["command"]
    # The episodes without a take-over are not trained on; the corrected ones and the demos are.
    demo_seeds = {int(e.seed) for e in synthetic_episodes(3, seed=1)}
    corrected_seeds = {int(e.seed) for e in assisted[::2]}
    assert set(rec["data_seeds"]["synthetic"]) == demo_seeds | corrected_seeds
    # Nothing corrected, nothing learned: the model stays, and no run directory appears.
    assert finetune_collected(tmp_path / "run" / "best", robot_only, minutes=0.03, out=tmp_path / "ft2") == (
        tmp_path / "run" / "best"
    )
    assert not (tmp_path / "ft2").exists()
    with pytest.raises(ConfigError, match="preset 'tiny'"):
        finetune_collected(tiny_checkpoint, collected, minutes=0.03, out=tmp_path / "no")


def test_finetune_collected_refuses_a_checkpoint_without_a_readable_config(tmp_path: Path) -> None:
    from assistive_teleop.train.command import finetune_collected

    (tmp_path / "ck").mkdir()
    with pytest.raises(CheckpointError, match=r"cannot read .*config\.json"):
        finetune_collected(tmp_path / "ck", tmp_path / "collected.hdf5", minutes=1.0)
    (tmp_path / "ck" / "config.json").write_text("{truncated")
    with pytest.raises(CheckpointError, match=r"cannot read .*config\.json"):
        finetune_collected(tmp_path / "ck", tmp_path / "collected.hdf5", minutes=1.0)


def test_finetune_collected_keeps_the_old_model_when_the_new_one_solves_fewer_scenes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from assistive_teleop.cli import main
    from assistive_teleop.data.store import EpisodeStore
    from assistive_teleop.train import command

    demos, collected = tmp_path / "demos.hdf5", tmp_path / "collected.hdf5"
    for path, seed in ((demos, 1), (collected, 2)):
        with EpisodeStore.open(path, "a") as st:
            for ep in synthetic_episodes(2, seed=seed):
                ep.task = "stack"  # a task with a simulator, so the check can roll out
                if path == collected:
                    ep.action_mode = np.zeros(len(ep), dtype=np.int8)
                    ep.action_mode[10:] = spec.ActionMode.HUMAN
                st.append(ep)
    main(["train", "--preset", "cpu", "--data", str(demos), "--out", str(tmp_path / "run"), "--steps", "1"])
    old = tmp_path / "run" / "best"
    # The real check: both models drive one stack scene alone; the new one is kept if it solves more, or as many
    # and at least one.
    kept = command.finetune_collected(old, collected, minutes=0.02, out=tmp_path / "ft", check_episodes=1)
    check = json.loads((tmp_path / "ft" / "rollout_check.json").read_text())
    assert check["tasks"] == ["stack"] and check["seeds"] == [command.COLLECTED_CHECK_SEED] * 2
    assert check["before"] == str(old) and check["after"] == str(tmp_path / "ft" / "last")
    b, a = check["success_before"], check["success_after"]
    assert kept == Path(check["kept"]) == (tmp_path / "ft" / "last" if a > b or a == b == 1.0 else old)
    with pytest.raises(ConfigError, match="at least 1 episode"):
        command.rollout_check(old, old, ["stack"], 0)
    # A new model that solves fewer scenes is not used; the old checkpoint is returned and the new one stays.
    monkeypatch.setattr(command, "rollout_check", lambda b, a, t, n, te: {"success_before": 0.6, "success_after": 0.2})
    assert command.finetune_collected(old, collected, minutes=0.02, out=tmp_path / "ft2", check_episodes=1) == old
    assert (tmp_path / "ft2" / "last" / "config.json").is_file()
    monkeypatch.setattr(command, "rollout_check", lambda b, a, t, n, te: {"success_before": 0.6, "success_after": 0.6})
    assert command.finetune_collected(old, collected, minutes=0.02, out=tmp_path / "ft3", check_episodes=1) == (
        tmp_path / "ft3" / "last"
    )
    # Neither solves a scene: the check cannot tell them apart, and the old model stays.
    monkeypatch.setattr(command, "rollout_check", lambda b, a, t, n, te: {"success_before": 0.0, "success_after": 0.0})
    capsys.readouterr()
    assert command.finetune_collected(old, collected, minutes=0.02, out=tmp_path / "ft4", check_episodes=1) == old
    assert "cannot tell them apart" in capsys.readouterr().out


def test_the_app_refuses_a_non_positive_finetune_budget_before_serving(tmp_path: Path) -> None:
    from assistive_teleop.ui.app import AppConfig, run_app

    with pytest.raises(ConfigError, match="--finetune-after"):
        run_app(AppConfig(out=tmp_path / "c.hdf5", finetune_after=0.0), serve_for=0.1)
    assert not (tmp_path / "c.hdf5").exists()


def test_pointer_lr_scale_multiplies_the_pointers_first_step_and_leaves_every_other_weight_as_it_was(
    tmp_path: Path,
) -> None:
    base = tmp_path / "base"  # a model whose pointer has learned a little, so every pointer weight gets a gradient
    train(TINY, TRAIN, VALID, base, steps=3, progress=False, object_pointer=True)
    start = load_checkpoint(base / "last").model.state_dict()
    moved = {}
    for scale in (1.0, 10.0):
        out = tmp_path / f"scale{scale}"
        train(TINY, TRAIN, VALID, out, init=base / "last", steps=1, progress=False, pointer_lr_scale=scale)
        after = load_checkpoint(out / "last").model.state_dict()
        moved[scale] = {k: (after[k] - start[k]).abs() for k in start}
    for k in start:
        if k.startswith("pointer."):
            assert moved[1.0][k].max() > 0, k  # (the rows of absent object slots get no gradient)
            # AdamW's first step is lr * g / |g| per weight (plus weight decay): 10x the rate, 10x the step
            np.testing.assert_allclose(moved[10.0][k], 10 * moved[1.0][k], rtol=0.02, atol=1e-7)
        else:
            assert torch.equal(moved[10.0][k], moved[1.0][k]), k
    with pytest.raises(ConfigError, match="needs the object pointer"):
        train(TINY, TRAIN, VALID, tmp_path / "x", steps=1, progress=False, pointer_lr_scale=10.0)


def test_residual_ee_switches_an_init_model_over_with_its_weights_and_shapes_a_new_one(tmp_path: Path) -> None:
    base = tmp_path / "base"
    train(TINY, TRAIN, VALID, base, steps=2, progress=False)
    start = load_checkpoint(base / "last").model
    assert not start.cfg.residual_ee
    # Zero steps of change: one step at a rate of ~0 keeps the weights, so only the config differs.
    ft = tmp_path / "ft"
    train(replace(TINY, schedule=replace(TINY.schedule, lr_start=1e-12, lr_end=1e-12)), TRAIN, VALID, ft,
          init=base / "last", steps=1, progress=False, switch={"residual_ee": True})  # fmt: skip
    switched = load_checkpoint(ft / "last").model.eval()
    assert switched.cfg == replace(start.cfg, residual_ee=True)
    for k, v in start.state_dict().items():
        torch.testing.assert_close(switched.state_dict()[k], v, atol=1e-9, rtol=0)
    state, action, tokens, observed = _inputs()
    # The same network outputs; the future EE positions now start from the last observed one, not the mean.
    with torch.no_grad():
        before, after = start.eval()(state, action, tokens, observed)[0], switched(state, action, tokens, observed)[0]
    torch.testing.assert_close(after[:, :25], before[:, :25])
    assert not torch.allclose(after[:, 25:, :3], before[:, 25:, :3])
    torch.testing.assert_close(after[:, 25:, 3:], before[:, 25:, 3:])
    fresh = tmp_path / "fresh"
    train(TINY, TRAIN, VALID, fresh, steps=2, progress=False, switch={"residual_ee": True, "residual_ee_ramp": 20})
    assert load_checkpoint(fresh / "best").model.cfg.residual_ee_ramp == 20
    with pytest.raises(ConfigError, match="residual_ee, which is off"):
        train(TINY, TRAIN, VALID, tmp_path / "x", steps=1, progress=False, switch={"residual_ee_ramp": 20})
    with pytest.raises(ConfigError, match="cannot switch \\['n_layer'\\]"):  # a field with weights of its own
        train(TINY, TRAIN, VALID, tmp_path / "x", steps=1, progress=False, switch={"n_layer": 3})
