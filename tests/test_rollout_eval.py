"""The rollout loop, the simulated operator and the Table-1 harness, on a real task with a tiny checkpoint."""

from __future__ import annotations

import csv
import json
import re
from dataclasses import asdict, replace

import numpy as np
import pytest

from assistive_teleop import spec
from assistive_teleop.errors import ConfigError, DatasetError
from assistive_teleop.eval import harness
from assistive_teleop.eval.command import EvalCommand, run_eval
from assistive_teleop.eval.harness import SIMULATOR_ERROR, Job, run_job, training_seeds, untrained_task_warning
from assistive_teleop.experts import ScriptedExpert, make_expert, run_expert_episode
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
from assistive_teleop.teleop.operator import OperatorConfig, SimulatedOperator, TakeoverReason, run_assisted
from conftest import TRAIN_SEEDS, forecast_through


@pytest.fixture(scope="module")
def task(stack_task):
    return stack_task


class CountingForecaster(Forecaster):
    """The real forecaster, counting its forward passes and recording the history length each saw."""

    def __init__(self, inner: Forecaster) -> None:
        self.__dict__.update(inner.__dict__)
        self.calls: list[int] = []

    def forecast(self, history):  # type: ignore[override]
        self.calls.append(len(history))
        return super().forecast(history)


def test_rollout_forecasts_once_per_t_execute_and_feeds_back_real_states(task, tiny_checkpoint):
    fc = CountingForecaster(Forecaster.load(tiny_checkpoint))
    ctl = ForecastController(fc, t_execute=5)
    executed: list[tuple[np.ndarray, np.ndarray]] = []
    res = run_autonomous(task, ctl, seed=7, max_steps=31, on_step=lambda s, a, m: executed.append((s, a)))
    assert res.steps == 31
    # Step 0 holds (empty history); then one forward pass per 5 executed steps: at history 1, 6, 11, ...
    assert fc.calls == [1, 6, 11, 16, 21, 26]
    assert res.forward_passes == len(fc.calls)
    # The history holds the simulator's real states and the model's own actions, in order.
    states, actions, _ = ctl.history.last(len(ctl.history))
    np.testing.assert_allclose(states, np.stack([s for s, _ in executed]))
    np.testing.assert_allclose(actions, np.stack([a for _, a in executed]))
    # Executed actions 1..5 are the first forecast's actions 0..4.
    first = Forecaster.load(tiny_checkpoint)
    h = first.new_history()
    h.append(*executed[0])
    np.testing.assert_allclose(actions[1:6, :3], first.forecast(h).actions[:5, :3], atol=2e-3)


class SteeredForecaster(Forecaster):
    """The real forecaster with its forecast edited: close at once, every entity expected where the scene has
    it when the forecast is made, entity 0 shifted by ``offset`` (m, in the hand's frame)."""

    def __init__(self, inner: Forecaster, task, offset: float) -> None:  # type: ignore[no-untyped-def]
        self.__dict__.update(inner.__dict__)
        self.task, self.offset = task, offset

    def forecast(self, history):  # type: ignore[override]
        f = super().forecast(history)
        states, actions = f.states.copy(), f.actions.copy()
        actions[:, spec.ACTION_GRIPPER] = 1.0
        states[:, spec.STATE_OBJECTS] = self.task.observe()[spec.STATE_OBJECTS]
        states[:, spec.STATE_OBJECTS.start] += self.offset
        return replace(f, states=states, actions=actions)


def test_gripper_check_holds_a_change_the_scene_does_not_bear_out(task, tiny_checkpoint):
    def first_two_steps(offset: float, check: float | None) -> tuple[np.ndarray, ForecastController]:
        ctl = ForecastController(SteeredForecaster(Forecaster.load(tiny_checkpoint), task, offset), gripper_check=check)
        state = task.reset(3)
        ctl.reset()
        hold = ctl.act(task)  # step 0: empty history, hold with the gripper open
        assert hold[7] == 0.0
        ctl.record(state, hold)
        state = task.step(hold)
        action = ctl.act(task)  # step 1: the forecast closes
        ctl.record(state, action)
        task.step(action)
        ctl.act(task)
        return action, ctl

    action, ctl = first_two_steps(0.0, 0.01)  # the block is where the forecast expects it: close
    assert action[7] == 1.0 and ctl.gripper_holds == 0 and ctl.forward_passes == 1
    action, ctl = first_two_steps(0.05, 0.01)  # 5 cm from it: keep the gripper open, forecast afresh next step
    assert action[7] == 0.0 and ctl.forward_passes == 2 and ctl.gripper_holds == 2  # (and that one is held too)
    action, ctl = first_two_steps(0.05, None)  # off, the paper's loop: the forecast's command goes through
    assert action[7] == 1.0 and ctl.gripper_holds == 0
    with pytest.raises(ConfigError, match="gripper_check"):
        ForecastController(Forecaster.load(tiny_checkpoint), gripper_check=0.0)


class SlidingForecaster(CountingForecaster):
    """The real forecaster with the gripper edited: every forecast puts the close ``lead`` steps after its start,
    the slide of results/cpu/t_execute/ (each re-plan postpones the event by as much as time went on)."""

    def __init__(self, inner: Forecaster, lead: int) -> None:
        super().__init__(inner)
        self.lead = lead

    def forecast(self, history):  # type: ignore[override]
        f = super().forecast(history)
        actions = f.actions.copy()
        actions[:, spec.ACTION_GRIPPER] = 0.0
        actions[self.lead :, spec.ACTION_GRIPPER] = 1.0
        return replace(f, actions=actions)


def test_through_event_runs_a_forecast_through_the_gripper_change_a_re_plan_would_postpone(task, tiny_checkpoint):
    def run(lead: int, through: int | None) -> tuple[list[int], list[float]]:
        fc = SlidingForecaster(Forecaster.load(tiny_checkpoint), lead)
        ctl = ForecastController(fc, t_execute=5, through_event=through)
        grips: list[float] = []
        run_autonomous(task, ctl, seed=7, max_steps=31, on_step=lambda s, a, m: grips.append(float(a[7])))
        return fc.calls, grips

    calls, grips = run(12, None)  # the paper's loop: every 5 steps the close moves 12 steps ahead again
    assert calls == [1, 6, 11, 16, 21, 26] and max(grips) == 0.0
    calls, grips = run(12, 20)  # the first forecast runs through its close (index 12, episode step 13)
    assert calls[:2] == [1, 14] and grips.index(1.0) == 13
    calls, grips = run(22, 20)  # a change beyond through_event does not hold the forecast
    assert calls == [1, 6, 11, 16, 21, 26] and max(grips) == 0.0
    for bad in (5, 10**6):
        with pytest.raises(ConfigError, match="through_event"):
            ForecastController(Forecaster.load(tiny_checkpoint), t_execute=5, through_event=bad)


def test_operator_takes_over_on_a_grasp_away_from_the_object_and_not_on_one_at_it(task):
    task.reset(3)
    op = SimulatedOperator(task, make_expert("stack", 3), OperatorConfig())
    op.reset()
    ee = task.ee_pose()[:3]
    blue = task.entity_poses()[0][:3]
    toward = np.linspace(ee, blue, 30)
    away = np.linspace(ee, blue + np.array([0.0, 0.25, 0.05]), 30)
    assert op.judge(forecast_through(toward, close_at=25)) is None
    assert op.judge(forecast_through(away, close_at=25)) == TakeoverReason.BAD_GRASP
    outside = toward.copy()
    outside[-1, 2] = 0.3  # below the table
    assert op.judge(forecast_through(outside, close_at=29)) == TakeoverReason.LEAVES_WORKSPACE


def test_operator_reads_a_closed_command_as_holding_not_as_a_new_grasp(task):
    task.reset(3)
    op = SimulatedOperator(task, make_expert("stack", 3), OperatorConfig())
    op.reset()
    ee = task.ee_pose()[:3]
    carry = np.linspace(ee, ee + np.array([0.1, 0.1, 0.05]), 30)  # closed all along, nowhere near the block
    assert op.judge(forecast_through(carry, close_at=0)) == TakeoverReason.BAD_GRASP  # closing now, on nothing
    op.last_command = 1.0  # the hand was already commanded closed: this forecast carries, it does not grasp
    assert op.judge(forecast_through(carry, close_at=0)) is None


def test_operator_finishes_the_episode_itself_when_time_runs_out(task, tiny_checkpoint):
    # The tiny model cannot stack. Never giving up and with long cool-downs, the operator would nudge until the
    # horizon; the deadline makes it take over for good while its expert can still finish.
    ctl = ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10)
    cfg = OperatorConfig(give_up_after=1000, cooldown_s=30.0, progress_timeout_s=30.0, stall_window_s=30.0)
    op = SimulatedOperator(task, make_expert("stack", 13), cfg)
    steps: list[tuple[int, bool]] = []  # (who drove, past the deadline)
    res = run_assisted(task, ctl, op, seed=13, on_step=lambda s, a, m: steps.append((m, op.finishing)))
    assert res.reasons[-1] == TakeoverReason.DEADLINE
    assert res.success
    after = [m for m, late in steps if late]
    assert after and set(after) == {spec.ActionMode.HUMAN}  # no hand-back once the deadline is reached
    # Without the deadline the same operator never steps in, and the model fails.
    op_off = SimulatedOperator(task, make_expert("stack", 13), replace(cfg, deadline_factor=0.0))
    off = run_assisted(task, ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10), op_off, seed=13)
    assert TakeoverReason.DEADLINE not in off.reasons and not off.success


def test_operator_that_had_to_help_leaves_more_time_before_the_deadline(task, tiny_checkpoint):
    # The tiny model cannot stack, so the operator steps in. With the plain deadline it nudges and hands back;
    # once it has helped, a helped-deadline factor this large says its expert could not finish in time from
    # any later scene, so the first nudge is never handed back.
    def who_drove(cfg: OperatorConfig) -> list[int]:
        ctl = ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10)
        op = SimulatedOperator(task, make_expert("stack", 13), cfg)
        modes: list[int] = []
        run_assisted(task, ctl, op, seed=13, on_step=lambda s, a, m: modes.append(int(m)))
        return modes[modes.index(spec.ActionMode.HUMAN) :]

    assert spec.ActionMode.ROBOT in who_drove(OperatorConfig(deadline_factor_helped=0.0))  # handed back
    assert set(who_drove(OperatorConfig(deadline_factor_helped=100.0))) == {spec.ActionMode.HUMAN}
    with pytest.raises(ConfigError, match="deadline_factor_helped"):
        OperatorConfig(deadline_factor_helped=-1.0)


def test_operator_overrides_are_typed_and_bad_ones_say_what_is_wrong():
    cfg = OperatorConfig().with_overrides(["deadline_factor_helped=0", "give_up_after=2", "nudge-from-here=true"])
    assert (cfg.deadline_factor_helped, cfg.give_up_after, cfg.nudge_from_here) == (0.0, 2, True)
    assert OperatorConfig().with_overrides(["workspace_low=-1,-1,0.5"]).workspace_low == (-1.0, -1.0, 0.5)
    assert OperatorConfig().with_overrides([]) == OperatorConfig()
    for bad, says in [
        ("patience=3", "FIELD one of grasp_tolerance"),
        ("give_up_after", "expected FIELD=VALUE"),
        ("give_up_after=1.5", "give_up_after takes a whole number"),
        ("nudge_s=nan", "nudge_s takes a finite number"),
        ("deadline_factor=inf", "deadline_factor takes a finite number"),
        ("nudge_from_here=maybe", "nudge_from_here takes true or false"),
        ("workspace_low=0,0", "workspace_low takes three finite numbers, comma-separated"),
        # The config's own checks still apply, and say which override broke them.
        ("give_up_after=0", "operator override(s) give_up_after=0: OperatorConfig.lookahead_steps and give_up_after"),
        ("stall_window_s=0.01", "stall_window_s must span at least two control steps"),  # an empty stall window
        ("progress_timeout_s=-1", "progress_timeout_s must be positive"),
        ("max_nudge_s=0", "max_nudge_s must be positive"),
        ("cooldown_s=-1", "cooldown_s and workspace_margin must be >= 0"),
        ("workspace_low=1,1,1", "must be below workspace_high"),
    ]:
        with pytest.raises(ConfigError, match=re.escape(says)):
            OperatorConfig().with_overrides([bad])


def test_eval_hands_its_operator_overrides_to_every_assisted_episode(tmp_path, tiny_checkpoint):
    plain = OperatorConfig(deadline_factor_helped=0.0)
    assert run_job(Job("stack", "assistive", 13, str(tiny_checkpoint), operator=plain)).interventions > 1
    cmd = EvalCommand(
        checkpoint=tiny_checkpoint, tasks=("stack",), episodes=1, seed_start=13, modes=("assistive",), workers=1,
        out=tmp_path, operator=("deadline_factor_helped=0", "give_up_after=1"),
    )  # fmt: skip
    run_eval(cmd)
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["operator"] == json.loads(json.dumps(asdict(replace(plain, give_up_after=1))))
    assert results["tasks"]["stack"]["assistive"]["interventions"] == 1  # the same scene, with the override
    with pytest.raises(ConfigError, match="--operator configures the simulated person of the assistive modes"):
        run_eval(replace(cmd, modes=("auto_pretrained",)))


def test_collect_hands_its_operator_overrides_to_the_assisted_episodes(tmp_path, tiny_checkpoint):
    from assistive_teleop.collect import CollectConfig, collect
    from assistive_teleop.data.store import EpisodeStore

    out = tmp_path / "assisted.hdf5"
    over = ("give_up_after=1", "deadline_factor_helped=0")
    per_task = tmp_path / "checkpoints"  # a directory with one checkpoint per task, like checkpoints/cpu
    per_task.mkdir()
    (per_task / "stack").symlink_to(tiny_checkpoint, target_is_directory=True)
    cfg = CollectConfig(task="stack", episodes=1, seed=13, out=out, assist_checkpoint=per_task, operator=over,
                        progress=False)  # fmt: skip
    summary = collect(cfg)
    assert "--operator give_up_after=1 deadline_factor_helped=0" in summary["command"]
    with EpisodeStore.open(out) as st:
        ep = st.read(st.names()[0])
    assert ep.attrs["interventions"] == 1  # without the override this scene takes more (the eval test above)
    with pytest.raises(ConfigError, match="--operator configures the operator of --assist-checkpoint"):
        CollectConfig(task="stack", episodes=1, seed=1, out=out, operator=over)
    with pytest.raises(ConfigError, match="sets the operator's takeover_at with --takeover-at"):
        CollectConfig(
            task="stack", episodes=1, seed=1, out=out, assist_checkpoint=tiny_checkpoint, operator=("takeover_at=5",)
        )
    with pytest.raises(ConfigError, match="operator override 'patience=3'"):
        CollectConfig(
            task="stack", episodes=1, seed=1, out=out, assist_checkpoint=tiny_checkpoint, operator=("patience=3",)
        )


def _expert_until(task, seed: int, phase: str) -> ScriptedExpert:
    """The stack expert of ``seed`` drives from the scene's start until it begins ``phase``; returned to go on."""
    task.reset(seed)
    carrier = make_expert("stack", seed)
    carrier.reset(task)
    while carrier.phase != phase:
        task.step(carrier.act(task))
    return carrier


def _operator_watching_a_carry(task, seed: int) -> SimulatedOperator:
    """The expert of ``seed`` carries the blue block; an operator (seed + 1) watches from there."""
    _expert_until(task, seed, "carry")
    op = SimulatedOperator(task, make_expert("stack", seed + 1), OperatorConfig())
    op.reset()
    op.last_command = 1.0  # the hand is commanded closed on the block
    return op


def _operator_in_control_while_carrying(task, seed: int) -> SimulatedOperator:
    """The expert of ``seed`` carries the blue block; then an operator (seed + 1) takes over from there."""
    op = _operator_watching_a_carry(task, seed)
    op._take_over(TakeoverReason.STALL)
    return op


def test_a_nudge_from_here_skips_the_detour_back_to_carrying_height(task):
    carrier = _expert_until(task, 15, "lower")
    for _ in range(5):  # the block held over the orange one, on its way down
        task.step(carrier.act(task))
    other = make_expert("stack", 16)
    assert [s.name for s in other.plan(task)][:3] == ["lift", "carry", "lower"]
    other.reset(task, shortcut=True)
    assert [s.name for s in other.segments] == ["lower", "release", "retreat"]
    op = SimulatedOperator(task, make_expert("stack", 16), OperatorConfig(nudge_from_here=True))
    op.reset()
    op._take_over(TakeoverReason.STALL)
    assert op.expert.phase == "lower"
    task.reset(15)  # from the start nothing is a detour: approach, descend, grasp
    other.reset(task, shortcut=True)
    assert [s.name for s in other.segments][:3] == ["approach", "descend", "grasp"]


def test_a_nudge_from_just_above_the_place_but_to_the_side_goes_straight_there(task):
    """Held a centimetre above its place and a centimetre to the side (where the models stall before letting
    go), the block is put down from there: the lowering's goal is not 'from above' the hand, but it is near."""
    _expert_until(task, 15, "lower")

    def lower_goal() -> np.ndarray:  # the same person (seed 16) plans the same way each time
        return next(s for s in make_expert("stack", 16).plan(task) if s.name == "lower").goal(task)[:3]

    hold = task.hold_action()
    hold[:3] = lower_goal() + np.array([0.012, 0.0, 0.008])
    hold[7] = 1.0
    for _ in range(80):
        task.step(hold)
    d = task.ee_pose()[:3] - lower_goal()
    assert np.linalg.norm(d[:2]) > d[2] and np.linalg.norm(d) < 0.025, d  # beside rather than above; near
    other = make_expert("stack", 16)
    other.reset(task, shortcut=True)
    assert [s.name for s in other.segments] == ["lower", "release", "retreat"]


def test_operator_takes_over_on_a_release_away_from_the_goal_and_not_on_one_over_it(task):
    op = _operator_watching_a_carry(task, seed=15)
    ee, blue, orange = task.ee_pose()[:3], task.entity_poses()[0][:3], task.entity_poses()[1][:3]
    # Over the orange block, with the blue one held as it is now, resting on the orange one's top.
    place = orange + (ee - blue) + np.array([0.0, 0.0, 0.045 + 0.005])
    carry = np.linspace(ee, place, 30)
    assert op.judge(forecast_through(carry, close_at=0, open_at=29)) is None
    assert op.judge(forecast_through(carry, close_at=0)) is None  # still carrying at the horizon read
    assert op.judge(forecast_through(carry, close_at=0, open_at=5)) == TakeoverReason.BAD_RELEASE  # drops it
    # The hand closed on nothing (no block in it): opening is what the person would do, not a bad release.
    task.reset(15)
    assert op.judge(forecast_through(carry, close_at=0, open_at=5)) is None


def test_operator_taking_over_with_the_block_in_hand_places_it_and_finishes(task, tiny_checkpoint):
    # A take-over during the carry nudges through the release, the plan's last gripper change; with only
    # the retreat left a person does not hand back, so the operator finishes the episode.
    op = _operator_in_control_while_carrying(task, seed=14)
    assert op.expert.segments[0].gripper > 0.5  # the re-plan keeps the block in hand
    ctl = ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10)
    for _ in range(task.horizon):
        action, mode = op.step(ctl)
        assert mode == spec.ActionMode.HUMAN
        task.step(action)
        if task.success() and op.expert.done:
            break
    assert task.success() and op.finishing


def test_operator_grasps_again_when_the_object_slips_out_of_the_hand(task, tiny_checkpoint):
    op = _operator_in_control_while_carrying(task, seed=16)
    assert op.expert.segments[0].gripper > 0.5  # carrying
    hold = task.hold_action()
    for cmd in [0.0] * 15 + [1.0] * 25:  # the block drops, then the fingers close on nothing
        hold[7] = cmd
        task.step(hold)
    assert task.gripper_state() > 0.95
    op.step(ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10))
    assert op.in_control and op.expert.segments[0].gripper < 0.5  # re-planned: open, approach, grasp again


def test_assisted_episode_records_both_modes_and_counts_manual_time(task, tiny_checkpoint):
    # A 12-step-trained model cannot stack: the operator must step in, and every step says who drove.
    ctl = ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10)
    op = SimulatedOperator(task, make_expert("stack", 11), OperatorConfig(nudge_s=1.0, cooldown_s=0.5))
    modes: list[int] = []
    res = run_assisted(task, ctl, op, seed=11, on_step=lambda s, a, m: modes.append(m))
    assert res.interventions >= 1
    assert set(modes) <= {spec.ActionMode.ROBOT, spec.ActionMode.HUMAN}
    assert spec.ActionMode.HUMAN in modes
    assert res.human_steps == modes.count(spec.ActionMode.HUMAN)
    assert res.manual_time_s == pytest.approx(res.human_steps / 20.0)
    assert len(modes) == res.steps


def test_eval_writes_every_output_with_the_right_columns(tmp_path, tiny_checkpoint):
    out = tmp_path / "eval"
    cmd = EvalCommand(
        checkpoint=tiny_checkpoint, scratch_checkpoint=tiny_checkpoint, tasks=("stack",), episodes=2,
        seed_start=500, workers=1, out=out,
    )  # fmt: skip
    summary = run_eval(cmd)
    for name in ("results.json", "results.csv", "episodes.csv", "table.md", "success.png"):
        assert (out / name).is_file(), name
    js = json.loads((out / "results.json").read_text())
    assert set(js) >= {"tasks", "average", "checkpoint", "seeds", "command", "operator"}
    assert js["operator"] == json.loads(json.dumps(asdict(OperatorConfig())))  # the whole config used
    assert js["seeds"] == [500, 501]
    cells = js["tasks"]["stack"]
    assert set(cells) == {"manual", "auto_scratch", "auto_pretrained", "assistive"}
    assert cells["manual"]["episodes"] == 2 and cells["manual"]["success_rate"] == 1.0
    assert cells["manual"]["manual_time_s"] > 3.0
    assert cells["auto_pretrained"]["manual_time_s"] == 0.0
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["task", "mode", "episodes", "success_rate", "manual_time_s", "interventions", "mean_steps"]
    assert len(rows) == 4
    table = (out / "table.md").read_text()
    assert "A. Block stacking" in table and "Average" in table
    assert summary["average"]["manual"]["success_rate"] == 1.0


def test_an_episode_the_simulator_breaks_counts_as_failed_and_the_next_one_runs(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working directory
    harness._task.cache_clear()
    harness._task("stack").env.sim.model.opt.gravity[:] = np.nan  # this worker's physics diverges at once
    broken = run_job(Job("stack", "manual", 3000000, None))
    assert not broken.success and broken.reasons.startswith(SIMULATOR_ERROR)
    assert "non-finite state" in broken.reasons
    again = run_job(Job("stack", "manual", 3000000, None))  # on a rebuilt simulator
    assert again.success and again.reasons == ""


def test_eval_executes_t_execute_actions_per_forecast(tiny_checkpoint):
    r = run_job(Job("stack", "auto_pretrained", 7, str(tiny_checkpoint), t_execute=20))
    # Step 0 holds (empty history), then one forward pass per 20 executed steps.
    assert r.forward_passes == -(-(r.steps - 1) // 20)
    assert r.forward_passes < run_job(Job("stack", "auto_pretrained", 7, str(tiny_checkpoint))).forward_passes
    with pytest.raises(ConfigError, match="through_event"):  # the job's through_event reaches the controller
        run_job(Job("stack", "auto_pretrained", 7, str(tiny_checkpoint), t_execute=20, through_event=20))


def test_eval_refuses_seeds_the_checkpoint_trained_on(tmp_path, tiny_checkpoint):
    assert training_seeds(tiny_checkpoint)["stack"] == set(TRAIN_SEEDS)
    cmd = EvalCommand(
        checkpoint=tiny_checkpoint, tasks=("stack",), episodes=3, seed_start=1, modes=("auto_pretrained",),
        workers=1, out=tmp_path,
    )  # fmt: skip
    with pytest.raises(
        ConfigError, match=r"trained \(or was chosen\) on 2 of the evaluation scenes of stack \(seeds 1..2\)"
    ):
        run_eval(cmd)


def test_eval_warns_when_the_checkpoint_never_trained_on_the_task(tmp_path, tiny_checkpoint, capsys):
    cmd = EvalCommand(
        checkpoint=tiny_checkpoint, tasks=("drawer_open",), episodes=1, seed_start=3000000,
        modes=("auto_pretrained", "assistive"), workers=1, out=tmp_path,
    )  # fmt: skip
    run_eval(cmd)
    err = capsys.readouterr().err
    assert err.count("warning: checkpoint") == 1  # once per task and checkpoint, not per mode
    assert f"{tiny_checkpoint} was trained on stack, not on drawer_open" in err
    capsys.readouterr()
    run_eval(replace(cmd, tasks=("stack",), modes=("auto_pretrained",)))
    assert "warning: checkpoint" not in capsys.readouterr().err
    # A run directory (the app and Forecaster.load take its best/) is read the same way; what cannot be read is
    # left to loading the checkpoint to report, not to the warning.
    from_run_dir = untrained_task_warning(tiny_checkpoint.parent, "drawer_open")
    assert from_run_dir is not None and "was trained on stack, not on drawer_open" in from_run_dir
    assert untrained_task_warning(tmp_path / "not_a_checkpoint", "stack") is None


def test_eval_refuses_unknown_modes_and_missing_checkpoints(tmp_path):
    with pytest.raises(ConfigError, match="unknown mode"):
        run_eval(EvalCommand(modes=("telepathy",), out=tmp_path))
    with pytest.raises(ConfigError, match="needs --scratch-checkpoint"):
        run_eval(EvalCommand(modes=("auto_scratch",), out=tmp_path))


def test_recorded_assisted_episode_replays_and_marks_who_drove(task, tiny_checkpoint):
    from assistive_teleop.teleop.operator import record_assisted_episode

    ctl = ForecastController(Forecaster.load(tiny_checkpoint), t_execute=10)
    op = SimulatedOperator(task, make_expert("stack", 12), OperatorConfig(nudge_s=1.0, progress_timeout_s=3.0))
    ep = record_assisted_episode(task, ctl, op, seed=12)
    assert set(np.unique(ep.action_mode)) == {spec.ActionMode.ROBOT, spec.ActionMode.HUMAN}
    assert ep.attrs["manual_time_s"] == pytest.approx(ep.human_steps / 20.0)
    # The stored simulator states reproduce the stored state vectors.
    for t in (0, len(ep) // 2, len(ep) - 1):
        np.testing.assert_allclose(task.set_sim_state(ep.sim_states[t]), ep.state_vec[t], atol=1e-9)


def test_forecast_quality_measures_model_and_both_baselines_on_the_same_cuts(task, tiny_checkpoint):
    from assistive_teleop.eval.forecast_quality import evaluate_forecasts

    eps = [run_expert_episode(task, make_expert("stack", s), s, max_steps=90) for s in (40, 41, 42)]
    out = evaluate_forecasts(Forecaster.load(tiny_checkpoint), eps[:2], eps[2:], stride=30)
    assert out["cuts"] == len(range(10, 90 - 10, 30))
    for name in ("model", "constant_velocity", "nearest_neighbour"):
        assert 0.0 < out[name]["ade_m"] < 1.0 and out[name]["fde_m"] >= 0.0
    # Retrieval from the same demonstrations it is tested on is exact: a check that it really retrieves.
    exact = evaluate_forecasts(Forecaster.load(tiny_checkpoint), eps[2:], eps[2:], stride=30)
    assert exact["nearest_neighbour"]["ade_m"] < 1e-9
    short = [run_expert_episode(task, make_expert("stack", 43), 43, max_steps=15)]
    with pytest.raises(DatasetError, match="no cut points"):
        evaluate_forecasts(Forecaster.load(tiny_checkpoint), eps[:2], short, stride=30)


def test_collect_with_an_assist_checkpoint_stores_assisted_episodes(tmp_path, tiny_checkpoint):
    from assistive_teleop.collect import CollectConfig, collect
    from assistive_teleop.data.store import EpisodeStore

    out = tmp_path / "assisted.hdf5"
    summary = collect(CollectConfig(task="stack", episodes=1, seed=60, out=out, assist_checkpoint=tiny_checkpoint,
                                    nudge_from_here=True, t_execute=5, progress=False))  # fmt: skip
    assert summary["episodes"] == 1
    assert "--assist-checkpoint" in summary["command"] and "--nudge-from-here" in summary["command"]
    assert "--t-execute 5" in summary["command"]
    with EpisodeStore.open(out) as st:
        ep = st.read(0)
    assert ep.seed == 60 and ep.attrs.get("assisted") and ep.attrs["t_execute"] == 5
    assert spec.ActionMode.ROBOT in ep.action_mode and spec.ActionMode.HUMAN in ep.action_mode


def test_scheduled_takeovers_branch_off_the_models_path_and_the_expert_finishes(tmp_path, task, tiny_checkpoint):
    """``collect --takeover-at K1 K2``: the robot drives each episode's first K steps whatever it forecasts (the
    tiny model cannot stack, and the operator would have stepped in at once), then the operator takes over for
    good; K cycles over the seeds."""
    from assistive_teleop.collect import CollectConfig, collect
    from assistive_teleop.data.store import EpisodeStore

    out = tmp_path / "branches.hdf5"
    cfg = CollectConfig(task="stack", episodes=3, seed=61, out=out, assist_checkpoint=tiny_checkpoint, workers=2,
                        nudge_from_here=True, takeover_at=(7, 30), progress=False)  # fmt: skip
    summary = collect(cfg)
    assert "--takeover-at 7 30" in summary["command"]
    with EpisodeStore.open(out) as st:
        eps = [st.read(n) for n in st.names()]
    assert [ep.seed for ep in eps] == [61, 62, 63]
    for ep, k in zip(eps, (7, 30, 7), strict=True):
        assert ep.attrs["takeover_at"] == k and ep.attrs["interventions"] == 1
        robot = np.full(len(ep), spec.ActionMode.HUMAN)
        robot[:k] = spec.ActionMode.ROBOT
        np.testing.assert_array_equal(ep.action_mode, robot)  # k robot steps, then the operator to the end
    assert summary["successes"] >= 2  # the expert finishes the scenes from where the model left them
    # Unscheduled, the same operator takes over from this model at once, on the first forecast it reads.
    modes: list[int] = []
    op = SimulatedOperator(task, make_expert("stack", 61), OperatorConfig(nudge_from_here=True))
    ctl = ForecastController(Forecaster.load(tiny_checkpoint))
    res = run_assisted(task, ctl, op, 61, on_step=lambda s, a, m: modes.append(m))
    assert modes.index(spec.ActionMode.HUMAN) == 1 and res.reasons[0] == TakeoverReason.BAD_GRASP
    with pytest.raises(ConfigError, match="takeover-at"):
        CollectConfig(task="stack", episodes=1, seed=1, out=out, takeover_at=(5,))
    with pytest.raises(ConfigError, match="at least 1"):
        CollectConfig(task="stack", episodes=1, seed=1, out=out, assist_checkpoint=tiny_checkpoint, takeover_at=(0,))
    with pytest.raises(ConfigError, match="takeover_at must be >= 0"):
        OperatorConfig(takeover_at=-1)


class _ReachTo(ScriptedExpert):
    """Sends the hand to one fixed pose, the hand open."""

    def __init__(self, goal: np.ndarray) -> None:
        from assistive_teleop.experts.base import ExpertStyle

        super().__init__(rng=0, style=ExpertStyle())
        self.goal = goal

    def plan(self, task):
        from assistive_teleop.experts.base import OPEN, Segment

        return [Segment("reach", lambda t: self.goal, OPEN, speed=0.3)]


# The arm's joints where the model had left them on nut dev scene 3000016 (assist_failures_dev): the shoulder
# (joint 2) and the elbow (joint 4) at their limits, the arm stretched out. Sent back towards its base from there,
# the hand does not move.
LOCKED_Q = np.array([-0.38, 1.76, -0.02, -0.07, 0.01, 1.08, -0.84])


@pytest.mark.parametrize("unlock", [True, False])
def test_operator_backs_a_locked_hand_out_towards_its_start_then_replans(task, unlock: bool) -> None:
    # From a locked arm (a joint at its limit, the hand still and far from where it is sent) the person backs the
    # hand out towards where the episode began, 1.5 cm a step for unlock_s, then re-plans; without it the hand
    # stays locked.
    cfg = OperatorConfig(max_nudge_s=60.0, unlock_after_s=1.0 if unlock else 0.0)
    task.reset(3)
    home = task.ee_pose()
    robot, sim = task.env.robots[0], task.sim
    sim.data.qpos[robot._ref_joint_pos_indexes] = LOCKED_Q
    sim.data.qvel[robot._ref_joint_vel_indexes] = 0.0
    sim.forward()
    assert task.arm_joint_margins()[[1, 3]].max() < cfg.lock_margin
    op = SimulatedOperator(task, _ReachTo(np.concatenate([[-0.136, -0.17, 0.83], task.ee_pose()[3:]])), cfg)
    op.reset()
    op._home = home  # the hand's pose at the episode's start, before the model drove the arm out
    op._take_over(TakeoverReason.STALL)
    backing, margins = [], []
    for _ in range(120):
        ee, was_backing = task.ee_pose(), op._backing > 0
        action, mode = op.step(None)  # type: ignore[arg-type]  # the person drives throughout: no hand-back
        assert mode == spec.ActionMode.HUMAN
        if was_backing:  # exactly 1.5 cm from the hand towards its start pose, the start's orientation, hand open
            step = action[:3] - ee[:3]
            assert np.linalg.norm(step) == pytest.approx(cfg.unlock_speed / 20, rel=1e-6)
            assert np.dot(step, home[:3] - ee[:3]) / np.linalg.norm(step) / np.linalg.norm(home[:3] - ee[:3]) > 0.999
            np.testing.assert_allclose(action[3:7], home[3:], atol=1e-9)
            assert action[7] == op.last_command == 0.0
        backing.append(was_backing)
        task.step(action)
        margins.append(float(task.arm_joint_margins().min()))
    off_goal = float(np.linalg.norm(task.ee_pose()[:3] - op.expert.goal[:3]))
    if not unlock:  # it stays locked: a joint at its limit, the hand 11 cm short of where it is sent
        assert op.unlocks == 0 and not any(backing)
        assert max(margins[-20:]) < cfg.lock_margin and off_goal > 0.1
        return
    n = int(cfg.unlock_s * 20)
    first = backing.index(True)
    assert op.unlocks == 1 and backing[first : first + n + 1] == [True] * n + [False]  # one back-out, then the expert
    assert first >= cfg.unlock_after_s * 20 and max(margins[: first - 1]) < cfg.lock_margin
    assert margins[-1] > 0.1 and off_goal < 0.02  # out of the corner: the re-planned hand gets where it is sent
    with pytest.raises(ConfigError, match="unlock_"):
        OperatorConfig(unlock_s=-1.0)
