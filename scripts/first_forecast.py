"""Does the first forecast of an episode head for the object? Its error at the expert's grasp, per checkpoint.

    .venv/bin/python scripts/first_forecast.py TASK CKPT [CKPT ...] [--seeds 3000000 3000015] [--json F]

For each scene the task's expert runs until it first commands the gripper closed; that step and where the
hand was are the grasp. Each checkpoint forecasts once from the scene's first observed step (the hold action
a rollout starts with) and the forecast end-effector position at the grasp step is compared with the
expert's. Printed per checkpoint: the mean error, the error of always predicting the mean displacement
(a model that ignores the scene does no better), and the correlation per axis between forecast and true
displacement. Session 5 measured (16 dev scenes): stack 23 mm against 44 for the mean (correlation 0.96 /
0.99 in x / y), nut 28 vs 78, drawer 16 vs 88, drinking 78 vs 35 (the mug's place is not tracked at all).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from assistive_teleop.experts import make_expert
from assistive_teleop.forecast import Forecaster
from assistive_teleop.sim import make_task


def grasp_of_expert(task_name: str, task, seed: int) -> tuple[np.ndarray, int, np.ndarray] | None:  # type: ignore[no-untyped-def]
    """(first state, grasp step, hand position at the grasp) of the expert's run on ``seed``; None if no grasp."""
    first = state = task.reset(seed)
    expert = make_expert(task_name, seed)
    expert.reset(task)
    for t in range(task.horizon):
        action = expert.act(task)
        if action[7] > 0.5:
            return first, t, state[:3].copy()
        state = task.step(action)
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task")
    ap.add_argument("checkpoints", nargs="+", type=Path)
    ap.add_argument("--seeds", nargs=2, type=int, default=[3000000, 3000015], metavar=("FIRST", "LAST"))
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    task = make_task(args.task, seed=args.seeds[0])
    forecasters = [Forecaster.load(c) for c in args.checkpoints]
    true, pred = [], []
    for seed in range(args.seeds[0], args.seeds[1] + 1):
        found = grasp_of_expert(args.task, task, seed)
        if found is None:
            continue
        first, step, hand = found
        task.reset(seed)
        true.append(hand - first[:3])
        row = []
        for fc in forecasters:
            h = fc.new_history()
            h.append(first, task.hold_action())
            f = fc.forecast(h)
            row.append(f.states[min(step, len(f) - 1), :3] - first[:3])
        pred.append(row)
    T, P = np.array(true), np.array(pred)  # (N, 3), (N, M, 3)
    baseline = float(np.linalg.norm(T - T.mean(0), axis=1).mean())
    report: dict[str, object] = {"task": args.task, "scenes": len(T), "mean_predictor_error_m": baseline}
    print(f"{args.task}: {len(T)} scenes; always predicting the mean displacement errs {1000 * baseline:.0f} mm")
    for i, ckpt in enumerate(args.checkpoints):
        err = float(np.linalg.norm(P[:, i] - T, axis=1).mean())
        corr = [float(np.corrcoef(P[:, i, j], T[:, j])[0, 1]) for j in range(3)]
        print(f"  {ckpt}: first-forecast error at the grasp {1000 * err:.0f} mm; correlation x/y/z {np.round(corr, 2)}")
        report[str(ckpt)] = {"error_m": err, "correlation_xyz": corr}
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
