"""The ``collect`` command: run a task's scripted expert on seeds S..S+N-1 in W processes into an episode store.

Each worker process builds one task environment and runs whole episodes; the parent receives them in seed
order and appends them to the store, so the store's order does not depend on W. Failed episodes are kept
(the store leaves them out of the train and valid masks) or dropped with ``drop_failed``. Re-running with the
same ``out`` skips the seeds already stored, so an interrupted collection resumes where it stopped.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shlex
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from assistive_teleop import spec
from assistive_teleop.errors import ConfigError

__all__ = ["CollectConfig", "collect"]


@dataclass(frozen=True)
class CollectConfig:
    """Collect scripted-expert demonstrations of one task into an episode store."""

    task: str
    """Task name (see ``assistive-teleop tasks``)."""
    episodes: int
    """Number of episodes, on seeds SEED .. SEED+EPISODES-1; with ``drop_failed``, the number stored: seeds go
    on past SEED+EPISODES-1 until that many have succeeded (at most 2 x EPISODES seeds in all)."""
    seed: int
    """First scene seed."""
    out: Path
    """Episode store (HDF5) to write; appended to, and seeds already in it are skipped."""
    robot: str = "Panda"
    """Robot arm (pick_place also supports Sawyer)."""
    workers: int = 1
    """Worker processes, each with its own simulator."""
    summary_json: Path | None = None
    """Where to write the summary (task, robot, episodes, successes, success_rate, mean_steps, ...)."""
    drop_failed: bool = False
    """Do not store failed episodes at all (by default they are stored outside the train/valid masks)."""
    max_steps: int | None = None
    """Cut episodes at this many steps (default: the task's horizon)."""
    progress: bool = True
    """Show a progress bar."""
    slips: float = 0.0
    """m; the expert's hand slips off its path now and then during approach and carry and the expert corrects
    (DART-style recovery data); 0 for none. The slips' steps are stored with action_mode 0 (robot), so that
    ``finetune --robot-weight 0 --stop-at-ignored`` learns the corrections and not the slips. Expert demonstrations
    only, not the operator of assisted ones."""
    assist_checkpoint: Path | None = None
    """Collect *assisted* episodes instead: this forecaster drives and the simulated operator intervenes (per-step
    action_mode 0 robot / 1 human), as a person would in the app; for measuring continual learning. A checkpoint,
    a training run, or a directory with one per task (``checkpoints/cpu``)."""
    nudge_from_here: bool = False
    """With --assist-checkpoint: the simulated operator nudges from where the hand is instead of re-planning
    from the first waypoint (``OperatorConfig.nudge_from_here``)."""
    t_execute: int = spec.T_EXECUTE
    """With --assist-checkpoint: actions the robot executes per forecast (the paper: T_e = 10)."""
    takeover_at: tuple[int, ...] = ()
    """With --assist-checkpoint: DAgger branches instead of a person's interventions. The robot drives each
    episode's first K steps unjudged, then the operator takes over for good and finishes with its expert
    (``OperatorConfig.takeover_at``); K cycles over the seeds (seed SEED+i uses the (i mod n)-th value), so that
    one collection branches off the model's own path early and late. Train on them with ``finetune --robot-weight
    0`` (the model's steps stay as history, out of the loss)."""
    operator: tuple[str, ...] = ()
    """With --assist-checkpoint: FIELD=VALUE overrides of the simulated operator's config
    (``teleop.operator.OperatorConfig``), as ``eval --operator`` takes them."""

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ConfigError(f"episodes must be at least 1, got {self.episodes}")
        if self.workers < 1:
            raise ConfigError(f"workers must be at least 1, got {self.workers}")
        if self.seed < 0:
            raise ConfigError(f"seed must be >= 0 (numpy seeds are non-negative), got {self.seed}")
        if self.nudge_from_here and self.assist_checkpoint is None:
            raise ConfigError("--nudge-from-here sets how the operator of --assist-checkpoint nudges; give both")
        if self.t_execute != spec.T_EXECUTE and self.assist_checkpoint is None:
            raise ConfigError("--t-execute sets how the forecaster of --assist-checkpoint runs; give both")
        if self.takeover_at and self.assist_checkpoint is None:
            raise ConfigError("--takeover-at says when the operator of --assist-checkpoint takes over; give both")
        if self.operator:
            if self.assist_checkpoint is None:
                raise ConfigError("--operator configures the operator of --assist-checkpoint; give both")
            from assistive_teleop.teleop.operator import OperatorConfig, override_fields

            OperatorConfig().with_overrides(self.operator)  # a bad override fails here, before any episode
            for name, flag in (("takeover_at", "--takeover-at K .."), ("nudge_from_here", "--nudge-from-here")):
                if name in override_fields(self.operator):
                    raise ConfigError(f"collect sets the operator's {name} with {flag}, not --operator")
        if any(k < 1 for k in self.takeover_at):
            raise ConfigError(f"--takeover-at steps must be at least 1, got {list(self.takeover_at)}")
        if self.t_execute < 1:
            raise ConfigError(f"t_execute must be at least 1, got {self.t_execute}")
        if self.slips < 0:
            raise ConfigError(f"slips must be >= 0 (metres), got {self.slips}")
        if self.max_steps is not None and self.max_steps < 1:
            raise ConfigError(f"max_steps must be at least 1, got {self.max_steps}")

    def command(self) -> str:
        """The command line that reproduces this collection."""
        args = [
            "assistive-teleop", "collect", "--task", self.task, "--episodes", str(self.episodes),
            "--seed", str(self.seed), "--out", str(self.out), "--robot", self.robot, "--workers", str(self.workers),
        ]  # fmt: skip
        if self.summary_json is not None:
            args += ["--summary-json", str(self.summary_json)]
        if self.drop_failed:
            args.append("--drop-failed")
        if self.max_steps is not None:
            args += ["--max-steps", str(self.max_steps)]
        if self.slips > 0:
            args += ["--slips", str(self.slips)]
        if self.assist_checkpoint is not None:
            args += ["--assist-checkpoint", str(self.assist_checkpoint)]
        if self.nudge_from_here:
            args.append("--nudge-from-here")
        if self.t_execute != spec.T_EXECUTE:
            args += ["--t-execute", str(self.t_execute)]
        if self.takeover_at:
            args += ["--takeover-at", *map(str, self.takeover_at)]
        if self.operator:
            args += ["--operator", *self.operator]
        return shlex.join(args)


# ---- worker side: one task environment per process -----------------------------------------------------------

# The worker process's task, set by the pool initializer: process-local by construction (each worker has its own).
_WORKER: dict[str, Any] = {}


def _init_worker(
    task: str,
    robot: str,
    first_seed: int,
    assist_checkpoint: str | None = None,
    nudge_from_here: bool = False,
    t_execute: int = spec.T_EXECUTE,
    operator: tuple[str, ...] = (),
) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from assistive_teleop.sim import make_task

    _WORKER["task"] = make_task(task, first_seed, robot=robot)
    _WORKER["nudge_from_here"] = nudge_from_here
    _WORKER["t_execute"] = t_execute
    _WORKER["operator"] = operator
    if assist_checkpoint is not None:
        import torch

        from assistive_teleop.forecast import Forecaster

        torch.set_num_threads(1)
        _WORKER["forecaster"] = Forecaster.load(assist_checkpoint)


def _run_seed(args: tuple[int, int | None, float, int]) -> Any:
    from assistive_teleop.experts import make_expert, run_expert_episode

    seed, max_steps, slips, takeover_at = args
    task = _WORKER["task"]
    t0 = time.perf_counter()
    if "forecaster" in _WORKER:
        from assistive_teleop.forecast.rollout import ForecastController
        from assistive_teleop.teleop.operator import OperatorConfig, SimulatedOperator, record_assisted_episode

        config = OperatorConfig(nudge_from_here=_WORKER["nudge_from_here"], takeover_at=takeover_at)
        config = config.with_overrides(_WORKER["operator"])
        operator = SimulatedOperator(task, make_expert(task.name, seed), config)
        controller = ForecastController(_WORKER["forecaster"], t_execute=_WORKER["t_execute"])
        episode = record_assisted_episode(task, controller, operator, seed)
        episode.attrs["t_execute"] = controller.t_execute  # how the robot's steps were produced
        if config.takeover_at:
            episode.attrs["takeover_at"] = config.takeover_at
    else:
        episode = run_expert_episode(task, make_expert(task.name, seed, slips=slips), seed, max_steps=max_steps)
        if slips > 0:
            episode.attrs["expert_slips_m"] = slips
    episode.attrs["wall_seconds"] = round(time.perf_counter() - t0, 3)
    return episode


def _takeover_at(cfg: CollectConfig, seed: int) -> int:
    """The step after which the operator takes over on ``seed`` (0: it judges as a person would)."""
    ks = cfg.takeover_at
    return ks[(seed - cfg.seed) % len(ks)] if ks else 0


def _episodes(cfg: CollectConfig, seeds: list[int]) -> Iterator[Any]:
    """Episodes of ``seeds`` in seed order, computed in ``cfg.workers`` processes (or in this one for W=1)."""
    if not seeds:
        return
    jobs = [(s, cfg.max_steps, cfg.slips, _takeover_at(cfg, s)) for s in seeds]
    ckpt = None
    if cfg.assist_checkpoint is not None:  # a checkpoint, a run, or a directory with one per task
        from assistive_teleop.train.checkpoint import checkpoint_for

        ckpt = str(checkpoint_for(cfg.assist_checkpoint, cfg.task))
    init_args = (cfg.task, cfg.robot, seeds[0], ckpt, cfg.nudge_from_here, cfg.t_execute, cfg.operator)
    if cfg.workers == 1:
        _init_worker(*init_args)
        try:
            yield from map(_run_seed, jobs)
        finally:
            _WORKER.pop("task").close()
            _WORKER.pop("forecaster", None)
        return
    # forkserver: workers start from a clean interpreter (no inherited simulator or locks), cheaper than spawn.
    ctx = mp.get_context("forkserver")
    with ctx.Pool(min(cfg.workers, len(seeds)), _init_worker, init_args) as pool:
        yield from pool.imap(_run_seed, jobs)


# ---- parent side ---------------------------------------------------------------------------------------------


@dataclass
class _Row:
    seed: int
    success: bool
    steps: int
    wall_seconds: float | None


def _max_seeds(cfg: CollectConfig) -> int:
    """How many seeds from ``cfg.seed`` on may be tried: EPISODES, or with ``drop_failed`` up to twice that."""
    return 2 * cfg.episodes if cfg.drop_failed else cfg.episodes


def _wanted(cfg: CollectConfig, seed: int) -> bool:
    """Whether ``seed`` is one of ``cfg``'s."""
    return cfg.seed <= seed < cfg.seed + _max_seeds(cfg)


def _kept(cfg: CollectConfig, rows: dict[int, _Row]) -> int:
    """How many of ``cfg``'s episodes count: all tried, or with ``drop_failed`` the successes (the stored ones)."""
    return sum(r.success for r in rows.values()) if cfg.drop_failed else len(rows)


def _stored_rows(store: Any, cfg: CollectConfig) -> dict[int, _Row]:
    """The seeds of ``cfg``'s range already in the store (for resuming); refuses a store of another task."""
    rows: dict[int, _Row] = {}
    for name in store.names():
        ep = store.read(name)
        if (ep.task, ep.robot) != (cfg.task, cfg.robot):
            raise ConfigError(
                f"{cfg.out} already holds {ep.task}/{ep.robot} episodes ({name}); collect {cfg.task}/{cfg.robot} "
                "into another --out"
            )
        if _wanted(cfg, ep.seed):
            rows[ep.seed] = _Row(ep.seed, ep.success, len(ep), ep.attrs.get("wall_seconds"))
    return rows


def _summary(cfg: CollectConfig, rows: list[_Row], dropped: int, resumed: int, last_seed: int) -> dict[str, Any]:
    n = len(rows)
    successes = sum(r.success for r in rows)
    walls = [r.wall_seconds for r in rows if r.wall_seconds is not None]
    from assistive_teleop.sim import CONTROL_FREQ

    return {
        "task": cfg.task,
        "robot": cfg.robot,
        "episodes": n,
        "successes": successes,
        "success_rate": successes / n,
        "mean_steps": sum(r.steps for r in rows) / n,
        "mean_seconds": sum(r.steps for r in rows) / n / CONTROL_FREQ,  # demonstration time at 20 Hz
        "mean_wall_seconds": sum(walls) / len(walls) if walls else None,  # compute time per episode
        "seeds": [cfg.seed, last_seed],
        "failed_seeds": [r.seed for r in rows if not r.success],
        "dropped": dropped,
        "resumed": resumed,
        "store": str(cfg.out),
        "workers": cfg.workers,
        "command": cfg.command(),
    }


def collect(cfg: CollectConfig) -> dict[str, Any]:
    """Run the collection ``cfg`` describes; returns (and writes to ``cfg.summary_json``) its summary."""
    from tqdm import tqdm

    from assistive_teleop.data.store import EpisodeStore
    from assistive_teleop.experts import make_expert
    from assistive_teleop.sim import task_class

    cls = task_class(cfg.task)  # unknown task or robot: fail before any process starts
    if cfg.robot not in cls.robots_supported:
        raise ConfigError(f"task {cfg.task!r} supports robots {cls.robots_supported}, not {cfg.robot!r}")
    make_expert(cfg.task, 0)
    cfg.out.parent.mkdir(parents=True, exist_ok=True)
    env_args = None if cfg.out.exists() else _env_args(cfg)
    with EpisodeStore.open(cfg.out, mode="a", env_args=env_args) as store:
        done = _stored_rows(store, cfg)
        rows = dict(done)
        dropped, next_seed = 0, cfg.seed
        bar = tqdm(
            total=cfg.episodes, initial=len(done), desc=f"collect {cfg.task}/{cfg.robot}", disable=not cfg.progress
        )
        with bar:
            # Without drop_failed one round does it; with it, each round tries as many new seeds as episodes are
            # still missing (failed seeds of an earlier run are not stored, so they are tried again, in vain).
            while (missing := cfg.episodes - _kept(cfg, rows)) > 0:
                todo: list[int] = []
                while len(todo) < missing and next_seed < cfg.seed + _max_seeds(cfg):
                    if next_seed not in done:
                        todo.append(next_seed)
                    next_seed += 1
                if not todo:
                    raise ConfigError(
                        f"the {cfg.task} expert succeeded on only {_kept(cfg, rows)} of {_max_seeds(cfg)} seeds from "
                        f"{cfg.seed}; {cfg.out} keeps them. Ask for fewer --episodes, or keep failed episodes "
                        "(without --drop-failed they are stored outside the train/valid masks)"
                    )
                for ep in _episodes(cfg, todo):
                    if ep.success or not cfg.drop_failed:
                        store.append(ep)
                        bar.update(1)
                    else:
                        dropped += 1
                    rows[ep.seed] = _Row(ep.seed, ep.success, len(ep), ep.attrs.get("wall_seconds"))
                    ok = sum(r.success for r in rows.values())
                    bar.set_postfix(success=f"{ok}/{len(rows)}")
    summary = _summary(cfg, [rows[s] for s in sorted(rows)], dropped, resumed=len(done), last_seed=max(rows))
    if cfg.summary_json is not None:
        cfg.summary_json.parent.mkdir(parents=True, exist_ok=True)
        cfg.summary_json.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _env_args(cfg: CollectConfig) -> dict[str, Any]:
    # robomimic's env_args need the environment's constructor arguments; they do not depend on the scene seed.
    from assistive_teleop.sim import make_task

    with make_task(cfg.task, cfg.seed, robot=cfg.robot) as task:
        return task.env_args()
