"""Kit assisted episodes: where the model's hand closes on the hexagon (offset from its centre, in the plane)
and how far the hexagon tilts afterwards. usage: probe_grasp_off.py CHECKPOINT SEED_START N"""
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
    closes, prev, tilt = [], [0.0], [0.0]
    def on_step(state, action, mode):
        h, ee = task.hexagon_pose(), task.ee_pose()
        if action[7] > 0.5 and prev[0] <= 0.5:
            closes.append((int(mode), round(float(np.linalg.norm(ee[:2] - h[:2])), 4), round(float(ee[2] - h[2]), 4)))
        prev[0] = float(action[7])
        tilt[0] = max(tilt[0], float(np.degrees(_tilt(h[3:]))))
    r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
    print(json.dumps(dict(seed=seed, success=r.success, closes=closes, max_tilt=round(tilt[0], 1))), flush=True)
