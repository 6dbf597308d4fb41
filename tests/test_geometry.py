"""Property tests of geometry.py against scipy's Rotation (an independent implementation)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation, Slerp

from assistive_teleop import geometry as geo
from assistive_teleop import spec

settings.register_profile("geometry", max_examples=60, deadline=None)
settings.load_profile("geometry")

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, 3, elements=st.floats(-2.0, 2.0, allow_nan=False))


@st.composite
def quats(draw: st.DrawFn) -> np.ndarray:
    q = draw(arrays(np.float64, 4, elements=finite))
    if np.linalg.norm(q) < 1e-3:
        q = np.array([0.0, 0.0, 0.0, 1.0])
    return q / np.linalg.norm(q)


@st.composite
def poses(draw: st.DrawFn) -> np.ndarray:
    return np.concatenate([draw(vec3), draw(quats())])


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-9) -> bool:
    return bool(abs(abs(float(np.dot(a, b))) - 1.0) < atol)


@given(quats(), quats())
def test_multiply_matches_scipy(a: np.ndarray, b: np.ndarray) -> None:
    want = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    assert same_rotation(geo.quat_multiply(a, b), want)


@given(quats(), vec3)
def test_rotate_matches_scipy(q: np.ndarray, v: np.ndarray) -> None:
    np.testing.assert_allclose(geo.quat_rotate(q, v), Rotation.from_quat(q).apply(v), atol=1e-9)


@given(quats())
def test_rotvec_round_trip_matches_scipy(q: np.ndarray) -> None:
    rv = geo.quat_to_rotvec(q)
    assert np.linalg.norm(rv) <= np.pi + 1e-9
    assert same_rotation(Rotation.from_rotvec(rv).as_quat(), q)
    assert same_rotation(geo.quat_from_rotvec(rv), q)


@given(arrays(np.float64, 3, elements=st.floats(-3.0, 3.0, allow_nan=False)))
def test_from_rotvec_matches_scipy(rv: np.ndarray) -> None:
    assert same_rotation(geo.quat_from_rotvec(rv), Rotation.from_rotvec(rv).as_quat())


@given(quats())
def test_canonical_has_nonnegative_w_and_same_rotation(q: np.ndarray) -> None:
    c = geo.quat_canonical(q)
    assert c[3] >= 0
    assert same_rotation(c, q)
    if abs(q[3]) > 1e-9:  # at w == 0 both q and -q have w >= 0: the label is not unique there
        np.testing.assert_allclose(geo.quat_canonical(-q), c, atol=1e-12)


@given(quats(), quats(), st.floats(0.0, 1.0))
def test_slerp_matches_scipy(a: np.ndarray, b: np.ndarray, t: float) -> None:
    # Rotations half a turn apart have two equally short paths between them; either answer is right there.
    assume(abs(np.dot(a / np.linalg.norm(a), b / np.linalg.norm(b))) > 1e-6)
    want = Slerp([0.0, 1.0], Rotation.from_quat([a, b]))([t]).as_quat()[0]
    assert same_rotation(geo.quat_slerp(a, b, t), want, atol=1e-7)


@given(poses(), poses())
def test_relative_pose_matches_scipy(ref: np.ndarray, pose: np.ndarray) -> None:
    r_ref = Rotation.from_quat(ref[3:])
    rel = geo.relative_pose(ref, pose)
    np.testing.assert_allclose(rel[:3], r_ref.inv().apply(pose[:3] - ref[:3]), atol=1e-9)
    assert same_rotation(rel[3:], (r_ref.inv() * Rotation.from_quat(pose[3:])).as_quat())
    np.testing.assert_allclose(geo.pose_compose(ref, rel)[:3], pose[:3], atol=1e-9)


@given(poses(), arrays(np.float64, 3, elements=st.floats(0.01, 0.5)))
def test_box_corners_match_scipy(pose: np.ndarray, ext: np.ndarray) -> None:
    c = geo.box_corners(pose, ext)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    want = pose[:3] + Rotation.from_quat(pose[3:]).apply(signs * ext / 2)
    np.testing.assert_allclose(c, want, atol=1e-9)
    # q and -q give the same corners (why the corner loss needs no sign handling)
    flipped = np.concatenate([pose[:3], -pose[3:]])
    np.testing.assert_allclose(geo.box_corners(flipped, ext), c, atol=1e-9)


def test_cumulative_corner_distance_of_a_translation() -> None:
    # A box moving 1 cm per step along x: each of the 8 corners moves 1 cm, so n_t grows 8 cm per step.
    poses_ = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (5, 1))
    poses_[:, 0] = np.arange(5) * 0.01
    d = geo.cumulative_corner_distance(poses_, (0.1, 0.1, 0.1))
    np.testing.assert_allclose(d, [0.0, 0.08, 0.16, 0.24, 0.32], atol=1e-12)
    np.testing.assert_allclose(geo.cumulative_corner_distance(poses_, (0.1, 0.1, 0.1), start=1.0), d + 1.0)


@given(
    arrays(np.float64, (6, 7), elements=st.floats(-1, 1, allow_nan=False)).filter(
        lambda a: bool(np.all(np.linalg.norm(a[:, 3:], axis=1) > 1e-2))
    )
)
def test_cumulative_corner_distance_is_monotone_and_split_invariant(p: np.ndarray) -> None:
    d = geo.cumulative_corner_distance(p, (0.1, 0.1, 0.1))
    assert d[0] == 0.0 and np.all(np.diff(d) >= -1e-12)
    # Streaming: continuing from the sum of the first part gives the same totals.
    tail = geo.cumulative_corner_distance(p[2:], (0.1, 0.1, 0.1), start=d[2])
    np.testing.assert_allclose(tail, d[2:], atol=1e-9)


@given(arrays(np.float64, 20, elements=st.floats(0.0, 10.0, allow_nan=False)), st.floats(0.01, 1.0))
def test_position_tokens_quantise_and_clip(c: np.ndarray, res: float) -> None:
    tok = geo.position_tokens(c, res, 50)
    assert tok.dtype == np.int64 and tok.min() >= 0 and tok.max() <= 49
    unclipped = np.floor(c / res)
    np.testing.assert_array_equal(tok[unclipped < 49], unclipped[unclipped < 49])
    assert np.all(tok[unclipped >= 49] == 49)


def test_position_tokens_refuse_nonpositive_resolution() -> None:
    with pytest.raises(ValueError, match="resolution must be positive"):
        geo.position_tokens([0.1], 0.0, 10)


def test_normalize_refuses_zero_quaternion() -> None:
    with pytest.raises(ValueError, match="zero quaternion"):
        geo.quat_normalize([0.0, 0.0, 0.0, 0.0])


@given(st.floats(-np.pi + 1e-6, np.pi - 1e-6))
def test_yaw_round_trip(yaw: float) -> None:
    assert abs(float(geo.yaw_of(geo.quat_from_yaw(yaw))) - yaw) < 1e-9


def test_quat_hemisphere_keeps_the_rotation_and_signs_by_the_reference():
    rng = np.random.default_rng(0)
    q = geo.quat_normalize(rng.normal(size=(64, 4)))
    ref = np.array(spec.OBJECT_QUAT_REF)
    h = geo.quat_hemisphere(q, ref)
    assert np.all(h @ ref >= 0)
    np.testing.assert_allclose(np.abs(np.sum(h * q, axis=-1)), 1.0, atol=1e-12)  # same rotation (q or -q)
    # Near w = 0 (a down-pointing gripper) w >= 0 flips between neighbours; the hemisphere rule does not.
    a = np.array([0.70, 0.71, 0.0, 0.01])
    b = np.array([0.70, 0.71, 0.0, -0.01])
    assert np.linalg.norm(geo.quat_canonical(a) - geo.quat_canonical(b)) > 1.0
    assert np.linalg.norm(geo.quat_hemisphere(a, ref) - geo.quat_hemisphere(b, ref)) < 0.05
