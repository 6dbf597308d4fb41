"""Record the simulator state where the simulated operator takes over from the shipped itch model on dev scene
3000014 (the open hand 1 cm above the handle's height, 4 cm beside it) into
tests/data/itch_takeover_states.npz as 'low_beside_handle'. usage: record_low_beside.py OUT.npz"""

import os
import sys

import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

out = sys.argv[1]
seed = 3000014
task, fc = _task("itch_scratch"), _forecaster("/work/main/checkpoints/cpu/itch_scratch")
op = eval_operator(task, "itch_scratch", seed)
saved = {}


def on_step(state, action, mode):
    if op.in_control and "s" not in saved:
        saved["s"] = task.get_sim_state().copy()
        print("step", op._steps, "ee", np.round(task.ee_pose()[:3], 3), "tool", np.round(task.tool_pose()[:3], 3))
        raise KeyboardInterrupt


try:
    run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
except KeyboardInterrupt:
    pass
old = dict(np.load(out)) if os.path.exists(out) else {}
old["low_beside_handle"] = saved["s"]
np.savez(out, **old)
print({k: v.shape for k, v in old.items()})
