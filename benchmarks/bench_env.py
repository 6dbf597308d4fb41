"""Env steps/s of our Task wrapper (step + observe) next to bare robosuite ``env.step`` on the same task and actions.

Run: ``.venv/bin/python benchmarks/bench_env.py [--task stack] [--steps 200] [--rounds 5]``. Writes
``benchmarks/results/env.json``. Blocks of the two variants alternate on one environment so that a machine
shared with other jobs slows both alike; the ratio uses the median block of each. On a shared machine that
ratio still moves by several per cent between runs, so the cost of ``observe()`` alone is reported beside it.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from assistive_teleop import spec
from assistive_teleop.sim import make_task


def _actions(task, steps: int) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
    """A smooth circle of absolute targets around the start pose, the gripper closing halfway."""
    start = task.ee_pose()
    out = []
    for i in range(steps):
        a = 2 * np.pi * i / steps
        target = start.copy()
        target[:3] += 0.05 * np.array([np.cos(a) - 1, np.sin(a), 0.3 * np.sin(2 * a)])
        out.append(spec.pack_action(target, float(i > steps // 2)))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--task", default="stack")
    p.add_argument("--robot", default="Panda")
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--rounds", type=int, default=11)
    p.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "env.json")
    args = p.parse_args()

    task = make_task(args.task, 0, robot=args.robot)
    task.reset(0)
    actions = _actions(task, args.steps)
    raw = [task._to_robosuite(a) for a in actions]  # the exact robosuite actions the wrapper sends

    def bare() -> float:
        task.reset(0)
        t0 = time.perf_counter()
        for r in raw:
            task.env.step(r)
        return time.perf_counter() - t0

    def wrapped() -> float:
        task.reset(0)
        t0 = time.perf_counter()
        for a in actions:
            task.step(a)
        return time.perf_counter() - t0

    def observe_only() -> float:
        t0 = time.perf_counter()
        for _ in range(args.steps):
            task.observe()
        return time.perf_counter() - t0

    wrapped()  # warm-up (numba, caches)
    times: dict[str, list[float]] = {"bare": [], "wrapper": [], "observe": []}
    for _ in range(args.rounds):
        times["bare"].append(bare())
        times["wrapper"].append(wrapped())
        times["observe"].append(observe_only())
    med = {k: statistics.median(v) for k, v in times.items()}
    result = {
        "task": args.task,
        "robot": args.robot,
        "steps_per_round": args.steps,
        "rounds": args.rounds,
        "bare_robosuite_steps_per_s": args.steps / med["bare"],
        "wrapper_steps_per_s": args.steps / med["wrapper"],
        "wrapper_overhead": med["wrapper"] / med["bare"] - 1.0,
        "observe_us": 1e6 * med["observe"] / args.steps,
        # observe() alone next to a bare step: the wrapper's cost without the step-to-step noise of a shared machine
        "observe_share_of_step": med["observe"] / med["bare"],
        "command": f"python benchmarks/bench_env.py --task {args.task} --robot {args.robot} "
        f"--steps {args.steps} --rounds {args.rounds}",
        "machine": f"{platform.processor() or platform.machine()}, shared by other jobs while measured",
    }
    print(
        f"{args.task}/{args.robot}: bare robosuite {result['bare_robosuite_steps_per_s']:.1f} steps/s, "
        f"wrapper {result['wrapper_steps_per_s']:.1f} steps/s, overhead {100 * result['wrapper_overhead']:+.1f}% "
        f"(observe {result['observe_us']:.0f} us/step = {100 * result['observe_share_of_step']:.1f}% of a bare step)"
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
