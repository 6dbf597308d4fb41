"""Which object does a model's object pointer point at, before the grasp and after it? On its training demos.

    .venv/bin/python scripts/pointer_weights.py CKPT --data DEMOS.hdf5 [--pasts 1 40 80] [--demos 3]

For each of the first ``--demos`` training demonstrations and each past length P, the model forecasts from the
demonstration's first P steps, and the script reads the pointer of the *action target* (``pointer_parts``): its
gate, and the weight it gives each present entity, averaged over the forecast steps before the demonstration's
first close command and over those after it. A pointer that has learned the task points at the thing to grasp
(entity 0: the mug's straw tip, the tool, the nut's handle) before the close and at the goal (entity 1) after it.
A model without the pointer is refused.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from assistive_teleop import spec
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.forecast import Forecaster
from assistive_teleop.model.network import pointer_parts


def split_by_close(values: np.ndarray, close: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Means over the forecast steps (axis 0) before index ``close`` and from it on; None for an empty part."""
    close = int(np.clip(close, 0, len(values)))
    before, after = values[:close], values[close:]
    return (before.mean(0) if len(before) else None), (after.mean(0) if len(after) else None)


def action_pointer(forecaster: Forecaster, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gate (T_f,) and slot weights (T_f, J) of the action target's pointer in the forecast from this past."""
    model = forecaster.model
    if model.pointer is None:
        raise SystemExit("this checkpoint has no object pointer (train with --object-pointer)")
    captured: list[torch.Tensor] = []
    hook = model.ln_f.register_forward_hook(lambda _m, _i, y: captured.append(y.detach().float()))
    try:
        history = forecaster.new_history()
        history.extend(states, actions)
        f = forecaster.forecast(history)
    finally:
        hook.remove()
    n, T = f.past_steps, forecaster.future_steps
    window = forecaster.past_steps + T if model.cfg.causal else n + T  # the forecaster's window length (its rule)
    y = captured[-1][:1]  # (1, T', C): the forecast's row, the window's last T' steps
    y = y[:, y.shape[1] - (window - n) :][:, :T]  # (1, T_f, C): steps n .. n + T_f - 1, the forecast
    with torch.no_grad():
        out = model.pointer(y).float()  # (1, T_f, 2 * W)
        seen = torch.as_tensor(history.last(1)[0], dtype=torch.float32)  # objects are EE-relative: window frame
        gate, w, _ = pointer_parts(out, seen, model.cfg.pointer_in_object_frame)
    return gate[0, :, 1, 0].double().numpy(), w[0, :, 1].double().numpy()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, required=True, help="the demonstrations the model was trained on")
    ap.add_argument("--pasts", nargs="+", type=int, default=[1, 40, 80])
    ap.add_argument("--demos", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(1)
    forecaster = Forecaster.load(args.checkpoint, fast=False)  # fp32, the network itself (hooks see it)
    with EpisodeStore.open(args.data) as store:
        episodes = list(store.episodes("train"))[: args.demos]
    rows: dict[str, list[np.ndarray]] = {"before": [], "after": []}
    gates: dict[str, list[float]] = {"before": [], "after": []}
    for past in args.pasts:
        for i, ep in enumerate(episodes):
            closes = np.flatnonzero(ep.action_vec[:, spec.ACTION_GRIPPER][:, 0] > 0.5)
            if past >= len(ep) or not len(closes):
                continue
            gate, w = action_pointer(forecaster, ep.state_vec[:past], ep.action_vec[:past])
            present = np.linalg.norm(ep.state_vec[past - 1, spec.STATE_OBJECTS].reshape(-1, 7)[:, 3:], axis=1) > 1e-6
            k = int(closes[0]) - past  # the demo's first close, as a forecast index
            parts = []
            (g_before, g_after), (w_before, w_after) = split_by_close(gate, k), split_by_close(w, k)
            for name, g, weights in (("before", g_before, w_before), ("after", g_after, w_after)):
                if g is None or weights is None:
                    continue
                rows[name].append(weights[present])
                gates[name].append(float(g))
                parts.append(f"{name} the close: gate {g:.2f}, weights {np.round(weights[present], 2).tolist()}")
            print(f"demo {i}, past {past:3d} (demo closes at +{k}): " + "; ".join(parts))
    for name, ws in rows.items():
        if ws:
            mean, gate_mean = np.round(np.mean(ws, 0), 2).tolist(), np.mean(gates[name])
            print(f"forecast steps {name} the demo's close: mean gate {gate_mean:.2f}, mean weight per entity {mean}")


if __name__ == "__main__":
    main()
