"""The one console script, ``assistive-teleop``: each subcommand parses a typed config and calls one function."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any

import tyro

from assistive_teleop.collect import CollectConfig
from assistive_teleop.data.commands import ExportLerobotCommand, ImportRobomimicCommand, InspectCommand
from assistive_teleop.train.command import FinetuneCommand, TrainCommand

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
    }


def main(argv: list[str] | None = None) -> None:
    tyro.extras.subcommand_cli_from_dict(_commands(), args=argv)


if __name__ == "__main__":
    main()
