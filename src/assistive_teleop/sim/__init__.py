"""Simulated tasks on robosuite: ``make_task(name, seed, robot=...)`` and the task registry."""

from __future__ import annotations

from assistive_teleop.errors import TaskError
from assistive_teleop.sim.base import CONTROL_FREQ, Task

__all__ = ["CONTROL_FREQ", "TASK_NAMES", "Task", "describe_tasks", "make_task", "task_class"]


def _registry() -> dict[str, type[Task]]:
    # Imported here so that `import assistive_teleop.sim` stays cheap (robosuite loads on first use).
    from assistive_teleop.sim.bowl_in_drawer import BowlInDrawerTask
    from assistive_teleop.sim.drawer_open import DrawerOpenTask
    from assistive_teleop.sim.drinking import DrinkingTask
    from assistive_teleop.sim.itch_scratch import ItchScratchTask
    from assistive_teleop.sim.kit_hexagon import KitHexagonTask
    from assistive_teleop.sim.nut_round import NutRoundTask
    from assistive_teleop.sim.pick_place import PickPlaceTask
    from assistive_teleop.sim.stack import StackTask

    return {
        cls.spec.name: cls
        for cls in (
            PickPlaceTask,
            StackTask,
            NutRoundTask,
            KitHexagonTask,
            DrawerOpenTask,
            BowlInDrawerTask,
            ItchScratchTask,
            DrinkingTask,
        )
    }


TASK_NAMES: tuple[str, ...] = (
    "pick_place",
    "stack",
    "nut_round",
    "kit_hexagon",
    "drawer_open",
    "bowl_in_drawer",
    "itch_scratch",
    "drinking",
)


def task_class(name: str) -> type[Task]:
    reg = _registry()
    if name not in reg:
        raise TaskError(f"unknown task {name!r}; known tasks: {', '.join(sorted(reg))}")
    return reg[name]


def make_task(name: str, seed: int, robot: str = "Panda") -> Task:
    """Build task ``name`` with the scene of ``seed`` laid out, for ``robot``."""
    cls = task_class(name)
    if robot not in cls.robots_supported:
        raise TaskError(f"task {name!r} supports robots {cls.robots_supported}, not {robot!r}")
    return cls(seed=seed, robot=robot)


def describe_tasks() -> str:
    """A table of every task: entities, randomisation, horizon and default fine-tuning demonstrations."""
    lines = [
        "task | robots | entities | randomisation | horizon (steps) | fine-tune demos",
        "--- | --- | --- | --- | --- | ---",
    ]
    for cls in _registry().values():
        s = cls.spec
        lines.append(
            f"{s.name} | {', '.join(cls.robots_supported)} | {', '.join(s.entities)} | {s.randomisation} | "
            f"{s.horizon} | {s.finetune_demos}"
        )
    return "\n".join(lines)
