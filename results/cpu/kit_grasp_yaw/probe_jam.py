"""Kit dev scene: at the person's first failed place (phase 'done', hexagon not seated), the state of the jam."""
import sys
import numpy as np
from assistive_teleop import geometry as geo
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim.kit_hexagon import _tilt, HEX_HEIGHT, BOARD_THICKNESS
from assistive_teleop.experts.kit_hexagon import _wedged
from assistive_teleop.teleop.operator import run_assisted

seed = int(sys.argv[1])
task, fc = _task("kit_hexagon"), _forecaster("/work/main/checkpoints/cpu/kit_hexagon")
op = eval_operator(task, "kit_hexagon", seed)
saved = {}
last = ["-"]
def on_step(state, action, mode):
    ph = op.expert.phase if op.in_control else "-"
    if ph != last[0]:
        h, s, ee = task.hexagon_pose(), task.slot_pose(), task.ee_pose()
        print(op._steps, ph, "hex-slot xyz", np.round(h[:3] - s[:3], 4), "tilt", round(np.degrees(_tilt(h[3:])), 1),
              "hex-ee z", round(float(h[2] - ee[2]), 4), "grip", round(float(task.gripper_state()), 3), "wedged", _wedged(task),
              "grasped", task.hexagon_grasped())
        last[0] = ph
        if ph == "done" and "state" not in saved:
            saved["state"] = task.get_sim_state()
            saved["step"] = op._steps
run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
if "state" in saved:
    np.save(f"jam_{seed}.npy", saved["state"])
    print("saved at", saved["step"])
