"""How good is a model's forecast on its own training demonstrations, by how much past it has seen?

    .venv/bin/python scripts/forecast_by_past.py CKPT --data DEMOS.hdf5 [--pasts 1 20 40] [--demos 3]
        [--ahead 0 20 40 60 79]

For each of the first ``--demos`` training demonstrations and each past length P, the model forecasts from the
demonstration's first P steps (as the rollout does P steps into an episode), and the script prints the
forecast end effector's distance to where the demonstration's really was, and the height error, ``--ahead``
steps into the forecast, and how far the forecast's first action target is from the hand (the demonstration's
next target, for comparison). A rollout's first forecasts have a past of 1 step; with T_e = 40 the robot carries
out 40 steps of that forecast before it forecasts again.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.forecast import Forecaster


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, required=True, help="the demonstrations the model was trained on")
    ap.add_argument("--pasts", nargs="+", type=int, default=[1, 20, 40])
    ap.add_argument("--demos", type=int, default=3)
    ap.add_argument("--ahead", nargs="+", type=int, default=[0, 20, 40, 60, 79])
    args = ap.parse_args()
    torch.set_num_threads(1)
    forecaster = Forecaster.load(args.checkpoint)
    with EpisodeStore.open(args.data) as store:
        episodes = list(store.episodes("train"))[: args.demos]
    for past in args.pasts:
        for i, ep in enumerate(episodes):
            history = forecaster.new_history()
            history.extend(ep.state_vec[:past], ep.action_vec[:past])
            f = forecaster.forecast(history)
            ks = [k for k in args.ahead if k < len(f) and past + k < len(ep.state_vec)]
            truth = ep.state_vec[[past + k for k in ks], :3]
            err = 1000 * np.linalg.norm(f.states[ks, :3] - truth, axis=1)
            dz = 1000 * (f.states[ks, 2] - truth[:, 2])
            # the first action the robot would execute: how far its target is from the hand, against the demo's
            hand = ep.state_vec[past - 1, :3]
            lead = 1000 * np.linalg.norm(f.actions[0, :3] - hand)
            demo_lead = 1000 * np.linalg.norm(ep.action_vec[past, :3] - hand)
            print(
                f"demo {i}, past {past:3d}: EE error (mm) at +{ks}: {np.round(err).astype(int).tolist()}, "
                f"height error {np.round(dz).astype(int).tolist()}; first target {lead:.0f} mm from the hand "
                f"(the demo's {demo_lead:.0f} mm)"
            )


if __name__ == "__main__":
    main()
