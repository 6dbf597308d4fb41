"""Shared across test files: one stack simulator, three real demonstrations, a tiny checkpoint, a hand-made forecast,
recorded take-over states."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from assistive_teleop import spec
from assistive_teleop.forecast import Forecast

TRAIN_SEEDS = (0, 1, 2)


def recorded_state(name: str, key: str) -> np.ndarray:
    """A simulator state from tests/data/NAME_takeover_states.npz, for Task.set_sim_state after reset(seed)."""
    return np.load(Path(__file__).parent / "data" / f"{name}_takeover_states.npz")[key]


def forecast_through(points: np.ndarray, close_at: int, open_at: int | None = None) -> Forecast:
    """A hand-made forecast whose targets follow ``points`` and whose gripper closes from ``close_at`` on
    (and opens again from ``open_at`` on, if given)."""
    n = len(points)
    actions = np.zeros((n, spec.ACTION_DIM))
    actions[:, :3] = points
    actions[:, 3:7] = [1.0, 0.0, 0.0, 0.0]
    actions[close_at:, 7] = 1.0
    if open_at is not None:
        actions[open_at:, 7] = 0.0
    states = np.zeros((n, spec.STATE_DIM))
    states[:, :3] = points
    return Forecast(states, actions, np.zeros(n), actions[:, 7].copy(), start_step=0, past_steps=1, latency_s=0.0)


@pytest.fixture(scope="session")
def stack_task():
    from assistive_teleop.sim import make_task

    t = make_task("stack", seed=0)
    yield t
    t.close()


@pytest.fixture(scope="session")
def stack_demos(stack_task):
    """Three short expert demonstrations of stack, on seeds TRAIN_SEEDS."""
    from assistive_teleop.experts import make_expert, run_expert_episode

    return [run_expert_episode(stack_task, make_expert("stack", s), s, max_steps=120) for s in TRAIN_SEEDS]


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory, stack_demos) -> Path:
    """A tiny forecaster trained for a few steps on the three demonstrations (two train, one valid)."""
    from assistive_teleop.train.loop import train
    from assistive_teleop.train.presets import TINY

    out = tmp_path_factory.mktemp("tiny_run")
    record = {"data_seeds": {"stack": list(TRAIN_SEEDS)}, "init": None}
    train(TINY, stack_demos[:2], stack_demos[2:], out, steps=12, seed=0, record=record, progress=False)
    return out / "best"
