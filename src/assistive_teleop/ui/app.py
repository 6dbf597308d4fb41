"""The Assistive Tele-op browser app: a viser server showing the scene and forecast, with the operator's controls.

``run_app(AppConfig(...))`` (the ``assistive-teleop teleop`` command) builds the task, the robot policy, the
episode store and a ``TeleopSession``; the session's ``ControlLoop`` steps the physics at 20 Hz in its own
thread whether or not a browser is connected, and a second thread redraws the scene at 20 Hz from
``session.view()`` snapshots. The first browser tab controls; later tabs watch (their clicks are refused with a
notice) and inherit control when the controlling tab closes — which also makes the arm hold its pose.

Controls: Take over (key T), Hand back (H), Gripper (G), Pause/Resume (space), Save (S), Discard, Next scene (N).
In human mode the controlling tab gets a transform gizmo at the target pose; drag it to move the end effector.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from assistive_teleop import spec
from assistive_teleop.errors import AssistiveTeleopError, ConfigError, TeleopInputError
from assistive_teleop.teleop.devices import SpaceMouseInput, gizmo_pose, open_spacemouse
from assistive_teleop.teleop.session import ControlLoop, Mode, SessionView, TeleopSession
from assistive_teleop.ui.scene import ForecastOverlay, MujocoScene, TargetGhost, body_poses, framing, wxyz

__all__ = ["AppConfig", "TeleopApp", "panel_markdown", "run_app"]

log = logging.getLogger(__name__)
GIZMO_SCALE = 0.18  # m: size of the target gizmo
GOAL_RGB = (230, 40, 160)  # the goal markers' spheres (Task.goal_markers): a colour no task's scene uses


# The task names, spelled out so that --help lists them and tyro refuses others (a test checks them against
# sim.TASK_NAMES; importing the simulator here would make --help slow).
TaskName = Literal[
    "pick_place", "stack", "nut_round", "kit_hexagon", "drawer_open", "bowl_in_drawer", "itch_scratch", "drinking"
]


@dataclass(frozen=True)
class AppConfig:
    """Start the Assistive Tele-op app in the browser (open http://HOST:PORT)."""

    task: TaskName = "stack"
    """Task to collect demonstrations of (`assistive-teleop tasks` describes them)."""
    checkpoint: Path | None = None
    """Forecaster checkpoint directory; default: the shipped checkpoints/cpu/<task>/ of the repository."""
    out: Path | None = None
    """Episode store the demonstrations are appended to (created if missing); default collected_<task>.hdf5."""
    host: str = "127.0.0.1"
    """Interface to listen on. The default keeps the app private to this machine."""
    port: int = 8080
    """Port to serve the page on."""
    robot: Literal["forecast", "expert"] = "forecast"
    """Who drives in robot mode: the forecaster (the paper's system) or the scripted expert (no checkpoint)."""
    seed: int | None = None
    """Scene of the first episode; each next scene is seed + 1. Default: the scene after the last one of this task
    in --out (0 for a new store), so a new session does not record the same scenes again."""
    t_execute: int = spec.T_EXECUTE
    """Forecast actions executed per forward pass (T_e, paper §4.2)."""
    through_event: int | None = None
    """Steps: once T_e actions ran, keep executing the forecast through its first gripper change if it lies within
    its first N steps, so that a re-plan cannot postpone a grasp (beyond the paper; results/cpu/through_event/)."""
    uncertainty: bool = False
    """Estimate how sure the forecast is and draw it as a tube around the blue path (one batched forward pass)."""
    ask_for_help: float | None = None
    """Metres of forecast spread above which the robot pauses and asks for help (implies --uncertainty)."""
    finetune_after: float | None = None
    """Continual learning: when the app stops, fine-tune the forecaster for this many minutes on the episodes
    in --out (plus its own training data where present) and print the new checkpoint for the next session."""


def _mode_text(v: SessionView) -> str:
    if v.paused:
        return f"**HELD** — {v.pause_reason}"
    return f"**ROBOT** ({v.driver} driving)" if v.mode is Mode.ROBOT else "**HUMAN** (you are driving)"


def panel_markdown(v: SessionView) -> str:
    """The status table of the panel."""
    latency = "—" if v.latency_ms is None or not np.isfinite(v.latency_ms) else f"{v.latency_ms:.0f} ms"
    rows = [
        ("Mode", _mode_text(v)),
        ("Task", f"{v.task} (seed {v.seed})"),
        ("Episode", f"{v.episode} ({v.saved} saved)"),
        ("Elapsed", f"{v.elapsed_s:.1f} s"),
        ("Manual time", f"{v.manual_s:.1f} s"),
        ("Success", "yes" if v.success else "not yet"),
        ("Forecast latency", latency),
        *([("Help", "**the robot asks for help** — take over (T) or continue (space)")] if v.asking_help else []),
        ("Gripper command", "close" if v.gripper_cmd >= 0.5 else "open"),
    ]
    table = "\n".join(f"| {k} | {val} |" for k, val in rows)
    out = f"| | |\n|---|---|\n{table}\n"
    if v.notice:
        out += f"\n_{v.notice}_\n"
    return out


class TeleopApp:
    """The viser server around one ``TeleopSession``. ``start()`` runs it; ``stop()`` ends it."""

    def __init__(
        self,
        session: TeleopSession,
        host: str = "127.0.0.1",
        port: int = 8080,
        rate_hz: float = 20.0,
        shadows: bool = True,
    ) -> None:
        import viser

        self.session = session
        self.shadows = shadows
        self.rate_hz = rate_hz
        self.server = viser.ViserServer(host=host, port=port, label="Assistive Tele-op", verbose=False)
        self.loop = ControlLoop(session, rate_hz=rate_hz)
        self._stop = threading.Event()
        self._ui_thread = threading.Thread(target=self._ui_run, name="ui-redraw", daemon=True)
        self._gizmo: tuple[str, Any] | None = None  # (client id, handle) of the controlling tab's gizmo
        self._gizmo_lock = threading.Lock()
        self._spacemouse: SpaceMouseInput | None = None
        self.frames_drawn = 0
        self._build_scene()
        self._build_panel()
        self._redraw(force=True)
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    # ---- construction ----------------------------------------------------------------------------------------

    def _build_scene(self) -> None:
        s = self.server.scene
        s.set_up_direction("+z")
        s.configure_default_lights(enabled=True, cast_shadow=self.shadows)  # shadows cost software WebGL dearly
        s.add_grid("/grid", width=4.0, height=4.0, cell_size=0.1, position=(0.0, 0.0, 0.001), visible=False)
        task = self.session.task
        position, look_at = framing(np.vstack([task.ee_pose()[None, :3], task.entity_poses()[:, :3]]))
        self.server.initial_camera.position = tuple(position)
        self.server.initial_camera.look_at = tuple(look_at)
        self.mj = self.session.read_sim(lambda m, d: MujocoScene(s, m))
        v = self.session.view()
        self.ghost = self.session.read_sim(lambda m, d: TargetGhost(s, m, d, self.session.task.ee_pose()))
        self.ghost.set_pose(v.target)
        self.overlay = ForecastOverlay(s)
        self.goals: dict[str, Any] = {}  # label -> sphere handle, one per Task.goal_markers()

    def _build_panel(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        gui.add_markdown("### Assistive Tele-op\nYellow: executed path. Blue: forecast. Red/green: gripper close/open.")
        self.status = gui.add_markdown(panel_markdown(self.session.view()))
        self.b_take = gui.add_button("Take over (T)", color="red", hint="Drive the end effector yourself")
        self.b_back = gui.add_button("Hand back (H)", color="blue", hint="Let the forecast drive again")
        self.b_grip = gui.add_button("Gripper: close (G)", hint="Toggle the gripper (human mode)")
        self.b_pause = gui.add_button("Pause (space)", hint="Hold the arm still; not recorded")
        with gui.add_folder("Episode"):
            self.b_save = gui.add_button("Save (S)", color="green", hint="Store this episode and go to the next scene")
            self.b_discard = gui.add_button("Discard", hint="Drop this episode and retry the same scene")
            self.b_next = gui.add_button("Next scene (N)", hint="Drop this episode and lay out the next scene")
        s = self.session
        actions: list[tuple[Any, str, str | None, Callable[[str], object]]] = [
            (self.b_take, "Take over", "T", lambda c: s.take_over(c)),
            (self.b_back, "Hand back", "H", lambda c: s.hand_back(c)),
            (self.b_grip, "Toggle gripper", "G", lambda c: s.toggle_gripper(c)),
            (self.b_pause, "Pause / resume", "space", self._toggle_pause),
            (self.b_save, "Save episode", "S", lambda c: s.save(c)),
            (self.b_discard, "Discard episode", None, lambda c: s.discard(c)),
            (self.b_next, "Next scene", "N", lambda c: s.next_scene(c)),
        ]
        for button, label, key, fn in actions:
            button.on_click(self._guarded(fn))
            if key is not None:
                gui.add_command(label, hotkey=key).on_trigger(self._guarded(fn))  # type: ignore[arg-type]

    def _toggle_pause(self, client: str) -> None:
        if self.session.paused:
            self.session.resume(client)
        else:
            self.session.pause(client)

    def _guarded(self, fn: Callable[[str], object]) -> Callable[[Any], None]:
        def handler(event: Any) -> None:
            cid = str(event.client_id)
            try:
                fn(cid)
            except TeleopInputError as e:
                if event.client is not None:
                    event.client.add_notification("Refused", str(e), auto_close_seconds=5.0, color="red")
            except (AssistiveTeleopError, OSError) as e:  # e.g. Save on a full disk, a scene that fails to load
                log.exception("%s failed", getattr(fn, "__name__", "the action"))
                with contextlib.suppress(TeleopInputError):  # the arm holds while the person reads it
                    self.session.pause(cid, reason=f"failed: {e}")
                if event.client is not None:
                    event.client.add_notification("Failed", f"{e}", auto_close_seconds=None, color="red")
            self._redraw()

        return handler

    # ---- clients ---------------------------------------------------------------------------------------------

    def _on_connect(self, client: Any) -> None:
        cid = str(client.client_id)
        controls = self.session.connect(cid)
        client.gui.add_markdown("**You control this session.**" if controls else "_Watching: another tab controls._")
        log.info("browser %s connected (%s)", cid, "controls" if controls else "watches")

    def _on_disconnect(self, client: Any) -> None:
        cid = str(client.client_id)
        with self._gizmo_lock:
            if self._gizmo is not None and self._gizmo[0] == cid:
                self._gizmo = None
        self.session.disconnect(cid)
        log.info("browser %s disconnected", cid)

    def _sync_gizmo(self, v: SessionView) -> None:
        """The controlling tab has a gizmo at the target while a human drives; nobody has one otherwise."""
        want = v.controller if v.mode is Mode.HUMAN else None
        with self._gizmo_lock:
            have = self._gizmo[0] if self._gizmo is not None else None
            if have == want:
                return
            if self._gizmo is not None:
                try:
                    self._gizmo[1].remove()
                except Exception:  # the client may be gone already
                    log.debug("gizmo of %s already gone", have)
                self._gizmo = None
            if want is None:
                return
            client = self.server.get_clients().get(int(want))
            if client is None:
                return
            handle = client.scene.add_transform_controls(
                "/target_gizmo", scale=GIZMO_SCALE, position=v.target[:3], wxyz=wxyz(v.target[3:7]), depth_test=False
            )
            handle.on_update(self._gizmo_moved(want, handle))
            self._gizmo = (want, handle)

    def _gizmo_moved(self, cid: str, handle: Any) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            sender = str(event.client_id) if event.client_id is not None else cid  # a forged message is refused
            try:
                pose = gizmo_pose(handle.position, handle.wxyz)
                accepted = self.session.set_target(pose, sender)
            except TeleopInputError as e:
                accepted = self.session.view().target
                if event.client is not None:
                    event.client.add_notification("Target refused", str(e), auto_close_seconds=5.0, color="red")
                event.phase = "end"  # snap back below
            if getattr(event, "phase", "end") == "end":  # snap the gizmo onto the accepted (clamped) target
                handle.position = tuple(float(x) for x in accepted[:3])
                handle.wxyz = tuple(float(x) for x in wxyz(accepted[3:7]))

        return cb

    # ---- redraw ----------------------------------------------------------------------------------------------

    def _redraw(self, force: bool = False) -> None:
        v = self.session.view()
        if not force and v.version == getattr(self, "_drawn_version", -1):
            return
        self._drawn_version = v.version
        xpos, xquat = self.session.read_sim(body_poses)
        with self.server.atomic():
            self.mj.update(xpos, xquat)
            self.overlay.set_past(v.past_ee)
            self.overlay.set_forecast(
                v.forecast_ee, v.forecast_grip, v.gripper_cmd, v.forecast_spread, alert=v.asking_help
            )
            self.ghost.set_pose(v.target)
            self._draw_goals(self.session.read_sim(lambda m, d: self.session.task.goal_markers()))
        text = panel_markdown(v)
        if text != self.status.content:
            self.status.content = text
        human = v.mode is Mode.HUMAN
        self.b_take.disabled = human and not v.paused  # a held human episode can be taken over again
        self.b_back.disabled = not human
        self.b_grip.disabled = not human
        self.b_grip.label = f"Gripper: {'open' if v.gripper_cmd >= 0.5 else 'close'} (G)"
        self.b_pause.label = "Continue (space)" if v.asking_help else "Resume (space)" if v.paused else "Pause (space)"
        self._sync_gizmo(v)
        self.frames_drawn += 1

    def _draw_goals(self, goals: dict[str, np.ndarray]) -> None:
        """A labelled sphere at each of the task's goal markers (the itch); a new scene's move or replace them."""
        for label in set(self.goals) - set(goals):
            self.goals.pop(label).remove()
        for label, pos in goals.items():
            position = (float(pos[0]), float(pos[1]), float(pos[2]))
            if label in self.goals:
                if not np.allclose(self.goals[label].position, position):  # a new scene's; unchanged, not resent
                    self.goals[label].position = position
                continue
            s = self.server.scene
            self.goals[label] = s.add_icosphere(f"/goals/{label}", radius=0.02, color=GOAL_RGB, position=position)
            s.add_label(f"/goals/{label}/label", label, position=(0.0, 0.0, 0.04))

    def _ui_run(self) -> None:
        period = 1.0 / self.rate_hz
        while not self._stop.wait(period):
            try:
                self._redraw()
            except Exception:
                log.exception("redraw failed")

    # ---- lifecycle -------------------------------------------------------------------------------------------

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def start(self) -> TeleopApp:
        self.loop.start()
        self._ui_thread.start()
        self._spacemouse = open_spacemouse(self.session)
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._spacemouse is not None:
            self._spacemouse.close()
        self.loop.stop()
        self._ui_thread.join(timeout=5)
        self.server.stop()


def first_new_seed(store_path: Path, task: str) -> int:
    """The scene after the last one of ``task`` stored in ``store_path`` (0 if none, or no store yet)."""
    from assistive_teleop.data.store import EpisodeStore

    if not store_path.exists():
        return 0
    with EpisodeStore.open(store_path) as store:
        return max([s for s in store.seeds(task) if s >= 0], default=-1) + 1


def _show_app_messages() -> None:
    """The app's own log lines on stderr: a browser connected or left, the input device in use (or how to get a
    SpaceMouse working). Other libraries' loggers keep their level."""
    logger = logging.getLogger("assistive_teleop")
    if not logger.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("%(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)


def run_app(config: AppConfig, serve_for: float | None = None) -> None:
    """Build everything from ``config`` and serve until Ctrl-C (or for ``serve_for`` seconds)."""
    from assistive_teleop.data.store import EpisodeStore
    from assistive_teleop.eval.harness import untrained_task_warning
    from assistive_teleop.experts import make_expert
    from assistive_teleop.sim import make_task
    from assistive_teleop.teleop.help import AskForHelp
    from assistive_teleop.teleop.session import (
        ExpertPolicy,
        RobotPolicy,
        SessionConfig,
        load_forecast_policy,
        resolve_checkpoint,
    )

    _show_app_messages()
    if config.finetune_after is not None and config.finetune_after <= 0:
        raise ConfigError(f"--finetune-after must be a positive number of minutes, got {config.finetune_after}")
    policy: RobotPolicy
    ckpt: Path | None = None  # the checkpoint the robot runs, resolved once (--finetune-after starts from it)
    if config.robot == "forecast":
        ckpt = resolve_checkpoint(config.checkpoint, config.task)
        policy = load_forecast_policy(
            ckpt,
            t_execute=config.t_execute,
            task=config.task,
            uncertainty=config.uncertainty or config.ask_for_help is not None,
            through_event=config.through_event,
        )  # fails early
        if config.checkpoint is not None:
            warning = untrained_task_warning(ckpt, config.task)
            if warning:
                print(f"{warning} (leave --checkpoint out for the shipped {config.task} model)", flush=True)
    out = config.out if config.out is not None else Path(f"collected_{config.task}.hdf5")
    out.parent.mkdir(parents=True, exist_ok=True)
    seed = config.seed if config.seed is not None else first_new_seed(out, config.task)
    task = make_task(config.task, seed)
    if config.robot == "expert":
        policy = ExpertPolicy(make_expert(config.task, seed))
    with EpisodeStore.open(out, "a", env_args=task.env_args()) as store:
        started_for = store.env_args.get("env_name")
        if started_for not in (None, task.env_args()["env_name"]):
            print(f"warning: {out} was started for robosuite env {started_for}; {config.task} episodes join it "
                  "(each keeps its task); pass --out to keep tasks in separate files", flush=True)  # fmt: skip
        ask = None if config.ask_for_help is None else AskForHelp(config.ask_for_help)
        session = TeleopSession(task, policy, store, out, SessionConfig(seed=seed, ask_for_help=ask))
        app = TeleopApp(session, config.host, config.port).start()
        print(
            f"Assistive Tele-op: open {app.url} (episodes go to {out}, from scene {seed}); Ctrl-C to quit", flush=True
        )
        if session.recovered:
            print(f"recovered an interrupted episode into {out} as {session.recovered}", flush=True)
        try:
            t_end = None if serve_for is None else time.monotonic() + serve_for
            while t_end is None or time.monotonic() < t_end:
                time.sleep(0.2)
                if app.loop.error is not None:
                    raise app.loop.error
        except KeyboardInterrupt:
            pass
        finally:
            app.stop()
            session.close()  # the episode in flight stays journalled: the next start recovers it
    task.close()
    print(f"stopped; {session.saved} episodes saved to {out}", flush=True)
    if config.finetune_after is not None and ckpt is not None:
        from assistive_teleop.train.command import finetune_collected

        new = finetune_collected(ckpt, out, config.finetune_after, t_execute=config.t_execute)
        print(f"next session: assistive-teleop teleop --task {config.task} --checkpoint {new}", flush=True)
