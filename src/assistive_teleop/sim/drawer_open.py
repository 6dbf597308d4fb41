"""Task D, cabinet drawer opening: pull the bottom drawer of the cabinet open by more than 15 cm."""

from __future__ import annotations

from typing import Any

import numpy as np

from assistive_teleop import spec
from assistive_teleop.sim.base import FloatArray
from assistive_teleop.sim.cabinet import HANDLE_HALF_LEN, HANDLE_RADIUS, HANDLE_STANDOFF, CabinetTask, make_cabinet_env

__all__ = ["OPEN_THRESHOLD", "DrawerOpenTask"]

OPEN_THRESHOLD = 0.15  # m the bottom drawer must be pulled out
# The handle stays within a top-down reach at any yaw, open or closed; the cabinet clears the robot's home.
CABINET_XY = (0.17, 0.0)


class DrawerOpenTask(CabinetTask):
    spec = spec.TaskSpec(
        name="drawer_open",
        description="D. Cabinet drawer opening: pull the bottom drawer open by more than 15 cm",
        entities=("bottom_handle",),
        # The bar and its brackets: standoff deep, bar-diameter wide, bar long.
        entity_extents=(
            (HANDLE_STANDOFF["bottom"] + HANDLE_RADIUS, 2 * HANDLE_RADIUS + 0.004, 2 * HANDLE_HALF_LEN["bottom"]),
        ),
        horizon=400,
        randomisation="cabinet +-45 deg yaw; drawers closed",
        finetune_demos=35,
    )

    def _build_env(self, robot: str, seed: int) -> Any:
        return make_cabinet_env(self._env_kwargs(robot, seed), CABINET_XY)

    def entity_poses(self) -> FloatArray:
        return np.stack([self.handle_pose("bottom")])

    def success(self) -> bool:
        return self.drawer_opening("bottom") > OPEN_THRESHOLD
