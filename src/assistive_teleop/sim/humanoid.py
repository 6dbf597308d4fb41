"""A static humanoid of articulated capsules (lying supine or seated in a wheelchair), as an MJCF string.

The figure is posed, not simulated: every body part is a child body welded to one root, and the root moves
only on two planar slide joints (x, y) that carry the scene's randomised offset in ``qpos`` (so it is part of
the flattened simulator state) and hold still under contact through a large friction loss. There is no
vertical degree of freedom, so the figure cannot sag or collapse; MuJoCo does not collide geoms of one welded
group, so the parts may overlap at the joints.

Coordinates are written in the root frame, which is aligned with the world: lying figures have their head
towards +y and their left side towards +x; seated figures face -y with their left side towards +x.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

__all__ = [
    "CLOTHES",
    "SKIN",
    "Figure",
    "Part",
    "SurfacePoint",
    "figure_mjcf",
    "lying_supine",
    "seated_in_wheelchair",
]

Vec3 = tuple[float, float, float]

SKIN = (0.87, 0.70, 0.58, 1.0)
CLOTHES = (0.30, 0.45, 0.70, 1.0)
TROUSERS = (0.25, 0.25, 0.30, 1.0)
CHAIR_FRAME = (0.55, 0.57, 0.60, 1.0)
CHAIR_CLOTH = (0.12, 0.12, 0.14, 1.0)

# Slide joints of the root: they only carry the scene offset; the friction loss (N) holds the figure still
# against anything the robot can push with.
_SLIDE_FRICTIONLOSS = 2000.0
_SLIDE_DAMPING = 2000.0


@dataclass(frozen=True)
class Part:
    """One rigid piece: a capsule from ``a`` to ``b``, a sphere at ``a``, or a box at ``a`` with half sizes ``size``."""

    name: str
    kind: str  # "capsule" | "sphere" | "box" | "cylinder" (cylinder: from a to b, radius size[0])
    a: Vec3
    b: Vec3 = (0.0, 0.0, 0.0)
    size: Vec3 = (0.0, 0.0, 0.0)  # capsule/sphere/cylinder: (radius, 0, 0); box: half sizes
    rgba: tuple[float, float, float, float] = SKIN

    @property
    def radius(self) -> float:
        return self.size[0]

    def point(self, t: float, normal: Vec3) -> Vec3:
        """The surface point at fraction ``t`` along the axis, in direction ``normal`` (perpendicular to it)."""
        a, b, n = np.array(self.a), np.array(self.b), np.array(normal, dtype=np.float64)
        n = n / np.linalg.norm(n)
        if self.kind == "sphere":
            return _vec(a + self.radius * n)
        return _vec(a + t * (b - a) + self.radius * n)

    def scaled(self, s: float, origin: Vec3 = (0.0, 0.0, 0.0)) -> Part:
        o = np.array(origin)
        return replace(
            self,
            a=_vec(o + s * (np.array(self.a) - o)),
            b=_vec(o + s * (np.array(self.b) - o)),
            size=_vec(s * np.array(self.size)),
        )


@dataclass(frozen=True)
class SurfacePoint:
    """A named point on a part's surface with its outward normal (the itch locations, the mouth)."""

    name: str
    part: str
    pos: Vec3
    normal: Vec3


@dataclass(frozen=True)
class Figure:
    """A posed humanoid (plus any furniture welded to it), in its root frame."""

    parts: tuple[Part, ...]
    points: tuple[SurfacePoint, ...]

    def part(self, name: str) -> Part:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    def point(self, name: str) -> SurfacePoint:
        for p in self.points:
            if p.name == name:
                return p
        raise KeyError(name)


def _vec(x: np.ndarray) -> Vec3:
    return (float(x[0]), float(x[1]), float(x[2]))


def _surface(parts: dict[str, Part], name: str, part: str, t: float, normal: Vec3) -> SurfacePoint:
    p = parts[part]
    n = np.array(normal, dtype=np.float64)
    return SurfacePoint(name, part, p.point(t, normal), _vec(n / np.linalg.norm(n)))


def _body_parts(z0: float) -> list[Part]:
    """Unscaled lying body (about 1.49 m long), root on the bed under the pelvis; ``z0`` lifts it off the bed."""
    parts = [
        Part("pelvis", "capsule", (-0.08, 0.0, 0.09), (0.08, 0.0, 0.09), (0.09, 0, 0), TROUSERS),
        Part("torso", "capsule", (0.0, 0.06, 0.105), (0.0, 0.33, 0.105), (0.105, 0, 0), CLOTHES),
        Part("shoulders", "capsule", (-0.13, 0.37, 0.065), (0.13, 0.37, 0.065), (0.065, 0, 0), CLOTHES),
        Part("neck", "capsule", (0.0, 0.42, 0.06), (0.0, 0.49, 0.06), (0.04, 0, 0)),
        Part("head", "sphere", (0.0, 0.575, 0.09), size=(0.09, 0, 0)),
    ]
    for side, sx in (("left", 1.0), ("right", -1.0)):
        # Arms along the sides, legs a little apart (feet 35 cm apart): room for a hand between the feet.
        parts += [
            Part(
                f"{side}_upper_arm",
                "capsule",
                (sx * 0.19, 0.36, 0.045),
                (sx * 0.20, 0.10, 0.045),
                (0.045, 0, 0),
                CLOTHES,
            ),
            Part(f"{side}_forearm", "capsule", (sx * 0.20, 0.09, 0.04), (sx * 0.20, -0.15, 0.04), (0.04, 0, 0)),
            Part(f"{side}_hand", "capsule", (sx * 0.20, -0.18, 0.03), (sx * 0.20, -0.25, 0.03), (0.03, 0, 0)),
            Part(
                f"{side}_thigh",
                "capsule",
                (sx * 0.085, -0.03, 0.07),
                (sx * 0.13, -0.40, 0.065),
                (0.065, 0, 0),
                TROUSERS,
            ),
            Part(
                f"{side}_shin", "capsule", (sx * 0.133, -0.42, 0.05), (sx * 0.17, -0.74, 0.05), (0.05, 0, 0), TROUSERS
            ),
            Part(f"{side}_foot", "capsule", (sx * 0.175, -0.785, 0.04), (sx * 0.175, -0.785, 0.16), (0.035, 0, 0)),
        ]
    return [replace(p, a=(p.a[0], p.a[1], p.a[2] + z0), b=(p.b[0], p.b[1], p.b[2] + z0)) for p in parts]


def lying_supine(scale: float = 0.72) -> Figure:
    """A figure lying on its back, head towards +y, left side towards +x; root on the bed under the pelvis.

    Its 19 itch locations (on the upper surfaces and the soles) are reachable from above
    or from the side by a tool tip.
    """
    parts = {p.name: p.scaled(scale) for p in _body_parts(z0=0.002 / scale)}
    up, sole = (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)
    points = [
        _surface(parts, "forehead", "head", 0.0, (0.0, 0.45, 0.89)),
        _surface(parts, "chest", "torso", 0.85, up),
        _surface(parts, "belly", "torso", 0.15, up),
        _surface(parts, "left_knee", "left_thigh", 0.97, up),
        _surface(parts, "right_shoulder", "shoulders", 0.1, up),
        _surface(parts, "left_upper_arm", "left_upper_arm", 0.5, up),
        _surface(parts, "right_upper_arm", "right_upper_arm", 0.5, up),
        _surface(parts, "right_elbow", "right_upper_arm", 0.95, up),
        _surface(parts, "left_forearm", "left_forearm", 0.5, up),
        _surface(parts, "right_forearm", "right_forearm", 0.5, up),
        _surface(parts, "left_hand", "left_hand", 0.5, up),
        _surface(parts, "right_hand", "right_hand", 0.5, up),
        _surface(parts, "left_thigh", "left_thigh", 0.5, up),
        _surface(parts, "right_thigh", "right_thigh", 0.5, up),
        _surface(parts, "right_knee", "right_thigh", 0.97, up),
        _surface(parts, "left_shin", "left_shin", 0.5, up),
        _surface(parts, "right_shin", "right_shin", 0.5, up),
        _surface(parts, "left_sole", "left_foot", 0.4, sole),
        _surface(parts, "right_sole", "right_foot", 0.4, sole),
    ]
    return Figure(tuple(parts.values()), tuple(points))


def _seated_parts() -> list[Part]:
    """Unscaled seated body, root on the floor under the seat centre, facing -y; the seat top is at 0.48 m."""
    h = 0.48
    parts = [
        Part("pelvis", "capsule", (-0.08, 0.06, h + 0.09), (0.08, 0.06, h + 0.09), (0.09, 0, 0), TROUSERS),
        Part("torso", "capsule", (0.0, 0.07, h + 0.16), (0.0, 0.09, h + 0.42), (0.105, 0, 0), CLOTHES),
        Part("shoulders", "capsule", (-0.13, 0.10, h + 0.47), (0.13, 0.10, h + 0.47), (0.065, 0, 0), CLOTHES),
        Part("neck", "capsule", (0.0, 0.09, h + 0.52), (0.0, 0.07, h + 0.59), (0.04, 0, 0)),
        Part("head", "sphere", (0.0, 0.04, h + 0.68), size=(0.09, 0, 0)),
    ]
    for side, sx in (("left", 1.0), ("right", -1.0)):
        parts += [
            Part(
                f"{side}_upper_arm",
                "capsule",
                (sx * 0.19, 0.10, h + 0.46),
                (sx * 0.20, 0.08, h + 0.24),
                (0.045, 0, 0),
                CLOTHES,
            ),
            Part(f"{side}_forearm", "capsule", (sx * 0.20, 0.07, h + 0.22), (sx * 0.20, -0.17, h + 0.22), (0.04, 0, 0)),
            Part(f"{side}_hand", "capsule", (sx * 0.20, -0.20, h + 0.22), (sx * 0.20, -0.27, h + 0.22), (0.03, 0, 0)),
            Part(
                f"{side}_thigh",
                "capsule",
                (sx * 0.085, 0.04, h + 0.07),
                (sx * 0.085, -0.34, h + 0.065),
                (0.065, 0, 0),
                TROUSERS,
            ),
            Part(
                f"{side}_shin",
                "capsule",
                (sx * 0.085, -0.37, h + 0.02),
                (sx * 0.085, -0.39, 0.13),
                (0.05, 0, 0),
                TROUSERS,
            ),
            Part(f"{side}_foot", "capsule", (sx * 0.085, -0.38, 0.075), (sx * 0.085, -0.50, 0.075), (0.035, 0, 0)),
        ]
    return parts


def _wheelchair_parts() -> list[Part]:
    """Unscaled wheelchair, root on the floor under the seat centre, facing -y."""
    parts = [
        Part("chair_seat", "box", (0.0, 0.0, 0.455), size=(0.24, 0.23, 0.025), rgba=CHAIR_CLOTH),
        Part("chair_back", "box", (0.0, 0.25, 0.78), size=(0.24, 0.02, 0.30), rgba=CHAIR_CLOTH),
        Part("chair_footrest", "box", (0.0, -0.47, 0.03), size=(0.16, 0.07, 0.01), rgba=CHAIR_FRAME),
    ]
    for side, sx in (("left", 1.0), ("right", -1.0)):
        parts += [
            Part(
                f"chair_{side}_wheel",
                "cylinder",
                (sx * 0.29, 0.08, 0.25),
                (sx * 0.31, 0.08, 0.25),
                (0.249, 0, 0),
                CHAIR_FRAME,
            ),
            Part(f"chair_{side}_armrest", "box", (sx * 0.26, 0.02, 0.67), size=(0.025, 0.17, 0.015), rgba=CHAIR_CLOTH),
            Part(
                f"chair_{side}_caster",
                "cylinder",
                (sx * 0.21, -0.27, 0.05),
                (sx * 0.23, -0.27, 0.05),
                (0.049, 0, 0),
                CHAIR_CLOTH,
            ),
            Part(
                f"chair_{side}_front_post",
                "capsule",
                (sx * 0.22, -0.22, 0.10),
                (sx * 0.22, -0.22, 0.66),
                (0.012, 0, 0),
                CHAIR_FRAME,
            ),
            Part(
                f"chair_{side}_leg_rest",
                "capsule",
                (sx * 0.16, -0.22, 0.44),
                (sx * 0.16, -0.45, 0.05),
                (0.012, 0, 0),
                CHAIR_FRAME,
            ),
        ]
    return parts


def seated_in_wheelchair(scale: float = 0.85) -> Figure:
    """A figure seated upright in a wheelchair, facing -y; root on the floor under the seat centre.

    Its one surface point is ``mouth``: on the lower front of the head, normal pointing forwards and down.
    """
    parts = {p.name: p.scaled(scale) for p in _seated_parts() + _wheelchair_parts()}
    points = [_surface(parts, "mouth", "head", 0.0, (0.0, -np.cos(np.pi / 6), -np.sin(np.pi / 6)))]
    return Figure(tuple(parts.values()), tuple(points))


def _fmt(x: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(f"{float(v):.5g}" for v in x)


def _geom_attrs(p: Part) -> str:
    if p.kind == "sphere":
        return f'type="sphere" pos="{_fmt(p.a)}" size="{p.radius:.5g}"'
    if p.kind == "box":
        return f'type="box" pos="{_fmt(p.a)}" size="{_fmt(p.size)}"'
    return f'type="{p.kind}" fromto="{_fmt(p.a + p.b)}" size="{p.radius:.5g}"'


def figure_mjcf(name: str, figure: Figure, pos: Vec3, show_points: bool = False) -> str:
    """The ``<body>`` MJCF of ``figure`` with its root at world ``pos``, named ``{name}_root``.

    Each part is a body ``{name}_{part}`` with one collision geom (group 0) and one visual geom (group 1);
    each surface point is a site ``{name}_{point}`` (z axis along the outward normal), invisible unless
    ``show_points``.
    """
    lines = [f'<body name="{name}_root" pos="{_fmt(pos)}">']
    for axis, vec in (("x", "1 0 0"), ("y", "0 1 0")):
        lines.append(
            f'<joint name="{name}_slide_{axis}" type="slide" axis="{vec}" limited="false" '
            f'frictionloss="{_SLIDE_FRICTIONLOSS}" damping="{_SLIDE_DAMPING}" armature="1"/>'
        )
    for p in figure.parts:
        rgba = _fmt(p.rgba)
        lines.append(f'<body name="{name}_{p.name}">')
        lines.append(
            f'<geom name="{name}_{p.name}_collision" {_geom_attrs(p)} group="0" rgba="{rgba}" '
            'contype="1" conaffinity="1" friction="1 0.005 0.0001" density="1000"/>'
        )
        lines.append(
            f'<geom name="{name}_{p.name}_visual" {_geom_attrs(p)} group="1" rgba="{rgba}" '
            'contype="0" conaffinity="0" mass="0.0001"/>'
        )
        for s in figure.points:
            if s.part == p.name:
                alpha = 1.0 if show_points else 0.0
                lines.append(
                    f'<site name="{name}_{s.name}" pos="{_fmt(s.pos)}" zaxis="{_fmt(s.normal)}" size="0.012" '
                    f'type="sphere" rgba="0.9 0.05 0.05 {alpha}" group="1"/>'
                )
        lines.append("</body>")
    lines.append("</body>")
    return "\n".join(lines)


@dataclass(frozen=True)
class Placement:
    """Where the placement sampler drops the task's one free object (ranges relative to the table top centre)."""

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    yaw_range: tuple[float, float]
    surface_z: float | None = None  # world z the object rests on; default the table top


@dataclass(frozen=True)
class HumanoidScene:
    """A table-top scene with one graspable object and one static figure beside (or on) the table."""

    table_full_size: Vec3
    figure: Figure
    figure_name: str
    figure_pos: Vec3  # world position of the figure's root before the random offset
    figure_offset: tuple[float, float]  # half ranges (m) of the uniform planar offset of the root
    placement: Placement
    fixtures: tuple[str, ...] = ()  # extra static MJCF bodies for the arena's worldbody
    table_height: float = 0.8


def make_scene_env(kwargs: dict[str, Any], scene: HumanoidScene, make_object: Callable[[], Any]) -> Any:
    """A robosuite ``ManipulationEnv`` for ``scene``; ``make_object()`` builds the free MujocoObject.

    The robot stands at the table's -x edge as in robosuite's table tasks. On every reset the object is
    dropped by a ``UniformRandomSampler`` and the figure's root is offset on its slide joints, both from
    ``env.rng`` (which ``Task`` reseeds), so the scene is a function of the seed.
    """
    import xml.etree.ElementTree as ET

    from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
    from robosuite.models.arenas import TableArena
    from robosuite.models.tasks import ManipulationTask
    from robosuite.utils.placement_samplers import UniformRandomSampler

    class _HumanoidSceneEnv(ManipulationEnv):
        def __init__(self, use_object_obs: bool = True, **kw: Any) -> None:
            self.scene = scene
            self.table_offset = np.array([0.0, 0.0, scene.table_height])
            self.use_object_obs = use_object_obs
            self.placement_initializer: UniformRandomSampler | None = None
            kw.setdefault("initialization_noise", "default")
            super().__init__(**kw)

        def _load_model(self) -> None:
            super()._load_model()
            robot_model = self.robots[0].robot_model
            robot_model.set_base_xpos(robot_model.base_xpos_offset["table"](scene.table_full_size[0]))
            arena = TableArena(table_full_size=scene.table_full_size, table_offset=self.table_offset)
            arena.set_origin([0, 0, 0])
            for xml in (*scene.fixtures, figure_mjcf(scene.figure_name, scene.figure, scene.figure_pos)):
                arena.worldbody.append(ET.fromstring(xml))
            self.object = make_object()
            p = scene.placement
            self.placement_initializer = UniformRandomSampler(
                name="ObjectSampler",
                mujoco_objects=self.object,
                x_range=list(p.x_range),
                y_range=list(p.y_range),
                rotation=p.yaw_range,
                rotation_axis="z",
                ensure_object_boundary_in_range=False,
                ensure_valid_placement=False,
                reference_pos=np.array([0.0, 0.0, scene.table_height if p.surface_z is None else p.surface_z]),
                z_offset=0.002,
                rng=self.rng,
            )
            self.model = ManipulationTask(
                mujoco_arena=arena,
                mujoco_robots=[robot.robot_model for robot in self.robots],
                mujoco_objects=[self.object],
            )

        def _setup_references(self) -> None:
            super()._setup_references()
            m = self.sim.model
            self.object_body_id = m.body_name2id(self.object.root_body)
            name = scene.figure_name
            self.figure_qpos_idx = np.array([m.jnt_qposadr[m.joint_name2id(f"{name}_slide_{a}")] for a in ("x", "y")])
            self.figure_geom_ids = {p.name: m.geom_name2id(f"{name}_{p.name}_collision") for p in scene.figure.parts}

        def _reset_internal(self) -> None:
            super()._reset_internal()
            assert self.placement_initializer is not None
            for obj_pos, obj_quat, obj in self.placement_initializer.sample().values():
                self.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([np.array(obj_pos), np.array(obj_quat)]))
            dx, dy = scene.figure_offset
            self.sim.data.qpos[self.figure_qpos_idx] = self.rng.uniform([-dx, -dy], [dx, dy])
            self.sim.data.qvel[:] = 0.0

        def reward(self, action: Any = None) -> float:
            return 0.0  # tasks judge success themselves (sim.base.Task.success)

        def _check_success(self) -> bool:
            return False

    return _HumanoidSceneEnv(**kwargs)
