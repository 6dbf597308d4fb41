"""usage: compare_csv.py BASE/episodes.csv NEW/episodes.csv: successes, mean manual time, seeds gained and lost."""

import csv
import sys


def load(path):
    return {int(r["seed"]): r for r in csv.DictReader(open(path))}


base, new = load(sys.argv[1]), load(sys.argv[2])
seeds = sorted(set(base) & set(new))
ok = lambda d: sum(d[s]["success"] == "True" for s in seeds)  # noqa: E731
man = lambda d: sum(float(d[s]["manual_time_s"]) for s in seeds) / len(seeds)  # noqa: E731
gained = [s for s in seeds if new[s]["success"] == "True" and base[s]["success"] != "True"]
lost = [s for s in seeds if base[s]["success"] == "True" and new[s]["success"] != "True"]
print(
    f"{ok(base)} -> {ok(new)} of {len(seeds)}, manual {man(base):.2f} -> {man(new):.2f} s, gained {gained}, lost {lost}"
)
