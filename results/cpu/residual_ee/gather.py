"""Collect results/cpu/residual_ee/results.json from the runs' selection.json and the candidate_errors JSONs.

    python results/cpu/residual_ee/gather.py WORKDIR [--baseline S26DIR]

WORKDIR holds runs/<tag>/<model>/<task>/selection.json (run.sh's runs were moved to tag ramp0) and errs/*.json
(scripts/candidate_errors.py --json). S26DIR: session 26's work directory, for the baselines' selection.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def _selection(path: Path) -> dict[str, Any]:
    d = json.loads(path.read_text())
    rates = [c["success_rate"] for c in d["candidates"]]
    return {
        "dev_seeds": d["seeds"],
        "dev_success": {str(c["step"]): c["success_rate"] for c in d["candidates"]},
        "dev_mean": round(sum(rates) / len(rates), 4),
        "dev_max": max(rates),
    }


def _mm(v: dict[str, float]) -> dict[str, float]:
    return {"ee_ade_mm": round(1000 * v["ee_ade"], 1), "ee_ade_near_mm": round(1000 * v["ee_ade_near"], 1)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("work", type=Path)
    ap.add_argument("--baseline", type=Path)
    args = ap.parse_args()
    runs: dict[str, Any] = {}
    for sel in sorted(args.work.glob("runs/**/selection.json")):
        runs[str(sel.parent.relative_to(args.work / "runs"))] = _selection(sel)
    if args.baseline is not None:
        for sel in sorted(args.baseline.glob("runs/**/selection.json")):
            runs["session26/" + str(sel.parent.relative_to(args.baseline / "runs"))] = _selection(sel)
    errs = {}
    for f in sorted((args.work / "errs").glob("*.json")):
        d = json.loads(f.read_text())
        if "candidates" not in d:  # scripts/object_gain.py's output
            continue
        per_step = {str(c["step"]): _mm(c) for c in d["candidates"]}
        errs[f.stem] = {
            "data": d["data"],
            "candidates": per_step,
            "carry_on": {k: _mm(v) for k, v in d.get("carry_on", {}).items()},
        }
    out = Path(__file__).with_name("results.json")
    out.write_text(json.dumps({"runs": runs, "errors": errs}, indent=2) + "\n")
    for name, r in runs.items():
        print(f"{name:40s} dev mean {r['dev_mean']:.2f} max {r['dev_max']:.2f}  {r['dev_success']}")


if __name__ == "__main__":
    main()
