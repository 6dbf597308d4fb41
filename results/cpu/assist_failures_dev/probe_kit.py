import sys, numpy as np
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted
from assistive_teleop.experts.kit_hexagon import _wedged
from assistive_teleop import geometry as geo
task = _task("kit_hexagon"); fc = _forecaster("/work/main/checkpoints/cpu/kit_hexagon")
for seed in map(int, sys.argv[1:]):
    ctl = ForecastController(fc, 10, None, None); op = eval_operator(task, "kit_hexagon", seed)
    prev = ["-"]; t = [0]
    def on_step(state, action, mode):
        ph = op.expert.phase if op.in_control else "-"
        if ph != prev[0] and ph in ("lift", "approach", "insert", "release", "done", "-"):
            h, s = task.hexagon_pose(), task.slot_pose()
            dyaw = (np.degrees(float(geo.yaw_of(h[3:]) - geo.yaw_of(s[3:]))) + 30) % 60 - 30
            tilt = np.degrees(2*np.arccos(min(1, abs(geo.quat_multiply(geo.quat_conjugate(s[3:]), h[3:])[0])))) 
            print(f"  {t[0]:3d} {ph:8s} wedged={_wedged(task)} grasped={task.hexagon_grasped()} g={task.gripper_state():.2f} "
                  f"dxy={np.linalg.norm(h[:2]-s[:2])*1000:.0f}mm dz={(h[2]-s[2])*1000:.0f}mm dyaw={dyaw:.1f} rot={tilt:.1f}")
        prev[0] = ph; t[0] += 1
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    print(seed, r.success)
