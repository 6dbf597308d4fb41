"""usage: compare_tip.py BASELINE.jsonl NEW.jsonl: per-scene success of two sweep.py runs, the scenes where they differ."""
import json, sys
def load(p):
    return {r["seed"]: r for r in map(json.loads, open(p))}
base, new = load(sys.argv[1]), load(sys.argv[2])
common = sorted(set(base) & set(new))
b = sum(base[s]["success"] for s in common); n = sum(new[s]["success"] for s in common)
print(f"{len(common)} seeds: base {b} new {n}")
for s in common:
    if base[s]["success"] != new[s]["success"]:
        print(s, "base", base[s]["success"], "new", new[s]["success"], new[s]["reasons"])
