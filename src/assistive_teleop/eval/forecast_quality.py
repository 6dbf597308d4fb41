"""Forecast quality on held-out demonstrations: average / final displacement error of the end effector.

For every held-out episode and every cut point t (every ``stride`` steps), the forecaster sees steps < t and
predicts the next T_f; the error is the distance between predicted and true end-effector positions over the
steps that exist. Two baselines are measured on the same cuts:

- constant velocity: the last observed end-effector velocity, extrapolated;
- nearest neighbour: the training step whose recent motion (last ``k`` positions, relative to the current
  one) is closest, and what followed it, translated to start from the current position.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop.data.episode import Episode
from assistive_teleop.errors import DatasetError

__all__ = ["ForecastQualityCommand", "forecast_quality"]

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class ForecastQualityCommand:
    """ADE/FDE of a checkpoint's forecasts on held-out episodes, next to constant-velocity and nearest-neighbour."""

    checkpoint: Path
    train_data: tuple[Path, ...]
    """Stores whose 'train' episodes the nearest-neighbour baseline retrieves from."""
    test_data: tuple[Path, ...]
    """Stores whose episodes are held out (all successful ones are used unless --test-mask says otherwise)."""
    test_mask: str | None = None
    """'valid' to use only the stores' validation split."""
    stride: int = 20
    out: Path | None = None
    """Write the numbers to this JSON file."""


class _NearestNeighbour:
    def __init__(self, episodes: Sequence[Episode], k: int, horizon: int) -> None:
        keys, futures = [], []
        for ep in episodes:
            p = ep.state_vec[:, :3]
            for t in range(k, len(p)):
                keys.append((p[t - k : t] - p[t - 1]).ravel())
                fut = p[t : t + horizon] - p[t - 1]
                if len(fut) < horizon:  # pad with the last position: the episode ended there
                    fut = np.concatenate([fut, np.repeat(fut[-1:], horizon - len(fut), axis=0)])
                futures.append(fut)
        if not keys:
            raise DatasetError("nearest-neighbour baseline: no training episode is long enough")
        self.keys = np.asarray(keys)
        self.futures = np.asarray(futures)
        self.k = k

    def predict(self, past: F64) -> F64:
        key = (past[-self.k :] - past[-1]).ravel()
        i = int(np.argmin(np.sum((self.keys - key) ** 2, axis=1)))
        return past[-1] + self.futures[i]


def _errors(pred: F64, true: F64) -> tuple[float, float]:
    d = np.linalg.norm(pred[: len(true)] - true, axis=-1)
    return float(d.mean()), float(d[-1])


def evaluate_forecasts(
    forecaster: Any, train_eps: Sequence[Episode], test_eps: Sequence[Episode], stride: int
) -> dict[str, Any]:
    """ADE/FDE (metres) of the forecaster and both baselines over the same cut points."""
    horizon = forecaster.future_steps
    nn = _NearestNeighbour(train_eps, k=10, horizon=horizon)
    res: dict[str, list[tuple[float, float]]] = {"model": [], "constant_velocity": [], "nearest_neighbour": []}
    for ep in test_eps:
        p = ep.state_vec[:, :3]
        for t in range(10, len(ep) - 10, stride):
            true = p[t : t + horizon]
            h = forecaster.new_history()  # the whole past: the corner distance counts from the episode start
            h.extend(ep.state_vec[:t], ep.action_vec[:t])
            f = forecaster.forecast(h)
            res["model"].append(_errors(f.states[:, :3], true))
            v = p[t - 1] - p[t - 2]
            cv = p[t - 1] + v * np.arange(1, horizon + 1)[:, None]
            res["constant_velocity"].append(_errors(cv, true))
            res["nearest_neighbour"].append(_errors(nn.predict(p[:t]), true))
    if not res["model"]:
        raise DatasetError(
            f"no cut points: forecast quality needs test episodes longer than 20 steps, got lengths "
            f"{[len(ep) for ep in test_eps]}"
        )
    out: dict[str, Any] = {"cuts": len(res["model"]), "horizon_steps": horizon}
    for name, errs in res.items():
        a = np.asarray(errs)
        out[name] = {"ade_m": float(a[:, 0].mean()), "fde_m": float(a[:, 1].mean())}
    return out


def forecast_quality(cmd: ForecastQualityCommand) -> dict[str, Any]:
    from assistive_teleop.data.store import EpisodeStore
    from assistive_teleop.forecast import Forecaster

    def load(paths: tuple[Path, ...], mask: str | None) -> list[Episode]:
        eps: list[Episode] = []
        for p in paths:
            with EpisodeStore.open(p) as st:
                eps += [e for e in st.episodes(mask) if e.success]  # type: ignore[arg-type]
        return eps

    train_eps, test_eps = load(cmd.train_data, "train"), load(cmd.test_data, cmd.test_mask)
    if not test_eps:
        raise DatasetError(f"no successful held-out episodes in {[str(p) for p in cmd.test_data]}")
    out = evaluate_forecasts(Forecaster.load(cmd.checkpoint), train_eps, test_eps, cmd.stride)
    out.update(checkpoint=str(cmd.checkpoint), test_episodes=len(test_eps), train_episodes=len(train_eps))
    print(
        "\n".join(
            f"{k:18s} ADE {1000 * out[k]['ade_m']:6.1f} mm   FDE {1000 * out[k]['fde_m']:6.1f} mm"
            for k in ("model", "constant_velocity", "nearest_neighbour")
        )
    )
    if cmd.out is not None:
        cmd.out.parent.mkdir(parents=True, exist_ok=True)
        cmd.out.write_text(json.dumps(out, indent=2) + "\n")
    return out
