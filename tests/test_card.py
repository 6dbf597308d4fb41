"""Model cards say which command, data and seed produced a checkpoint, and quote its scores."""

from __future__ import annotations

import json

import pytest

from assistive_teleop.errors import CheckpointError
from assistive_teleop.train.card import model_card
from assistive_teleop.train.loop import train
from assistive_teleop.train.presets import TINY
from assistive_teleop.train.synthetic import synthetic_episodes


def test_card_names_command_data_seed_and_scores(tmp_path):
    eps = synthetic_episodes(4, seed=0)
    record = {"command": ["assistive-teleop", "train", "--seed", "7"], "data": [{"path": "d.hdf5", "sha256": "ab12"}],
              "data_seeds": {"synthetic": [3, 4, 5]}, "init": None}  # fmt: skip
    train(TINY, eps[:3], eps[3:], tmp_path / "run", steps=2, seed=7, record=record, progress=False)
    ckpt = tmp_path / "run" / "best"
    res = tmp_path / "eval" / "results.json"
    res.parent.mkdir()
    res.write_text(json.dumps({"command": "assistive-teleop eval --episodes 2", "tasks": {}}))
    (res.parent / "table.md").write_text("| Task | Success |\n|---|---|\n| A | 0.50 |\n")
    text = model_card(ckpt, (res,), notes="trained for a test")
    assert "`assistive-teleop train --seed 7`" in text
    assert "sha256 `ab12`" in text
    assert "scene seeds 3..5 (3 scenes)" in text
    assert "seed 7" in text
    assert "| A | 0.50 |" in text and "assistive-teleop eval --episodes 2" in text
    assert "trained for a test" in text


def test_card_of_a_missing_checkpoint_is_refused(tmp_path):
    with pytest.raises(CheckpointError, match="cannot read"):
        model_card(tmp_path)
