"""Does the forecast follow the object? A counterfactual on the model's own training demonstrations.

    .venv/bin/python scripts/object_gain.py TASK CKPT [CKPT ...] --data DEMOS.hdf5 [--episodes 8] [--json F]

For each demonstration and each observed past of k steps before the first close command, the entity that is
grasped first (entity 0: the block, the nut, the drawer handle) is moved by 3 cm in the world, along x and then
along y, in every observed state (its slot is a pose in the end-effector frame, so the shift is rotated into
that frame step by step). The gain is how far the forecast end-effector position at the demonstration's close
step moves along the shift, per metre of shift. An expert goes where the object is: gain 1. A forecast that
ignores the object: gain 0.

Also printed: how far the forecast's first step is from the demonstration's state there (mm).

Session 7 (stack, 8 training demos, k = 1, 10, 20, 30; results/cpu/object_pointer/): the shipped model
`checkpoints/cpu/stack` 0.77, 0.73, 0.65, 0.64 -- a block 3 cm from where the demos usually had it is missed
by about 1 cm, and blocks vary by several cm, which is the 28-33 mm miss measured at its closes
(`scripts/close_timing.py`). The same fine-tuning with the object pointer (`--object-pointer`): 0.89-0.92.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from assistive_teleop import geometry, spec
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.forecast import Forecaster

SHIFTS = (np.array([0.03, 0.0, 0.0]), np.array([0.0, 0.03, 0.0]))


def shifted(states: np.ndarray, delta: np.ndarray, slot: int = 0) -> np.ndarray:
    """``states`` (k, 36) with entity ``slot`` moved by ``delta`` (3,) metres in the world frame."""
    out = states.copy()
    q = out[:, spec.STATE_EE_POSE][:, 3:]  # (k, 4) EE orientation, world frame
    pos = spec.object_slice(slot).start
    out[:, pos : pos + 3] += geometry.quat_rotate(geometry.quat_conjugate(q), np.broadcast_to(delta, (len(out), 3)))
    return out


def gains(
    fc: Forecaster, states: np.ndarray, actions: np.ndarray, pasts: tuple[int, ...]
) -> dict[int, tuple[float, float]]:
    """Per observed past k, for one demonstration: the mean gain over the two shifts, and how far (m) the
    unshifted forecast's first step is from the demonstration's state at that step (the step just observed
    at rollout: the end effector moves at most ~1 cm per step, so a good forecast is a few mm off)."""
    close = np.flatnonzero(actions[:, spec.ACTION_GRIPPER][:, 0] > 0.5)
    if not len(close):
        return {}
    c = int(close[0])
    out: dict[int, tuple[float, float]] = {}
    for k in pasts:
        if k >= c - 5:  # too close to the grasp to ask where it will be
            continue
        paths = []  # forecast EE positions (T_f, 3): unshifted, then one per shift
        for delta in (np.zeros(3), *SHIFTS):
            h = fc.new_history()
            h.extend(shifted(states[:k], delta), actions[:k])
            paths.append(fc.forecast(h).ee_positions)
        at_close = [p[min(c - k, len(p) - 1)] for p in paths]
        first = float(np.linalg.norm(paths[0][0] - states[k, :3]))
        gain = np.mean([np.dot(at_close[i + 1] - at_close[0], d) / np.dot(d, d) for i, d in enumerate(SHIFTS)])
        out[k] = (float(gain), first)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task")
    ap.add_argument("checkpoints", type=Path, nargs="+")
    ap.add_argument("--data", type=Path, required=True, help="the demonstrations the models were trained on")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--pasts", type=int, nargs="+", default=[1, 10, 20, 30])
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with EpisodeStore.open(args.data) as store:
        demos = [(ep.state_vec, ep.action_vec) for ep in store.episodes("train")][: args.episodes]
    report = {}
    for ckpt in args.checkpoints:
        fc = Forecaster.load(ckpt)
        per_k: dict[int, list[tuple[float, float]]] = {}
        for s, a in demos:
            for k, g in gains(fc, s, a, tuple(args.pasts)).items():
                per_k.setdefault(k, []).append(g)
        report[str(ckpt)] = {
            k: {"gain": float(np.mean([g for g, _ in v])), "first_step_mm": 1000 * float(np.mean([e for _, e in v]))}
            for k, v in sorted(per_k.items())
        }
        print(
            f"{ckpt}: by observed steps k, gain / first-step error "
            + ", ".join(f"k={k}: {r['gain']:.2f} / {r['first_step_mm']:.0f} mm" for k, r in report[str(ckpt)].items())
        )
    if args.json is not None:
        args.json.write_text(
            json.dumps({"task": args.task, "command": vars(args), "gain": report}, default=str, indent=2)
        )


if __name__ == "__main__":
    main()
