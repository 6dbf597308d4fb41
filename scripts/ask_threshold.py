"""Pick the ask-for-help threshold on TRAINING seeds (never the evaluation seeds), ThriftyDAgger-style.

Runs assistive episodes (the simulated operator, no asking) on the given training seeds with a forecaster that
estimates its spread, and records the ask-for-help score (``AskForHelp.score``: the largest spread over the
next 40 steps) of every forecast made while the robot drove. The threshold is the ``--quantile`` of those scores:
the robot would have asked on that fraction of its forecasts. Also checks on the checkpoint's validation
windows that the spread correlates with the actual forecast error.

    .venv/bin/python scripts/ask_threshold.py --checkpoint checkpoints/cpu/stack_scratch --data runs/ship/stack.hdf5 \
        --seeds 0 35 --out results/uncertainty/calibration.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.eval.harness import eval_operator
from assistive_teleop.eval.uncertainty import spread_vs_error
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim import make_task
from assistive_teleop.teleop.help import AskForHelp
from assistive_teleop.teleop.operator import run_assisted


class _LoggingController(ForecastController):
    """Records the help score of every fresh forecast."""

    def __init__(self, *a, rule: AskForHelp, **kw) -> None:  # type: ignore[no-untyped-def]
        super().__init__(*a, **kw)
        self.rule = rule
        self.scores: list[float] = []

    def forecast(self):
        fresh = self._forecast_is_stale()
        f = super().forecast()
        if fresh:
            score = self.rule.score(f)
            if score is None:
                raise RuntimeError("the forecast has no spread: load the forecaster with uncertainty=True")
            self.scores.append(score)
        return f


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="the checkpoint's training store (its 'valid' split is used)")
    ap.add_argument("--task", default="stack")
    ap.add_argument("--seeds", type=int, nargs=2, default=(0, 35), help="training seeds [lo, hi)")
    ap.add_argument("--quantile", type=float, default=0.95)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    torch.set_num_threads(1)
    fc = Forecaster.load(args.checkpoint, uncertainty=True)
    with EpisodeStore.open(args.data) as st:
        valid = [e for e in st.episodes("valid") if e.success]
    corr = {w: spread_vs_error(fc, valid, stride=5, window=w) for w in (10, 40)}
    print(json.dumps({w: (c["per_forecast"], c["per_step"]) for w, c in corr.items()}), flush=True)
    task = make_task(args.task, seed=0)
    rule = AskForHelp(threshold=1.0)
    scores, eps = [], []
    t0 = time.time()
    for seed in range(*args.seeds):
        ctl = _LoggingController(fc, t_execute=10, rule=rule)
        op = eval_operator(task, args.task, seed)
        r = run_assisted(task, ctl, op, seed)
        scores += ctl.scores
        eps.append({"seed": seed, "success": r.success, "manual_time_s": r.manual_time_s, "forecasts": len(ctl.scores)})
        print(seed, r.success, r.manual_time_s, len(ctl.scores), f"{time.time() - t0:.0f}s", flush=True)
    s = np.asarray(scores)
    out = {
        "checkpoint": args.checkpoint,
        "seeds": list(args.seeds),
        "quantile": args.quantile,
        "threshold_m": float(np.quantile(s, args.quantile)),
        "score_quantiles_m": {str(q): float(np.quantile(s, q)) for q in (0.5, 0.75, 0.9, 0.95, 0.975, 0.99)},
        "forecasts": len(s),
        "training_seed_assistive": {
            "success_rate": float(np.mean([e["success"] for e in eps])),
            "manual_time_s": float(np.mean([e["manual_time_s"] for e in eps])),
        },
        "validation_correlation": {str(w): c for w, c in corr.items()},
        "episodes": eps,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({k: out[k] for k in ("threshold_m", "score_quantiles_m", "training_seed_assistive")}))


if __name__ == "__main__":
    main()
