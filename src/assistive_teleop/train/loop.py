"""The training loop: AdamW on sampled windows, validation with early stopping, checkpoints, resume, DDP.

One function trains: ``train(preset, train_episodes, valid_episodes, out)``. It writes

    out/best/   the checkpoint with the lowest held-out forecast error (``preset.select_metric``; the one to use)
    out/last/   a resumable checkpoint (weights + AdamW + step + RNG), rewritten periodically
    out/steps/step_NNNNNN/   with ``keep_every``: the weights after every that many steps, for choosing a
                checkpoint by closed-loop rollouts afterwards (``train.select``)
    out/tb/     TensorBoard logs

and resumes from ``out/last`` when it exists. Under ``torchrun`` (WORLD_SIZE > 1) it runs data-parallel
(gloo on CPU, nccl on GPUs); rank 0 writes, every rank takes the same early-stopping decisions.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.windows import WindowBatch, WindowSampler, window_statistics
from assistive_teleop.errors import CheckpointError, ConfigError, DatasetError
from assistive_teleop.model.loss import forecast_loss, forecast_offset, horizon_weight
from assistive_teleop.model.network import ForecastTransformer
from assistive_teleop.model.normalizer import Normalizer
from assistive_teleop.train import checkpoint as ckpt
from assistive_teleop.train.presets import TrainPreset

__all__ = ["TrainResult", "batch_to_torch", "bf16_supported", "evaluate", "train"]


@dataclass
class TrainResult:
    out: Path
    steps: int
    best_step: int
    best_valid: dict[str, float]
    final_train_loss: float
    elapsed_s: float
    stopped_by: str  # "steps" | "time budget" | "early stopping"
    history: list[dict[str, float]] = field(default_factory=list)
    model: ForecastTransformer | None = None  # the final (not the best) weights, as this process holds them


def bf16_supported(device: torch.device) -> bool:
    """bf16 autocast pays on GPUs and on CPUs with native bf16 (AVX512-BF16 or AMX)."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return ("avx512_bf16" in flags or "amx_bf16" in flags) and torch.backends.mkldnn.is_available()


def autocast(device: torch.device, enabled: bool) -> contextlib.AbstractContextManager[Any]:
    if not enabled:
        return contextlib.nullcontext()
    return torch.autocast(device.type, dtype=torch.bfloat16)


def batch_to_torch(b: WindowBatch, device: torch.device) -> dict[str, torch.Tensor]:
    return {
        "state": torch.from_numpy(b.state).to(device),  # (B, T, 36)
        "action": torch.from_numpy(b.action).to(device),  # (B, T, 8)
        "tokens": torch.from_numpy(b.tokens).to(device),  # (B, T)
        "observed": torch.from_numpy(b.observed).to(device),  # (B, T)
        "loss_mask": torch.from_numpy(b.loss_weight).to(device),  # (B, T) float: mask x step weight
        "gripper_mask": torch.from_numpy(b.gripper_loss_weight).to(device),  # (B, T) x collected-gripper factor
        "action_factor": torch.from_numpy(b.action_factor).to(device),  # (B, T) collected-action factor
        "object_mask": torch.from_numpy(b.object_mask).to(device),  # (B, T, J)
        "extents": torch.from_numpy(b.extents).to(device),  # (B, J, 3)
        "actor": torch.from_numpy(b.actor).to(device),  # (B, T) 0 robot, 1 expert
    }


# The parts a loaded model can gain, initialised so that its forecasts do not change: config field -> weights.
# The pointer's frame has no weights of its own: it is a no-op only together with a new (zero) pointer.
_GROWABLE = {
    "condition_on_actor": ("actor_emb.weight",),
    "use_offset_embedding": ("offset_emb.weight",),
    "object_pointer": ("pointer.weight", "pointer.bias"),
    "pointer_in_object_frame": (),
}


# Config fields a loaded model can be switched to without new weights (``train(switch=...)``); they change its
# forecasts, which fine-tuning then relearns.
_SWITCHABLE = ("residual_ee", "residual_ee_decay", "residual_ee_ramp", "past_actions")


def with_added_parts(model: ForecastTransformer, *fields: str) -> ForecastTransformer:
    """A copy of ``model`` that also has the parts of config ``fields`` (those it lacks; ``_GROWABLE``), each
    initialised as a no-op."""
    add = [f for f in fields if not getattr(model.cfg, f)]
    if not add:
        return model
    grown = ForecastTransformer(replace(model.cfg, **dict.fromkeys(add, True)), model.normalizer)
    missing, unexpected = grown.load_state_dict(model.state_dict(), strict=False)
    assert sorted(missing) == sorted(w for f in add for w in _GROWABLE[f]) and not unexpected, (missing, unexpected)
    return grown


def _loss(
    model: torch.nn.Module, t: dict[str, torch.Tensor], preset: TrainPreset, bf16: bool, training: bool = True
) -> tuple[torch.Tensor, dict[str, torch.Tensor], torch.Tensor]:
    """The loss of batch ``t``; ``training=False`` (validation) weighs every future step alike whatever
    ``LossConfig.horizon_tau`` says, so that held-out numbers compare across runs."""
    with autocast(t["state"].device, bf16):
        pred_s, pred_a = model(t["state"], t["action"], t["tokens"], t["observed"], t["actor"])
    mask, gripper_mask = t["loss_mask"], t["gripper_mask"]
    if training and preset.loss.horizon_tau > 0:
        h = horizon_weight(t["observed"], preset.loss.horizon_tau)  # (B, T)
        mask, gripper_mask = mask * h, gripper_mask * h
    loss, terms = forecast_loss(
        pred_s,
        pred_a,
        t["state"],
        t["action"],
        mask,
        t["object_mask"],
        t["extents"],
        preset.loss,
        gripper_mask,
        t["action_factor"],
    )
    return loss, terms, pred_s


@torch.no_grad()
def ee_error_sums(pred_state: torch.Tensor, t: dict[str, torch.Tensor]) -> tuple[float, float, float, float]:
    """Summed end-effector position error (metres) of ``pred_state`` (B, T, 36) against batch ``t`` over its
    masked real steps, their count, and the same over each window's first ``spec.T_EXECUTE`` forecast steps."""
    err = torch.linalg.vector_norm(pred_state[..., :3] - t["state"][..., :3], dim=-1)  # (B, T)
    m = t["loss_mask"].float()  # (B, T)
    near = m * (forecast_offset(t["observed"]) < spec.T_EXECUTE)  # (B, T): the first T_e forecast steps
    return float((err * m).sum()), float(m.sum()), float((err * near).sum()), float(near.sum())


@torch.no_grad()
def evaluate(
    model: ForecastTransformer, batches: Sequence[WindowBatch], preset: TrainPreset, bf16: bool = False
) -> dict[str, float]:
    """Held-out loss and end-effector average displacement error (metres) over the masked real steps.

    ``ee_ade_near`` is the same error over each window's first ``spec.T_EXECUTE`` forecast steps only: the
    actions a rollout executes before it forecasts again.
    """
    was_training = model.training
    model.eval()
    total: dict[str, float] = {}
    n_steps = n_near = near_err = 0.0
    for b in batches:
        t = batch_to_torch(b, next(model.parameters()).device)
        loss, terms, pred_s = _loss(model, t, preset, bf16, training=False)
        m = t["loss_mask"]
        k = float(m.sum())
        vals = {"loss": float(loss), **{k_: float(v) for k_, v in terms.items()}}
        for key, v in vals.items():
            total[key] = total.get(key, 0.0) + v * k
        err_sum, _, near_sum, near_n = ee_error_sums(pred_s, t)
        total["ee_ade"] = total.get("ee_ade", 0.0) + err_sum
        n_steps += k
        near_err += near_sum
        n_near += near_n
    model.train(was_training)
    return {k: v / max(n_steps, 1.0) for k, v in total.items()} | {"ee_ade_near": near_err / max(n_near, 1.0)}


def _distributed() -> tuple[int, int, torch.device, bool]:
    """(rank, world size, device, started); under torchrun it initialises the process group (started: True),
    which ``train`` then destroys when it is done, while the interpreter is alive: a gloo group left to the
    interpreter's exit can abort the process there (pytorch/pytorch#190489)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    started = world > 1 and not dist.is_initialized()
    if started:
        dist.init_process_group(backend="nccl" if torch.cuda.is_available() else "gloo")
    rank = dist.get_rank() if dist.is_initialized() else 0
    world = dist.get_world_size() if dist.is_initialized() else 1
    if torch.cuda.is_available():
        local = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(local)
        return rank, world, torch.device("cuda", local), started
    return rank, world, torch.device("cpu"), started


def _any_rank(flag: bool, world: int, device: torch.device) -> bool:
    if world == 1:
        return flag
    t = torch.tensor([1.0 if flag else 0.0], device=device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return bool(t.item() > 0)


def _max_over_ranks(value: float, world: int, device: torch.device) -> float:
    """The largest ``value`` of all ranks (so that every rank steps with the same learning rate)."""
    if world == 1:
        return value
    t = torch.tensor([value], dtype=torch.float64, device=device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return float(t.item())


def _param_groups(model: ForecastTransformer, pointer_lr_scale: float) -> list[dict[str, Any]]:
    """AdamW's parameter groups: one, or with ``pointer_lr_scale`` != 1 the pointer's weights in a second group
    whose ``lr_scale`` multiplies the schedule's rate."""
    if pointer_lr_scale == 1.0:
        return [{"params": list(model.parameters()), "lr_scale": 1.0}]
    if model.pointer is None:
        raise ConfigError("pointer_lr_scale needs the object pointer (--object-pointer or --pointer-in-object-frame)")
    pointer = {id(p) for p in model.pointer.parameters()}
    return [
        {"params": [p for p in model.parameters() if id(p) not in pointer], "lr_scale": 1.0},
        {"params": list(model.pointer.parameters()), "lr_scale": pointer_lr_scale},
    ]


def _fixed_windows(episodes: Sequence[Episode], preset: TrainPreset, n: int, seed: int) -> list[WindowBatch]:
    cfg = preset.model
    sampler = WindowSampler(
        episodes, preset.window, preset.past_range, cfg.position_resolution, cfg.num_position_tokens,
        preset.step_weights, preset.window_anchor,
    )  # fmt: skip
    rng = np.random.default_rng(seed)
    size = min(64, n)
    return [sampler.sample(min(size, n - i), rng) for i in range(0, n, size)]


def split_valid(
    train_episodes: Sequence[Episode], valid_episodes: Sequence[Episode]
) -> tuple[list[Episode], list[Episode]]:
    """Use the store's valid split; if it is empty, hold out every 10th training episode (at least one)."""
    train_eps, valid_eps = list(train_episodes), list(valid_episodes)
    if not train_eps:
        raise DatasetError("no training episodes: the data files hold no episode in the 'train' split")
    if not valid_eps:
        if len(train_eps) < 2:
            raise DatasetError("one episode and no 'valid' split: need at least 2 episodes to validate")
        valid_eps = train_eps[9::10] or train_eps[-1:]
        train_eps = [
            e for i, e in enumerate(train_eps) if not (i % 10 == 9 or (len(train_eps) < 10 and i == len(train_eps) - 1))
        ]
    return train_eps, valid_eps


def train(
    preset: TrainPreset,
    train_episodes: Sequence[Episode],
    valid_episodes: Sequence[Episode],
    out: str | Path,
    *,
    init: str | Path | None = None,
    steps: int | None = None,
    time_budget_s: float | None = None,
    budget_clock: Literal["wall", "cpu"] = "wall",
    seed: int = 0,
    record: dict[str, Any] | None = None,
    progress: bool = True,
    condition_on_actor: bool = False,
    offset_embedding: bool = False,
    object_pointer: bool = False,
    pointer_in_object_frame: bool = False,
    pointer_lr_scale: float = 1.0,
    keep_every: int = 0,
    switch: Mapping[str, Any] | None = None,
) -> TrainResult:
    """Train (or, with ``init``, fine-tune) a forecaster; see the module docstring for what it writes.

    With ``init`` the model config and normalisation statistics come from that checkpoint (the fine-tuned
    model keeps the function it starts from); otherwise from ``preset`` and the training episodes.
    ``condition_on_actor`` gives the model the who-acts embedding (``ModelConfig.condition_on_actor``) and
    ``offset_embedding`` the offset-from-the-forecast-point one (``ModelConfig.use_offset_embedding``),
    ``object_pointer`` the object pointer (``ModelConfig.object_pointer``); an ``init`` model without them
    gains them, initialised as no-ops. ``pointer_in_object_frame`` (implies ``object_pointer``) expresses the
    pointer's offsets in each object's frame; an ``init`` model that already points in the window frame is
    refused, since turning its offsets would change what it forecasts. ``pointer_lr_scale`` multiplies the
    learning rate of the pointer's weights: a pointer added at fine-tuning starts shut (gate 0) and has only the
    fine-tuning's few hundred steps to open. ``keep_every`` > 0 keeps the weights after every that many steps
    under ``out/steps/`` (0: none). ``switch`` sets config fields that have no weights of their own
    (``_SWITCHABLE``: what the outputs mean, which inputs are read) on the model; unlike the parts above they are
    not no-ops: an ``init`` model switched over keeps its weights and forecasts differently until fine-tuning
    has relearnt them.
    """
    out = Path(out)
    rank, world, device, started = _distributed()
    train_eps, valid_eps = split_valid(train_episodes, valid_episodes)
    max_steps = steps if steps is not None else preset.max_steps
    if max_steps <= 0:
        raise ConfigError(f"steps must be positive, got {max_steps}")
    if time_budget_s is not None and time_budget_s <= 0:
        raise ConfigError(f"time budget must be positive, got {time_budget_s} s")
    if pointer_lr_scale <= 0:
        raise ConfigError(f"pointer_lr_scale must be positive, got {pointer_lr_scale}")
    if keep_every < 0:
        raise ConfigError(f"keep_every must be >= 0 (0: keep no step checkpoints), got {keep_every}")
    switch = dict(switch or {})
    if unknown := sorted(set(switch) - set(_SWITCHABLE)):
        raise ConfigError(f"cannot switch {unknown} on a model: only {list(_SWITCHABLE)} have no weights of their own")
    if budget_clock not in ("wall", "cpu"):
        raise ConfigError(f"budget_clock must be 'wall' or 'cpu', got {budget_clock!r}")
    # "cpu": this process's CPU seconds, so that runs sharing a loaded machine get equal compute.
    clock = time.process_time if budget_clock == "cpu" else time.monotonic

    wanted = {
        "condition_on_actor": condition_on_actor,
        "use_offset_embedding": offset_embedding,
        "object_pointer": object_pointer or pointer_in_object_frame,
        "pointer_in_object_frame": pointer_in_object_frame,
    }
    grow = [f for f, on in wanted.items() if on]
    torch.manual_seed(seed)
    if init is not None:
        loaded = ckpt.load_checkpoint(init)
        model = loaded.model
        if pointer_in_object_frame and model.cfg.object_pointer and not model.cfg.pointer_in_object_frame:
            raise ConfigError(
                f"--init {init} already points in the window frame; fine-tune it without --pointer-in-object-frame, "
                "or start from a model without the pointer"
            )
        model = with_added_parts(model, *grow)
        if any(getattr(model.cfg, k) != v for k, v in switch.items()):
            switched = ForecastTransformer(replace(model.cfg, **switch), model.normalizer)
            switched.load_state_dict(model.state_dict())  # the same weights, strictly
            model = switched
        if model.cfg.block_size < preset.window:
            raise ConfigError(
                f"--init model has block_size {model.cfg.block_size} < the preset's window {preset.window}"
            )
    else:
        cfg = replace(preset.model, **dict.fromkeys(grow, True), **switch)
        stats_sampler = WindowSampler(
            train_eps, preset.window, preset.past_range, cfg.position_resolution, cfg.num_position_tokens,
            anchor=preset.window_anchor,
        )  # fmt: skip
        model = ForecastTransformer(cfg, Normalizer(**window_statistics(stats_sampler, seed=seed)))
    cfg = model.cfg
    model.to(device).train()
    sampler = WindowSampler(
        train_eps, preset.window, preset.past_range, cfg.position_resolution, cfg.num_position_tokens,
        preset.step_weights, preset.window_anchor, preset.pad_start, preset.drift_past, preset.drift_ramp,
    )  # fmt: skip
    valid_batches = _fixed_windows(valid_eps, preset, preset.eval_windows, seed=12345)
    groups = _param_groups(model, pointer_lr_scale)
    opt = torch.optim.AdamW(
        groups,
        lr=preset.schedule.lr(0),
        weight_decay=preset.weight_decay,
        betas=(0.9, 0.95),
    )
    bf16 = preset.bf16 and bf16_supported(device)
    rng = np.random.default_rng([seed, rank])

    step, elapsed_before, best, best_step, bad_evals = 0, 0.0, math.inf, -1, 0
    history: list[dict[str, float]] = []
    best_valid: dict[str, float] = {}
    last_dir = out / "last"
    if (last_dir / "train_state.json").is_file():
        resumed = ckpt.load_checkpoint(last_dir)
        if resumed.model.cfg != model.cfg:
            diff = {
                k: (v, getattr(model.cfg, k))
                for k, v in asdict(resumed.model.cfg).items()
                if getattr(model.cfg, k) != v
            }
            raise CheckpointError(
                f"{last_dir} belongs to a run of another model (stored vs asked: {diff}); resume it with the same "
                f"command, or use another --out (or delete {last_dir}) to start a new run"
            )
        model.load_state_dict(resumed.model.state_dict())
        model.normalizer = resumed.model.normalizer.to(device)
        st = ckpt.load_train_state(last_dir, opt)
        for g, asked in zip(opt.param_groups, groups, strict=True):  # this command's scale, not the stored one
            g["lr_scale"] = asked["lr_scale"]
        step, elapsed_before = int(st["step"]), float(st["elapsed_s"])
        best, best_step, bad_evals = float(st["best"]), int(st["best_step"]), int(st["bad_evals"])
        best_valid, history = st.get("best_valid", {}), st.get("history", [])
        rng_states = st["rng"]
        rng.bit_generator.state = rng_states[rank % len(rng_states)]
    ddp_model: torch.nn.Module = model
    if world > 1:
        ddp_model = DistributedDataParallel(model, device_ids=[device.index] if device.type == "cuda" else None)

    def training_record(final_loss: float, valid: dict[str, float], valid_step: int) -> dict[str, Any]:
        """The checkpoint's training record; ``valid``: the validation of these weights, run at ``valid_step``."""
        return {
            **(record or {}),
            "preset": preset.name,
            "schedule": asdict(preset.schedule),
            "loss": asdict(preset.loss),
            "last_lr": lr,
            "seed": seed,
            "steps": step,
            "best_step": best_step,
            "world_size": world,
            "bf16": bf16,
            "elapsed_s": round(elapsed_before + clock() - t0, 1),
            "final_losses": {"train": final_loss, **{f"valid_{k}": v for k, v in valid.items()}},
            "valid_step": valid_step,
            "train_episodes": len(train_eps),
            "valid_episodes": len(valid_eps),
        }

    def gather_rng() -> list[Any]:
        states = [rng.bit_generator.state]
        if world > 1:
            gathered: list[Any] = [None] * world
            dist.all_gather_object(gathered, states[0])
            return gathered
        return states

    def latest_record(final_loss: float) -> dict[str, Any]:
        latest = history[-1] if history else {"step": -1}  # the latest validation (of these weights if at `step`)
        valid = {k.removeprefix("valid_"): v for k, v in latest.items() if k.startswith("valid_")}
        return training_record(final_loss, valid, int(latest["step"]))

    def save_last(final_loss: float) -> None:
        rng_states = gather_rng()
        if rank == 0:
            state: dict[str, Any] = {"step": step, "elapsed_s": elapsed_before + clock() - t0, "best": best}
            state |= {"best_step": best_step, "bad_evals": bad_evals, "best_valid": best_valid}
            state |= {"history": history, "rng": rng_states}
            rec = latest_record(final_loss)
            ckpt.save_checkpoint(last_dir, model, preset.rollout_past, preset.rollout_future, rec, opt, state)

    def save_kept(final_loss: float) -> None:
        kept = out / "steps" / f"step_{step:06d}"
        ckpt.save_checkpoint(kept, model, preset.rollout_past, preset.rollout_future, latest_record(final_loss))

    def save_best(final_loss: float) -> None:
        rec = training_record(final_loss, best_valid, best_step)
        ckpt.save_checkpoint(out / "best", model, preset.rollout_past, preset.rollout_future, rec)

    writer = None
    if rank == 0:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(str(out / "tb"))
    t0 = clock()
    lr = preset.schedule.lr(step, 0.0 if time_budget_s is not None else None)
    ema = math.nan
    stopped_by = "steps"
    bar: Iterator[int] | tqdm[int] = range(step, max_steps)
    if rank == 0 and progress:
        bar = tqdm(bar, initial=step, total=max_steps, desc=f"train {preset.name}", dynamic_ncols=True)
    for i in bar:
        used = None
        if time_budget_s is not None and preset.schedule.follow_budget:
            used = _max_over_ranks((elapsed_before + clock() - t0) / time_budget_s, world, device)
        lr = preset.schedule.lr(i, used)
        for g in opt.param_groups:
            g["lr"] = lr * g["lr_scale"]
        t = batch_to_torch(sampler.sample(preset.batch_size, rng), device)
        loss, terms, _ = _loss(ddp_model, t, preset, bf16)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), preset.grad_clip)
        opt.step()
        step = i + 1  # completed steps; read by training_record and save_last
        lv = float(loss.detach())
        ema = lv if math.isnan(ema) else 0.98 * ema + 0.02 * lv
        if writer is not None:
            writer.add_scalar("train/loss", lv, i)
            writer.add_scalar("train/lr", lr, i)
            for k, v in terms.items():
                writer.add_scalar(f"train/{k}", float(v), i)
        if isinstance(bar, tqdm):
            bar.set_postfix(loss=f"{ema:.4f}", best_val=f"{best:.4f}")

        done = step
        stop = False
        over_time = time_budget_s is not None and elapsed_before + clock() - t0 >= time_budget_s
        over_time = _any_rank(over_time, world, device)
        # A run stopped by its budget validates its final weights too, so that they can become best.
        if done % preset.eval_every == 0 or done == max_steps or over_time:
            val = evaluate(model, valid_batches, preset, bf16)
            history.append({"step": done, "train_loss": ema, **{f"valid_{k}": v for k, v in val.items()}})
            if writer is not None:
                for name, value in val.items():
                    writer.add_scalar(f"valid/{name}", value, done)
            if val[preset.select_metric] < best:
                best, best_step, bad_evals, best_valid = val[preset.select_metric], done, 0, val
                if rank == 0:
                    save_best(ema)
            else:
                bad_evals += 1
                if preset.patience and bad_evals >= preset.patience:
                    stop, stopped_by = True, "early stopping"
        if over_time and not stop:
            stop, stopped_by = True, "time budget"
        if rank == 0 and keep_every and done % keep_every == 0:
            save_kept(ema)
        if stop or done % preset.checkpoint_every == 0 or done == max_steps:
            save_last(ema)
        if stop:
            break
    if isinstance(bar, tqdm):
        bar.close()
    if best_step < 0:  # no validation ran (e.g. stopped before the first): keep the current weights as best
        best_valid = evaluate(model, valid_batches, preset, bf16)
        best_step = step
        if rank == 0:
            save_best(ema)
    if writer is not None:
        writer.close()
    if world > 1:
        dist.barrier()
        del ddp_model  # it holds the group
        if started:
            dist.destroy_process_group()
    return TrainResult(
        out=out,
        steps=step,
        best_step=best_step,
        best_valid=best_valid,
        final_train_loss=ema,
        elapsed_s=elapsed_before + clock() - t0,
        stopped_by=stopped_by,
        history=history,
        model=model,
    )


def command_line() -> list[str]:
    return [Path(sys.argv[0]).name, *sys.argv[1:]]
