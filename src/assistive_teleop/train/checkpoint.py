"""Checkpoints: a directory with model.safetensors + config.json (no pickle), optionally resumable state.

Layout of a checkpoint directory::

    config.json          model config, normalisation stats, rollout T_p/T_f, training record (command, data
                         files + sha256, seed, steps, losses)
    model.safetensors    the weights
    optimizer.safetensors + train_state.json   only in resumable checkpoints (AdamW moments, step, RNG)

Directories are written to a temporary sibling and renamed into place, so a killed run leaves either the old
or the new checkpoint, never half of one.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from assistive_teleop.errors import CheckpointError
from assistive_teleop.model.config import ModelConfig
from assistive_teleop.model.network import ForecastTransformer
from assistive_teleop.model.normalizer import Normalizer

__all__ = [
    "FORMAT",
    "Checkpoint",
    "checkpoint_dir",
    "checkpoint_for",
    "file_sha256",
    "load_checkpoint",
    "load_train_state",
    "save_checkpoint",
    "write_dir_atomically",
]

FORMAT = "assistive-teleop-forecaster"
VERSION = 1


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass
class Checkpoint:
    """A loaded checkpoint: the model (eval mode, fp32, CPU) and what config.json records."""

    model: ForecastTransformer
    rollout_past: int
    rollout_future: int
    training: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None


def write_dir_atomically(out: Path, files: dict[str, bytes | dict[str, torch.Tensor] | dict[str, Any]]) -> None:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    for name, content in files.items():
        if name.endswith(".safetensors"):
            save_file({k: v.detach().cpu().contiguous() for k, v in content.items()}, str(tmp / name))  # type: ignore[union-attr]
        else:
            (tmp / name).write_text(json.dumps(content, indent=2))
    old = out.with_name(f".{out.name}.old-{os.getpid()}")
    if out.exists():
        out.rename(old)
    tmp.rename(out)
    if old.exists():
        shutil.rmtree(old)


def save_checkpoint(
    out: str | Path,
    model: ForecastTransformer,
    rollout_past: int,
    rollout_future: int,
    training: dict[str, Any],
    optimizer: torch.optim.Optimizer | None = None,
    train_state: dict[str, Any] | None = None,
) -> Path:
    """Write a checkpoint directory; with ``optimizer`` and ``train_state`` it can be resumed."""
    config = {
        "format": FORMAT,
        "version": VERSION,
        "model": model.cfg.to_dict(),
        "normalization": model.normalizer.to_dict(),
        "rollout": {"past": rollout_past, "future": rollout_future},
        "training": training,
    }
    files: dict[str, Any] = {"config.json": config, "model.safetensors": dict(model.state_dict())}
    if optimizer is not None and train_state is not None:
        sd = optimizer.state_dict()
        tensors = {f"state.{i}.{k}": torch.as_tensor(v) for i, st in sd["state"].items() for k, v in st.items()}
        files["optimizer.safetensors"] = tensors or {"_empty": torch.zeros(1)}
        files["train_state.json"] = {**train_state, "param_groups": sd["param_groups"]}
    write_dir_atomically(Path(out), files)
    return Path(out)


def _require(d: dict[str, Any], key: str, where: str) -> Any:
    if key not in d:
        raise CheckpointError(f"checkpoint {where} is missing field {key!r}")
    return d[key]


def checkpoint_dir(path: str | Path) -> Path:
    """The checkpoint directory that ``path`` names: itself, or for a training run directory its ``best/``."""
    path = Path(path)
    if not (path / "config.json").is_file() and (path / "best" / "config.json").is_file():
        return path / "best"
    return path


def checkpoint_for(root: Path, task: str) -> Path:
    """The checkpoint of ``task`` under ``root``: ROOT/<task>[/best] if it exists, else ROOT[/best] itself (a
    directory with one checkpoint per task, such as ``checkpoints/cpu``, or a single checkpoint or run)."""
    for cand in (checkpoint_dir(root / task), checkpoint_dir(root)):
        if (cand / "config.json").is_file():
            return cand
    raise CheckpointError(
        f"no checkpoint for task {task!r} under {root}: expected {root}/{task}/config.json or {root}/config.json"
    )


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Load a checkpoint directory; anything missing, foreign or of another shape raises CheckpointError."""
    path = Path(path)
    cfg_file, weights = path / "config.json", path / "model.safetensors"
    for f in (cfg_file, weights):
        if not f.is_file():
            raise CheckpointError(f"{f} not found: {path} is not a forecaster checkpoint directory")
    try:
        config = json.loads(cfg_file.read_text())
    except json.JSONDecodeError as e:
        raise CheckpointError(f"{cfg_file} is not valid JSON ({e}); the checkpoint is corrupt") from e
    if not isinstance(config, dict) or config.get("format") != FORMAT:
        raise CheckpointError(
            f"{cfg_file} has format {config.get('format') if isinstance(config, dict) else None!r}, expected {FORMAT!r}"
        )
    model_cfg = ModelConfig.from_dict(_require(config, "model", str(cfg_file)))
    normalizer = Normalizer.from_dict(_require(config, "normalization", str(cfg_file)))
    rollout = _require(config, "rollout", str(cfg_file))
    past, future = _require(rollout, "past", "rollout"), _require(rollout, "future", "rollout")
    model = ForecastTransformer(model_cfg, normalizer)
    try:
        state = load_file(str(weights))
    except (SafetensorError, OSError) as e:
        raise CheckpointError(f"{weights} cannot be read ({e}); the checkpoint is corrupt") from e
    expected = model.state_dict()
    missing = sorted(expected.keys() - state.keys())
    unexpected = sorted(state.keys() - expected.keys())
    if missing or unexpected:
        raise CheckpointError(f"{weights}: missing tensors {missing[:5]}, unexpected tensors {unexpected[:5]}")
    for k, v in expected.items():
        if state[k].shape != v.shape:
            raise CheckpointError(
                f"{weights}: tensor {k!r} has shape {tuple(state[k].shape)}, the model config expects {tuple(v.shape)}"
            )
    model.load_state_dict(state)
    model.eval()
    return Checkpoint(
        model=model, rollout_past=int(past), rollout_future=int(future), training=config.get("training", {}), path=path
    )


def load_train_state(path: str | Path, optimizer: torch.optim.Optimizer) -> dict[str, Any]:
    """Restore AdamW moments into ``optimizer`` and return the train_state.json of a resumable checkpoint."""
    path = Path(path)
    st_file, opt_file = path / "train_state.json", path / "optimizer.safetensors"
    if not (st_file.is_file() and opt_file.is_file()):
        raise CheckpointError(f"{path} is not resumable: it lacks train_state.json or optimizer.safetensors")
    try:
        train_state = json.loads(st_file.read_text())
        tensors = load_file(str(opt_file))
    except (OSError, ValueError, SafetensorError) as e:  # JSONDecodeError is a ValueError
        raise CheckpointError(f"{path} cannot be resumed: {e}. Delete {path} to start the run over") from e
    missing = [k for k in ("step", "elapsed_s", "best", "best_step", "bad_evals", "rng", "param_groups")
               if k not in train_state]  # fmt: skip
    if missing:
        raise CheckpointError(
            f"{st_file} lacks {missing}; it was not written by this trainer. Delete {path} to start over"
        )
    state: dict[int, dict[str, torch.Tensor]] = {}
    for key, v in tensors.items():
        if key == "_empty":
            continue
        _, i, name = key.split(".", 2)
        state.setdefault(int(i), {})[name] = v
    try:
        optimizer.load_state_dict({"state": state, "param_groups": train_state.pop("param_groups")})
    except (ValueError, KeyError) as e:
        raise CheckpointError(f"{opt_file} does not match this model's optimizer: {e}") from e
    return train_state
