"""A robosuite table-top environment for custom tasks: robot at the table as in Stack, fixtures and objects on it.

Subclasses build their objects in ``_make_objects`` and lay out a scene in ``_place_objects`` (drawing only
from ``self.rng``, which the ``Task`` reseeds, so a scene is a function of the seed). Geometry helpers for
objects made of convex boxes live here too.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np

__all__ = ["TABLE_TOP_Z", "make_tabletop_env_class", "quat_wxyz_from_yaw"]

TABLE_FULL_SIZE = (0.8, 0.8, 0.05)
TABLE_TOP_Z = 0.8  # world z of the table surface (robosuite's table_offset)


def quat_wxyz_from_yaw(yaw: float) -> list[float]:
    """MuJoCo's wxyz quaternion for a rotation of ``yaw`` about z."""
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


@cache  # one class per process, so that subclasses share it
def make_tabletop_env_class() -> type:
    """The ``TableTopEnv`` base class (built on first use so that importing this module stays cheap)."""
    from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
    from robosuite.models.arenas import TableArena
    from robosuite.models.tasks import ManipulationTask

    class TableTopEnv(ManipulationEnv):
        """A Panda at robosuite's table; subclasses add objects and say where they go."""

        def __init__(self, **kwargs: Any) -> None:
            # A longer table (x) puts the robot's base further back (robosuite offsets it by half the length).
            self.table_full_size = tuple(kwargs.pop("table_full_size", TABLE_FULL_SIZE))
            self.table_offset = np.array((0.0, 0.0, TABLE_TOP_Z))
            self.use_object_obs = kwargs.pop("use_object_obs", True)
            super().__init__(**kwargs)

        # ---- what subclasses provide ----

        def _make_objects(self) -> list[Any]:
            raise NotImplementedError

        def _place_objects(self) -> None:
            raise NotImplementedError

        def _check_success(self) -> bool:
            raise NotImplementedError

        # ---- robosuite hooks ----

        def reward(self, action: Any = None) -> float:
            return float(self._check_success())

        def _load_model(self) -> None:
            super()._load_model()
            robot_model = self.robots[0].robot_model
            robot_model.set_base_xpos(robot_model.base_xpos_offset["table"](self.table_full_size[0]))
            arena = TableArena(table_full_size=self.table_full_size, table_offset=self.table_offset)
            arena.set_origin([0, 0, 0])
            self.model = ManipulationTask(
                mujoco_arena=arena,
                mujoco_robots=[robot.robot_model for robot in self.robots],
                mujoco_objects=self._make_objects(),
            )

        def _reset_internal(self) -> None:
            super()._reset_internal()
            self._place_objects()

    return TableTopEnv
