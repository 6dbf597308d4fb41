"""spec.py: the state/action layout, pack/unpack by name, task specs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from assistive_teleop import spec
from assistive_teleop.errors import SpecError

floats = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(
    arrays(np.float64, 7, elements=floats),
    st.floats(0, 1),
    st.integers(0, spec.NUM_SLOTS).flatmap(lambda k: arrays(np.float64, (k, 7), elements=floats)),
)
def test_state_pack_unpack_round_trip(ee: np.ndarray, grip: float, objs: np.ndarray) -> None:
    s = spec.pack_state(ee, grip, objs)
    assert s.shape == (spec.STATE_DIM,) == (36,)
    u = spec.unpack_state(s)
    np.testing.assert_array_equal(u["ee_pose"], ee)
    assert u["gripper"][0] == grip
    np.testing.assert_array_equal(u["objects"][: len(objs)], objs)
    assert np.all(u["objects"][len(objs) :] == 0)  # empty slots are zero-filled
    for k in range(len(objs)):
        np.testing.assert_array_equal(s[spec.object_slice(k)], objs[k])


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (3, 7), elements=floats), arrays(np.float64, 3, elements=st.floats(0, 1)))
def test_action_pack_unpack_batched(poses: np.ndarray, grips: np.ndarray) -> None:
    acts = np.stack([spec.pack_action(p, g) for p, g in zip(poses, grips, strict=True)])
    u = spec.unpack_action(acts)  # batched over the leading dimension
    np.testing.assert_array_equal(u["target_pose"], poses)
    np.testing.assert_array_equal(u["gripper_cmd"][:, 0], grips)


def test_layout_errors_name_the_problem() -> None:
    with pytest.raises(SpecError, match="ee_pose must have last dimension 7"):
        spec.pack_state(np.zeros(6), 0.0)
    with pytest.raises(SpecError, match="at most 4 slots"):
        spec.pack_state(np.zeros(7), 0.0, np.zeros((5, 7)))
    with pytest.raises(SpecError, match="state must have last dimension 36"):
        spec.unpack_state(np.zeros(35))
    with pytest.raises(SpecError, match="slot 4 out of range"):
        spec.object_slice(4)


def test_task_spec_mask_extents_and_validation() -> None:
    s = spec.TaskSpec("t", "d", ("a", "b"), ((0.1, 0.2, 0.3), (0.4, 0.5, 0.6)), 10, "none", 1)
    np.testing.assert_array_equal(s.object_mask, [True, True, False, False])
    np.testing.assert_allclose(s.slot_extents[:2], [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    with pytest.raises(SpecError, match="2 entities but 1 box extents"):
        spec.TaskSpec("t", "d", ("a", "b"), ((0.1, 0.2, 0.3),), 10, "none", 1)
    with pytest.raises(SpecError, match="at most 4 fit"):
        spec.TaskSpec("t", "d", tuple("abcde"), ((0.1, 0.1, 0.1),) * 5, 10, "none", 1)
