"""The tele-op session without a browser: arbitration, recording, the hold-pose safety and crash recovery."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from assistive_teleop import spec
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.errors import CheckpointError, ConfigError, TeleopInputError
from assistive_teleop.experts import make_expert
from assistive_teleop.sim import make_task
from assistive_teleop.teleop.session import (
    ControlLoop,
    ExpertPolicy,
    ForecastPolicy,
    Mode,
    SessionConfig,
    TeleopSession,
    Workspace,
    journal_path,
    load_forecast_policy,
)


@pytest.fixture(scope="module")
def task():
    t = make_task("stack", 0)
    yield t
    t.close()


def _session(task, store=None, path=None, **cfg) -> TeleopSession:
    cfg.setdefault("start_paused", False)
    return TeleopSession(task, ExpertPolicy(make_expert("stack", 0)), store, path, SessionConfig(**cfg))


class _Exploding(ExpertPolicy):
    """A robot policy whose forecast fails after a few steps (a real expert until then)."""

    def __init__(self, after: int) -> None:
        super().__init__(make_expert("stack", 0))
        self.after, self.calls = after, 0

    def act(self, task):
        self.calls += 1
        if self.calls > self.after:
            raise RuntimeError("CUDA out of memory (simulated)")
        return super().act(task)


def test_take_over_and_hand_back_record_both_modes(task, tmp_path: Path) -> None:
    out = tmp_path / "c.hdf5"
    with EpisodeStore.open(out, "a", env_args=task.env_args()) as store:
        s = _session(task, store, out, auto_save=False)
        for _ in range(5):
            s.tick()
        s.take_over()
        assert s.view().mode is Mode.HUMAN
        goal = s.view().target.copy()
        goal[2] += 0.05
        s.set_target(goal)
        s.toggle_gripper()
        for _ in range(6):
            s.tick()
        # the target moves towards the goal at <= max_speed: 6 steps x 2.5 cm reach 5 cm
        assert np.allclose(s.view().target[:3], goal[:3], atol=1e-9)
        assert s.view().gripper_cmd == pytest.approx(1.0 - s.rec.actions[0][7])
        s.hand_back()
        for _ in range(4):
            s.tick()
        assert s.view().manual_s == pytest.approx(6 * 0.05)
        ep = s.save()
        s.close()
    assert ep.action_mode.tolist() == [0] * 5 + [1] * 6 + [0] * 4
    with EpisodeStore.open(out) as store:
        back = store.read(0)
    assert back.action_mode.tolist() == ep.action_mode.tolist()
    assert back.attrs["manual_time_s"] == pytest.approx(0.3)
    assert back.attrs["takeovers"] == 1 and back.attrs["incomplete"] is False
    assert not journal_path(out).exists()


def test_human_target_speed_is_bounded(task) -> None:
    s = _session(task)
    s.take_over()
    start = s.view().target.copy()
    goal = start.copy()
    goal[1] += 0.3
    s.set_target(goal)
    s.tick()
    moved = float(np.linalg.norm(s.view().target[:3] - start[:3]))
    assert moved == pytest.approx(s.config.max_speed * 0.05)


def test_nan_and_far_targets_are_refused_near_ones_clamped(task) -> None:
    s = _session(task)
    with pytest.raises(TeleopInputError, match="take over first"):
        s.set_target(s.view().target)
    s.take_over()
    before = s.view().target.copy()
    bad = before.copy()
    bad[0] = np.nan
    with pytest.raises(TeleopInputError, match="NaN"):
        s.set_target(bad)
    far = before.copy()
    far[2] = 3.0
    with pytest.raises(TeleopInputError, match="outside the workspace"):
        s.set_target(far)
    with pytest.raises(TeleopInputError, match="zero length"):
        s.set_target(np.r_[before[:3], 0, 0, 0, 0])
    near = before.copy()
    near[2] = 0.7  # 10 cm below the table top: clamped onto the workspace floor
    got = s.set_target(near)
    assert got[2] == pytest.approx(Workspace().lo[2])
    s.tick()
    assert np.all(np.isfinite(s.rec.actions[-1]))
    assert s.rec.actions[-1][2] >= Workspace().lo[2]


def test_disconnect_of_controller_holds_pose(task) -> None:
    s = _session(task, start_paused=True)
    assert s.paused and s.connect("tab-a") and not s.connect("tab-b")
    assert not s.paused  # the first operator starts the robot
    with pytest.raises(TeleopInputError, match="watching"):
        s.take_over("tab-b")
    s.take_over("tab-a")
    for _ in range(3):
        s.tick()
    assert s.disconnect("tab-a") == "tab-b"
    assert s.paused and "disconnected" in s.pause_reason
    n = len(s.rec)
    for _ in range(5):
        hold = task.hold_action()
        action, recorded = s.tick()
        assert not recorded
        np.testing.assert_allclose(action, hold)
    assert len(s.rec) == n
    s.resume("tab-b")  # the watcher has become the controller
    s.tick()
    assert len(s.rec) == n + 1
    # Or the new controller takes over: that drives at once, from where the hand is, and is not a new take-over.
    s.connect("tab-c")
    s.disconnect("tab-b")
    assert s.paused and "Take over (T)" in s.pause_reason
    takeovers = s._takeovers
    s.take_over("tab-c")
    assert not s.paused and s.mode is Mode.HUMAN and s._takeovers == takeovers
    np.testing.assert_allclose(s.view().target, task.hold_action()[:7])
    s.tick()
    assert len(s.rec) == n + 2 and s.rec.modes[-1] == spec.ActionMode.HUMAN


def test_forecaster_exception_holds_pose(task) -> None:
    s = TeleopSession(task, _Exploding(after=3), config=SessionConfig(start_paused=False))
    for _ in range(3):
        assert s.tick()[1]
    hold = task.hold_action()
    action, recorded = s.tick()
    assert not recorded and s.paused
    assert "forecaster failed" in s.pause_reason and "out of memory" in s.pause_reason
    np.testing.assert_allclose(action, hold)
    assert len(s.rec) == 3


def test_auto_save_at_success(task, tmp_path: Path) -> None:
    out = tmp_path / "auto.hdf5"
    with EpisodeStore.open(out, "a") as store:
        s = _session(task, store, out, settle_steps=3)
        for _ in range(task.horizon):
            s.tick()
            if s.saved:
                break
        s.close()
        assert s.saved == 1 and s.view().episode == 2 and s.view().seed == 1
        ep = store.read(0)
    assert ep.success and ep.attrs["success_step"] + 3 == len(ep)
    assert set(ep.action_mode.tolist()) == {spec.ActionMode.ROBOT}


def test_recovery_of_an_abandoned_episode(task, tmp_path: Path) -> None:
    out = tmp_path / "r.hdf5"
    with EpisodeStore.open(out, "a") as store:
        s = _session(task, store, out, journal_every=5, auto_save=False)
        for _ in range(7):
            s.tick()
        s.take_over()
        for _ in range(3):
            s.tick()
        s.close()  # journal written; the episode was never saved (the server "died")
    assert journal_path(out).exists()
    with EpisodeStore.open(out, "a") as store:
        s2 = _session(task, store, out)
        assert s2.recovered == "demo_0" and "recovered" in s2.notice
        ep = store.read(0)
        s2.close()
    assert ep.attrs["incomplete"] is True and not ep.success
    assert ep.action_mode.tolist() == [0] * 7 + [1] * 3
    assert not journal_path(out).exists()


@pytest.mark.slow
def test_recovery_after_kill_9(tmp_path: Path) -> None:
    """A server process killed with SIGKILL mid-episode: the journalled steps reach the store on next start."""
    out = tmp_path / "k.hdf5"
    script = textwrap.dedent(
        f"""
        import sys, time
        from assistive_teleop.data.store import EpisodeStore
        from assistive_teleop.experts import make_expert
        from assistive_teleop.sim import make_task
        from assistive_teleop.teleop.session import ControlLoop, ExpertPolicy, SessionConfig, TeleopSession
        task = make_task("stack", 3)
        store = EpisodeStore.open({str(out)!r}, "a")
        s = TeleopSession(task, ExpertPolicy(make_expert("stack", 3)), store, {str(out)!r},
                          SessionConfig(seed=3, start_paused=False, auto_save=False, journal_every=10))
        ControlLoop(s).start()
        while len(s.rec) < 45:
            time.sleep(0.01)
        s.take_over()
        while len(s.rec) < 60:
            time.sleep(0.01)
        print("READY", flush=True)
        time.sleep(60)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("READY"):
                break
        time.sleep(0.5)  # let the journal writer catch up with the step-60 snapshot
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    task = make_task("stack", 3)
    with EpisodeStore.open(out, "a") as store:
        s = TeleopSession(task, ExpertPolicy(make_expert("stack", 3)), store, out, SessionConfig(seed=3))
        ep = store.read(0)
        s.close()
    task.close()
    assert ep.attrs["incomplete"] and ep.seed == 3
    assert len(ep) >= 50 and len(ep) % 10 == 0
    assert set(ep.action_mode.tolist()) == {0, 1}


def test_control_loop_runs_at_20hz(task) -> None:
    s = _session(task)
    loop = ControlLoop(s).start()
    time.sleep(1.0)
    loop.stop()
    periods = np.array(loop.periods)
    assert loop.error is None and len(periods) >= 15
    assert abs(float(np.median(periods)) - 0.05) < 0.01
    assert len(s.rec) == len(periods) + 1


def test_missing_checkpoint_says_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="--robot expert"):
        load_forecast_policy(tmp_path / "nope")


def test_the_app_takes_a_directory_with_one_checkpoint_per_task_as_eval_does(tmp_path: Path, tiny_checkpoint: Path):
    """``teleop --task stack --checkpoint checkpoints/cpu``: the task's checkpoint under it, not an error."""
    (tmp_path / "stack").symlink_to(tiny_checkpoint, target_is_directory=True)
    assert isinstance(load_forecast_policy(tmp_path, task="stack"), ForecastPolicy)
    with pytest.raises(CheckpointError, match="no checkpoint for task 'drinking' under"):
        load_forecast_policy(tmp_path, task="drinking")


def test_the_apps_forecast_policy_takes_through_event(tiny_checkpoint: Path) -> None:
    """``teleop --through-event N`` reaches the app's controller, and a value it cannot honour is refused."""
    policy = load_forecast_policy(tiny_checkpoint, t_execute=4, through_event=12)
    assert isinstance(policy, ForecastPolicy)
    assert (policy.controller.t_execute, policy.controller.through_event) == (4, 12)
    plain = load_forecast_policy(tiny_checkpoint)
    assert isinstance(plain, ForecastPolicy) and plain.controller.through_event is None
    with pytest.raises(ConfigError, match="through_event"):
        load_forecast_policy(tiny_checkpoint, t_execute=4, through_event=4)


def test_a_failed_save_in_the_app_pauses_and_keeps_the_episode(task, tmp_path: Path) -> None:
    """A button whose action fails (here Save into a store opened for reading) must not die in viser's callback
    thread: the arm holds, the person is told, and the episode in flight stays to be saved again."""
    import socket
    from types import SimpleNamespace

    from assistive_teleop.ui.app import TeleopApp

    path = tmp_path / "ro.hdf5"
    EpisodeStore.open(path, "a", env_args=task.env_args()).close()  # an empty store
    read_only = EpisodeStore.open(path)
    s = _session(task, read_only, path, auto_save=False)
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    app = TeleopApp(s, port=port, shadows=False)
    try:
        assert s.connect("7")  # a browser tab, in control
        for _ in range(5):
            s.tick()
        app._guarded(lambda c: s.save(c))(SimpleNamespace(client_id=7, client=None))
        assert s.paused and "open for reading" in s.pause_reason
        assert len(s.rec) == 5  # nothing recorded was dropped
    finally:
        app.server.stop()
        read_only.close()


def test_the_app_marks_the_itch_where_no_geom_shows_it_and_moves_the_mark_with_the_scene() -> None:
    """The itch is a site on the skin: the browser, which draws geoms, would not show where to scratch."""
    import socket

    from assistive_teleop.ui.app import TeleopApp

    itch = make_task("itch_scratch", 3)
    s = TeleopSession(itch, ExpertPolicy(make_expert("itch_scratch", 0)), None, None, SessionConfig(seed=3))
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    app = TeleopApp(s, port=port, shadows=False)
    try:
        assert set(app.goals) == {"itch"}
        np.testing.assert_allclose(app.goals["itch"].position, itch.itch_pose()[:3], atol=1e-6)
        first = itch.itch_pose()[:3]
        s.next_scene()
        app._redraw(force=True)
        assert np.linalg.norm(itch.itch_pose()[:3] - first) > 0.05  # scene 4's itch is elsewhere on the body
        np.testing.assert_allclose(app.goals["itch"].position, itch.itch_pose()[:3], atol=1e-6)
    finally:
        app.server.stop()
        itch.close()


def test_a_new_app_session_starts_after_the_last_stored_scene_of_its_task(tmp_path: Path) -> None:
    from dataclasses import replace

    from assistive_teleop.ui.app import first_new_seed
    from test_store import make_episode

    path = tmp_path / "c.hdf5"
    assert first_new_seed(path, "stack") == 0  # no store yet
    with EpisodeStore.open(path, "a") as store:
        for seed, name in ((3, "stack"), (7, "stack"), (20, "nut_round")):
            store.append(replace(make_episode(seed), task=name))
    assert first_new_seed(path, "stack") == 8
    assert first_new_seed(path, "nut_round") == 21
    assert first_new_seed(path, "drinking") == 0
