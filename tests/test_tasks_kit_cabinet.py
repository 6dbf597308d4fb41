"""Tasks C (kit_hexagon), D (drawer_open), E (bowl_in_drawer): construction, seeding, success checks on
hand-placed states, expert progress, and physics sanity in idle simulation."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.experts import make_expert
from assistive_teleop.sim import make_task
from assistive_teleop.sim.bowl_in_drawer import BOWL_HEIGHT, TOP_OPENING, BowlInDrawerTask
from assistive_teleop.sim.cabinet import CabinetTask
from assistive_teleop.sim.drawer_open import DrawerOpenTask
from assistive_teleop.sim.kit_hexagon import (
    BOARD_THICKNESS,
    HEX_HEIGHT,
    KitHexagonTask,
    resolve_hexagon_symmetry,
)
from assistive_teleop.sim.tabletop import TABLE_TOP_Z


@pytest.fixture(scope="module")
def kit() -> Iterator[KitHexagonTask]:
    task = make_task("kit_hexagon", seed=0)
    assert isinstance(task, KitHexagonTask)
    yield task
    task.close()


@pytest.fixture(scope="module")
def drawer() -> Iterator[DrawerOpenTask]:
    task = make_task("drawer_open", seed=0)
    assert isinstance(task, DrawerOpenTask)
    yield task
    task.close()


@pytest.fixture(scope="module")
def bowl() -> Iterator[BowlInDrawerTask]:
    task = make_task("bowl_in_drawer", seed=0)
    assert isinstance(task, BowlInDrawerTask)
    yield task
    task.close()


def _set_free_joint(task: KitHexagonTask | BowlInDrawerTask, joint: str, pose: np.ndarray) -> None:
    """Put a free body at world ``pose`` (xyzw) and zero its velocity."""
    data = task.sim.data
    data.set_joint_qpos(joint, np.concatenate([pose[:3], np.roll(pose[3:], 1)]))  # MuJoCo wants wxyz
    data.set_joint_qvel(joint, np.zeros(6))
    task.sim.forward()


def _idle(task: CabinetTask | KitHexagonTask, steps: int) -> None:
    hold = task.hold_action()
    hold[7] = 0.0  # fingers open
    for _ in range(steps):
        task.step(hold)


# ---- construction and seeding -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["kit_hexagon", "drawer_open", "bowl_in_drawer"])
def test_construction_and_state_layout(name: str, request: pytest.FixtureRequest) -> None:
    task = request.getfixturevalue({"kit_hexagon": "kit", "drawer_open": "drawer", "bowl_in_drawer": "bowl"}[name])
    state = task.reset(5)
    assert state.shape == (spec.STATE_DIM,)
    ents = task.entity_poses()
    assert ents.shape == (len(task.spec.entities), 7)
    assert np.allclose(np.linalg.norm(ents[:, 3:], axis=1), 1.0)
    assert task.object_mask.sum() == len(task.spec.entities)
    assert not task.success()  # a fresh scene is never solved


def test_kit_seed_determines_scene(kit: KitHexagonTask) -> None:
    a = kit.reset(11).copy()
    b = kit.reset(12).copy()
    c = kit.reset(11)
    assert np.array_equal(a, c)
    assert not np.allclose(a[8:15], b[8:15])  # the hexagon moved
    # Hexagon within +-7.5 cm of its nominal spot; the slot never moves.
    for seed in range(8):
        kit.reset(seed)
        hexagon, slot = kit.entity_poses()
        assert abs(hexagon[0] - 0.0) <= 0.0751 and abs(hexagon[1] + 0.10) <= 0.0751
        assert np.allclose(slot[:2], [0.0, 0.14])


@pytest.mark.parametrize("fixture", ["drawer", "bowl"])
def test_cabinet_seed_determines_yaw(fixture: str, request: pytest.FixtureRequest) -> None:
    task: CabinetTask = request.getfixturevalue(fixture)
    yaws = []
    for seed in range(6):
        task.reset(seed)
        yaws.append(task.cabinet_yaw())
    task.reset(3)
    assert task.cabinet_yaw() == pytest.approx(yaws[3], abs=1e-9)
    assert max(abs(y) for y in yaws) <= np.pi / 4 + 1e-9
    assert np.std(yaws) > 0.05  # the seeds turn the cabinet differently


def test_same_seed_in_two_processes_worth_of_tasks_matches(drawer: DrawerOpenTask) -> None:
    other = make_task("drawer_open", seed=7)
    try:
        assert np.allclose(other.observe(), drawer.reset(7))
    finally:
        other.close()


def test_bowl_scene_starts_with_top_drawer_open(bowl: BowlInDrawerTask) -> None:
    for seed in range(4):
        bowl.reset(seed)
        assert bowl.drawer_opening("top") == pytest.approx(TOP_OPENING, abs=1e-6)
        assert bowl.drawer_opening("bottom") == pytest.approx(0.0, abs=1e-6)
        # The bowl sits on the table, in front of the cabinet, within +-10 cm along its width.
        rel = geo.relative_pose(
            np.array([*task_cabinet_origin(bowl), *geo.quat_from_yaw(bowl.cabinet_yaw())]), bowl.bowl_pose()
        )
        assert abs(rel[1]) <= 0.1 + 1e-6
        assert bowl.bowl_pose()[2] == pytest.approx(TABLE_TOP_Z + BOWL_HEIGHT / 2, abs=0.003)


def task_cabinet_origin(task: CabinetTask) -> np.ndarray:
    return np.array(task.sim.data.body_xpos[task.env.cabinet_body_id])


# ---- symmetry ------------------------------------------------------------------------------------------------


def test_hexagon_symmetry_resolves_to_one_label() -> None:
    base = np.array([0.1, 0.2, 0.82, *geo.quat_from_yaw(0.3)])
    for k in range(-3, 4):
        turned = np.array([0.1, 0.2, 0.82, *geo.quat_from_yaw(0.3 + k * np.pi / 3)])
        res = resolve_hexagon_symmetry(turned, reference_yaw=0.0)
        assert np.allclose(geo.quat_canonical(res[3:]), geo.quat_canonical(base[3:]), atol=1e-9)
    assert abs(float(geo.yaw_of(resolve_hexagon_symmetry(base, 1.0)[3:])) - (0.3 + np.pi / 3)) < 1e-9


# ---- success on hand-placed states ----------------------------------------------------------------------------


def test_kit_success_when_seated_any_of_six_yaws(kit: KitHexagonTask) -> None:
    kit.reset(0)
    slot = kit.slot_pose()
    for k in (0, 1, 4):
        seated = np.concatenate([slot[:3] + [0.001, -0.001, 0.0005], geo.quat_from_yaw(k * np.pi / 3 + 0.02)])
        _set_free_joint(kit, kit.env.hexagon.joints[0], seated)
        _idle(kit, 10)
        assert kit.success(), f"seated hexagon at yaw {k} x 60 deg not counted"
        assert kit.success_loose()


def test_kit_failure_when_resting_on_the_board_or_away(kit: KitHexagonTask) -> None:
    kit.reset(0)
    slot = kit.slot_pose()
    # Turned 30 deg: it cannot drop in, it lies on the board over the hole.
    on_board = np.concatenate(
        [slot[:2], [TABLE_TOP_Z + BOARD_THICKNESS + HEX_HEIGHT / 2 + 0.001], geo.quat_from_yaw(np.pi / 6)]
    )
    _set_free_joint(kit, kit.env.hexagon.joints[0], on_board)
    _idle(kit, 20)
    assert kit.hexagon_pose()[2] > TABLE_TOP_Z + BOARD_THICKNESS + HEX_HEIGHT / 2 - 0.003
    assert not kit.success()
    assert kit.success_loose()  # next to (on top of) the slot counts for the loose criterion
    away = np.concatenate([[0.0, -0.12, TABLE_TOP_Z + HEX_HEIGHT / 2 + 0.001], geo.quat_from_yaw(0.0)])
    _set_free_joint(kit, kit.env.hexagon.joints[0], away)
    _idle(kit, 5)
    assert not kit.success() and not kit.success_loose()


def test_drawer_success_threshold(drawer: DrawerOpenTask) -> None:
    drawer.reset(1)
    drawer.set_drawer_opening("bottom", 0.18)
    _idle(drawer, 5)
    assert drawer.drawer_opening("bottom") == pytest.approx(0.18, abs=0.002)  # friction holds it
    assert drawer.success()
    drawer.set_drawer_opening("bottom", 0.10)
    _idle(drawer, 5)
    assert not drawer.success()
    drawer.set_drawer_opening("bottom", 0.0)
    drawer.set_drawer_opening("top", 0.19)  # the wrong drawer does not count
    _idle(drawer, 5)
    assert not drawer.success()


def test_bowl_success_inside_drawer_and_failure_outside(bowl: BowlInDrawerTask) -> None:
    bowl.reset(2)
    inside = bowl.interior_pose("top")
    # 4 cm out of the carcass towards the open end, resting on the floor.
    pull = -geo.quat_rotate(inside[3:], np.array([1.0, 0.0, 0.0]))
    pose = np.concatenate([inside[:3] + pull * 0.04 + [0, 0, BOWL_HEIGHT / 2 + 0.002], inside[3:]])
    _set_free_joint(bowl, bowl.env.extra[0].joints[0], pose)
    _idle(bowl, 15)
    assert bowl.bowl_in_drawer() and bowl.success()
    # On the table beside the cabinet: not in the drawer.
    bowl.reset(2)
    assert not bowl.success()
    # Above the drawer, not resting: not counted.
    pose[2] += 0.08
    _set_free_joint(bowl, bowl.env.extra[0].joints[0], pose)
    assert not bowl.bowl_in_drawer()


# ---- experts make progress ------------------------------------------------------------------------------------


def test_kit_expert_lifts_the_hexagon(kit: KitHexagonTask) -> None:
    kit.reset(100)
    expert = make_expert("kit_hexagon", seed=100)
    expert.reset(kit)
    z0 = kit.hexagon_pose()[2]
    best = 0.0
    for _ in range(140):
        kit.step(expert.act(kit))
        best = max(best, kit.hexagon_pose()[2] - z0)
    assert best > 0.02, f"the expert did not lift the hexagon (max rise {best:.3f} m)"


def test_kit_episode_records_the_loose_criterion(kit: KitHexagonTask) -> None:
    from assistive_teleop.experts import run_expert_episode

    ep = run_expert_episode(kit, make_expert("kit_hexagon", seed=3), seed=3, max_steps=20)
    assert ep.attrs["success_loose"] is False  # 20 steps in, the hexagon is still where it started
    assert ep.success is False


def test_drawer_expert_pulls(drawer: DrawerOpenTask) -> None:
    drawer.reset(100)
    expert = make_expert("drawer_open", seed=100)
    expert.reset(drawer)
    for _ in range(190):
        drawer.step(expert.act(drawer))
    assert drawer.drawer_opening("bottom") > 0.03, f"opened only {drawer.drawer_opening('bottom'):.3f} m"


def test_bowl_expert_lifts_the_bowl(bowl: BowlInDrawerTask) -> None:
    bowl.reset(100)
    expert = make_expert("bowl_in_drawer", seed=100)
    expert.reset(bowl)
    z0 = bowl.bowl_pose()[2]
    best = 0.0
    for _ in range(150):
        bowl.step(expert.act(bowl))
        best = max(best, bowl.bowl_pose()[2] - z0)
    assert best > 0.03, f"the expert did not lift the bowl (max rise {best:.3f} m)"


# ---- physics sanity -------------------------------------------------------------------------------------------


def test_kit_idle_is_stable(kit: KitHexagonTask) -> None:
    kit.reset(3)
    before = kit.entity_poses()
    _idle(kit, 100)  # 5 s
    after = kit.entity_poses()
    assert np.allclose(before[:, :3], after[:, :3], atol=0.002)  # nothing slides, sinks or falls
    assert after[0, 2] > TABLE_TOP_Z


@pytest.mark.parametrize("fixture", ["drawer", "bowl"])
def test_cabinet_idle_is_stable(fixture: str, request: pytest.FixtureRequest) -> None:
    task: CabinetTask = request.getfixturevalue(fixture)
    task.reset(4)
    openings = [task.drawer_opening(d) for d in ("bottom", "top")]
    before = task.entity_poses()
    _idle(task, 100)  # 5 s
    assert np.allclose([task.drawer_opening(d) for d in ("bottom", "top")], openings, atol=1e-3)
    after = task.entity_poses()
    assert np.allclose(before[:, :3], after[:, :3], atol=0.002)
    assert np.all(after[:, 2] > TABLE_TOP_Z)


def test_bowl_resting_in_drawer_stays_in_it(bowl: BowlInDrawerTask) -> None:
    bowl.reset(5)
    inside = bowl.interior_pose("top")
    pose = np.concatenate([inside[:3] + [0, 0, BOWL_HEIGHT / 2 + 0.002], inside[3:]])
    pull = -geo.quat_rotate(inside[3:], np.array([1.0, 0.0, 0.0]))
    pose[:3] += pull * 0.04
    _set_free_joint(bowl, bowl.env.extra[0].joints[0], pose)
    _idle(bowl, 100)  # 5 s: it must not fall through the drawer's floor
    assert bowl.bowl_in_drawer()
    assert bowl.bowl_pose()[2] > inside[2]


def test_drawer_expert_taking_over_with_the_handle_in_hand_pulls(drawer: DrawerOpenTask) -> None:
    # The operator re-plans whenever it takes over: with the bar already gripped it must pull, not let go
    # and come down on the handle again (which cost the simulated operator the whole horizon).
    drawer.reset(4)
    expert = make_expert("drawer_open", 4)
    expert.reset(drawer)
    assert make_expert("drawer_open", 5).plan(drawer)[0].name == "approach"
    while expert.phase != "pull":
        drawer.step(expert.act(drawer))
    assert make_expert("drawer_open", 5).plan(drawer)[0].name == "pull"
