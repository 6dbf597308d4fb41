import sys, json
from assistive_teleop.eval.harness import _forecaster, _task, eval_operator
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.operator import run_assisted
task, fc = _task("itch_scratch"), _forecaster("/work/main/checkpoints/cpu/itch_scratch")
for seed in map(int, sys.argv[1:]):
    op = eval_operator(task, "itch_scratch", seed)
    r = run_assisted(task, ForecastController(fc, 10, None, None), op, seed)
    print(json.dumps(dict(seed=seed, success=r.success, steps=r.steps, manual=r.manual_time_s, reasons=r.reasons, slides=op.expert.blocked_slides)), flush=True)
