"""The cabinet fixture of tasks D and E: a two-drawer cabinet on the table, turned by up to +-45° about z.

Built from convex boxes (MuJoCo collides meshes as convex hulls, so a drawer must be pieces): a carcass of
six panels with a divider, and two drawers, each a floor, three walls, a front panel and a vertical bar handle
on two brackets, on a slide joint with damping and friction loss. The drawers clear the carcass by 4 mm, so
they slide on their joints without rubbing. The cabinet's frame: origin at the centre of its footprint on
the table, +x into the cabinet (its front faces -x, towards the robot at yaw 0), z up. A drawer's joint value
is how far it is pulled out (m).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from assistive_teleop import geometry as geo
from assistive_teleop.sim.base import FloatArray, Task
from assistive_teleop.sim.tabletop import TABLE_TOP_Z, make_tabletop_env_class, quat_wxyz_from_yaw

__all__ = [
    "DRAWERS",
    "DRAWER_INNER",
    "DRAWER_TRAVEL",
    "CabinetTask",
    "make_cabinet_env",
]

DEPTH, WIDTH, HEIGHT = 0.24, 0.32, 0.30  # m, outer size of the carcass (x, y, z)
PANEL = 0.012  # carcass panel thickness
CLEARANCE = 0.004  # drawer to carcass
WALL = 0.006  # drawer wall thickness
FLOOR = 0.008  # drawer floor thickness
WALL_HEIGHT = 0.05  # drawer walls above the floor
FRONT = 0.015  # drawer front panel thickness
# The bottom drawer's handle: a vertical bar, centred, 6 cm out from the front, so a hand (6 cm deep) coming
# down on it from above clears the drawer front above by 3 cm. The top drawer's handle is a short bar near
# its right edge (seen from the front), out of the way of a hand at the bottom handle.
HANDLE_STANDOFF = {"bottom": 0.06, "top": 0.03}  # bar centre in front of the front panel
HANDLE_HALF_LEN = {"bottom": 0.035, "top": 0.028}
HANDLE_Y = {"bottom": 0.0, "top": -0.11}
HANDLE_RADIUS = 0.008
DRAWER_TRAVEL = 0.20  # joint range (m)
CABINET_YAW_RANGE = np.pi / 4

BAY = (HEIGHT - 3 * PANEL) / 2  # height of each drawer bay
FRONT_HALF_Z = (BAY + PANEL) / 2 - 0.002  # half height of a drawer's front panel
DRAWERS = ("bottom", "top")
# Bay centres relative to the carcass centre (which sits HEIGHT/2 above the table).
BAY_Z = {"bottom": -(BAY + PANEL) / 2, "top": (BAY + PANEL) / 2}
X_FRONT = -DEPTH / 2 - 0.002  # drawer floor's front edge (drawer frame = bay centre when closed)
X_BACK = DEPTH / 2 - PANEL - 0.006
INNER_HALF_WIDTH = WIDTH / 2 - PANEL - CLEARANCE - WALL
FLOOR_TOP = -BAY / 2 + CLEARANCE + FLOOR  # drawer frame z of the floor's top face
# Interior box of a drawer (full extents, m) and its centre on the floor, in the drawer frame.
DRAWER_INNER = (X_BACK - WALL - X_FRONT, 2 * INNER_HALF_WIDTH, WALL_HEIGHT)
INTERIOR_CENTRE = ((X_FRONT + X_BACK - WALL) / 2, 0.0, FLOOR_TOP)

WOOD = [0.78, 0.64, 0.48, 1.0]
FRONT_RGBA = [0.92, 0.9, 0.85, 1.0]
METAL = [0.25, 0.25, 0.28, 1.0]


def _handle_x(drawer: str) -> float:
    """Drawer-frame x of the handle bar's axis."""
    return X_FRONT - FRONT - HANDLE_STANDOFF[drawer]


def _carcass() -> Any:
    from robosuite.models.objects import CompositeObject

    d, w, h, p = DEPTH / 2, WIDTH / 2, HEIGHT / 2, PANEL / 2
    sizes = [
        [d, w, p],  # bottom
        [d, w, p],  # top
        [d, p, h],  # left side
        [d, p, h],  # right side
        [p, w, h],  # back
        [d - PANEL, w - PANEL, p],  # divider between the bays
    ]
    locs = [[0, 0, -h + p], [0, 0, h - p], [0, w - p, 0], [0, -(w - p), 0], [d - p, 0, 0], [0, 0, 0]]
    return CompositeObject(
        name="carcass",
        total_size=[d, w, h],
        geom_types=["box"] * len(sizes),
        geom_sizes=sizes,
        geom_locations=locs,
        geom_names=["bottom", "top", "left", "right", "back", "divider"],
        geom_rgbas=[WOOD] * len(sizes),
        joints=None,
        density=500.0,
        locations_relative_to_center=True,
    )


def _drawer(name: str, which: str) -> Any:
    from robosuite.models.objects import CompositeObject

    length = X_BACK - X_FRONT
    xm = (X_FRONT + X_BACK) / 2
    wz = FLOOR_TOP + WALL_HEIGHT / 2
    front_half_z = FRONT_HALF_Z
    bracket_len, half_len, hy = HANDLE_STANDOFF[which], HANDLE_HALF_LEN[which], HANDLE_Y[which]
    hx = _handle_x(which)
    bz = half_len - 0.006  # brackets near the bar's ends
    geoms: list[tuple[str, str, list[float], list[float], list[float]]] = [
        ("floor", "box", [length / 2, INNER_HALF_WIDTH + WALL, FLOOR / 2], [xm, 0, FLOOR_TOP - FLOOR / 2], WOOD),
        ("left", "box", [length / 2, WALL / 2, WALL_HEIGHT / 2], [xm, INNER_HALF_WIDTH + WALL / 2, wz], WOOD),
        ("right", "box", [length / 2, WALL / 2, WALL_HEIGHT / 2], [xm, -INNER_HALF_WIDTH - WALL / 2, wz], WOOD),
        ("back", "box", [WALL / 2, INNER_HALF_WIDTH, WALL_HEIGHT / 2], [X_BACK - WALL / 2, 0, wz], WOOD),
        ("front", "box", [FRONT / 2, WIDTH / 2 - 0.004, front_half_z], [X_FRONT - FRONT / 2, 0, 0], FRONT_RGBA),
        ("handle", "cylinder", [HANDLE_RADIUS, half_len], [hx, hy, 0], METAL),
        ("bracket_up", "box", [bracket_len / 2, 0.006, 0.005], [hx + bracket_len / 2, hy, bz], METAL),
        ("bracket_down", "box", [bracket_len / 2, 0.006, 0.005], [hx + bracket_len / 2, hy, -bz], METAL),
    ]
    return CompositeObject(
        name=name,
        total_size=[DEPTH / 2 + 0.06, WIDTH / 2, BAY / 2],
        geom_types=[g[1] for g in geoms],
        geom_sizes=[g[2] for g in geoms],
        geom_locations=[g[3] for g in geoms],
        geom_names=[g[0] for g in geoms],
        geom_rgbas=[g[4] for g in geoms],
        joints=None,
        density=500.0,
        locations_relative_to_center=True,
    )


def _cabinet() -> Any:
    from robosuite.models.objects import CompositeBodyObject

    carcass = _carcass()
    drawers = {k: _drawer(f"drawer_{k}", k) for k in DRAWERS}
    slide = {
        "type": "slide",
        "axis": "-1 0 0",  # positive = pulled out towards the front
        "limited": "true",
        "range": f"0 {DRAWER_TRAVEL}",
        "damping": "4.0",
        "frictionloss": "0.4",
        "armature": "0.01",
    }
    obj = CompositeBodyObject(
        name="cabinet",
        objects=[carcass, drawers["bottom"], drawers["top"]],
        object_locations=[[0, 0, 0], [0, 0, BAY_Z["bottom"]], [0, 0, BAY_Z["top"]]],
        object_parents=[None, carcass.root_body, carcass.root_body],
        joints=None,
        body_joints={d.root_body: [dict(slide, name=f"{k}_slide")] for k, d in drawers.items()},
    )
    return obj, carcass, drawers


def make_cabinet_env(
    kwargs: dict[str, Any], cabinet_xy: tuple[float, float], extra_objects: Any = None, place_extra: Any = None
) -> Any:
    """The cabinet scene, the cabinet's centre at ``cabinet_xy`` on the table (whose centre is the origin).

    ``extra_objects()`` returns more objects for the scene (e.g. the bowl); ``place_extra(env)`` lays them
    out after the cabinet is placed (drawing from ``env.rng``).
    """
    base = make_tabletop_env_class()

    class CabinetEnv(base):  # type: ignore[misc, valid-type]
        """A two-drawer cabinet on the table at a random yaw, facing the robot."""

        def _make_objects(self) -> list[Any]:
            self.cabinet_xy = cabinet_xy
            self.cabinet, self.carcass, self.drawers = _cabinet()
            self.extra = list(extra_objects()) if extra_objects is not None else []
            return [self.cabinet, *self.extra]

        def _setup_references(self) -> None:
            super()._setup_references()
            model = self.sim.model
            self.cabinet_body_id = model.body_name2id(self.cabinet.root_body)
            self.drawer_body_ids = {
                k: model.body_name2id(self.cabinet.naming_prefix + d.root_body) for k, d in self.drawers.items()
            }
            self.drawer_joint_names = {k: f"{self.cabinet.naming_prefix}{k}_slide" for k in DRAWERS}

        def _place_objects(self) -> None:
            self.cabinet_yaw = float(self.rng.uniform(-CABINET_YAW_RANGE, CABINET_YAW_RANGE))
            model = self.sim.model
            model.body_pos[self.cabinet_body_id] = [cabinet_xy[0], cabinet_xy[1], TABLE_TOP_Z + HEIGHT / 2]
            model.body_quat[self.cabinet_body_id] = quat_wxyz_from_yaw(self.cabinet_yaw)
            for k in DRAWERS:
                self.sim.data.set_joint_qpos(self.drawer_joint_names[k], 0.0)
            self.sim.forward()
            if place_extra is not None:
                place_extra(self)

        def _check_success(self) -> bool:
            return False  # judged by the Task

    return CabinetEnv(**kwargs)


class CabinetTask(Task):
    """Shared accessors of the cabinet tasks: drawer openings and the poses of drawers, handles, interiors."""

    def cabinet_yaw(self) -> float:
        return float(geo.yaw_of(self._body_pose(self.env.cabinet_body_id)[3:]))

    def _body_pose(self, body_id: int) -> FloatArray:
        data = self.env.sim.data
        q = geo.quat_canonical(np.roll(np.array(data.body_xquat[body_id]), -1))
        return np.concatenate([np.array(data.body_xpos[body_id]), q])

    def drawer_opening(self, drawer: str) -> float:
        """How far ``drawer`` is pulled out (m)."""
        return float(self.env.sim.data.get_joint_qpos(self.env.drawer_joint_names[drawer]))

    def set_drawer_opening(self, drawer: str, opening: float) -> None:
        self.env.sim.data.set_joint_qpos(self.env.drawer_joint_names[drawer], float(opening))
        self.env.sim.data.set_joint_qvel(self.env.drawer_joint_names[drawer], 0.0)
        self.env.sim.forward()

    def drawer_pose(self, drawer: str) -> FloatArray:
        """World pose of the drawer's frame (the bay centre when closed; +x into the cabinet)."""
        return self._body_pose(self.env.drawer_body_ids[drawer])

    def handle_pose(self, drawer: str) -> FloatArray:
        """World pose of the handle bar's centre, oriented like the drawer."""
        return geo.pose_compose(
            self.drawer_pose(drawer), np.array([_handle_x(drawer), HANDLE_Y[drawer], 0, 0, 0, 0, 1.0])
        )

    def interior_pose(self, drawer: str) -> FloatArray:
        """World pose of the centre of the drawer's floor (inside), oriented like the drawer."""
        return geo.pose_compose(self.drawer_pose(drawer), np.array([*INTERIOR_CENTRE, 0, 0, 0, 1.0]))

    def lateral_direction(self) -> FloatArray:
        """Unit world vector along the cabinet's width (its +y axis)."""
        yaw = self.cabinet_yaw()
        return np.array([-np.sin(yaw), np.cos(yaw), 0.0])

    def pull_direction(self) -> FloatArray:
        """Unit world vector a drawer moves along when pulled out (towards the cabinet's front)."""
        yaw = self.cabinet_yaw()
        return np.array([-np.cos(yaw), -np.sin(yaw), 0.0])
