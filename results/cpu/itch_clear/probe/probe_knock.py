"""usage: probe_knock.py SEED [EVERY]: the person's approach and descent onto the tool, step by step."""

import sys
import numpy as np
from assistive_teleop import geometry as geo
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

seed = int(sys.argv[1])
every = int(sys.argv[2]) if len(sys.argv) > 2 else 4
task, fc = _task("itch_scratch"), _forecaster("/work/main/checkpoints/cpu/itch_scratch")
op = eval_operator(task, "itch_scratch", seed)
st = {"moved": None, "tool0": None}


def on_step(state, action, mode):
    ex = op.expert
    tool = task.tool_pose()
    if st["tool0"] is None:
        st["tool0"] = tool.copy()
    tool0 = st["tool0"]
    mv = float(np.linalg.norm(tool[:3] - tool0[:3]))
    if st["moved"] is None and mv > 0.01:
        st["moved"] = op._steps
    if (
        op.in_control
        and ex.phase in ("approach", "descend", "grasp")
        and (op._steps % every == 0)
        and (st["moved"] is None or op._steps < st["moved"] + 20)
    ):
        gp = tool[:3] + geo.quat_rotate(tool[3:], ex._grasp_local)
        ee = task.ee_pose()[:3]
        print(
            op._steps,
            ex.phase,
            "ee-gp",
            np.round(100 * (ee - gp), 1),
            "cmd-gp",
            np.round(100 * (ex._cmd[:3] - gp), 1) if ex._cmd is not None else None,
            "tool moved cm",
            round(100 * mv, 1),
            "joint margin",
            round(float(np.min(task.arm_joint_margins())), 3),
        )


r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
print("success", r.success, r.reasons, "tool first moved at", st["moved"])
