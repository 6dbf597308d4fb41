"""The ``eval`` subcommand: Table 1 on held-out scenes (typed config + one library call)."""

from __future__ import annotations

import shlex
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from assistive_teleop import spec
from assistive_teleop.errors import ConfigError

__all__ = ["EvalCommand", "run_eval"]


@dataclass(frozen=True)
class EvalCommand:
    """Evaluate modes on unseen scenes and write results.json, results.csv, table.md and success.png to OUT."""

    checkpoint: Path | None = None
    """Pretrained + fine-tuned checkpoint(s): a checkpoint, or a directory with one per task (DIR/<task>/)."""
    scratch_checkpoint: Path | None = None
    """Checkpoint(s) trained without pretraining (mode auto_scratch), laid out like --checkpoint."""
    tasks: tuple[str, ...] = ("stack",)
    episodes: int = 50
    """Scenes per task (the paper: 50, and 57 for itch_scratch)."""
    seed_start: int = 1_000_000
    """First held-out scene seed; task scenes use seeds seed_start .. seed_start + episodes - 1."""
    modes: tuple[str, ...] = ("manual", "auto_scratch", "auto_pretrained", "assistive")
    workers: int = 2
    out: Path = Path("results/eval")
    allow_seed_overlap: bool = False
    """Evaluate even on scenes the checkpoint trained on (for the paper's training-scene check only)."""
    t_execute: int = spec.T_EXECUTE
    """Actions executed per forecast before the next forward pass (the paper: T_e = 10)."""
    through_event: int | None = None
    """Steps: once T_e actions have run, keep executing the forecast through its first gripper change if that
    lies within its first N steps (forecast.rollout.ForecastController; beyond the paper). None: the paper's loop."""
    gripper_check: float | None = None
    """Metres: execute a forecast's gripper change only where the scene is within this of what the forecast
    expected (forecast.rollout.ForecastController; beyond the paper). None: the paper's loop."""
    ask_threshold: float = 0.149
    """Mode assistive_ask: metres of forecast spread above which the robot asks for help (teleop.help.AskForHelp);
    the default is the 95th percentile of the ask score on stack training seeds (results/uncertainty/README.md)."""
    operator: tuple[str, ...] = ()
    """FIELD=VALUE overrides of the simulated operator's config (teleop.operator.OperatorConfig) in the assistive
    modes, e.g. --operator deadline_factor_helped=0 for the operator before session 32. results.json records the
    whole config used."""


def _episodes_for(task: str, n: int) -> int:
    return 57 if task == "itch_scratch" and n == 50 else n


def run_eval(cmd: EvalCommand) -> dict[str, Any]:
    from assistive_teleop.eval.harness import (
        MODES,
        SIMULATOR_ERROR,
        Job,
        checkpoint_for,
        run_jobs,
        seen_among,
        untrained_task_warning,
    )
    from assistive_teleop.eval.report import write_report
    from assistive_teleop.teleop.operator import OperatorConfig

    unknown = set(cmd.modes) - set(MODES)
    if unknown:
        raise ConfigError(f"unknown mode(s) {sorted(unknown)}; choose from {', '.join(MODES)}")
    if cmd.operator and not any(m.startswith("assistive") for m in cmd.modes):
        raise ConfigError("--operator configures the simulated person of the assistive modes; none is in --modes")
    operator = OperatorConfig().with_overrides(cmd.operator)
    jobs: list[Job] = []
    warned: set[tuple[str, Path]] = set()
    ckpts: dict[str, dict[str, str]] = {}
    for task in cmd.tasks:
        n = _episodes_for(task, cmd.episodes)
        seeds = range(cmd.seed_start, cmd.seed_start + n)
        for mode in cmd.modes:
            root = cmd.scratch_checkpoint if mode == "auto_scratch" else cmd.checkpoint
            path: Path | None = None
            if mode != "manual":
                if root is None:
                    flag = "--scratch-checkpoint" if mode == "auto_scratch" else "--checkpoint"
                    raise ConfigError(f"mode {mode} needs {flag}; drop the mode with --modes or pass the checkpoint")
                path = checkpoint_for(root, task)
                overlap = seen_among(path, task, seeds)
                if overlap and not cmd.allow_seed_overlap:
                    raise ConfigError(
                        f"checkpoint {path} trained (or was chosen) on {len(overlap)} of the evaluation scenes of "
                        f"{task} (seeds {overlap[0]}..{overlap[-1]}); choose --seed-start past them"
                    )
                warning = None if (task, path) in warned else untrained_task_warning(path, task)
                if warning:
                    warned.add((task, path))
                    flag = "--scratch-checkpoint" if mode == "auto_scratch" else "--checkpoint"
                    hint = f"pass {flag} the {task} checkpoint, or a directory with one per task"
                    print(f"{warning} ({hint})", file=sys.stderr)
                ckpts.setdefault(task, {})[mode] = str(path)
            ask = cmd.ask_threshold if mode == "assistive_ask" else None
            ckpt = None if path is None else str(path)
            job = Job(task, mode, 0, ckpt, ask, cmd.gripper_check, cmd.t_execute, cmd.through_event, operator)  # type: ignore[arg-type]
            jobs += [replace(job, seed=s) for s in seeds]
    t0 = time.time()
    results = list(run_jobs(jobs, workers=cmd.workers))
    meta = {
        "checkpoint": str(cmd.checkpoint) if cmd.checkpoint else None,
        "scratch_checkpoint": str(cmd.scratch_checkpoint) if cmd.scratch_checkpoint else None,
        "checkpoints": ckpts,
        "seeds": [cmd.seed_start, cmd.seed_start + max(_episodes_for(t, cmd.episodes) for t in cmd.tasks) - 1],
        "command": shlex.join(["assistive-teleop", *sys.argv[1:]]),
        "operator": asdict(operator) if any(m.startswith("assistive") for m in cmd.modes) else None,
        "wall_time_s": round(time.time() - t0, 1),
    }
    summary = write_report(results, cmd.out, meta)
    print((cmd.out / "table.md").read_text())
    broken = [r for r in results if r.reasons.startswith(SIMULATOR_ERROR)]
    if broken:
        print(
            f"warning: the simulator failed in {len(broken)} episode(s), counted as failures "
            f"(episodes.csv, column reasons): " + ", ".join(f"{r.task}/{r.mode}/{r.seed}" for r in broken[:10])
        )
    return summary
