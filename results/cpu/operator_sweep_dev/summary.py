"""usage: summary.py DIR SEED_TAG TAG..: a markdown table of successes and mean manual time per task and tag,
from DIR/<task>_<tag><SEED_TAG>.jsonl (SEED_TAG '' for scenes 3000000-29, '_3000030' for 3000030-59)."""
import json, os, sys

TASKS = ["stack", "nut_round", "kit_hexagon", "drawer_open", "bowl_in_drawer", "itch_scratch", "drinking"]
d, seed_tag, tags = sys.argv[1], sys.argv[2], sys.argv[3:]
print("| task | " + " | ".join(tags) + " |")
print("|---|" + "---|" * len(tags))
total = {t: [0, 0, 0.0] for t in tags}  # over the tasks every tag ran
for task in TASKS:
    cells, runs = [], []
    for tag in tags:
        path = os.path.join(d, f"{task}_{tag}{seed_tag}.jsonl")
        rows = [json.loads(line) for line in open(path)] if os.path.exists(path) else []
        runs.append(rows)
        ok, man = sum(r["success"] for r in rows), sum(r["manual"] for r in rows)
        cells.append(f"{ok}/{len(rows)}, {man / len(rows):.1f} s" if rows else "–")
    if all(runs):
        for tag, rows in zip(tags, runs):
            total[tag][0] += sum(r["success"] for r in rows)
            total[tag][1] += len(rows)
            total[tag][2] += sum(r["manual"] for r in rows)
    print(f"| {task} | " + " | ".join(cells) + " |")
cells = [f"**{ok}/{n}**, {man / n:.2f} s" if n else "–" for ok, n, man in total.values()]
print("| tasks all ran | " + " | ".join(cells) + " |")
