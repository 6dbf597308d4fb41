import sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted
seed = int(sys.argv[1])
task, fc = _task("itch_scratch"), _forecaster("/work/main/checkpoints/cpu/itch_scratch")
op = eval_operator(task, "itch_scratch", seed)
def on_step(state, action, mode):
    i = op._steps
    if op.in_control and op.expert.phase in ("descend", "grasp") and i % 5 == 0:
        seg = op.expert.segments[op.expert._p.index]
        goal = op.expert._p.goal
        ee = task.ee_pose()
        print(i, op.expert.phase, "ee", np.round(ee[:3], 3), "goal", np.round(goal[:3], 3), "cmd", np.round(op.expert._cmd[:3], 3),
              "err", round(float(np.linalg.norm(ee[:3] - goal[:3])), 4), "margin", round(float(np.min(task.arm_joint_margins())), 3),
              "grip", round(float(task.gripper_state()), 3), "at_goal", round(op.expert._p.at_goal, 2))
r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
print(r.success)
