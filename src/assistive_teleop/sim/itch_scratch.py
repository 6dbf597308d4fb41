"""Task F, itch scratching: grasp the scratch tool and hold its tip on the itch of a figure lying on a bed.

The figure (sim/humanoid.py) lies on its back on a mattress on the table, head towards +y; the tool (a box
handle with a ball head) lies on the bare table between the robot and the bed. One of 19 itch locations is
active per scene: location ``seed % 19`` (so 57 consecutive seeds give every location exactly 3 times), shown
as a small red marker. Success: the tool head touches the body, with its centre within ``SUCCESS_RADIUS``
of the itch, continuously for ``DWELL_S``.

The dwell is per-step state: ``step()`` counts the consecutive control steps that meet the condition.
It is not part of the flattened simulator state; ``set_sim_state`` and ``reset`` restart it at zero (use
``condition_met()`` for the instantaneous test).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import spec
from assistive_teleop.sim.base import CONTROL_FREQ, FloatArray, Task
from assistive_teleop.sim.humanoid import Figure, HumanoidScene, Placement, lying_supine, make_scene_env

__all__ = [
    "DWELL_S",
    "ITCH_LOCATIONS",
    "SUCCESS_RADIUS",
    "TOOL_HEAD_RADIUS",
    "TOOL_TIP",
    "ItchScratchTask",
    "itch_index",
]

FIGURE: Figure = lying_supine()
ITCH_LOCATIONS: tuple[str, ...] = tuple(p.name for p in FIGURE.points)  # 19, "left_sole" among them
FIGURE_NAME = "patient"

TOOL_HANDLE_HALF = (0.11, 0.014, 0.014)  # box half sizes (m); the handle lies along the tool's x axis
TOOL_HANDLE_X = -0.015  # handle centre on the tool's x axis
TOOL_HEAD_RADIUS = 0.018
TOOL_TIP = np.array([0.11, 0.0, 0.0])  # head centre in the tool frame: the "tip" the task tracks
SUCCESS_RADIUS = 0.035  # m between the head centre and the itch (the head touches at ~TOOL_HEAD_RADIUS)
DWELL_S = 0.5

TABLE = (0.8, 1.6, 0.05)
TABLE_HEIGHT = 0.75
MATTRESS_TOP = 0.79  # world z of the mattress surface
TRAY_TOP = 0.84


def itch_index(seed: int) -> int:
    """The itch location of ``seed``: ``seed % 19``, so 3 demos per location follow from 57 consecutive seeds."""
    return int(seed) % len(ITCH_LOCATIONS)


def _tool() -> Any:
    from robosuite.models.objects import CompositeObject

    hx, hy, hz = TOOL_HANDLE_HALF
    r = TOOL_HEAD_RADIUS
    return CompositeObject(
        name="scratch_tool",
        total_size=[0.128, r, r],
        geom_types=["box", "sphere"],
        geom_sizes=[[hx, hy, hz], [r]],
        geom_locations=[[TOOL_HANDLE_X, 0.0, hz - r], [float(TOOL_TIP[0]), 0.0, float(TOOL_TIP[2])]],
        geom_names=["handle", "head"],
        geom_rgbas=[[0.55, 0.35, 0.2, 1.0], [0.95, 0.85, 0.3, 1.0]],
        # Torsional friction (condim 4) on the handle: the fingers hold the tool against turning about
        # their closing axis when the hand tilts it or the head presses on the skin.
        geom_frictions=[[1.2, 0.05, 0.0001], [0.8, 0.005, 0.0001]],
        geom_condims=[4, 3],
        density=700.0,
        locations_relative_to_center=True,
    )


def _fixtures() -> tuple[str, ...]:
    mattress = (
        '<body name="bed_mattress" pos="-0.045 0.1 0.77">'
        '<geom name="bed_mattress_collision" type="box" size="0.225 0.72 0.02" group="0" rgba="0.85 0.9 0.95 1"/>'
        '<geom name="bed_mattress_visual" type="box" size="0.225 0.72 0.02" group="1" rgba="0.85 0.9 0.95 1" '
        'contype="0" conaffinity="0"/>'
        "</body>"
    )
    # The tool lies on a low tray beside the bed: straight off the table it would be too low this close to
    # the robot's base for the Panda to reach.
    tray = (
        f'<body name="tool_tray" pos="-0.315 -0.1 {TRAY_TOP - 0.045}">'
        '<geom name="tool_tray_collision" type="box" size="0.035 0.17 0.045" group="0" rgba="0.45 0.3 0.2 1"/>'
        '<geom name="tool_tray_visual" type="box" size="0.035 0.17 0.045" group="1" rgba="0.45 0.3 0.2 1" '
        'contype="0" conaffinity="0"/>'
        "</body>"
    )
    return (mattress, tray)


SCENE = HumanoidScene(
    table_full_size=TABLE,
    figure=FIGURE,
    figure_name=FIGURE_NAME,
    figure_pos=(-0.04, 0.13, MATTRESS_TOP),
    figure_offset=(0.05, 0.05),
    # Tool along world y (head towards +y), +-5 cm along y.
    placement=Placement(
        x_range=(-0.315, -0.315),
        y_range=(-0.15, -0.05),
        yaw_range=(np.pi / 2, np.pi / 2),
        surface_z=TRAY_TOP,
    ),
    fixtures=_fixtures(),
    table_height=TABLE_HEIGHT,
)


class ItchScratchTask(Task):
    spec = spec.TaskSpec(
        name="itch_scratch",
        description="F. Itch scratching: pick up the scratch tool and hold its tip on the itch of a lying person",
        entities=("scratch_tool_tip", "itch_location"),
        entity_extents=((0.05, 0.03, 0.03), (0.04, 0.04, 0.02)),
        horizon=600,
        randomisation=(
            "tool +-5 cm along y; figure +-5 cm planar; itch location = seed % 19 (19 locations, 3 demos each "
            "from 57 consecutive seeds)"
        ),
        finetune_demos=57,
        extra={"dwell_s": str(DWELL_S), "itch_locations": ",".join(ITCH_LOCATIONS)},
    )

    def __init__(self, seed: int, robot: str = "Panda") -> None:
        self._dwell_steps = 0
        super().__init__(seed, robot)
        self._on_reset()

    def _build_env(self, robot: str, seed: int) -> Any:
        return make_scene_env(self._env_kwargs(robot, seed), SCENE, _tool)

    # ---- scene ----------------------------------------------------------------------------------------------

    @property
    def itch(self) -> str:
        """Name of this scene's itch location."""
        return ITCH_LOCATIONS[itch_index(self.seed)]

    @property
    def itch_part(self) -> str:
        return FIGURE.point(self.itch).part

    def _on_reset(self) -> None:
        m = self.env.sim.model
        self._site_ids = [m.site_name2id(f"{FIGURE_NAME}_{n}") for n in ITCH_LOCATIONS]
        for i, sid in enumerate(self._site_ids):  # the marker: only the active itch is visible
            m.site_rgba[sid, 3] = 1.0 if i == itch_index(self.seed) else 0.0
        self._itch_site = self._site_ids[itch_index(self.seed)]
        self._head_geom = m.geom_name2id("scratch_tool_head")
        self._figure_geoms = set(self.env.figure_geom_ids.values())
        self._dwell_steps = 0

    def tool_pose(self) -> FloatArray:
        """World pose (7,) of the tool body."""
        return self.body_pose(self.env.object_body_id)

    def tool_tip(self) -> FloatArray:
        """World position (3,) of the tool head's centre."""
        return self.body_point(self.env.object_body_id, TOOL_TIP)

    def itch_pose(self) -> FloatArray:
        """World pose (7,) of the itch site (z axis along the skin's outward normal)."""
        return self.site_pose(self._itch_site)

    def goal_markers(self) -> dict[str, FloatArray]:
        """The itch: a site on the skin, drawn by MuJoCo's renderer but by no geom."""
        return {"itch": self.itch_pose()[:3]}

    def entity_poses(self) -> FloatArray:
        tool = self.tool_pose()
        return np.stack([np.concatenate([self.tool_tip(), tool[3:]]), self.itch_pose()])

    # ---- success ----------------------------------------------------------------------------------------------

    def head_touches_body(self) -> bool:
        """Whether the tool's head is in contact with the figure (any part: near a joint, such as the
        shoulder under the chest, the skin around the itch belongs to more than one capsule)."""
        data = self.env.sim.data
        for i in range(data.ncon):
            pair = (int(data.contact[i].geom1), int(data.contact[i].geom2))
            if self._head_geom in pair and (pair[0] in self._figure_geoms or pair[1] in self._figure_geoms):
                return True
        return False

    def condition_met(self) -> bool:
        """The instantaneous success condition: the head touches the body with its centre near the itch."""
        near = float(np.linalg.norm(self.tool_tip() - self.itch_pose()[:3])) < SUCCESS_RADIUS
        return near and self.head_touches_body()

    def step(self, action: NDArray[np.floating]) -> FloatArray:
        state = super().step(action)
        self._dwell_steps = self._dwell_steps + 1 if self.condition_met() else 0
        return state

    def set_sim_state(self, state: NDArray[np.floating]) -> FloatArray:
        self._dwell_steps = 0
        return super().set_sim_state(state)

    @property
    def dwell_s(self) -> float:
        """Seconds the success condition has held without a break."""
        return self._dwell_steps / CONTROL_FREQ

    def success(self) -> bool:
        return self.dwell_s >= DWELL_S - 1e-9
