"""The forecaster network, its config, its normaliser and its loss."""

from assistive_teleop.model.config import ModelConfig
from assistive_teleop.model.loss import LossConfig, box_corners, corner_distance, forecast_loss
from assistive_teleop.model.network import ForecastTransformer
from assistive_teleop.model.normalizer import Normalizer

__all__ = [
    "ForecastTransformer",
    "LossConfig",
    "ModelConfig",
    "Normalizer",
    "box_corners",
    "corner_distance",
    "forecast_loss",
]
