"""Assisted itch episodes: per 10 steps of the person's carry/approach_itch/touch/scratch, the tip's distance to
the itch, head contact, the hand's distance to its command, the joint margins and positions. usage: probe_touch.py SEED.."""
import json, sys
import numpy as np
from assistive_teleop import geometry as geo
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

task = _task("itch_scratch"); fc = _forecaster("/work/main/checkpoints/cpu/itch_scratch")
for seed in map(int, sys.argv[1:]):
    ctl = ForecastController(fc, 10, None, None); op = eval_operator(task, "itch_scratch", seed)
    rows = []; n = [0]
    def on_step(state, action, mode):
        n[0] += 1
        ph = op.expert.phase if op.in_control else "-"
        if ph in ("carry", "approach_itch", "touch", "scratch") and n[0] % 10 == 0:
            ee = task.ee_pose()
            rows.append(dict(t=n[0], ph=ph, tip=round(float(np.linalg.norm(task.tool_tip() - task.itch_pose()[:3])) * 1000),
                             touch=bool(task.head_touches_body()),
                             cmd=round(float(np.linalg.norm(action[:3] - ee[:3])) * 1000),
                             margins=np.round(task.arm_joint_margins(), 2).tolist(),
                             q=np.round(np.asarray(task.env.robots[0]._joint_positions), 2).tolist()))
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    print(json.dumps(dict(seed=seed, success=r.success, itch=task.itch, rows=rows)), flush=True)
