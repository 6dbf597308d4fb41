"""The episode store: an HDF5 file in robomimic's layout, made crash-safe by a journal of one file per episode.

Layout of ``F.hdf5`` (what robomimic and robosuite tools read)::

    data/                        attrs: total (frames), env_args (JSON), assistive_teleop_format, num_demos
      demo_0/                    attrs: num_samples, model_file, success, task, robot, seed, entity_extents,
                                        episode_attrs (JSON of Episode.attrs) + each scalar of Episode.attrs
        actions     (T, A)       the action the robosuite env received (Episode.env_actions)
        states      (T, S)       flattened simulator state, for exact replay (Episode.sim_states)
        rewards (T,), dones (T,) sparse: 1 on the last step of a successful / of every episode
        obs/<key>   (T, ...)     Episode.obs
        state_vec   (T, 36)      spec.py state vector
        action_vec  (T, 8)       absolute world-frame target + gripper command
        object_mask (T, 4)       slot presence
        action_mode (T,)         -1 demonstration, 0 robot, 1 human intervention
    mask/train, mask/valid       demo names (bytes); failed episodes are in neither
    mask/all                     every committed demo

Crash safety. HDF5 is not crash-safe: a file open for writing when its process dies can be left unreadable.
So the source of truth is the journal ``F.hdf5.journal/``, one small HDF5 file per episode, each written
under a temporary name, fsync'd and renamed into place (the rename is the commit; a committed file is never
written again). ``F.hdf5`` is the robomimic-compatible view built from the journal: an append first commits
the journal file, then copies the episode into ``F.hdf5`` in place. If the process dies during that copy,
the next open notices that ``F.hdf5`` is behind or unreadable and brings it up to date (or rebuilds it into
a temporary file renamed over it). A crash therefore loses at most the episode in flight. Readers read the
immutable journal files when the journal is present, so reading while another process appends is safe.

Split: demo ``k`` is in the validation mask when ``k % VALID_EVERY == VALID_EVERY - 1`` (deterministic from
the index), the others in the training mask; failed episodes are in neither.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import h5py
import numpy as np

from assistive_teleop.data.episode import Episode
from assistive_teleop.errors import DatasetError

__all__ = ["FORMAT_ATTR", "FORMAT_VERSION", "VALID_EVERY", "EpisodeStore", "check_store_file", "open_hdf5", "split_of"]

FORMAT_ATTR = "assistive_teleop_format"
FORMAT_VERSION = 1
VALID_EVERY = 10  # every 10th demo (index 9, 19, ...) is held out for validation

Mask = Literal["train", "valid", "all"]
_DEMO_RE = re.compile(r"^demo_(\d+)$")
_JOURNAL_RE = re.compile(r"^demo_(\d+)\.h5$")
_LIBVER = ("v108", "latest")  # dense attribute storage: model_file XML can exceed HDF5's 64 kB attribute limit
_PER_STEP = ("state_vec", "action_vec", "object_mask", "action_mode")


def split_of(index: int, success: bool) -> Literal["train", "valid"] | None:
    """The mask a demo belongs to: None for a failed episode (kept out of training and validation)."""
    if not success:
        return None
    return "valid" if index % VALID_EVERY == VALID_EVERY - 1 else "train"


def demo_name(index: int) -> str:
    return f"demo_{index}"


def _demo_index(name: str) -> int:
    m = _DEMO_RE.match(name)
    if m is None:
        raise DatasetError(f"{name!r} is not a demo name (expected demo_<N>)")
    return int(m.group(1))


# ---- low level: files, fsync, one demo group ---------------------------------------------------------------


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    _fsync_file(tmp)
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _write_demo(parent: h5py.Group, name: str, ep: Episode) -> None:
    """Write ``ep`` as group ``parent/name``; ``num_samples`` is written last (it marks the group complete)."""
    g = parent.create_group(name)
    T = len(ep)
    big = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
    g.create_dataset("actions", data=np.asarray(ep.env_actions, dtype=np.float64), **big)
    g.create_dataset("states", data=np.asarray(ep.sim_states, dtype=np.float64), **big)
    rewards = np.zeros(T)
    rewards[-1] = float(ep.success)
    dones = np.zeros(T, dtype=np.int64)
    dones[-1] = 1
    g.create_dataset("rewards", data=rewards)
    g.create_dataset("dones", data=dones)
    g.create_dataset("state_vec", data=np.asarray(ep.state_vec, dtype=np.float64), **big)
    g.create_dataset("action_vec", data=np.asarray(ep.action_vec, dtype=np.float64), **big)
    g.create_dataset("object_mask", data=np.asarray(ep.object_mask, dtype=bool))
    g.create_dataset("action_mode", data=np.asarray(ep.action_mode, dtype=np.int8))
    obs = g.create_group("obs")
    for key, arr in ep.obs.items():
        obs.create_dataset(key, data=np.asarray(arr), **big)
    a = g.attrs
    a["model_file"] = ep.model_file
    a["success"] = bool(ep.success)
    a["task"] = ep.task
    a["robot"] = ep.robot
    a["seed"] = int(ep.seed)
    a["entity_extents"] = np.asarray(ep.entity_extents, dtype=np.float64)
    try:
        a["episode_attrs"] = json.dumps(ep.attrs)
    except TypeError as e:
        raise DatasetError(
            f"episode of task {ep.task!r}: Episode.attrs must be JSON-serialisable ({e}); store arrays in obs"
        ) from e
    for k, v in ep.attrs.items():  # scalars also as native attributes, for robomimic-side tools
        if isinstance(v, bool | int | float | str) and k not in a:
            a[k] = v
    a["num_samples"] = T


def _read_demo(g: h5py.Group, where: str) -> Episode:
    try:
        a = g.attrs
        return Episode(
            task=str(a["task"]),
            robot=str(a["robot"]),
            seed=int(a["seed"]),
            state_vec=np.array(g["state_vec"], dtype=np.float64),
            action_vec=np.array(g["action_vec"], dtype=np.float64),
            object_mask=np.array(g["object_mask"], dtype=bool),
            action_mode=np.array(g["action_mode"], dtype=np.int8),
            sim_states=np.array(g["states"], dtype=np.float64),
            env_actions=np.array(g["actions"], dtype=np.float64),
            entity_extents=np.array(a["entity_extents"], dtype=np.float64),
            success=bool(a["success"]),
            model_file=str(a["model_file"]),
            obs={k: np.array(v) for k, v in g["obs"].items()} if "obs" in g else {},
            attrs=_json_attr(str(a.get("episode_attrs", "{}")), f"{where}: episode_attrs"),
        )
    except KeyError as e:
        raise DatasetError(
            f"{where} lacks {e}; it is damaged or was not written by this store. Re-import or re-collect it."
        ) from e


def open_hdf5(path: Path, mode: str = "r") -> h5py.File:
    """Open an HDF5 file, turning h5py's errors into a DatasetError that says what is wrong and what to do."""
    if not path.exists():
        raise DatasetError(
            f"{path}: no such file. Check the path, or create a store with EpisodeStore.open(path, 'a')."
        )
    if path.is_dir():
        raise DatasetError(f"{path} is a directory, not an HDF5 episode store")
    if not h5py.is_hdf5(path):
        with open(path, "rb") as f:
            head = f.read(8)
        raise DatasetError(
            f"{path} is not an HDF5 file (it starts with {head!r}); an episode store is an .hdf5 file written "
            "by `assistive-teleop collect` or `assistive-teleop import-robomimic`"
        )
    try:
        # locking=False: readers and the single writer coordinate through the journal lock, not HDF5's.
        return h5py.File(path, mode, locking=False, libver=_LIBVER if mode != "r" else None)
    except OSError as e:
        raise DatasetError(
            f"{path} is truncated or corrupt and cannot be read ({e}). If a '{path.name}.journal' directory "
            "sits beside it, EpisodeStore.open(path, 'a') rebuilds the file from it; otherwise restore a copy."
        ) from e


def check_store_file(f: h5py.File, path: Path) -> h5py.Group:
    """Return the ``data`` group of one of our store files, or raise a DatasetError naming what the file is."""
    if "data" not in f or not isinstance(f["data"], h5py.Group):
        keys = ", ".join(sorted(f.keys())) or "none"
        raise DatasetError(
            f"{path} is an HDF5 file but not an episode store: it has no 'data' group (top-level keys: {keys})"
        )
    data = f["data"]
    if FORMAT_ATTR not in data.attrs:
        demos = [k for k in data if _DEMO_RE.match(k)]
        looks_robomimic = any(k in data.attrs for k in ("env_info", "env_args", "env")) or any(
            "states" in data[k] or "actions" in data[k] for k in demos[:3]
        )
        if looks_robomimic:
            raise DatasetError(
                f"{path} is a robosuite/robomimic file, not an assistive-teleop episode store; convert it with "
                f"`assistive-teleop import-robomimic {path} --out OUT.hdf5`"
            )
        raise DatasetError(f"{path} has a 'data' group but no '{FORMAT_ATTR}' attribute: not an episode store")
    version = int(data.attrs[FORMAT_ATTR])
    if version > FORMAT_VERSION:
        raise DatasetError(
            f"{path} has store format {version}, newer than this version of assistive-teleop reads "
            f"({FORMAT_VERSION}); upgrade assistive-teleop"
        )
    return data


@dataclass(frozen=True)
class _Entry:
    """What the store knows about a demo without reading its arrays."""

    index: int
    num_samples: int
    success: bool
    task: str
    robot: str
    human_steps: int  # steps not driven by the robot: a whole manual demo, or the interventions
    intervention_steps: int  # steps of human intervention during assisted tele-op (action_mode == 1)
    seed: int = -1  # the scene's seed (-1: unknown, e.g. an imported demo)

    @property
    def name(self) -> str:
        return demo_name(self.index)


def _entry_of(index: int, g: h5py.Group) -> _Entry:
    try:
        mode = np.asarray(g["action_mode"])
        return _Entry(
            index=index,
            num_samples=int(g.attrs["num_samples"]),
            success=bool(g.attrs["success"]),
            task=str(g.attrs["task"]),
            robot=str(g.attrs["robot"]),
            human_steps=int(np.sum(mode != 0)),
            intervention_steps=int(np.sum(mode == 1)),
            seed=int(g.attrs.get("seed", -1)),
        )
    except (KeyError, TypeError, ValueError) as e:
        raise DatasetError(
            f"{g.file.filename}: {g.name} lacks a field of this store's format or has a bad one ({e}); every "
            "demo needs the dataset action_mode and the attributes num_samples, success, task and robot. "
            "A robomimic file from elsewhere goes through `assistive-teleop import-robomimic`."
        ) from e


def _json_attr(text: str, where: str) -> dict[str, Any]:
    """A JSON object stored as text (``env_args``, ``episode_attrs``), or a DatasetError saying where."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise DatasetError(
            f"{where} is not valid JSON ({e}); the file was written by something else or is damaged"
        ) from e
    if not isinstance(value, dict):
        raise DatasetError(f"{where} must be a JSON object, got {type(value).__name__}")
    return value


# What h5py raises on a file whose metadata a killed writer left half-written (a bad checksum, "bad version
# number for message" while listing a group's links): the file opens, but its demo list cannot be read.
_DAMAGE = (OSError, KeyError, RuntimeError)


class _DamagedStore(DatasetError):
    """One of our store files whose demo list cannot be read: rebuilt where a journal has its demos."""

    def __init__(self, path: Path, e: Exception) -> None:
        super().__init__(
            f"{path}: its list of demos cannot be read ({e}); a writer was probably killed while appending. If a "
            f"'{path.name}.journal' directory sits beside it, EpisodeStore.open(path, 'a') rebuilds the file from "
            "it; otherwise restore a copy."
        )


def _complete_demos(data: h5py.Group) -> dict[int, h5py.Group]:
    """Demo groups of a main file whose write finished (``num_samples`` is written last).

    A link whose object cannot be read (h5py gives None, e.g. left by a writer killed mid-append) is not one.
    """
    out = {}
    for k, g in data.items():
        m = _DEMO_RE.match(k)
        if m and g is not None and "num_samples" in g.attrs:
            out[int(m.group(1))] = g
    return out


def _store_demos(f: h5py.File, path: Path) -> tuple[h5py.Group, dict[int, h5py.Group]]:
    """The ``data`` group and complete demos of our store file ``f``: a DatasetError if it is foreign, a
    _DamagedStore if it is ours but damaged."""
    try:
        data = check_store_file(f, path)
        return data, _complete_demos(data)
    except _DAMAGE as e:
        raise _DamagedStore(path, e) from e


# ---- the store ----------------------------------------------------------------------------------------------


class EpisodeStore:
    """An episode store on disk. Open it with ``EpisodeStore.open(path, mode)`` (a context manager).

    ``mode="r"`` reads; ``mode="a"`` reads and appends (creating the store if needed) and allows one writer
    at a time. ``env_args`` (robomimic's environment description, e.g. ``Task.env_args()``) is recorded
    when a store is created in ``"a"`` mode and kept afterwards.
    """

    def __init__(
        self, path: str | os.PathLike[str], mode: Literal["r", "a"] = "r", env_args: dict[str, Any] | None = None
    ):
        if mode not in ("r", "a"):
            raise DatasetError(f"EpisodeStore mode must be 'r' or 'a', got {mode!r}")
        self.path = Path(path)
        self.mode = mode
        self.journal = self.path.with_name(self.path.name + ".journal")
        self._lock_fd: int | None = None
        self._main_synced = False  # the main file holds exactly the journal's demos (checked or rebuilt)
        self._entries: dict[int, _Entry] = {}
        self._env_args: dict[str, Any] = {}
        self._from_journal = False
        if mode == "a":
            self._open_for_append(env_args)
        else:
            self._open_for_read()

    @classmethod
    def open(
        cls, path: str | os.PathLike[str], mode: Literal["r", "a"] = "r", env_args: dict[str, Any] | None = None
    ) -> EpisodeStore:
        return cls(path, mode, env_args)

    def __enter__(self) -> EpisodeStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._lock_fd is not None:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    # ---- opening -------------------------------------------------------------------------------------------

    def _try_lock(self) -> bool:
        fd = os.open(self.journal / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        self._lock_fd = fd
        return True

    def _journal_indices(self) -> list[int]:
        if not self.journal.is_dir():
            return []
        return sorted(int(m.group(1)) for p in self.journal.iterdir() if (m := _JOURNAL_RE.match(p.name)))

    def _journal_file(self, index: int) -> Path:
        return self.journal / f"demo_{index}.h5"

    def _open_for_append(self, env_args: dict[str, Any] | None) -> None:
        had_journal = self.journal.is_dir()
        if self.path.exists() and not had_journal:
            with open_hdf5(self.path) as f:  # refuse a foreign or damaged file before creating anything beside it
                _store_demos(f, self.path)
        self.journal.mkdir(parents=True, exist_ok=True)
        if not self._try_lock():
            raise DatasetError(
                f"{self.path} is open for appending in another process; one writer at a time. Wait for it to "
                "finish, or append to another file."
            )
        for p in self.journal.iterdir():  # leftovers of writes that were killed before their commit
            if p.name.endswith(".tmp"):
                p.unlink()
        tmp_main = self._rebuild_tmp_path()
        if tmp_main.exists():
            tmp_main.unlink()
        self._adopt_main()
        env_file = self.journal / "env_args.json"
        if env_file.exists():
            self._env_args = _json_attr(env_file.read_text(), str(env_file))
        elif env_args is not None:
            self._env_args = dict(env_args)
            _atomic_write_text(env_file, json.dumps(self._env_args))
        self._load_journal_entries()
        self._sync_main()
        self._from_journal = True

    def _adopt_main(self) -> None:
        """Copy into the journal every complete demo of the main file that the journal lacks (first append)."""
        if not self.path.exists():
            return
        try:
            f = open_hdf5(self.path)
        except DatasetError:
            if self._journal_indices():
                return  # unreadable, but the journal has everything: _sync_main rebuilds it
            raise
        with f:
            try:
                data, complete = _store_demos(f, self.path)
            except _DamagedStore:
                if self._journal_indices():
                    return  # damaged, but the journal has everything: _sync_main rebuilds it
                raise
            have = set(self._journal_indices())
            if "env_args" in data.attrs and not (self.journal / "env_args.json").exists():
                _atomic_write_text(self.journal / "env_args.json", str(data.attrs["env_args"]))
            for index, g in sorted(complete.items()):
                if index in have:
                    continue
                tmp = self._journal_file(index).with_suffix(".h5.tmp")
                with h5py.File(tmp, "w", libver=_LIBVER) as out:
                    d = out.create_group("data")
                    d.attrs[FORMAT_ATTR] = FORMAT_VERSION
                    f.copy(g, d, name=demo_name(index))
                self._commit_journal_file(tmp, self._journal_file(index))

    def _open_for_read(self) -> None:
        if self._journal_indices():  # the journal is the truth; its committed files never change
            env_file = self.journal / "env_args.json"
            self._env_args = _json_attr(env_file.read_text(), str(env_file)) if env_file.exists() else {}
            self._load_journal_entries()
            self._from_journal = True
            if os.access(self.journal, os.W_OK) and self._try_lock():  # no writer: bring a stale main up to date
                try:
                    self._sync_main()
                finally:
                    self.close()
            return
        with open_hdf5(self.path) as f:
            data, complete = _store_demos(f, self.path)
            self._env_args = _json_attr(str(data.attrs.get("env_args", "{}")), f"{self.path}: data.attrs['env_args']")
            for index, g in complete.items():
                self._entries[index] = _entry_of(index, g)
        self._entries = dict(sorted(self._entries.items()))

    def _load_journal_entries(self) -> None:
        self._entries = {}
        for index in self._journal_indices():
            p = self._journal_file(index)
            with open_hdf5(p) as f:
                data = check_store_file(f, p)
                name = demo_name(index)
                if name not in data or "num_samples" not in data[name].attrs:
                    raise DatasetError(f"journal file {p} lacks a complete {name}; move it away and reopen")
                self._entries[index] = _entry_of(index, data[name])

    # ---- keeping the main file in step with the journal ----------------------------------------------------

    def _rebuild_tmp_path(self) -> Path:
        return self.path.with_name(self.path.name + ".rebuild.tmp")

    def _commit_journal_file(self, tmp: Path, final: Path) -> None:
        _fsync_file(tmp)
        os.replace(tmp, final)
        _fsync_dir(final.parent)

    def _write_index(self, data: h5py.Group, f: h5py.File) -> None:
        """(Re)write the file-level attributes and masks from the entries; called after the demo groups."""
        entries = list(self._entries.values())
        data.attrs["total"] = int(sum(e.num_samples for e in entries))
        data.attrs["env_args"] = json.dumps(self._env_args)
        data.attrs["num_demos"] = len(entries)
        mask = f.require_group("mask")
        for key in ("train", "valid", "all"):
            names = [e.name for e in entries if key == "all" or split_of(e.index, e.success) == key]
            if key in mask:
                del mask[key]
            mask.create_dataset(key, data=np.array(names, dtype="S"))

    def _sync_main(self) -> None:
        """Make the main file hold exactly the journal's demos: append what it lacks, or rebuild it."""
        want = set(self._entries)
        try:
            f = open_hdf5(self.path, "a")
        except DatasetError:
            self._rebuild_main()
            return
        try:
            try:  # a foreign file at our path is refused, never overwritten; a damaged one of ours is rebuilt
                data, complete = _store_demos(f, self.path)
            except _DamagedStore:
                f.close()
                self._rebuild_main()
                return
            if set(complete) - want:
                return  # demos the journal lacks (files removed by hand): never drop them; 'a' mode adopts them
            missing = sorted(want - set(complete))
            stale = [k for k in data if _DEMO_RE.match(k) and _demo_index(k) not in complete]
            if not missing and not stale and int(data.attrs.get("num_demos", -1)) == len(want):
                self._main_synced = True
                return
            try:
                for k in stale:  # half-written groups of a killed append
                    del data[k]
                for index in missing:
                    self._copy_into(data, index)
                self._write_index(data, f)
                f.flush()
            except _DAMAGE:  # a main file too damaged to patch: write it afresh
                f.close()
                self._rebuild_main()
                return
        finally:
            if f.id.valid:
                f.close()
        _fsync_file(self.path)
        self._main_synced = True

    def _copy_into(self, data: h5py.Group, index: int) -> None:
        name = demo_name(index)
        p = self._journal_file(index)
        with open_hdf5(p) as src:
            g = src["data"][name]
            src.copy(g, data, name=name, without_attrs=True)  # attrs after, num_samples last
            dst = data[name]
            for k, v in g.attrs.items():
                if k != "num_samples":
                    dst.attrs[k] = v
            dst.attrs["num_samples"] = g.attrs["num_samples"]

    def _rebuild_main(self) -> None:
        """Write a fresh main file from the journal under a temporary name and rename it over the old one."""
        tmp = self._rebuild_tmp_path()
        with h5py.File(tmp, "w", libver=_LIBVER) as f:
            data = f.create_group("data")
            data.attrs[FORMAT_ATTR] = FORMAT_VERSION
            for index in self._entries:
                self._copy_into(data, index)
            self._write_index(data, f)
        self._commit_journal_file(tmp, self.path)
        self._main_synced = True

    # ---- writing -------------------------------------------------------------------------------------------

    def append(self, episode: Episode) -> str:
        """Store ``episode`` and return its demo name. Committed when this returns; nothing stored is touched."""
        if self.mode != "a" or self._lock_fd is None:
            raise DatasetError(f"{self.path} is open for reading; open it with mode='a' to append")
        episode.validate()
        index = max(self._entries, default=-1) + 1
        name = demo_name(index)
        final = self._journal_file(index)
        tmp = final.with_suffix(".h5.tmp")
        with h5py.File(tmp, "w", libver=_LIBVER) as f:
            data = f.create_group("data")
            data.attrs[FORMAT_ATTR] = FORMAT_VERSION
            _write_demo(data, name, episode)
            entry = _entry_of(index, data[name])
        self._commit_journal_file(tmp, final)
        self._entries[index] = entry
        if self._main_synced:
            try:
                self._append_to_main(index)
                return name
            except (*_DAMAGE, ValueError, DatasetError):  # the main file is odd: full check / rebuild
                self._main_synced = False
        self._sync_main()
        return name

    def _append_to_main(self, index: int) -> None:
        """Fast path of an append to a main file known to be in step with the journal: copy one demo in."""
        with open_hdf5(self.path, "a") as f:
            data = check_store_file(f, self.path)
            if demo_name(index) in data:  # a half-written group of an earlier, killed append
                del data[demo_name(index)]
            self._copy_into(data, index)
            self._write_index(data, f)
        _fsync_file(self.path)

    # ---- reading -------------------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._entries)

    def names(self, mask: Mask | None = None) -> list[str]:
        """Demo names in index order; ``mask`` restricts them to the training or validation split."""
        if mask not in (None, "all", "train", "valid"):
            raise DatasetError(f"unknown mask {mask!r}; use 'train', 'valid', 'all' or None")
        return [e.name for e in self._entries.values() if mask in (None, "all") or split_of(e.index, e.success) == mask]

    def lengths(self) -> list[int]:
        """Steps per episode, in ``names()`` order (from the index; no arrays are read)."""
        return [e.num_samples for e in self._entries.values()]

    @property
    def env_args(self) -> dict[str, Any]:
        return dict(self._env_args)

    def _resolve(self, key: str | int) -> int:
        if isinstance(key, int | np.integer):
            names = self.names()
            if not -len(names) <= int(key) < len(names):
                raise DatasetError(f"{self.path}: episode {key} out of range; the store holds {len(names)}")
            return _demo_index(names[int(key)])
        index = _demo_index(key)
        if index not in self._entries:
            raise DatasetError(
                f"{self.path} has no {key}; it holds {len(self)} demos ({', '.join(self.names()[:5])}...)"
            )
        return index

    def read(self, key: str | int) -> Episode:
        """One episode by demo name (``"demo_3"``) or by position in ``names()``."""
        index = self._resolve(key)
        name = demo_name(index)
        if self._from_journal:
            p = self._journal_file(index)
            with open_hdf5(p) as f:
                return _read_demo(f["data"][name], f"{p}:{name}")
        with open_hdf5(self.path) as f:
            return _read_demo(f["data"][name], f"{self.path}:data/{name}")

    def episodes(self, mask: Mask | None = None) -> Iterator[Episode]:
        """Iterate the episodes of a split (``"train"``, ``"valid"``) or all of them (None)."""
        if self._from_journal:
            for name in self.names(mask):
                yield self.read(name)
            return
        with open_hdf5(self.path) as f:
            for name in self.names(mask):
                yield _read_demo(f["data"][name], f"{self.path}:data/{name}")

    def seeds(self, task: str | None = None) -> list[int]:
        """The scene seeds of the stored episodes (of ``task`` if given), in store order; -1 where unknown."""
        return [e.seed for e in self._entries.values() if task is None or e.task == task]

    def summary(self) -> dict[str, Any]:
        """Counts without reading the arrays: episodes, successes, frames, splits, human share, per task."""
        entries = list(self._entries.values())
        frames = sum(e.num_samples for e in entries)
        per_task: dict[str, dict[str, Any]] = {}
        for e in entries:
            t = per_task.setdefault(
                e.task, {"episodes": 0, "successes": 0, "frames": 0, "human_steps": 0, "intervention_steps": 0}
            )
            t["episodes"] += 1
            t["successes"] += int(e.success)
            t["frames"] += e.num_samples
            t["human_steps"] += e.human_steps
            t["intervention_steps"] += e.intervention_steps
        for t in per_task.values():
            t["success_rate"] = t["successes"] / t["episodes"]
            t["mean_steps"] = t["frames"] / t["episodes"]
            t["human_share"] = t["human_steps"] / t["frames"] if t["frames"] else 0.0
            t["intervention_share"] = t["intervention_steps"] / t["frames"] if t["frames"] else 0.0
        n = len(entries)
        return {
            "path": str(self.path),
            "episodes": n,
            "successes": sum(e.success for e in entries),
            "success_rate": (sum(e.success for e in entries) / n) if n else 0.0,
            "frames": frames,
            "mean_steps": frames / n if n else 0.0,
            "train": len(self.names("train")),
            "valid": len(self.names("valid")),
            "human_steps": sum(e.human_steps for e in entries),
            "human_share": sum(e.human_steps for e in entries) / frames if frames else 0.0,
            "intervention_steps": sum(e.intervention_steps for e in entries),
            "intervention_share": sum(e.intervention_steps for e in entries) / frames if frames else 0.0,
            "per_task": per_task,
        }
