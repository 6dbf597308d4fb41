"""Record the simulator state where the simulated operator takes over from the shipped kit model on dev scene
3000002 (the hexagon held tilted 51 deg) into tests/data/kit_takeover_states.npz as 'held_tilted'."""
import sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim.kit_hexagon import _tilt
from assistive_teleop.teleop.operator import run_assisted

out = sys.argv[1]
seed = 3000002
task, fc = _task("kit_hexagon"), _forecaster("/work/main/checkpoints/cpu/kit_hexagon")
op = eval_operator(task, "kit_hexagon", seed)
saved = {}
def on_step(state, action, mode):
    if op.in_control and "s" not in saved:
        saved["s"] = task.get_sim_state().copy()
        print("step", op._steps, "tilt", np.degrees(_tilt(task.hexagon_pose()[3:])), "grasped", task.hexagon_grasped())
        raise KeyboardInterrupt
try:
    run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
except KeyboardInterrupt:
    pass
old = dict(np.load(out))
old["held_tilted"] = saved["s"]
np.savez(out, **old)
print({k: v.shape for k, v in old.items()})
