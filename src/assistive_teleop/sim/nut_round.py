"""Task B, round nut assembly: the round nut over the round peg (robosuite NutAssemblyRound)."""

from __future__ import annotations

from typing import Any

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.sim.base import FloatArray, Task

__all__ = ["HANDLE_EXTENTS", "NUT_RING_RADIUS", "PEG_EXTENTS", "NutRoundTask"]

# The nut's handle bar (round-nut.xml: half sizes 0.02525 x 0.015875 x 0.01, 6 cm out along the nut's x);
# the fingers close across its 3.2 cm width.
HANDLE_EXTENTS = (0.0505, 0.03175, 0.02)
HANDLE_OFFSET = 0.06  # m from the ring's centre along the nut's x axis
NUT_RING_RADIUS = 0.0312  # m, inner radius of the ring; the peg's radius is 0.02
PEG_EXTENTS = (0.04, 0.04, 0.2)  # pegs_arena.xml: cylinder radius 0.02, half height 0.1


class NutRoundTask(Task):
    spec = spec.TaskSpec(
        name="nut_round",
        description="B. Round nut assembly: put the round nut over the round peg",
        # The nut slot is its handle: the part that is grasped, and whose long axis gives the nut's yaw.
        entities=("nut_handle", "round_peg"),
        entity_extents=(HANDLE_EXTENTS, PEG_EXTENTS),
        horizon=500,
        randomisation="robosuite's own: nut 0.5 cm x 11.5 cm planar, any yaw; peg fixed",
        finetune_demos=50,
    )

    def _build_env(self, robot: str, seed: int) -> Any:
        from robosuite.environments.manipulation.nut_assembly import NutAssemblyRound

        return NutAssemblyRound(**self._env_kwargs(robot, seed))

    def _nut_quat(self) -> FloatArray:
        bid = self.env.obj_body_id["RoundNut"]
        return geo.quat_canonical(np.roll(np.array(self.env.sim.data.body_xquat[bid]), -1))

    def nut_centre(self) -> FloatArray:
        """World position (3,) of the ring's centre (the point robosuite's success test uses)."""
        return np.array(self.env.sim.data.body_xpos[self.env.obj_body_id["RoundNut"]])

    def handle_pose(self) -> FloatArray:
        site = self.env.object_site_ids[self.env.nut_id]
        return np.concatenate([np.array(self.env.sim.data.site_xpos[site]), self._nut_quat()])

    def peg_pose(self) -> FloatArray:
        data = self.env.sim.data
        bid = self.env.peg2_body_id
        q = geo.quat_canonical(np.roll(np.array(data.body_xquat[bid]), -1))
        return np.concatenate([np.array(data.body_xpos[bid]), q])

    def entity_poses(self) -> FloatArray:
        return np.stack([self.handle_pose(), self.peg_pose()])

    def success(self) -> bool:
        return bool(self.env._check_success())
