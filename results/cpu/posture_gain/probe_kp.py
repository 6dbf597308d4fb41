"""usage: probe_kp.py KP TASK:SEED ..: assisted episodes with robosuite OSC's null-space posture gain set to KP (10 by default)."""

import json, sys
import robosuite.controllers.parts.arm.osc as osc

_orig = osc.nullspace_torques
KP = float(sys.argv[1])
osc.nullspace_torques = lambda *a, **k: _orig(*a, joint_kp=KP)
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted

for ts in sys.argv[2:]:
    name, seed = ts.split(":")
    seed = int(seed)
    task, fc = _task(name), _forecaster(f"/work/main/checkpoints/cpu/{name}")
    op = eval_operator(task, name, seed)
    r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed)
    print(
        json.dumps(
            dict(
                kp=KP, task=name, seed=seed, success=r.success, steps=r.steps, manual=r.manual_time_s, reasons=r.reasons
            )
        ),
        flush=True,
    )
