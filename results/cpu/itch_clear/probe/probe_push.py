"""usage: probe_push.py S0 N OUT.jsonl: assisted itch episodes (shipped checkpoint, eval's operator); per
episode, per step: who drove, the tool's position, the hand's, the gripper reading (for push analysis)."""

import json, sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

s0, n, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
task, fc = _task("itch_scratch"), _forecaster("/work/main/checkpoints/cpu/itch_scratch")
with open(out, "w") as f:
    for seed in range(s0, s0 + n):
        op = eval_operator(task, "itch_scratch", seed)
        rec = {"mode": [], "tool": [], "ee": [], "grip": []}

        def on_step(state, action, mode):
            rec["mode"].append(int(mode))
            rec["tool"].append(np.round(task.tool_pose()[:3], 4).tolist())
            rec["ee"].append(np.round(task.ee_pose()[:3], 4).tolist())
            rec["grip"].append(round(float(task.gripper_state()), 3))

        r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
        f.write(json.dumps(dict(seed=seed, success=r.success, reasons=r.reasons, manual=r.manual_time_s, **rec)) + "\n")
        f.flush()
