"""Export an episode store as a LeRobot v3.0 dataset (parquet + JSON, written with pyarrow; no lerobot needed).

Layout (LeRobot's ``CHUNK_FILE_PATTERN``; episodes never straddle files)::

    DIR/data/chunk-000/file-000.parquet        one row per frame
    DIR/meta/info.json                          codebase_version "v3.0", fps, features, paths, totals
    DIR/meta/stats.json                         mean/std/min/max/count per numeric feature
    DIR/meta/tasks.parquet                      task string (pandas index "task") -> task_index
    DIR/meta/episodes/chunk-000/file-000.parquet one row per episode: length, tasks, frame ranges, stats/...

Frame features: ``observation.state`` (36, spec.py layout), ``action`` (8, absolute target + gripper
command), ``complementary_info.is_intervention`` (1.0 where a human intervened during assisted tele-op, as
LeRobot's human-in-the-loop recorder writes it), ``complementary_info.action_mode`` (-1 demo, 0 robot,
1 human), ``complementary_info.object_mask`` (4 slot presence flags), ``next.done``, and LeRobot's defaults
``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.errors import DatasetError

__all__ = [
    "CODEBASE_VERSION",
    "DATA_PATH",
    "EPISODES_PATH",
    "INTERVENTION_KEY",
    "export_lerobot",
    "feature_spec",
    "state_names",
]

CODEBASE_VERSION = "v3.0"
CHUNK_FILE_PATTERN = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE_PATTERN + ".parquet"
EPISODES_PATH = "meta/episodes/" + CHUNK_FILE_PATTERN + ".parquet"
CHUNKS_SIZE = 1000  # files per chunk directory (LeRobot's default)
DATA_FILE_SIZE_MB = 100  # LeRobot's default upper bound per data file
INTERVENTION_KEY = "complementary_info.is_intervention"


def state_names() -> list[str]:
    pose = ["x", "y", "z", "qx", "qy", "qz", "qw"]
    names = [f"ee_{p}" for p in pose] + ["gripper"]
    for j in range(spec.NUM_SLOTS):
        names += [f"obj{j}_{p}" for p in pose]
    return names


def action_names() -> list[str]:
    return [f"target_{p}" for p in ("x", "y", "z", "qx", "qy", "qz", "qw")] + ["gripper_cmd"]


def feature_spec() -> dict[str, dict[str, Any]]:
    """The ``features`` of info.json: dtype, shape and names per column."""
    scalar = {"shape": [1], "names": None}
    return {
        "observation.state": {"dtype": "float32", "shape": [spec.STATE_DIM], "names": state_names()},
        "action": {"dtype": "float32", "shape": [spec.ACTION_DIM], "names": action_names()},
        INTERVENTION_KEY: {"dtype": "float32", "shape": [1], "names": ["is_intervention"]},
        "complementary_info.action_mode": {"dtype": "int64", "shape": [1], "names": ["action_mode"]},
        "complementary_info.object_mask": {
            "dtype": "float32",
            "shape": [spec.NUM_SLOTS],
            "names": [f"slot{j}_present" for j in range(spec.NUM_SLOTS)],
        },
        "next.done": {"dtype": "bool", **scalar},
        "timestamp": {"dtype": "float32", **scalar},
        "frame_index": {"dtype": "int64", **scalar},
        "episode_index": {"dtype": "int64", **scalar},
        "index": {"dtype": "int64", **scalar},
        "task_index": {"dtype": "int64", **scalar},
    }


def _arrow_column(values: NDArray[Any], ft: dict[str, Any]) -> pa.Array:
    dtype = {"float32": pa.float32(), "int64": pa.int64(), "bool": pa.bool_()}[ft["dtype"]]
    if ft["shape"] == [1]:
        return pa.array(values.reshape(-1), type=dtype)
    n = ft["shape"][0]
    flat = pa.array(values.reshape(-1), type=dtype)
    return pa.FixedSizeListArray.from_arrays(flat, n)


def _frames(ep: Episode, episode_index: int, start: int, task_index: int, fps: int) -> dict[str, NDArray[Any]]:
    T = len(ep)
    done = np.zeros(T, dtype=bool)
    done[-1] = True
    return {
        "observation.state": ep.state_vec.astype(np.float32),
        "action": ep.action_vec.astype(np.float32),
        INTERVENTION_KEY: (ep.action_mode == spec.ActionMode.HUMAN).astype(np.float32)[:, None],
        "complementary_info.action_mode": ep.action_mode.astype(np.int64)[:, None],
        "complementary_info.object_mask": ep.object_mask.astype(np.float32),
        "next.done": done[:, None],
        "timestamp": (np.arange(T) / fps).astype(np.float32)[:, None],
        "frame_index": np.arange(T, dtype=np.int64)[:, None],
        "episode_index": np.full((T, 1), episode_index, dtype=np.int64),
        "index": np.arange(start, start + T, dtype=np.int64)[:, None],
        "task_index": np.full((T, 1), task_index, dtype=np.int64),
    }


def _stats(values: NDArray[Any]) -> dict[str, list[float] | list[int]]:
    """LeRobot's per-feature stats over frames: (dim,) lists of mean/std/min/max and count [N]."""
    x = values.reshape(len(values), -1).astype(np.float64)
    return {
        "mean": x.mean(axis=0).tolist(),
        "std": x.std(axis=0).tolist(),
        "min": x.min(axis=0).tolist(),
        "max": x.max(axis=0).tolist(),
        "count": [len(x)],
    }


@dataclass
class _FileWriter:
    """Concatenates episodes' frames into data files of at most DATA_FILE_SIZE_MB, episode-aligned."""

    root: Path
    features: dict[str, dict[str, Any]]
    chunk: int = 0
    file: int = 0
    pending: list[dict[str, NDArray[Any]]] = field(default_factory=list)
    pending_bytes: int = 0

    def location(self) -> tuple[int, int]:
        return self.chunk, self.file

    def add(self, frames: dict[str, NDArray[Any]]) -> tuple[int, int]:
        nbytes = sum(v.nbytes for v in frames.values())
        if self.pending and self.pending_bytes + nbytes > DATA_FILE_SIZE_MB * 1024**2:
            self.flush()
            self.file += 1
            if self.file == CHUNKS_SIZE:
                self.chunk, self.file = self.chunk + 1, 0
        self.pending.append(frames)
        self.pending_bytes += nbytes
        return self.location()

    def flush(self) -> None:
        if not self.pending:
            return
        cols = {k: np.concatenate([p[k] for p in self.pending]) for k in self.features}
        table = pa.table({k: _arrow_column(cols[k], self.features[k]) for k in self.features})
        path = self.root / DATA_PATH.format(chunk_index=self.chunk, file_index=self.file)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, path)
        self.pending, self.pending_bytes = [], 0


def _task_strings(tasks: Iterable[str]) -> dict[str, str]:
    """Our task name -> the language instruction LeRobot stores (the task's description when known)."""
    out = {}
    for name in tasks:
        try:
            from assistive_teleop.sim import task_class

            out[name] = task_class(name).spec.description
        except Exception:  # a task this install does not model (e.g. an imported dataset's): use its name
            out[name] = name
    return out


def _write_tasks(path: Path, tasks: list[str]) -> None:
    # pandas metadata makes pd.read_parquet give LeRobot's frame: index "task", column "task_index".
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
        ],
    }
    schema = pa.schema(
        [("task_index", pa.int64()), ("task", pa.string())], metadata={"pandas": json.dumps(pandas_meta)}
    )
    table = pa.table({"task_index": np.arange(len(tasks), dtype=np.int64), "task": tasks}, schema=schema)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)


def export_lerobot(
    src: str | Path, out: str | Path, mask: str | None = None, fps: int = 20, overwrite: bool = False
) -> dict[str, Any]:
    """Write the episodes of store ``src`` (a split via ``mask``, default all) as a LeRobot v3.0 dataset."""
    out = Path(out)
    if (out / "meta" / "info.json").exists() and not overwrite:
        raise DatasetError(f"{out} already holds a LeRobot dataset; choose another --out or pass --overwrite")
    features = feature_spec()
    writer = _FileWriter(out, features)
    episodes_rows: list[dict[str, Any]] = []
    all_frames: dict[str, list[NDArray[Any]]] = {k: [] for k in features}
    task_index: dict[str, int] = {}
    robot_types: set[str] = set()
    total = 0
    with EpisodeStore.open(src) as store:
        if len(store) == 0:
            raise DatasetError(f"{src} holds no episodes; nothing to export")
        names = store.names(mask)  # type: ignore[arg-type]
        for ep_index, name in enumerate(names):
            ep = store.read(name)
            ti = task_index.setdefault(ep.task, len(task_index))
            robot_types.add(ep.robot)
            frames = _frames(ep, ep_index, total, ti, fps)
            chunk, file = writer.add(frames)
            for k, v in frames.items():
                all_frames[k].append(v)
            row: dict[str, Any] = {
                "episode_index": ep_index,
                "tasks": [ep.task],
                "length": len(ep),
                "data/chunk_index": chunk,
                "data/file_index": file,
                "dataset_from_index": total,
                "dataset_to_index": total + len(ep),
                "meta/episodes/chunk_index": 0,
                "meta/episodes/file_index": 0,
                "success": bool(ep.success),
                "source_demo": name,
            }
            for k, v in frames.items():
                for stat, val in _stats(v).items():
                    row[f"stats/{k}/{stat}"] = val
            episodes_rows.append(row)
            total += len(ep)
    writer.flush()
    if not episodes_rows:
        raise DatasetError(f"{src}: mask {mask!r} selects no episodes; nothing to export")
    descriptions = _task_strings(task_index)
    tasks = [descriptions[t] for t in task_index]
    for row in episodes_rows:
        row["tasks"] = [descriptions[t] for t in row["tasks"]]
    ep_path = out / EPISODES_PATH.format(chunk_index=0, file_index=0)
    ep_path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(episodes_rows), ep_path)
    _write_tasks(out / "meta" / "tasks.parquet", tasks)
    stats = {k: _stats(np.concatenate(v)) for k, v in all_frames.items()}
    (out / "meta" / "stats.json").write_text(json.dumps(stats, indent=2))
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ",".join(sorted(robot_types)),
        "total_episodes": len(episodes_rows),
        "total_frames": total,
        "total_tasks": len(tasks),
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILE_SIZE_MB,
        "video_files_size_in_mb": 500,
        "fps": fps,
        "splits": {"train": f"0:{len(episodes_rows)}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": features,
    }
    (out / "meta" / "info.json").write_text(json.dumps(info, indent=2))
    return {"out": str(out), "episodes": len(episodes_rows), "frames": total, "tasks": tasks}
