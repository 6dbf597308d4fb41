"""Task G, drinking: bring the mug's straw to the mouth of a person seated in a wheelchair beside the table.

The person (sim/humanoid.py) sits in a wheelchair at the table's +y edge, facing the table (-y), knees under
it. The mug stands on the table with a straw leaning out of it towards the mug's local +x. Success: the
straw's tip within ``SUCCESS_RADIUS`` of the mouth with the mug upright (tilt under ``MAX_TILT``),
continuously for ``DWELL_S``.

The dwell is per-step state: ``step()`` counts the consecutive control steps that meet the condition.
It is not part of the flattened simulator state; ``set_sim_state`` and ``reset`` restart it at zero (use
``condition_met()`` for the instantaneous test).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.sim.base import CONTROL_FREQ, FloatArray, Task
from assistive_teleop.sim.humanoid import Figure, HumanoidScene, Placement, make_scene_env, seated_in_wheelchair

__all__ = ["DWELL_S", "MAX_TILT", "MUG_HALF_HEIGHT", "MUG_RADIUS", "STRAW_TIP", "SUCCESS_RADIUS", "DrinkingTask"]

FIGURE: Figure = seated_in_wheelchair(scale=0.95)
FIGURE_NAME = "person"

MUG_RADIUS = 0.032
MUG_HALF_HEIGHT = 0.045
STRAW_RADIUS = 0.004
STRAW_TILT = np.radians(30.0)  # from vertical, towards the mug's local +x
STRAW_BASE = np.array([-0.02, 0.0, -0.01])  # inside the mug, in the mug frame (origin at the mug's centre)
STRAW_LENGTH = 0.16
_STRAW_DIR = np.array([np.sin(STRAW_TILT), 0.0, np.cos(STRAW_TILT)])
STRAW_TIP = STRAW_BASE + (STRAW_LENGTH + STRAW_RADIUS) * _STRAW_DIR  # the tip's end, in the mug frame
SUCCESS_RADIUS = 0.025
MAX_TILT = np.radians(20.0)
DWELL_S = 1.0


def _mug() -> Any:
    from robosuite.models.objects import CompositeObject

    centre = STRAW_BASE + 0.5 * STRAW_LENGTH * _STRAW_DIR
    straw_quat = [np.cos(STRAW_TILT / 2), 0.0, np.sin(STRAW_TILT / 2), 0.0]  # wxyz: capsule z axis tilted about y
    return CompositeObject(
        name="mug",
        total_size=[MUG_RADIUS, MUG_RADIUS, MUG_HALF_HEIGHT],
        geom_types=["cylinder", "capsule"],
        geom_sizes=[[MUG_RADIUS, MUG_HALF_HEIGHT], [STRAW_RADIUS, STRAW_LENGTH / 2]],
        geom_locations=[[0.0, 0.0, 0.0], list(map(float, centre))],
        geom_quats=[[1.0, 0.0, 0.0, 0.0], straw_quat],
        geom_names=["body", "straw"],
        geom_rgbas=[[0.2, 0.55, 0.35, 1.0], [0.95, 0.95, 0.95, 1.0]],
        geom_frictions=[[1.2, 0.005, 0.0001], [0.5, 0.005, 0.0001]],
        density=300.0,
        locations_relative_to_center=True,
    )


SCENE = HumanoidScene(
    table_full_size=(0.8, 0.8, 0.05),
    figure=FIGURE,
    figure_name=FIGURE_NAME,
    figure_pos=(0.0, 0.6, 0.0),
    figure_offset=(0.075, 0.075),
    # Mug +-5 cm along x, straw leaning towards the person (+y) +-30 deg.
    placement=Placement(x_range=(0.0, 0.1), y_range=(0.1, 0.1), yaw_range=(np.pi / 3, 2 * np.pi / 3)),
)


class DrinkingTask(Task):
    spec = spec.TaskSpec(
        name="drinking",
        description="G. Drinking: hold the mug's straw at the mouth of a person seated in a wheelchair",
        entities=("straw_tip", "mouth"),
        entity_extents=((0.065, 0.065, 0.14), (0.04, 0.03, 0.03)),
        horizon=600,
        randomisation="mug +-5 cm along x and +-30 deg yaw; person and wheelchair +-7.5 cm planar",
        finetune_demos=35,
        extra={"dwell_s": str(DWELL_S)},
    )

    def __init__(self, seed: int, robot: str = "Panda") -> None:
        self._dwell_steps = 0
        super().__init__(seed, robot)
        self._on_reset()

    def _build_env(self, robot: str, seed: int) -> Any:
        return make_scene_env(self._env_kwargs(robot, seed), SCENE, _mug)

    def _on_reset(self) -> None:
        self._mouth_site = self.env.sim.model.site_name2id(f"{FIGURE_NAME}_mouth")
        self._dwell_steps = 0

    def mug_pose(self) -> FloatArray:
        """World pose (7,) of the mug body (origin at the centre of its cylinder)."""
        return self.body_pose(self.env.object_body_id)

    def straw_tip(self) -> FloatArray:
        """World position (3,) of the straw's tip."""
        return self.body_point(self.env.object_body_id, STRAW_TIP)

    def mouth_pose(self) -> FloatArray:
        """World pose (7,) of the mouth site (z axis pointing out of the face, forwards and down)."""
        return self.site_pose(self._mouth_site)

    def entity_poses(self) -> FloatArray:
        return np.stack([np.concatenate([self.straw_tip(), self.mug_pose()[3:]]), self.mouth_pose()])

    def mug_tilt(self) -> float:
        """Angle (rad) between the mug's axis and world up."""
        up = geo.quat_rotate(self.mug_pose()[3:], np.array([0.0, 0.0, 1.0]))
        return float(np.arccos(np.clip(up[2], -1.0, 1.0)))

    def condition_met(self) -> bool:
        """The instantaneous success condition: straw tip at the mouth, mug upright."""
        near = float(np.linalg.norm(self.straw_tip() - self.mouth_pose()[:3])) < SUCCESS_RADIUS
        return near and self.mug_tilt() < MAX_TILT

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
