"""Task A, block stacking: the blue block onto the orange block (robosuite Stack, paper randomisation)."""

from __future__ import annotations

from typing import Any

import numpy as np

from assistive_teleop import spec
from assistive_teleop.sim.base import FloatArray, Task

__all__ = ["StackTask"]

BLUE_HALF = 0.02  # cube half sizes (m): the picked block is 4 cm, the base block 5 cm
ORANGE_HALF = 0.025


def _make_stack_env(kwargs: dict[str, Any]) -> Any:
    from robosuite.environments.manipulation.stack import Stack
    from robosuite.models.objects import BoxObject
    from robosuite.utils.placement_samplers import SequentialCompositeSampler, UniformRandomSampler

    class _Stack(Stack):
        """robosuite Stack with the paper's colours and randomisation."""

        def _load_model(self) -> None:
            super()._load_model()
            # Recolour: blue picked block (cubeA), orange base block (cubeB). Replace the objects and sampler.
            self.cubeA = BoxObject(name="cubeA", size=[BLUE_HALF] * 3, rgba=[0.15, 0.35, 0.95, 1.0])
            self.cubeB = BoxObject(name="cubeB", size=[ORANGE_HALF] * 3, rgba=[1.0, 0.55, 0.1, 1.0])
            sampler = SequentialCompositeSampler(name="ObjectSampler")
            # Blue: +-5 cm planar, +-45 deg yaw about a nominal spot; orange: +-5 cm planar, fixed yaw.
            sampler.append_sampler(
                UniformRandomSampler(
                    name="BlueSampler",
                    mujoco_objects=self.cubeA,
                    x_range=[-0.05, 0.05],
                    y_range=[-0.15, -0.05],
                    rotation=(-np.pi / 4, np.pi / 4),
                    ensure_object_boundary_in_range=False,
                    ensure_valid_placement=True,
                    reference_pos=self.table_offset,
                    z_offset=0.01,
                    rng=self.rng,
                )
            )
            sampler.append_sampler(
                UniformRandomSampler(
                    name="OrangeSampler",
                    mujoco_objects=self.cubeB,
                    x_range=[-0.05, 0.05],
                    y_range=[0.05, 0.15],
                    rotation=0.0,
                    ensure_object_boundary_in_range=False,
                    ensure_valid_placement=True,
                    reference_pos=self.table_offset,
                    z_offset=0.01,
                    rng=self.rng,
                )
            )
            self.placement_initializer = sampler
            from robosuite.models.tasks import ManipulationTask

            self.model = ManipulationTask(
                mujoco_arena=self.model.mujoco_arena,  # type: ignore[has-type]
                mujoco_robots=[robot.robot_model for robot in self.robots],
                mujoco_objects=[self.cubeA, self.cubeB],
            )

    return _Stack(**kwargs)


class StackTask(Task):
    spec = spec.TaskSpec(
        name="stack",
        description="A. Block stacking: put the blue block on the orange block",
        entities=("blue_block", "orange_block"),
        entity_extents=((2 * BLUE_HALF,) * 3, (2 * ORANGE_HALF,) * 3),
        horizon=400,
        randomisation="blue block +-5 cm planar and +-45 deg yaw; orange block +-5 cm planar",
        finetune_demos=35,
    )

    def _build_env(self, robot: str, seed: int) -> Any:
        return _make_stack_env(self._env_kwargs(robot, seed))

    def entity_poses(self) -> FloatArray:
        return np.stack([self.body_pose(self.env.cubeA_body_id), self.body_pose(self.env.cubeB_body_id)])

    def success(self) -> bool:
        return bool(self.env._check_success())
