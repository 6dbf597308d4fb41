"""Does the model read the phase from the distance travelled? Autonomous success with the travel offset.

    .venv/bin/python scripts/travel_offset.py CKPT TASK --seeds 3000000 3000029 --offsets 0 0.7 1.5 [--json F]

The positional embedding counts the end effector's travel from the episode's first step. This starts that
count at OFFSET metres instead of 0, as if the hand had wandered that far before the episode, and runs
autonomous rollouts on the same scenes. If success falls, the model uses the distance as a phase clock.
"""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path

from assistive_teleop.forecast import Forecaster, History
from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
from assistive_teleop.sim import make_task


class OffsetHistory(History):
    def __init__(self, offset: float) -> None:
        super().__init__()
        self.offset = offset

    def append(self, state, action) -> None:  # type: ignore[no-untyped-def]
        super().append(state, action)
        if len(self._travel) == 1:
            self._travel[0] = self.offset


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint")
    ap.add_argument("task")
    ap.add_argument("--seeds", type=int, nargs=2, default=(3000000, 3000029))
    ap.add_argument("--offsets", type=float, nargs="+", default=(0.0, 0.7, 1.5))
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    fc = Forecaster.load(args.checkpoint)
    task = make_task(args.task, args.seeds[0])
    out = {}
    for offset in args.offsets:
        fc.new_history = functools.partial(OffsetHistory, offset)  # type: ignore[method-assign]
        wins = 0
        seeds = range(args.seeds[0], args.seeds[1] + 1)
        for seed in seeds:
            wins += run_autonomous(task, ForecastController(fc), seed=seed).success
        out[str(offset)] = wins / len(seeds)
        print(f"offset {offset:4.2f} m: auto success {wins}/{len(seeds)}", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"checkpoint": args.checkpoint, "task": args.task, "seeds": args.seeds,
                                         "success": out}, indent=2))  # fmt: skip


if __name__ == "__main__":
    main()
