"""At each back-out of the landed operator (unlock_after_s=1) on itch dev scenes: how far the hand turned over the
second before it (the lock window), next to how far it moved."""
import sys
import numpy as np
from collections import deque
from assistive_teleop import geometry as geo
from assistive_teleop.eval.harness import _task, _forecaster, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted
task = _task("itch_scratch"); fc = _forecaster("/work/main/checkpoints/cpu/itch_scratch")
for seed in map(int, sys.argv[1:]):
    ctl = ForecastController(fc, 10, None, None); op = eval_operator(task, "itch_scratch", seed)
    t = [0]; prev = [0]; hist = deque(maxlen=21)
    def on_step(state, action, mode):
        hist.append(task.ee_pose())
        if op._backing > 0 and prev[0] == 0:
            a, b = hist[0], hist[-1]
            rel = geo.quat_multiply(geo.quat_conjugate(a[3:]), b[3:])
            ang = 2 * np.degrees(np.arccos(min(1.0, abs(float(rel[3] if len(rel) == 4 else rel[0])))))
            print(f"  seed {seed} step {t[0]} phase {op.expert.phase} moved {np.linalg.norm(b[:3]-a[:3])*1000:.1f} mm turned {ang:.1f} deg")
        prev[0] = op._backing; t[0] += 1
    r = run_assisted(task, ctl, op, seed, on_step=on_step)
    print(seed, r.success, getattr(op, "unlocks", "-"))
