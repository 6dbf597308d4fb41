"""Kit assisted episodes: the hexagon's tilt and grasp state at each of the person's take-overs, and the largest
tilt over the episode. usage: probe_takeover_tilt.py CHECKPOINT SEED_START N"""
import json, sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim.kit_hexagon import _tilt
from assistive_teleop.teleop.operator import run_assisted

ckpt, s0, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
task, fc = _task("kit_hexagon"), _forecaster(ckpt)
for seed in range(s0, s0 + n):
    op = eval_operator(task, "kit_hexagon", seed)
    takes, was, tilt = [], [False], [0.0]
    def on_step(state, action, mode):
        h = task.hexagon_pose()
        t = float(np.degrees(_tilt(h[3:])))
        if op.in_control and not was[0]:
            takes.append(dict(step=op._steps, tilt=round(t, 1), grasped=bool(task.hexagon_grasped()),
                              grip=round(float(task.gripper_state()), 3), z=round(float(h[2] - task.slot_pose()[2]), 3)))
        was[0] = op.in_control
        tilt[0] = max(tilt[0], t)
    r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
    print(json.dumps(dict(seed=seed, success=r.success, takes=takes, max_tilt=round(tilt[0], 1), reasons=r.reasons)), flush=True)
