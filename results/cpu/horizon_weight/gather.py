"""Gather session 26's runs (run.sh, run2.sh, ../select_scratch/run.sh) into results.json and print the tables.

    python3 results/cpu/horizon_weight/gather.py /work/exp26 > /tmp/tables.md

Per run: every candidate's success alone on the 20 dev scenes (RUN/selection.json), their mean, the
validation pick's and the chosen one's; the held-out errors of each candidate on 20 dev-scene demonstrations
(errs/*.json, scripts/candidate_errors.py); and Table 1's 50 scenes alone where measured (table1/**/results.json).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

RUNS = {  # name -> run directory under the work directory
    "stack finetuned tau 0": "runs/finetuned/stack",
    "stack finetuned tau 20": "runs/horizon/stack/tau20",
    "stack scratch tau 0": "runs/scratch/stack",
    "stack scratch tau 20": "runs/horizon/stack/scratch_tau20",
    "drawer_open finetuned tau 0": "runs/finetuned/drawer_open",
    "drawer_open finetuned tau 20": "runs/horizon/drawer_open/tau20",
    "drawer_open scratch tau 0": "runs/scratch/drawer_open",
    "drinking finetuned tau 0": "runs/horizon/drinking/tau0",
    "drinking finetuned tau 20": "runs/horizon/drinking/tau20",
}
TABLE1 = {  # run name -> {which: results dir}
    "stack finetuned tau 0": {"chosen": "table1/stack/finetuned/selected", "validation pick": "table1/stack/finetuned/by_valid"},
    "stack scratch tau 0": {"chosen": "table1/stack/scratch/selected"},
    "stack finetuned tau 20": {
        "chosen": "table1/horizon/stack/tau20/selected",
        "validation pick": "table1/horizon/stack/tau20/best_by_valid",
    },
    "stack scratch tau 20": {
        "chosen": "table1/horizon/stack/scratch_tau20/selected",
        "validation pick": "table1/horizon/stack/scratch_tau20/best_by_valid",
    },
    "drawer_open finetuned tau 0": {
        "chosen": "table1/finetuned/drawer_open/selected",
        "validation pick": "table1/finetuned/drawer_open/best_by_valid",
    },
    "drawer_open finetuned tau 20": {
        "chosen": "table1/horizon/drawer_open/tau20/selected",
        "validation pick": "table1/horizon/drawer_open/tau20/best_by_valid",
    },
    "drawer_open scratch tau 0": {
        "chosen": "table1/scratch/drawer_open/selected",
        "validation pick": "table1/scratch/drawer_open/best_by_valid",
    },
}


def main() -> None:
    work = Path(sys.argv[1])
    out: dict[str, dict] = {}
    for name, rel in RUNS.items():
        sel = work / rel / "selection.json"
        if not sel.is_file():
            continue
        s = json.loads(sel.read_text())
        cands = s["candidates"]
        rates = [c["success_rate"] for c in cands]
        valid_step = json.loads(((work / rel / ("best_by_valid" if s["changed"] else "best")) / "config.json").read_text())
        row = {
            "run": rel,
            "dev_seeds": s["seeds"],
            "candidates": {str(c["step"]): c["success_rate"] for c in cands},
            "mean_over_candidates": sum(rates) / len(rates),
            "validation_pick": {"step": valid_step["training"]["steps"]},
            "chosen": {"step": s["chosen_step"], "success_rate": max(rates)},
        }
        row["validation_pick"]["success_rate"] = row["candidates"][str(row["validation_pick"]["step"])]
        err = work / "errs" / (rel.replace("runs/", "").replace("/", "_") + ".json")
        if err.is_file():
            row["dev_demo_errors_mm"] = {
                str(c["step"]): [round(1000 * c["ee_ade"], 1), round(1000 * c["ee_ade_near"], 1)]
                for c in json.loads(err.read_text())["candidates"]
            }
        for which, d in TABLE1.get(name, {}).items():
            res = work / d / "results.json"
            if res.is_file():
                task = rel.split("/")[-1] if "horizon" not in rel else rel.split("/")[2]
                cell = json.loads(res.read_text())["tasks"][task]["auto_pretrained"]
                row.setdefault("table1", {})[which] = {"success_rate": cell["success_rate"], "episodes": cell["episodes"]}
        t1 = row.get("table1", {})
        if "chosen" in t1 and not s["changed"]:  # the validation pick was chosen: one model, one evaluation
            t1["validation pick"] = t1["chosen"]
        out[name] = row
    Path(__file__).with_name("results.json").write_text(json.dumps(out, indent=2) + "\n")
    for name, r in out.items():
        c = " ".join(f"{k}:{v:.2f}" for k, v in r["candidates"].items())
        t1 = r.get("table1", {})
        print(
            f"| {name} | {c} | {r['mean_over_candidates']:.3f} | {r['validation_pick']['step']}: "
            f"{r['validation_pick']['success_rate']:.2f} | {r['chosen']['step']}: {r['chosen']['success_rate']:.2f} | "
            + " / ".join(f"{k} {v['success_rate']:.2f}" for k, v in t1.items())
            + " |"
        )


if __name__ == "__main__":
    main()
