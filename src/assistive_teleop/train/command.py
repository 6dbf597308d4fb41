"""The ``train`` and ``finetune`` subcommands: typed configs and the one library call each makes.

Light to import (no torch) so that ``assistive-teleop --help`` stays fast.
"""

from __future__ import annotations

import dataclasses
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import tyro

from assistive_teleop import spec
from assistive_teleop.errors import CheckpointError, ConfigError, DatasetError
from assistive_teleop.train.select import DEV_SEED_START, dev_success

if TYPE_CHECKING:
    from assistive_teleop.data.episode import Episode
    from assistive_teleop.train.loop import TrainResult
    from assistive_teleop.train.presets import TrainPreset

__all__ = ["FinetuneCommand", "TrainCommand", "load_episodes", "preset_for", "run_finetune", "run_train"]


@dataclass(frozen=True, kw_only=True)
class _SharedOptions:
    """What ``train`` and ``finetune`` share: the loss terms, the step weights, the training windows, the
    rollout past and the learning-rate schedule."""

    object_loss: bool = True
    """Train on the object-pose corner loss too (--no-object-loss: the paper's ablation)."""
    gripper_weight: float | None = None
    """λ on the two gripper BCE terms (default: the preset's). The pose terms are corner distances in metres
    (~0.03 once trained) while the BCE terms stay near 0.5, so λ sets how much of the loss is gripper timing."""
    horizon_tau: float = 0.0
    """Weigh a future step k steps after the forecast point exp(-k / TAU) in the training loss (beyond the
    paper, model.loss.LossConfig; the rollout executes only a forecast's first T_e actions). 0: the paper's
    uniform weights. Validation stays uniform."""
    human_weight: float = 2.0
    """Loss weight of human-intervention steps in assisted episodes (Sirius); demonstrations weigh 1."""
    pre_intervention_s: float = 10.0
    """Seconds of robot control before each take-over that get weight 0 (the behaviour that was corrected)."""
    nudge_s: float = 0.0
    """Learn only the first this many seconds of each intervention; later human steps weigh 0 (0: all of them)."""
    max_intervention_s: float = 0.0
    """Learn only the interventions no longer than this many seconds; a longer one weighs 0 in full (0: all)."""
    robot_weight: float = 1.0
    """Loss weight of the robot's own steps in assisted episodes (0: learn from demos and interventions only)."""
    collected_gripper_weight: float = 1.0
    """Extra factor on the gripper losses of every assisted-episode step (0: learn their paths, not their
    gripper timing)."""
    collected_action_weight: float = 1.0
    """Extra factor on the action losses (target pose, gripper command) of every assisted-episode step (0: learn
    where the collected episodes went, not the actions the robot was commanded there)."""
    takeover_context: int | None = None
    """Cut each assisted episode to start this many steps before its first take-over and drop those without one
    (beyond the paper; data.episode.crop_before_takeover). 0 cuts at the take-over, as the app's --finetune-after
    does (results/cpu/continual_v14/). None: use assisted episodes whole."""
    stop_at_ignored: bool = False
    """Count a training window's future only up to its first step of weight 0 (the robot's behaviour before a
    take-over): what follows it is not learned from a past that ends before it (data.windows.StepWeights)."""
    condition_on_actor: bool = False
    """Tell the model who acts at each future step (robot or expert) and forecast the expert (beyond the
    paper, for learning from assisted episodes; a model without the embedding gains it, zero-initialised)."""
    offset_embedding: bool = False
    """Give every step an embedding of its offset from the forecast point, t - T_p (beyond the paper,
    ModelConfig.use_offset_embedding; a model without one gains it, zero-initialised)."""
    object_pointer: bool = False
    """Let the forecast's end-effector positions point at an object: a learned gate moves them towards a
    softmax mix of the objects' last observed positions plus learned offsets (beyond the paper,
    ModelConfig.object_pointer; a model without one gains it as a no-op)."""
    pointer_in_object_frame: bool = False
    """With the object pointer (implied): express each object's offset in that object's own frame, so that a
    grasp point fixed on the object turns with it (beyond the paper, ModelConfig.pointer_in_object_frame)."""
    residual_ee: bool = False
    """Forecast the end-effector positions as a change from the last observed step, carried on at its velocity
    (beyond the paper, ModelConfig.residual_ee). A model without it is switched over: it has no new weights,
    but its forecasts change until fine-tuning has relearnt them. Measured: a lower error on the executed steps
    and less success alone (results/cpu/residual_ee/)."""
    residual_ee_ramp: int = 0
    """With --residual-ee: scale the change from the carried-on position by min(1, k / R) at k steps ahead, so the
    first steps get finer corrections (ModelConfig.residual_ee_ramp; 0: unscaled)."""
    past_actions: bool = True
    """--no-past-actions: read only the observed steps' states, not their actions (an ablation beyond the paper,
    ModelConfig.past_actions; at rollout the past actions are the model's own earlier forecast). A model that
    reads them is switched over, with its weights."""
    pointer_lr_scale: float = 1.0
    """Multiply the learning rate of the object pointer's weights by this (a pointer added at fine-tuning starts
    shut and has only the fine-tuning's steps to open; results/cpu/humanoid_grasp/)."""
    window_anchor: Literal["start", "forecast"] = "start"
    """Where training windows start: "start" uniformly over the episode, "forecast" as the rollout places them
    (a window with a short past starts at the episode's first step; data.windows.WindowSampler)."""
    past_range: tuple[int, int] | None = None
    """T_p ~ U(min, max) for training windows (default: the preset's)."""
    pad_start: int = 0
    """Let each training window's episode first wait a random 0 .. N steps at its first state, so that the
    demonstrations do not teach *when* to act (results/cpu/clock_stack/; 0: off)."""
    drift_past: float = 0.0
    """Metres (beyond the paper): half of the training windows see a past whose hand drifted up to this far off
    the demonstration over its last steps, while the future goes on as the demonstration did, so the model
    learns to come back from a drifted history, as its own rollouts give it (data.windows.WindowSampler;
    results/cpu/closed_loop_drift/; 0: off)."""
    drift_ramp: int = 10
    """With --drift-past: the most observed steps over which the drift builds up."""
    rollout_past: int | None = None
    """T_p the checkpoint asks for at rollout (default: the preset's); with --window-anchor forecast and
    --past-range P P, training windows are then exactly the rollout's."""
    lr: float | None = None
    """Learning rate at the start (default: the preset's; finetune: the paper's constant 5e-5, scaled like
    the preset's pretraining rate)."""
    lr_end: float | None = None
    """Learning rate at the end of the decay (default: the preset's; finetune: constant, = --lr)."""
    decay_over: Literal["steps", "budget"] | None = None
    """What the rate decays over: the preset's decay steps, or the time budget, so that it reaches --lr-end
    when the time is up (needs --time-budget-min; default: the preset's choice)."""
    patience: int | None = None
    """Validations without improvement of the held-out forecast error before training stops early (default:
    the preset's; 0: never stop early, run all --steps or the whole --time-budget-min)."""
    keep_every: int = 0
    """Keep the weights after every this many steps under OUT/steps/, to choose one by closed-loop rollouts
    afterwards (``assistive-teleop select``); 0: keep none."""


@dataclass(frozen=True)
class TrainCommand(_SharedOptions):
    """Train the forecaster on episode stores; writes OUT/best (use this), OUT/last (resumable), OUT/tb.

    Re-running the same command after an interruption resumes from OUT/last.
    """

    data: tuple[Path, ...]
    """Episode store(s) (HDF5); their 'train' masks train, their 'valid' masks validate."""
    out: Path
    """Run directory."""
    preset: Literal["cpu", "paper"] = "cpu"
    """'cpu' trains in well under an hour on 2 cores; 'paper' is the paper's size (for a GPU)."""
    init: Path | None = None
    """Start from this checkpoint (its model config and normalisation are kept)."""
    steps: int | None = None
    """Optimiser steps (default: the preset's)."""
    time_budget_min: float | None = None
    """Stop after this many minutes of training (the paper compares scratch and pretrained at equal time)."""
    budget_clock: Literal["wall", "cpu"] = "wall"
    """What the time budget counts: wall-clock time, or this process's CPU time (equal compute for runs
    that share a loaded machine, as ``reproduce`` does)."""
    seed: int = 0
    threads: int | None = None
    """torch CPU threads (default: torch's choice)."""
    position_token: bool = True
    """Embed the paper's cumulative-corner-distance token (--no-position-token: the ablation)."""
    index_embedding: bool = True
    """Embed each step's index in the window (--no-index-embedding: the ablation; docs/DESIGN.md)."""
    residual_objects: bool = False
    """Predict the object slots as a change from the last observed step (beyond the paper; ModelConfig)."""


@dataclass(frozen=True)
class FinetuneCommand(_SharedOptions):
    """Fine-tune a pretrained forecaster (the paper's constant 5e-5 schedule, scaled per preset)."""

    init: Annotated[Path, tyro.conf.arg(aliases=("--checkpoint",))]
    """The checkpoint to start from (required; also --checkpoint)."""
    data: tuple[Path, ...]
    out: Path
    preset: Literal["cpu", "paper"] = "cpu"
    steps: int | None = None
    time_budget_min: float | None = None
    budget_clock: Literal["wall", "cpu"] = "wall"
    warmup_steps: int = 0
    """Ramp the rate up over this many steps first (use it when continuing from a converged model)."""
    seed: int = 0
    threads: int | None = None


def load_episodes(paths: tuple[Path, ...], takeover_context: int | None = None) -> tuple[list[Episode], list[Episode]]:
    """(train, valid) episodes of all stores, through ``data.store.EpisodeStore``; with ``takeover_context``,
    assisted episodes cut to that many steps before their first take-over (``data.episode.crop_before_takeover``)."""
    from assistive_teleop.data.episode import crop_before_takeover
    from assistive_teleop.data.store import EpisodeStore

    if not paths:
        raise DatasetError("no data files given: pass --data F.hdf5 [F2.hdf5 ...]")
    train_eps: list[Episode] = []
    valid_eps: list[Episode] = []
    for p in paths:
        if not Path(p).is_file():
            raise DatasetError(f"data file {p} does not exist")
        with EpisodeStore.open(p) as store:
            train_eps += list(store.episodes("train"))
            valid_eps += list(store.episodes("valid"))
    if takeover_context is None:
        return train_eps, valid_eps

    def cut(eps: list[Episode]) -> list[Episode]:
        return [c for c in (crop_before_takeover(e, takeover_context) for e in eps) if c is not None]

    return cut(train_eps), cut(valid_eps)


def _seeds_by_task(episodes: list[Episode]) -> dict[str, list[int]]:
    out: dict[str, set[int]] = {}
    for ep in episodes:
        out.setdefault(ep.task, set()).add(int(ep.seed))
    return {task: sorted(seeds) for task, seeds in out.items()}


def _command_line(cmd: TrainCommand | FinetuneCommand, name: str) -> str:
    """The canonical command that reproduces this run (argv may be a test runner's or torchrun's)."""
    parts = ["assistive-teleop", name]
    shared = {f.name for f in fields(_SharedOptions)}
    for f in sorted(fields(cmd), key=lambda f: f.name in shared):  # the command's own flags first
        v = getattr(cmd, f.name)
        if v is None:
            continue
        flag = "--" + f.name.replace("_", "-")
        if isinstance(v, bool):  # tyro's boolean flags: --x / --no-x, never "--x True"
            parts.append(flag if v else "--no-" + f.name.replace("_", "-"))
        else:
            parts += [flag, *map(str, v)] if isinstance(v, tuple) else [flag, str(v)]
    return shlex.join(parts)


def _with_schedule(preset: TrainPreset, cmd: TrainCommand | FinetuneCommand) -> TrainPreset:
    """``preset`` with the command's --lr / --lr-end / --decay-over applied to its schedule."""
    follow = preset.schedule.follow_budget if cmd.decay_over is None else cmd.decay_over == "budget"
    if cmd.decay_over == "budget" and cmd.time_budget_min is None:
        raise ConfigError("--decay-over budget needs --time-budget-min (the budget the rate decays over)")
    schedule = dataclasses.replace(preset.schedule, follow_budget=follow)
    if cmd.lr is not None:
        if cmd.lr <= 0:
            raise ConfigError(f"--lr must be positive, got {cmd.lr}")
        # finetune_preset already set a constant cmd.lr; for train, the decay starts there.
        end = schedule.lr_end if isinstance(cmd, TrainCommand) else cmd.lr
        schedule = dataclasses.replace(schedule, lr_start=cmd.lr, lr_end=end)
    if cmd.lr_end is not None:
        if cmd.lr_end <= 0:
            raise ConfigError(f"--lr-end must be positive, got {cmd.lr_end}")
        decay = schedule.decay_steps if schedule.lr_start != schedule.lr_end else (cmd.steps or preset.max_steps)
        schedule = dataclasses.replace(schedule, lr_end=cmd.lr_end, decay_steps=decay)
    return dataclasses.replace(preset, schedule=schedule)


def preset_for(cmd: TrainCommand | FinetuneCommand) -> TrainPreset:
    """The training preset that ``cmd`` asks for: the named preset with every flag applied."""
    from assistive_teleop.data.windows import StepWeights
    from assistive_teleop.train.presets import finetune_preset, get_preset

    if cmd.time_budget_min is not None and cmd.time_budget_min <= 0:
        raise ConfigError(f"--time-budget-min must be positive, got {cmd.time_budget_min}")
    preset = get_preset(cmd.preset)
    if isinstance(cmd, FinetuneCommand):
        preset = finetune_preset(preset, cmd.lr, cmd.warmup_steps)
    preset = _with_schedule(preset, cmd)
    if not cmd.object_loss:
        preset = dataclasses.replace(preset, loss=dataclasses.replace(preset.loss, object_loss=False))
    if cmd.gripper_weight is not None:  # LossConfig checks the sign
        preset = dataclasses.replace(preset, loss=dataclasses.replace(preset.loss, gripper_weight=cmd.gripper_weight))
    if cmd.horizon_tau:  # LossConfig checks the sign
        preset = dataclasses.replace(preset, loss=dataclasses.replace(preset.loss, horizon_tau=cmd.horizon_tau))
    weights = StepWeights(
        human=cmd.human_weight,
        pre_intervention_s=cmd.pre_intervention_s,
        robot=cmd.robot_weight,
        collected_gripper=cmd.collected_gripper_weight,
        stop_at_ignored=cmd.stop_at_ignored,
        collected_action=cmd.collected_action_weight,
        nudge_s=cmd.nudge_s,
        max_intervention_s=cmd.max_intervention_s,
    )
    preset = dataclasses.replace(preset, step_weights=weights, window_anchor=cmd.window_anchor, pad_start=cmd.pad_start)
    preset = dataclasses.replace(preset, drift_past=cmd.drift_past, drift_ramp=cmd.drift_ramp)
    if cmd.past_range is not None:
        preset = dataclasses.replace(preset, past_range=(cmd.past_range[0], cmd.past_range[1]))
    if isinstance(cmd, TrainCommand):
        shape = {
            "use_position_token": cmd.position_token,
            "use_index_embedding": cmd.index_embedding,
            "residual_objects": cmd.residual_objects,
        }
        if any(getattr(preset.model, k) != v for k, v in shape.items()):
            if cmd.init is not None:
                raise ConfigError(
                    "--no-position-token / --no-index-embedding / --residual-objects shape a new model; "
                    "--init keeps its own"
                )
            preset = dataclasses.replace(preset, model=dataclasses.replace(preset.model, **shape))
    if cmd.rollout_past is not None:
        preset = dataclasses.replace(preset, rollout_past=cmd.rollout_past)  # validated by TrainPreset
    if cmd.patience is not None:
        preset = dataclasses.replace(preset, patience=cmd.patience)  # validated by TrainPreset
    return preset


def switched_fields(cmd: TrainCommand | FinetuneCommand) -> dict[str, Any]:
    """The model config fields the command's flags set (``train.loop._SWITCHABLE``); only those asked for, so
    that a fine-tuned model keeps what it has otherwise."""
    out: dict[str, Any] = {}
    if cmd.residual_ee:
        out |= {"residual_ee": True, "residual_ee_ramp": cmd.residual_ee_ramp}
    elif cmd.residual_ee_ramp:
        raise ConfigError("--residual-ee-ramp scales the change of --residual-ee: pass --residual-ee as well")
    if not cmd.past_actions:
        out["past_actions"] = False
    return out


def _run(cmd: TrainCommand | FinetuneCommand) -> TrainResult:
    import torch

    from assistive_teleop.train.checkpoint import file_sha256
    from assistive_teleop.train.loop import train

    preset = preset_for(cmd)
    if cmd.threads is not None:
        torch.set_num_threads(cmd.threads)
    train_eps, valid_eps = load_episodes(cmd.data, cmd.takeover_context)
    record = {
        "command": _command_line(cmd, "finetune" if isinstance(cmd, FinetuneCommand) else "train"),
        "argv": sys.argv,
        "data": [{"path": str(p), "sha256": file_sha256(p)} for p in cmd.data],
        "init": str(cmd.init) if cmd.init is not None else None,
        # The scenes trained on, per task: evaluation refuses to test on them (eval.harness.training_seeds).
        "data_seeds": _seeds_by_task(train_eps + valid_eps),
    }
    budget = None if cmd.time_budget_min is None else 60.0 * cmd.time_budget_min
    result = train(
        preset, train_eps, valid_eps, cmd.out, init=cmd.init, steps=cmd.steps, time_budget_s=budget,
        budget_clock=cmd.budget_clock, seed=cmd.seed, record=record, condition_on_actor=cmd.condition_on_actor,
        offset_embedding=cmd.offset_embedding, object_pointer=cmd.object_pointer,
        pointer_in_object_frame=cmd.pointer_in_object_frame, pointer_lr_scale=cmd.pointer_lr_scale,
        keep_every=cmd.keep_every, switch=switched_fields(cmd),
    )  # fmt: skip
    v = result.best_valid
    print(
        f"{result.steps} steps in {result.elapsed_s / 60:.1f} min (stopped by {result.stopped_by}); "
        f"best at step {result.best_step}: valid loss {v.get('loss', float('nan')):.4f}, "
        f"EE error {1000 * v.get('ee_ade', float('nan')):.1f} mm -> {cmd.out / 'best'}"
    )
    return result


def run_train(cmd: TrainCommand) -> TrainResult:
    return _run(cmd)


def run_finetune(cmd: FinetuneCommand) -> TrainResult:
    return _run(cmd)


COLLECTED_TAKEOVER_CONTEXT = 0
"""Steps of robot control kept before the first take-over of each collected episode when the app fine-tunes
between sessions (``finetune_collected``). 0: a training window's past never holds the robot's steps before the
take-over, only the person's. With 60 steps (3 s) of the robot's past a round broke a good stack model (auto
0.70 -> 0.00-0.02, results/cpu/continual_v12/); cut at the take-over it raised it to 0.86-0.92 (4 seeds; as much
training on the demos alone: 0.84-0.88), and a weak one from 0.22 to 0.66-0.80 (control 0.62-0.78;
results/cpu/continual_v14/), and a model trained on 6 demos from 0.26 to 0.96 (control 0.48-0.58;
results/cpu/continual_v15/)."""


COLLECTED_CHECK_SEED = DEV_SEED_START
"""First scene of the rollout check that follows fine-tuning between sessions (``finetune_collected``): the dev
scenes of ``train.select``."""


def _keeps_new(success_before: float, success_after: float) -> bool:
    """The rollout check's rule: the fine-tuned model is used if it solves more scenes, or as many when that is
    at least one. When neither solves any, the check cannot tell them apart and the old model stays: on round-nut
    assembly, where both solve none alone, a round's model was worse with the person in the loop (assistive 0.50
    against 0.77 before; results/cpu/continual_v15/)."""
    return success_after > success_before or success_after == success_before > 0


def rollout_check(
    before: Path, after: Path, tasks: Sequence[str], episodes: int, t_execute: int = spec.T_EXECUTE
) -> dict[str, Any]:
    """Autonomous success of two checkpoints on the same ``episodes`` dev scenes of each task, and which to keep.

    The new model (``after``) is kept if it solves more scenes than ``before``, or as many and at least one
    (``_keeps_new``): the held-out forecast error that picks ``best`` within a run does not tell how the robot
    does in closed loop (stack: a start model picked at its lowest validation error solved 0.22 of 50 scenes,
    its last weights 0.70; a round of fine-tuning on assisted episodes took that 0.70 model to 0.00-0.02;
    results/cpu/continual_v12/). This is robomimic's rule: select by rollouts.
    """
    if episodes < 1:
        raise ConfigError(f"the rollout check needs at least 1 episode per task, got {episodes}")
    seeds = range(COLLECTED_CHECK_SEED, COLLECTED_CHECK_SEED + episodes)

    def success(ckpt: Path) -> float:
        results = dev_success(ckpt, tasks, seeds, t_execute)
        return sum(r.success for r in results) / len(results)

    b, a = success(before), success(after)
    return {
        "tasks": list(tasks), "seeds": [seeds[0], seeds[-1]], "t_execute": t_execute, "before": str(before),
        "after": str(after),
        "success_before": b, "success_after": a, "kept": str(after if _keeps_new(b, a) else before),
    }  # fmt: skip


def finetune_collected(
    checkpoint: Path,
    collected: Path,
    minutes: float,
    out: Path | None = None,
    seed: int = 0,
    check_episodes: int = 10,
    t_execute: int = spec.T_EXECUTE,
) -> Path:
    """Continual learning between app sessions: fine-tune ``checkpoint`` on the person's corrections in ``collected``.

    Each assisted episode is cut at its first take-over (``COLLECTED_TAKEOVER_CONTEXT``), episodes without one
    are dropped, and only the person's steps are learned (robot steps weigh 0): each correction becomes a
    demonstration that starts where the person took over. Learned whole with default weights, the same episodes
    taught the model the corrections' late times and collapsed it (stack: 0.60 -> 0.05;
    results/cpu/continual_v8/); what the cut at the take-over gives is measured under
    ``COLLECTED_TAKEOVER_CONTEXT``. The rollout check at the end stays as a guard.
    The model's own training data join in where those files exist here (so it does not forget them). The run
    uses the checkpoint's preset and ``minutes`` of training; it returns the new checkpoint (``<out>/last``, the
    final weights, on which rounds 12-14 were measured; a training run's validation-picked ``best/`` was 3x worse
    in closed loop than its final weights, results/cpu/continual_v12/; ``out`` defaults to
    ``<collected>_finetuned_<time>`` beside the store), or ``checkpoint`` itself when the collected episodes hold
    no take-over to learn from. ``seed``: the training seed (batches, dropout).

    Then both models drive ``check_episodes`` dev scenes of each collected task alone (``rollout_check``; 0
    skips it; ``t_execute``: actions per forecast, as the app runs), and the new one is returned only if it
    solves more, or as many and at least one (``_keeps_new``); the check is written to
    ``<out>/rollout_check.json``. Tasks without a simulator (synthetic data) are not checked.
    """
    import json
    import time

    from assistive_teleop.data.store import EpisodeStore
    from assistive_teleop.sim import TASK_NAMES

    try:
        meta = json.loads((checkpoint / "config.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CheckpointError(
            f"cannot read {checkpoint / 'config.json'} ({e}); pass the checkpoint directory the app ran with"
        ) from e
    training = meta.get("training", {}) if isinstance(meta, dict) else {}
    preset = str(training.get("preset", "")).removesuffix("-finetune")
    if preset not in ("cpu", "paper"):
        raise ConfigError(
            f"{checkpoint} was trained with preset {preset!r}; fine-tuning continues a 'cpu' or 'paper' model only"
        )
    with EpisodeStore.open(collected) as store:
        summary = store.summary()  # from the store's index: no arrays are read
    corrected = summary["intervention_steps"]
    tasks = [t for t in summary["per_task"] if t in TASK_NAMES]  # the ones with a simulator to check on
    if corrected == 0:
        print(f"no take-over in {collected}: nothing to learn, {checkpoint} stays the model", flush=True)
        return checkpoint
    data = [collected]
    for d in training.get("data", []):
        p = Path(d.get("path", ""))
        if p.is_file() and p.resolve() != collected.resolve():
            data.append(p)
    if out is None:
        out = collected.with_name(f"{collected.stem}_finetuned_{time.strftime('%Y%m%d-%H%M%S')}")
    print(
        f"fine-tuning {checkpoint} on the {corrected} steps the person drove in {collected}"
        f"{''.join(', ' + str(p) for p in data[1:])} for {minutes} min -> {out}",
        flush=True,
    )
    cmd = FinetuneCommand(
        init=checkpoint, data=tuple(data), out=out, preset=preset,  # type: ignore[arg-type]
        time_budget_min=minutes, warmup_steps=0, takeover_context=COLLECTED_TAKEOVER_CONTEXT, robot_weight=0.0,
        seed=seed,
    )  # fmt: skip
    run_finetune(cmd)
    new = out / "last"
    if check_episodes <= 0 or not tasks:
        return new
    print(f"rollout check: both models drive {check_episodes} dev scenes of {', '.join(tasks)} alone", flush=True)
    check = rollout_check(checkpoint, new, tasks, check_episodes, t_execute)
    (out / "rollout_check.json").write_text(json.dumps(check, indent=1) + "\n")
    b, a = check["success_before"], check["success_after"]
    if not _keeps_new(b, a):
        why = (
            "neither model solves a dev scene alone, so the check cannot tell them apart"
            if a == b == 0
            else f"the fine-tuned model solves {a:.0%} against {b:.0%} before"
        )
        print(f"{why}: keeping {checkpoint} ({new} stays on disk; pass it as --checkpoint to use it anyway)")
        return checkpoint
    print(f"the fine-tuned model solves {a:.0%} against {b:.0%} before: using {new}", flush=True)
    return new
