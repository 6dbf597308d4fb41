"""Choosing a run's checkpoint by rollouts on dev scenes (``assistive-teleop select``)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from assistive_teleop.errors import CheckpointError, ConfigError
from assistive_teleop.eval.command import EvalCommand, run_eval
from assistive_teleop.eval.harness import EpisodeResult, training_seeds
from assistive_teleop.train import select
from assistive_teleop.train.select import DEV_SEED_START, SelectCommand, candidates, select_checkpoint
from conftest import TRAIN_SEEDS


@pytest.fixture(scope="module")
def kept_run(tmp_path_factory, stack_demos) -> Path:
    """A tiny stack run of 6 steps, validated at 3 and 6, its weights kept every 2 steps."""
    from assistive_teleop.train.loop import train
    from assistive_teleop.train.presets import TINY

    out = tmp_path_factory.mktemp("kept_run")
    record = {"data_seeds": {"stack": list(TRAIN_SEEDS)}, "init": None}
    preset = replace(TINY, eval_every=3)
    train(preset, stack_demos[:2], stack_demos[2:], out, steps=6, seed=0, record=record, progress=False, keep_every=2)
    return out


def _copy_run(run: Path, to: Path) -> Path:
    import shutil

    shutil.copytree(run, to)
    return to


def _same_weights(a: Path, b: Path) -> bool:
    wa, wb = load_file(str(a / "model.safetensors")), load_file(str(b / "model.safetensors"))
    return wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)


def test_candidates_are_the_kept_steps_the_validation_pick_and_last_once_each(kept_run: Path) -> None:
    best_step = json.loads((kept_run / "best" / "config.json").read_text())["training"]["steps"]
    found = candidates(kept_run)
    assert [c.step for c in found] == sorted({2, 4, 6, best_step})
    assert all((c.path / "model.safetensors").is_file() for c in found)
    with pytest.raises(CheckpointError, match="no checkpoint under"):
        candidates(kept_run / "steps" / "nowhere")


def test_select_rolls_each_candidate_out_and_keeps_best_when_none_solves(tmp_path: Path, kept_run: Path) -> None:
    run = _copy_run(kept_run, tmp_path / "run")
    before = load_file(str(run / "best" / "model.safetensors"))
    # Real rollouts: a 6-step model solves no stack scene, so the validation pick stays.
    summary = select_checkpoint(SelectCommand(run=run, episodes=1, t_execute=20), progress=False)
    assert summary["tasks"] == ["stack"] and summary["seeds"] == [DEV_SEED_START, DEV_SEED_START]
    assert [r["step"] for r in summary["candidates"]] == [c.step for c in candidates(kept_run)]
    assert all(r["success_rate"] == 0.0 and r["solved"] == [] for r in summary["candidates"])
    assert not summary["changed"] and summary["chosen_step"] == summary["validation_pick_step"]
    assert json.loads((run / "selection.json").read_text()) == summary
    after = load_file(str(run / "best" / "model.safetensors"))
    assert all(torch.equal(before[k], after[k]) for k in before) and not (run / "best_by_valid").exists()


def _fake_rollouts(monkeypatch: pytest.MonkeyPatch, solved_at: dict[int, int]) -> None:
    """Stand in for the simulator: the candidate trained for ``step`` steps solves ``solved_at[step]`` scenes."""

    def fake(ckpt: Path, tasks: Sequence[str], seeds: Sequence[int], t_execute: int, workers: int) -> list:
        step = json.loads((ckpt / "config.json").read_text())["training"]["steps"]
        n = solved_at.get(step, 0)
        return [
            EpisodeResult(t, "auto_pretrained", s, i < n, 10, 0.0, 0, 1) for t in tasks for i, s in enumerate(seeds)
        ]

    monkeypatch.setattr(select, "dev_success", fake)


def test_select_makes_the_earliest_most_successful_candidate_best_and_can_undo_it(
    tmp_path: Path, kept_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = _copy_run(kept_run, tmp_path / "run")
    pick_step = json.loads((run / "best" / "config.json").read_text())["training"]["steps"]
    original = tmp_path / "original_best"
    _copy_run(run / "best", original)
    assert pick_step in (3, 6)  # validated at steps 3 and 6
    _fake_rollouts(monkeypatch, {2: 1, 4: 3, 6: 3, pick_step: 1})  # pick 3: 4 and 6 tie, the earlier wins
    summary = select_checkpoint(SelectCommand(run=run, episodes=4), progress=False)
    assert summary["changed"] and summary["chosen_step"] == 4
    assert _same_weights(run / "best", run / "steps" / "step_000004")
    assert _same_weights(run / "best_by_valid", original)
    chosen = json.loads((run / "best" / "config.json").read_text())["training"]
    assert chosen["selected_by"] == {
        "rule": "rollouts", "tasks": ["stack"], "seeds": [DEV_SEED_START, DEV_SEED_START + 3], "success_rate": 0.75,
        "step": 4,
    }  # fmt: skip
    from assistive_teleop.train.card import model_card

    assert f"these weights (step 4) solved 0.75 of dev scenes {DEV_SEED_START}..{DEV_SEED_START + 3} of stack" in (
        model_card(run / "best", (), "")
    )
    # The scenes it was chosen on count as seen: evaluation refuses them, as it refuses the training scenes.
    assert set(range(DEV_SEED_START, DEV_SEED_START + 4)) <= training_seeds(run / "best")["stack"]
    with pytest.raises(ConfigError, match=r"\(or was chosen\) on 4 of the evaluation scenes of stack"):
        run_eval(EvalCommand(checkpoint=run, tasks=("stack",), episodes=4, seed_start=DEV_SEED_START,
                             modes=("auto_pretrained",), workers=1, out=tmp_path / "eval"))  # fmt: skip
    cfg = run / "best" / "config.json"
    good = cfg.read_text()
    meta = json.loads(good)
    meta["training"]["selected_by"]["seeds"] = "3000000"
    cfg.write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match=r"selected_by.seeds should be \[first, last\]"):
        training_seeds(run / "best")
    cfg.write_text(good)
    # Selected again where none solves a scene: the validation pick is best again.
    _fake_rollouts(monkeypatch, {})
    summary = select_checkpoint(SelectCommand(run=run, episodes=4), progress=False)
    assert not summary["changed"] and summary["validation_pick_step"] == pick_step
    assert _same_weights(run / "best", original)
    # The validation pick among the most successful stays best, even if an earlier one ties with it.
    _fake_rollouts(monkeypatch, {2: 2, 3: 2, 4: 2, 6: 2})
    summary = select_checkpoint(SelectCommand(run=run, episodes=4), progress=False)
    assert summary["chosen_step"] == pick_step and not summary["changed"]
    assert _same_weights(run / "best", original)


def test_select_says_what_is_wrong_with_its_input(tmp_path: Path, kept_run: Path) -> None:
    with pytest.raises(ConfigError, match="is not a directory"):
        select_checkpoint(SelectCommand(run=tmp_path / "nowhere"), progress=False)
    with pytest.raises(ConfigError, match="at least 1"):
        select_checkpoint(SelectCommand(run=kept_run, episodes=0), progress=False)
    with pytest.raises(ConfigError, match="unknown task"):
        select_checkpoint(SelectCommand(run=kept_run, tasks=("juggling",)), progress=False)
    with pytest.raises(ConfigError, match=r"trained on 2 of the dev scenes of stack \(seeds 1..2\)"):
        select_checkpoint(SelectCommand(run=kept_run, episodes=3, seed_start=1), progress=False)
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match="no checkpoint under"):
        select_checkpoint(SelectCommand(run=tmp_path / "empty"), progress=False)
