"""Collect results/cpu/closed_loop_drift/results.json from session 28's work directory.

    python results/cpu/closed_loop_drift/gather.py WORKDIR

WORKDIR holds runs/memo3/<tag>/<task>/phases_{best,last}.json (memo.sh; the first run's tag, base, was given after
it ran, so its JSON names the old path runs/memo3/<task>), out/fp*.json (scripts/forecast_points.py --json) and
runs/<tag>/finetuned/<task>/selection.json (run.sh, slips.sh: assistive-teleop select).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("work", type=Path)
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
                entry["closed_loop"] = {
                    r["point"]: {"drift_mm": round(r["drift_mm"], 1), "action_mm": round(r["action_mm"], 1)}
                    for r in c["closed_loop"]
                }
            points[f"{f.stem}"] = {"checkpoint": c["checkpoint"], "data": d["data"], "episodes": d["episodes"], **entry}
    runs: dict[str, Any] = {}
    for sel in sorted(args.work.glob("runs/*/finetuned/*/selection.json")):
        d = json.loads(sel.read_text())
        rates = [c["success_rate"] for c in d["candidates"]]
        runs[str(sel.parent.relative_to(args.work / "runs"))] = {
            "dev_seeds": d["seeds"],
            "dev_success": {str(c["step"]): c["success_rate"] for c in d["candidates"]},
            "dev_mean": round(sum(rates) / len(rates), 4),
            "dev_max": max(rates),
        }
    out = Path(__file__).with_name("results.json")
    out.write_text(json.dumps({"memorise": memo, "forecast_points": points, "dev": runs}, indent=2) + "\n")
    for name, r in runs.items():
        print(f"{name:36s} dev mean {r['dev_mean']:.2f} max {r['dev_max']:.2f}  {r['dev_success']}")


if __name__ == "__main__":
    main()
