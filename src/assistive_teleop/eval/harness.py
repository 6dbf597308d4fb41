"""The Table-1 harness: run every (task, mode, seed) episode on held-out scenes, in parallel, and report.

Modes (paper Table 1):
- ``manual``: the scripted expert alone (manual tele-op); manual time is the whole episode.
- ``auto_scratch``: the forecaster trained without pretraining drives alone; manual time 0.
- ``auto_pretrained``: the fine-tuned pretrained forecaster drives alone; manual time 0.
- ``assistive``: the pretrained forecaster drives, the simulated operator intervenes; manual time is the
  intervention time.
- ``assistive_ask`` (beyond the paper): as ``assistive``, and the robot also asks for help when its forecast's
  spread exceeds ``Job.ask_threshold`` (``teleop.help.AskForHelp``); the operator answers by taking over.

Evaluation knows nothing about training: it reads checkpoints through ``forecast.Forecaster`` only.
"""

from __future__ import annotations

import functools
import json
import multiprocessing as mp
import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from assistive_teleop import spec
from assistive_teleop.errors import CheckpointError, ConfigError, SimulationError
from assistive_teleop.train.checkpoint import checkpoint_dir, checkpoint_for

if TYPE_CHECKING:
    from assistive_teleop.teleop.operator import OperatorConfig

__all__ = [
    "MODES",
    "EpisodeResult",
    "Job",
    "checkpoint_for",
    "eval_operator",
    "run_jobs",
    "seen_among",
    "training_seeds",
    "untrained_task_warning",
]

Mode = Literal["manual", "auto_scratch", "auto_pretrained", "assistive", "assistive_ask"]
MODES: tuple[Mode, ...] = ("manual", "auto_scratch", "auto_pretrained", "assistive", "assistive_ask")


@dataclass(frozen=True)
class Job:
    task: str
    mode: Mode
    seed: int
    checkpoint: str | None  # None for manual
    ask_threshold: float | None = None  # m, mode assistive_ask only
    gripper_check: float | None = None  # m, ForecastController's gripper check (None: the paper's loop)
    t_execute: int = spec.T_EXECUTE  # actions executed per forecast
    through_event: int | None = None  # ForecastController's through_event (None: the paper's loop)
    operator: OperatorConfig | None = None  # the simulated operator's config in assistive modes (None: defaults)


@dataclass(frozen=True)
class EpisodeResult:
    task: str
    mode: str
    seed: int
    success: bool
    steps: int
    manual_time_s: float
    interventions: int
    forward_passes: int
    reasons: str = ""
    help_requests: int = 0


def training_seeds(checkpoint: Path) -> dict[str, set[int]]:
    """Per task, the scene seeds of the episodes a checkpoint (and the checkpoints it started from) saw: those
    it trained on, and the dev scenes it was chosen on (``train.select``)."""
    out: dict[str, set[int]] = {}
    seen: set[Path] = set()
    path: Path | None = checkpoint
    while path is not None and path.resolve() not in seen:
        seen.add(path.resolve())
        try:
            meta = json.loads((path / "config.json").read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise CheckpointError(f"cannot read {path / 'config.json'}: {e}") from e
        training = meta.get("training", {})
        for task, seeds in training.get("data_seeds", {}).items():
            out.setdefault(task, set()).update(int(s) for s in seeds)
        selected = training.get("selected_by", {})
        if "seeds" in selected:
            try:
                first, last = (int(s) for s in selected["seeds"])
            except (TypeError, ValueError) as e:
                raise CheckpointError(
                    f"{path / 'config.json'}: training.selected_by.seeds should be [first, last], got "
                    f"{selected['seeds']!r}; run `assistive-teleop select` on its run again"
                ) from e
            for task in selected.get("tasks", []):
                out.setdefault(task, set()).update(range(first, last + 1))
        init = training.get("init")
        path = Path(init) if init else None
        if path is not None and not (path / "config.json").is_file():
            path = None
    return out


def untrained_task_warning(checkpoint: Path, task: str) -> str | None:
    """A warning when ``checkpoint`` (a checkpoint or a run directory, and the checkpoints it started from) never
    trained on ``task``, else None: also when its data is not recorded or cannot be read (loading the checkpoint
    is what says what is wrong with it)."""
    try:
        trained_on = training_seeds(checkpoint_dir(checkpoint))
    except CheckpointError:
        return None
    if not trained_on or task in trained_on:
        return None
    return (
        f"warning: checkpoint {checkpoint} was trained on {', '.join(sorted(trained_on))}, not on {task}: its {task} "
        f"episodes measure transfer, not a {task} model"
    )


def seen_among(checkpoint: Path, task: str, seeds: Iterable[int]) -> list[int]:
    """The scenes of ``task`` among ``seeds`` that ``checkpoint`` trained (or was chosen) on, sorted."""
    return sorted(training_seeds(checkpoint).get(task, set()).intersection(seeds))


# ---- workers ---------------------------------------------------------------------------------------------------


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)


# Per worker process, each task's simulator and each checkpoint's forecaster are built once and reused.
@functools.lru_cache(maxsize=16)
def _task(name: str) -> Any:
    from assistive_teleop.sim import make_task

    return make_task(name, seed=0)


@functools.lru_cache(maxsize=16)
def _forecaster(path: str, uncertainty: bool = False) -> Any:
    from assistive_teleop.forecast import Forecaster

    return Forecaster.load(path, uncertainty=uncertainty)


def eval_operator(task: Any, task_name: str, seed: int, config: OperatorConfig | None = None) -> Any:
    """The simulated operator of evaluation scene ``seed``; its expert's style comes from a seed stream
    (10_000_000 + seed) disjoint from the expert demonstrations'. ``config``: None for the defaults."""
    from assistive_teleop.experts import make_expert
    from assistive_teleop.teleop.operator import OperatorConfig, SimulatedOperator

    return SimulatedOperator(task, make_expert(task_name, 10_000_000 + seed), config or OperatorConfig())


SIMULATOR_ERROR = "simulator error"  # the reasons of an episode the simulator ended (counted as a failure)


def run_job(job: Job) -> EpisodeResult:
    """Run one evaluation episode. If the simulator fails during it (NaNs, an unstable state), the episode
    counts as failed with that reason and the worker's simulator is rebuilt: one unstable scene must not
    end a run of hundreds and lose the rest."""
    try:
        return _run_episode(job)
    except SimulationError as e:
        _task.cache_clear()
        return EpisodeResult(job.task, job.mode, job.seed, False, 0, 0.0, 0, 0, f"{SIMULATOR_ERROR}: {e}")


def _run_episode(job: Job) -> EpisodeResult:
    from assistive_teleop.experts import make_expert, run_expert_episode
    from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
    from assistive_teleop.teleop.operator import run_assisted

    task = _task(job.task)
    if job.mode == "manual":
        ep = run_expert_episode(task, make_expert(job.task, job.seed), job.seed)
        return EpisodeResult(job.task, job.mode, job.seed, ep.success, len(ep), len(ep) / 20.0, 0, 0)
    if job.checkpoint is None:
        raise ConfigError(f"mode {job.mode} needs a checkpoint")
    asking = job.mode == "assistive_ask"
    if asking and job.ask_threshold is None:
        raise ConfigError("mode assistive_ask needs Job.ask_threshold (metres of forecast spread)")
    forecaster = _forecaster(job.checkpoint, uncertainty=asking)
    controller = ForecastController(forecaster, job.t_execute, job.gripper_check, job.through_event)
    if job.mode in ("auto_scratch", "auto_pretrained"):
        r = run_autonomous(task, controller, job.seed)
        return EpisodeResult(job.task, job.mode, job.seed, r.success, r.steps, 0.0, 0, r.forward_passes)
    operator = eval_operator(task, job.task, job.seed, job.operator)
    if asking:
        from assistive_teleop.teleop.help import AskForHelp

        assert job.ask_threshold is not None
        operator.ask_for_help = AskForHelp(job.ask_threshold)
    a = run_assisted(task, controller, operator, job.seed)
    return EpisodeResult(
        job.task,
        job.mode,
        job.seed,
        a.success,
        a.steps,
        a.manual_time_s,
        a.interventions,
        controller.forward_passes,
        "; ".join(a.reasons),
        a.help_requests,
    )


def run_jobs(jobs: Sequence[Job], workers: int = 1, progress: bool = True) -> Iterable[EpisodeResult]:
    """Run ``jobs`` on ``workers`` processes (one simulator per process), yielding results as they finish."""
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), desc="eval", unit="ep", disable=not progress)
    if workers <= 1:
        _init_worker()
        for job in jobs:
            res = run_job(job)
            bar.update(1)
            bar.set_postfix_str(f"{job.task}/{job.mode}")
            yield res
    else:
        ctx = mp.get_context("forkserver" if os.name == "posix" else "spawn")
        with ctx.Pool(workers, initializer=_init_worker, maxtasksperchild=None) as pool:
            for res in pool.imap_unordered(run_job, jobs, chunksize=1):
                bar.update(1)
                bar.set_postfix_str(f"{res.task}/{res.mode}")
                yield res
    bar.close()


def result_row(r: EpisodeResult) -> dict[str, Any]:
    return asdict(r)
