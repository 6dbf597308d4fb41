"""Assisted episodes on dev scenes as ``../operator_sweep_dev/sweep.py`` runs them, with robosuite OSC's null-space
posture gain set to $POSTURE_KP (robosuite calls ``nullspace_torques`` with its fixed default of 10).

usage: POSTURE_KP=40 sweep_kp.py TASK CHECKPOINT SEED_START N [FIELD=VALUE ..]   (one JSON line per episode on stdout)
"""

import os
import runpy
import sys
from pathlib import Path

import robosuite.controllers.parts.arm.osc as osc

_orig = osc.nullspace_torques
KP = float(os.environ.get("POSTURE_KP", "10"))
osc.nullspace_torques = lambda *a, **k: _orig(*a, joint_kp=KP)

sweep = Path(__file__).resolve().parent.parent / "operator_sweep_dev" / "sweep.py"
sys.argv[0] = str(sweep)
runpy.run_path(str(sweep), run_name="__main__")
