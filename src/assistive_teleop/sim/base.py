"""The task interface every simulated task implements, on top of a robosuite environment.

A ``Task`` owns one robosuite environment driven by absolute world-frame end-effector targets (OSC_POSE,
``input_type="absolute"``, ``input_ref_frame="world"``) and speaks only in ``spec.py`` vectors:
``reset() -> state``, ``step(action) -> state``, ``observe()``, ``success()``, sim-state get/set.
Subclasses say how to build their environment, where their entities are and when they succeeded.
"""

from __future__ import annotations

import json
import logging
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.errors import SimulationError, SpecError

__all__ = ["CONTROL_FREQ", "SuccessClock", "Task", "absolute_pose_controller"]

CONTROL_FREQ = 20  # Hz; one action per 0.05 s (docs/DESIGN.md)

FloatArray = NDArray[np.float64]


def _quiet_robosuite() -> None:
    # robosuite logs a warning per missing body part of every robot it builds; keep errors. Its logger is
    # configured when robosuite is imported, so import it first.
    import robosuite  # noqa: F401

    logging.getLogger("robosuite_logs").setLevel(logging.ERROR)


def absolute_pose_controller(robot: str) -> dict[str, Any]:
    """robosuite's BASIC composite controller for ``robot`` with its arm on absolute world-frame pose targets."""
    _quiet_robosuite()
    from robosuite.controllers import load_composite_controller_config

    cfg: dict[str, Any] = load_composite_controller_config(controller="BASIC", robot=robot)
    arm = cfg["body_parts"]["right"]
    arm["input_type"] = "absolute"
    arm["input_ref_frame"] = "world"
    return cfg


class SuccessClock:
    """The stop rule every episode shares (expert, autonomous, assisted): success must hold ``settle_steps`` steps
    in a row. robosuite's checks can flicker true mid-motion (PickPlace counts an object as placed once the hand
    is 7 cm away, which a slipping grasp reaches while lowering), and a task is done when it stays done."""

    def __init__(self, settle_steps: int = 10) -> None:
        self.settle_steps = settle_steps
        self.success_step: int | None = None  # first step of the current unbroken run of success

    def tick(self, success: bool, step: int) -> bool:
        """Record the success check after ``step`` steps; True when the episode should stop."""
        if not success:
            self.success_step = None
            return False
        if self.success_step is None:
            self.success_step = step
        return step >= self.success_step + self.settle_steps


class Task(ABC):
    """One simulated task instance. ``make_task(name, seed)`` builds it; ``reset()`` lays the seed's scene."""

    spec: ClassVar[spec.TaskSpec]
    robots_supported: ClassVar[tuple[str, ...]] = ("Panda",)

    def __init__(self, seed: int, robot: str = "Panda") -> None:
        _quiet_robosuite()
        self.robot = robot
        self.seed = int(seed)
        self.env = self._build_env(robot, self.seed)
        self._robot = self.env.robots[0]
        self._arm = self._robot.arms[0]
        self._grip_site = self._robot.eef_site_id[self._arm]
        self._finger_qpos_idx, self._finger_range = self._finger_joints()
        self._last_target: FloatArray | None = None
        self._reset_rng(self.seed)
        self.env.reset()

    # ---- what subclasses provide -------------------------------------------------------------------------

    @abstractmethod
    def _build_env(self, robot: str, seed: int) -> Any:
        """Construct the robosuite environment (use ``self._env_kwargs(robot, seed)`` for the shared settings)."""

    @abstractmethod
    def entity_poses(self) -> FloatArray:
        """World poses (k, 7) of the task's entities in ``spec.entities`` order."""

    @abstractmethod
    def success(self) -> bool:
        """Whether the task is solved in the current simulator state."""

    def goal_markers(self) -> dict[str, FloatArray]:
        """World positions (3,) of goals a person must see that no geom of the scene shows, by label (the app
        draws a sphere at each). None by default: the slot, drawer, peg or mouth is there to see."""
        return {}

    def episode_attrs(self) -> dict[str, Any]:
        """Extra per-episode facts recorded at the end of an episode (e.g. a second success criterion)."""
        return {}

    def _placement_samplers(self) -> list[Any]:
        """The placement samplers whose random draws lay out a scene; they get the episode's generator."""
        sampler = getattr(self.env, "placement_initializer", None)
        out: list[Any] = []
        stack = [sampler] if sampler is not None else []
        while stack:
            s = stack.pop()
            out.append(s)
            stack.extend(getattr(s, "samplers", {}).values())
        return out

    # ---- shared construction -------------------------------------------------------------------------------

    def _env_kwargs(self, robot: str, seed: int) -> dict[str, Any]:
        return dict(
            robots=robot,
            controller_configs=absolute_pose_controller(robot),
            has_renderer=False,
            has_offscreen_renderer=False,
            use_camera_obs=False,
            use_object_obs=True,
            control_freq=CONTROL_FREQ,
            horizon=self.spec.horizon,
            ignore_done=True,
            hard_reset=False,  # rebuilding the MJCF on every reset costs ~0.5 s and changes nothing we randomise
            seed=seed,
        )

    def _reset_rng(self, seed: int) -> None:
        # robosuite draws robot init noise and object placement from env.rng; the samplers keep their own
        # reference, so both are replaced to make the scene a function of the seed alone.
        rng = np.random.default_rng(seed)
        self.env.rng = rng
        for s in self._placement_samplers():
            s.rng = rng
        self.rng = np.random.default_rng([seed, 1])  # for task-side draws (e.g. an itch location)

    def _finger_joints(self) -> tuple[NDArray[np.int64], tuple[float, float]]:
        model = self.env.sim.model
        gripper = self._robot.gripper[self._arm]
        joints = [j for j in gripper.joints if model.joint_name2id(j) >= 0]
        if len(joints) < 2:
            raise SimulationError(f"gripper of {self.robot} has {len(joints)} finger joints; expected two")
        ids = [model.joint_name2id(j) for j in joints[:2]]
        qpos_idx = np.array([model.jnt_qposadr[i] for i in ids])
        (lo0, hi0), (lo1, hi1) = (self._driven_range(i) for i in ids)
        return qpos_idx, (float(lo0 - hi1), float(hi0 - lo1))  # (closed, open) finger separation

    def _driven_range(self, joint_id: int) -> tuple[float, float]:
        # The reachable finger range is the joint range cut by its position servo's control range: Sawyer's
        # Rethink fingers have joint limits wider than their servos reach, so "open" would never read 0.
        model = self.env.sim.model
        lo, hi = (float(v) for v in model.jnt_range[joint_id])
        for a in range(model.nu):
            is_joint = model.actuator_trntype[a] == 0  # mjTRN_JOINT
            if is_joint and model.actuator_trnid[a, 0] == joint_id and model.actuator_ctrllimited[a]:
                clo, chi = (float(v) for v in model.actuator_ctrlrange[a])
                lo, hi = max(lo, clo), min(hi, chi)
        return lo, hi

    # ---- the interface --------------------------------------------------------------------------------------

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def horizon(self) -> int:
        return self.spec.horizon

    @property
    def object_mask(self) -> NDArray[np.bool_]:
        return self.spec.object_mask

    @property
    def sim(self) -> Any:
        """robosuite's MjSim (``.model._model`` / ``.data._data`` are the raw MuJoCo structs)."""
        return self.env.sim

    def reset(self, seed: int | None = None) -> FloatArray:
        """Lay out the scene of ``seed`` (default: this task's seed) and return the first state vector."""
        if seed is not None:
            self.seed = int(seed)
        self._reset_rng(self.seed)
        self.env.reset()
        self._on_reset()
        self._last_target = None
        return self.observe()

    def _on_reset(self) -> None:
        """Hook for task-side randomisation after robosuite's reset."""

    def ee_pose(self) -> FloatArray:
        """World pose (7,) of the grip site, the frame the controller tracks."""
        return self.site_pose(self._grip_site)

    def body_pose(self, body_id: int) -> FloatArray:
        """World pose (7,) of a MuJoCo body: position + canonical xyzw quaternion."""
        data = self.env.sim.data
        return np.concatenate(
            [np.array(data.body_xpos[body_id]), geo.quat_canonical(np.roll(data.body_xquat[body_id], -1))]
        )

    def body_point(self, body_id: int, offset: NDArray[np.floating]) -> FloatArray:
        """World position (3,) of a point fixed in a body's frame (a tool tip, a straw tip)."""
        pose = self.body_pose(body_id)
        return pose[:3] + geo.quat_rotate(pose[3:], offset)

    def site_pose(self, site_id: int) -> FloatArray:
        """World pose (7,) of a MuJoCo site: position + canonical xyzw quaternion."""
        data = self.env.sim.data
        mat = np.array(data.site_xmat[site_id]).reshape(3, 3)
        return np.concatenate([np.array(data.site_xpos[site_id]), _mat_to_quat(mat)])

    def arm_joint_margins(self) -> FloatArray:
        """Radians (one per arm joint) from each joint's position to its nearer limit: 0 at a limit, inf for a joint
        without limits. Read from the model each call (a robosuite reset may rebuild the simulator)."""
        model, data = self.env.sim.model, self.env.sim.data
        out = []
        for name in self._robot.robot_joints:
            j = model.joint_name2id(name)
            if not model.jnt_limited[j]:
                out.append(np.inf)
                continue
            q, (lo, hi) = float(data.qpos[model.jnt_qposadr[j]]), model.jnt_range[j]
            out.append(min(q - float(lo), float(hi) - q))
        return np.asarray(out, dtype=np.float64)

    def gripper_state(self) -> float:
        """0 fully open .. 1 fully closed, from the finger separation."""
        q = self.env.sim.data.qpos[self._finger_qpos_idx]
        closed, opened = self._finger_range
        return float(np.clip((opened - (q[0] - q[1])) / (opened - closed), 0.0, 1.0))

    def observe(self) -> FloatArray:
        """The state vector (36,) of spec.py."""
        ee = self.ee_pose()
        ents = self.entity_poses()
        rel = None
        if len(ents):
            # geo.relative_pose(ee, ents), using the rotation matrix MuJoCo already has for the site (cheaper).
            rot = np.array(self.env.sim.data.site_xmat[self._grip_site]).reshape(3, 3)
            q = geo.quat_multiply(geo.quat_conjugate(ee[3:]), ents[:, 3:])
            rel = np.concatenate([(ents[:, :3] - ee[:3]) @ rot, geo.quat_hemisphere(q, spec.OBJECT_QUAT_REF)], axis=1)
        state = spec.pack_state(ee, self.gripper_state(), rel)
        if not np.all(np.isfinite(state)):
            raise SimulationError(
                f"{self.name}: the simulator returned a non-finite state (seed {self.seed}); the episode cannot "
                "go on. Reset the task; if it repeats, report the seed and the last actions."
            )
        return state

    def hold_action(self) -> FloatArray:
        """An action that keeps the arm where it is: target = current pose, gripper as last commanded."""
        grip = 1.0 if self.gripper_state() > 0.5 else 0.0
        if self._last_target is not None:
            grip = float(self._last_target[7])
        return spec.pack_action(self.ee_pose(), grip)

    def step(self, action: NDArray[np.floating]) -> FloatArray:
        """Execute one 20 Hz control step towards an absolute target (8,) and return the new state vector."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (spec.ACTION_DIM,):
            raise SpecError(f"action must have shape ({spec.ACTION_DIM},), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise SpecError(f"action contains NaN or inf: {action.tolist()}; refusing to send it to the simulator")
        self.env.step(self._to_robosuite(action))
        # mj_step leaves positions (xpos, site_xpos) one substep behind qpos; recompute them so the state
        # observed now is exactly the one a replay of the stored sim state gives.
        self.env.sim.forward()
        self._last_target = action
        return self.observe()

    def _to_robosuite(self, action: FloatArray) -> FloatArray:
        q = geo.quat_normalize(action[3:7])
        grip = 1.0 if action[7] >= 0.5 else -1.0
        return np.concatenate([action[:3], geo.quat_to_rotvec(q), [grip]])

    def get_sim_state(self) -> FloatArray:
        """The simulator's flattened state (time, qpos, qvel), as robosuite and robomimic store it."""
        return np.array(self.env.sim.get_state().flatten())

    def set_sim_state(self, state: NDArray[np.floating]) -> FloatArray:
        """Restore a flattened simulator state and return the state vector there."""
        self.env.sim.set_state_from_flattened(np.asarray(state, dtype=np.float64))
        self.env.sim.forward()
        self._last_target = None
        return self.observe()

    def model_xml(self) -> str:
        """The MJCF of the current scene (robomimic's per-demo ``model_file``)."""
        return str(self.env.sim.model.get_xml())

    def env_args(self) -> dict[str, Any]:
        """robomimic's ``env_args`` description of this environment."""
        return {
            "env_name": type(self.env).__name__,
            "type": 1,  # robomimic EnvType.ROBOSUITE_TYPE
            "env_kwargs": {
                "robots": [self.robot],
                "controller_configs": self._env_kwargs(self.robot, self.seed)["controller_configs"],
                "control_freq": CONTROL_FREQ,
                "has_renderer": False,
                "has_offscreen_renderer": False,
                "use_camera_obs": False,
                "use_object_obs": True,
            },
            "assistive_teleop_task": self.name,
        }

    def env_args_json(self) -> str:
        return json.dumps(self.env_args())

    def close(self) -> None:
        self.env.close()

    def __enter__(self) -> Task:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _mat_to_quat(mat: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) to a canonical xyzw quaternion."""
    import mujoco  # one C call; scipy's Rotation costs more than the rest of observe() per step

    q_wxyz = np.empty(4)
    mujoco.mju_mat2Quat(q_wxyz, np.ascontiguousarray(mat, dtype=np.float64).ravel())
    return geo.quat_canonical(np.roll(q_wxyz, -1))
