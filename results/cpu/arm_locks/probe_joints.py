"""usage: probe_joints.py TASK SEED: an assisted episode (shipped checkpoint, eval's operator); at each change of who
drives or of the person's expert phase, and every 25 steps, the hand, its command, the object, the gripper, every
arm joint's margin to its limit (rad) and joint 7's angle."""

import sys
import numpy as np
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

name, seed = sys.argv[1], int(sys.argv[2])
task, fc = _task(name), _forecaster(f"/work/main/checkpoints/cpu/{name}")
op = eval_operator(task, name, seed)
st = {"phase": None, "n": 0, "mode": None}


def on_step(state, action, mode):
    ex = op.expert
    st["n"] += 1
    if (op.in_control and (ex.phase != st["phase"] or st["n"] % 25 == 0)) or mode != st["mode"]:
        st["phase"], st["mode"] = ex.phase, mode
        ee = task.ee_pose()[:3]
        print(
            op._steps,
            int(mode),
            ex.phase if op.in_control else "-",
            "ee",
            np.round(ee, 3),
            "cmd-ee cm",
            np.round(100 * (ex._cmd[:3] - ee), 1) if (ex._cmd is not None and op.in_control) else None,
            "obj",
            np.round(task.entity_poses()[0][:3], 3),
            "grip",
            round(float(task.gripper_state()), 2),
            "margins",
            np.round(task.arm_joint_margins(), 2),
            "q7",
            round(
                float(
                    task.env.sim.data.qpos[
                        task.env.sim.model.jnt_qposadr[task.env.sim.model.joint_name2id(task._robot.robot_joints[6])]
                    ]
                ),
                2,
            ),
        )


r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
print("success", r.success, r.reasons)
