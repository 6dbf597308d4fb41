"""A checkpoint's loss terms on episode stores, split by who controlled the predicted (future) steps.

Used to find out why fine-tuning on assisted episodes hurt (results/cpu/continual/README.md): a model that
fits its demonstrations may still disagree with what the person did in the collected episodes, and with its
own executed steps.

    .venv/bin/python scripts/loss_by_mode.py CKPT STORE.hdf5 [STORE2.hdf5 ...] [--windows 256] [--json OUT] \
        [--takeover-context N]

For each store (its train split): the terms over every future step, then over the robot's steps only and the
human's steps only (demonstration steps always count, so a store of demonstrations gives the same three
rows). Same windows (seed 0) for every checkpoint. ``--takeover-context N`` cuts each assisted episode to start N
steps before its first take-over, as ``finetune --takeover-context N`` does (N = 0: the windows' pasts hold no
robot step before the take-over).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import torch

from assistive_teleop.data.windows import StepWeights
from assistive_teleop.train.checkpoint import load_checkpoint
from assistive_teleop.train.command import load_episodes
from assistive_teleop.train.loop import _fixed_windows, evaluate
from assistive_teleop.train.presets import get_preset

ONLY = {
    "all": StepWeights(human=1.0, robot=1.0, pre_intervention_s=0.0),
    "robot": StepWeights(human=0.0, robot=1.0, pre_intervention_s=0.0),
    "human": StepWeights(human=1.0, robot=0.0, pre_intervention_s=0.0),
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("stores", nargs="+")
    p.add_argument("--windows", type=int, default=256)
    p.add_argument("--json", default=None)
    p.add_argument("--takeover-context", type=int, default=None)
    args = p.parse_args()
    torch.set_num_threads(1)
    model = load_checkpoint(args.checkpoint).model
    base = get_preset("cpu")
    out: dict[str, dict[str, dict[str, float]]] = {}
    for path in args.stores:
        episodes, _ = load_episodes((Path(path),), takeover_context=args.takeover_context)
        out[path] = {}
        for name, weights in ONLY.items():
            preset = replace(base, step_weights=weights)
            windows = _fixed_windows(episodes, preset, args.windows, seed=0)
            if sum(float(w.loss_weight.sum()) for w in windows) == 0:
                continue  # e.g. no human steps in a store of demonstrations
            terms = evaluate(model, windows, preset)
            out[path][name] = {k: round(v, 4) for k, v in terms.items()}
            print(f"{path} [{name} steps] " + " ".join(f"{k}={v:.3f}" for k, v in terms.items()))
    if args.json:
        with open(args.json, "w") as f:
            record = {"checkpoint": args.checkpoint, "windows": args.windows, "takeover_context": args.takeover_context}
            json.dump({**record, "stores": out}, f, indent=1)


if __name__ == "__main__":
    main()
