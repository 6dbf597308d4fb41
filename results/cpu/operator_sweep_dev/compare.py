"""usage: compare.py BASE.jsonl NEW.jsonl .. : successes, mean manual time, and the seeds gained and lost."""
import json, sys


def load(path):
    return {r["seed"]: r for r in map(json.loads, open(path))}


base = load(sys.argv[1])
for path in sys.argv[2:]:
    new = load(path)
    seeds = sorted(set(base) & set(new))
    ok = lambda d: sum(d[s]["success"] for s in seeds)
    man = lambda d: sum(d[s]["manual"] for s in seeds) / len(seeds)
    gained = [s for s in seeds if new[s]["success"] and not base[s]["success"]]
    lost = [s for s in seeds if base[s]["success"] and not new[s]["success"]]
    print(f"{path}: {ok(base)} -> {ok(new)} of {len(seeds)}, manual {man(base):.2f} -> {man(new):.2f} s, "
          f"gained {gained}, lost {lost}")
