"""Choosing a training run's checkpoint by closed-loop rollouts on dev scenes (robomimic's rule), not by the
held-out forecast error.

Within one fine-tuning run, success alone swings from 0.00 to 0.28 between checkpoints 200 steps apart while the
validation error that picks ``best/`` stays within a few millimetres and does not follow it (stack: the kept
step-700 model solved 0.00 of Table 1's scenes, the step-900 one 0.28; results/cpu/checkpoint_choice/). So::

    assistive-teleop finetune ... --out RUN --keep-every 100
    assistive-teleop select --run RUN --tasks stack --episodes 20

drives every candidate, ``RUN/steps/step_*``, ``RUN/best`` and ``RUN/last``, alone on the same dev scenes
(seeds 3_000_000-, disjoint from demonstrations and from every evaluation's), and makes the one that solves most
``RUN/best``. The checkpoint the validation error picked moves to ``RUN/best_by_valid/``. It stays ``best/`` if it
solves as many as any other, so also when no candidate solves a dev scene (the rollouts cannot tell them apart
then); among other ties the earliest step wins. Every candidate's
success is written to ``RUN/selection.json``. The chosen checkpoint records the selection's scenes, and
``eval`` refuses to test on them. Light to import (no torch) for the CLI.
"""

from __future__ import annotations

import json
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from assistive_teleop import spec
from assistive_teleop.errors import CheckpointError, ConfigError

if TYPE_CHECKING:
    from assistive_teleop.eval.harness import EpisodeResult

__all__ = ["DEV_SEED_START", "SelectCommand", "candidates", "dev_success", "select_checkpoint"]

DEV_SEED_START = 3_000_000
"""First dev scene: disjoint from the demonstrations' and collections' seeds (0-) and from every evaluation's
(1_000_000-, 1_100_000-, 2_000_000-)."""


@dataclass(frozen=True)
class SelectCommand:
    """Choose a training run's checkpoint by autonomous success on dev scenes; it becomes RUN/best."""

    run: Path
    """The training run's directory (train/finetune --out), with its steps/ (--keep-every N), best/ and last/."""
    tasks: tuple[str, ...] = ()
    """Tasks to roll out on (default: the tasks of the run's training data that have a simulator)."""
    episodes: int = 20
    """Dev scenes per task, each candidate on the same ones."""
    seed_start: int = DEV_SEED_START
    """First dev scene seed."""
    t_execute: int = spec.T_EXECUTE
    """Actions executed per forecast (the paper: T_e = 10), as the evaluation runs them."""
    workers: int = 1
    """Processes for the rollouts (one simulator each)."""


@dataclass(frozen=True)
class Candidate:
    path: Path
    step: int


def _training(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads((path / "config.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CheckpointError(f"cannot read {path / 'config.json'} ({e}); is {path} a checkpoint?") from e
    training = meta.get("training") if isinstance(meta, dict) else None
    if not isinstance(training, dict) or not isinstance(training.get("steps"), int):
        raise CheckpointError(f"{path / 'config.json'} has no training record with its step count")
    return training


def _validation_pick(run: Path) -> Path:
    """The checkpoint the held-out forecast error picked: best/, or best_by_valid/ once a selection moved it."""
    moved = run / "best_by_valid"
    return moved if (moved / "config.json").is_file() else run / "best"


def candidates(run: Path) -> list[Candidate]:
    """The run's checkpoints in step order, one per step: steps/step_*, the validation pick and last/."""
    found: dict[int, Path] = {}
    kept = sorted((run / "steps").glob("step_*")) if (run / "steps").is_dir() else []
    for path in [*kept, _validation_pick(run), run / "last"]:
        if (path / "config.json").is_file():
            found.setdefault(_training(path)["steps"], path)
    if not found:
        raise CheckpointError(
            f"no checkpoint under {run}: expected {run}/best, {run}/last or {run}/steps/step_* (train --keep-every N)"
        )
    return [Candidate(p, s) for s, p in sorted(found.items())]


def dev_success(
    checkpoint: Path, tasks: Sequence[str], seeds: Sequence[int], t_execute: int = spec.T_EXECUTE, workers: int = 1
) -> list[EpisodeResult]:
    """``checkpoint`` driving alone on each of ``seeds`` of each task: one result per episode."""
    from assistive_teleop.eval.harness import Job, run_jobs

    jobs = [Job(t, "auto_pretrained", s, str(checkpoint), t_execute=t_execute) for t in tasks for s in seeds]
    return list(run_jobs(jobs, workers=workers, progress=False))


def _run_tasks(run: Path, tasks: Sequence[str]) -> list[str]:
    from assistive_teleop.sim import TASK_NAMES

    if tasks:
        unknown = [t for t in tasks if t not in TASK_NAMES]
        if unknown:
            raise ConfigError(f"unknown task(s) {unknown}; choose from {', '.join(TASK_NAMES)}")
        return list(tasks)
    trained = [t for t in _training(candidates(run)[-1].path).get("data_seeds", {}) if t in TASK_NAMES]
    if not trained:
        raise ConfigError(f"the run {run} trained on no task with a simulator; pass --tasks")
    return trained


def _copy_checkpoint(src: Path, dst: Path, selected_by: dict[str, Any]) -> None:
    """``src``'s weights and config into ``dst`` (replaced whole, never half-written), the selection recorded."""
    from safetensors.torch import load_file

    from assistive_teleop.train.checkpoint import write_dir_atomically

    meta = json.loads((src / "config.json").read_text())
    meta["training"]["selected_by"] = selected_by
    write_dir_atomically(dst, {"model.safetensors": load_file(str(src / "model.safetensors")), "config.json": meta})


def select_checkpoint(cmd: SelectCommand, progress: bool = True) -> dict[str, Any]:
    """Run the selection that the module docstring describes; returns what it writes to ``RUN/selection.json``."""
    from assistive_teleop.eval.harness import seen_among

    run = cmd.run
    if cmd.episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {cmd.episodes}")
    if not run.is_dir():
        raise ConfigError(f"--run {run} is not a directory; pass a train/finetune --out directory")
    cands = candidates(run)
    tasks = _run_tasks(run, cmd.tasks)
    seeds = list(range(cmd.seed_start, cmd.seed_start + cmd.episodes))
    pick = _validation_pick(run)
    for task in tasks:
        overlap = seen_among(pick, task, seeds)
        if overlap:
            raise ConfigError(
                f"the run trained on {len(overlap)} of the dev scenes of {task} (seeds {overlap[0]}..{overlap[-1]}); "
                "choose --seed-start past them"
            )
    rows: list[dict[str, Any]] = []
    for i, c in enumerate(cands):
        results = dev_success(c.path, tasks, seeds, cmd.t_execute, cmd.workers)
        rate = sum(r.success for r in results) / len(results)
        solved = sorted(f"{r.task}/{r.seed}" for r in results if r.success)
        rows.append({"step": c.step, "path": str(c.path), "success_rate": rate, "solved": solved})
        if progress:
            print(f"[{i + 1}/{len(cands)}] step {c.step} ({c.path.name}): {rate:.2f} alone on dev scenes", flush=True)
    top = max(r["success_rate"] for r in rows)
    valid_step = _training(pick)["steps"] if (pick / "config.json").is_file() else None
    # The validation pick if it solves as many as any (also when none solves one), else the earliest of the best.
    best_rows = [r for r in rows if r["success_rate"] == top]
    chosen = next((r for r in best_rows if r["step"] == valid_step), best_rows[0])
    summary: dict[str, Any] = {
        "run": str(run),
        "tasks": tasks,
        "seeds": [seeds[0], seeds[-1]],
        "t_execute": cmd.t_execute,
        "candidates": rows,
        "validation_pick_step": valid_step,
        "chosen_step": chosen["step"],
        "changed": chosen["step"] != valid_step,
        "command": shlex.join(["assistive-teleop", *sys.argv[1:]]),
    }
    if summary["changed"]:
        if pick == run / "best" and (pick / "config.json").is_file():
            _copy_checkpoint(pick, run / "best_by_valid", {"rule": "validation error"})
        record = {"rule": "rollouts", "tasks": tasks, "seeds": summary["seeds"], "success_rate": top}
        _copy_checkpoint(Path(chosen["path"]), run / "best", record | {"step": chosen["step"]})
    elif pick != run / "best":  # an earlier selection replaced best/: the validation pick is back
        _copy_checkpoint(pick, run / "best", {"rule": "validation error"})
    (run / "selection.json").write_text(json.dumps(summary, indent=1) + "\n")
    if progress:
        if summary["changed"]:
            print(f"step {chosen['step']} solves {top:.2f} of the dev scenes: it is now {run / 'best'}")
        elif top == 0:
            print(f"no candidate solves a dev scene alone: {run / 'best'} (the validation pick) stays")
        else:
            print(f"the validation pick (step {valid_step}) solves the most, {top:.2f}: {run / 'best'} stays")
    return summary
