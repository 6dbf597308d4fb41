"""Assistive Tele-op: transformer trajectory forecasts for collecting robot demonstrations (Clever et al. 2021)."""

from assistive_teleop.errors import AssistiveTeleopError

__all__ = ["AssistiveTeleopError", "__version__"]
__version__ = "0.1.0"
