"""The tele-op session: who drives (robot or human), what is recorded, and when the arm must hold still.

A ``TeleopSession`` owns one task, one robot policy (the ``ForecastController`` of ``forecast/rollout.py``, or a
scripted expert standing in for it) and one episode store. Every 20 Hz ``tick()`` picks the action:

- **robot mode**: the policy's next action (it re-forecasts every T_e steps, paper §4.2);
- **human mode**: the operator's absolute target pose (browser gizmo, SpaceMouse), approached at a bounded
  speed, with the gripper as the operator last toggled it;
- **held** (paused, the controlling browser left, or the policy raised): ``task.hold_action()`` — target =
  current pose — so the arm never executes stale actions. Held steps move the simulator but are not recorded.

Every executed step is recorded with its ``action_mode`` (0 robot, 1 human) and also fed to the policy's history,
so that after a hand-back the forecast resumes from the real past. An episode ends by Save (or automatically a
few steps after success, or at the horizon) and is appended to the store. The episode in flight is journalled
to ``<store>.inflight.npz`` every ``journal_every`` steps by a background thread (written to a temporary file and
renamed, so a journal on disk is always whole); if the server dies, the next session on the same store appends
it with ``attrs["incomplete"] = True``.

Operator input is checked before it reaches the simulator: non-finite or malformed poses are refused, targets
inside ``Workspace.refuse_margin`` of the workspace box are clamped into it, targets further out are refused.

Threading: the session has one lock; ``ControlLoop`` calls ``tick()`` from its own 20 Hz thread, the UI calls
the operator methods from its callback threads and reads ``view()`` snapshots.
"""

from __future__ import annotations

import contextlib
import inspect
import json
import logging
import os
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from assistive_teleop import geometry as geo
from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.errors import CheckpointError, DatasetError, TeleopInputError
from assistive_teleop.experts.base import ScriptedExpert
from assistive_teleop.experts.rollout import EpisodeRecorder
from assistive_teleop.sim.base import CONTROL_FREQ, Task
from assistive_teleop.teleop.help import AskForHelp

__all__ = [
    "ControlLoop",
    "ExpertPolicy",
    "ForecastPolicy",
    "ForecastView",
    "Mode",
    "RobotPolicy",
    "SessionConfig",
    "SessionView",
    "TeleopSession",
    "Workspace",
    "default_checkpoint",
    "load_forecast_policy",
    "recover_inflight",
    "resolve_checkpoint",
]

log = logging.getLogger(__name__)
FloatArray = NDArray[np.float64]
DT = 1.0 / CONTROL_FREQ
LOCAL = None  # client id of in-process callers (tests, the simulated operator, the benchmark): always in control


class Mode(StrEnum):
    ROBOT = "robot"
    HUMAN = "human"


# ---- the robot side ----------------------------------------------------------------------------------------


class ForecastView(Protocol):
    """What the session reads of a forecast (``ForecastController.last_forecast``)."""

    states: NDArray[np.floating]  # (T_f, 36) absolute world poses
    actions: NDArray[np.floating]  # (T_f, 8)
    latency_ms: float


class RobotPolicy(Protocol):
    """The robot side of the arbitration: ``forecast.rollout.ForecastController`` or a stand-in."""

    def reset(self, task: Task) -> None: ...
    def act(self, task: Task) -> NDArray[np.floating]: ...
    def record(self, state: NDArray[np.floating], action: NDArray[np.floating]) -> None: ...
    def replan(self) -> None: ...

    driver: str  # who drives, as the panel says: "forecast", "scripted expert"

    @property
    def last_forecast(self) -> Any: ...


class ExpertPolicy:
    """A scripted expert in the robot's seat (no checkpoint needed): it replans from the scene after a hand-back.

    It shows no forecast; it exists so the app, its tests and the benchmark run before a checkpoint does.
    """

    driver = "scripted expert"  # what the panel says drives in robot mode

    def __init__(self, expert: ScriptedExpert) -> None:
        self.expert = expert
        self._replan = False

    @property
    def last_forecast(self) -> None:
        return None

    def reset(self, task: Task) -> None:
        self.expert.reset(task)
        self._replan = False

    def act(self, task: Task) -> FloatArray:
        if self._replan:
            self.expert.reset(task)  # plans from the current scene, so it picks up where the human left it
            self._replan = False
        return np.asarray(self.expert.act(task), dtype=np.float64)

    def record(self, state: NDArray[np.floating], action: NDArray[np.floating]) -> None:
        pass  # closed-loop: it reads the scene, not a history

    def replan(self) -> None:
        self._replan = True


class ForecastPolicy:
    """``forecast.rollout.ForecastController`` in the session's robot seat.

    Besides acting, it can ``preview()``: refresh the forecast from the history while a human drives, so the
    operator sees the effect of a correction on the forecast before handing back (paper §1).
    """

    driver = "forecast"

    def __init__(self, controller: Any) -> None:
        self.controller = controller
        self._reset_takes_task = len(inspect.signature(controller.reset).parameters) >= 1

    @property
    def last_forecast(self) -> Any:
        return self.controller.last_forecast

    def reset(self, task: Task) -> None:
        if self._reset_takes_task:
            self.controller.reset(task)
        else:
            self.controller.reset()

    def act(self, task: Task) -> FloatArray:
        return np.asarray(self.controller.act(task), dtype=np.float64)

    def record(self, state: NDArray[np.floating], action: NDArray[np.floating]) -> None:
        self.controller.record(np.asarray(state, dtype=np.float64), np.asarray(action, dtype=np.float64))

    def replan(self) -> None:
        self.controller.replan()

    def preview(self) -> None:
        if len(self.controller.history) > 0:
            self.controller.forecast()


def default_checkpoint(task: str | None = None) -> Path:
    """The shipped CPU checkpoint of ``task``: ``checkpoints/cpu/<task>/`` of the repository this package is
    installed from (or ``checkpoints/cpu/`` itself when that holds a single checkpoint)."""
    root = Path(__file__).resolve().parents[3] / "checkpoints" / "cpu"
    if task is not None and (root / task).exists():
        return root / task
    return root if (root / "config.json").is_file() or task is None else root / task


def resolve_checkpoint(checkpoint: str | os.PathLike[str] | None, task: str | None = None) -> Path:
    """The checkpoint directory the app runs: ``checkpoint`` (default: the shipped CPU checkpoint of ``task``), a
    checkpoint, a training run, or with ``task`` a directory with one per task (``checkpoints/cpu``)."""
    path = Path(checkpoint) if checkpoint is not None else default_checkpoint(task)
    if not path.exists():
        raise CheckpointError(
            f"no checkpoint at {path}. Pass --checkpoint DIR (a directory written by `assistive-teleop train`), "
            "or run the app with --robot expert to let the scripted expert stand in for the forecaster."
        )
    from assistive_teleop.train.checkpoint import checkpoint_for

    return checkpoint_for(path, task) if task is not None and path.is_dir() else path


def load_forecast_policy(
    checkpoint: str | os.PathLike[str] | None,
    t_execute: int = spec.T_EXECUTE,
    task: str | None = None,
    uncertainty: bool = False,
    through_event: int | None = None,
) -> RobotPolicy:
    """The ``ForecastController`` over the forecaster in ``resolve_checkpoint(checkpoint, task)``.

    ``uncertainty``: the forecaster also estimates its spread (``Forecast.spread``: the tube, ask-for-help).
    ``through_event``: ``ForecastController``'s (None: the paper's loop).
    """
    path = resolve_checkpoint(checkpoint, task)
    from assistive_teleop.forecast.forecaster import Forecaster
    from assistive_teleop.forecast.rollout import ForecastController

    forecaster = Forecaster.load(path, uncertainty=uncertainty)
    return ForecastPolicy(ForecastController(forecaster, t_execute=t_execute, through_event=through_event))


# ---- configuration -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Workspace:
    """The box (world frame, metres) an operator's end-effector target must lie in.

    The default is the Stack table's reachable volume: 0.8 m x 0.8 m about the table centre (0, 0, 0.8) from
    its top surface (+5 mm, so the fingers cannot be driven into it) to 0.55 m above it. Targets up to
    ``refuse_margin`` outside the box are clamped onto it; targets further out are refused as input errors
    (a mis-dragged gizmo or a bad client), not silently moved.
    """

    lo: tuple[float, float, float] = (-0.40, -0.40, 0.805)
    hi: tuple[float, float, float] = (0.40, 0.40, 1.35)
    refuse_margin: float = 0.25

    def __post_init__(self) -> None:
        if not all(a < b for a, b in zip(self.lo, self.hi, strict=True)):
            raise TeleopInputError(f"workspace lo {self.lo} must be below hi {self.hi} on every axis")

    def check(self, pose: NDArray[np.floating]) -> FloatArray:
        """A safe copy of target ``pose`` (7,): position clamped into the box, quaternion normalised (w >= 0)."""
        pose = np.asarray(pose, dtype=np.float64)
        if pose.shape != (spec.POSE_DIM,):
            raise TeleopInputError(f"target pose must have shape (7,) (position + xyzw quaternion), got {pose.shape}")
        if not np.all(np.isfinite(pose)):
            raise TeleopInputError(f"target pose contains NaN or inf: {pose.tolist()}; refused")
        qn = float(np.linalg.norm(pose[3:]))
        if qn < 1e-6:
            raise TeleopInputError(f"target quaternion {pose[3:].tolist()} has zero length; refused")
        lo, hi = np.array(self.lo), np.array(self.hi)
        outside = float(np.max(np.maximum(lo - pose[:3], pose[:3] - hi)))
        if outside > self.refuse_margin:
            raise TeleopInputError(
                f"target position {np.round(pose[:3], 3).tolist()} is {outside:.2f} m outside the workspace box "
                f"{self.lo}..{self.hi} (more than {self.refuse_margin} m); refused. Drag the gizmo back to the table."
            )
        return self.clamp(pose)

    def covering(self, points: NDArray[np.floating], margin: float = 0.1) -> Workspace:
        """This box grown to take in ``points`` (N, 3) with ``margin`` (m) to spare (a scene's objects), except
        downwards: the floor stays where it is, so the fingers still cannot be driven into the table.

        The table-top default does not reach every task: the drinking figure's mouth and the far sole of the
        itch-scratching figure lie 0.1-0.25 m beyond its y range, where the experts' own paths go.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) == 0:
            return self
        lo = np.minimum(self.lo, pts.min(axis=0) - margin)
        lo[2] = self.lo[2]
        hi = np.maximum(self.hi, pts.max(axis=0) + margin)
        return Workspace(
            tuple(float(v) for v in lo),  # type: ignore[arg-type]
            tuple(float(v) for v in hi),  # type: ignore[arg-type]
            self.refuse_margin,
        )

    def clamp(self, pose: NDArray[np.floating]) -> FloatArray:
        """``pose`` (7,) with its position clipped into the box and its quaternion normalised (w >= 0)."""
        out = np.array(pose, dtype=np.float64)
        out[:3] = np.clip(out[:3], self.lo, self.hi)
        qn = float(np.linalg.norm(out[3:]))
        out[3:] = geo.quat_canonical(out[3:] / qn) if qn > 1e-6 else np.array([0.0, 0.0, 0.0, 1.0])
        return out


@dataclass(frozen=True)
class SessionConfig:
    """How a tele-op session runs. Defaults are the app's."""

    seed: int = 0  # scene of the first episode; each next scene is seed + 1
    settle_steps: int = 10  # steps recorded after the first success before the episode is saved
    auto_save: bool = True  # save and move on at success (+ settle) and at the horizon
    journal_every: int = 20  # steps between journal writes of the episode in flight (1 s at 20 Hz)
    max_speed: float = 0.5  # m/s: the human target is approached no faster than this
    max_rot_speed: float = 2.0  # rad/s
    # The box every target is kept in; each scene grows it to take in its objects (``Workspace.covering``).
    workspace: Workspace = field(default_factory=Workspace)
    start_paused: bool = True  # wait for an operator (first browser) before the robot moves
    # Ask for help (pause, highlight, wait for take-over or resume) when a new forecast's spread is too large;
    # None: never. Needs a forecaster with uncertainty=True (a forecast without a spread never asks).
    ask_for_help: AskForHelp | None = None


@dataclass(frozen=True)
class SessionView:
    """A snapshot of the session for the UI (copied under the lock; safe to read from any thread)."""

    task: str
    seed: int
    episode: int  # 1-based index of the episode in flight within this session
    saved: int  # episodes stored by this session
    mode: Mode
    paused: bool
    pause_reason: str
    steps: int
    elapsed_s: float
    manual_s: float
    success: bool
    latency_ms: float | None
    controller: str | None
    past_ee: FloatArray  # (N, 3) executed end-effector path of this episode
    target: FloatArray  # (7,) last commanded target pose
    gripper_cmd: float
    forecast_ee: FloatArray | None  # (T_f, 3)
    forecast_grip: FloatArray | None  # (T_f,) gripper command along the forecast
    forecast_spread: FloatArray | None  # (T_f,) metres, when the forecaster reports uncertainty
    notice: str
    version: int  # increments on every change the UI should redraw
    asking_help: bool = False  # paused because the robot asked for help (SessionConfig.ask_for_help)
    driver: str = "forecast"  # who drives in robot mode: the forecast, or the scripted expert standing in


# ---- the journal of the episode in flight --------------------------------------------------------------------


def journal_path(store_path: Path) -> Path:
    return store_path.with_name(store_path.name + ".inflight.npz")


class _InflightJournal:
    """Writes the latest snapshot of the episode in flight from a background thread (latest wins)."""

    _DELETE = object()

    def __init__(self, path: Path) -> None:
        self.path = path
        self._cv = threading.Condition()
        self._pending: object | None = None
        self._busy = False
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="inflight-journal", daemon=True)
        self._thread.start()

    def submit(self, payload: dict[str, Any]) -> None:
        with self._cv:
            self._pending = payload
            self._cv.notify()

    def clear(self) -> None:
        with self._cv:
            self._pending = self._DELETE
            self._cv.notify()

    def flush(self, timeout: float = 10.0) -> None:
        """Wait until every submitted snapshot is on disk."""
        with self._cv:
            self._cv.wait_for(lambda: self._pending is None and not self._busy, timeout)

    def close(self) -> None:
        self.flush()
        with self._cv:
            self._closed = True
            self._cv.notify()
        self._thread.join(timeout=5)

    def _run(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._pending is not None or self._closed)
                if self._pending is None and self._closed:
                    return
                job, self._pending, self._busy = self._pending, None, True
            try:
                if job is self._DELETE:
                    self.path.unlink(missing_ok=True)
                else:
                    assert isinstance(job, dict)
                    self._write(job)
            except OSError:
                log.exception("could not write the in-flight journal %s", self.path)
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    def _write(self, payload: dict[str, Any]) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp.npz")
        meta = json.dumps(payload["meta"])
        arrays = {k: v for k, v in payload.items() if k != "meta"}
        with open(tmp, "wb") as f:
            np.savez(f, meta=np.array(meta), **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)


def _load_journal(path: Path) -> Episode:
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        n = len(z["modes"])
        attrs = dict(meta["attrs"])
        attrs.update(incomplete=True, recovered_from=path.name)
        return Episode(
            task=meta["task"],
            robot=meta["robot"],
            seed=int(meta["seed"]),
            state_vec=np.array(z["states"]),
            action_vec=np.array(z["actions"]),
            object_mask=np.tile(np.array(meta["object_mask"], dtype=bool), (n, 1)),
            action_mode=np.array(z["modes"], dtype=np.int8),
            sim_states=np.array(z["sim_states"]),
            env_actions=np.array(z["env_actions"]),
            entity_extents=np.array(meta["entity_extents"]),
            success=bool(meta["success"]),
            model_file=str(z["model_file"]),
            attrs=attrs,
        )


def recover_inflight(store: Any, store_path: Path) -> str | None:
    """Append the journalled episode a dead session left beside ``store_path`` (marked incomplete); its name."""
    jp = journal_path(store_path)
    if not jp.exists():
        return None
    try:
        ep = _load_journal(jp)
    except (OSError, ValueError, KeyError, DatasetError) as e:
        bad = jp.with_name(jp.name + ".corrupt")
        os.replace(jp, bad)
        log.warning("in-flight journal %s is unreadable (%s); moved to %s", jp, e, bad)
        return None
    name: str = store.append(ep)
    jp.unlink()
    log.warning("recovered the episode in flight of a previous session into %s as %s (incomplete)", store_path, name)
    return name


# ---- the session -----------------------------------------------------------------------------------------------


def _step_towards(cur: FloatArray, goal: FloatArray, max_dist: float, max_angle: float) -> FloatArray:
    """Move pose ``cur`` towards ``goal`` by at most ``max_dist`` metres and ``max_angle`` radians."""
    d = goal[:3] - cur[:3]
    dist = float(np.linalg.norm(d))
    pos = goal[:3] if dist <= max_dist else cur[:3] + d * (max_dist / dist)
    angle = float(np.linalg.norm(geo.quat_to_rotvec(geo.quat_multiply(geo.quat_conjugate(cur[3:]), goal[3:]))))
    quat = goal[3:] if angle <= max_angle else geo.quat_slerp(cur[3:], goal[3:], max_angle / angle)
    return np.concatenate([pos, geo.quat_canonical(quat)])


class TeleopSession:
    """Arbitration between the robot policy and a human operator, with recording and the hold-pose safety.

    ``store`` is an open ``EpisodeStore`` (mode ``"a"``) or None (nothing is saved: a demo run);
    ``store_path`` locates the in-flight journal beside it.
    """

    def __init__(
        self,
        task: Task,
        policy: RobotPolicy,
        store: Any | None = None,
        store_path: str | os.PathLike[str] | None = None,
        config: SessionConfig | None = None,
    ) -> None:
        self.task = task
        self.policy = policy
        self.config = config or SessionConfig()
        self.store = store
        self._lock = threading.RLock()
        self._journal: _InflightJournal | None = None
        self.recovered: str | None = None
        if store is not None:
            if store_path is None:
                raise TeleopInputError("a session with a store needs store_path (where its in-flight journal lives)")
            self.recovered = recover_inflight(store, Path(store_path))
            self._journal = _InflightJournal(journal_path(Path(store_path)))
        self._clients: list[str] = []
        self.controller: str | None = None
        self.mode = Mode.ROBOT
        self.paused = self.config.start_paused
        self.pause_reason = "waiting for an operator" if self.paused else ""
        self.notice = f"recovered an interrupted episode as {self.recovered}" if self.recovered else ""
        self.saved = 0
        self.episode = 0
        self._version = 0
        self.on_episode_end: list[Callable[[Episode | None], None]] = []
        self._new_episode(self.config.seed)

    # ---- episode lifecycle ------------------------------------------------------------------------------------

    def _new_episode(self, seed: int) -> None:
        self.task.reset(seed)
        self.workspace = self.config.workspace.covering(self.task.entity_poses()[:, :3])
        self.policy.reset(self.task)
        self.rec = EpisodeRecorder(self.task)
        self._model_file = self.task.model_xml()
        if getattr(self, "asking_help", False) and self.paused:
            self.paused, self.pause_reason = False, ""  # a request about the last scene is moot
        self.asking_help = False
        self._help_requests = 0
        self._help_quiet = 0  # robot steps during which no new request is made (after an answer)
        self._help_judged: tuple[int, int] | None = None  # (id, start step) of the last forecast judged
        self.mode = Mode.ROBOT
        self.episode += 1
        self._success_at: int | None = None
        self._success = False
        self._takeovers = 0
        self._held_steps = 0
        self._past_ee: list[FloatArray] = [self.task.ee_pose()[:3].copy()]
        hold = self.task.hold_action()
        self._target = hold[:7].copy()  # last commanded target (the ghost)
        self._human_goal = hold[:7].copy()  # where the operator wants the target to go
        self._gripper_cmd = float(hold[7])
        self._changed()

    def _changed(self) -> None:
        self._version += 1

    def _episode_attrs(self) -> dict[str, Any]:
        modes = np.asarray(self.rec.modes)
        human = int(np.sum(modes == spec.ActionMode.HUMAN))
        return {
            "collector": "assistive_teleop.teleop.session",
            "manual_time_s": human * DT,
            "episode_time_s": len(modes) * DT,
            "intervention_steps": human,
            "takeovers": self._takeovers,
            "held_steps": self._held_steps,
            "help_requests": self._help_requests,
            "success_step": -1 if self._success_at is None else self._success_at,
            "incomplete": False,
        }

    def _journal_payload(self) -> dict[str, Any]:
        r, t = self.rec, self.task
        return {
            "meta": {
                "task": t.name,
                "robot": t.robot,
                "seed": t.seed,
                "success": self._success,
                "object_mask": t.object_mask.tolist(),
                "entity_extents": t.spec.slot_extents.tolist(),
                "attrs": self._episode_attrs(),
            },
            "states": np.asarray(r.states),
            "actions": np.asarray(r.actions),
            "env_actions": np.asarray(r.env_actions),
            "sim_states": np.asarray(r.sim_states),
            "modes": np.asarray(r.modes, dtype=np.int8),
            "model_file": np.array(self._model_file),
        }

    def _finish(self, keep: bool, next_seed: int) -> Episode | None:
        ep = None
        if keep and len(self.rec) > 0:
            ep = Episode(
                task=self.task.name,
                robot=self.task.robot,
                seed=self.task.seed,
                state_vec=np.asarray(self.rec.states),
                action_vec=np.asarray(self.rec.actions),
                object_mask=np.tile(self.task.object_mask, (len(self.rec), 1)),
                action_mode=np.asarray(self.rec.modes, dtype=np.int8),
                sim_states=np.asarray(self.rec.sim_states),
                env_actions=np.asarray(self.rec.env_actions),
                entity_extents=self.task.spec.slot_extents,
                success=self._success,
                model_file=self._model_file,
                attrs=self._episode_attrs(),
            )
            if self.store is not None:
                name = self.store.append(ep)
                self.notice = f"saved episode {self.episode} (seed {self.task.seed}) as {name}"
            else:
                self.notice = f"episode {self.episode} finished (no store: not saved)"
            self.saved += 1
        if self._journal is not None:
            self._journal.clear()
        for cb in self.on_episode_end:
            cb(ep)
        self._new_episode(next_seed)
        return ep

    # ---- operator commands (client_id None = in-process caller) ----------------------------------------------

    def _require_control(self, client_id: str | None, what: str) -> None:
        if client_id is not None and client_id != self.controller:
            raise TeleopInputError(
                f"{what} refused: this browser tab is watching; the tab that connected first controls the session"
            )

    def connect(self, client_id: str) -> bool:
        """Register a browser; the first one (or the first after the controller left) gets control. True if so."""
        with self._lock:
            if client_id not in self._clients:
                self._clients.append(client_id)
            if self.controller is None:
                self.controller = client_id
                if self.paused and self.pause_reason == "waiting for an operator":
                    self.paused, self.pause_reason = False, ""
                self._changed()
            return self.controller == client_id

    def disconnect(self, client_id: str) -> str | None:
        """A browser left. If it controlled the session, the arm holds until the next controller resumes.

        Returns the id of the client that now controls (or None).
        """
        with self._lock:
            if client_id in self._clients:
                self._clients.remove(client_id)
            if client_id == self.controller:
                self.controller = self._clients[0] if self._clients else None
                self.paused = True
                self.pause_reason = (
                    "the controlling browser disconnected; holding pose. Resume (space) or Take over (T) to go on"
                )
                self.notice = self.pause_reason
                self._changed()
            return self.controller

    def take_over(self, client_id: str | None = LOCAL) -> None:
        """Switch to human control; the target starts at the current end-effector pose, so nothing jumps."""
        with self._lock:
            self._require_control(client_id, "take over")
            was_human = self.mode is Mode.HUMAN
            if was_human and not self.paused:
                return
            hold = self.task.hold_action()
            self._target = hold[:7].copy()
            self._human_goal = hold[:7].copy()
            self._gripper_cmd = float(hold[7])
            if not was_human:  # else: a held human episode (its driver's tab closed), picked up where it stands
                self.mode = Mode.HUMAN
                self._takeovers += 1
            # Taking over means driving now, whatever held the arm (a pause, a disconnect, a request for help):
            # in human mode the arm only follows the person's target, which starts where the hand is.
            self.asking_help = False
            self.paused, self.pause_reason = False, ""
            self.notice = "you have control: drag the gizmo, toggle the gripper, then hand back"
            self._changed()

    def hand_back(self, client_id: str | None = LOCAL) -> None:
        """Return control to the robot; the forecast restarts from the current state and the recorded history."""
        with self._lock:
            self._require_control(client_id, "hand back")
            if self.mode is Mode.ROBOT:
                return
            self.mode = Mode.ROBOT
            self.policy.replan()
            self._help_quiet = self._help_cooldown_steps()
            self.notice = "robot in control"
            self._changed()

    def set_target(self, pose: NDArray[np.floating], client_id: str | None = LOCAL) -> FloatArray:
        """Set the operator's absolute target pose (7,: position + xyzw); returns it as accepted (clamped)."""
        with self._lock:
            self._require_control(client_id, "target")
            if self.mode is not Mode.HUMAN:
                raise TeleopInputError("target refused: the robot is in control; take over first")
            goal = self.workspace.check(pose)
            self._human_goal = goal
            self._changed()
            return goal.copy()

    def set_gripper(self, closed: bool, client_id: str | None = LOCAL) -> None:
        with self._lock:
            self._require_control(client_id, "gripper")
            if self.mode is not Mode.HUMAN:
                raise TeleopInputError("gripper refused: the robot is in control; take over first")
            self._gripper_cmd = 1.0 if closed else 0.0
            self._changed()

    def toggle_gripper(self, client_id: str | None = LOCAL) -> bool:
        """Flip the human gripper command; returns True if it now closes."""
        with self._lock:
            self.set_gripper(self._gripper_cmd < 0.5, client_id)
            return self._gripper_cmd >= 0.5

    def pause(self, client_id: str | None = LOCAL, reason: str = "paused by the operator") -> None:
        with self._lock:
            self._require_control(client_id, "pause")
            self.paused, self.pause_reason = True, reason
            self._changed()

    def resume(self, client_id: str | None = LOCAL) -> None:
        with self._lock:
            self._require_control(client_id, "resume")
            if self.paused:
                if self.asking_help:  # "continue": the person lets the robot go on despite its doubt
                    self.asking_help = False
                    self._help_quiet = self._help_cooldown_steps()
                self.paused, self.pause_reason = False, ""
                if self.mode is Mode.ROBOT:
                    self.policy.replan()  # the held steps are not in the forecast; start from the real present
                self._changed()

    def save(self, client_id: str | None = LOCAL) -> Episode:
        """Store the episode so far (success as of now) and lay out the next scene."""
        with self._lock:
            self._require_control(client_id, "save")
            if len(self.rec) == 0:
                raise TeleopInputError("nothing to save: the episode has no steps yet (resume the session first)")
            ep = self._finish(True, self.task.seed + 1)
            assert ep is not None
            return ep

    def discard(self, client_id: str | None = LOCAL) -> None:
        """Drop the episode in flight and start the same scene again."""
        with self._lock:
            self._require_control(client_id, "discard")
            self._finish(False, self.task.seed)
            self.notice = "episode discarded; same scene again"

    def next_scene(self, client_id: str | None = LOCAL) -> None:
        """Drop the episode in flight and lay out the next scene."""
        with self._lock:
            self._require_control(client_id, "reset")
            self._finish(False, self.task.seed + 1)
            self.notice = f"next scene (seed {self.task.seed})"

    # ---- the control step -----------------------------------------------------------------------------------

    def _hold(self) -> FloatArray:
        return np.asarray(self.task.hold_action(), dtype=np.float64)

    def _fault(self, what: str, err: BaseException) -> None:
        log.error("%s: %s\n%s", what, err, "".join(traceback.format_exception(err)))
        self.paused = True
        self.pause_reason = f"{what} ({type(err).__name__}: {err}); holding pose"
        self.notice = self.pause_reason
        self._changed()

    def tick(self) -> tuple[FloatArray, bool]:
        """One 20 Hz control step. Returns (the action sent to the simulator, whether the step was recorded)."""
        with self._lock:
            if self.paused:
                action = self._hold()
                self.task.step(action)
                self._held_steps += 1
                return action, False
            mode = self.mode
            if mode is Mode.HUMAN:
                preview = getattr(self.policy, "preview", None)
                if preview is not None:
                    try:
                        preview()  # the forecast follows the human's corrections
                    except Exception as e:  # a failed preview must not take control from the human
                        log.warning("forecast preview failed: %s", e)
                self._target = _step_towards(
                    self._target, self._human_goal, self.config.max_speed * DT, self.config.max_rot_speed * DT
                )
                action = spec.pack_action(self._target, self._gripper_cmd)
                code = spec.ActionMode.HUMAN
            else:
                try:
                    action = np.asarray(self.policy.act(self.task), dtype=np.float64)
                    if action.shape != (spec.ACTION_DIM,) or not np.all(np.isfinite(action)):
                        raise TeleopInputError(f"the robot policy returned an unusable action {action!r}")
                    action[:7] = self.workspace.clamp(action[:7])  # a wild forecast stays in the scene's box
                except Exception as e:  # any failure of the forecaster must end in a hold, never a crash
                    self._fault("the forecaster failed", e)
                    action = self._hold()
                    self.task.step(action)
                    return action, False
                if self._asks_for_help():
                    action = self._hold()
                    self.task.step(action)
                    self._held_steps += 1
                    return action, False
                self._target = action[:7].copy()
                self._gripper_cmd = float(action[7])
                code = spec.ActionMode.ROBOT
            self.rec.step(action, code)
            self.policy.record(self.rec.states[-1], action)
            self._past_ee.append(self.task.ee_pose()[:3].copy())
            n = len(self.rec)
            self._success = self.task.success()
            if self._success and self._success_at is None:
                self._success_at = n
            self._changed()
            if self._journal is not None and n % self.config.journal_every == 0:
                self._journal.submit(self._journal_payload())
            if self.config.auto_save:
                done_ok = self._success_at is not None and n >= self._success_at + self.config.settle_steps
                if done_ok or n >= self.task.horizon:
                    self._finish(True, self.task.seed + 1)
            return action, True

    def _help_cooldown_steps(self) -> int:
        rule = self.config.ask_for_help
        return 0 if rule is None else round(rule.cooldown_s * CONTROL_FREQ)

    def _asks_for_help(self) -> bool:
        """Judge each new forecast once; if it is too unsure, pause and ask (True: hold this step)."""
        rule = self.config.ask_for_help
        if rule is None:
            return False
        if self._help_quiet > 0:
            self._help_quiet -= 1
            return False
        fc = self.policy.last_forecast
        start = getattr(fc, "start_step", None)
        if fc is None or start is None:
            return False
        key = (id(fc), int(start))
        if key == self._help_judged:
            return False
        self._help_judged = key
        score = rule.score(fc, max(0, len(self.rec) - int(start)))
        if score is None or score <= rule.threshold:
            return False
        self.asking_help = True
        self._help_requests += 1
        self.paused = True
        self.pause_reason = (
            f"the robot asks for help: its forecast is unsure (spread {100 * score:.1f} cm > "
            f"{100 * rule.threshold:.1f} cm). Take over, or Resume to let it continue"
        )
        self.notice = self.pause_reason
        self._changed()
        return True

    # ---- reading ------------------------------------------------------------------------------------------------

    def view(self) -> SessionView:
        with self._lock:
            fc = self.policy.last_forecast
            f_ee = f_grip = f_spread = None
            latency = None
            if fc is not None:
                f_ee = np.asarray(fc.states, dtype=np.float64)[:, :3].copy()
                f_grip = np.asarray(fc.actions, dtype=np.float64)[:, 7].copy()
                spread = getattr(fc, "spread", None)
                f_spread = None if spread is None else np.asarray(spread, dtype=np.float64).copy()
                ms = getattr(fc, "latency_ms", None)
                latency = float(ms) if ms is not None else 1000.0 * float(getattr(fc, "latency_s", float("nan")))
            modes = self.rec.modes
            human = sum(1 for m in modes if m == spec.ActionMode.HUMAN)
            return SessionView(
                task=self.task.name,
                seed=self.task.seed,
                episode=self.episode,
                saved=self.saved,
                mode=self.mode,
                paused=self.paused,
                pause_reason=self.pause_reason,
                steps=len(modes),
                elapsed_s=len(modes) * DT,
                manual_s=human * DT,
                success=self._success,
                latency_ms=latency,
                controller=self.controller,
                past_ee=np.asarray(self._past_ee),
                target=self._target.copy(),
                gripper_cmd=self._gripper_cmd,
                forecast_ee=f_ee,
                forecast_grip=f_grip,
                forecast_spread=f_spread,
                notice=self.notice,
                version=self._version,
                asking_help=self.asking_help,
                driver=self.policy.driver,
            )

    def read_sim(self, fn: Callable[[Any, Any], Any]) -> Any:
        """Call ``fn(mjmodel, mjdata)`` under the session lock (the UI copies body poses this way)."""
        with self._lock:
            return fn(self.task.sim.model._model, self.task.sim.data._data)

    def flush(self) -> None:
        """Wait until the in-flight journal is on disk (tests; the journal normally trails by < 1 s)."""
        if self._journal is not None:
            with self._lock:
                if len(self.rec):
                    self._journal.submit(self._journal_payload())
            self._journal.flush()

    def close(self) -> None:
        """Stop journalling. The episode in flight stays in its journal and is recovered by the next session."""
        if self._journal is not None:
            self.flush()
            self._journal.close()
            self._journal = None


# ---- the 20 Hz loop ----------------------------------------------------------------------------------------------


class ControlLoop:
    """Runs ``session.tick()`` at ``rate_hz`` in its own thread, independent of any browser.

    ``periods`` keeps the measured start-to-start step periods (seconds) for the benchmark and the panel.
    """

    def __init__(self, session: TeleopSession, rate_hz: float = CONTROL_FREQ, keep: int = 10_000) -> None:
        self.session = session
        self.period = 1.0 / rate_hz
        self.periods: list[float] = []
        self.busy: list[float] = []  # seconds each tick took
        self._keep = keep
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="control-loop", daemon=True)
        self.error: BaseException | None = None

    def start(self) -> ControlLoop:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)

    def __enter__(self) -> ControlLoop:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        next_t = time.perf_counter()
        last: float | None = None
        while not self._stop.is_set():
            now = time.perf_counter()
            if last is not None:
                self.periods.append(now - last)
            last = now
            try:
                self.session.tick()
            except Exception as e:  # a simulator failure: hold is impossible; stop the loop and show why
                self.error = e
                with contextlib.suppress(Exception):
                    self.session._fault("the simulation failed", e)
                log.exception("control loop stopped")
                return
            self.busy.append(time.perf_counter() - now)
            if len(self.periods) > self._keep:
                del self.periods[: self._keep // 2]
                del self.busy[: self._keep // 2]
            next_t += self.period
            delay = next_t - time.perf_counter()
            if delay < -self.period:  # fell more than a step behind: do not try to catch up in a burst
                next_t = time.perf_counter()
            elif delay > 0:
                self._stop.wait(delay)
