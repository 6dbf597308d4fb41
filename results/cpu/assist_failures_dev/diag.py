"""Assisted episodes on dev scenes: per failure, what the expert was doing when the episode ran out."""
import json, sys
import numpy as np
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

task_name, ckpt, s0, n = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
out = []
task = _task(task_name)
fc = _forecaster(ckpt)
for seed in range(s0, s0 + n):
    ctl = ForecastController(fc, 10, None, None)
    op = eval_operator(task, task_name, seed)
    log = []
    def on_step(state, action, mode, op=op, log=log):
        log.append((int(mode), op.expert.phase if op.in_control else "-", op.expert.segments_done,
                    round(float(task.gripper_state()), 2), [round(float(x), 3) for x in task.ee_pose()[:3]]))
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    first_h = next((i for i, l in enumerate(log) if l[0] == 1), None)
    phases = []
    for i, l in enumerate(log):
        if l[0] == 1 and (not phases or phases[-1][1] != l[1]):
            phases.append((i, l[1]))
    rec = dict(seed=seed, success=r.success, steps=r.steps, manual=r.manual_time_s, reasons=r.reasons,
               first_human=first_h, phases=phases, last=log[-1])
    out.append(rec)
    print(json.dumps(rec), flush=True)
