"""Tasks F (itch_scratch) and G (drinking): construction, determinism, success checks, physics, experts."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.experts import make_expert
from assistive_teleop.experts.base import DT as ITCH_DT
from assistive_teleop.experts.itch_scratch import RETRY_TURN, ItchScratchExpert
from assistive_teleop.sim import make_task
from assistive_teleop.sim.drinking import DWELL_S as DRINK_DWELL
from assistive_teleop.sim.drinking import STRAW_TIP, DrinkingTask
from assistive_teleop.sim.humanoid import figure_mjcf, lying_supine, seated_in_wheelchair
from assistive_teleop.sim.itch_scratch import DWELL_S as ITCH_DWELL
from assistive_teleop.sim.itch_scratch import ITCH_LOCATIONS, TOOL_HEAD_RADIUS, TOOL_TIP, ItchScratchTask, itch_index
from assistive_teleop.teleop.operator import OperatorConfig, SimulatedOperator, TakeoverReason
from conftest import forecast_through, recorded_state


@pytest.fixture(scope="module")
def itch() -> ItchScratchTask:
    task = make_task("itch_scratch", seed=17)
    assert isinstance(task, ItchScratchTask)
    return task


@pytest.fixture(scope="module")
def drink() -> DrinkingTask:
    task = make_task("drinking", seed=3)
    assert isinstance(task, DrinkingTask)
    return task


# ---- the humanoid model ----------------------------------------------------------------------------------------


def test_humanoid_has_19_itch_locations_with_the_left_sole_and_a_mouth() -> None:
    lying = lying_supine()
    names = [p.name for p in lying.points]
    assert len(names) == len(set(names)) == 19
    assert "left_sole" in names
    sole = lying.point("left_sole")
    assert sole.normal == pytest.approx((0.0, -1.0, 0.0))  # lying head to +y: the sole faces -y
    assert sole.pos[0] > 0  # the figure's left side is towards +x
    assert seated_in_wheelchair().point("mouth").normal[1] < 0  # facing -y


def test_humanoid_mjcf_gives_every_geom_a_group() -> None:
    import xml.etree.ElementTree as ET

    body = ET.fromstring(figure_mjcf("p", lying_supine(), (0.0, 0.0, 0.0)))
    geoms = body.findall(".//geom")
    assert geoms and all(g.get("group") in ("0", "1") for g in geoms)
    visual = [g for g in geoms if g.get("group") == "1"]
    assert all(g.get("contype") == "0" and g.get("conaffinity") == "0" for g in visual)
    assert [j.get("type") for j in body.findall("joint")] == ["slide", "slide"]  # planar offset only


# ---- construction and determinism ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["itch_scratch", "drinking"])
def test_task_is_registered_and_observes_two_entities(name: str) -> None:
    task = make_task(name, seed=5)
    try:
        state = task.observe()
        assert state.shape == (spec.STATE_DIM,)
        assert task.object_mask.tolist() == [True, True, False, False]
        assert task.entity_poses().shape == (2, 7)
        assert not task.success()
    finally:
        task.close()


def test_itch_location_is_seed_mod_19(itch: ItchScratchTask) -> None:
    assert [itch_index(s) for s in (0, 18, 19, 17 + 57)] == [0, 18, 0, 17]
    itch.reset(17)
    assert itch.itch == ITCH_LOCATIONS[17] == "left_sole"
    counts = np.bincount([itch_index(s) for s in range(1000, 1057)], minlength=19)
    assert counts.tolist() == [3] * 19


@pytest.mark.parametrize("fixture", ["itch", "drink"])
def test_scene_is_a_function_of_the_seed(fixture: str, request: pytest.FixtureRequest) -> None:
    task = request.getfixturevalue(fixture)
    a = task.reset(11)
    sim_a = task.get_sim_state()
    b = task.reset(12)
    c = task.reset(11)
    np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(sim_a, task.get_sim_state())
    assert not np.allclose(a, b)


def test_randomisation_ranges(itch: ItchScratchTask, drink: DrinkingTask) -> None:
    tool_y, fig_itch, mug_x, mug_yaw, fig_drink = [], [], [], [], []
    for s in range(8):
        itch.reset(s)
        tool_y.append(itch.tool_pose()[1])
        fig_itch.append(itch.sim.data.qpos[itch.env.figure_qpos_idx].copy())
        drink.reset(s)
        mug_x.append(drink.mug_pose()[0])
        mug_yaw.append(float(geo.yaw_of(drink.mug_pose()[3:])))
        fig_drink.append(drink.sim.data.qpos[drink.env.figure_qpos_idx].copy())
    assert np.ptp(tool_y) > 0.01 and np.all(np.abs(np.array(tool_y) + 0.1) <= 0.05 + 1e-9)
    assert np.all(np.abs(fig_itch) <= 0.05 + 1e-9) and np.ptp(np.array(fig_itch)[:, 0]) > 0.01
    assert np.all(np.abs(np.array(mug_x) - 0.05) <= 0.05 + 1e-9)
    assert np.all(np.abs(np.array(mug_yaw) - np.pi / 2) <= np.pi / 6 + 1e-6) and np.ptp(mug_yaw) > 0.1
    assert np.all(np.abs(fig_drink) <= 0.075 + 1e-9)


# ---- success on hand-placed states -----------------------------------------------------------------------------


def _set_free_body(task: ItchScratchTask | DrinkingTask, pos: np.ndarray, quat_xyzw: np.ndarray) -> None:
    joint = task.env.object.joints[0]
    task.sim.data.set_joint_qpos(joint, np.concatenate([pos, np.roll(quat_xyzw, 1)]))
    task.sim.data.set_joint_qvel(joint, np.zeros(6))


def _hold_for(task: ItchScratchTask | DrinkingTask, seconds: float, place: Callable[[], None]) -> list[bool]:
    """Step the task with the arm held still and the object held in place (gravity compensated, re-placed
    before every step), as if a hand held it there."""
    gravcomp = task.sim.model._model.body_gravcomp
    body = task.env.object_body_id
    out = []
    gravcomp[body] = 1.0
    try:
        for _ in range(round(seconds * 20)):
            place()
            task.sim.forward()
            task.step(task.hold_action())
            out.append(task.success())
    finally:
        gravcomp[body] = 0.0
    return out


def _tool_at_itch(task: ItchScratchTask, lift: float) -> Callable[[], None]:
    pose = task.itch_pose()
    normal = geo.quat_rotate(pose[3:], np.array([0.0, 0.0, 1.0]))
    tip = pose[:3] + normal * (TOOL_HEAD_RADIUS - 0.002 + lift)
    quat = geo.quat_from_yaw(0.0)  # tool pointing +x, its handle towards the robot
    centre = tip - geo.quat_rotate(quat, TOOL_TIP)
    return lambda: _set_free_body(task, centre, quat)


def test_itch_success_needs_contact_for_the_dwell(itch: ItchScratchTask) -> None:
    itch.reset(1)  # chest
    assert itch.itch == "chest"
    flags = _hold_for(itch, ITCH_DWELL + 0.2, _tool_at_itch(itch, lift=0.0))
    assert itch.condition_met() and itch.head_touches_body()
    assert not flags[0] and flags[-1]  # not at once: only after the dwell
    assert flags.index(True) == pytest.approx(ITCH_DWELL * 20 - 1, abs=1)


def test_itch_failure_when_hovering_or_after_a_state_restore(itch: ItchScratchTask) -> None:
    itch.reset(1)
    flags = _hold_for(itch, ITCH_DWELL + 0.2, _tool_at_itch(itch, lift=0.02))  # 2 cm above the skin: no contact
    assert not any(flags)
    assert np.linalg.norm(itch.tool_tip() - itch.itch_pose()[:3]) < 0.05
    _hold_for(itch, ITCH_DWELL + 0.2, _tool_at_itch(itch, lift=0.0))
    assert itch.success()
    itch.set_sim_state(itch.get_sim_state())
    assert not itch.success() and itch.dwell_s == 0.0  # the dwell is per-step state and restarts


def _mug_at_mouth(task: DrinkingTask, tilt: float) -> Callable[[], None]:
    mouth = task.mouth_pose()
    normal = geo.quat_rotate(mouth[3:], np.array([0.0, 0.0, 1.0]))
    quat = geo.quat_multiply(geo.quat_from_rotvec(np.array([tilt, 0.0, 0.0])), geo.quat_from_yaw(np.pi / 2))
    centre = mouth[:3] + normal * 0.01 - geo.quat_rotate(quat, STRAW_TIP)
    return lambda: _set_free_body(task, centre, quat)


def test_drinking_success_needs_an_upright_mug_for_the_dwell(drink: DrinkingTask) -> None:
    drink.reset(3)
    flags = _hold_for(drink, DRINK_DWELL + 0.2, _mug_at_mouth(drink, tilt=0.0))
    assert np.linalg.norm(drink.straw_tip() - drink.mouth_pose()[:3]) < 0.02
    assert not flags[0] and flags[-1]
    drink.reset(3)
    flags = _hold_for(drink, DRINK_DWELL + 0.2, _mug_at_mouth(drink, tilt=0.6))  # tipped by 34 deg
    assert not any(flags) and drink.mug_tilt() > 0.5


# ---- physics sanity --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("fixture", ["itch", "drink"])
def test_five_seconds_idle_nothing_moves_or_sinks(fixture: str, request: pytest.FixtureRequest) -> None:
    task = request.getfixturevalue(fixture)
    task.reset(4)
    obj0 = task.sim.data.body_xpos[task.env.object_body_id].copy()
    fig0 = task.sim.data.qpos[task.env.figure_qpos_idx].copy()
    for _ in range(100):
        task.step(task.hold_action())
    obj1 = task.sim.data.body_xpos[task.env.object_body_id]
    assert np.linalg.norm(obj1 - obj0) < 0.005  # at rest on its surface, not falling through it
    np.testing.assert_allclose(task.sim.data.qpos[task.env.figure_qpos_idx], fig0, atol=1e-6)
    data = task.sim.data
    assert min((data.contact[i].dist for i in range(data.ncon)), default=0.0) > -0.005  # no deep interpenetration


@pytest.mark.parametrize("fixture", ["itch", "drink"])
def test_no_interpenetration_in_initial_scenes(fixture: str, request: pytest.FixtureRequest) -> None:
    task = request.getfixturevalue(fixture)
    for seed in range(12):  # covers the corners of the randomisation ranges loosely
        task.reset(seed)
        data = task.sim.data
        worst = min((data.contact[i].dist for i in range(data.ncon)), default=0.0)
        assert worst > -0.003, f"seed {seed}: contact {worst:.4f} m deep"


# ---- experts ---------------------------------------------------------------------------------------------------


def _itch_expert(itch: ItchScratchTask, seed: int) -> ItchScratchExpert:
    itch.reset(seed)
    expert = make_expert("itch_scratch", seed=seed)
    assert isinstance(expert, ItchScratchExpert)
    expert.reset(itch)
    return expert


def test_itch_expert_picks_up_the_tool(itch: ItchScratchTask) -> None:
    expert = _itch_expert(itch, 2)
    z0 = itch.tool_tip()[2]
    d0 = np.linalg.norm(itch.tool_tip() - itch.itch_pose()[:3])
    for _ in range(200):
        itch.step(expert.act(itch))
    assert itch.gripper_state() > 0.3
    assert itch.tool_tip()[2] > z0 + 0.1  # lifted with the tool
    assert np.linalg.norm(itch.tool_tip() - itch.itch_pose()[:3]) < d0


def test_itch_expert_grasps_again_when_the_tool_leaves_the_hand(itch: ItchScratchTask) -> None:
    expert = _itch_expert(itch, 2)
    start = itch.tool_pose()
    for _ in range(400):
        itch.step(expert.act(itch))
        if expert.phase == "carry":
            break
    assert expert.phase == "carry"  # lifted with the tool in the hand
    _set_free_body(itch, start[:3], start[3:])  # the tool is back on the tray: the grasp 'missed'
    itch.sim.forward()
    phases = []
    for _ in range(40):
        itch.step(expert.act(itch))
        phases.append(expert.phase)
    assert phases[-1] in ("approach", "descend")  # re-planned the grasp instead of carrying the empty hand
    assert itch.ee_pose()[2] < 1.2  # the hand stays over the table, not off towards a far-away tip goal


def _approach_heading(expert: ItchScratchExpert, itch: ItchScratchTask) -> float:
    """World heading (rad), projected on the table, of the hand's x axis (the fingers' closing direction) at the
    plan's ``approach_itch`` goal."""
    goal = next(s for s in expert.segments if s.name == "approach_itch").goal(itch)
    x = geo.quat_rotate(goal[3:], np.array([1.0, 0.0, 0.0]))
    return float(np.arctan2(x[1], x[0]))


def test_itch_expert_tries_another_angle_once_when_the_arm_cannot_follow(itch: ItchScratchTask) -> None:
    expert = _itch_expert(itch, 2)
    for _ in range(600):
        itch.step(expert.act(itch))
        if expert.phase == "approach_itch":
            break
    assert expert.phase == "approach_itch" and not expert.retried
    before = _approach_heading(expert, itch)
    # The arm stops following (as at a joint limit): the command runs ahead of a hand that stays where it is.
    calls = 0
    while not expert.retried and calls < 60:
        expert.act(itch)
        calls += 1
    assert expert.retried and 0.3 / ITCH_DT < calls < 2.5 / ITCH_DT  # about a second after the command left it
    assert expert.phase == "carry"  # re-planned from the tool in the hand, back up over the itch
    after = _approach_heading(expert, itch)
    turn = np.degrees(abs((after - before + np.pi) % (2 * np.pi) - np.pi))
    assert abs(turn - RETRY_TURN[0]) <= 16 + 3  # the retry's turn, give or take the redrawn +-8 degrees
    phases = []
    for _ in range(300):  # once an episode: held up again, it goes on with the second plan, never back to carry
        expert.act(itch)
        phases.append(expert.phase)
    assert "touch" in phases and "carry" not in phases[phases.index("approach_itch") :]


def test_itch_expert_re_planning_with_the_tool_in_the_hand_keeps_holding_it(itch: ItchScratchTask) -> None:
    """Scene 5's itch is on the left upper arm, reached with the tool pointing along +y. Re-planned there (as the
    retry re-plans), the grasp point used to slide along the handle as for a tool lying by the robot's pedestal,
    away from the hand, and the new plan opened the hand over the patient to grasp the tool again."""
    expert = _itch_expert(itch, 5)
    for _ in range(600):
        itch.step(expert.act(itch))
        if expert.phase == "approach_itch":
            break
    assert expert.phase == "approach_itch"
    grasp = expert._grasp_local.copy()
    expert.reset(itch)
    assert expert.segments[0].name == "carry"
    np.testing.assert_array_equal(expert._grasp_local, grasp)


def test_itch_expert_that_the_arm_follows_never_retries(itch: ItchScratchTask) -> None:
    expert = _itch_expert(itch, 2)
    for _ in range(600):
        itch.step(expert.act(itch))
        if itch.success():
            break
    assert itch.success() and not expert.retried


def test_itch_expert_taking_over_low_beside_the_handle_lifts_clear_before_moving_over(itch: ItchScratchTask) -> None:
    """The model brought the open hand down 4 cm beside the handle, 1 cm above its height (dev scene 3000014, where
    the simulated operator took over). Moving over from there, the fingers swept the tool 9 cm off its tray onto
    the mattress, between the tray and the patient's thigh, and the hand never got down to it again. The expert
    lifts the hand clear first: the tool stays where it lay until the fingers close on it, then comes up."""
    itch.reset(3000014)
    itch.set_sim_state(recorded_state("itch", "low_beside_handle"))
    tool0 = itch.tool_pose()[:3]
    expert = make_expert("itch_scratch", seed=5)
    expert.reset(itch)
    assert expert.segments[0].name == "clear"
    for _ in range(300):
        itch.step(expert.act(itch))
        if expert.phase == "lift":
            break
    assert expert.phase == "lift"
    assert np.linalg.norm(itch.tool_pose()[:3] - tool0) < 0.01  # not pushed on the way
    for _ in range(40):
        itch.step(expert.act(itch))
    assert itch.tool_pose()[2] > tool0[2] + 0.03  # and in the hand


def test_drinking_expert_lifts_the_mug(drink: DrinkingTask) -> None:
    drink.reset(2)
    expert = make_expert("drinking", seed=2)
    expert.reset(drink)
    z0 = drink.mug_pose()[2]
    for _ in range(160):
        drink.step(expert.act(drink))
    assert drink.mug_pose()[2] > z0 + 0.05
    assert drink.mug_tilt() < 0.35


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), [("itch_scratch", 17), ("drinking", 7)])
def test_expert_solves_the_task(name: str, seed: int) -> None:
    from assistive_teleop.experts import run_expert_episode

    task = make_task(name, seed=seed)
    try:
        episode = run_expert_episode(task, make_expert(name, seed), seed)
        assert episode.success
    finally:
        task.close()


# ---- the simulated operator on a tool whose grasp is away from the tracked point ----------------------------------


def test_operator_judges_a_drinking_grasp_against_the_mug_not_the_straw_tip(drink: DrinkingTask) -> None:
    # Entity 0 is the straw tip, about 13 cm above where a hand grasps the mug: the operator must compare
    # the forecast grasp with where its expert would grasp, or it takes over from every good grasp.
    drink.reset(5)
    op = SimulatedOperator(drink, make_expert("drinking", 5), OperatorConfig())
    op.reset()
    grasp = next(s for s in op.expert.plan(drink) if s.gripper > 0.5).goal(drink)[:3]
    tip = drink.entity_poses()[0][:3]
    assert np.linalg.norm(grasp - tip) > 0.08
    ee = drink.ee_pose()[:3]
    assert op.judge(forecast_through(np.linspace(ee, grasp, 30), close_at=25)) is None
    assert op.judge(forecast_through(np.linspace(ee, tip, 30), close_at=25)) == TakeoverReason.BAD_GRASP


def test_drinking_expert_taking_over_with_the_mug_in_hand_serves_it(drink: DrinkingTask) -> None:
    drink.reset(6)
    expert = make_expert("drinking", 6)
    expert.reset(drink)
    while expert.phase != "carry":
        drink.step(expert.act(drink))
    # The fingers read ~0.2 closed on the wide mug; a re-plan from here must not open the hand to grasp again.
    assert make_expert("drinking", 7).plan(drink)[0].name == "carry"


@pytest.mark.parametrize("hand_back", [True, False])
def test_operator_hands_back_after_the_grasp_only_when_told_to(
    drink: DrinkingTask, tiny_checkpoint, hand_back: bool
) -> None:
    # Drinking's only gripper change is the grasp; after it the whole carry to the mouth is left. By default
    # the person finishes (as after stack's release, test_rollout_eval); with hand_back_after_last_grasp it
    # hands the carry back to the model.
    from assistive_teleop.forecast import Forecaster
    from assistive_teleop.forecast.rollout import ForecastController

    drink.reset(8)
    op = SimulatedOperator(drink, make_expert("drinking", 8), OperatorConfig(hand_back_after_last_grasp=hand_back))
    op.reset()
    op._take_over(TakeoverReason.STALL)
    ctl = ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10)
    while op.expert.segments_done < 3:  # through the grasp
        action, _ = op.step(ctl)
        drink.step(action)
    if not hand_back:
        assert op.in_control and op.finishing
        return
    for _ in range(40):  # the nudge's minimum length
        if not op.in_control:
            break
        action, _ = op.step(ctl)
        drink.step(action)
    assert not op.in_control and not op.finishing and drink.gripper_state() > 0.1  # handed back holding the mug


def test_a_path_to_an_itch_beyond_the_table_box_is_not_leaving_the_workspace(itch: ItchScratchTask) -> None:
    itch.reset(3000005)  # the itch lies past the table-top box's y edge
    op = SimulatedOperator(itch, make_expert("itch_scratch", 5), OperatorConfig())
    op.reset()
    spot = itch.entity_poses()[1][:3]
    assert spot[1] > OperatorConfig().workspace_high[1] - 0.05
    path = np.linspace(itch.ee_pose()[:3], spot + [0.0, 0.04, 0.0], 30)  # to the itch and a little past it
    assert op.judge(forecast_through(path, close_at=len(path))) is None  # the hand stays open: no grasp to judge
    path[-1] = spot + [0.0, 0.3, 0.0]  # far past it
    assert op.judge(forecast_through(path, close_at=len(path))) == TakeoverReason.LEAVES_WORKSPACE


# ---- the app's session on the humanoid tasks ---------------------------------------------------------------------


@pytest.mark.parametrize(("name", "seed"), [("drinking", 3000000), ("itch_scratch", 3000003)])
def test_the_app_session_lets_the_expert_reach_beyond_the_table_box(name: str, seed: int) -> None:
    """The mouth and the far sole lie outside the table-top box; the session's per-scene box must reach them."""
    from assistive_teleop.teleop.session import ExpertPolicy, SessionConfig, TeleopSession, Workspace

    task = make_task(name, seed)
    s = TeleopSession(
        task, ExpertPolicy(make_expert(name, seed)), None, None, SessionConfig(seed=seed, start_paused=False)
    )
    grown, table = (
        (np.array(s.workspace.lo), np.array(s.workspace.hi)),
        (np.array(Workspace().lo), np.array(Workspace().hi)),
    )
    assert np.any(grown[0][:2] < table[0][:2]) or np.any(grown[1] > table[1])
    assert grown[0][2] == table[0][2]  # never lower than the table top
    for _ in range(task.horizon):
        s.tick()
        if s.view().success:
            break
    assert s.view().success, f"the {name} expert did not finish through the app's session"
    task.close()
