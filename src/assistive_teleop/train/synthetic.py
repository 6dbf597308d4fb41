"""Synthetic pick-and-place episodes (smooth EE paths, one object, one goal) for tests and benchmarks.

Not a task: no physics. The end effector moves from a start pose to a randomly placed object, closes the
gripper, carries the object to a randomly placed goal and opens. Speeds, waypoints and yaws vary per seed,
so a forecaster has something to learn that depends on the object inputs.
"""

from __future__ import annotations

import numpy as np

from assistive_teleop import geometry, spec
from assistive_teleop.data.episode import Episode

__all__ = ["synthetic_episode", "synthetic_episodes"]


def _segment(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """n points from a to b (exclusive of b) with a smooth (cosine) velocity profile, (n, d)."""
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n, endpoint=False))[:, None]
    return a + s * (b - a)


def synthetic_episode(seed: int, task: str = "synthetic") -> Episode:
    rng = np.random.default_rng(seed)
    start = np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.05, 0.05, 3)
    obj = np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15), 0.82])
    goal = np.array([rng.uniform(-0.2, 0.2), rng.uniform(0.15, 0.3), 0.82])
    yaw0, yaw_obj = rng.uniform(-0.3, 0.3), rng.uniform(-0.8, 0.8)
    speed = rng.uniform(0.8, 1.25)
    n = [int(speed * k) for k in (50, 25, 12, 15, 60, 20, 12, 20)]
    above_obj, above_goal = obj + [0, 0, 0.12], goal + [0, 0, 0.15]
    way = [
        start,
        above_obj,
        obj,
        obj,
        above_obj + [0, 0, 0.05],
        above_goal,
        goal + [0, 0, 0.03],
        goal + [0, 0, 0.03],
        above_goal,
    ]
    pos = np.concatenate([_segment(way[i], way[i + 1], n[i]) for i in range(len(n))])  # (T, 3)
    yaw_way = [yaw0, yaw_obj, yaw_obj, yaw_obj, yaw_obj, yaw_obj + 0.3, yaw_obj + 0.3, yaw_obj + 0.3, yaw0]
    yaw = np.concatenate([_segment(np.array([yaw_way[i]]), np.array([yaw_way[i + 1]]), n[i]) for i in range(len(n))])[
        :, 0
    ]
    pos = pos + rng.normal(0.0, 0.0005, pos.shape)
    down = np.array([1.0, 0.0, 0.0, 0.0])  # gripper pointing down
    quat = geometry.quat_canonical(geometry.quat_multiply(geometry.quat_from_yaw(yaw), down))  # (T, 4)
    ee = np.concatenate([pos, quat], axis=1)  # (T, 7)
    T = len(ee)
    # Gripper: close after reaching the object, open at the goal; the state lags the command by a few steps.
    t_close, t_open = sum(n[:3]), sum(n[:7])
    cmd = np.zeros(T)
    cmd[t_close:t_open] = 1.0
    grip = np.convolve(np.concatenate([np.zeros(5), cmd]), np.ones(6) / 6, mode="valid")[:T]
    # Object: at rest, then carried with the end effector, then left at the goal.
    obj_world = np.tile(np.concatenate([obj, geometry.quat_from_yaw(yaw_obj)]), (T, 1))
    grasp = geometry.relative_pose(ee[t_close + 5], obj_world[0])
    carried = geometry.pose_compose(ee[t_close + 5 : t_open + 5], grasp)
    obj_world[t_close + 5 : t_open + 5] = carried
    obj_world[t_open + 5 :] = carried[-1]
    goal_world = np.tile(np.concatenate([goal, [0.0, 0.0, 0.0, 1.0]]), (T, 1))
    rel = np.stack([geometry.relative_pose(ee, obj_world), geometry.relative_pose(ee, goal_world)], axis=1)  # (T, 2, 7)
    state = np.stack([spec.pack_state(ee[t], grip[t], rel[t]) for t in range(T)])
    target = np.concatenate([ee[1:], ee[-1:]])  # the next pose is the target
    action = np.stack([spec.pack_action(target[t], cmd[t]) for t in range(T)])
    mask = np.zeros((T, spec.NUM_SLOTS), dtype=bool)
    mask[:, :2] = True
    extents = np.full((spec.NUM_SLOTS, 3), 0.05)
    extents[1] = (0.2, 0.2, 0.05)
    return Episode(
        task=task,
        robot="Panda",
        seed=seed,
        state_vec=state,
        action_vec=action,
        object_mask=mask,
        action_mode=np.full(T, spec.ActionMode.DEMO, dtype=np.int8),
        sim_states=np.zeros((T, 1)),
        env_actions=np.zeros((T, 7)),
        entity_extents=extents,
        success=True,
    )


def synthetic_episodes(n: int, seed: int = 0) -> list[Episode]:
    return [synthetic_episode(seed * 100_003 + i) for i in range(n)]
