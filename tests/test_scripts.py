"""The measurement scripts' own arithmetic (scripts/ is not a package: loaded by path)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np

from assistive_teleop import geometry, spec


def _script(name: str) -> ModuleType:
    path = Path(__file__).parents[1] / "scripts" / f"{name}.py"
    module_spec = importlib.util.spec_from_file_location(name, path)
    assert module_spec is not None and module_spec.loader is not None
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    return module


def test_object_gain_moves_the_object_in_the_world_and_nothing_else() -> None:
    shifted = _script("object_gain").shifted
    rng = np.random.default_rng(0)
    k = 5
    states = rng.normal(size=(k, spec.STATE_DIM))
    states[:, 3:7] = geometry.quat_normalize(rng.normal(size=(k, 4)))  # EE orientations, world frame
    delta = np.array([0.03, -0.01, 0.02])
    moved = shifted(states, delta, slot=1)
    world = lambda s: s[:, :3] + geometry.quat_rotate(s[:, 3:7], s[:, spec.object_slice(1)][:, :3])  # noqa: E731
    assert np.allclose(world(moved) - world(states), delta)
    untouched = np.ones(spec.STATE_DIM, bool)
    untouched[spec.object_slice(1).start : spec.object_slice(1).start + 3] = False
    assert np.array_equal(moved[:, untouched], states[:, untouched])


def test_replan_drift_counts_moves_between_consecutive_forecasts_only() -> None:
    flip_moves = _script("replan_drift").flip_moves
    # (episode step of the forecast, predicted step of the next gripper flip or None)
    events = [(1, 50), (11, 55), (21, 65), (31, None), (41, 70), (51, 70)]
    assert flip_moves(events, 10) == [5, 10, 0]  # 21 -> 41 is not one re-plan apart: skipped
    assert flip_moves([(1, None), (11, None)], 10) == []
