"""Assistive Tele-op: transformer trajectory forecasts for collecting robot demonstrations (Clever et al. 2021)."""

import logging

from assistive_teleop.errors import AssistiveTeleopError

__all__ = ["AssistiveTeleopError", "__version__"]
__version__ = "0.1.0"

# robosuite warns at import about parts this project never uses (a private macro file, the optional
# robosuite_models robots, GR1's whole-body IK); a new user reads them as failures. Those lines only
# are dropped; every other robosuite message passes.
_ROBOSUITE_IMPORT_NOISE = (
    "No private macro file found",
    "It is recommended to use a private macro file",
    "To setup, run: python",
    "Could not import robosuite_models",
    "Could not load the mink-based whole-body IK",
)


def _not_import_noise(record: logging.LogRecord) -> bool:
    message = record.getMessage()
    return not any(message.startswith(s) for s in _ROBOSUITE_IMPORT_NOISE)


logging.getLogger("robosuite_logs").addFilter(_not_import_noise)
