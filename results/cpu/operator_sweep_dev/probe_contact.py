import sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted
seed = int(sys.argv[1])
task, fc = _task("itch_scratch"), _forecaster("/work/main/checkpoints/cpu/itch_scratch")
op = eval_operator(task, "itch_scratch", seed)
done = []
def on_step(state, action, mode):
    if op.in_control and op.expert.phase == "descend" and op._steps in (int(sys.argv[2]) if len(sys.argv) > 2 else 150,) and not done:
        done.append(1)
        m, d = task.env.sim.model, task.env.sim.data
        for c in d.contact[: d.ncon]:
            n1, n2 = m.geom_id2name(c.geom1), m.geom_id2name(c.geom2)
            print("contact", n1, n2, np.round(c.pos, 3))
        print("tool tip", np.round(task.tool_tip(), 3), "ee", np.round(task.ee_pose(), 3))
        print("entity", np.round(task.entity_poses(), 3))
run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
