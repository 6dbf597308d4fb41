"""usage: probe_push_any.py TASK S0 N: assisted episodes (shipped checkpoint, eval's operator); per episode, how far
the task's object (entity 0) moved while the person's expert was approaching or descending onto it, before its grasp."""

import json, sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

name, s0, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
task, fc = _task(name), _forecaster(f"/work/main/checkpoints/cpu/{name}")
for seed in range(s0, s0 + n):
    op = eval_operator(task, name, seed)
    st = {"prev": None, "pushed": 0.0, "low_takes": 0}

    def on_step(state, action, mode):
        obj = task.entity_poses()[0][:3]
        if op.in_control and op.expert.phase in ("approach", "descend", "clear") and st["prev"] is not None:
            st["pushed"] += float(np.linalg.norm(obj - st["prev"]))
        st["prev"] = obj.copy()

    r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
    print(
        json.dumps(
            dict(task=name, seed=seed, success=r.success, pushed_cm=round(100 * st["pushed"], 1), reasons=r.reasons)
        ),
        flush=True,
    )
