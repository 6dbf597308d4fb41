"""The MuJoCo scene in viser, and the overlays drawn over it: executed path, forecast, gripper marks, target ghost.

Geometry is sent once: every visual geom (group 1; every geom if a model has none) becomes a viser mesh —
MuJoCo meshes from ``mesh_vert``/``mesh_face``, primitives through trimesh — parented to a frame per body.
Afterwards only body frame poses change (``MujocoScene.update``), so the per-step traffic is a few poses.
Colours are the geom's ``rgba``, or its material's (times the mean colour of the material's texture, which
viser does not draw). Walls are hidden by default: they box the orbit camera in.

Quaternions: MuJoCo and viser both use ``wxyz``; the project's poses are ``xyzw`` (``spec.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo

__all__ = [
    "EXECUTED_COLOR",
    "FORECAST_COLOR",
    "ForecastOverlay",
    "GeomVisual",
    "MujocoScene",
    "TargetGhost",
    "gripper_switches",
    "scene_geoms",
    "wxyz",
    "xyzw",
]

FloatArray = NDArray[np.float64]
EXECUTED_COLOR = (255, 200, 0)  # yellow: the executed past (paper Fig. 1)
FORECAST_COLOR = (40, 110, 255)  # blue: the forecast future
CLOSE_COLOR = (230, 40, 40)
OPEN_COLOR = (30, 190, 80)
GHOST_COLOR = (120, 220, 255)
ALERT_COLOR = (255, 120, 0)  # orange: the spread tube while the robot asks for help

# mjtGeom
_PLANE, _HFIELD, _SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX, _MESH = range(8)
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)  # MuJoCo's default geom rgba: the material's colour applies instead


def wxyz(q_xyzw: NDArray[np.floating]) -> FloatArray:
    return np.roll(np.asarray(q_xyzw, dtype=np.float64), 1)


def xyzw(q_wxyz: NDArray[np.floating]) -> FloatArray:
    return np.roll(np.asarray(q_wxyz, dtype=np.float64), -1)


@dataclass(frozen=True)
class GeomVisual:
    """One drawable geom: a mesh in the geom's own frame, its colour and its pose in its body's frame."""

    geom_id: int
    name: str
    body_id: int
    vertices: NDArray[np.float32]  # (V, 3)
    faces: NDArray[np.uint32]  # (F, 3)
    rgba: tuple[float, float, float, float]
    pos: FloatArray  # (3,) in the body frame
    quat_wxyz: FloatArray  # (4,)


def _name(model: Any, kind: str, i: int) -> str:
    import mujoco

    obj = {"geom": mujoco.mjtObj.mjOBJ_GEOM, "body": mujoco.mjtObj.mjOBJ_BODY}[kind]
    return mujoco.mj_id2name(model, obj, i) or f"{kind}{i}"


def _primitive(kind: int, size: FloatArray) -> Any:
    """A trimesh of primitive geom ``kind`` with MuJoCo ``size``, or None for types that are not drawn."""
    import trimesh  # ~1 s to import: only when a scene is built

    if kind == _PLANE:
        hx = size[0] if size[0] > 0 else 2.0  # 0 = infinite plane: draw 4 m
        hy = size[1] if size[1] > 0 else 2.0
        box = trimesh.creation.box(extents=(2 * hx, 2 * hy, 0.002))
        box.apply_translation((0, 0, -0.001))
        return box
    if kind == _SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    if kind == _ELLIPSOID:
        m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        m.apply_scale(size[:3])
        return m
    if kind == _CAPSULE:
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[16, 16])
    if kind == _CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=24)
    if kind == _BOX:
        return trimesh.creation.box(extents=2 * size[:3])
    return None  # height fields and SDFs are not drawn


def _colour(model: Any, g: int) -> tuple[float, float, float, float]:
    rgba = tuple(float(x) for x in model.geom_rgba[g])
    mat = int(model.geom_matid[g])
    if mat < 0 or not np.allclose(rgba, _DEFAULT_RGBA):
        return rgba  # type: ignore[return-value]
    out = np.array(model.mat_rgba[mat], dtype=np.float64)
    tex_ids = np.atleast_1d(model.mat_texid[mat])
    tex = next((int(t) for t in tex_ids if t >= 0), -1)
    if tex >= 0:
        adr, h, w, nc = (
            int(model.tex_adr[tex]),
            int(model.tex_height[tex]),
            int(model.tex_width[tex]),
            int(model.tex_nchannel[tex]),
        )
        pixels = np.asarray(model.tex_data[adr : adr + h * w * nc]).reshape(-1, nc)[:, :3]
        out[:3] *= pixels.mean(axis=0) / 255.0
    return tuple(float(x) for x in out)  # type: ignore[return-value]


def scene_geoms(model: Any, groups: tuple[int, ...] = (1,), hide: tuple[str, ...] = ("wall",)) -> list[GeomVisual]:
    """The drawable geoms of MjModel ``model``: those in ``groups`` (all, if none is), minus names containing
    any of ``hide``, with alpha > 0."""
    ids = [g for g in range(model.ngeom) if int(model.geom_group[g]) in groups]
    if not ids:
        ids = list(range(model.ngeom))
    out = []
    for g in ids:
        name = _name(model, "geom", g)
        if any(h in name for h in hide):
            continue
        rgba = _colour(model, g)
        if rgba[3] <= 0.0:
            continue
        kind = int(model.geom_type[g])
        if kind == _MESH:
            m = int(model.geom_dataid[g])
            v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
            f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
            verts = np.asarray(model.mesh_vert[v0 : v0 + nv], dtype=np.float32)
            faces = np.asarray(model.mesh_face[f0 : f0 + nf], dtype=np.uint32)
        else:
            prim = _primitive(kind, np.asarray(model.geom_size[g], dtype=np.float64))
            if prim is None:
                continue
            verts = np.asarray(prim.vertices, dtype=np.float32)
            faces = np.asarray(prim.faces, dtype=np.uint32)
        out.append(
            GeomVisual(
                geom_id=g,
                name=name,
                body_id=int(model.geom_bodyid[g]),
                vertices=verts,
                faces=faces,
                rgba=rgba,
                pos=np.array(model.geom_pos[g], dtype=np.float64),
                quat_wxyz=np.array(model.geom_quat[g], dtype=np.float64),
            )
        )
    return out


def _rgb255(rgba: tuple[float, float, float, float]) -> tuple[int, int, int]:
    return (round(255 * rgba[0]), round(255 * rgba[1]), round(255 * rgba[2]))


class MujocoScene:
    """The geoms of a MuJoCo model in a viser scene (``server.scene``), one frame per body."""

    def __init__(self, scene: Any, model: Any, root: str = "/sim", **geom_kwargs: Any) -> None:
        self.root = root
        self.geoms = scene_geoms(model, **geom_kwargs)
        self.body_ids = sorted({g.body_id for g in self.geoms})
        self.frames: dict[int, Any] = {}
        self._last_pos = np.full((model.nbody, 3), np.nan)
        self._last_quat = np.full((model.nbody, 4), np.nan)
        for b in self.body_ids:
            self.frames[b] = scene.add_frame(f"{root}/b{b}", show_axes=False)
        for g in self.geoms:
            opacity = None if g.rgba[3] >= 1.0 else g.rgba[3]
            scene.add_mesh_simple(
                f"{root}/b{g.body_id}/g{g.geom_id}",
                vertices=g.vertices,
                faces=g.faces,
                color=_rgb255(g.rgba),
                opacity=opacity,
                position=g.pos,
                wxyz=g.quat_wxyz,
                flat_shading=False,
            )

    def set_visible(self, visible: bool) -> None:
        for frame in self.frames.values():
            frame.visible = visible

    @property
    def num_faces(self) -> int:
        return int(sum(len(g.faces) for g in self.geoms))

    def update(self, xpos: NDArray[np.floating], xquat: NDArray[np.floating], tol: float = 1e-5) -> int:
        """Move the body frames to ``xpos`` (nbody, 3) / ``xquat`` (nbody, 4 wxyz); returns how many moved."""
        moved = 0
        for b, frame in self.frames.items():
            p, q = xpos[b], xquat[b]
            if np.all(np.abs(p - self._last_pos[b]) < tol) and np.all(np.abs(q - self._last_quat[b]) < tol):
                continue
            frame.position = tuple(float(x) for x in p)
            frame.wxyz = tuple(float(x) for x in q)
            self._last_pos[b], self._last_quat[b] = p, q
            moved += 1
        return moved


def body_poses(model: Any, data: Any) -> tuple[FloatArray, FloatArray]:
    """Copies of every body's world position (nbody, 3) and wxyz quaternion (nbody, 4)."""
    return np.array(data.xpos, dtype=np.float64), np.array(data.xquat, dtype=np.float64)


class TargetGhost:
    """A translucent copy of the gripper drawn at the commanded target pose (the grip site's target)."""

    def __init__(
        self,
        scene: Any,
        model: Any,
        data: Any,
        ee_pose: NDArray[np.floating],
        body_prefix: str = "gripper0",
        name: str = "/ghost",
    ) -> None:
        self.frame = scene.add_frame(name, show_axes=True, axes_length=0.06, axes_radius=0.003)
        ee_inv = geo.pose_inverse(np.asarray(ee_pose, dtype=np.float64))
        drawn = 0
        for g in scene_geoms(model, hide=()):
            body = _name(model, "body", g.body_id)
            if not body.startswith(body_prefix):
                continue
            body_pose = np.concatenate([data.xpos[g.body_id], xyzw(data.xquat[g.body_id])])
            geom_in_body = np.concatenate([g.pos, xyzw(g.quat_wxyz)])
            rel = geo.pose_compose(ee_inv, geo.pose_compose(body_pose, geom_in_body))  # geom pose in the EE frame
            scene.add_mesh_simple(
                f"{name}/g{g.geom_id}",
                vertices=g.vertices,
                faces=g.faces,
                color=GHOST_COLOR,
                opacity=0.35,
                position=rel[:3],
                wxyz=wxyz(rel[3:]),
                cast_shadow=False,
                receive_shadow=False,
            )
            drawn += 1
        self.num_geoms = drawn

    def set_pose(self, pose: NDArray[np.floating]) -> None:
        self.frame.position = tuple(float(x) for x in pose[:3])
        self.frame.wxyz = tuple(float(x) for x in wxyz(pose[3:7]))


def _segments(points: FloatArray) -> NDArray[np.float32]:
    """Polyline (N, 3) as line segments (N-1, 2, 3); a single point becomes a zero-length segment."""
    if len(points) < 2:
        points = np.repeat(points[:1], 2, axis=0)
    return np.stack([points[:-1], points[1:]], axis=1).astype(np.float32)


def gripper_switches(grip: NDArray[np.floating], current: float) -> list[tuple[int, bool]]:
    """Steps where a gripper command sequence (T,) switches, starting from ``current``: (index, closes)."""
    closed = np.asarray(grip) >= 0.5
    prev = np.concatenate([[current >= 0.5], closed[:-1]])
    return [(int(i), bool(closed[i])) for i in np.flatnonzero(closed != prev)]


def _tube(points: FloatArray, radii: FloatArray, sides: int = 10) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """A tube mesh of varying radius around polyline (N, 3): vertices (N*sides, 3), faces (2*(N-1)*sides, 3)."""
    n = len(points)
    tang = np.gradient(points, axis=0)
    tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-9)
    ref = np.where(np.abs(tang[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(tang, ref)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-9)
    v = np.cross(tang, u)
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.cos(ang)[None, :, None] * u[:, None, :] + np.sin(ang)[None, :, None] * v[:, None, :]  # (N, S, 3)
    verts = points[:, None, :] + radii[:, None, None] * ring
    i = np.arange(n - 1)[:, None]
    j = np.arange(sides)[None, :]
    a, b = i * sides + j, i * sides + (j + 1) % sides
    c, d = a + sides, b + sides
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([b, d, c], -1).reshape(-1, 3)])
    return verts.reshape(-1, 3).astype(np.float32), faces.astype(np.uint32)


def framing(points: NDArray[np.floating], panel_share: float = 0.3) -> tuple[FloatArray, FloatArray]:
    """Initial camera (position, look_at) that shows every point of a scene (N, 3): the robot's hand and the
    task's objects. Seen from the front right and above, as the stack table is; far enough for the scene's
    extent; and aimed ``panel_share`` of the view to the right of the scene's centre, so that the scene sits
    clear of the control panel, which covers the right of the page."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo + hi) / 2
    direction = np.array([0.62, -0.66, 0.34])
    direction /= np.linalg.norm(direction)
    distance = max(1.0, 1.6 * float(np.linalg.norm(hi - lo)))
    right = np.cross(-direction, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    look_at = centre + right * panel_share * 0.5 * distance
    return look_at + direction * distance, look_at


class ForecastOverlay:
    """The executed path (yellow), the forecast (blue) with its gripper close/open marks and spread tube."""

    def __init__(self, scene: Any, root: str = "/paths", thickness_px: float = 5.0) -> None:
        self.scene = scene
        self.root = root
        self.thickness_px = thickness_px
        self.past: Any = None
        self.future: Any = None
        self._marks: list[Any] = []
        self._tube: Any = None
        self._forecast_key: tuple[int, float, bool] | None = None

    def _line(self, handle: Any, name: str, points: FloatArray, color: tuple[int, int, int]) -> Any:
        seg = _segments(points)
        if handle is not None and handle.points.shape == seg.shape:
            handle.points = seg
            return handle
        if handle is not None:
            handle.remove()
        colors = np.broadcast_to(np.array(color, dtype=np.uint8), seg.shape).copy()
        return self.scene.add_line_segments(
            f"{self.root}/{name}", seg, colors, thickness=self.thickness_px, thickness_units="screen"
        )

    def set_past(self, points: FloatArray) -> None:
        """Draw the executed path. It is kept at a fixed number of segments (padded with zero-length ones at
        its end, doubled when outgrown), so a new episode's short path updates the same line in place: removing
        the old line and adding a new one under the same name left the last episode's path on screen."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(points) == 0:
            return
        capacity = max(64, len(self.past.points) + 1 if self.past is not None else 0)
        while capacity < len(points):
            capacity *= 2
        padded = np.concatenate([points, np.repeat(points[-1:], capacity - len(points), axis=0)])
        self.past = self._line(self.past, "executed", padded, EXECUTED_COLOR)

    def set_forecast(
        self,
        points: FloatArray | None,
        grip: FloatArray | None,
        current_grip: float,
        spread: FloatArray | None = None,
        alert: bool = False,
    ) -> None:
        """Draw the forecast path; ``None`` hides it (no forecast, e.g. the scripted stand-in or human mode).

        ``spread`` (T_f,) m is drawn as a tube of that radius; ``alert`` colours it (the robot asks for help).
        """
        if points is None or len(points) == 0:
            self.clear_forecast()
            return
        key = (len(points), float(np.sum(points)), alert)
        if key == self._forecast_key:
            return
        self._forecast_key = key
        self.future = self._line(self.future, "forecast", points, FORECAST_COLOR)
        self.future.visible = True
        for m in self._marks:
            m.remove()
        self._marks = []
        for k, (i, closes) in enumerate(gripper_switches(grip if grip is not None else np.zeros(0), current_grip)):
            color = CLOSE_COLOR if closes else OPEN_COLOR
            self._marks.append(
                self.scene.add_icosphere(f"{self.root}/marks/m{k}", radius=0.012, color=color, position=points[i])
            )
            self._marks.append(
                self.scene.add_label(
                    f"{self.root}/marks/l{k}",
                    "close" if closes else "open",
                    position=points[i] + np.array([0.0, 0.0, 0.025]),
                    font_screen_scale=0.8,
                )
            )
        if self._tube is not None:
            self._tube.remove()
            self._tube = None
        if spread is not None and len(spread) == len(points) and len(points) >= 2:
            verts, faces = _tube(points, np.clip(np.asarray(spread, dtype=np.float64), 0.002, 0.2))
            self._tube = self.scene.add_mesh_simple(
                f"{self.root}/spread",
                verts,
                faces,
                color=ALERT_COLOR if alert else FORECAST_COLOR,
                opacity=0.45 if alert else 0.18,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )

    def set_visible(self, visible: bool) -> None:
        """Show or hide both paths and the marks (e.g. to compare screenshots)."""
        for h in [self.past, self.future, self._tube, *self._marks]:
            if h is not None:
                h.visible = visible

    def clear_forecast(self) -> None:
        self._forecast_key = None
        if self.future is not None:
            self.future.visible = False
        for m in self._marks:
            m.remove()
        self._marks = []
        if self._tube is not None:
            self._tube.remove()
            self._tube = None
