"""Episodes and the episode store (HDF5, robomimic-compatible), windows sampler, normalisation, import/export."""

from assistive_teleop.data.episode import Episode

__all__ = ["Episode"]
