"""The one console script, ``assistive-teleop``: each subcommand parses a typed config and calls one function."""

from __future__ import annotations

import inspect as pyinspect
import re
import sys
from collections.abc import Callable
from typing import Annotated, Any

import tyro

from assistive_teleop.collect import CollectConfig
from assistive_teleop.data.commands import ExportLerobotCommand, ImportRobomimicCommand, InspectCommand
from assistive_teleop.eval.command import EvalCommand
from assistive_teleop.eval.forecast_quality import ForecastQualityCommand
from assistive_teleop.reproduce import ReproduceCommand
from assistive_teleop.train.card import CardCommand
from assistive_teleop.train.command import FinetuneCommand, TrainCommand
from assistive_teleop.train.select import SelectCommand
from assistive_teleop.ui.app import AppConfig

__all__ = ["main"]


def tasks() -> None:
    """List the tasks with their entities, randomisation and default number of fine-tuning demonstrations."""
    from assistive_teleop.sim import describe_tasks

    print(describe_tasks())


def collect(cfg: Annotated[CollectConfig, tyro.conf.OmitArgPrefixes]) -> None:
    """Run a task's scripted expert on seeds SEED..SEED+EPISODES-1 into an episode store (re-run to resume)."""
    import json

    from assistive_teleop.collect import collect as run_collect

    print(json.dumps(run_collect(cfg), indent=2))


def train(cfg: Annotated[TrainCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Train the forecaster on episode stores (OUT/best is the checkpoint to use; re-run to resume)."""
    from assistive_teleop.train.command import run_train

    run_train(cfg)


def finetune(cfg: Annotated[FinetuneCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Fine-tune a pretrained forecaster (--init) on a task's episode stores."""
    from assistive_teleop.train.command import run_finetune

    run_finetune(cfg)


def select(cfg: Annotated[SelectCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Choose a run's checkpoint (steps/, best/, last/) by success alone on dev scenes; it becomes RUN/best."""
    from assistive_teleop.train.select import select_checkpoint

    select_checkpoint(cfg)


def import_robomimic(cfg: Annotated[ImportRobomimicCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Convert a robosuite demo.hdf5 / robomimic dataset into an episode store by replaying its states."""
    from assistive_teleop.data.commands import run_import

    run_import(cfg)


def export_lerobot(cfg: Annotated[ExportLerobotCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Write an episode store as a LeRobot v3.0 dataset."""
    from assistive_teleop.data.commands import run_export

    run_export(cfg)


def inspect(cfg: Annotated[InspectCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Summarise an episode store; describe and plot one episode."""
    from assistive_teleop.data.commands import run_inspect

    run_inspect(cfg)


def evaluate(cfg: Annotated[EvalCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Table 1 on held-out scenes: success and manual time per task and mode (results.json/csv, table.md, plot)."""
    from assistive_teleop.eval.command import run_eval

    run_eval(cfg)


def teleop(cfg: Annotated[AppConfig, tyro.conf.OmitArgPrefixes]) -> None:
    """The Assistive Tele-op app in the browser: watch the forecast, take over, hand back; episodes are recorded."""
    from assistive_teleop.ui.app import run_app

    run_app(cfg)


def reproduce(cfg: Annotated[ReproduceCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """The whole paper in one command, stage by stage; re-run the same command to resume after a stop."""
    from assistive_teleop.reproduce import reproduce as run_reproduce

    run_reproduce(cfg)


def forecast_quality(cfg: Annotated[ForecastQualityCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Forecast ADE/FDE on held-out episodes next to constant-velocity and nearest-neighbour baselines."""
    from assistive_teleop.eval.forecast_quality import forecast_quality as run

    run(cfg)


def card(cfg: Annotated[CardCommand, tyro.conf.OmitArgPrefixes]) -> None:
    """Write a checkpoint's MODEL_CARD.md: the command, data and seed that made it, and what it scores."""
    from assistive_teleop.train.card import write_model_card

    print(write_model_card(cfg))


def _commands() -> dict[str, Callable[..., Any]]:
    # Imports stay inside so that `assistive-teleop --help` does not load torch and robosuite.
    return {
        "tasks": tasks,
        "collect": collect,
        "import-robomimic": import_robomimic,
        "export-lerobot": export_lerobot,
        "inspect": inspect,
        "train": train,
        "finetune": finetune,
        "select": select,
        "eval": evaluate,
        "teleop": teleop,
        "reproduce": reproduce,
        "forecast-quality": forecast_quality,
        "card": card,
    }


_LIST_ITEM = re.compile(r"([-*]|\d+[.)])\s")


def unwrap_help(helptext: str) -> str:
    """A docstring as ``--help`` shows it: wrapped lines joined into one, paragraphs and list items kept apart.

    tyro 1.0.17 joins a line onto the previous one only when it starts with a letter, and it looks before it
    dedents, so every indented line of a field's docstring kept its break and the help came out ragged, broken
    where the source was."""
    out: list[str] = []
    for line in pyinspect.cleandoc(helptext).split("\n"):
        line = line.strip()
        if out and out[-1] and line and not _LIST_ITEM.match(line):
            out[-1] += " " + line
        elif line or (out and out[-1]):
            out.append(line)
    return "\n".join(out).strip()


def _help_from_docstrings() -> None:
    """Make tyro unwrap every help text it takes from a docstring (see ``unwrap_help``)."""
    import tyro._strings

    tyro._strings.remove_single_line_breaks = unwrap_help


def main(argv: list[str] | None = None) -> None:
    from assistive_teleop.errors import AssistiveTeleopError

    _help_from_docstrings()
    try:
        tyro.extras.subcommand_cli_from_dict(_commands(), args=argv)
    except AssistiveTeleopError as e:
        # Our errors say what is wrong and what to do; a traceback would only hide that.
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
