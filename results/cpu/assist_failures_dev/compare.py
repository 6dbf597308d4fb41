"""Base against a variant, per task and dev block: successes, mean manual time, seeds gained and lost."""
import json, sys
from pathlib import Path
d = Path(sys.argv[1]); var = sys.argv[2]
BASE = {("itch_scratch", 3000000): "itch_scratch_base.jsonl", ("nut_round", 3000000): "nut_round_base.jsonl",
        ("kit_hexagon", 3000000): "kit_hexagon_base.jsonl", ("bowl_in_drawer", 3000000): "bowl_in_drawer_base.jsonl",
        ("drinking", 3000000): "drinking_base.jsonl"}
def load(f): return {r["seed"]: r for r in map(json.loads, open(d / f))}
for task in ("itch_scratch", "nut_round", "kit_hexagon", "bowl_in_drawer", "drinking", "stack", "drawer_open"):
    for s0 in (3000000, 3000030):
        b = BASE.get((task, s0), f"{task}_base_{s0}.jsonl"); v = f"{task}_{var}_{s0}.jsonl"
        if not (d / b).exists() or not (d / v).exists():
            continue
        rb, rv = load(b), load(v)
        seeds = sorted(set(rb) & set(rv))
        sb = sum(rb[s]["success"] for s in seeds); sv = sum(rv[s]["success"] for s in seeds)
        mb = sum(rb[s]["manual"] for s in seeds) / len(seeds); mv = sum(rv[s]["manual"] for s in seeds) / len(seeds)
        gained = [s for s in seeds if rv[s]["success"] and not rb[s]["success"]]
        lost = [s for s in seeds if rb[s]["success"] and not rv[s]["success"]]
        print(f"{task:15s} {s0}-{s0 + 29} n={len(seeds)} base {sb} -> {var} {sv}  manual {mb:.2f} -> {mv:.2f}  gained {gained} lost {lost}")
