"""Scripted experts: progress, mid-episode take-over (P, B, A, C), full episodes, human-like variety."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from assistive_teleop import spec
from assistive_teleop.data.episode import crop_before_takeover
from assistive_teleop.data.windows import StepWeights, step_weights
from assistive_teleop.errors import ConfigError
from assistive_teleop.experts import ScriptedExpert, run_expert_episode
from assistive_teleop.experts.nut_round import NutRoundExpert
from assistive_teleop.experts.pick_place import PickPlaceExpert
from assistive_teleop.experts.stack import StackExpert
from assistive_teleop.sim.nut_round import NutRoundTask
from assistive_teleop.sim.pick_place import PickPlaceTask
from assistive_teleop.sim.stack import BLUE_HALF, ORANGE_HALF, StackTask
from conftest import recorded_state

CASES = [("pick_place", "Panda"), ("pick_place", "Sawyer"), ("nut_round", "Panda")]


def _make(name: str, robot: str) -> tuple[PickPlaceTask | NutRoundTask, type[ScriptedExpert]]:
    if name == "pick_place":
        return PickPlaceTask(seed=0, robot=robot), PickPlaceExpert
    return NutRoundTask(seed=0, robot=robot), NutRoundExpert


def _grasp_point(task: PickPlaceTask | NutRoundTask) -> np.ndarray:
    return task.object_pose()[:3] if isinstance(task, PickPlaceTask) else task.handle_pose()[:3]


@pytest.fixture(scope="module", params=CASES, ids=[f"{t}-{r}" for t, r in CASES])
def case(request: pytest.FixtureRequest) -> Iterator[tuple[PickPlaceTask | NutRoundTask, type[ScriptedExpert]]]:
    task, expert = _make(*request.param)
    yield task, expert
    task.close()


def _run_until(task, expert: ScriptedExpert, phase: str, max_steps: int) -> int:  # type: ignore[no-untyped-def]
    for i in range(max_steps):
        if expert.phase == phase:
            return i
        task.step(expert.act(task))
    raise AssertionError(f"expert never reached phase {phase!r} in {max_steps} steps (at {expert.phase!r})")


def _run_to_success(task, expert: ScriptedExpert, max_steps: int) -> None:  # type: ignore[no-untyped-def]
    for _ in range(max_steps):
        task.step(expert.act(task))
        if task.success():
            return
    raise AssertionError(f"the task was not solved in {max_steps} steps (expert at {expert.phase!r})")


def _keeps_holding(task, expert: ScriptedExpert, steps: int) -> None:  # type: ignore[no-untyped-def]
    """A fresh expert taking over an object held in the hand starts by lifting it and keeps the gripper closed."""
    expert.reset(task)
    assert expert.segments[0].name == "lift"
    for _ in range(steps):
        action = expert.act(task)
        assert action[7] == 1.0  # never opens while carrying
        task.step(action)


def test_expert_reaches_and_grasps(case) -> None:  # type: ignore[no-untyped-def]
    task, cls = case
    task.reset(21)
    expert = cls(rng=21)
    expert.reset(task)
    start = np.linalg.norm(task.ee_pose()[:3] - _grasp_point(task))
    _run_until(task, expert, "lift", 400)
    assert np.linalg.norm(task.ee_pose()[:3] - _grasp_point(task)) < min(0.05, start / 2)
    assert task.gripper_state() > 0.3  # the fingers closed on the object, not on air (that reads ~1)
    assert task.gripper_state() < 0.97


@pytest.mark.slow
def test_take_over_mid_episode_plans_only_the_rest_and_succeeds(case) -> None:  # type: ignore[no-untyped-def]
    task, cls = case
    task.reset(22)
    first = cls(rng=22)
    first.reset(task)
    _run_until(task, first, "carry", 500)  # grasped and lifting
    second = cls(rng=99)  # another 'person' takes over from here
    second.reset(task)
    assert second.segments[0].name == "lift"  # already grasped: no approach, no re-grasp
    _run_to_success(task, second, 600)


@pytest.mark.slow
def test_full_episode_succeeds(case) -> None:  # type: ignore[no-untyped-def]
    task, cls = case
    ep = run_expert_episode(task, cls(rng=23), 23)
    assert ep.success
    assert len(ep) < 900  # the pretraining corpus needs episodes under 900 steps
    assert ep.attrs["success_step"] > 0


def test_style_and_plan_vary_with_the_seed() -> None:
    task = PickPlaceTask(seed=0)
    try:
        task.reset(5)
        a, b = PickPlaceExpert(rng=1), PickPlaceExpert(rng=2)
        a.reset(task)
        b.reset(task)
        assert a.style.tempo != b.style.tempo
        assert [s.speed for s in a.segments] != [s.speed for s in b.segments]
        c = PickPlaceExpert(rng=1)
        c.reset(task)
        assert [s.speed for s in c.segments] == [s.speed for s in a.segments]  # same seed, same person
    finally:
        task.close()


def test_slips_push_the_hand_off_its_path_and_the_expert_corrects_and_succeeds() -> None:
    task = PickPlaceTask(seed=0)
    try:
        plain = run_expert_episode(task, PickPlaceExpert(rng=23), 23)
        slipping = PickPlaceExpert(rng=23, slips=0.04)
        assert slipping.style == PickPlaceExpert(rng=23).style  # the same person, whose hand slips
        slipped = run_expert_episode(task, slipping, 23)
        assert plain.success and slipped.success
        # How far each commanded position of the slipped episode is from the plain episode's path.
        path, cmds = plain.action_vec[:, :3], slipped.action_vec[:, :3]
        off_path = np.min(np.linalg.norm(cmds[:, None, :] - path[None, :, :], axis=-1), axis=1)
        assert 0.015 < float(off_path.max()) < 0.06
        # The slips' steps are recorded as the robot's (not to learn from) and only they: the plain episode has
        # none, they are a small part of the episode, and during them the command is further off the plain path
        # than elsewhere.
        assert np.all(plain.action_mode == spec.ActionMode.DEMO)
        slip = slipped.action_mode == spec.ActionMode.ROBOT
        assert 0 < slip.sum() < 0.25 * len(slip)
        assert np.median(off_path[slip]) > np.median(off_path[~slip])
        weights = step_weights(slipped.action_mode, StepWeights(robot=0.0))
        assert np.array_equal(weights == 0.0, slip)  # no human steps: nothing else is zeroed
        assert crop_before_takeover(slipped, 0) is slipped  # still a demonstration
        with pytest.raises(ConfigError, match="slips must be >= 0"):
            PickPlaceExpert(rng=23, slips=-0.01)
    finally:
        task.close()


@pytest.mark.slow
def test_pick_place_expert_grasps_again_after_a_drop() -> None:
    task = PickPlaceTask(seed=3)
    try:
        task.reset(3)
        expert = PickPlaceExpert(rng=3)
        expert.reset(task)
        _run_until(task, expert, "carry", 500)
        hold = task.hold_action()
        hold[7] = 0.0
        for _ in range(10):  # open the hand: the object falls back into the source bin
            task.step(hold)
        assert np.linalg.norm(task.ee_pose()[:3] - task.object_pose()[:3]) > 0.08
        _run_to_success(task, expert, 600)
    finally:
        task.close()


def test_stack_expert_taking_over_a_stacked_block_lets_go_and_withdraws() -> None:
    """A person who takes over once the block sits on its target releases it (if held) and withdraws; it does
    not pick the block up and place it again (which is what a re-plan from scratch did, and what fine-tuning
    on such take-overs taught the model: results/cpu/continual_v6/)."""
    task = StackTask(seed=0)
    try:
        task.reset(24)
        first = StackExpert(rng=24)
        first.reset(task)
        assert [s.name for s in first.segments][:2] == ["approach", "descend"]
        _run_until(task, first, "release", 600)  # lowered onto the orange block, still held
        blue, orange = task.entity_poses()[:2]
        while blue[2] - orange[2] > BLUE_HALF + ORANGE_HALF + 0.008:  # its last few millimetres down
            task.step(first.act(task))
            blue, orange = task.entity_poses()[:2]
        assert task.gripper_state() > 0.35
        held = StackExpert(rng=99)
        held.reset(task)
        assert [s.name for s in held.segments] == ["release", "retreat"]
        _run_until(task, first, "retreat", 100)  # let go
        after = StackExpert(rng=99)
        after.reset(task)
        assert [s.name for s in after.segments] == ["retreat"]
        _run_to_success(task, after, 100)
    finally:
        task.close()


def test_kit_expert_taking_over_a_seated_hexagon_lets_go_and_withdraws() -> None:
    """Taken over with the hexagon seated in its slot but still held, the kit expert opens and withdraws; it
    does not lift the hexagon out and insert it again (the stack expert's fault, results/cpu/continual_v6/)."""
    from assistive_teleop.experts.kit_hexagon import KitHexagonExpert
    from assistive_teleop.sim.kit_hexagon import KitHexagonTask, hexagon_in_slot

    task = KitHexagonTask(seed=0)
    try:
        task.reset(21)
        first = KitHexagonExpert(rng=21)
        first.reset(task)
        assert first.segments[0].name == "approach"
        _run_until(task, first, "release", 900)  # inserted, still held
        assert task.hexagon_grasped() and hexagon_in_slot(task.hexagon_pose(), task.slot_pose())
        assert not task.success()
        held = KitHexagonExpert(rng=99)
        held.reset(task)
        assert [s.name for s in held.segments] == ["release", "retreat"]
        _run_to_success(task, held, 100)
    finally:
        task.close()


# Simulator states recorded where the simulated operator took over from a model. The stack ones come from the
# shipped stack model's assisted episodes (`collect --assist-checkpoint checkpoints/cpu/stack`, scenes 216 and
# 217); each test names its own.
def test_stack_expert_taking_over_a_block_held_across_its_corner_keeps_holding_it() -> None:
    """The model sometimes grasps the block at the wrong yaw, across a corner: the gripper reads ~0.3, not the
    ~0.5 of a square grasp. A take-over there must carry on (lift / carry / place), not open the gripper to
    pick the block anew, which dropped it from 20 cm (results/cpu/continual_v7/)."""
    task = StackTask(seed=0)
    try:
        task.reset(216)
        task.set_sim_state(recorded_state("stack", "carried_across_corner"))
        assert 0.25 < task.gripper_state() < 0.35  # held, across the corner
        blue0 = task.entity_poses()[0]
        assert blue0[2] > 0.95  # carried high above the table
        _keeps_holding(task, StackExpert(rng=5), 20)
        assert task.entity_poses()[0][2] > 0.9  # still in the hand
    finally:
        task.close()


def test_stack_expert_taking_over_a_block_held_just_above_its_place_lowers_it() -> None:
    """Held 1.3 cm above its place (the robot hovering, its fingers opening): lower, release, withdraw."""
    task = StackTask(seed=0)
    try:
        task.reset(217)
        task.set_sim_state(recorded_state("stack", "opening_just_above"))
        expert = StackExpert(rng=5)
        expert.reset(task)
        assert [s.name for s in expert.segments] == ["lower", "release", "retreat"]
        _run_to_success(task, expert, 150)
    finally:
        task.close()


def test_kit_expert_taking_over_a_hexagon_jammed_in_the_open_hand_carries_it_instead_of_chasing_it() -> None:
    """The model came down on the hexagon at the wrong yaw and jammed it, 8.1 cm across its corners, between
    the open fingers: no grasp contact is reported, yet it rises with the hand. Planning "approach: above the
    hexagon" from there made the hand climb after it to 1.8 m. The expert must carry it to the slot instead.
    State recorded from the pointer kit model's rollout on Table 1 scene 2000041, step 111."""
    from assistive_teleop.experts.kit_hexagon import KitHexagonExpert
    from assistive_teleop.sim.kit_hexagon import KitHexagonTask

    task = KitHexagonTask(seed=0)
    try:
        task.reset(2000041)
        task.set_sim_state(recorded_state("kit", "jammed_in_open_hand"))
        assert not task.hexagon_grasped() and task.gripper_state() < 0.05
        expert = KitHexagonExpert(rng=5)
        expert.reset(task)
        assert expert.segments[0].name == "lift"
        for _ in range(150):
            task.step(expert.act(task))
            assert task.ee_pose()[2] < 1.0  # never climbs after the hexagon
        # carried over the slot, not left behind
        assert np.linalg.norm(task.hexagon_pose()[:2] - task.slot_pose()[:2]) < 0.03
    finally:
        task.close()


def test_nut_expert_taking_over_a_nut_held_by_its_ring_carries_it_on() -> None:
    """The model sometimes grasps the nut by its ring, 4 cm from the handle (the gripper reads 0.7). Taken over
    there, the expert carries it to the peg; it used to open the hand to grasp the handle anew, dropping the nut.
    State recorded from the pointer nut model's rollout on Table 1 scene 2000005, step 235."""
    task = NutRoundTask(seed=0)
    try:
        task.reset(2000005)
        task.set_sim_state(recorded_state("nut", "held_by_ring"))
        assert float(np.linalg.norm(task.ee_pose()[:3] - task.handle_pose()[:3])) > 0.03  # not at the handle
        lifted = task.nut_centre()[2]
        _keeps_holding(task, NutRoundExpert(rng=5), 30)
        assert task.nut_centre()[2] > lifted - 0.02  # still carried, not dropped
    finally:
        task.close()
