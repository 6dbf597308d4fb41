"""When the landed operator (unlock_after_s=1) backs out on an itch dev scene: the step, the arm's joint margins,
the hand's distance from its commanded pose and the expert's phase."""
import sys
import numpy as np
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted
task = _task("itch_scratch"); fc = _forecaster("/work/main/checkpoints/cpu/itch_scratch")
for seed in map(int, sys.argv[1:]):
    ctl = ForecastController(fc, 10, None, None); op = eval_operator(task, "itch_scratch", seed)
    t = [0]; prev = [0]
    def on_step(state, action, mode):
        if op._backing > 0 and prev[0] == 0:
            print(f"  step {t[0]} phase {op.expert.phase} margins {np.round(task.arm_joint_margins(), 3)} "
                  f"hand-command {np.linalg.norm(action[:3] - task.ee_pose()[:3]) * 1000:.0f} mm")
        prev[0] = op._backing; t[0] += 1
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    print(seed, r.success, op.unlocks)
