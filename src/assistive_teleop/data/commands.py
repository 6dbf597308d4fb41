"""The ``import-robomimic``, ``export-lerobot`` and ``inspect`` subcommands: typed configs and their one call.

Light to import (no robosuite, no torch) so that ``assistive-teleop --help`` stays fast.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tyro

__all__ = [
    "ExportLerobotCommand",
    "ImportRobomimicCommand",
    "InspectCommand",
    "run_export",
    "run_import",
    "run_inspect",
]


@dataclass(frozen=True)
class ImportRobomimicCommand:
    """Convert a robosuite demo.hdf5 or robomimic dataset into an episode store (by replaying its states)."""

    src: tyro.conf.Positional[Path]
    """robosuite raw demo.hdf5 (DataCollectionWrapper + gather_demonstrations_as_hdf5) or robomimic HDF5."""
    out: Path
    """Episode store to write (appended to if it exists)."""
    task: str | None = None
    """Our task to replay in (default: from the file's robosuite env name, e.g. Stack -> stack)."""
    limit: int | None = None
    """Import only the first LIMIT demos."""


@dataclass(frozen=True)
class ExportLerobotCommand:
    """Write an episode store as a LeRobot v3.0 dataset (parquet data, meta/info.json, stats, tasks, episodes)."""

    src: tyro.conf.Positional[Path]
    """Episode store (HDF5)."""
    out: Path
    """Dataset directory to create."""
    split: Literal["all", "train", "valid"] = "all"
    """Which episodes: every one, or the store's train / valid mask."""
    overwrite: bool = False


@dataclass(frozen=True)
class InspectCommand:
    """Counts, lengths, success and intervention share per task; optionally one episode and a plot of it."""

    src: tyro.conf.Positional[Path]
    """Episode store (HDF5)."""
    episode: int | None = None
    """Describe this episode (position in the store, 0-based)."""
    plot: Path | None = None
    """Save a PNG of the episode (default episode 0): EE path in 3D and every state dimension over time."""


def run_import(cfg: ImportRobomimicCommand) -> None:
    from assistive_teleop.data.robomimic_io import import_robomimic

    report = import_robomimic(cfg.src, cfg.out, task=cfg.task, limit=cfg.limit)
    print(json.dumps(report.as_dict(), indent=2))


def run_export(cfg: ExportLerobotCommand) -> None:
    from assistive_teleop.data.lerobot_export import export_lerobot

    result = export_lerobot(cfg.src, cfg.out, mask=None if cfg.split == "all" else cfg.split, overwrite=cfg.overwrite)
    print(json.dumps(result, indent=2))


def run_inspect(cfg: InspectCommand) -> None:
    from assistive_teleop.data.inspect import inspect_store

    print(inspect_store(cfg.src, episode=cfg.episode, plot=cfg.plot))
