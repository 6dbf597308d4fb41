"""Assisted itch episodes (seeds S0..S0+N-1): at each take-over with the tool in the hand, how far the hand
would have to turn from its home yaw for the person's approach (as ItchScratchExpert.hand_for_tip computes
it), and the arm's joints 5-7 with their margins."""
import json, sys
import numpy as np
from assistive_teleop import geometry as geo
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.experts.itch_scratch import _DOWN, HOME_YAW, _wrap
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

task = _task("itch_scratch"); fc = _forecaster("/work/main/checkpoints/cpu/itch_scratch")
s0, n = int(sys.argv[1]), int(sys.argv[2])
for seed in range(s0, s0 + n):
    ctl = ForecastController(fc, 10, None, None); op = eval_operator(task, "itch_scratch", seed)
    takeovers = []; last = [0]
    def on_step(state, action, mode):
        if mode == 1 and last[0] == 0:
            ee = task.ee_pose()
            off = geo.quat_rotate(geo.quat_conjugate(ee[3:]), task.tool_tip() - ee[:3])
            phi0 = float(np.arctan2(*geo.quat_rotate(_DOWN, off)[[1, 0]]))
            cur = float(geo.yaw_of(geo.quat_multiply(ee[3:], geo.quat_conjugate(_DOWN))))
            takeovers.append(dict(phase=op.expert.phase, held=0.3 < task.gripper_state() < 0.9,
                                  phi0=round(float(np.degrees(phi0))), hand_yaw=round(float(np.degrees(_wrap(cur - HOME_YAW)))),
                                  q=np.round(np.asarray(task.env.robots[0]._joint_positions)[4:], 2).tolist(),
                                  margins=np.round(task.arm_joint_margins()[4:], 2).tolist()))
        last[0] = int(mode)
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    print(json.dumps(dict(seed=seed, success=r.success, itch=task.itch, takeovers=takeovers)), flush=True)
