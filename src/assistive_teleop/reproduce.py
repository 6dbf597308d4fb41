"""``assistive-teleop reproduce``: the whole paper in one command, resumable.

The paper is a graph of jobs (``jobgraph``), each on one core, started as soon as its inputs exist:

- ``corpus``                 pick-and-place demonstrations with the *other* robot (Sawyer), >= 533 episodes
                             under 900 steps
- ``pretrain``               the forecaster on the corpus
- ``demos/<task>``           the task's few-shot demonstrations (35/50/35/35/50/57/35) on training seeds
- ``train/<task>/finetuned`` the pretrained model fine-tuned on them, and ``train/<task>/scratch`` a model
                             from scratch, under the same time budget and one thread each
- ``select/<task>/<model>``  with ``--select-episodes N``: each of those models' checkpoints (kept every
                             ``--keep-every`` steps) drives N dev scenes alone, and the most successful
                             becomes the model (``train.select``)
- ``eval/<task>/<mode>``     Table 1 on held-out scenes (50 per task, 57 for F), one job per mode; the table
                             (``results/<preset>/table1``) is rewritten after each, so it always shows every
                             row measured so far
- ``ablation/...``           task B fine-tuned without the object loss (paper: 0.70 -> 0.58)
- ``transfer/...``           the pretrained model on pick-and-place with the tasks' robot (Panda): 50 of the
                             corpus's (training) scenes and 50 unseen ones
- ``ship/<task>``            the task's fine-tuned model copied to ``checkpoints/<preset>/<task>`` (what
                             ``teleop --task <task>`` loads by default) with a model card quoting its scores

Jobs are listed task by task, so the table fills in row by row. A job that completed is skipped on a re-run;
one killed half-way resumes (collection skips stored seeds, training resumes from its last checkpoint).
``reproduce.json`` says how long it took: each run's span and their sum (``elapsed``), resumed runs included.
This module ties the wings together (like ``cli``): it only calls the library functions the subcommands call.
"""

from __future__ import annotations

import json
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from assistive_teleop import spec
from assistive_teleop.errors import ConfigError
from assistive_teleop.jobgraph import Job, done_jobs, elapsed, run_graph
from assistive_teleop.train.select import DEV_SEED_START

__all__ = ["PAPER_TASKS", "ReproduceCommand", "reproduce"]

PAPER_TASKS = ("stack", "nut_round", "kit_hexagon", "drawer_open", "bowl_in_drawer", "itch_scratch", "drinking")
STAGES = ("corpus", "pretrain", "demos", "train", "select", "eval", "ablation", "transfer", "ship")
TABLE_MODES = ("manual", "auto_scratch", "auto_pretrained", "assistive")

# Seed ranges: training scenes from 0, evaluation scenes from EVAL_SEED; never overlapping.
CORPUS_SEED = 0
DEMO_SEED = 0
# 2_000_000: the stack scenes from 1_000_000 were looked at while the simulated operator was being written.
EVAL_SEED = 2_000_000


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
    """Run only the jobs of these stages (the jobs they wait on must have completed)."""
    rerun: tuple[str, ...] = ()
    """Run the jobs of these stages again, and everything after them, although they completed (e.g. with
    ``--finetune-min 20 --rerun train``: trainings resume from their last checkpoint up to the new budget and
    their evaluations are redone)."""
    workers: int = 2
    corpus_episodes: int = 533
    pretrain_min: float | None = None
    """Pretraining time budget in minutes (default: 35 for cpu, 2880 for paper)."""
    finetune_min: float | None = None
    """Per-model fine-tuning / scratch time budget in minutes (default: 12 for cpu, 240 for paper)."""
    finetune_steps: int | None = None
    """Instead of --finetune-min: every fine-tuned, scratch and ablation model trains for this many optimiser
    steps (or stops early), so that the models do not depend on the machine's speed. A CPU-minute is not a fixed
    amount of work: 12 gave about 1300 steps on session 5's machine (bf16) and 418 on session 17's (AVX2 only)."""
    eval_episodes: int = 50
    select_episodes: int = 0
    """Choose each fine-tuned, scratch and ablation model among its run's checkpoints by autonomous success on
    this many dev scenes (``train.select``; beyond the paper). 0: keep the checkpoint with the lowest held-out
    forecast error (results/cpu/checkpoint_choice/ shows that error does not follow success alone)."""
    keep_every: int = 200
    """With --select-episodes: the steps between the checkpoints each training run keeps as candidates."""
    object_pointer: bool = False
    """Give every model it trains the object pointer (beyond the paper; ModelConfig.object_pointer). A
    pretrained model without one, from an earlier run, gains it when fine-tuned."""
    pointer_in_object_frame: bool = False
    """Give every model it trains the object pointer with each object's offset in that object's own frame
    (beyond the paper; ModelConfig.pointer_in_object_frame; results/cpu/table1_pointer_object/)."""
    horizon_tau: float = 0.0
    """Train every fine-tuned, scratch and ablation model with each future step k steps after the forecast point
    weighing exp(-k / TAU) in its loss (beyond the paper; model.loss.LossConfig.horizon_tau;
    results/cpu/horizon_weight/). Pretraining keeps the paper's uniform weights. 0: off."""
    t_execute: int = spec.T_EXECUTE
    """Actions executed per forecast in every evaluation (the paper: T_e = 10; results/cpu/t_execute/)."""
    through_event: int | None = None
    """Every evaluation keeps a forecast in force through its first gripper change within this many steps, once
    T_e of its actions ran (beyond the paper; ForecastController; results/cpu/through_event/). None: the paper's
    loop."""
    ship_to: Path = Path("checkpoints")
    """Where stage ``ship`` puts each task's model (as <ship_to>/<preset>/<task>)."""


def _budgets(cmd: ReproduceCommand) -> tuple[float, float]:
    pre = cmd.pretrain_min if cmd.pretrain_min is not None else (35.0 if cmd.preset == "cpu" else 2880.0)
    ft = cmd.finetune_min if cmd.finetune_min is not None else (12.0 if cmd.preset == "cpu" else 240.0)
    if cmd.finetune_steps is not None and (cmd.finetune_steps < 1 or cmd.finetune_min is not None):
        raise ConfigError(
            f"--finetune-steps must be a positive number of steps and replaces --finetune-min; got "
            f"--finetune-steps {cmd.finetune_steps}"
            + (f" with --finetune-min {cmd.finetune_min}" if cmd.finetune_min else "")
        )
    if cmd.select_episodes < 0 or cmd.keep_every < 1:
        raise ConfigError(
            f"--select-episodes must be >= 0 (0: no selection) and --keep-every >= 1; got {cmd.select_episodes} "
            f"and {cmd.keep_every}"
        )
    if cmd.horizon_tau < 0:
        raise ConfigError(f"--horizon-tau must be >= 0 steps (0: the paper's uniform loss), got {cmd.horizon_tau}")
    if cmd.through_event is not None and cmd.through_event <= cmd.t_execute:
        raise ConfigError(
            f"--through-event {cmd.through_event} must be more than --t-execute {cmd.t_execute}: it is how far into "
            "a forecast its gripper change may lie and still be executed without a new forward pass"
        )
    return pre, ft


# ---- jobs (module level: they run in worker processes) --------------------------------------------------


def _collect_job(**cfg: Any) -> dict[str, Any]:
    from assistive_teleop.collect import CollectConfig, collect

    return collect(CollectConfig(**cfg))


def _train_job(kind: str, **kwargs: Any) -> dict[str, Any]:
    from assistive_teleop.train.command import FinetuneCommand, TrainCommand, run_finetune, run_train

    if kind == "finetune":
        run_finetune(FinetuneCommand(**kwargs))
    else:
        run_train(TrainCommand(**kwargs))
    return {"checkpoint": str(Path(kwargs["out"]) / "best")}


def _select_job(**kwargs: Any) -> dict[str, Any]:  # kwargs: SelectCommand's fields
    from assistive_teleop.train.select import SelectCommand, select_checkpoint

    return select_checkpoint(SelectCommand(**kwargs, workers=1))


def _ship_job(source: Path, dest: Path, results: tuple[Path, ...], notes: str) -> dict[str, Any]:
    """Copy checkpoint ``source`` to ``dest`` (replacing it) and write its model card."""
    import shutil

    from assistive_teleop.train.card import CardCommand, write_model_card

    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(source, tmp, ignore=shutil.ignore_patterns("train_state.json", "optimizer.pt", "tb"))
    shutil.rmtree(dest, ignore_errors=True)
    tmp.replace(dest)
    card = write_model_card(CardCommand(checkpoint=dest, results=tuple(r for r in results if r.is_file()), notes=notes))
    return {"checkpoint": str(dest), "card": str(card)}


def _eval_job(**kwargs: Any) -> dict[str, Any]:  # kwargs: EvalCommand's fields
    from assistive_teleop.eval.command import EvalCommand, run_eval

    summary = run_eval(EvalCommand(**kwargs, workers=1))
    return {"out": str(kwargs["out"]), "tasks": summary["tasks"]}


# ---- the graph ---------------------------------------------------------------------------------------------


def _jobs(cmd: ReproduceCommand, root: Path, results: Path) -> list[Job]:
    from assistive_teleop.sim import task_class

    pre_min, ft_min = _budgets(cmd)
    data, ckpt = root / "data", root / "checkpoints"
    corpus = data / "pretrain_pick_place_sawyer.hdf5"
    pretrained = ckpt / "pretrained" / "best"
    # Budgets count CPU time: jobs share the machine, and scratch and fine-tuned models must get equal compute.
    pointer = dict(object_pointer=cmd.object_pointer, pointer_in_object_frame=cmd.pointer_in_object_frame)
    by_steps = cmd.finetune_steps is not None
    budget = dict(steps=cmd.finetune_steps) if by_steps else dict(time_budget_min=ft_min, budget_clock="cpu")
    selecting = cmd.select_episodes > 0
    train = dict(
        preset=cmd.preset, threads=1, keep_every=cmd.keep_every if selecting else 0, horizon_tau=cmd.horizon_tau,
        **budget, **pointer,
    )  # fmt: skip
    loop = dict(t_execute=cmd.t_execute, through_event=cmd.through_event)  # how every evaluation runs a forecast

    def selection(name: str, run: Path, task: str, after: tuple[str, ...]) -> list[Job]:
        """The job that chooses training run ``run``'s model on ``task``'s dev scenes, if models are selected."""
        if not selecting:
            return []
        return [Job(name, _select_job, dict(
            run=run, tasks=(task,), episodes=cmd.select_episodes, seed_start=DEV_SEED_START, t_execute=cmd.t_execute,
        ), after=after)]  # fmt: skip

    jobs = [
        Job("corpus", _collect_job, dict(
            task="pick_place", robot="Sawyer", episodes=cmd.corpus_episodes, seed=CORPUS_SEED, out=corpus,
            drop_failed=True, max_steps=899, summary_json=results / "collect" / "pick_place_sawyer.json",
        )),
        Job("pretrain", _train_job, dict(
            kind="train", data=(corpus,), out=ckpt / "pretrained", preset=cmd.preset, time_budget_min=pre_min,
            seed=0, threads=1, budget_clock="cpu", **pointer,
        ), after=("corpus",)),
    ]  # fmt: skip
    for task in cmd.tasks:
        jobs.append(Job(f"demos/{task}", _collect_job, dict(
            task=task, episodes=task_class(task).spec.finetune_demos, seed=DEMO_SEED, out=data / f"{task}.hdf5",
            summary_json=results / "collect" / f"{task}_demos.json",
        )))  # fmt: skip
    stage = "select" if selecting else "train"  # whose jobs the evaluations wait on
    for task in cmd.tasks:
        demos = (data / f"{task}.hdf5",)
        jobs += [
            Job(f"train/{task}/finetuned", _train_job,
                dict(train, kind="finetune", init=pretrained, data=demos, out=ckpt / "finetuned" / task),
                after=("pretrain", f"demos/{task}")),
            Job(f"train/{task}/scratch", _train_job, dict(train, kind="train", data=demos, out=ckpt / "scratch" / task),
                after=(f"demos/{task}",)),
        ]  # fmt: skip
        for model in ("finetuned", "scratch"):
            jobs += selection(f"select/{task}/{model}", ckpt / model / task, task, (f"train/{task}/{model}",))
        needs = {"manual": (), "auto_scratch": (f"{stage}/{task}/scratch",)}
        for mode in TABLE_MODES:
            jobs.append(Job(f"eval/{task}/{mode}", _eval_job, dict(
                checkpoint=ckpt / "finetuned", scratch_checkpoint=ckpt / "scratch", tasks=(task,), modes=(mode,),
                episodes=cmd.eval_episodes, seed_start=EVAL_SEED, out=root / "eval" / task / mode,
                **loop,
            ), after=needs.get(mode, (f"{stage}/{task}/finetuned",))))  # fmt: skip
    if "nut_round" in cmd.tasks:
        no_obj = ckpt / "no_object_loss" / "nut_round"
        jobs += [
            Job("ablation/train", _train_job, dict(
                train, kind="finetune", init=pretrained, data=(data / "nut_round.hdf5",), out=no_obj,
                object_loss=False,
            ), after=("pretrain", "demos/nut_round")),
            *selection("ablation/select", no_obj, "nut_round", ("ablation/train",)),
            Job("ablation/eval", _eval_job, dict(
                checkpoint=no_obj, tasks=("nut_round",), episodes=cmd.eval_episodes, seed_start=EVAL_SEED,
                modes=("auto_pretrained",), out=results / "ablation_no_object_loss", **loop,
            ), after=("ablation/select" if selecting else "ablation/train",)),
        ]  # fmt: skip
    transfer = dict(checkpoint=pretrained, tasks=("pick_place",), episodes=50, modes=("auto_pretrained",), **loop)
    jobs += [
        Job("transfer/train_scenes", _eval_job, dict(
            transfer, seed_start=CORPUS_SEED, allow_seed_overlap=True, out=results / "transfer_train_scenes"
        ), after=("pretrain",)),
        Job("transfer/test_scenes", _eval_job, dict(
            transfer, seed_start=EVAL_SEED, out=results / "transfer_test_scenes"), after=("pretrain",)),
    ]  # fmt: skip
    shipped = cmd.ship_to / cmd.preset
    jobs.append(Job("ship/pretrained", _ship_job, dict(
        source=pretrained, dest=shipped / "pretrained", results=(results / "transfer_test_scenes" / "results.json",),
        notes=f"Pretrained on the Sawyer pick-and-place corpus by `assistive-teleop reproduce --preset {cmd.preset}`.",
    ), after=("pretrain",)))  # fmt: skip
    for task in cmd.tasks:  # every card shows the whole table: shipped after every task's evaluations
        jobs.append(Job(f"ship/{task}", _ship_job, dict(
            source=ckpt / "finetuned" / task / "best", dest=shipped / task,
            results=(results / "table1" / "results.json",),
            notes=f"The pretrained model fine-tuned on the {task} demonstrations by `assistive-teleop reproduce "
            f"--preset {cmd.preset}`; its row of Table 1 is the `{task}` row above (auto_pretrained, assistive).",
        ), after=tuple(f"eval/{t}/{m}" for t in cmd.tasks for m in TABLE_MODES)))  # fmt: skip
    return jobs


def write_table(root: Path, out: Path, meta: dict[str, Any]) -> dict[str, Any] | None:
    """Table 1 from every ``eval/<task>/<mode>`` job completed under ``root`` (None if there is none yet)."""
    from assistive_teleop.eval.report import read_episodes, write_report

    episodes = []
    for csv_path in sorted((root / "eval").glob("*/*/episodes.csv")):
        if (root / "stages" / "eval" / csv_path.parent.parent.name / f"{csv_path.parent.name}.json").is_file():
            episodes += read_episodes(csv_path)
    if not episodes:
        return None
    return write_report(episodes, out, meta)


def reproduce(cmd: ReproduceCommand) -> dict[str, Any]:
    unknown = (set(cmd.stages) | set(cmd.rerun)) - set(STAGES)
    if unknown:
        raise ConfigError(f"unknown stage(s) {sorted(unknown)}; stages are {', '.join(STAGES)}")
    root = cmd.out / cmd.preset
    results = cmd.results or Path("results") / cmd.preset
    stages = root / "stages"
    every = _jobs(cmd, root, results)
    jobs = [j for j in every if j.name.split("/")[0] in cmd.stages]
    chosen = {j.name for j in jobs}
    done = {k: v for k, v in done_jobs(stages, every).items() if k.split("/")[0] not in cmd.rerun}
    for job in jobs:
        missing = [d for d in job.after if d not in chosen and d not in done]
        if missing:
            raise ConfigError(f"job {job.name} needs {missing}, which have not run; add their stage to --stages")
    pre_min, ft_min = _budgets(cmd)
    command = shlex.join(["assistive-teleop", *sys.argv[1:]])
    meta = {
        "checkpoint": str(root / "checkpoints" / "finetuned"),
        "scratch_checkpoint": str(root / "checkpoints" / "scratch"),
        "seeds": [EVAL_SEED, EVAL_SEED + 56],
        "command": command,
        "budgets_min": {"pretrain": pre_min, "per_model": None if cmd.finetune_steps is not None else ft_min},
        "per_model_steps": cmd.finetune_steps,
    }

    def refresh(name: str, _: dict[str, Any]) -> None:
        if name.startswith("eval/"):
            write_table(root, results / "table1", meta)

    again = set(cmd.rerun)
    out = run_graph(jobs, stages, workers=cmd.workers, on_done=refresh, rerun=lambda n: n.split("/")[0] in again)
    summary: dict[str, Any] = {"command": command, "preset": cmd.preset, "jobs": {**done, **out}}
    summary["elapsed"] = elapsed(stages)  # every run's span on this graph, resumed ones included
    table = write_table(root, results / "table1", meta)
    if table is not None:
        summary["table1"] = {"tasks": table["tasks"], "average": table["average"]}
    results.mkdir(parents=True, exist_ok=True)
    (results / "reproduce.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    spans = summary["elapsed"]
    print(
        f"[reproduce] done: {spans['wall_s'] / 3600:.2f} h of wall time over {len(spans['runs'])} run(s) "
        f"({results / 'reproduce.json'})",
        flush=True,
    )
    return summary
