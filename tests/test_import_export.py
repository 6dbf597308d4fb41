"""Import of files written by robosuite's own collection tools, and the LeRobot v3.0 export, both round-tripped."""

from __future__ import annotations

import datetime
import json
import os
import shutil
from glob import glob
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.lerobot_export import INTERVENTION_KEY, export_lerobot, feature_spec
from assistive_teleop.data.robomimic_io import import_robomimic
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.errors import DatasetError

# ---- robosuite-written input ----------------------------------------------------------------------------------


def gather_demonstrations_as_hdf5(directory: str, out_dir: str, env_info: str) -> Path:
    """robosuite/scripts/collect_human_demonstrations.py's function, copied (importing robosuite.scripts pulls
    pynput/X). One change: unsuccessful demonstrations are kept too, since a few scripted steps do not stack."""
    import robosuite as suite

    hdf5_path = os.path.join(out_dir, "demo.hdf5")
    f = h5py.File(hdf5_path, "w")
    grp = f.create_group("data")
    num_eps = 0
    env_name = None
    for ep_directory in sorted(os.listdir(directory)):
        state_paths = os.path.join(directory, ep_directory, "state_*.npz")
        states: list[Any] = []
        actions = []
        for state_file in sorted(glob(state_paths)):
            dic = np.load(state_file, allow_pickle=True)
            env_name = str(dic["env"])
            states.extend(dic["states"])
            for ai in dic["action_infos"]:
                actions.append(ai["actions"])
        if len(states) == 0:
            continue
        del states[-1]  # the wrapper records the state after each action, so there is one state too many
        assert len(states) == len(actions)
        num_eps += 1
        ep_data_grp = grp.create_group(f"demo_{num_eps}")
        with open(os.path.join(directory, ep_directory, "model.xml")) as fx:
            ep_data_grp.attrs["model_file"] = fx.read()
        ep_data_grp.create_dataset("states", data=np.array(states))
        ep_data_grp.create_dataset("actions", data=np.array(actions))
    now = datetime.datetime.now()
    grp.attrs["date"] = f"{now.month}-{now.day}-{now.year}"
    grp.attrs["time"] = f"{now.hour}:{now.minute}:{now.second}"
    grp.attrs["repository_version"] = suite.__version__
    grp.attrs["env"] = env_name
    grp.attrs["env_info"] = env_info
    f.close()
    return Path(hdf5_path)


@pytest.fixture(scope="module")
def robosuite_demo(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Two short Stack episodes driven through robosuite's DataCollectionWrapper with its default delta OSC."""
    import robosuite
    from robosuite.controllers import load_composite_controller_config
    from robosuite.wrappers import DataCollectionWrapper

    root = tmp_path_factory.mktemp("robosuite")
    cfg = load_composite_controller_config(controller="BASIC", robot="Panda")
    env = robosuite.make(
        "Stack",
        robots="Panda",
        controller_configs=cfg,
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        control_freq=20,
        ignore_done=True,
    )
    env = DataCollectionWrapper(env, str(root / "raw"))
    eef: list[list[np.ndarray]] = []  # grip-site position before each action, per episode
    actions: list[list[np.ndarray]] = []
    site = env.robots[0].eef_site_id["right"]
    for ep, steps in enumerate((24, 16)):
        env.reset()
        eef.append([])
        actions.append([])
        for t in range(steps):
            env.sim.forward()  # only derived quantities; the same the replay computes
            eef[-1].append(np.array(env.sim.data.site_xpos[site]))
            a = np.zeros(7)
            a[2] = -0.4 if ep == 0 else 0.3
            a[0] = 0.2
            a[6] = 1.0 if t >= steps // 2 else -1.0
            env.step(a)
            actions[-1].append(a)
    env.close()
    env_info = json.dumps({"env_name": "Stack", "robots": "Panda", "controller_configs": cfg})
    path = gather_demonstrations_as_hdf5(str(root / "raw"), str(root), env_info)
    return {"path": path, "eef": eef, "actions": actions, "root": root}


def test_import_robosuite_file_reproduces_the_trajectory(robosuite_demo: dict[str, Any], tmp_path: Path) -> None:
    out = tmp_path / "imported.hdf5"
    report = import_robomimic(robosuite_demo["path"], out, progress=False)
    assert (report.layout, report.task, report.robot, report.episodes) == ("robosuite-raw", "stack", "Panda", 2)
    assert report.action_source == "next_grip_pose"
    with EpisodeStore.open(out) as store:
        eps = list(store.episodes())
        assert store.env_args["env_name"] == "Stack" and store.env_args["assistive_teleop_task"] == "stack"
    with h5py.File(robosuite_demo["path"], "r") as f:
        raw_states = [np.array(f[f"data/demo_{i}/states"]) for i in (1, 2)]
    for ep, eef, acts, raw in zip(eps, robosuite_demo["eef"], robosuite_demo["actions"], raw_states, strict=True):
        assert len(ep) == len(eef)
        # The grip-site path robosuite produced, recovered from the stored states alone.
        np.testing.assert_allclose(ep.state_vec[:, :3], np.array(eef), atol=1e-9)
        np.testing.assert_array_equal(ep.sim_states, raw)
        np.testing.assert_array_equal(ep.env_actions, np.array(acts))
        # Delta actions became absolute targets: the grip-site pose one step later; gripper from the sign.
        np.testing.assert_array_equal(ep.action_vec[:-1, :7], ep.state_vec[1:, :7])
        np.testing.assert_array_equal(ep.action_vec[:, 7], (np.array(acts)[:, 6] > 0).astype(float))
        assert ep.action_mode.tolist() == [spec.ActionMode.DEMO] * len(ep)
        assert ep.object_mask[0].tolist() == [True, True, False, False]
        assert np.ptp(ep.state_vec[:, 2]) > 0.02  # the arm moved
        # The blue block (slot 0) relative to the EE changes as the EE moves: objects were tracked.
        assert np.ptp(ep.state_vec[:, spec.object_slice(0)][:, 2]) > 0.02


def test_imported_store_replays_in_our_task(robosuite_demo: dict[str, Any], tmp_path: Path) -> None:
    from assistive_teleop.sim import make_task

    out = tmp_path / "imported.hdf5"
    import_robomimic(robosuite_demo["path"], out, progress=False, limit=1)
    with EpisodeStore.open(out) as store:
        ep = store.read(0)
    task = make_task("stack", seed=5)
    task.env.reset_from_xml_string(ep.model_file)
    replayed = np.array([task.set_sim_state(s) for s in ep.sim_states])
    np.testing.assert_allclose(replayed, ep.state_vec, atol=1e-9)


def _to_robomimic_layout(raw: Path, out: Path) -> None:
    """robomimic's processed layout (its conversion script's output): env_args, demo_0.., num_samples, obs/."""
    with h5py.File(raw, "r") as src, h5py.File(out, "w") as dst:
        info = json.loads(src["data"].attrs["env_info"])
        data = dst.create_group("data")
        data.attrs["env_args"] = json.dumps(
            {"env_name": info["env_name"], "type": 1, "env_kwargs": {k: v for k, v in info.items() if k != "env_name"}}
        )
        total = 0
        for i, name in enumerate(sorted(src["data"], key=lambda k: int(k.split("_")[1]))):
            g = data.create_group(f"demo_{i}")
            g.attrs["model_file"] = src["data"][name].attrs["model_file"]
            states = np.array(src["data"][name]["states"])
            g.create_dataset("states", data=states)
            g.create_dataset("actions", data=np.array(src["data"][name]["actions"]))
            g.create_dataset("obs/object", data=np.zeros((len(states), 3)))
            g.attrs["num_samples"] = len(states)
            total += len(states)
        data.attrs["total"] = total


def test_import_robomimic_layout_matches_raw_import(robosuite_demo: dict[str, Any], tmp_path: Path) -> None:
    processed = tmp_path / "robomimic.hdf5"
    _to_robomimic_layout(robosuite_demo["path"], processed)
    report = import_robomimic(processed, tmp_path / "a.hdf5", progress=False)
    import_robomimic(robosuite_demo["path"], tmp_path / "b.hdf5", progress=False)
    assert report.layout == "robomimic"
    with EpisodeStore.open(tmp_path / "a.hdf5") as a, EpisodeStore.open(tmp_path / "b.hdf5") as b:
        for ea, eb in zip(a.episodes(), b.episodes(), strict=True):
            np.testing.assert_array_equal(ea.state_vec, eb.state_vec)
            np.testing.assert_array_equal(ea.action_vec, eb.action_vec)
            assert ea.obs["object"].shape == (len(ea), 3)


def _edit_copy(src: Path, dst: Path, **attrs: str) -> Path:
    shutil.copy(src, dst)
    with h5py.File(dst, "a") as f:
        for k, v in attrs.items():
            f["data"].attrs[k] = v
    return dst


def test_import_refuses_what_it_cannot_convert(robosuite_demo: dict[str, Any], tmp_path: Path) -> None:
    raw = robosuite_demo["path"]
    lift = _edit_copy(raw, tmp_path / "lift.hdf5", env="Lift")
    with pytest.raises(DatasetError, match="robosuite env 'Lift', which no task of ours models"):
        import_robomimic(lift, tmp_path / "o1.hdf5", progress=False)
    with h5py.File(raw, "r") as f:
        info = json.loads(f["data"].attrs["env_info"])
    kinova = _edit_copy(raw, tmp_path / "kinova.hdf5", env_info=json.dumps({**info, "robots": "Kinova3"}))
    with pytest.raises(DatasetError, match=r"robot 'Kinova3'.*supports robots"):
        import_robomimic(kinova, tmp_path / "o2.hdf5", progress=False)
    two = _edit_copy(raw, tmp_path / "two.hdf5", env_info=json.dumps({**info, "robots": ["Panda", "Panda"]}))
    with pytest.raises(DatasetError, match="only single-arm datasets"):
        import_robomimic(two, tmp_path / "o3.hdf5", progress=False)
    bare = tmp_path / "bare.hdf5"
    with h5py.File(bare, "w") as f:
        f.create_group("data").create_group("demo_0")
    with pytest.raises(DatasetError, match="neither 'env_args'"):
        import_robomimic(bare, tmp_path / "o4.hdf5", progress=False)
    junk = tmp_path / "junk.hdf5"
    junk.write_bytes(b"\x00" * 100)
    with pytest.raises(DatasetError, match="not an HDF5 file"):
        import_robomimic(junk, tmp_path / "o5.hdf5", progress=False)
    for name, edit, message in [
        ("flat", lambda x: x[:, 0], "must be 2-D arrays"),
        ("nan", lambda x: np.where(np.arange(len(x))[:, None] == 3, np.nan, x), "NaN or inf"),
    ]:
        bad = tmp_path / f"{name}.hdf5"
        shutil.copy(raw, bad)
        with h5py.File(bad, "a") as f:
            g = next(iter(f["data"].values()))
            states = edit(np.asarray(g["states"]))
            del g["states"]
            g.create_dataset("states", data=states)
        with pytest.raises(DatasetError, match=message):
            import_robomimic(bad, tmp_path / f"o_{name}.hdf5", progress=False)
    assert not (tmp_path / "o1.hdf5").exists()  # nothing half-written on refusal


# ---- LeRobot export -----------------------------------------------------------------------------------------------


def _episode(i: int, T: int, task: str = "stack") -> Episode:
    rng = np.random.default_rng(i)
    mode = np.zeros(T, dtype=np.int8)
    mode[2:5] = 1
    return Episode(
        task=task,
        robot="Panda",
        seed=i,
        state_vec=rng.normal(size=(T, spec.STATE_DIM)),
        action_vec=rng.normal(size=(T, spec.ACTION_DIM)),
        object_mask=np.tile([True, True, False, False], (T, 1)),
        action_mode=mode,
        sim_states=rng.normal(size=(T, 10)),
        env_actions=rng.normal(size=(T, 7)),
        entity_extents=np.full((spec.NUM_SLOTS, 3), 0.04),
        success=i != 1,
    )


@pytest.fixture
def store_path(tmp_path: Path) -> Path:
    path = tmp_path / "s.hdf5"
    with EpisodeStore.open(path, "a") as store:
        for i, (T, task) in enumerate([(12, "stack"), (7, "stack"), (9, "nut_round")]):
            store.append(_episode(i, T, task))
    return path


ARROW_TYPES = {"float32": pa.float32(), "int64": pa.int64(), "bool": pa.bool_()}


def test_export_lerobot_matches_the_v3_schema_and_round_trips(store_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "lerobot"
    result = export_lerobot(store_path, out)
    assert result["episodes"] == 3 and result["frames"] == 28
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (3, 28, 2)
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["splits"] == {"train": "0:3"}
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):  # LeRobot's DEFAULT_FEATURES
        assert info["features"][key]["shape"] == [1]
    assert info["features"]["observation.state"]["shape"] == [36]
    assert len(info["features"]["observation.state"]["names"]) == 36
    assert info["features"]["action"]["shape"] == [8]
    assert info["features"][INTERVENTION_KEY] == {"dtype": "float32", "shape": [1], "names": ["is_intervention"]}

    table = pq.read_table(out / info["data_path"].format(chunk_index=0, file_index=0))
    assert set(table.column_names) == set(info["features"])
    for key, ft in info["features"].items():  # every column has the dtype and shape info.json declares
        col_type = table.schema.field(key).type
        if ft["shape"] == [1]:
            assert col_type == ARROW_TYPES[ft["dtype"]], key
        else:
            assert col_type == pa.list_(ARROW_TYPES[ft["dtype"]], ft["shape"][0]), key

    with EpisodeStore.open(store_path) as store:
        eps = list(store.episodes())
    state = np.array(table.column("observation.state").to_pylist(), dtype=np.float32)
    action = np.array(table.column("action").to_pylist(), dtype=np.float32)
    np.testing.assert_array_equal(state, np.concatenate([e.state_vec for e in eps]).astype(np.float32))
    np.testing.assert_array_equal(action, np.concatenate([e.action_vec for e in eps]).astype(np.float32))
    interv = np.array(table.column(INTERVENTION_KEY).to_pylist())
    np.testing.assert_array_equal(interv, np.concatenate([e.action_mode == 1 for e in eps]).astype(float))
    assert table.column("index").to_pylist() == list(range(28))
    assert table.column("episode_index").to_pylist() == [0] * 12 + [1] * 7 + [2] * 9
    assert table.column("frame_index").to_pylist()[12:19] == list(range(7))
    np.testing.assert_allclose(table.column("timestamp").to_pylist()[:3], [0.0, 0.05, 0.1], atol=1e-7)

    tasks = pq.read_table(out / "meta" / "tasks.parquet")
    task_of = dict(zip(tasks.column("task_index").to_pylist(), tasks.column("task").to_pylist(), strict=True))
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]
    assert table.column("task_index").to_pylist() == [0] * 19 + [1] * 9
    assert task_of[1].lower().startswith("b.") or task_of[1] == "nut_round"

    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["length"] for e in episodes] == [12, 7, 9]
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == [(0, 12), (12, 19), (19, 28)]
    assert [e["success"] for e in episodes] == [True, False, True]
    assert episodes[2]["tasks"] == [task_of[1]]
    assert (episodes[0]["data/chunk_index"], episodes[0]["data/file_index"]) == (0, 0)
    np.testing.assert_allclose(
        episodes[1]["stats/action/mean"], eps[1].action_vec.astype(np.float32).mean(0), rtol=1e-6
    )

    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert set(stats) == set(info["features"])
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.astype(np.float64).mean(0), rtol=1e-9)
    np.testing.assert_allclose(stats["observation.state"]["std"], state.astype(np.float64).std(0), rtol=1e-9)
    np.testing.assert_array_equal(stats["action"]["min"], action.min(0))
    assert stats["action"]["count"] == [28]
    assert stats[INTERVENTION_KEY]["mean"] == pytest.approx([9 / 28])


def test_export_a_split_and_refuse_to_overwrite(store_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "lerobot"
    assert export_lerobot(store_path, out, mask="train")["episodes"] == 2  # the failed episode is not in train
    with pytest.raises(DatasetError, match="already holds a LeRobot dataset"):
        export_lerobot(store_path, out)
    assert export_lerobot(store_path, out, overwrite=True)["episodes"] == 3
    assert set(feature_spec()) >= {"observation.state", "action", INTERVENTION_KEY}


def test_cli_import_robomimic(
    robosuite_demo: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from assistive_teleop.cli import main

    out = tmp_path / "cli.hdf5"
    main(["import-robomimic", str(robosuite_demo["path"]), "--out", str(out), "--limit", "1"])
    printed = capsys.readouterr().out
    report = json.loads(printed[printed.index("{") : printed.rindex("}") + 1])
    assert (report["episodes"], report["task"], report["frames"]) == (1, "stack", 24)
    with EpisodeStore.open(out) as store:
        assert len(store) == 1 and store.read(0).attrs["source_demo"] == "demo_1"
