"""When the robot asks for help: the forecast's own spread says it is unsure (ThriftyDAgger-style requests).

The rule reads ``Forecast.spread`` (from ``Forecaster(..., uncertainty=True)``) over the next ``steps`` forecast
steps that are still to be executed; above ``threshold`` metres the robot asks. The session pauses and
highlights the request until the person takes over or says continue; the simulated operator answers by taking
over. A forecast without a spread never asks.

The default window is 40 steps, not T_e = 10: on held-out stack windows the largest spread over the next 40
steps correlated with the forecast's error there (Spearman ~0.48) much better than over 10 (~0.22); see
``results/uncertainty/README.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from assistive_teleop.errors import ConfigError

__all__ = ["AskForHelp"]


@dataclass(frozen=True)
class AskForHelp:
    """Ask for help when the forecast spread over the next ``steps`` steps exceeds ``threshold`` (m).

    Attributes:
        threshold: metres of spread (``Forecast.spread``) above which the robot asks.
        steps: forecast steps judged, from the next one to execute.
        cooldown_s: after a request is answered (continue or hand back), the robot does not ask again for this
            long, so that one doubtful stretch is one request, not a request every forecast.
    """

    threshold: float
    steps: int = 40
    cooldown_s: float = 2.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.threshold) and self.threshold > 0):
            raise ConfigError(f"AskForHelp.threshold must be a positive number of metres, got {self.threshold}")
        if self.steps < 1:
            raise ConfigError(f"AskForHelp.steps must be >= 1, got {self.steps}")
        if self.cooldown_s < 0:
            raise ConfigError(f"AskForHelp.cooldown_s must be >= 0, got {self.cooldown_s}")

    def score(self, forecast: Any, steps_into: int = 0) -> float | None:
        """The largest spread (m) over the judged steps, or None if the forecast has no spread."""
        spread = getattr(forecast, "spread", None)
        if spread is None:
            return None
        part = np.asarray(spread, dtype=np.float64)[steps_into : steps_into + self.steps]
        return float(np.max(part)) if len(part) else 0.0

    def asks(self, forecast: Any, steps_into: int = 0) -> bool:
        """True if the robot should ask for help on this forecast."""
        s = self.score(forecast, steps_into)
        return s is not None and s > self.threshold
