"""Assisted episodes on dev scenes with the shipped checkpoint, robosuite OSC's null-space posture gain set to
$POSTURE_KP (robosuite's fixed 10 otherwise), and an operator whose config is overridden.

usage: POSTURE_KP=40 sweep_kp.py TASK CHECKPOINT SEED_START N [FIELD=VALUE ..]   (one JSON line per episode on stdout)
The operator is eval's (``eval_operator``: the same expert seed stream) with ``OperatorConfig(FIELD=VALUE..)``.
"""

import dataclasses, json, os, sys

import robosuite.controllers.parts.arm.osc as osc

_orig = osc.nullspace_torques
KP = float(os.environ.get("POSTURE_KP", "10"))
osc.nullspace_torques = lambda *a, **k: _orig(*a, joint_kp=KP)  # robosuite's default gain is 10

from assistive_teleop.eval.harness import _forecaster, _task
from assistive_teleop.experts import make_expert
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import OperatorConfig, SimulatedOperator, run_assisted

task_name, ckpt, s0, n = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
types = {f.name: f.type for f in dataclasses.fields(OperatorConfig)}
overrides = {}
for kv in sys.argv[5:]:
    k, v = kv.split("=")
    overrides[k] = {"float": float, "int": int, "bool": lambda s: s == "True"}[types[k]](v)
config = OperatorConfig(**overrides)
task, fc = _task(task_name), _forecaster(ckpt)
for seed in range(s0, s0 + n):
    op = SimulatedOperator(task, make_expert(task_name, 10_000_000 + seed), config)
    r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed)
    rec = dict(seed=seed, success=r.success, steps=r.steps, manual=r.manual_time_s, reasons=r.reasons)
    print(json.dumps(rec), flush=True)
