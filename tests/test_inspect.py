"""Inspecting a store: the summary numbers, one episode's description, the plot, and the CLI subcommands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from assistive_teleop import spec
from assistive_teleop.cli import main
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.inspect import inspect_store
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.errors import DatasetError


def _episode(i: int, T: int, task: str, success: bool, human: slice | None = None) -> Episode:
    mode = np.full(T, spec.ActionMode.DEMO if human is None else spec.ActionMode.ROBOT, dtype=np.int8)
    if human is not None:
        mode[human] = spec.ActionMode.HUMAN
    t = np.linspace(0, 1, T)
    state = np.zeros((T, spec.STATE_DIM))
    state[:, 0], state[:, 1], state[:, 2] = 0.1 * t, 0.05 * np.sin(6 * t), 1.0 - 0.2 * t
    state[:, 6] = 1.0
    return Episode(
        task=task,
        robot="Panda",
        seed=i,
        state_vec=state,
        action_vec=np.concatenate([state[:, :7], np.zeros((T, 1))], axis=1),
        object_mask=np.tile([True, False, False, False], (T, 1)),
        action_mode=mode,
        sim_states=np.zeros((T, 4)),
        env_actions=np.zeros((T, 7)),
        entity_extents=np.full((spec.NUM_SLOTS, 3), 0.05),
        success=success,
        attrs={"manual_time_s": 0.5},
    )


@pytest.fixture
def store_path(tmp_path: Path) -> Path:
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        store.append(_episode(0, 40, "stack", True))  # a manual demo: 40 human steps
        store.append(_episode(1, 20, "stack", False, human=slice(5, 10)))  # assisted, 5 intervention steps
        store.append(_episode(2, 60, "nut_round", True, human=slice(0, 0)))  # fully autonomous
    return path


def test_summary_numbers(store_path: Path) -> None:
    with EpisodeStore.open(store_path) as store:
        s = store.summary()
        assert store.lengths() == [40, 20, 60]
    assert (s["episodes"], s["successes"], s["frames"]) == (3, 2, 120)
    assert s["human_steps"] == 45 and s["intervention_steps"] == 5
    assert s["intervention_share"] == pytest.approx(5 / 120)
    assert s["per_task"]["stack"]["success_rate"] == 0.5
    assert s["per_task"]["nut_round"]["mean_steps"] == 60
    assert s["per_task"]["stack"]["intervention_share"] == pytest.approx(5 / 60)


def test_inspect_report_and_plot(store_path: Path, tmp_path: Path) -> None:
    png = tmp_path / "ep.png"
    text = inspect_store(store_path, episode=1, plot=png)
    assert "3 episodes, 120 frames" in text
    assert "success 2/3 (66.7%)" in text
    assert "nut_round | 1 | 100.0% | 60.0" in text
    assert "length (steps): min 20, median 40, max 60" in text
    assert "demo_1: task stack" in text and "steps by demo/robot/human 0/15/5" in text
    assert "manual_time_s=0.5" in text
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(DatasetError, match="out of range"):
        inspect_store(store_path, episode=7)


def test_cli_inspect_and_export(store_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    main(["inspect", str(store_path)])
    assert "3 episodes, 120 frames" in capsys.readouterr().out
    main(["export-lerobot", str(store_path), "--out", str(tmp_path / "lr"), "--split", "train"])
    result = json.loads(capsys.readouterr().out)
    assert (result["episodes"], result["frames"]) == (2, 100)  # demo_1 failed, so it is not in the train mask
