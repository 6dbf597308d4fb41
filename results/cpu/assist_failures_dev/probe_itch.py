import sys, numpy as np
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted
from assistive_teleop import geometry as geo
from assistive_teleop.sim.itch_scratch import SUCCESS_RADIUS
task = _task("itch_scratch"); fc = _forecaster("/work/main/checkpoints/cpu/itch_scratch")
for seed in map(int, sys.argv[1:]):
    ctl = ForecastController(fc, 10, None, None); op = eval_operator(task, "itch_scratch", seed)
    rows = []
    def on_step(state, action, mode):
        ph = op.expert.phase if op.in_control else "-"
        if ph in ("touch", "scratch", "approach_itch"):
            tip = task.tool_tip(); it = task.itch_pose()
            ee = task.ee_pose(); tool = task.tool_pose()
            off = geo.quat_rotate(geo.quat_conjugate(ee[3:]), tip - ee[:3])
            rows.append((ph, round(float(np.linalg.norm(tip - it[:3])) * 1000), task.head_touches_body(),
                         round(float(np.linalg.norm(action[:3] - ee[:3])) * 1000), np.round(off, 3).tolist()))
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    print(seed, r.success, task.itch, "radius", SUCCESS_RADIUS)
    for row in rows[::8]: print("  ", row)
