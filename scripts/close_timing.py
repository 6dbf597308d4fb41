"""When and where does a model close the gripper, against its demonstrations? A check for a clock shortcut.

    .venv/bin/python scripts/close_timing.py TASK CKPT --data DEMOS.hdf5 [--seeds 3000000 3000019] [--t-execute 10]

Runs the checkpoint autonomously on each scene and records its first close command: the episode step, and
how far the first entity (the object to grasp: the block, the nut's handle, the drawer handle) was from the
end effector then. The same is read from the demonstrations. An expert closes when the object is between
the fingers, whenever that is; a model that closes at nearly the same step in every scene, near or far, has
learned *when* the demonstrations closed rather than *where*. Session 6 (stack, dev scenes 3000000-19,
`checkpoints/cpu/stack`, results/cpu/clock_stack/): the 32 demos close at steps 39-73 (std 8.7), 2 mm (median)
from the block; the model at steps 52-66 (std 3.5), 15 mm away (max 36); its 7 misses all closed at steps
52-56, 28 mm away. Executing 2 actions per forecast instead of 10 did not move the close (step 52).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from assistive_teleop import spec
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
from assistive_teleop.sim import make_task


def first_close(states: np.ndarray, actions: np.ndarray) -> tuple[int, float] | None:
    """(step, distance in m from the end effector to entity 0) of the first close command; None if none."""
    closed = np.flatnonzero(actions[:, spec.ACTION_GRIPPER][:, 0] > 0.5)
    if not len(closed):
        return None
    t = int(closed[0])
    rel = states[t, spec.STATE_OBJECTS].reshape(spec.NUM_SLOTS, spec.POSE_DIM)[0, :3]
    return t, float(np.linalg.norm(rel))


def summary(rows: list[tuple[int, float]]) -> dict[str, float]:
    steps = np.array([r[0] for r in rows], dtype=float)
    dist = np.array([r[1] for r in rows]) * 1000
    return {
        "n": len(rows),
        "step_min": float(steps.min()),
        "step_max": float(steps.max()),
        "step_std": float(steps.std()),
        "dist_mm_p50": float(np.median(dist)),
        "dist_mm_max": float(dist.max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task")
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, required=True, help="the demonstrations the model was trained on")
    ap.add_argument("--seeds", nargs=2, type=int, default=[3000000, 3000019], metavar=("FIRST", "LAST"))
    ap.add_argument("--t-execute", type=int, default=10)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with EpisodeStore.open(args.data) as store:
        demos = [first_close(ep.state_vec, ep.action_vec) for ep in store.episodes("train")]
    controller = ForecastController(Forecaster.load(args.checkpoint), t_execute=args.t_execute)
    task = make_task(args.task, seed=args.seeds[0])
    model: list[tuple[int, float]] = []
    predicted: list[float] = []
    outcome: list[bool] = []
    for seed in range(args.seeds[0], args.seeds[1] + 1):
        states: list[np.ndarray] = []
        actions: list[np.ndarray] = []
        believed: list[float] = []  # per step: the distance to entity 0 that the executed forecast predicted

        def record(s: np.ndarray, a: np.ndarray, mode: int, states=states, actions=actions, believed=believed) -> None:  # type: ignore[no-untyped-def]
            states.append(s.copy())
            actions.append(a.copy())
            f = controller.last_forecast
            k = len(controller.history) - f.start_step if f is not None else -1
            rel = f.states[k, spec.STATE_OBJECTS][:3] if f is not None and 0 <= k < len(f) else np.full(3, np.nan)
            believed.append(float(np.linalg.norm(rel)))

        result = run_autonomous(task, controller, seed, on_step=record)
        found = first_close(np.array(states), np.array(actions))
        print(f"seed {seed}: success {result.success}, first close {found}", flush=True)
        if found is not None:
            model.append(found)
            predicted.append(believed[found[0]])
            outcome.append(result.success)
    report = {"demos": summary([d for d in demos if d is not None]), "model": summary(model)}
    misses = [m for m, ok in zip(model, outcome, strict=True) if not ok]
    if misses:
        report["model_failures"] = summary(misses)
    # Where the model thought the object would be when it closed: near 0 means it misjudged its own motion.
    report["model"]["predicted_mm_p50"] = float(np.median(predicted) * 1000)
    miss_pred = [p for p, ok in zip(predicted, outcome, strict=True) if not ok]
    if misses:
        report["model_failures"]["predicted_mm_p50"] = float(np.median(miss_pred) * 1000)
    for who, s in report.items():
        print(
            f"{who:15s} n {s['n']:3.0f}  close step {s['step_min']:.0f}-{s['step_max']:.0f} (std {s['step_std']:.1f})"
            f"  object {s['dist_mm_p50']:.0f} mm (max {s['dist_mm_max']:.0f}) away"
            + (f", forecast said {s['predicted_mm_p50']:.0f} mm" if "predicted_mm_p50" in s else "")
        )
    if args.json is not None:
        args.json.write_text(json.dumps({"command": vars(args), **report}, default=str, indent=2))


if __name__ == "__main__":
    main()
