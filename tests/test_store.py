"""The episode store: robomimic layout, round trips, splits, refusals, kill -9 crash safety, exact replay."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import random
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from assistive_teleop import geometry, spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.store import VALID_EVERY, EpisodeStore, split_of
from assistive_teleop.errors import DatasetError

ENV_ARGS = {"env_name": "Stack", "type": 1, "env_kwargs": {"robots": ["Panda"]}, "assistive_teleop_task": "stack"}


def make_episode(index: int, T: int = 30, success: bool = True, sim_dim: int = 45) -> Episode:
    """A synthetic episode whose every number is a function of ``index``."""
    rng = np.random.default_rng(index)
    mode = np.full(T, spec.ActionMode.ROBOT, dtype=np.int8)
    mode[T // 3 : T // 2] = spec.ActionMode.HUMAN
    return Episode(
        task="stack",
        robot="Panda",
        seed=index,
        state_vec=rng.normal(size=(T, spec.STATE_DIM)),
        action_vec=rng.normal(size=(T, spec.ACTION_DIM)),
        object_mask=np.tile([True, True, False, False], (T, 1)),
        action_mode=mode,
        sim_states=rng.normal(size=(T, sim_dim)),
        env_actions=rng.normal(size=(T, 7)),
        entity_extents=np.full((spec.NUM_SLOTS, 3), 0.04),
        success=success,
        model_file=f"<mujoco model='demo{index}'/>",
        obs={"robot0_eef_pos": rng.normal(size=(T, 3))},
        attrs={"manual_time_s": 1.5 * index, "complete": True, "notes": {"k": [1, 2]}},
    )


def assert_same(a: Episode, b: Episode) -> None:
    for field in ("state_vec", "action_vec", "object_mask", "action_mode", "sim_states", "env_actions"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    np.testing.assert_array_equal(a.entity_extents, b.entity_extents)
    assert (a.task, a.robot, a.seed, a.success, a.model_file, a.attrs) == (
        b.task,
        b.robot,
        b.seed,
        b.success,
        b.model_file,
        b.attrs,
    )
    assert a.obs.keys() == b.obs.keys()
    for k in a.obs:
        np.testing.assert_array_equal(a.obs[k], b.obs[k])


def test_round_trip_and_robomimic_layout(tmp_path: Path) -> None:
    path = tmp_path / "s.hdf5"
    eps = [make_episode(0), make_episode(1, T=20, success=False), make_episode(2, T=25)]
    with EpisodeStore.open(path, "a", env_args=ENV_ARGS) as store:
        names = [store.append(ep) for ep in eps]
    assert names == ["demo_0", "demo_1", "demo_2"]
    with EpisodeStore.open(path) as store:
        assert len(store) == 3
        assert store.names() == names
        assert store.env_args == ENV_ARGS
        for i, ep in enumerate(eps):
            assert_same(store.read(i), ep)
        assert_same(store.read("demo_2"), eps[2])
        assert [e.seed for e in store.episodes("train")] == [0, 2]  # the failed demo_1 is out of training
        s = store.summary()
    assert (s["episodes"], s["successes"], s["frames"], s["train"], s["valid"]) == (3, 2, 75, 2, 0)
    assert s["intervention_steps"] == sum(int(np.sum(e.action_mode == 1)) for e in eps)
    assert s["per_task"]["stack"]["episodes"] == 3
    # What robomimic's readers look at, read with plain h5py.
    with h5py.File(path, "r") as f:
        assert f["data"].attrs["total"] == 75
        assert json.loads(f["data"].attrs["env_args"])["env_name"] == "Stack"
        g = f["data/demo_2"]
        assert g.attrs["num_samples"] == 25
        assert g.attrs["model_file"] == "<mujoco model='demo2'/>"
        assert g["actions"].shape == (25, 7) and g["states"].shape == (25, 45)
        assert g["obs/robot0_eef_pos"].shape == (25, 3)
        assert g.attrs["manual_time_s"] == 3.0 and bool(g.attrs["complete"])
        assert [n.decode() for n in f["mask/train"][:]] == ["demo_0", "demo_2"]
        assert f["mask/valid"].shape == (0,)
        assert sorted(k for k in f["data"]) == names


def test_validation_split_is_every_tenth_demo(tmp_path: Path) -> None:
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        for i in range(2 * VALID_EVERY + 1):
            store.append(make_episode(i, T=5, success=i != 3))
        assert store.names("valid") == ["demo_9", "demo_19"]
        assert "demo_3" not in store.names("train") and "demo_3" not in store.names("valid")
        assert len(store.names("train")) == 2 * VALID_EVERY + 1 - 2 - 1
    assert split_of(9, True) == "valid" and split_of(9, False) is None and split_of(8, True) == "train"
    with h5py.File(path, "r") as f:
        assert [n.decode() for n in f["mask/valid"][:]] == ["demo_9", "demo_19"]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_append_after_reopen_leaves_stored_episodes_untouched(tmp_path: Path) -> None:
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        store.append(make_episode(0))
        store.append(make_episode(1))
    journal = sorted((tmp_path / "s.hdf5.journal").glob("demo_*.h5"))
    before = {p.name: _digest(p) for p in journal}
    with EpisodeStore.open(path, "a") as store:
        assert store.append(make_episode(2)) == "demo_2"
    after = {p.name: _digest(p) for p in sorted((tmp_path / "s.hdf5.journal").glob("demo_*.h5"))}
    assert {k: after[k] for k in before} == before and "demo_2.h5" in after
    with EpisodeStore.open(path) as store:
        assert [e.seed for e in store.episodes()] == [0, 1, 2]


def test_one_writer_at_a_time_and_readers_alongside(tmp_path: Path) -> None:
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as writer:
        writer.append(make_episode(0))
        with pytest.raises(DatasetError, match="open for appending in another process"):
            EpisodeStore.open(path, "a")
        with EpisodeStore.open(path) as reader:  # reads the committed journal files
            assert_same(reader.read(0), make_episode(0))
            with pytest.raises(DatasetError, match="open it with mode='a'"):
                reader.append(make_episode(1))


def test_store_without_journal_is_readable_and_adopted_on_append(tmp_path: Path) -> None:
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        store.append(make_episode(0))
    shutil.rmtree(tmp_path / "s.hdf5.journal")  # e.g. a file shipped on its own
    with EpisodeStore.open(path) as store:
        assert_same(store.read(0), make_episode(0))
    with EpisodeStore.open(path, "a") as store:
        store.append(make_episode(1))
    assert (tmp_path / "s.hdf5.journal" / "demo_0.h5").exists()
    with EpisodeStore.open(path) as store:
        assert [e.seed for e in store.episodes()] == [0, 1]


def test_refuses_foreign_truncated_and_non_hdf5_files(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="no such file"):
        EpisodeStore.open(tmp_path / "missing.hdf5")
    text = tmp_path / "notes.hdf5"
    text.write_text("hello, not HDF5")
    with pytest.raises(DatasetError, match="not an HDF5 file"):
        EpisodeStore.open(text)
    foreign = tmp_path / "foreign.hdf5"
    with h5py.File(foreign, "w") as f:
        f.create_dataset("images", data=np.zeros((2, 2)))
    with pytest.raises(DatasetError, match="no 'data' group"):
        EpisodeStore.open(foreign)
    with pytest.raises(DatasetError, match="no 'data' group"):
        EpisodeStore.open(foreign, "a")  # appending to a foreign file is refused too
    assert not (tmp_path / "foreign.hdf5.journal").exists()
    raw = tmp_path / "demo.hdf5"  # robosuite's gather_demonstrations_as_hdf5 layout
    with h5py.File(raw, "w") as f:
        d = f.create_group("data")
        d.attrs["env"] = "Stack"
        d.attrs["env_info"] = json.dumps({"env_name": "Stack"})
        g = d.create_group("demo_1")
        g.create_dataset("states", data=np.zeros((3, 5)))
        g.create_dataset("actions", data=np.zeros((3, 7)))
    with pytest.raises(DatasetError, match=r"robosuite/robomimic file.*assistive-teleop import-robomimic"):
        EpisodeStore.open(raw)
    ours = tmp_path / "s.hdf5"
    with EpisodeStore.open(ours, "a") as store:
        store.append(make_episode(0, T=200))
    shutil.rmtree(tmp_path / "s.hdf5.journal")
    size = ours.stat().st_size
    with open(ours, "r+b") as fh:
        fh.truncate(size // 2)
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        EpisodeStore.open(ours)


def test_a_store_file_missing_a_field_or_with_bad_json_gives_a_dataset_error(tmp_path: Path) -> None:
    def store_without_journal(name: str) -> Path:
        path = tmp_path / name
        with EpisodeStore.open(path, "a", env_args={"env_name": "Stack"}) as store:
            store.append(make_episode(0, T=50))
        shutil.rmtree(tmp_path / f"{name}.journal")
        return path

    no_mode = store_without_journal("no_mode.hdf5")
    with h5py.File(no_mode, "r+") as f:
        del f["data/demo_0/action_mode"]
    with pytest.raises(DatasetError, match=r"demo_0 lacks a field.*action_mode"):
        EpisodeStore.open(no_mode)
    bad_json = store_without_journal("bad_json.hdf5")
    with h5py.File(bad_json, "r+") as f:
        f["data"].attrs["env_args"] = "{not json"
    with pytest.raises(DatasetError, match=r"env_args.*not valid JSON"):
        EpisodeStore.open(bad_json)
    with h5py.File(bad_json, "r+") as f:
        f["data"].attrs["env_args"] = "{}"
        f["data/demo_0"].attrs["episode_attrs"] = "[1, 2]"
    with EpisodeStore.open(bad_json) as store, pytest.raises(DatasetError, match="episode_attrs must be a JSON object"):
        store.read(0)


def test_truncated_main_file_is_rebuilt_from_the_journal(tmp_path: Path) -> None:
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        for i in range(3):
            store.append(make_episode(i, T=100))
    with open(path, "r+b") as fh:
        fh.truncate(path.stat().st_size // 3)
    with EpisodeStore.open(path) as store:
        assert len(store) == 3
    with h5py.File(path, "r") as f:  # the main file itself is whole again
        assert sorted(f["data"]) == ["demo_0", "demo_1", "demo_2"]


def test_unreadable_demo_link_in_the_main_file_is_repaired_from_the_journal(tmp_path: Path) -> None:
    # What a writer killed mid-append can leave: a demo name in the main file whose object cannot be read
    # (h5py yields None for it). Opening must not crash; the main file is brought back in step.
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        for i in range(2):
            store.append(make_episode(i))
    with h5py.File(path, "a") as f:
        f["data"]["demo_5"] = h5py.SoftLink("/data/nowhere")
    with EpisodeStore.open(path) as store:
        assert store.names() == ["demo_0", "demo_1"]
    with h5py.File(path, "r") as f:
        assert sorted(f["data"]) == ["demo_0", "demo_1"]


def _damage_first_link_message(path: Path) -> None:
    """Overwrite the version byte of the first link message in ``path`` (a link message is type 0x06 of an
    object header: ``06 <size: 2 bytes> <flags> 01 <link flags> <name length> demo_N``), as a write cut short
    can leave it. HDF5 then fails the header's checksum where it reads the ``data`` group's links."""
    raw = bytearray(path.read_bytes())
    at = re.search(rb"\x06..\x00\x01\x00\x06demo_\d", raw, flags=re.DOTALL)
    assert at is not None, "no link message found: the store's layout changed; find another byte to damage"
    raw[at.start() + 4] = 0x07
    path.write_bytes(bytes(raw))


def test_main_file_whose_demo_list_cannot_be_read_is_rebuilt_or_refused_clearly(tmp_path: Path) -> None:
    # What a kill -9 during an append left once (CI, session 19): a main file that opens, but whose 'data'
    # group fails with "Link iteration failed (bad version number for message)" when its demos are listed.
    # The same kind of damage made here (a link message's version byte) fails the header's checksum instead.
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        for i in range(3):
            store.append(make_episode(i, T=20))
    _damage_first_link_message(path)
    with h5py.File(path, "r") as f, pytest.raises((KeyError, RuntimeError)):  # real damage: h5py cannot list
        list(f["data"])
    alone = tmp_path / "alone" / "s.hdf5"  # the same damaged file without its journal
    alone.parent.mkdir()
    shutil.copy(path, alone)
    with EpisodeStore.open(path) as store:  # with the journal: read from it, and the main file rebuilt
        assert store.names() == ["demo_0", "demo_1", "demo_2"]
    with h5py.File(path, "r") as f:
        assert sorted(f["data"]) == ["demo_0", "demo_1", "demo_2"]
    with pytest.raises(DatasetError, match=r"list of demos cannot be read.*restore a copy"):
        EpisodeStore.open(alone)
    with pytest.raises(DatasetError, match=r"list of demos cannot be read"):  # and appending refuses it too
        EpisodeStore.open(alone, "a")
    assert alone.exists() and not (alone.parent / "s.hdf5.journal" / "demo_0.h5").exists()


WRITER = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests!r})
    from test_store import make_episode
    from assistive_teleop.data.store import EpisodeStore

    with EpisodeStore.open({path!r}, "a") as store:
        print("ready", flush=True)
        while True:
            i = len(store)
            store.append(make_episode(i, T=300, success=i % 4 != 1, sim_dim=120))
            print("committed", i, flush=True)
    """
)


def test_kill_minus_nine_writer_loses_no_committed_episode(tmp_path: Path) -> None:
    path = tmp_path / "s.hdf5"
    script = WRITER.format(tests=str(Path(__file__).parent), path=str(path))
    rng = random.Random(7)
    committed: set[int] = set()
    for _ in range(6):
        proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.0, 0.6))  # the kill lands anywhere in the append loop
        proc.send_signal(signal.SIGKILL)
        out, _ = proc.communicate()
        # Only whole lines count: the kill can land while the writer prints one (then it claims nothing).
        committed |= {int(m[1]) for m in re.finditer(r"^committed (\d+)$", out, flags=re.MULTILINE)}
        with EpisodeStore.open(path) as store:  # readable after every kill
            assert {int(n.split("_")[1]) for n in store.names()} >= committed
    assert len(committed) >= 3, "the writer never got to commit; make the sleeps longer"
    with EpisodeStore.open(path, "a") as store:  # appending after the crashes works and repairs the main file
        n_before = len(store)
        store.append(make_episode(n_before, T=300, success=n_before % 4 != 1, sim_dim=120))
    with EpisodeStore.open(path) as store:
        assert store.names() == [f"demo_{i}" for i in range(n_before + 1)]
        for i in range(n_before + 1):
            assert_same(store.read(i), make_episode(i, T=300, success=i % 4 != 1, sim_dim=120))
    # The robomimic-facing main file on its own (no journal) holds every episode too.
    alone = tmp_path / "alone" / "s.hdf5"
    alone.parent.mkdir()
    shutil.copy(path, alone)
    with EpisodeStore.open(alone) as store:
        assert len(store) == n_before + 1
        assert_same(
            store.read(n_before - 1), make_episode(n_before - 1, T=300, success=(n_before - 1) % 4 != 1, sim_dim=120)
        )


def test_replaying_stored_sim_states_reproduces_state_vectors(tmp_path: Path) -> None:
    from assistive_teleop.sim import make_task

    task = make_task("stack", seed=3)
    state = task.reset()
    states, actions, sims = [], [], []
    start = task.ee_pose()
    for t in range(40):  # a short move: down 4 cm and sideways, closing the gripper halfway through
        target = start.copy()
        target[0] += 0.001 * t
        target[2] -= 0.001 * t
        action = spec.pack_action(target, 1.0 if t > 20 else 0.0)
        states.append(state)
        sims.append(task.get_sim_state())
        actions.append(action)
        state = task.step(action)
    ep = Episode(
        task="stack",
        robot="Panda",
        seed=3,
        state_vec=np.array(states),
        action_vec=np.array(actions),
        object_mask=np.tile(task.object_mask, (40, 1)),
        action_mode=np.full(40, spec.ActionMode.DEMO, dtype=np.int8),
        sim_states=np.array(sims),
        env_actions=np.array(actions),  # what the env receives is not under test here
        entity_extents=task.spec.slot_extents,
        success=task.success(),
        model_file=task.model_xml(),
    )
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a", env_args=task.env_args()) as store:
        store.append(ep)
    with EpisodeStore.open(path) as store:
        stored = store.read(0)
        assert store.env_args["assistive_teleop_task"] == "stack"
    replay = make_task("stack", seed=99)  # a different scene: the sim states alone must restore everything
    replayed = np.array([replay.set_sim_state(s) for s in stored.sim_states])
    assert np.abs(replayed - stored.state_vec).max() < 1e-9
    assert np.ptp(stored.state_vec[:, 2]) > 0.02  # the episode did move


def test_a_cut_episode_keeps_the_position_tokens_of_the_full_episode():
    """The cut's windows count travel from the episode's first step, not from the cut."""
    from assistive_teleop.data.episode import crop_before_takeover
    from assistive_teleop.data.windows import WindowSampler

    ep = make_episode(3, T=60)  # first take-over at step 20
    cut = crop_before_takeover(ep, context=8)  # starts at step 12
    assert cut is not None and cut.attrs["travel_start"] > 0.0
    kw = dict(window=40, past_range=(1, 30), token_resolution=0.01, num_tokens=100_000)
    one = np.zeros(1, dtype=np.int64)
    full = WindowSampler([ep], **kw).make(one, one + 12, one + 5)
    part = WindowSampler([cut], **kw).make(one, one, one + 5)
    np.testing.assert_array_equal(part.tokens, full.tokens)
    assert part.tokens[0, 0] > 0  # counted from the cut, the first token would be 0
    twice = crop_before_takeover(dataclasses.replace(cut, action_mode=ep.action_mode[12:].copy()), context=4)
    assert twice is not None and twice.attrs["cropped_from"] == 4
    np.testing.assert_array_equal(
        WindowSampler([twice], **kw).make(one, one, one + 5).tokens,
        WindowSampler([ep], **kw).make(one, one + 16, one + 5).tokens,
    )


def test_crop_before_takeover_keeps_the_context_and_the_correction_and_drops_robot_only_episodes(tmp_path):
    from assistive_teleop.data.episode import crop_before_takeover
    from assistive_teleop.train.command import load_episodes

    ep = make_episode(3, T=60)  # robot 0..19, human 20..29, robot 30..59
    ep.attrs["success_step"] = 50
    cut = crop_before_takeover(ep, context=8)
    assert cut is not None and len(cut) == 48 and cut.attrs["cropped_from"] == 12 and cut.attrs["success_step"] == 38
    np.testing.assert_array_equal(cut.state_vec, ep.state_vec[12:])
    np.testing.assert_array_equal(cut.obs["robot0_eef_pos"], ep.obs["robot0_eef_pos"][12:])
    assert np.flatnonzero(cut.action_mode == spec.ActionMode.HUMAN)[0] == 8
    assert len(crop_before_takeover(ep, context=100)) == 60  # more context than there is: the whole episode
    at = crop_before_takeover(ep, context=0)  # the app's cut: the first step is the person's first
    assert at is not None and len(at) == 40 and at.action_mode[0] == spec.ActionMode.HUMAN
    assert at.attrs["cropped_from"] == 20 and at.attrs["success_step"] == 30
    np.testing.assert_array_equal(at.state_vec, ep.state_vec[20:])
    travel = geometry.cumulative_corner_distance(ep.state_vec[:21, spec.STATE_EE_POSE], spec.EE_BOX_EXTENTS)[-1]
    assert at.attrs["travel_start"] == pytest.approx(travel) and travel > 0
    early = dataclasses.replace(ep, attrs={**ep.attrs, "success_step": 5})  # a success flicker before the cut
    assert crop_before_takeover(early, context=0).attrs["success_step"] == -1
    person_first = dataclasses.replace(ep, action_mode=np.r_[[spec.ActionMode.HUMAN] * 5, ep.action_mode[5:]])
    assert len(crop_before_takeover(person_first, context=0)) == 60  # nothing before the take-over to cut
    robot_only = dataclasses.replace(ep, action_mode=np.zeros(60, dtype=np.int8))
    assert crop_before_takeover(robot_only, context=8) is None
    demo = dataclasses.replace(ep, action_mode=np.full(60, spec.ActionMode.DEMO, dtype=np.int8))
    assert crop_before_takeover(demo, context=8) is demo
    with pytest.raises(DatasetError, match="takeover context"):
        crop_before_takeover(ep, context=-1)
    # Through the training loader: every assisted episode of the store, cut.
    path = tmp_path / "assisted.hdf5"
    with EpisodeStore.open(path, "a", env_args=ENV_ARGS) as st:
        for i in range(4):
            st.append(make_episode(i, T=60))
    whole, _ = load_episodes((path,))
    cut_train, _ = load_episodes((path,), takeover_context=8)
    assert len(cut_train) == len(whole) > 0 and all(len(e) == 48 for e in cut_train)
