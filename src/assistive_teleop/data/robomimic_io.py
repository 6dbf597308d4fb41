"""Import robosuite / robomimic HDF5 demonstrations into the episode store by replaying their simulator states.

Two input layouts are read:

- robosuite's raw ``demo.hdf5`` (``DataCollectionWrapper`` + ``gather_demonstrations_as_hdf5``): ``data``
  attrs ``env`` and ``env_info`` (JSON: robots, controller_configs), ``data/demo_N`` with attr ``model_file``
  and datasets ``states`` and ``actions``;
- robomimic's processed layout: ``data`` attr ``env_args`` (JSON: env_name, env_kwargs), ``data/demo_N`` with
  ``model_file``, ``num_samples``, ``states``, ``actions`` and ``obs/`` (copied over as it is).

Each demo's scene is rebuilt exactly from its ``model_file`` (robosuite's ``reset_from_xml_string``) inside
the matching task of ours, and each stored state is restored to compute our state vector. Actions become
absolute world-frame grip-site targets:

- if the dataset's arm controller took absolute world-frame poses, its actions are converted directly
  (position, rotation vector -> quaternion);
- otherwise (robosuite's default delta OSC, or any other controller) the target of step t is the grip-site
  pose *reached at step t+1* (the last step holds its own pose). This needs no knowledge of the controller's
  scaling or reference frame, and is exactly what our absolute controller must track to retrace the demo.

The gripper command is 1 (close) where the dataset's last action dimension is positive (robosuite: -1 open,
+1 close). The original actions are kept as ``actions`` (Episode.env_actions) and the original env
description as ``env_args``, so the store stays replayable in the original environment.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.store import EpisodeStore, open_hdf5
from assistive_teleop.errors import DatasetError, TaskError

__all__ = ["ENV_TO_TASK", "ImportReport", "import_robomimic", "read_source_meta"]

# robosuite environment class -> our task. PickPlace variants are all our pick_place task.
ENV_TO_TASK: dict[str, str] = {
    "Stack": "stack",
    "NutAssemblyRound": "nut_round",
    "PickPlace": "pick_place",
    "PickPlaceSingle": "pick_place",
    "PickPlaceCan": "pick_place",
    "PickPlaceMilk": "pick_place",
    "PickPlaceBread": "pick_place",
    "PickPlaceCereal": "pick_place",
}

_ASSET_RE = re.compile(r'file="([^"]*?/robosuite/models/assets/)([^"]*)"')


@dataclass(frozen=True)
class SourceMeta:
    """What an input file says about itself."""

    layout: str  # "robosuite-raw" or "robomimic"
    env_name: str
    robot: str
    env_args: dict[str, Any]  # robomimic-style description of the source environment
    absolute_actions: bool  # the arm controller took absolute world-frame poses


@dataclass(frozen=True)
class ImportReport:
    source: str
    out: str
    layout: str
    env_name: str
    task: str
    robot: str
    episodes: int
    successes: int
    frames: int
    action_source: str

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def _json_attr(attrs: h5py.AttributeManager, key: str, path: Path) -> dict[str, Any]:
    try:
        out = json.loads(str(attrs[key]))
    except json.JSONDecodeError as e:
        raise DatasetError(f"{path}: data attribute {key!r} is not valid JSON ({e})") from e
    if not isinstance(out, dict):
        raise DatasetError(f"{path}: data attribute {key!r} is not a JSON object")
    return out


def _arm_is_absolute_world(controller_configs: Any) -> bool:
    cfgs = controller_configs if isinstance(controller_configs, list) else [controller_configs]
    for cfg in cfgs:
        if not isinstance(cfg, dict):
            continue
        arm = cfg.get("body_parts", {}).get("right", cfg)  # composite (robosuite 1.5) or part config
        if arm.get("input_type") == "absolute" and arm.get("input_ref_frame", "base") == "world":
            return True
    return False


def read_source_meta(f: h5py.File, path: Path) -> SourceMeta:
    """Identify the layout, environment and robot of a robosuite/robomimic file, or say why it cannot be read."""
    if "data" not in f:
        raise DatasetError(f"{path} has no 'data' group: not a robosuite or robomimic dataset")
    data = f["data"]
    if "assistive_teleop_format" in data.attrs:
        raise DatasetError(f"{path} is already an assistive-teleop episode store; there is nothing to import")
    if "env_args" in data.attrs:
        layout = "robomimic"
        env_args = _json_attr(data.attrs, "env_args", path)
        env_name = str(env_args.get("env_name", ""))
        kwargs = env_args.get("env_kwargs", {})
    elif "env_info" in data.attrs or "env" in data.attrs:
        layout = "robosuite-raw"
        info = _json_attr(data.attrs, "env_info", path) if "env_info" in data.attrs else {}
        env_name = str(data.attrs.get("env", info.get("env_name", "")))
        kwargs = {k: v for k, v in info.items() if k != "env_name"}
        env_args = {"env_name": env_name, "type": 1, "env_kwargs": kwargs}
    else:
        raise DatasetError(
            f"{path}: the 'data' group has neither 'env_args' (robomimic) nor 'env'/'env_info' (robosuite) "
            "attributes, so the environment it was recorded in is unknown"
        )
    if not isinstance(kwargs, dict):
        raise DatasetError(f"{path}: env_args' env_kwargs must be a JSON object, got {type(kwargs).__name__}")
    robots = kwargs.get("robots", "Panda")
    robots = [robots] if isinstance(robots, str) else list(robots)
    if len(robots) != 1:
        raise DatasetError(f"{path} was recorded with robots {robots}; only single-arm datasets can be imported")
    return SourceMeta(
        layout=layout,
        env_name=env_name,
        robot=str(robots[0]),
        env_args=env_args,
        absolute_actions=_arm_is_absolute_world(kwargs.get("controller_configs")),
    )


def _local_assets(xml: str) -> str:
    """Point mesh/texture paths of another machine's robosuite install at this one's (as robomimic does)."""
    import robosuite

    assets = str(Path(robosuite.__file__).parent / "models" / "assets") + "/"
    return _ASSET_RE.sub(lambda m: f'file="{assets}{m.group(2)}"', xml)


def _demo_names(data: h5py.Group) -> list[str]:
    names = [k for k in data if re.fullmatch(r"demo_\d+", k)]
    return sorted(names, key=lambda k: int(k.split("_")[1]))


def _absolute_targets(actions: NDArray[np.float64]) -> NDArray[np.float64]:
    """Absolute world-frame actions [x, y, z, rotvec(3), gripper] -> target poses (T, 7)."""
    quat = geo.quat_canonical(geo.quat_from_rotvec(actions[:, 3:6]))
    return np.concatenate([actions[:, :3], quat], axis=1)


def import_robomimic(
    src: str | Path,
    out: str | Path,
    task: str | None = None,
    limit: int | None = None,
    progress: bool = True,
) -> ImportReport:
    """Convert a robosuite/robomimic HDF5 file into an episode store at ``out`` (appending if it exists).

    ``task`` overrides the task chosen from the file's environment name (see ``ENV_TO_TASK``); ``limit``
    imports only the first demos.
    """
    from tqdm import tqdm

    from assistive_teleop.sim import make_task

    src, out = Path(src), Path(out)
    if src.resolve() == out.resolve():
        raise DatasetError(f"--out must differ from the input file {src}")
    with open_hdf5(src) as f:
        meta = read_source_meta(f, src)
        task_name = task or ENV_TO_TASK.get(meta.env_name)
        if task_name is None:
            raise DatasetError(
                f"{src} was recorded in robosuite env {meta.env_name!r}, which no task of ours models (known: "
                f"{', '.join(sorted(ENV_TO_TASK))}); pass --task to choose one if the scene matches it"
            )
        try:
            sim_task = make_task(task_name, seed=0, robot=meta.robot)
        except TaskError as e:
            raise DatasetError(f"cannot import {src} (env {meta.env_name!r}, robot {meta.robot!r}): {e}") from e
        names = _demo_names(f["data"])
        if not names:
            raise DatasetError(f"{src} holds no demo_N groups")
        if limit is not None:
            names = names[:limit]
        env_args = {**meta.env_args, "assistive_teleop_task": task_name, "imported_from": meta.layout}
        successes = frames = 0
        loaded: dict[str, str] = {}
        try:
            with EpisodeStore.open(out, "a", env_args=env_args) as store:
                for name in tqdm(names, desc=f"import {src.name}", disable=not progress):
                    ep = _convert_demo(f["data"][name], sim_task, task_name, meta, f"{src}:data/{name}", loaded)
                    ep.attrs.update({"source_file": str(src), "source_demo": name})
                    store.append(ep)
                    successes += int(ep.success)
                    frames += len(ep)
        finally:
            sim_task.close()
    return ImportReport(
        source=str(src),
        out=str(out),
        layout=meta.layout,
        env_name=meta.env_name,
        task=task_name,
        robot=meta.robot,
        episodes=len(names),
        successes=successes,
        frames=frames,
        action_source="absolute_actions" if meta.absolute_actions else "next_grip_pose",
    )


def _convert_demo(
    g: h5py.Group, sim_task: Any, task_name: str, meta: SourceMeta, where: str, loaded: dict[str, str]
) -> Episode:
    """One demo -> an Episode, replayed in ``sim_task``; ``loaded["xml"]`` is the scene it currently holds."""
    for key in ("states", "actions"):
        if key not in g:
            raise DatasetError(f"{where} has no {key!r} dataset; it cannot be replayed")
    xml = str(g.attrs.get("model_file", ""))
    if not xml:
        raise DatasetError(f"{where} has no 'model_file' attribute; its scene cannot be rebuilt")
    states = np.asarray(g["states"], dtype=np.float64)  # (T, S)
    actions = np.asarray(g["actions"], dtype=np.float64)  # (T, A)
    if states.ndim != 2 or actions.ndim != 2 or actions.shape[-1] < 1:
        raise DatasetError(
            f"{where}: 'states' {states.shape} and 'actions' {actions.shape} must be 2-D arrays, one row per step"
        )
    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(actions))):
        raise DatasetError(
            f"{where}: 'states' or 'actions' hold NaN or inf; the demo is damaged and cannot be replayed"
        )
    T = len(states)
    if T == 0 or len(actions) != T:
        raise DatasetError(f"{where}: {T} states but {len(actions)} actions; expected one action per state")
    env = sim_task.env
    xml = _local_assets(xml)
    if loaded.get("xml") != xml:  # compiling a scene costs ~1 s, and the demos of a file usually share one
        try:
            env.reset_from_xml_string(xml)
        except Exception as e:  # MuJoCo's XML errors are plain exceptions
            raise DatasetError(f"{where}: its model_file does not load in MuJoCo ({e})") from e
        loaded["xml"] = xml
    n_state = len(sim_task.get_sim_state())
    if states.shape[1] != n_state:
        raise DatasetError(
            f"{where}: states have {states.shape[1]} values but the scene's simulator state has {n_state}"
        )
    state_vec = np.stack([sim_task.set_sim_state(s) for s in states])  # (T, 36)
    arm = env.robots[0].arms[0]
    site_pos = np.asarray(env.sim.data.site_xpos[env.robots[0].eef_site_id[arm]])
    if not np.allclose(site_pos, state_vec[-1, :3], atol=1e-9):
        raise DatasetError(
            f"{where}: after loading its scene, task {task_name!r} does not track the robot's grip site; the "
            "file's scene is not laid out like this task's (wrong --task?)"
        )
    success = bool(sim_task.success())
    if meta.absolute_actions:
        target = _absolute_targets(actions)
    else:
        ee = state_vec[:, spec.STATE_EE_POSE]
        target = np.concatenate([ee[1:], ee[-1:]], axis=0)  # (T, 7): the pose reached one step later
    grip = (actions[:, -1] > 0).astype(np.float64)[:, None]
    obs = {k: np.asarray(v) for k, v in g["obs"].items()} if "obs" in g else {}
    return Episode(
        task=task_name,
        robot=meta.robot,
        seed=-1,  # unknown: the scene is the model_file + states, not a seed of ours
        state_vec=state_vec,
        action_vec=np.concatenate([target, grip], axis=1),
        object_mask=np.tile(sim_task.object_mask, (T, 1)),
        action_mode=np.full(T, spec.ActionMode.DEMO, dtype=np.int8),
        sim_states=states,
        env_actions=actions,
        entity_extents=sim_task.spec.slot_extents,
        success=success,
        model_file=str(g.attrs["model_file"]),
        obs=obs,
        attrs={"action_source": "absolute_actions" if meta.absolute_actions else "next_grip_pose"},
    )
