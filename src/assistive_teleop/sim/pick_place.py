"""Task P, pick-and-place: one RoboTurk object (milk, bread, cereal or can) into its bin compartment.

robosuite PickPlace in single-object mode; the object is drawn from the seed. The pretraining corpus is
collected with Sawyer, the tasks with Panda, so both robots are supported.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.errors import SimulationError
from assistive_teleop.sim.base import FloatArray, Task

__all__ = ["BIN_DEPTH", "OBJECT_EXTENTS", "OBJECT_NAMES", "PickPlaceTask"]

# robosuite's object order (PickPlace.object_to_id); the target compartment index equals the object index.
OBJECT_NAMES = ("Milk", "Bread", "Cereal", "Can")
# Collision-geometry boxes (full side lengths, m) in each object's body frame, measured from the meshes.
OBJECT_EXTENTS: dict[str, tuple[float, float, float]] = {
    "Milk": (0.04, 0.04, 0.144),
    "Bread": (0.048, 0.04, 0.048),
    "Cereal": (0.10, 0.03, 0.15),
    "Can": (0.05, 0.05, 0.08),
}
BIN_DEPTH = 0.1  # m: robosuite counts an object as in its compartment up to 10 cm above the bin floor


def _make_pick_place_env(kwargs: dict[str, Any]) -> Any:
    from robosuite.environments.manipulation.pick_place import PickPlace

    class _PickPlace(PickPlace):
        """PickPlace whose single object is drawn from ``env.rng`` in a fixed order.

        robosuite's ``single_object_mode=1`` draws with ``rng.choice(list(a_set))``, and a set of strings
        iterates in an order that changes with PYTHONHASHSEED: the same seed would give a different object
        in another process. Mode 2 with the object index drawn here keeps the scene a function of the seed.
        """

        def _load_model(self) -> None:
            super()._load_model()
            # robosuite's Sawyer: the collision geom of link 0 touches the arm base's in every pose, which blocks
            # joint 0 (its torque saturates and the hand stops centimetres off target). Not parent and child in
            # the MJCF, so MuJoCo does not filter the pair itself.
            import xml.etree.ElementTree as ET

            bodies = {b.get("name") for b in self.model.worldbody.iter("body")}
            pair = ("robot0_right_arm_base_link", "robot0_right_l0")
            if set(pair) <= bodies:
                self.model.contact.append(ET.Element("exclude", body1=pair[0], body2=pair[1]))

        def _reset_internal(self) -> None:
            self.object_id = int(self.rng.integers(len(OBJECT_NAMES)))
            super()._reset_internal()

    return _PickPlace(single_object_mode=2, object_type="milk", **kwargs)


class PickPlaceTask(Task):
    spec = spec.TaskSpec(
        name="pick_place",
        description="P. Pick-and-place: put the object (milk, bread, cereal or can) into its bin compartment",
        entities=("object", "target_bin"),
        # One box per slot for every scene: the object slot gets the largest object's (cereal), so the corner
        # loss sees the yaw that matters for its grasp; the bin's is its compartment up to robosuite's 10 cm.
        entity_extents=(OBJECT_EXTENTS["Cereal"], (0.195, 0.245, BIN_DEPTH)),
        horizon=800,  # 40 s; the pretraining corpus needs episodes < 900 steps
        randomisation="robosuite's own: one of four objects, anywhere in the left bin, any yaw",
        finetune_demos=0,
    )
    robots_supported = ("Panda", "Sawyer")

    def _build_env(self, robot: str, seed: int) -> Any:
        return _make_pick_place_env(self._env_kwargs(robot, seed))

    @property
    def object_name(self) -> str:
        """The object of this episode's scene (``Milk``, ``Bread``, ``Cereal`` or ``Can``)."""
        return OBJECT_NAMES[self.env.object_id]

    def object_pose(self) -> FloatArray:
        data = self.env.sim.data
        bid = self.env.obj_body_id[self.object_name]
        q = geo.quat_canonical(np.roll(np.array(data.body_xquat[bid]), -1))
        return np.concatenate([np.array(data.body_xpos[bid]), q])

    def bin_pose(self) -> FloatArray:
        """Centre of the object's target compartment, halfway up robosuite's success height, world-aligned."""
        centre = np.array(self.env.target_bin_placements[self.env.object_id], dtype=np.float64)
        centre[2] += BIN_DEPTH / 2
        return np.concatenate([centre, [0.0, 0.0, 0.0, 1.0]])

    def set_sim_state(self, state: NDArray[np.floating]) -> FloatArray:
        """Restore a flattened simulator state; the episode's object is the one robosuite did not clear away.

        Which object an episode uses is environment state outside the simulator's (robosuite moves the
        other three to x = y = z = 10), so it is recovered from the restored positions.
        """
        self.env.sim.set_state_from_flattened(np.asarray(state, dtype=np.float64))
        self.env.sim.forward()
        data = self.env.sim.data
        in_scene = [i for i, n in enumerate(OBJECT_NAMES) if data.body_xpos[self.env.obj_body_id[n]][2] < 5.0]
        if len(in_scene) != 1:
            raise SimulationError(
                f"pick_place: the restored state has {len(in_scene)} objects in the scene, expected 1; "
                "is it a state of this task (single-object PickPlace)?"
            )
        self.env.object_id = in_scene[0]
        self.env.obj_to_use = OBJECT_NAMES[in_scene[0]]
        return super().set_sim_state(state)

    def entity_poses(self) -> FloatArray:
        return np.stack([self.object_pose(), self.bin_pose()])

    def success(self) -> bool:
        return bool(self.env._check_success())
