"""Kit assisted episodes: the hand's yaw against the hexagon's flats when the hand comes down on it.

usage: probe_yaw.py CHECKPOINT SEED_START N  (one JSON line per episode). For each step where the grip site is
within 2 cm (xy) of the hexagon's centre and below 3 cm above its top face, with the hand open, it records
who drove and the yaw misalignment: the angle from the fingers' closing axis to the nearest flat normal
(mod 60 deg, in [-30, 30]; 30 = across the corners). Also whether the hexagon was ever jammed in the open hand.
"""
import json, sys

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.experts.base import _DOWN_QUAT
from assistive_teleop.experts.kit_hexagon import _wedged
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.sim.kit_hexagon import HEX_HEIGHT
from assistive_teleop.teleop.operator import run_assisted

SIXTY = np.pi / 3
ckpt, s0, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
task, fc = _task("kit_hexagon"), _forecaster(ckpt)


def misalignment() -> float:
    ee, h = task.ee_pose(), task.hexagon_pose()
    g = float(geo.yaw_of(geo.quat_multiply(ee[3:], geo.quat_conjugate(_DOWN_QUAT))))
    d = g - (float(geo.yaw_of(h[3:])) + SIXTY / 2)
    return float(np.degrees((d + SIXTY / 2) % SIXTY - SIXTY / 2))


for seed in range(s0, s0 + n):
    op = eval_operator(task, "kit_hexagon", seed)
    log = []

    def on_step(state, action, mode, log=log):
        ee, h = task.ee_pose(), task.hexagon_pose()
        near = np.linalg.norm(ee[:2] - h[:2]) < 0.02 and ee[2] < h[2] + HEX_HEIGHT / 2 + 0.03
        log.append((int(mode), bool(near and task.gripper_state() < 0.04), misalignment(), bool(_wedged(task))))

    r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed, on_step=on_step)
    down = [(i, m, round(a, 1)) for i, (m, nr, a, _) in enumerate(log) if nr]
    first = down[0] if down else None
    wedged = next((i for i, l in enumerate(log) if l[3]), None)
    rec = dict(seed=seed, success=r.success, reasons=r.reasons, first_down=first,
               down_by_robot=sum(1 for d in down if d[1] == 0), down_by_person=sum(1 for d in down if d[1] == 1),
               max_robot_misalignment=max((abs(d[2]) for d in down if d[1] == 0), default=None),
               first_wedged=wedged)
    print(json.dumps(rec), flush=True)
