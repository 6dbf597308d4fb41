"""usage: probe_phases.py SEED [--joints]: each phase change of the person's expert, with the hand, command and tool,
and the arm's smallest joint margin to a limit (rad); with --joints every joint's."""

import sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

seed = int(sys.argv[1])
joints = "--joints" in sys.argv[2:]
task, fc = _task("itch_scratch"), _forecaster("/work/main/checkpoints/cpu/itch_scratch")
op = eval_operator(task, "itch_scratch", seed)
st = {"phase": None, "n": 0}


def on_step(state, action, mode):
    ex = op.expert
    st["n"] += 1
    if op.in_control and (ex.phase != st["phase"] or st["n"] % 25 == 0):
        st["phase"] = ex.phase
        ee = task.ee_pose()[:3]
        print(
            op._steps,
            ex.phase,
            "ee",
            np.round(ee, 3),
            "cmd-ee cm",
            np.round(100 * (ex._cmd[:3] - ee), 1) if ex._cmd is not None else None,
            "tool",
            np.round(task.tool_pose()[:3], 3),
            "grip",
            round(float(task.gripper_state()), 2),
            "margins" if joints else "margin",
            np.round(task.arm_joint_margins(), 2) if joints else round(float(np.min(task.arm_joint_margins())), 3),
            "retried",
            getattr(ex, "retried", None),
        )


r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
print("success", r.success, r.reasons)
