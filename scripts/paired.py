"""Two evaluations of the same scenes compared scene by scene.

    python scripts/paired.py A/episodes.csv B/episodes.csv [--mode auto_pretrained]

Both files are `eval`'s per-episode rows. For each task, on the seeds both evaluated in the mode: the successes
of A and of B, how many scenes both solved, how many only A and only B did, the exact two-sided McNemar p-value
on those discordant scenes (a sign test: under "no difference" each is A's or B's with probability 1/2), and
the mean forward passes per episode of each. Two settings that solve different scenes by chance show about as
many "only A" as "only B"; p is the chance of a split at least this lopsided.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from math import comb
from pathlib import Path

from assistive_teleop.eval.harness import EpisodeResult
from assistive_teleop.eval.report import read_episodes


def sign_test(k: int, n: int) -> float:
    """Two-sided exact binomial p-value of k of n discordant pairs going one way, at p = 1/2."""
    if n == 0:
        return 1.0
    tail = sum(comb(n, i) for i in range(min(k, n - k) + 1)) / 2**n
    return min(1.0, 2 * tail)


def compare(a: Sequence[EpisodeResult], b: Sequence[EpisodeResult], mode: str) -> dict[str, dict[str, float]]:
    """Per task, on the (task, seed) pairs both evaluated in ``mode``: successes, overlaps, p and forward passes."""
    by_a = {(r.task, r.seed): r for r in a if r.mode == mode}
    by_b = {(r.task, r.seed): r for r in b if r.mode == mode}
    shared = sorted(by_a.keys() & by_b.keys())
    if not shared:
        raise ValueError(f"the two evaluations share no (task, seed) in mode {mode!r}: nothing to compare")
    out = {}
    for task in sorted({t for t, _ in shared}):
        pairs = [(by_a[k], by_b[k]) for k in shared if k[0] == task]
        only_a = sum(x.success and not y.success for x, y in pairs)
        only_b = sum(y.success and not x.success for x, y in pairs)
        out[task] = {
            "scenes": len(pairs),
            "a": sum(x.success for x, _ in pairs),
            "b": sum(y.success for _, y in pairs),
            "both": sum(x.success and y.success for x, y in pairs),
            "only_a": only_a,
            "only_b": only_b,
            "p": sign_test(only_a, only_a + only_b),
            "fwd_a": sum(x.forward_passes for x, _ in pairs) / len(pairs),
            "fwd_b": sum(y.forward_passes for _, y in pairs) / len(pairs),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--mode", default="auto_pretrained")
    args = ap.parse_args()
    try:
        rows = compare(read_episodes(args.a), read_episodes(args.b), args.mode)
    except ValueError as e:
        raise SystemExit(f"{args.a} vs {args.b}: {e}") from None
    print("task | scenes | A | B | both | only A | only B | p | fwd/ep A | fwd/ep B")
    for task, r in rows.items():
        print(
            f"{task} | {r['scenes']} | {r['a']} | {r['b']} | {r['both']} | {r['only_a']} | {r['only_b']} | "
            f"{r['p']:.3f} | {r['fwd_a']:.1f} | {r['fwd_b']:.1f}"
        )


if __name__ == "__main__":
    main()
