"""``assistive-teleop reproduce``: the whole paper in one command, stage by stage, resumable.

Stages (each writes ``OUT/stages/<name>.json`` when it completes and is skipped on a re-run; a stage killed
half-way resumes, because collection skips stored seeds and training resumes from its last checkpoint):

1. ``corpus``      pick-and-place demonstrations with the *other* robot (Sawyer), >= 533 episodes < 900 steps
2. ``pretrain``    the forecaster on the corpus
3. ``demos``       per task, its few-shot demonstrations (35/50/35/35/50/57/35) on training seeds
4. ``finetune``    per task, the pretrained model fine-tuned, and a model from scratch, under the same time
                   budget (run side by side, one thread each, so neither gets more of the machine)
5. ``ablation``    task B fine-tuned without the object loss (paper: 0.70 -> 0.58)
6. ``eval``        Table 1 on held-out scenes (50 per task, 57 for F), all four modes
7. ``transfer``    the pretrained model on pick-and-place with the tasks' robot (Panda): 50 training scenes
                   (the corpus's seeds, sim-to-sim / cross-robot) and 50 unseen ones
This module ties the wings together (like ``cli``): it only calls the library functions the subcommands call.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from assistive_teleop.errors import ConfigError

__all__ = ["PAPER_TASKS", "ReproduceCommand", "reproduce"]

PAPER_TASKS = ("stack", "nut_round", "kit_hexagon", "drawer_open", "bowl_in_drawer", "itch_scratch", "drinking")
STAGES = ("corpus", "pretrain", "demos", "finetune", "ablation", "eval", "transfer")

# Seed ranges: training scenes from 0, evaluation scenes from EVAL_SEED; never overlapping.
CORPUS_SEED = 0
DEMO_SEED = 0
EVAL_SEED = 1_000_000


@dataclass(frozen=True)
class ReproduceCommand:
    """Reproduce the paper end to end: data, pretraining, fine-tuning, Table 1, ablation, transfer."""

    preset: Literal["cpu", "paper"] = "cpu"
    out: Path = Path("runs/reproduce")
    """Working directory for data and checkpoints (large)."""
    results: Path | None = None
    """Where the report goes (default: results/<preset>)."""
    tasks: tuple[str, ...] = PAPER_TASKS
    stages: tuple[str, ...] = STAGES
    """Run only these stages (their inputs must exist)."""
    workers: int = 2
    corpus_episodes: int = 533
    pretrain_min: float | None = None
    """Pretraining time budget in minutes (default: 60 for cpu, 2880 for paper)."""
    finetune_min: float | None = None
    """Per-model fine-tuning / scratch time budget in minutes (default: 10 for cpu, 240 for paper)."""
    eval_episodes: int = 50


def _budgets(cmd: ReproduceCommand) -> tuple[float, float]:
    pre = cmd.pretrain_min if cmd.pretrain_min is not None else (60.0 if cmd.preset == "cpu" else 2880.0)
    ft = cmd.finetune_min if cmd.finetune_min is not None else (10.0 if cmd.preset == "cpu" else 240.0)
    return pre, ft


class _Stages:
    """Bookkeeping: which stages are done, and what they recorded."""

    def __init__(self, root: Path) -> None:
        self.dir = root / "stages"
        self.dir.mkdir(parents=True, exist_ok=True)

    def done(self, name: str) -> dict[str, Any] | None:
        p = self.dir / f"{name}.json"
        return json.loads(p.read_text()) if p.is_file() else None

    def run(self, name: str, fn: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        prev = self.done(name)
        if prev is not None:
            print(f"[reproduce] {name}: done before ({prev.get('wall_s', '?')} s), skipping")
            return prev
        print(f"[reproduce] {name}: starting")
        t0 = time.time()
        out = fn()
        out["wall_s"] = round(time.time() - t0, 1)
        tmp = self.dir / f"{name}.json.tmp"
        tmp.write_text(json.dumps(out, indent=2) + "\n")
        tmp.replace(self.dir / f"{name}.json")
        print(f"[reproduce] {name}: done in {out['wall_s']} s")
        return out


def _train_job(kind: str, kwargs: dict[str, Any]) -> str:
    """Run one training in this (child) process; returns the best checkpoint's directory."""
    from assistive_teleop.train.command import FinetuneCommand, TrainCommand, run_finetune, run_train

    if kind == "finetune":
        run_finetune(FinetuneCommand(**kwargs))
    else:
        run_train(TrainCommand(**kwargs))
    return str(Path(kwargs["out"]) / "best")


def _parallel_training(jobs: list[tuple[str, dict[str, Any]]], workers: int) -> list[str]:
    """Run trainings ``workers`` at a time, one thread each (DESIGN.md: two single-thread runs beat one)."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(max(1, min(workers, len(jobs)))) as pool:
        return pool.starmap(_train_job, jobs)


def reproduce(cmd: ReproduceCommand) -> dict[str, Any]:
    from assistive_teleop.collect import CollectConfig, collect
    from assistive_teleop.eval.command import EvalCommand, run_eval
    from assistive_teleop.sim import task_class

    unknown = set(cmd.stages) - set(STAGES)
    if unknown:
        raise ConfigError(f"unknown stage(s) {sorted(unknown)}; stages are {', '.join(STAGES)}")
    root = cmd.out / cmd.preset
    results = cmd.results or Path("results") / cmd.preset
    pre_min, ft_min = _budgets(cmd)
    st = _Stages(root)
    data, ckpt = root / "data", root / "checkpoints"
    summary: dict[str, Any] = {"command": shlex.join(["assistive-teleop", *sys.argv[1:]]), "preset": cmd.preset}

    if "corpus" in cmd.stages:
        summary["corpus"] = st.run("corpus", lambda: collect(CollectConfig(
            task="pick_place", robot="Sawyer", episodes=cmd.corpus_episodes, seed=CORPUS_SEED,
            out=data / "pretrain_pick_place_sawyer.hdf5", workers=cmd.workers, drop_failed=True, max_steps=899,
            summary_json=results / "collect" / "pick_place_sawyer.json",
        )))  # fmt: skip

    if "pretrain" in cmd.stages:

        def pretrain() -> dict[str, Any]:
            best = _train_job("train", dict(
                data=(data / "pretrain_pick_place_sawyer.hdf5",), out=ckpt / "pretrained", preset=cmd.preset,
                time_budget_min=pre_min, seed=0,
            ))  # fmt: skip
            return {"checkpoint": best}

        summary["pretrain"] = st.run("pretrain", pretrain)

    if "demos" in cmd.stages:

        def demos() -> dict[str, Any]:
            out = {}
            for task in cmd.tasks:
                n = task_class(task).spec.finetune_demos
                out[task] = collect(CollectConfig(
                    task=task, episodes=n, seed=DEMO_SEED, out=data / f"{task}.hdf5", workers=cmd.workers,
                    summary_json=results / "collect" / f"{task}_demos.json",
                ))  # fmt: skip
            return out

        summary["demos"] = st.run("demos", demos)

    pretrained = ckpt / "pretrained" / "best"

    if "finetune" in cmd.stages:

        def finetune() -> dict[str, Any]:
            out = {}
            for task in cmd.tasks:  # per task: fine-tuned and scratch side by side, same budget
                common = dict(data=(data / f"{task}.hdf5",), preset=cmd.preset, time_budget_min=ft_min, threads=1)
                jobs = [
                    ("finetune", dict(common, init=pretrained, out=ckpt / "finetuned" / task)),
                    ("train", dict(common, out=ckpt / "scratch" / task)),
                ]
                out[task] = dict(zip(("finetuned", "scratch"), _parallel_training(jobs, cmd.workers), strict=True))
            return out

        summary["finetune"] = st.run("finetune", finetune)

    if "ablation" in cmd.stages and "nut_round" in cmd.tasks:

        def ablation() -> dict[str, Any]:
            best = _train_job("finetune", dict(
                init=pretrained, data=(data / "nut_round.hdf5",), out=ckpt / "no_object_loss" / "nut_round",
                preset=cmd.preset, time_budget_min=ft_min, object_loss=False,
            ))  # fmt: skip
            res = run_eval(EvalCommand(
                checkpoint=Path(best).parent.parent, tasks=("nut_round",), episodes=cmd.eval_episodes,
                seed_start=EVAL_SEED, modes=("auto_pretrained",), workers=cmd.workers,
                out=results / "ablation_no_object_loss",
            ))  # fmt: skip
            return {"checkpoint": best, "success_rate": res["tasks"]["nut_round"]["auto_pretrained"]["success_rate"]}

        summary["ablation"] = st.run("ablation", ablation)

    if "eval" in cmd.stages:
        summary["eval"] = st.run("eval", lambda: run_eval(EvalCommand(
            checkpoint=ckpt / "finetuned", scratch_checkpoint=ckpt / "scratch", tasks=cmd.tasks,
            episodes=cmd.eval_episodes, seed_start=EVAL_SEED, workers=cmd.workers, out=results / "table1",
        )))  # fmt: skip

    if "transfer" in cmd.stages:

        def transfer() -> dict[str, Any]:
            common = dict(checkpoint=pretrained, tasks=("pick_place",), episodes=50, modes=("auto_pretrained",),
                          workers=cmd.workers)  # fmt: skip
            train_scenes = run_eval(EvalCommand(**common, seed_start=CORPUS_SEED, allow_seed_overlap=True,  # type: ignore[arg-type]
                                                out=results / "transfer_train_scenes"))  # fmt: skip
            test_scenes = run_eval(EvalCommand(**common, seed_start=EVAL_SEED, out=results / "transfer_test_scenes"))  # type: ignore[arg-type]
            return {
                "train_scenes": train_scenes["tasks"]["pick_place"]["auto_pretrained"]["success_rate"],
                "test_scenes": test_scenes["tasks"]["pick_place"]["auto_pretrained"]["success_rate"],
            }

        summary["transfer"] = st.run("transfer", transfer)

    results.mkdir(parents=True, exist_ok=True)
    (results / "reproduce.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary
