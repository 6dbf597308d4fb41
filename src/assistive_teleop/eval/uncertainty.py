"""Does the forecast's spread mean something? Its correlation with the actual forecast error on held-out episodes.

For every held-out episode and every cut point t (every ``stride`` steps) the forecaster (built with
``uncertainty=True``) sees steps < t and forecasts the next T_f. Two pairings are measured:

- per step: spread at forecast step k vs the end-effector position error at step k (all cuts, all k that exist);
- per forecast: the largest spread over the first ``window`` steps (what the ask-for-help rule reads) vs the
  mean error over the same steps.

Both as Spearman (rank) and Pearson correlation. The spread grows with k and so does the error, so the per-step
correlation is partly "far is harder"; the per-forecast one at a fixed window is the honest test of the rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop.data.episode import Episode
from assistive_teleop.errors import ConfigError, DatasetError

__all__ = ["correlations", "spread_vs_error"]

F64 = NDArray[np.float64]


def _rank(x: F64) -> F64:
    """Average ranks (ties share their mean rank), as Spearman's rho needs."""
    order = np.argsort(x, kind="mergesort")
    ranks = np.empty(len(x))
    ranks[order] = np.arange(len(x), dtype=np.float64)
    _, inv, counts = np.unique(x, return_inverse=True, return_counts=True)
    sums = np.zeros(len(counts))
    np.add.at(sums, inv, ranks)
    return (sums / counts)[inv]


def correlations(x: NDArray[np.floating], y: NDArray[np.floating]) -> dict[str, float]:
    """Pearson and Spearman correlation of two samples of the same length (NaN if either is constant)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1 or len(x) < 3:
        raise ConfigError(f"correlations need two 1-D samples of equal length >= 3, got {x.shape} and {y.shape}")

    def pearson(a: F64, b: F64) -> float:
        a, b = a - a.mean(), b - b.mean()
        den = float(np.sqrt((a * a).sum() * (b * b).sum()))
        return float((a * b).sum() / den) if den > 0 else float("nan")

    return {"pearson": pearson(x, y), "spearman": pearson(_rank(x), _rank(y)), "n": len(x)}


def spread_vs_error(
    forecaster: Any, episodes: Sequence[Episode], stride: int = 10, window: int = 10, min_past: int = 10
) -> dict[str, Any]:
    """Correlation of ``Forecast.spread`` with the forecast's end-effector error (metres) on ``episodes``."""
    if not getattr(forecaster, "uncertainty", False):
        raise ConfigError("spread_vs_error needs a Forecaster built with uncertainty=True")
    if stride < 1 or window < 1:
        raise ConfigError(f"stride and window must be >= 1, got {stride}, {window}")
    step_spread: list[F64] = []
    step_err: list[F64] = []
    fc_spread: list[float] = []
    fc_err: list[float] = []
    fc_cmd: list[float] = []
    for ep in episodes:
        p = ep.state_vec[:, :3]
        for t in range(min_past, len(ep) - window, stride):
            h = forecaster.new_history()  # the whole past: the corner distance counts from the episode start
            h.extend(ep.state_vec[:t], ep.action_vec[:t])
            f = forecaster.forecast(h)
            true = p[t : t + forecaster.future_steps]
            err = np.linalg.norm(f.states[: len(true), :3] - true, axis=-1)  # (k,)
            step_spread.append(f.spread[: len(true)])
            step_err.append(err)
            fc_spread.append(float(np.max(f.spread[:window])))
            fc_err.append(float(np.mean(err[:window])))
            fc_cmd.append(float(np.max(f.command_disagreement[:window])))
    if len(fc_err) < 3:
        raise DatasetError(f"only {len(fc_err)} cut points in {len(episodes)} episodes; pass longer episodes")
    s, e = np.concatenate(step_spread), np.concatenate(step_err)
    fs, fe = np.asarray(fc_spread), np.asarray(fc_err)
    hi = fs > np.quantile(fs, 0.9)
    return {
        "episodes": len(episodes),
        "cuts": len(fc_err),
        "stride": stride,
        "window_steps": window,
        "per_step": correlations(s, e),
        "per_forecast": correlations(fs, fe),
        "per_forecast_command_disagreement": correlations(np.asarray(fc_cmd), fe),
        "spread_quantiles_m": {q: float(np.quantile(fs, q)) for q in (0.5, 0.75, 0.9, 0.95, 0.99)},
        "error_m": {
            "mean": float(fe.mean()),
            "top10pct_spread": float(fe[hi].mean()) if hi.any() else float("nan"),
            "rest": float(fe[~hi].mean()),
        },
    }
