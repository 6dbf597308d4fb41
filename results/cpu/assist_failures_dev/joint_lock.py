"""Assisted dev episodes: how long the person's hand was locked, a joint of the arm at its limit and the hand
far from its commanded target. usage: joint_lock.py TASK SEED.. (shipped checkpoint of TASK)"""
import json, sys
import numpy as np
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

LIMIT, FAR = 0.01, 0.05  # rad from a joint limit; m from the commanded target
name = sys.argv[1]
task = _task(name); fc = _forecaster(f"/work/main/checkpoints/cpu/{name}")
rob = task.env.robots[0]; m = task.env.sim.model
lim = np.array([m.jnt_range[m.joint_name2id(j)] for j in rob.robot_joints])
for seed in map(int, sys.argv[2:]):
    ctl = ForecastController(fc, 10, None, None); op = eval_operator(task, name, seed)
    human = locked = 0; joints: set[int] = set()
    def on_step(state, action, mode):
        global human, locked
        if mode != 1:
            return
        human += 1
        q = np.asarray(rob._joint_positions)
        at = np.nonzero(np.minimum(q - lim[:, 0], lim[:, 1] - q) < LIMIT)[0]
        if len(at) and np.linalg.norm(action[:3] - task.ee_pose()[:3]) > FAR:
            locked += 1; joints.update(int(j) + 1 for j in at)
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    print(json.dumps(dict(task=name, seed=seed, success=r.success, human_steps=human, locked_steps=locked,
                          joints=sorted(joints))), flush=True)
