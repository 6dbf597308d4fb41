"""Task C, assembly kit: put the pink hexagon into the hexagonal slot of a kit board (TransporterNets-style).

The hexagon is a prism 7 cm across flats (the Panda's open fingers are 7.75 cm apart), made of three
overlapping boxes (a regular hexagon is the union of three rectangles rotated by 60°). The board is a
1.2 cm plate whose hexagonal hole (4 mm clearance per side) is cut out of convex boxes: four plates around
the hole's bounding box and four boxes whose inner faces are the hole's slanted edges. The table is the
slot's floor.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.tabletop import TABLE_TOP_Z, make_tabletop_env_class, quat_wxyz_from_yaw

__all__ = [
    "BOARD_THICKNESS",
    "HEX_APOTHEM",
    "HEX_HEIGHT",
    "HEX_RADIUS",
    "SLOT_CENTER_XY",
    "KitHexagonTask",
    "hexagon_in_slot",
    "hexagon_next_to_slot",
    "resolve_hexagon_symmetry",
]

HEX_APOTHEM = 0.035  # m, half the width across flats
HEX_RADIUS = HEX_APOTHEM / np.cos(np.pi / 6)  # m, centre to vertex (= side length)
HEX_HEIGHT = 0.04
SLOT_CLEARANCE = 0.004  # m per side between the hexagon's flats and the hole's edges
SLOT_APOTHEM = HEX_APOTHEM + SLOT_CLEARANCE
SLOT_RADIUS = SLOT_APOTHEM / np.cos(np.pi / 6)
BOARD_HALF = (0.10, 0.085)  # m, half extents of the board in x and y
BOARD_THICKNESS = 0.012
SLOT_CENTER_XY = (0.0, 0.14)  # on the table (the table centre is the origin); the board is fixed
SLOT_YAW = 0.0
HEX_NOMINAL_XY = (0.0, -0.10)
HEX_RANGE = 0.075  # +- m planar about the nominal spot

SIXTY = np.pi / 3
# Strict success: seated in the slot.
STRICT_POS_TOL = 0.006  # m planar
STRICT_YAW_TOL = np.deg2rad(8.0)  # modulo 60 deg
STRICT_Z_TOL = 0.004  # m from the seated height
STRICT_TILT_TOL = np.deg2rad(8.0)
# Loose success (the paper's): released next to the slot.
LOOSE_POS_TOL = 0.10


def _wrap(angle: float, period: float) -> float:
    """``angle`` wrapped into [-period/2, period/2)."""
    return float((angle + period / 2) % period - period / 2)


def resolve_hexagon_symmetry(hex_pose: FloatArray, reference_yaw: float) -> FloatArray:
    """The hexagon's pose with its 6-fold symmetry resolved: of the six equivalent orientations (rotations by
    k·60° about its own axis), the one whose yaw is nearest ``reference_yaw``."""
    q = hex_pose[3:]
    k = np.round((reference_yaw - float(geo.yaw_of(q))) / SIXTY)
    q_res = geo.quat_canonical(geo.quat_multiply(q, geo.quat_from_yaw(k * SIXTY)))
    return np.concatenate([hex_pose[:3], q_res])


def _tilt(q: FloatArray) -> float:
    """Angle (rad) between the body's z axis and world up."""
    z_axis = geo.quat_rotate(q, np.array([0.0, 0.0, 1.0]))
    return float(np.arccos(np.clip(z_axis[2], -1.0, 1.0)))


def hexagon_in_slot(hex_pose: FloatArray, slot_pose: FloatArray) -> bool:
    """Strict criterion: seated in the slot (planar position, yaw mod 60°, height and tilt within tolerance)."""
    d_xy = float(np.linalg.norm(hex_pose[:2] - slot_pose[:2]))
    d_yaw = abs(_wrap(float(geo.yaw_of(hex_pose[3:]) - geo.yaw_of(slot_pose[3:])), SIXTY))
    d_z = abs(float(hex_pose[2] - slot_pose[2]))
    return (
        d_xy < STRICT_POS_TOL
        and d_yaw < STRICT_YAW_TOL
        and d_z < STRICT_Z_TOL
        and _tilt(hex_pose[3:]) < STRICT_TILT_TOL
    )


def hexagon_next_to_slot(hex_pose: FloatArray, slot_pose: FloatArray) -> bool:
    """Loose criterion (the paper's): within ``LOOSE_POS_TOL`` of the slot centre in the plane."""
    return float(np.linalg.norm(hex_pose[:2] - slot_pose[:2])) < LOOSE_POS_TOL


def _make_kit_env(kwargs: dict[str, Any]) -> Any:
    from robosuite.models.objects import CompositeObject
    from robosuite.utils.mjcf_utils import array_to_string
    from robosuite.utils.placement_samplers import UniformRandomSampler

    base = make_tabletop_env_class()

    class KitHexagonEnv(base):  # type: ignore[misc, valid-type]
        """A kit board with a hexagonal slot and a pink hexagon on the table."""

        def _make_objects(self) -> list[Any]:
            ha, hr, hh = HEX_APOTHEM, HEX_RADIUS, HEX_HEIGHT / 2
            self.hexagon = CompositeObject(
                name="hexagon",
                total_size=[hr, hr, hh],
                geom_types=["box"] * 3,
                geom_sizes=[[hr / 2, ha, hh]] * 3,
                geom_locations=[[0.0, 0.0, 0.0]] * 3,
                geom_quats=[quat_wxyz_from_yaw(k * SIXTY) for k in range(3)],
                geom_names=[f"prism{k}" for k in range(3)],
                geom_rgbas=[[1.0, 0.42, 0.72, 1.0]] * 3,
                geom_frictions=[(1.0, 0.005, 0.0001)] * 3,
                density=400.0,  # ~ 70 g
                locations_relative_to_center=True,
            )
            self.board = CompositeObject(
                name="kit_board",
                total_size=[BOARD_HALF[0], BOARD_HALF[1], BOARD_THICKNESS / 2],
                joints=None,
                **_board_geoms(),
                geom_frictions=None,
                density=1000.0,
                locations_relative_to_center=True,
            )
            pos = [SLOT_CENTER_XY[0], SLOT_CENTER_XY[1], TABLE_TOP_Z + BOARD_THICKNESS / 2]
            self.board.get_obj().set("pos", array_to_string(pos))
            self.board.get_obj().set("quat", array_to_string(quat_wxyz_from_yaw(SLOT_YAW)))
            self.placement_initializer = UniformRandomSampler(
                name="HexagonSampler",
                mujoco_objects=self.hexagon,
                x_range=[HEX_NOMINAL_XY[0] - HEX_RANGE, HEX_NOMINAL_XY[0] + HEX_RANGE],
                y_range=[HEX_NOMINAL_XY[1] - HEX_RANGE, HEX_NOMINAL_XY[1] + HEX_RANGE],
                rotation=(-np.pi, np.pi),
                rotation_axis="z",
                ensure_object_boundary_in_range=False,
                ensure_valid_placement=False,
                reference_pos=self.table_offset,
                z_offset=0.001,
                rng=self.rng,
            )
            return [self.board, self.hexagon]

        def _place_objects(self) -> None:
            for pos, quat, obj in self.placement_initializer.sample().values():
                self.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([np.array(pos), np.array(quat)]))

        def _setup_references(self) -> None:
            super()._setup_references()
            self.hexagon_body_id = self.sim.model.body_name2id(self.hexagon.root_body)

        def _check_success(self) -> bool:
            return False  # judged by KitHexagonTask.success (it needs the grasp check and the slot pose)

    return KitHexagonEnv(**kwargs)


def _board_geoms() -> dict[str, list[Any]]:
    """Convex boxes of the board, relative to the hole's centre: plates around the hole's bounding box and
    one box behind each slanted edge of the hole (its inner face on the edge, so it never enters the hole)."""
    bx, by, t = BOARD_HALF[0], BOARD_HALF[1], BOARD_THICKNESS / 2
    a, r = SLOT_APOTHEM, SLOT_RADIUS
    sizes: list[list[float]] = [
        [bx, (by - a) / 2, t],  # +y plate (beyond the flat edge y = +a)
        [bx, (by - a) / 2, t],  # -y plate
        [(bx - r) / 2, a, t],  # +x plate (beyond the vertex x = +r)
        [(bx - r) / 2, a, t],  # -x plate
    ]
    locs: list[list[float]] = [
        [0.0, (by + a) / 2, 0.0],
        [0.0, -(by + a) / 2, 0.0],
        [(bx + r) / 2, 0.0, 0.0],
        [-(bx + r) / 2, 0.0, 0.0],
    ]
    quats: list[list[float] | None] = [None] * 4
    # Slanted edges have outward normals at 30, 150, 210, 330 deg; each gap between them and the plates is a
    # right triangle of height a/2 over the edge, covered by a box of half size (r/2, a/4) along/across it.
    for phi in np.deg2rad([30.0, 150.0, 210.0, 330.0]):
        n = np.array([np.cos(phi), np.sin(phi)])
        centre = n * (a + a / 4)
        sizes.append([r / 2, a / 4, t])
        locs.append([float(centre[0]), float(centre[1]), 0.0])
        quats.append(quat_wxyz_from_yaw(float(phi - np.pi / 2)))
    n_geoms = len(sizes)
    return {
        "geom_types": ["box"] * n_geoms,
        "geom_sizes": sizes,
        "geom_locations": locs,
        "geom_quats": quats,
        "geom_names": [f"piece{i}" for i in range(n_geoms)],
        "geom_rgbas": [[0.55, 0.6, 0.68, 1.0]] * n_geoms,
    }


class KitHexagonTask(Task):
    spec = spec.TaskSpec(
        name="kit_hexagon",
        description="C. Assembly kit: put the pink hexagon into its hexagonal slot on the kit board",
        entities=("hexagon", "slot"),
        entity_extents=(
            (2 * HEX_RADIUS, 2 * HEX_APOTHEM, HEX_HEIGHT),
            (2 * SLOT_RADIUS, 2 * SLOT_APOTHEM, BOARD_THICKNESS),
        ),
        horizon=500,
        randomisation="hexagon +-7.5 cm planar and +-180 deg yaw; board fixed",
        finetune_demos=35,
        extra={"success": "strict (seated in the slot); success_loose(): released next to the slot"},
    )

    def _build_env(self, robot: str, seed: int) -> Any:
        return _make_kit_env(self._env_kwargs(robot, seed))

    def slot_pose(self) -> FloatArray:
        """The pose the hexagon has when seated: hole centre, resting on the table, the slot's yaw."""
        pos = np.array([SLOT_CENTER_XY[0], SLOT_CENTER_XY[1], TABLE_TOP_Z + HEX_HEIGHT / 2])
        return np.concatenate([pos, geo.quat_from_yaw(SLOT_YAW)])

    def hexagon_pose(self) -> FloatArray:
        """The hexagon's world pose, its 6-fold symmetry resolved to the orientation nearest the slot's."""
        return resolve_hexagon_symmetry(self.body_pose(self.env.hexagon_body_id), SLOT_YAW)

    def entity_poses(self) -> FloatArray:
        return np.stack([self.hexagon_pose(), self.slot_pose()])

    def hexagon_grasped(self) -> bool:
        return bool(self.env._check_grasp(gripper=self._robot.gripper[self._arm], object_geoms=self.env.hexagon))

    def success(self) -> bool:
        """Strict: the hexagon is seated in its slot and the gripper has let go of it."""
        return hexagon_in_slot(self.hexagon_pose(), self.slot_pose()) and not self.hexagon_grasped()

    def episode_attrs(self) -> dict[str, Any]:
        return {"success_loose": self.success_loose()}

    def success_loose(self) -> bool:
        """The paper's loose criterion: the hexagon released next to (or in) the slot."""
        return hexagon_next_to_slot(self.hexagon_pose(), self.slot_pose()) and not self.hexagon_grasped()
