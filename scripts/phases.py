"""Where does an autonomous episode go wrong: the grasp, the carry, or the last centimetres? Model against demos.

    .venv/bin/python scripts/phases.py TASK CKPT --data DEMOS.hdf5 [--seeds 3000000 3000019] [--t-execute 40]
        [--through-event N] [--json OUT.json]

For a two-entity task (entity 0 the thing to grasp or carry, entity 1 where it must go: straw tip and mouth,
tool tip and itch, nut handle and peg), per episode, from the state vectors alone:

- ``close``: the first close command's step, and where the hand was then *in entity 0's frame* (the grasp
  offset that an object-frame pointer must learn), with its distance to the nearest demonstration's grasp
  offset (``off_mm``), and where the commanded target was (a hand that lags its target: the target is right);
- ``moved``: how far entity 0 travelled in the world after that close (a grasped object is carried; one closed
  on beside stays put);
- ``gap``: the closest entity 0 came to entity 1 (mm), and at which step.

The same is read from the demonstrations (their ``off_mm`` is to the nearest *other* demonstration). A model
whose grasp offsets are as close to the demos' as the demos are to each other, whose objects move, and whose
gap stays large, fails in the carry; one with large ``off_mm`` and nothing moved fails at the grasp.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
from assistive_teleop.sim import make_task


def entity_world(states: np.ndarray, slot: int) -> np.ndarray:
    """World poses (T, 7) of entity ``slot`` from state vectors (T, 36), whose entities are in the EE frame."""
    return geo.pose_compose(states[:, spec.STATE_EE_POSE], states[:, spec.object_slice(slot)])


@dataclass
class Phases:
    success: bool
    close_step: int | None
    grasp_offset: list[float] | None  # the hand in entity 0's frame at the first close (m)
    target_offset: list[float] | None  # the commanded target pose there, in the same frame (m)
    moved_mm: float  # entity 0's largest displacement after the first close
    gap_mm: float  # closest entity 0 came to entity 1
    gap_step: int
    off_mm: float | None = None  # distance of grasp_offset to the nearest reference grasp offset


def phases(states: np.ndarray, actions: np.ndarray, success: bool) -> Phases:
    obj, goal = entity_world(states, 0), entity_world(states, 1)
    gaps = np.linalg.norm(obj[:, :3] - goal[:, :3], axis=1)
    closed = np.flatnonzero(actions[:, spec.ACTION_GRIPPER][:, 0] > 0.5)
    t = int(closed[0]) if len(closed) else None
    offset = target = moved = None
    if t is not None:
        offset = geo.relative_pose(obj[t], states[t, spec.STATE_EE_POSE])[:3]
        target = geo.relative_pose(obj[t], actions[t, spec.ACTION_POSE])[:3]
        moved = float(np.max(np.linalg.norm(obj[t:, :3] - obj[t, :3], axis=1)))
    return Phases(
        success=success,
        close_step=t,
        grasp_offset=None if offset is None else [float(x) for x in offset],
        target_offset=None if target is None else [float(x) for x in target],
        moved_mm=1000 * (moved or 0.0),
        gap_mm=float(1000 * gaps.min()),
        gap_step=int(gaps.argmin()),
    )


def nearest_mm(offset: list[float] | None, refs: list[np.ndarray]) -> float | None:
    if offset is None or not refs:
        return None
    return float(1000 * min(np.linalg.norm(np.asarray(offset) - r) for r in refs))


def _mm(v: list[float] | None) -> str:
    return "-" if v is None else " ".join(f"{1000 * x:+.0f}" for x in v)


def summary(rows: list[Phases]) -> dict[str, float]:
    def med(xs: list[float]) -> float:
        return float(np.median(xs)) if xs else float("nan")

    closes = [r for r in rows if r.close_step is not None]
    steps = [float(r.close_step) for r in rows if r.close_step is not None]
    return {
        "n": len(rows),
        "success": float(np.mean([r.success for r in rows])),
        "closed": len(closes),
        "close_step_p50": med(steps),
        "off_mm_p50": med([r.off_mm for r in closes if r.off_mm is not None]),
        "moved_mm_p50": med([r.moved_mm for r in closes]),
        "gap_mm_p50": med([r.gap_mm for r in rows]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task")
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, required=True, help="the demonstrations the model was trained on")
    ap.add_argument("--seeds", nargs=2, type=int, default=[3000000, 3000019], metavar=("FIRST", "LAST"))
    ap.add_argument("--t-execute", type=int, default=10)
    ap.add_argument("--through-event", type=int, default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with EpisodeStore.open(args.data) as store:
        demos = [phases(ep.state_vec, ep.action_vec, True) for ep in store.episodes("train")]
    refs = [np.asarray(d.grasp_offset) for d in demos if d.grasp_offset is not None]
    for d in demos:  # each demo against the others
        others = [np.asarray(o.grasp_offset) for o in demos if o is not d and o.grasp_offset is not None]
        d.off_mm = nearest_mm(d.grasp_offset, others)
    controller = ForecastController(
        Forecaster.load(args.checkpoint), t_execute=args.t_execute, through_event=args.through_event
    )
    task = make_task(args.task, seed=args.seeds[0])
    model: list[Phases] = []
    for seed in range(args.seeds[0], args.seeds[1] + 1):
        states: list[np.ndarray] = []
        actions: list[np.ndarray] = []

        def record(s: np.ndarray, a: np.ndarray, mode: int, states=states, actions=actions) -> None:  # type: ignore[no-untyped-def]
            states.append(s.copy())
            actions.append(a.copy())

        result = run_autonomous(task, controller, seed, on_step=record)
        p = phases(np.array(states), np.array(actions), result.success)
        p.off_mm = nearest_mm(p.grasp_offset, refs)
        model.append(p)
        print(
            f"seed {seed}: success {p.success}, close step {p.close_step}, grasp offset [{_mm(p.grasp_offset)}] mm "
            f"({p.off_mm if p.off_mm is None else round(p.off_mm)} mm from the nearest demo; target "
            f"[{_mm(p.target_offset)}] mm), object moved "
            f"{p.moved_mm:.0f} mm, closest to the goal {p.gap_mm:.0f} mm at step {p.gap_step}",
            flush=True,
        )
    report = {"demos": summary(demos), "model": summary(model)}
    for who, s in report.items():
        print(
            f"{who:6s} n {s['n']:3.0f}  success {s['success']:.2f}  closed {s['closed']:.0f}  "
            f"close step {s['close_step_p50']:.0f}  grasp {s['off_mm_p50']:.0f} mm from a demo's  "
            f"object moved {s['moved_mm_p50']:.0f} mm  closest to goal {s['gap_mm_p50']:.0f} mm  (medians)"
        )
    if args.json is not None:
        rows = {"demos": [asdict(d) for d in demos], "model": [asdict(m) for m in model]}
        args.json.write_text(json.dumps({"command": vars(args), "summary": report, **rows}, default=str, indent=2))


if __name__ == "__main__":
    main()
