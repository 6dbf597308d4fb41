"""The checkpoints shipped in the repository load, fit their task, and each has a model card."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from assistive_teleop.sim import TASK_NAMES
from assistive_teleop.teleop.session import default_checkpoint

SHIPPED = sorted(p.parent for p in (Path(__file__).parents[1] / "checkpoints").glob("*/*/config.json"))


def test_the_readme_main_job_has_its_checkpoint() -> None:
    assert (default_checkpoint("stack") / "config.json").is_file()


@pytest.mark.parametrize("path", SHIPPED, ids=[f"{p.parent.name}/{p.name}" for p in SHIPPED])
def test_shipped_checkpoint_loads_and_has_a_card(path: Path) -> None:
    from assistive_teleop.forecast import Forecaster

    fc = Forecaster.load(path)
    assert fc.past_steps + fc.future_steps <= fc.model.cfg.block_size
    assert (path / "MODEL_CARD.md").is_file()
    training = json.loads((path / "config.json").read_text())["training"]
    task = path.name.removesuffix("_scratch")
    if task in TASK_NAMES:  # a task's model was trained on that task's scenes
        assert task in training["data_seeds"]
