"""How long each job of a ``reproduce`` run took, from its job graph's markers and ``runs.json``.

Run: ``.venv/bin/python scripts/job_times.py runs/reproduce/cpu/stages [--jobs]``. Prints, as Markdown, every
run's span (start, last seen alive, jobs done by then), per stage the number of completed jobs and their wall
times (a job's ``finished`` minus ``started``, as ``jobgraph`` stamps them), and with ``--jobs`` one row per job.
Jobs run two at a time, so the stages' sums add up to about twice the wall time.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from assistive_teleop.jobgraph import elapsed, stamp_seconds


def job_times(stages: Path) -> dict[str, float]:
    """{job name: wall seconds} for every completed job under ``stages`` (markers without stamps are skipped)."""
    out = {}
    for marker in sorted(stages.rglob("*.json")):
        if marker.name == "runs.json" or "logs" in marker.relative_to(stages).parts:
            continue
        job = json.loads(marker.read_text())
        if "started" in job and "finished" in job:
            span = stamp_seconds(job["finished"]) - stamp_seconds(job["started"])
            out[str(marker.relative_to(stages).with_suffix(""))] = span
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("stages", type=Path, help="a reproduce run's stages/ folder")
    parser.add_argument("--jobs", action="store_true", help="also one row per job")
    args = parser.parse_args()
    spans = elapsed(args.stages)  # every run's span and their total, as reproduce.json reports them
    runs, total = spans["runs"], spans["wall_s"]
    print("| run | started | last seen | wall (min) | jobs done | finished |\n|---|---|---|---|---|---|")
    for i, r in enumerate(runs, 1):
        wall = (stamp_seconds(r["last_seen"]) - stamp_seconds(r["started"])) / 60
        print(f"| {i} | {r['started']} | {r['last_seen']} | {wall:.1f} | {r['jobs_done']} | {r['finished']} |")
    print(f"\nTotal wall time over {len(runs)} run(s): {total / 60:.1f} min ({total / 3600:.2f} h)\n")
    times = job_times(args.stages)
    by_stage: dict[str, list[float]] = {}
    for name, s in times.items():
        by_stage.setdefault(name.split("/")[0], []).append(s)
    print("| stage | jobs done | sum (min) | shortest (s) | longest (s) |\n|---|---|---|---|---|")
    for stage, ts in by_stage.items():
        print(f"| {stage} | {len(ts)} | {sum(ts) / 60:.1f} | {min(ts):.0f} | {max(ts):.0f} |")
    if args.jobs:
        print("\n| job | wall (s) |\n|---|---|")
        for name, s in times.items():
            print(f"| {name} | {s:.0f} |")


if __name__ == "__main__":
    main()
