"""The package's exception hierarchy: one root, one subclass per kind of thing that can be wrong."""

from __future__ import annotations

__all__ = [
    "AssistiveTeleopError",
    "CheckpointError",
    "ConfigError",
    "DatasetError",
    "SimulationError",
    "SpecError",
    "TaskError",
    "TeleopInputError",
]


class AssistiveTeleopError(Exception):
    """Root of every error this package raises on purpose. Messages say what is wrong and what to do."""


class SpecError(AssistiveTeleopError, ValueError):
    """A vector does not have the layout of ``spec.py``."""


class TaskError(AssistiveTeleopError, ValueError):
    """An unknown task or robot, or a task asked for something it cannot do."""


class SimulationError(AssistiveTeleopError, RuntimeError):
    """The simulator produced something unusable (NaNs, an unstable state)."""


class DatasetError(AssistiveTeleopError, ValueError):
    """An episode store or imported dataset is corrupt, foreign or inconsistent."""


class CheckpointError(AssistiveTeleopError, ValueError):
    """A checkpoint is missing, corrupt, or does not match the model it is loaded into."""


class ConfigError(AssistiveTeleopError, ValueError):
    """A configuration value is out of range or inconsistent with another."""


class TeleopInputError(AssistiveTeleopError, ValueError):
    """Input from an operator (browser, device) was refused: malformed, out of range, or not theirs to give."""
