"""What the person did in each intervention of an assisted episode store.

    python scripts/interventions.py --data collected.hdf5 [--out F.json]

For every take-over (a run of human steps, ``action_mode`` 1): its episode, first step and length, and what the
task's expert would do from the scene at that moment (the segment names of a fresh plan, e.g. "lower release
retreat" to finish a placement, or the whole "approach ... retreat" to do the task over). The scene is restored
from the stored simulator state, so this reads what the person saw. Prints one row per intervention and a
summary per plan; ``--out`` writes both as JSON.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.data.windows import human_runs
from assistive_teleop.experts import make_expert
from assistive_teleop.sim import make_task


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    tasks: dict[str, Any] = {}
    with EpisodeStore.open(args.data) as store:
        for name in store.names():
            ep = store.read(name)
            if ep.task not in tasks:
                tasks[ep.task] = make_task(ep.task, max(ep.seed, 0))
            task = tasks[ep.task]
            task.reset(max(ep.seed, 0))
            for start, length in human_runs(ep.action_mode):
                task.set_sim_state(ep.sim_states[start])
                plan = make_expert(ep.task, 0).plan(task)
                rows.append({"episode": name, "start": start, "steps": length, "success": ep.success,
                             "plan": " ".join(seg.name for seg in plan)})  # fmt: skip
    for t in tasks.values():
        t.close()
    by_plan: dict[str, list[int]] = defaultdict(list)
    for r in rows:
        by_plan[r["plan"]].append(r["steps"])
        print(f"{r['episode']:>8s} step {r['start']:4d}  {r['steps']:4d} steps  {r['plan']}")
    summary = {p: {"interventions": len(v), "steps": int(sum(v))} for p, v in sorted(by_plan.items())}
    total = sum(r["steps"] for r in rows)
    for p, v in summary.items():
        print(f"{v['interventions']:3d} interventions, {v['steps']:5d} of {total} human steps: {p}")
    if args.out is not None:
        args.out.write_text(json.dumps({"data": str(args.data), "interventions": rows, "by_plan": summary}, indent=2))


if __name__ == "__main__":
    main()
