"""Scripted experts per task: the manual tele-op baseline and the simulated operator's hands."""

from __future__ import annotations

from assistive_teleop.errors import TaskError
from assistive_teleop.experts.base import ScriptedExpert
from assistive_teleop.experts.rollout import EpisodeRecorder, run_expert_episode

__all__ = ["EpisodeRecorder", "ScriptedExpert", "make_expert", "run_expert_episode"]


def _registry() -> dict[str, type[ScriptedExpert]]:
    from assistive_teleop.experts.bowl_in_drawer import BowlInDrawerExpert
    from assistive_teleop.experts.drawer_open import DrawerOpenExpert
    from assistive_teleop.experts.drinking import DrinkingExpert
    from assistive_teleop.experts.itch_scratch import ItchScratchExpert
    from assistive_teleop.experts.kit_hexagon import KitHexagonExpert
    from assistive_teleop.experts.nut_round import NutRoundExpert
    from assistive_teleop.experts.pick_place import PickPlaceExpert
    from assistive_teleop.experts.stack import StackExpert

    return {
        "pick_place": PickPlaceExpert,
        "stack": StackExpert,
        "nut_round": NutRoundExpert,
        "kit_hexagon": KitHexagonExpert,
        "drawer_open": DrawerOpenExpert,
        "bowl_in_drawer": BowlInDrawerExpert,
        "itch_scratch": ItchScratchExpert,
        "drinking": DrinkingExpert,
    }


def make_expert(task_name: str, seed: int, slips: float = 0.0) -> ScriptedExpert:
    """The scripted expert of ``task_name`` with the human-like style drawn from ``seed``; ``slips`` (m) makes
    its hand slip off its path now and then and correct (recovery data, ``ScriptedExpert``)."""
    reg = _registry()
    if task_name not in reg:
        raise TaskError(f"no scripted expert for task {task_name!r}; experts exist for {', '.join(sorted(reg))}")
    return reg[task_name](rng=seed, slips=slips)
