"""Where in an episode are a model's executed actions worst? Teacher-forced on demonstrations, by forecast point.

    .venv/bin/python scripts/forecast_points.py CKPT [CKPT ...] --data DEMOS.hdf5 [--split all|train|valid]
        [--points 1 11 21 31 51 81 121] [--episodes 12] [--t-execute 10] [--closed-loop] [--json OUT.json]

A rollout forecasts at steps 1, 1 + T_e, 1 + 2 T_e, ... (the first step holds the arm) and executes each
forecast's first T_e actions open loop. Here, at each forecast point c, the history is the demonstration's own
first c steps (states and actions), and the forecast's first T_e actions are compared with the ones the
demonstration took at steps c .. c + T_e - 1:

- ``action_mm``: the mean distance between their target positions, i.e. how far off the executed commands are;
- ``state_mm``: the same for the forecast end-effector positions against the demonstration's;
- ``command``: the fraction of those steps whose gripper command differs from the demonstration's.

On the demonstrations a model was trained on (``--split train``) this reads how well it has learned each part
of an episode, with no closed-loop drift; a point whose error is far above the others is where a rollout first
leaves the demonstrations. Points that leave fewer than T_e steps of an episode are skipped for it.

``--closed-loop`` also lets the model drive the demonstration's own scene (its seed), as an autonomous rollout
does, and reads at each point ``drift_mm``, how far the rollout's end effector already was from the
demonstration's at step c - 1 (the last step its forecast there observed), and ``action_mm``, how far the actions
it then executed at steps c .. c + T_e - 1 were from the demonstration's. Next to the teacher-forced error at the
same point this tells a model that is wrong on the demonstrations' own histories from one that is right on them
and amplifies a small drift of its own. Which half of its own history leads it off is read from two mixed
histories at each point, forecast again and compared with the demonstration's actions the same way:
``own_states_demo_actions_mm`` (the states the rollout observed, the actions the demonstration took) and
``demo_states_own_actions_mm`` (the demonstration's states, the rollout's own earlier forecast actions).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.forecaster import Forecast
from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
from assistive_teleop.sim import make_task
from assistive_teleop.sim.base import Task

POINTS = (1, 11, 21, 31, 51, 81, 121)


def _mean_mm(a: np.ndarray, b: np.ndarray) -> float:
    return 1000 * float(np.linalg.norm(a - b, axis=1).mean())


def _forecast_after(forecaster: Forecaster, states: np.ndarray, actions: np.ndarray, c: int) -> Forecast:
    """The forecast from a history of the first ``c`` steps of ``states`` and ``actions``."""
    history = forecaster.new_history()
    history.extend(states[:c], actions[:c])
    return forecaster.forecast(history)


def point_errors(
    forecaster: Forecaster, episodes: Sequence[Episode], points: Sequence[int], t_execute: int = spec.T_EXECUTE
) -> dict[int, dict[str, list[float]]]:
    """Per forecast point c: the per-episode ``action_mm``, ``state_mm`` and ``command`` (module docstring)."""
    out: dict[int, dict[str, list[float]]] = {c: {"action_mm": [], "state_mm": [], "command": []} for c in points}
    g = spec.ACTION_GRIPPER.start
    for ep in episodes:
        states, actions = ep.state_vec, ep.action_vec
        for c in points:
            if c < 1 or c + t_execute > len(ep):
                continue
            f = _forecast_after(forecaster, states, actions, c)
            done = slice(c, c + t_execute)
            row = out[c]
            row["action_mm"].append(_mean_mm(f.actions[:t_execute, :3], actions[done, :3]))
            row["state_mm"].append(_mean_mm(f.states[:t_execute, :3], states[done, :3]))
            row["command"].append(float(np.mean(f.actions[:t_execute, g] != (actions[done, g] > 0.5))))
    return out


def closed_loop_errors(
    forecaster: Forecaster, episodes: Sequence[Episode], points: Sequence[int], t_execute: int = spec.T_EXECUTE
) -> dict[int, dict[str, list[float]]]:
    """Per point c: the per-episode ``drift_mm`` and ``action_mm`` of a rollout on the episode's own scene, and the
    executed-action errors of the two mixed histories (module docstring)."""
    mixed = ("own_states_demo_actions_mm", "demo_states_own_actions_mm")
    out: dict[int, dict[str, list[float]]] = {c: {k: [] for k in ("drift_mm", "action_mm", *mixed)} for c in points}
    controller = ForecastController(forecaster, t_execute=t_execute)
    tasks: dict[str, Task] = {}  # one simulator per task, reset to each episode's seed
    try:
        for ep in episodes:
            if ep.task not in tasks:
                tasks[ep.task] = make_task(ep.task, seed=ep.seed)
            steps: list[tuple[np.ndarray, np.ndarray]] = []
            n = min(len(ep), max(points) + t_execute)
            record = lambda s, a, m, steps=steps: steps.append((s.copy(), a.copy()))  # noqa: E731
            run_autonomous(tasks[ep.task], controller, ep.seed, max_steps=n, on_step=record)
            got_s, got_a = (np.array(x) for x in zip(*steps, strict=True))
            for c in points:
                if c < 1 or c + t_execute > min(len(ep), len(got_a)):  # the demo is over, or the rollout solved it
                    continue
                done = slice(c, c + t_execute)
                out[c]["drift_mm"].append(1000 * float(np.linalg.norm(got_s[c - 1, :3] - ep.state_vec[c - 1, :3])))
                out[c]["action_mm"].append(_mean_mm(got_a[done, :3], ep.action_vec[done, :3]))
                for key, (hs, ha) in zip(mixed, ((got_s, ep.action_vec), (ep.state_vec, got_a)), strict=True):
                    f = _forecast_after(forecaster, hs, ha, c)
                    out[c][key].append(_mean_mm(f.actions[:t_execute, :3], ep.action_vec[done, :3]))
    finally:
        for task in tasks.values():
            task.close()
    return out


def summary(errors: dict[int, dict[str, list[float]]]) -> list[dict[str, Any]]:
    """One row per point with episodes: its mean and median of each measure."""
    rows = []
    for c, m in errors.items():
        if not m["action_mm"]:
            continue
        row: dict[str, Any] = {"point": c, "episodes": len(m["action_mm"])}
        for k, v in m.items():
            row[k] = float(np.mean(v))
            row[f"{k}_p50"] = float(np.median(v))
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoints", type=Path, nargs="+")
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--split", choices=("all", "train", "valid"), default="all")
    ap.add_argument("--points", type=int, nargs="+", default=list(POINTS))
    ap.add_argument("--episodes", type=int, default=12, help="the first N episodes of the split")
    ap.add_argument("--t-execute", type=int, default=spec.T_EXECUTE)
    ap.add_argument("--closed-loop", action="store_true", help="also roll out on each episode's own scene")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with EpisodeStore.open(args.data) as store:
        episodes = list(store.episodes(args.split))[: args.episodes]
    report = []
    for ckpt in args.checkpoints:
        forecaster = Forecaster.load(ckpt)
        rows = summary(point_errors(forecaster, episodes, args.points, args.t_execute))
        entry: dict[str, Any] = {"checkpoint": str(ckpt), "rows": rows}
        print(f"{ckpt} ({len(episodes)} {args.split} episodes of {args.data}), teacher-forced:")
        for r in rows:
            print(
                f"  c {r['point']:4d}: executed actions {r['action_mm']:5.1f} mm (median {r['action_mm_p50']:5.1f}), "
                f"EE {r['state_mm']:5.1f} mm, gripper command differs on {r['command']:.2f} of the steps "
                f"({r['episodes']} episodes)"
            )
        if args.closed_loop:
            entry["closed_loop"] = loop = summary(closed_loop_errors(forecaster, episodes, args.points, args.t_execute))
            print("  closed loop, on each episode's own scene:")
            for r in loop:
                print(
                    f"  c {r['point']:4d}: drifted {r['drift_mm']:5.1f} mm by then, executed actions "
                    f"{r['action_mm']:5.1f} mm (median {r['action_mm_p50']:5.1f}); from its own states and the demo's "
                    f"actions {r['own_states_demo_actions_mm']:5.1f} mm, from the demo's states and its own actions "
                    f"{r['demo_states_own_actions_mm']:5.1f} mm ({r['episodes']} episodes)"
                )
        report.append(entry)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        meta = {"data": str(args.data), "split": args.split, "t_execute": args.t_execute, "episodes": len(episodes)}
        args.json.write_text(json.dumps({**meta, "checkpoints": report}, indent=2) + "\n")


if __name__ == "__main__":
    main()
