"""The collect command: worker processes, seed order, store counts and masks, summary JSON, resume, drop-failed."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from assistive_teleop.collect import CollectConfig, collect
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.errors import ConfigError


def test_two_workers_write_cut_episodes_in_seed_order_outside_the_masks(tmp_path: Path) -> None:
    out, js = tmp_path / "c.hdf5", tmp_path / "c.json"
    cfg = CollectConfig(
        task="nut_round", episodes=2, seed=40, out=out, workers=2, summary_json=js, max_steps=25, progress=False
    )
    summary = collect(cfg)
    assert json.loads(js.read_text()) == summary
    assert summary["episodes"] == 2 and summary["successes"] == 0 and summary["success_rate"] == 0.0
    assert summary["seeds"] == [40, 41] and summary["failed_seeds"] == [40, 41]
    assert summary["mean_steps"] == 25 and summary["mean_seconds"] == pytest.approx(25 / 20)
    assert summary["command"].startswith("assistive-teleop collect --task nut_round --episodes 2 --seed 40")
    with EpisodeStore.open(out) as store:
        assert len(store) == 2
        assert [store.read(n).seed for n in store.names()] == [40, 41]  # seed order whatever finished first
        assert store.names("train") == [] and store.names("valid") == []  # failures stay out of training
        assert store.env_args["env_name"] == "NutAssemblyRound"
    # Resume: the stored seeds are skipped, the new one is run.
    more = collect(replace(cfg, episodes=3, workers=1, summary_json=None))
    assert more["resumed"] == 2 and more["episodes"] == 3 and more["seeds"] == [40, 42]
    # With --drop-failed, EPISODES counts stored episodes: seeds go on (to at most 2 x EPISODES) until that many
    # succeeded. Here every episode is cut before it can succeed, so it runs out of seeds and says so; the
    # episodes stored before stay.
    with pytest.raises(ConfigError, match=r"succeeded on only 0 of 6 seeds from 40; .* keeps them"):
        collect(replace(cfg, episodes=3, workers=1, summary_json=None, drop_failed=True))
    with EpisodeStore.open(out) as store:
        assert [store.read(n).seed for n in store.names()] == [40, 41, 42]


def test_refuses_a_store_of_another_task_and_bad_config(tmp_path: Path) -> None:
    out = tmp_path / "c.hdf5"
    collect(CollectConfig(task="nut_round", episodes=1, seed=1, out=out, max_steps=3, progress=False))
    with pytest.raises(ConfigError, match="already holds nut_round/Panda episodes"):
        collect(CollectConfig(task="stack", episodes=1, seed=1, out=out, max_steps=3, progress=False))
    with pytest.raises(ConfigError, match="supports robots"):
        collect(CollectConfig(task="nut_round", episodes=1, seed=1, out=tmp_path / "s.hdf5", robot="Sawyer"))
    with pytest.raises(ConfigError, match="workers must be at least 1, got 0"):
        CollectConfig(task="stack", episodes=1, seed=1, out=out, workers=0)
    with pytest.raises(ConfigError, match="episodes must be at least 1"):
        CollectConfig(task="stack", episodes=0, seed=1, out=out)
    with pytest.raises(ConfigError, match="slips must be >= 0"):
        CollectConfig(task="stack", episodes=1, seed=1, out=out, slips=-0.01)
    with pytest.raises(ConfigError, match="nudge-from-here"):
        CollectConfig(task="stack", episodes=1, seed=1, out=out, nudge_from_here=True)
    with pytest.raises(ConfigError, match="t-execute"):
        CollectConfig(task="stack", episodes=1, seed=1, out=out, t_execute=40)


def test_slipping_expert_episodes_say_so_and_the_command_reproduces_them(tmp_path: Path) -> None:
    cfg = CollectConfig(task="nut_round", episodes=1, seed=4, out=tmp_path / "s.hdf5", max_steps=40, slips=0.03)
    assert "--slips 0.03" in cfg.command()
    collect(replace(cfg, progress=False))
    with EpisodeStore(cfg.out) as store:
        assert store.read(store.names()[0]).attrs["expert_slips_m"] == 0.03


@pytest.mark.slow
def test_full_episodes_with_two_workers_count_successes(tmp_path: Path) -> None:
    out = tmp_path / "c.hdf5"
    summary = collect(CollectConfig(task="nut_round", episodes=2, seed=100, out=out, workers=2, progress=False))
    assert summary["successes"] == 2 and summary["success_rate"] == 1.0
    with EpisodeStore.open(out) as store:
        assert len(store.names("train")) + len(store.names("valid")) == 2
        assert all(store.read(n).success for n in store.names())


@pytest.mark.slow
def test_drop_failed_goes_on_past_a_failed_seed_until_episodes_are_stored(tmp_path: Path) -> None:
    # itch_scratch's expert fails seed 24 (results/cpu/collect/itch_scratch_demos.json) and solves 25 and 26.
    summary = collect(
        CollectConfig(
            task="itch_scratch", episodes=2, seed=24, out=tmp_path / "i.hdf5", drop_failed=True, progress=False
        )
    )
    assert summary["dropped"] == 1 and summary["failed_seeds"] == [24] and summary["seeds"] == [24, 26]
    with EpisodeStore.open(tmp_path / "i.hdf5") as store:
        assert [store.read(n).seed for n in store.names()] == [25, 26]
