"""Assisted episodes on given dev seeds: the person's phases (step, phase) and the final state."""
import json, sys
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

task_name, ckpt = sys.argv[1], sys.argv[2]
task = _task(task_name)
fc = _forecaster(ckpt)
for seed in map(int, sys.argv[3:]):
    ctl = ForecastController(fc, 10, None, None)
    op = eval_operator(task, task_name, seed)
    log = []
    def on_step(state, action, mode, op=op, log=log):
        log.append((int(mode), op.expert.phase if op.in_control else "-"))
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    phases = []
    for i, l in enumerate(log):
        if not phases or phases[-1][1] != l[1]:
            phases.append((i, l[1]))
    extra = {}
    if task_name == "itch_scratch":
        import numpy as np
        extra = dict(itch=task.itch, tip_to_itch=round(float(np.linalg.norm(task.tool_tip() - task.itch_pose()[:3])), 3))
    print(json.dumps(dict(seed=seed, success=r.success, steps=r.steps, manual=r.manual_time_s, reasons=r.reasons, phases=phases, **extra)), flush=True)
