"""Tasks P (pick_place, Panda and Sawyer), A (stack) and B (nut_round): scenes, state vectors, replay, grippers."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.errors import SpecError, TaskError
from assistive_teleop.sim import Task, make_task
from assistive_teleop.sim.nut_round import NutRoundTask
from assistive_teleop.sim.pick_place import OBJECT_NAMES, PickPlaceTask

CASES = [("pick_place", "Panda"), ("pick_place", "Sawyer"), ("stack", "Panda"), ("nut_round", "Panda")]


@pytest.fixture(scope="module", params=CASES, ids=[f"{t}-{r}" for t, r in CASES])
def task(request: pytest.FixtureRequest) -> Iterator[Task]:
    name, robot = request.param
    t = make_task(name, 7, robot=robot)
    yield t
    t.close()


def _in_ee_frame(task: Task, world_pos: np.ndarray) -> np.ndarray:
    """A world point in the grip-site frame, from robosuite's own site pose (not our quaternion code)."""
    data = task.sim.data
    site = task.env.robots[0].eef_site_id["right"]
    rot = np.array(data.site_xmat[site]).reshape(3, 3)
    return rot.T @ (np.asarray(world_pos) - np.array(data.site_xpos[site]))


def test_state_vector_of_a_known_scene(task: Task) -> None:
    state = task.reset(11)
    obs = task.env._get_observations(force_update=True)
    assert state.shape == (spec.STATE_DIM,)
    np.testing.assert_allclose(state[:3], obs[f"{task.env.robots[0].robot_model.naming_prefix}eef_pos"], atol=1e-9)
    if isinstance(task, PickPlaceTask):
        key = f"{task.object_name}_pos"
    elif isinstance(task, NutRoundTask):
        key = None
    else:
        key = "cubeA_pos"
    if key is not None:  # slot 0 is robosuite's own object position, in the end-effector frame
        np.testing.assert_allclose(state[spec.object_slice(0)][:3], _in_ee_frame(task, obs[key]), atol=1e-9)
    else:  # the nut's handle site and the round peg
        handle = task.sim.data.site_xpos[task.env.object_site_ids[task.env.nut_id]]
        np.testing.assert_allclose(state[spec.object_slice(0)][:3], _in_ee_frame(task, handle), atol=1e-9)
        peg = task.sim.data.body_xpos[task.env.peg2_body_id]
        np.testing.assert_allclose(state[spec.object_slice(1)][:3], _in_ee_frame(task, peg), atol=1e-9)
    mask = task.object_mask
    assert mask.sum() == len(task.spec.entities) == 2
    assert np.all(state[spec.STATE_OBJECTS][2 * 7 :] == 0)  # empty slots are zero
    # the relative quaternion: the entity's orientation seen from the EE, signed by spec.OBJECT_QUAT_REF
    rel_q = state[spec.object_slice(0)][3:]
    assert np.dot(rel_q, spec.OBJECT_QUAT_REF) >= 0 and abs(np.linalg.norm(rel_q) - 1) < 1e-9
    world_q = geo.quat_multiply(task.ee_pose()[3:], rel_q)
    assert abs(abs(np.dot(world_q, task.entity_poses()[0][3:])) - 1) < 1e-9


def test_same_seed_same_scene_other_seed_other_scene(task: Task) -> None:
    a = task.reset(3)
    sim_a = task.get_sim_state()
    other = task.reset(4)
    b = task.reset(3)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(task.get_sim_state(), sim_a)  # the whole simulator, not only what we observe
    assert np.linalg.norm(a[spec.STATE_OBJECTS] - other[spec.STATE_OBJECTS]) > 1e-3


def test_replay_of_sim_states_reproduces_state_vectors(task: Task) -> None:
    task.reset(5)
    rng = np.random.default_rng(0)
    states, sims = [], []
    start = task.ee_pose()
    for i in range(15):
        target = start.copy()
        target[:3] += rng.normal(scale=0.02, size=3)
        sims.append(task.get_sim_state())
        states.append(task.observe())
        task.step(spec.pack_action(target, float(i > 7)))
    task.reset(6)  # another scene in between
    for sim, want in zip(sims, states, strict=True):
        np.testing.assert_allclose(task.set_sim_state(sim), want, atol=1e-9)


def test_step_tracks_an_absolute_target_and_gripper_reads_open_and_closed(task: Task) -> None:
    task.reset(8)
    target = task.ee_pose()
    target[:3] += [0.03, -0.04, 0.05]
    for _ in range(40):  # 2 s
        task.step(spec.pack_action(target, 1.0))
    # Sawyer's joint 0 was blocked by a link0/base contact before the fix, leaving centimetres of error
    assert np.linalg.norm(task.ee_pose()[:3] - target[:3]) < 0.003
    assert task.gripper_state() > 0.95  # closed on nothing
    for _ in range(30):
        task.step(spec.pack_action(target, 0.0))
    assert task.gripper_state() < 0.05  # open reads 0 for the Rethink gripper too (servo range, not joint range)
    with pytest.raises(SpecError, match=r"action must have shape \(8,\)"):
        task.step(np.zeros(7))


def test_pick_place_draws_each_object_and_nut_round_refuses_sawyer() -> None:
    with make_task("pick_place", 0) as t:
        seen = set()
        for s in range(12):
            t.reset(s)
            seen.add(t.object_name)
            assert t.object_pose()[2] < 1.0  # the episode's object is in the bin, the others are cleared
        assert seen == set(OBJECT_NAMES)
    with pytest.raises(TaskError, match="supports robots"):
        make_task("nut_round", 0, robot="Sawyer")
    with pytest.raises(TaskError, match="unknown task 'nope'"):
        make_task("nope", 0)


_OBJECTS_SCRIPT = """
from assistive_teleop.sim.pick_place import PickPlaceTask
t = PickPlaceTask(seed=0)
names = []
for s in range(6):
    t.reset(s)
    names.append(t.object_name + str(t.object_pose()[:2].round(4).tolist()))
print("|".join(names))
"""


@pytest.mark.slow
def test_pick_place_scene_does_not_depend_on_the_hash_seed() -> None:
    # robosuite's own single_object_mode=1 picks from a set of strings: its order follows PYTHONHASHSEED.
    outs = []
    for hash_seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=hash_seed)
        res = subprocess.run(
            [sys.executable, "-c", _OBJECTS_SCRIPT], env=env, capture_output=True, text=True, check=True
        )
        outs.append(res.stdout.strip().splitlines()[-1])
    assert outs[0] == outs[1]
    assert len(set(outs[0].split("|"))) > 1
