"""The forecast API (Forecaster, History, Forecast) and the rollout engine built on it."""

from assistive_teleop.forecast.forecaster import Forecast, Forecaster, History

__all__ = ["Forecast", "Forecaster", "History"]
