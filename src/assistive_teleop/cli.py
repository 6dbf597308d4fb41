"""The one console script, ``assistive-teleop``: each subcommand parses a typed config and calls one function."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import tyro

__all__ = ["main"]


def tasks() -> None:
    """List the tasks with their entities, randomisation and default number of fine-tuning demonstrations."""
    from assistive_teleop.sim import describe_tasks

    print(describe_tasks())


def _commands() -> dict[str, Callable[..., Any]]:
    # Imports stay inside so that `assistive-teleop --help` does not load torch and robosuite.
    return {
        "tasks": tasks,
    }


def main(argv: list[str] | None = None) -> None:
    tyro.extras.subcommand_cli_from_dict(_commands(), args=argv)


if __name__ == "__main__":
    main()
