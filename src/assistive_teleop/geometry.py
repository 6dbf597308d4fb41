"""Quaternion and pose helpers (xyzw, w >= 0), box corners, cumulative corner distance and position tokens.

All functions are vectorised over leading dimensions and use numpy only; the model's loss has its own
torch twin of ``box_corners`` (``model/loss.py``), tested against this one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "box_corners",
    "corner_distance_steps",
    "cumulative_corner_distance",
    "pose_compose",
    "pose_inverse",
    "position_tokens",
    "quat_canonical",
    "quat_conjugate",
    "quat_from_rotvec",
    "quat_from_yaw",
    "quat_hemisphere",
    "quat_multiply",
    "quat_normalize",
    "quat_rotate",
    "quat_slerp",
    "quat_to_rotvec",
    "relative_pose",
    "yaw_of",
]

Array = NDArray[np.float64]

# The eight corners of a unit box centred at the origin, as signs (8, 3).
_CORNER_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)


def quat_normalize(q: ArrayLike) -> Array:
    """Unit quaternions (..., 4); raises on a zero quaternion rather than returning NaNs."""
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise ValueError("cannot normalise a zero quaternion")
    return q / n


def quat_canonical(q: ArrayLike) -> Array:
    """Unit quaternions (..., 4) with w >= 0: one label for the rotations q and -q."""
    q = quat_normalize(q)
    return np.where(q[..., 3:4] < 0, -q, q)


def quat_hemisphere(q: ArrayLike, reference: ArrayLike) -> Array:
    """Unit quaternions (..., 4) signed to lie in the hemisphere of ``reference`` (dot(q, reference) >= 0).

    For rotations that sit near w = 0, where ``quat_canonical`` would flip sign between neighbouring steps.
    """
    q = quat_normalize(q)
    return np.where(np.sum(q * np.asarray(reference, dtype=np.float64), axis=-1, keepdims=True) < 0, -q, q)


def quat_conjugate(q: ArrayLike) -> Array:
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def quat_multiply(a: ArrayLike, b: ArrayLike) -> Array:
    """Hamilton product a * b (xyzw): rotating by b first, then by a."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_rotvec(rv: ArrayLike) -> Array:
    """Rotation vectors (..., 3) (axis * angle) to canonical quaternions (..., 4)."""
    rv = np.asarray(rv, dtype=np.float64)
    angle = np.linalg.norm(rv, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle, with its limit 0.5 at angle -> 0
    k = np.where(angle > 1e-8, np.sin(half) / np.maximum(angle, 1e-12), 0.5 - angle**2 / 48.0)
    return quat_canonical(np.concatenate([rv * k, np.cos(half)], axis=-1))


def quat_to_rotvec(q: ArrayLike) -> Array:
    """Unit quaternions (..., 4) to rotation vectors (..., 3) with angle in [0, pi]."""
    q = quat_canonical(q)
    u = q[..., :3]
    s = np.linalg.norm(u, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:4])
    k = np.where(s > 1e-8, angle / np.maximum(s, 1e-12), 2.0)
    return u * k


def quat_from_yaw(yaw: ArrayLike) -> Array:
    """Rotations about world z by ``yaw`` radians, (...,) -> (..., 4)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    z = np.zeros_like(yaw)
    return quat_canonical(np.stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1))


def yaw_of(q: ArrayLike) -> Array:
    """Yaw (rotation about world z, radians) of the x axis of each rotation q (..., 4)."""
    x_axis = quat_rotate(q, np.array([1.0, 0.0, 0.0]))
    return np.arctan2(x_axis[..., 1], x_axis[..., 0])


def quat_slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Array:
    """Spherical interpolation from a to b at fraction t (broadcast); takes the short way round."""
    a = quat_normalize(a)
    b = quat_normalize(b)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    near = sin_t < 1e-6
    wa = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(near, 1.0, sin_t))
    wb = np.where(near, t, np.sin(t * theta) / np.where(near, 1.0, sin_t))
    return quat_canonical(wa * a + wb * b)


def pose_inverse(pose: ArrayLike) -> Array:
    """Inverse of poses (..., 7) = [position, xyzw]."""
    pose = np.asarray(pose, dtype=np.float64)
    q_inv = quat_conjugate(quat_normalize(pose[..., 3:]))
    return np.concatenate([-quat_rotate(q_inv, pose[..., :3]), quat_canonical(q_inv)], axis=-1)


def pose_compose(a: ArrayLike, b: ArrayLike) -> Array:
    """a ∘ b: the pose b (expressed in frame a) in a's parent frame. (..., 7) each."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    qa = quat_normalize(a[..., 3:])
    pos = a[..., :3] + quat_rotate(qa, b[..., :3])
    return np.concatenate([pos, quat_canonical(quat_multiply(qa, b[..., 3:]))], axis=-1)


def relative_pose(reference: ArrayLike, pose: ArrayLike) -> Array:
    """``pose`` expressed in the frame of ``reference`` (both world frame, (..., 7))."""
    return pose_compose(pose_inverse(reference), pose)


def box_corners(pose: ArrayLike, extents: ArrayLike) -> Array:
    """World positions (..., 8, 3) of the corners of a box with full side lengths ``extents`` (..., 3) at ``pose``."""
    pose = np.asarray(pose, dtype=np.float64)
    half = 0.5 * np.asarray(extents, dtype=np.float64)[..., None, :]  # (..., 1, 3)
    local = _CORNER_SIGNS * half  # (..., 8, 3)
    q = quat_normalize(pose[..., None, 3:])  # (..., 1, 4)
    return pose[..., None, :3] + quat_rotate(q, local)


def corner_distance_steps(poses: ArrayLike, extents: ArrayLike) -> Array:
    """Per-step corner travel d_t = sum_j ||c_{j,t} - c_{j,t-1}|| for poses (T, 7); d_0 = 0. Returns (T,)."""
    c = box_corners(poses, extents)  # (T, 8, 3)
    steps = np.linalg.norm(np.diff(c, axis=0), axis=-1).sum(axis=-1)  # (T-1,)
    return np.concatenate([np.zeros(1), steps])


def cumulative_corner_distance(poses: ArrayLike, extents: ArrayLike, start: float = 0.0) -> Array:
    """The paper's n_t before quantisation: corner travel summed from the episode's first step, (T,).

    ``start`` continues a sum from an earlier part of the same episode (a streaming history).
    """
    return start + np.cumsum(corner_distance_steps(poses, extents))


def position_tokens(cumulative: ArrayLike, resolution: float, num_tokens: int) -> NDArray[np.int64]:
    """Quantise cumulative corner distance (metres) into tokens 0 .. num_tokens - 1 (clipped at the top)."""
    if resolution <= 0:
        raise ValueError(f"resolution must be positive, got {resolution}")
    idx = np.floor(np.asarray(cumulative, dtype=np.float64) / resolution)
    return np.clip(idx, 0, num_tokens - 1).astype(np.int64)
