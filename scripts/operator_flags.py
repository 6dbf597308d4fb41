"""Where the simulated operator would take over, in autonomous rollouts, and whether the robot would have executed it.

    python scripts/operator_flags.py --checkpoint C [--task stack] [--seed-start 1100000] [--episodes 10]
        [--t-execute 40] [--out F.json]

The robot drives alone (as in ``eval``'s auto mode) while the operator only watches: at every step it judges the
current forecast as it does in assistive mode (``SimulatedOperator.judge``). Each flag is judged a second time on
the part of the forecast the robot will really execute before its next re-plan (the first T_e actions). A flag
raised only by the part beyond that is a take-over caused by a forecast the robot never follows. Prints per scene:
success, the first flag (step, reason) and whether it lies in the executed part; then the counts. Also the first
forecast's grasp error: the offset (x, y, z, m) of its first predicted close from where the expert would grasp,
the forecast a person sees before anything has moved.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from assistive_teleop.forecast.forecaster import Forecast


def flags_of(
    forecast: Forecast, steps_into: int, t_execute: int, judge: Callable[[Forecast, int], str | None]
) -> tuple[str, bool] | None:
    """(reason, in the executed part) for a forecast the operator flags ``steps_into`` steps into it, else None."""
    reason = judge(forecast, steps_into)
    if reason is None:
        return None
    executed = dataclasses.replace(forecast, actions=forecast.actions[:t_execute])
    return reason, judge(executed, steps_into) is not None


def grasp_error(forecast: Forecast, grasp_point: Any) -> list[float] | None:
    """Offset (x, y, z) of the forecast's first close command from ``grasp_point``; None without a close."""
    closes = np.flatnonzero(forecast.actions[:, 7] > 0.5)
    if len(closes) == 0 or grasp_point is None:
        return None
    return [round(float(v), 4) for v in forecast.actions[closes[0], :3] - np.asarray(grasp_point)]


def watch(task_name: str, checkpoint: str, seed: int, t_execute: int) -> dict[str, Any]:
    """One autonomous episode with the operator watching; its flags, the first one, and the outcome."""
    from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
    from assistive_teleop.forecast.rollout import ForecastController

    task = _task(task_name)
    controller = ForecastController(_forecaster(checkpoint), t_execute=t_execute)
    operator = eval_operator(task, task_name, seed)
    state = task.reset(seed)
    controller.reset()
    operator.reset()
    flags: list[tuple[int, str, bool]] = []
    first_error: list[float] | None = None
    t = 0
    for t in range(task.horizon):
        if len(controller.history):
            f = controller.forecast()
            plan = operator._fresh_plan()
            if t == 1:
                first_error = grasp_error(f, operator._grasp_point(plan))

            def judge(g: Forecast, k: int, plan: Any = plan) -> str | None:
                return operator.judge(g, k, plan)

            flag = flags_of(f, len(controller.history) - f.start_step, t_execute, judge)
            if flag is not None:
                flags.append((t, *flag))
        action = controller.act(task)
        operator.last_command = float(action[7])
        controller.record(state, action)
        state = task.step(action)
        if task.success():
            break
    return {"seed": seed, "success": bool(task.success()), "steps": t + 1, "first_flag": flags[0] if flags else None,
            "executed_flags": sum(f[2] for f in flags), "flags": len(flags),
            "first_grasp_error_m": first_error}  # fmt: skip


def _mean_error(errors: list[list[float] | None]) -> dict[str, Any] | None:
    """Mean offset and mean distance of the first forecasts' grasps, over the scenes that forecast one."""
    e = np.array([x for x in errors if x is not None])
    if len(e) == 0:
        return None
    return {"xyz": [round(float(v), 4) for v in e.mean(0)], "norm": round(float(np.linalg.norm(e, axis=1).mean()), 4),
            "scenes": len(e)}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--task", default="stack")
    ap.add_argument("--seed-start", type=int, default=1_100_000)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--t-execute", type=int, default=40)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    rows = []
    for seed in range(a.seed_start, a.seed_start + a.episodes):
        r = watch(a.task, a.checkpoint, seed, a.t_execute)
        rows.append(r)
        print(json.dumps(r), flush=True)
    first = [r["first_flag"] for r in rows if r["first_flag"] is not None]
    summary = {
        "checkpoint": a.checkpoint, "task": a.task, "seeds": [a.seed_start, a.seed_start + a.episodes - 1],
        "t_execute": a.t_execute, "successes": sum(r["success"] for r in rows), "flagged": len(first),
        "first_flag_in_executed_part": sum(f[2] for f in first),
        "flagged_successes_never_in_executed_part": sum(
            r["success"] and r["flags"] > 0 and r["executed_flags"] == 0 for r in rows
        ),
        "mean_first_grasp_error_m": _mean_error([r["first_grasp_error_m"] for r in rows]),
    }  # fmt: skip
    print(json.dumps(summary))
    if a.out is not None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps({"summary": summary, "episodes": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
