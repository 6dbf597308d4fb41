"""Does the tele-op control loop hold 20 Hz with the forecaster running? Step-period p50/p99, side by side.

Runs ``ControlLoop`` (the app's 20 Hz thread) on the stack task for ``--seconds`` per configuration:
the scripted expert in the robot seat (no model), and the forecaster (``ForecastController``, one forward pass
every T_e = 10 steps) at the ``cpu`` preset size, with an intervention in the middle so both arbitration paths
run. Weights are the checkpoint's if ``--checkpoint`` is given, otherwise freshly initialised ones of the preset
(the latency does not depend on the weights). Writes ``benchmarks/results/control_loop.json``.

    .venv/bin/python benchmarks/bench_control_loop.py --seconds 20
"""

from __future__ import annotations

import json
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import tyro

from assistive_teleop.experts import make_expert
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.model.network import ForecastTransformer
from assistive_teleop.sim import Task, make_task
from assistive_teleop.teleop.session import (
    ControlLoop,
    ExpertPolicy,
    ForecastPolicy,
    RobotPolicy,
    SessionConfig,
    TeleopSession,
)
from assistive_teleop.train.presets import get_preset


@dataclass(frozen=True)
class Args:
    seconds: float = 20.0
    """Wall time per configuration."""
    preset: str = "cpu"
    """Model size when no checkpoint is given."""
    checkpoint: Path | None = None
    threads: int = 1
    """torch threads (the app shares two cores with the browser and the physics)."""
    out: Path = Path(__file__).parent / "results" / "control_loop.json"


def _stats(x: list[float]) -> dict[str, float]:
    a = np.asarray(x) * 1000.0
    return {
        "n": len(a),
        "p50_ms": float(np.percentile(a, 50)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a.max()),
        "mean_ms": float(a.mean()),
    }


def _run(task: Task, policy: RobotPolicy, seconds: float) -> dict[str, object]:
    session = TeleopSession(task, policy, config=SessionConfig(seed=0, start_paused=False, auto_save=False))
    loop = ControlLoop(session).start()
    time.sleep(seconds / 3)
    session.take_over()  # a human stretch: the target follows the (still) gizmo, the forecast previews
    time.sleep(seconds / 6)
    session.hand_back()
    time.sleep(seconds / 2)
    loop.stop()
    fc = session.policy.last_forecast
    out: dict[str, object] = {
        "period": _stats(loop.periods),
        "tick": _stats(loop.busy),
        "steps": len(loop.periods) + 1,
        "fraction_late": float(np.mean(np.asarray(loop.periods) > 0.055)),
    }
    if fc is not None:
        out["last_forecast_latency_ms"] = 1000.0 * float(fc.latency_s)
    return out


def main(args: Args) -> None:
    torch.set_num_threads(args.threads)
    task = make_task("stack", 0)
    if args.checkpoint is not None:
        forecaster = Forecaster.load(args.checkpoint)
        source = str(args.checkpoint)
    else:
        preset = get_preset(args.preset)
        model = ForecastTransformer(preset.model)
        forecaster = Forecaster(model, preset.rollout_past, preset.rollout_future)
        source = f"preset {preset.name} (initialised weights)"
    results = {
        "expert (no model)": _run(task, ExpertPolicy(make_expert("stack", 0)), args.seconds),
        "forecaster, T_e=10": _run(task, ForecastPolicy(ForecastController(forecaster, t_execute=10)), args.seconds),
    }
    task.close()
    report = {
        "command": f"benchmarks/bench_control_loop.py --seconds {args.seconds} --threads {args.threads}",
        "model": source,
        "bf16": forecaster.bf16,
        "target_period_ms": 50.0,
        "machine": f"{platform.machine()} {platform.processor()} torch {torch.__version__}",
        "results": results,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    print(f"{'configuration':<22} {'period p50':>11} {'p99':>8} {'max':>8} {'tick p50':>9} {'tick p99':>9} {'late':>6}")
    for name, r in results.items():
        p, t, late = r["period"], r["tick"], r["fraction_late"]
        assert isinstance(p, dict) and isinstance(t, dict) and isinstance(late, float)
        print(
            f"{name:<22} {p['p50_ms']:>9.1f}ms {p['p99_ms']:>6.1f}ms {p['max_ms']:>6.1f}ms "
            f"{t['p50_ms']:>7.1f}ms {t['p99_ms']:>7.1f}ms {100 * late:>5.1f}%"
        )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main(tyro.cli(Args))
