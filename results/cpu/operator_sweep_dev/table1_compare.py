"""usage: table1_compare.py BASE_DIR NEW_DIR: per task, the assistive success and manual time of two Table 1
runs (DIR/<task>/results.json, episodes.csv), the scenes gained and lost, and the A-G averages."""
import csv, json, os, sys

TASKS = ["stack", "nut_round", "kit_hexagon", "drawer_open", "bowl_in_drawer", "itch_scratch", "drinking"]


def cell(d, task):
    return json.load(open(os.path.join(d, task, "results.json")))["tasks"][task]["assistive"]


def wins(d, task):
    return {int(r["seed"]): r["success"] == "True" for r in csv.DictReader(open(os.path.join(d, task, "episodes.csv")))}


base, new = sys.argv[1], sys.argv[2]
print("| task | base success | new success | base manual (s) | new manual (s) | gained | lost |")
print("|---|---|---|---|---|---|---|")
sums = [0.0] * 4
for task in TASKS:
    a, b = cell(base, task), cell(new, task)
    wa, wb = wins(base, task), wins(new, task)
    gained = [s for s in wb if wb[s] and not wa[s]]
    lost = [s for s in wb if wa[s] and not wb[s]]
    row = [a["success_rate"], b["success_rate"], a["manual_time_s"], b["manual_time_s"]]
    sums = [x + y for x, y in zip(sums, row)]
    print(f"| {task} | {row[0]:.2f} | {row[1]:.2f} | {row[2]:.1f} | {row[3]:.1f} | {len(gained)} | {len(lost)} |")
n = len(TASKS)
print(f"| average | {sums[0] / n:.2f} | {sums[1] / n:.2f} | {sums[2] / n:.1f} | {sums[3] / n:.1f} | | |")
