"""Merge finished evaluations (each an ``eval --out`` directory) into one results.json / table.md / chart.

    .venv/bin/python scripts/merge_evals.py OUT DIR [DIR ...] --command "how the DIRs were made" [--checkpoint C]

Table 1 is often evaluated a task or a mode at a time, one lane per core. Each DIR's ``episodes.csv`` is read
back and the report is written again over all of them, so the table, its averages and its JSON come from the
per-episode rows and nothing else. A (task, mode, seed) found in two DIRs is refused rather than counted twice.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from assistive_teleop.errors import ConfigError
from assistive_teleop.eval.report import read_episodes, write_report


def merge(out: Path, dirs: list[Path], command: str, checkpoint: str | None = None) -> dict:
    episodes, seen = [], set()
    for d in dirs:
        path = d / "episodes.csv"
        if not path.is_file():
            raise ConfigError(f"{d} has no episodes.csv; is it an 'assistive-teleop eval --out' directory?")
        for e in read_episodes(path):
            key = (e.task, e.mode, e.seed)
            if key in seen:
                raise ConfigError(f"episode {key} appears in more than one directory (second: {d})")
            seen.add(key)
            episodes.append(e)
    seeds = sorted(e.seed for e in episodes)
    meta = {"checkpoint": checkpoint, "seeds": [seeds[0], seeds[-1]], "command": command,
            "merged_from": [str(d) for d in dirs]}  # fmt: skip
    return write_report(episodes, out, meta)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", type=Path)
    p.add_argument("dirs", type=Path, nargs="+")
    p.add_argument("--command", required=True, help="the command(s) that produced the DIRs, for results.json")
    p.add_argument("--checkpoint", default=None)
    args = p.parse_args()
    summary = merge(args.out, args.dirs, args.command, args.checkpoint)
    print((args.out / "table.md").read_text())
    print(json.dumps(summary["average"], indent=1))


if __name__ == "__main__":
    main()
