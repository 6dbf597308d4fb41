"""Does each new forecast postpone the next gripper change? The drift of the predicted event between re-plans.

    .venv/bin/python scripts/replan_drift.py TASK CKPT [CKPT ...] --seeds 1100000 1100004 [--json F]

During an autonomous rollout, every forecast predicts when the gripper command next flips (for stack: the
release of the carried block). Between two successive forecasts T_e = 10 steps apart, a model whose plan holds
moves that predicted step by 0; one whose plan is late every time moves it by up to 10 (the event slides
along with time and never comes). This prints, per checkpoint, the median and mean move per re-plan and the
fraction of re-plans that postpone it by 8 steps or more (results/cpu/continual_v7/).
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from assistive_teleop import spec
from assistive_teleop.forecast import Forecast, Forecaster, History
from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
from assistive_teleop.sim import make_task

G = spec.ACTION_GRIPPER.start


class _Recording(Forecaster):
    """A forecaster that notes, per forecast, (episode step, predicted step of the next command flip)."""

    events: list[tuple[int, int | None]]

    def forecast(self, history: History) -> Forecast:
        f = super().forecast(history)
        current = history.last(1)[1][0, G] > 0.5
        flips = np.flatnonzero((f.actions[:, G] > 0.5) != current)
        self.events.append((len(history), None if flips.size == 0 else len(history) + int(flips[0])))
        return f


def flip_moves(events: list[tuple[int, int | None]], t_execute: int) -> list[int]:
    """How far the predicted flip step moved between forecasts exactly ``t_execute`` steps apart, both of
    which predicted one."""
    pts = [(t, k) for t, k in events if k is not None]
    return [b - a for (ta, a), (tb, b) in itertools.pairwise(pts) if tb - ta == t_execute]


def drift(task_name: str, checkpoint: str, seeds: range, t_execute: int = 10) -> dict[str, float | int | None]:
    task = make_task(task_name, seeds[0])
    fc = _Recording.load(checkpoint)
    assert isinstance(fc, _Recording)
    moves: list[int] = []
    successes = 0
    try:
        for seed in seeds:
            fc.events = []
            successes += run_autonomous(task, ForecastController(fc, t_execute=t_execute), seed).success
            moves += flip_moves(fc.events, t_execute)
    finally:
        task.close()
    m = np.asarray(moves, dtype=float)
    return {
        "success": successes,
        "episodes": len(seeds),
        "replans": len(m),
        "median_move": float(np.median(m)) if len(m) else None,
        "mean_move": round(float(m.mean()), 2) if len(m) else None,
        "postponed_8_or_more": round(float((m >= 8).mean()), 3) if len(m) else None,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task")
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--seeds", type=int, nargs=2, required=True, metavar=("FIRST", "LAST"))
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    seeds = range(args.seeds[0], args.seeds[1] + 1)
    out = {ck: drift(args.task, ck, seeds) for ck in args.checkpoints}
    for ck, r in out.items():
        print(ck, r)
    if args.json is not None:
        args.json.write_text(json.dumps({"task": args.task, "seeds": args.seeds, "results": out}, indent=2) + "\n")


if __name__ == "__main__":
    main()
