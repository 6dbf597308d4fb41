"""Collect session 25's selections and Table-1 evaluations into results/cpu/checkpoint_select/results.json."""
import json
from pathlib import Path

X = Path("/work/exp25")
TASKS = ["stack", "nut_round", "kit_hexagon", "drawer_open", "bowl_in_drawer", "itch_scratch", "drinking"]
out = {"dev_seeds": None, "tasks": {}}
for t in TASKS:
    f = X / "sel" / t / "selection.json"
    if not f.is_file():
        continue
    s = json.loads(f.read_text())
    out["dev_seeds"] = s["seeds"]
    row = {
        "dev_success_by_step": {str(c["step"]): c["success_rate"] for c in s["candidates"]},
        "validation_pick_step": s["validation_pick_step"],
        "chosen_step": s["chosen_step"],
        "changed": s["changed"],
    }
    r = X / "table1" / t / "results.json"
    if r.is_file():
        res = json.loads(r.read_text())
        row["table1_chosen"] = res["tasks"][t] | {"seeds": res["seeds"], "command": res["command"]}
    out["tasks"][t] = row
print(json.dumps(out, indent=1))
