"""Record a model's own autonomous episodes (no take-overs) into an episode store, as assisted robot steps.

    .venv/bin/python scripts/robot_episodes.py CKPT TASK OUT.hdf5 --seeds 200 234 [--t-execute 1] [--keep-failed]

For the continual-learning diagnosis (results/cpu/continual_v7/): what fine-tuning on the robot's own
successful episodes does, and whether it matters how they were executed. With ``--t-execute 1`` the model
forecasts afresh at every step, so the executed actions have no seams between successive forecasts. Every
step is stored with ``action_mode`` 0 (robot) and the episode as assisted, exactly as the simulated operator's
take-over-free episodes are. Seeds already in OUT are skipped (re-run to resume).
"""

from __future__ import annotations

import argparse

from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.experts.rollout import EpisodeRecorder
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
from assistive_teleop.sim import make_task


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint")
    p.add_argument("task")
    p.add_argument("out")
    p.add_argument("--seeds", type=int, nargs=2, required=True, metavar=("FIRST", "LAST"))
    p.add_argument("--t-execute", type=int, default=10, help="actions executed per forecast (the paper: 10)")
    p.add_argument("--keep-failed", action="store_true", help="also store failures (outside train/valid)")
    args = p.parse_args()

    task = make_task(args.task, args.seeds[0])
    controller = ForecastController(Forecaster.load(args.checkpoint), t_execute=args.t_execute)
    kept = 0
    try:
        with EpisodeStore.open(args.out, "a", env_args=task.env_args()) as store:
            done = {store.read(name).seed for name in store.names("all")}
            for seed in range(args.seeds[0], args.seeds[1] + 1):
                if seed in done:
                    continue
                rec = EpisodeRecorder(task)
                r = run_autonomous(task, controller, seed, on_step=rec.add)
                success_step = -1 if r.success_step is None else r.success_step
                ep = rec.finish(r.success, manual_time_s=0.0, interventions=0, success_step=success_step, assisted=True)
                if r.success or args.keep_failed:
                    store.append(ep)
                    kept += r.success
                print(f"seed {seed}: success {r.success}, {r.steps} steps", flush=True)
    finally:
        task.close()
    print(f"{kept} successful episodes stored in {args.out}")


if __name__ == "__main__":
    main()
