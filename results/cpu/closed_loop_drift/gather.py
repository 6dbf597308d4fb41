"""Collect results/cpu/closed_loop_drift/results.json from session 28's work directory (and, with --out,
session 29's results/cpu/drift_past/results.json from its own).

    python results/cpu/closed_loop_drift/gather.py WORKDIR [--out results/cpu/drift_past/results.json]

WORKDIR holds runs/memo3/<tag>/<task>/phases_{best,last}.json (memo.sh; the first run's tag, base, was given after
it ran, so its JSON names the old path runs/memo3/<task>), out/fp*.json (scripts/forecast_points.py --json) and
runs/<tag>/.../selection.json (run.sh, slips.sh and session 29's round.sh: assistive-teleop select).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("work", type=Path)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("results.json"))
    args = ap.parse_args()
    memo: dict[str, Any] = {}
    for f in sorted(args.work.glob("runs/memo3/*/*/phases_*.json")):
        s = json.loads(f.read_text())["summary"]["model"]
        tag, task = f.parts[-3], f.parts[-2]
        memo[f"{tag}/{task}/{f.stem.removeprefix('phases_')}"] = {
            "scenes": s["n"],
            "success": s["success"],
            "close_step_p50": s["close_step_p50"],
            "grasp_off_demo_mm_p50": round(s["off_mm_p50"], 1),
        }
    points: dict[str, Any] = {}
    for f in sorted(args.work.glob("out/fp*.json")):
        d = json.loads(f.read_text())
        for c in d["checkpoints"]:
            entry = {"teacher_forced": {r["point"]: round(r["action_mm"], 1) for r in c["rows"]}}
            if "closed_loop" in c:
                keys = ("drift_mm", "action_mm", "own_states_demo_actions_mm", "demo_states_own_actions_mm")
                loop = c["closed_loop"]
                entry["closed_loop"] = {r["point"]: {k: round(r[k], 1) for k in keys if k in r} for r in loop}
            points[f"{f.stem}"] = {"checkpoint": c["checkpoint"], "data": d["data"], "episodes": d["episodes"], **entry}
    runs: dict[str, Any] = {}
    for sel in sorted(args.work.glob("runs/**/selection.json")):
        d = json.loads(sel.read_text())
        rates = [c["success_rate"] for c in d["candidates"]]
        runs[str(sel.parent.relative_to(args.work / "runs"))] = {
            "dev_seeds": d["seeds"],
            "dev_success": {str(c["step"]): c["success_rate"] for c in d["candidates"]},
            "dev_mean": round(sum(rates) / len(rates), 4),
            "dev_max": max(rates),
        }
    args.out.write_text(json.dumps({"memorise": memo, "forecast_points": points, "dev": runs}, indent=2) + "\n")
    for name, r in runs.items():
        print(f"{name:36s} dev mean {r['dev_mean']:.2f} max {r['dev_max']:.2f}  {r['dev_success']}")


if __name__ == "__main__":
    main()
