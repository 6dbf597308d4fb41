"""Task E, put the bowl in the drawer: the cabinet's top drawer stands open, a green bowl waits on the table
in front of it; put the bowl inside the drawer and let go.

The bowl is a composite of convex pieces: a disc base and a ring of 24 wall boxes, graspable by the rim.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.sim.base import FloatArray
from assistive_teleop.sim.cabinet import (
    DRAWER_INNER,
    INNER_HALF_WIDTH,
    INTERIOR_CENTRE,
    CabinetTask,
    make_cabinet_env,
)
from assistive_teleop.sim.tabletop import TABLE_TOP_Z, quat_wxyz_from_yaw

__all__ = ["BOWL_HEIGHT", "BOWL_RADIUS", "BOWL_RIM_RADIUS", "TOP_OPENING", "BowlInDrawerTask"]

BOWL_RADIUS = 0.05  # m, outer
BOWL_HEIGHT = 0.045
BOWL_WALL = 0.006
BOWL_BASE = 0.008
BOWL_RIM_RADIUS = BOWL_RADIUS - BOWL_WALL / 2  # radius of the wall's mid-line, where the fingers grasp
N_WALL = 24
CABINET_XY = (0.2, 0.0)  # the drawer's open part is then well within reach
# A 1 m long table puts the robot 10 cm further back than on robosuite's 0.8 m table: the open drawer then
# stays clear of the robot's hand at its home pose at any cabinet yaw.
TABLE_SIZE = (1.0, 0.8, 0.05)
TOP_OPENING = 0.15  # m the top drawer stands open at the start
# The bowl's spot on the table in the cabinet frame: in front of the open drawer, +-10 cm sideways.
BOWL_X_CABINET = -0.40  # clear of the open drawer above it, so the hand can come down on the rim
BOWL_Y_RANGE = 0.10
# Success: the bowl's centre this far inside the interior's walls, resting on the floor, upright, let go.
INSIDE_MARGIN = 0.02
REST_TOL = 0.012
UPRIGHT_TOL = np.deg2rad(15.0)


def _bowl() -> Any:
    from robosuite.models.objects import CompositeObject

    h = BOWL_HEIGHT / 2
    tangential = np.pi * BOWL_RIM_RADIUS / N_WALL * 1.1  # half length of a wall box; a little overlap
    types: list[str] = ["cylinder"]
    sizes: list[list[float]] = [[BOWL_RADIUS - BOWL_WALL / 2, BOWL_BASE / 2]]
    locs: list[list[float]] = [[0, 0, -h + BOWL_BASE / 2]]
    quats: list[list[float] | None] = [None]
    for k in range(N_WALL):
        a = 2 * np.pi * k / N_WALL
        types.append("box")
        sizes.append([BOWL_WALL / 2, tangential, h])
        locs.append([BOWL_RIM_RADIUS * np.cos(a), BOWL_RIM_RADIUS * np.sin(a), 0.0])
        quats.append(quat_wxyz_from_yaw(a))
    return CompositeObject(
        name="bowl",
        total_size=[BOWL_RADIUS, BOWL_RADIUS, h],
        geom_types=types,
        geom_sizes=sizes,
        geom_locations=locs,
        geom_quats=quats,
        geom_names=["base"] + [f"wall{k}" for k in range(N_WALL)],
        geom_rgbas=[[0.2, 0.72, 0.3, 1.0]] * len(types),
        density=500.0,  # ~ 65 g
        locations_relative_to_center=True,
    )


def _place_bowl_and_open_top(env: Any) -> None:
    yaw = env.cabinet_yaw
    local = np.array([BOWL_X_CABINET, env.rng.uniform(-BOWL_Y_RANGE, BOWL_Y_RANGE)])
    c, s = np.cos(yaw), np.sin(yaw)
    xy = np.array(env.cabinet_xy) + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
    pos = [xy[0], xy[1], TABLE_TOP_Z + BOWL_HEIGHT / 2 + 0.001]
    env.sim.data.set_joint_qpos(env.extra[0].joints[0], np.concatenate([pos, quat_wxyz_from_yaw(yaw)]))
    env.sim.data.set_joint_qpos(env.drawer_joint_names["top"], TOP_OPENING)


class BowlInDrawerTask(CabinetTask):
    spec = spec.TaskSpec(
        name="bowl_in_drawer",
        description="E. Put the green bowl into the open top drawer of the cabinet",
        entities=("bowl", "drawer_interior"),
        entity_extents=((2 * BOWL_RADIUS, 2 * BOWL_RADIUS, BOWL_HEIGHT), DRAWER_INNER),
        horizon=500,
        randomisation="cabinet +-45 deg yaw; bowl +-10 cm along the cabinet's width, in front of the open top drawer",
        finetune_demos=50,
    )

    def _build_env(self, robot: str, seed: int) -> Any:
        kwargs = self._env_kwargs(robot, seed)
        kwargs["table_full_size"] = TABLE_SIZE
        env = make_cabinet_env(
            kwargs, CABINET_XY, extra_objects=lambda: [_bowl()], place_extra=_place_bowl_and_open_top
        )
        self._bowl_body_id = env.sim.model.body_name2id(env.extra[0].root_body)
        return env

    def bowl_pose(self) -> FloatArray:
        return self._body_pose(self._bowl_body_id)

    def entity_poses(self) -> FloatArray:
        return np.stack([self.bowl_pose(), self.interior_pose("top")])

    def bowl_grasped(self) -> bool:
        return bool(self.env._check_grasp(gripper=self._robot.gripper[self._arm], object_geoms=self.env.extra[0]))

    def bowl_in_drawer(self) -> bool:
        """The bowl's centre is inside the top drawer's walls, its base resting on the floor, upright."""
        rel = geo.relative_pose(self.drawer_pose("top"), self.bowl_pose())  # in the drawer frame
        x_lo, x_hi = INTERIOR_CENTRE[0] - DRAWER_INNER[0] / 2, INTERIOR_CENTRE[0] + DRAWER_INNER[0] / 2
        inside = x_lo + INSIDE_MARGIN < rel[0] < x_hi - INSIDE_MARGIN and abs(rel[1]) < INNER_HALF_WIDTH - INSIDE_MARGIN
        resting = abs(rel[2] - BOWL_HEIGHT / 2 - INTERIOR_CENTRE[2]) < REST_TOL
        z_axis = geo.quat_rotate(self.bowl_pose()[3:], np.array([0.0, 0.0, 1.0]))
        return bool(inside and resting and z_axis[2] > np.cos(UPRIGHT_TOL))

    def success(self) -> bool:
        return self.bowl_in_drawer() and not self.bowl_grasped()
