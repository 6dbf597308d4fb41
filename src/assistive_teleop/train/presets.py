"""Named training presets as typed objects: ``paper`` (the paper's numbers, for a GPU) and ``cpu`` (2 cores)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

from assistive_teleop.data.windows import StepWeights
from assistive_teleop.errors import ConfigError
from assistive_teleop.model.config import ModelConfig
from assistive_teleop.model.loss import LossConfig

__all__ = ["CPU", "PAPER", "PRESETS", "TINY", "Schedule", "TrainPreset", "finetune_preset", "get_preset"]


@dataclass(frozen=True)
class Schedule:
    """Learning rate ``lr_start`` decaying linearly to ``lr_end`` over ``decay_steps`` (then held).

    ``warmup_steps`` ramp the rate up linearly from ``lr_start / warmup_steps`` first. Fine-tuning needs it: a
    fresh AdamW state makes its first updates about ``lr`` per weight whatever the gradient, which knocked a
    trained stack model from 39.0 to 41.1 mm held-out error within 100 steps (results/cpu/continual/).

    ``follow_budget``: under a time budget the decay runs over the budget instead of ``decay_steps``, so the
    rate reaches ``lr_end`` when the time is up, however many steps that is. A run stopped by its budget
    otherwise ends wherever the step schedule happens to be (the cpu preset's 12 minutes are ~1300 of its
    5000 decay steps) and never anneals.
    """

    lr_start: float
    lr_end: float
    decay_steps: int
    warmup_steps: int = 0
    follow_budget: bool = False

    def lr(self, step: int, budget_used: float | None = None) -> float:
        """The rate at ``step``; ``budget_used`` (0..1, the fraction of the time budget spent) drives the decay
        instead when ``follow_budget`` is set."""
        if self.follow_budget and budget_used is not None:
            frac = min(max(budget_used, 0.0), 1.0)
        else:
            frac = min(max(step, 0) / max(self.decay_steps, 1), 1.0)
        warm = min((max(step, 0) + 1) / self.warmup_steps, 1.0) if self.warmup_steps > 0 else 1.0
        return warm * (self.lr_start + frac * (self.lr_end - self.lr_start))


@dataclass(frozen=True)
class TrainPreset:
    """Everything a training run needs besides its data: model shape, windows, optimisation, bookkeeping.

    ``rollout_past`` and ``rollout_future`` are the forecaster's T_p and T_f for this preset; their sum must fit
    in the model's ``block_size`` (the index embedding).
    """

    name: str
    model: ModelConfig
    past_range: tuple[int, int]  # T_p ~ U(min, max)
    rollout_past: int  # T_p at rollout
    rollout_future: int  # T_f at rollout
    batch_size: int
    schedule: Schedule
    loss: LossConfig = field(default_factory=LossConfig)
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    max_steps: int = 100_000
    eval_every: int = 100  # steps between validations (and best-checkpoint updates)
    checkpoint_every: int = 200  # steps between resumable checkpoints
    eval_windows: int = 256  # fixed held-out windows per validation
    patience: int = 10  # validations without improvement before early stopping; 0 disables
    # What "best" means: the held-out end-effector displacement error of the forecast (metres). With 35-50
    # demonstrations the BCE terms of the loss start rising (over-confident gripper timing) long before the
    # forecast stops improving, so selecting on the total loss stops far too early (measured on stack: best
    # total loss at step 200 with 67 mm error, 55 mm at step 400).
    select_metric: str = "ee_ade"
    bf16: bool = True  # bf16 autocast where the CPU supports it
    # Per-step loss weights by who controlled (assisted episodes); demonstrations all weigh 1.
    step_weights: StepWeights = field(default_factory=StepWeights)
    # Where training windows start (data.windows.WindowSampler): "start" uniformly, or "forecast" as a rollout.
    window_anchor: Literal["start", "forecast"] = "start"
    # Steps of waiting drawn in 0 .. pad_start before each training window's episode (WindowSampler).
    pad_start: int = 0
    # Metres of drift put into half of the training windows' pasts, built up over 1 .. drift_ramp steps
    # (WindowSampler; 0: off).
    drift_past: float = 0.0
    drift_ramp: int = 10

    def __post_init__(self) -> None:
        metrics = ("ee_ade", "ee_ade_near", "loss", "ee", "target", "objects", "gripper", "cmd")
        if self.select_metric not in metrics:
            raise ConfigError(f"preset {self.name!r}: select_metric {self.select_metric!r} is not one of {metrics}")
        lo, hi = self.past_range
        if not 1 <= lo <= hi < self.model.block_size:
            raise ConfigError(f"preset {self.name!r}: past_range {self.past_range} must lie in [1, block_size)")
        if self.rollout_past < 1 or self.rollout_future < 1:
            raise ConfigError(f"preset {self.name!r}: rollout T_p and T_f must be >= 1")
        if self.rollout_past + self.rollout_future > self.model.block_size:
            raise ConfigError(
                f"preset {self.name!r}: rollout T_p + T_f = {self.rollout_past + self.rollout_future} exceeds "
                f"block_size {self.model.block_size} (the index embedding)"
            )
        if self.batch_size <= 0 or self.max_steps <= 0:
            raise ConfigError(f"preset {self.name!r}: batch_size and max_steps must be positive")
        if self.patience < 0:
            raise ConfigError(f"preset {self.name!r}: patience must be >= 0 (0: never stop early), got {self.patience}")

    @property
    def window(self) -> int:
        return self.model.block_size


PAPER = TrainPreset(
    name="paper",
    model=ModelConfig(n_layer=6, n_head=8, n_embd=256, block_size=400),
    past_range=(1, 350),
    rollout_past=250,
    rollout_future=150,
    batch_size=128,
    schedule=Schedule(lr_start=1e-4, lr_end=5e-5, decay_steps=100_000),
    max_steps=100_000,
    eval_every=500,
    checkpoint_every=1000,
)

CPU = TrainPreset(
    name="cpu",
    model=ModelConfig(n_layer=4, n_head=4, n_embd=128, block_size=200),
    past_range=(1, 150),
    rollout_past=120,
    rollout_future=80,
    batch_size=32,
    # 3x the paper's rates: a smaller model and a few thousand steps instead of days.
    schedule=Schedule(lr_start=3e-4, lr_end=1.5e-4, decay_steps=5_000),
    max_steps=5_000,
    eval_every=100,
    checkpoint_every=200,
    eval_windows=128,
)

# Seconds-long runs for tests and smoke checks; not offered on the command line.
TINY = TrainPreset(
    name="tiny",
    model=ModelConfig(n_layer=2, n_head=2, n_embd=32, block_size=64),
    past_range=(1, 48),
    rollout_past=40,
    rollout_future=24,
    batch_size=8,
    schedule=Schedule(lr_start=1e-3, lr_end=1e-3, decay_steps=1),
    max_steps=200,
    eval_every=10,
    checkpoint_every=10,
    eval_windows=16,
)

PRESETS: dict[str, TrainPreset] = {"paper": PAPER, "cpu": CPU}

PresetName = Literal["cpu", "paper"]


def get_preset(name: str) -> TrainPreset:
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
    return PRESETS[name]


def finetune_preset(preset: TrainPreset, lr: float | None = None, warmup_steps: int = 0) -> TrainPreset:
    """The fine-tuning variant of a preset: the paper's constant 5e-5 (scaled like the preset's pretraining lr),
    or ``lr``; optionally warmed up over ``warmup_steps``."""
    if lr is None:
        lr = 5e-5 * preset.schedule.lr_start / 1e-4
    if lr <= 0 or warmup_steps < 0:
        raise ConfigError(f"fine-tuning needs lr > 0 and warmup_steps >= 0, got {lr}, {warmup_steps}")
    schedule = Schedule(lr_start=lr, lr_end=lr, decay_steps=1, warmup_steps=warmup_steps)
    return replace(preset, name=f"{preset.name}-finetune", schedule=schedule)
