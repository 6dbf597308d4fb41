"""The measurement scripts' own arithmetic (scripts/ is not a package: loaded by path)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

from assistive_teleop import geometry, spec


def _script(name: str) -> ModuleType:
    path = Path(__file__).parents[1] / "scripts" / f"{name}.py"
    module_spec = importlib.util.spec_from_file_location(name, path)
    assert module_spec is not None and module_spec.loader is not None
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module  # dataclasses look their module up while the class is being made
    module_spec.loader.exec_module(module)
    return module


def test_object_gain_moves_the_object_in_the_world_and_nothing_else() -> None:
    shifted = _script("object_gain").shifted
    rng = np.random.default_rng(0)
    k = 5
    states = rng.normal(size=(k, spec.STATE_DIM))
    states[:, 3:7] = geometry.quat_normalize(rng.normal(size=(k, 4)))  # EE orientations, world frame
    delta = np.array([0.03, -0.01, 0.02])
    moved = shifted(states, delta, slot=1)
    world = lambda s: s[:, :3] + geometry.quat_rotate(s[:, 3:7], s[:, spec.object_slice(1)][:, :3])  # noqa: E731
    assert np.allclose(world(moved) - world(states), delta)
    untouched = np.ones(spec.STATE_DIM, bool)
    untouched[spec.object_slice(1).start : spec.object_slice(1).start + 3] = False
    assert np.array_equal(moved[:, untouched], states[:, untouched])


def test_replan_drift_counts_moves_between_consecutive_forecasts_only() -> None:
    flip_moves = _script("replan_drift").flip_moves
    # (episode step of the forecast, predicted step of the next gripper flip or None)
    events = [(1, 50), (11, 55), (21, 65), (31, None), (41, 70), (51, 70)]
    assert flip_moves(events, 10) == [5, 10, 0]  # 21 -> 41 is not one re-plan apart: skipped
    assert flip_moves([(1, None), (11, None)], 10) == []


def test_merge_evals_recomputes_the_table_from_the_episode_rows_and_refuses_duplicates(tmp_path: Path) -> None:
    import json

    import pytest

    from assistive_teleop.errors import ConfigError
    from assistive_teleop.eval.harness import EpisodeResult
    from assistive_teleop.eval.report import write_report

    def ep(task: str, mode: str, seed: int, success: bool, manual: float) -> EpisodeResult:
        return EpisodeResult(task, mode, seed, success, 100, manual, int(manual > 0), 10)

    write_report([ep("stack", "assistive", 1, True, 2.0), ep("stack", "assistive", 2, False, 4.0)], tmp_path / "a", {})
    write_report([ep("drawer_open", "assistive", 1, True, 0.0)], tmp_path / "b", {})
    merge = _script("merge_evals").merge
    summary = merge(tmp_path / "m", [tmp_path / "a", tmp_path / "b"], command="two lanes")
    on_disk = json.loads((tmp_path / "m" / "results.json").read_text())
    assert on_disk["command"] == "two lanes" and on_disk["seeds"] == [1, 2]
    assert summary["tasks"]["stack"]["assistive"]["success_rate"] == 0.5
    assert summary["tasks"]["stack"]["assistive"]["manual_time_s"] == 3.0
    assert summary["tasks"]["drawer_open"]["assistive"]["episodes"] == 1
    assert summary["average"]["assistive"]["success_rate"] == pytest.approx((0.5 + 1.0) / 2)  # over tasks
    with pytest.raises(ConfigError, match="more than one directory"):
        merge(tmp_path / "m2", [tmp_path / "a", tmp_path / "a"], command="twice")
    with pytest.raises(ConfigError, match=r"no episodes\.csv"):
        merge(tmp_path / "m3", [tmp_path], command="none")


def test_operator_flags_tells_a_flag_in_the_executed_part_from_one_beyond_the_replan() -> None:
    from assistive_teleop.forecast.forecaster import Forecast

    flags_of = _script("operator_flags").flags_of

    def forecast(close_at: int | None) -> Forecast:
        actions = np.zeros((150, spec.ACTION_DIM))
        if close_at is not None:
            actions[close_at:, 7] = 1.0
        return Forecast(
            states=np.zeros((150, spec.STATE_DIM)), actions=actions, gripper_prob=np.zeros(150),
            command_prob=np.zeros(150), start_step=0, past_steps=10, latency_s=0.0,
        )  # fmt: skip

    def judge(f: Forecast, k: int) -> str | None:  # flags any close still ahead in what it is shown
        return "closes" if np.any(f.actions[k:, 7] > 0.5) else None

    assert flags_of(forecast(None), 5, 40, judge) is None
    assert flags_of(forecast(20), 5, 40, judge) == ("closes", True)
    assert flags_of(forecast(50), 5, 40, judge) == ("closes", False)  # only beyond the next re-plan at 40
    grasp_error = _script("operator_flags").grasp_error
    f = forecast(20)
    f.actions[:, :3] = np.arange(150)[:, None] * np.array([0.001, 0.0, 0.0])  # moving along x, 1 mm per step
    assert grasp_error(f, [0.015, 0.0, 0.01]) == [0.005, 0.0, -0.01]  # closes at x = 0.020
    assert grasp_error(forecast(None), [0.0, 0.0, 0.0]) is None


def test_paired_counts_scenes_solved_by_one_setting_only_and_signs_them() -> None:
    import pytest

    from assistive_teleop.eval.harness import EpisodeResult

    paired = _script("paired")
    ep = lambda seed, ok, mode="auto_pretrained": EpisodeResult("kit_hexagon", mode, seed, ok, 500, 0.0, 0, 10)  # noqa: E731
    a = [ep(0, True), ep(1, False), ep(2, False), ep(3, True), ep(9, True)]  # seed 9 is A's alone: not compared
    b = [ep(0, True), ep(1, True), ep(2, True), ep(3, False), ep(4, True, "assistive")]
    row = paired.compare(a, b, "auto_pretrained")["kit_hexagon"]
    assert (row["scenes"], row["a"], row["b"], row["both"], row["only_a"], row["only_b"]) == (4, 2, 3, 1, 1, 2)
    assert row["p"] == pytest.approx(1.0)  # 1 of 3 discordant: P(<=1 or >=2 of 3) = 1
    assert paired.sign_test(0, 8) == pytest.approx(2 / 256)
    assert paired.sign_test(0, 0) == 1.0
    with pytest.raises(ValueError, match="share no"):
        paired.compare(a, b, "assistive")


def test_phases_reads_the_grasp_in_the_object_frame_the_carry_and_the_gap_from_ee_relative_states() -> None:
    phases = _script("phases").phases
    T, t_close = 40, 10
    yaw = geometry.quat_from_yaw(np.pi / 2)  # entity 0 turned 90 deg: its x axis is the world's y
    obj = np.tile(np.concatenate([[0.5, 0.0, 0.8], yaw]), (T, 1))
    goal = np.tile(np.concatenate([[0.5, 0.3, 1.0], geometry.quat_from_yaw(0.0)]), (T, 1))
    ee = np.tile(np.concatenate([[0.5, -0.05, 0.82], geometry.quat_from_yaw(0.3)]), (T, 1))
    carry = np.linspace(0.0, 0.2, T - t_close)[:, None] * np.array([0.0, 1.0, 0.5]) / np.linalg.norm([0, 1, 0.5])
    obj[t_close:, :3] += carry  # after the close the object travels 200 mm with the hand
    ee[t_close:, :3] += carry
    states = np.zeros((T, spec.STATE_DIM))
    states[:, spec.STATE_EE_POSE] = ee
    states[:, spec.object_slice(0)] = geometry.relative_pose(ee, obj)
    states[:, spec.object_slice(1)] = geometry.relative_pose(ee, goal)
    actions = np.zeros((T, spec.ACTION_DIM))
    actions[:, spec.ACTION_POSE] = ee + np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0])  # 1 cm ahead along world y
    actions[t_close:, 7] = 1.0
    p = phases(states, actions, success=False)
    assert p.close_step == t_close
    # the hand 5 cm along world -y from the object = 5 cm along the object's own -x; 2 cm above
    np.testing.assert_allclose(p.grasp_offset, [-0.05, 0.0, 0.02], atol=1e-9)
    assert abs(p.moved_mm - 200.0) < 1e-6
    closest = np.min(np.linalg.norm(obj[:, :3] - goal[:, :3], axis=1))
    assert abs(p.gap_mm - 1000 * closest) < 1e-6 and p.gap_step == T - 1
    never = phases(states, np.zeros_like(actions), success=False)
    np.testing.assert_allclose(p.target_offset, [-0.04, 0.0, 0.02], atol=1e-9)  # world +y: the object's +x
    assert never.close_step is None and never.grasp_offset is None and never.moved_mm == 0.0


def test_pointer_weights_splits_the_forecast_at_the_demos_close_and_reads_the_models_own_pointer() -> None:
    import torch

    from assistive_teleop.forecast import Forecaster
    from assistive_teleop.model import ForecastTransformer, ModelConfig

    script = _script("pointer_weights")
    w = np.array([[1.0, 0.0], [0.8, 0.2], [0.2, 0.8], [0.0, 1.0]])
    before, after = script.split_by_close(w, 2)
    np.testing.assert_allclose(before, [0.9, 0.1])
    np.testing.assert_allclose(after, [0.1, 0.9])
    assert script.split_by_close(w, -3)[0] is None and script.split_by_close(w, 9)[1] is None  # a close outside
    # A tiny pointer model with random pointer weights, so that its gate and weights differ from step to step:
    # the script must read the forecast's own steps (the T_f after the past), as the network computed them.
    from assistive_teleop.model.network import pointer_parts

    torch.manual_seed(0)
    model = ForecastTransformer(ModelConfig(n_layer=1, n_head=1, n_embd=16, block_size=32, object_pointer=True))
    torch.nn.init.normal_(model.pointer.weight, std=2.0)
    forecaster = Forecaster(model.eval(), past_steps=20, future_steps=12, fast=False)
    rng = np.random.default_rng(0)
    past = 5
    states, actions = rng.normal(size=(past, spec.STATE_DIM)), rng.normal(size=(past, spec.ACTION_DIM))
    states[:, spec.STATE_EE_POSE.start + 3 : spec.STATE_EE_POSE.stop] = [0.0, 0.0, 0.0, 1.0]
    states[:, spec.object_slice(2)] = 0.0  # entity 2 absent: no weight
    gate, weights = script.action_pointer(forecaster, states, actions)
    history = forecaster.new_history()
    history.extend(states, actions)
    t, _, _ = forecaster._inputs(history)
    outs: list[torch.Tensor] = []
    hook = model.pointer.register_forward_hook(lambda _m, _i, o: outs.append(o.detach()))
    with torch.no_grad():
        model(t["state"], t["action"], t["tokens"], t["observed"])  # every step of the window
    hook.remove()
    g, w, _ = pointer_parts(outs[0], torch.as_tensor(states[-1:], dtype=torch.float32), False)
    np.testing.assert_allclose(gate, g[0, past : past + 12, 1, 0].numpy(), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(weights, w[0, past : past + 12, 1].numpy(), rtol=1e-5, atol=1e-6)
    assert np.ptp(gate) > 0.01 and np.all(weights[:, 2] == 0.0)  # it varies over the steps; absent: no weight


def test_job_times_reads_each_completed_jobs_stamps_and_skips_logs_spans_and_unstamped_markers(tmp_path: Path) -> None:
    import json

    job_times = _script("job_times").job_times
    stamps = {"started": "2026-12-22T08:00:00Z", "finished": "2026-12-22T08:12:30Z"}
    (tmp_path / "train" / "stack").mkdir(parents=True)
    (tmp_path / "train" / "stack" / "scratch.json").write_text(json.dumps(stamps))
    (tmp_path / "corpus.json").write_text(
        json.dumps({"started": "2026-12-22T07:00:00Z", "finished": "2026-12-22T07:36:40Z"})
    )
    (tmp_path / "pretrain.json").write_text(json.dumps({"wall_s": 5.0}))  # a marker from before the stamps
    (tmp_path / "runs.json").write_text(json.dumps({"runs": []}))
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "x.json").write_text(json.dumps(stamps))
    assert job_times(tmp_path) == {"corpus": 2200.0, "train/stack/scratch": 750.0}


def test_candidate_errors_measures_every_candidate_as_validation_does_and_ranks_against_success(
    tmp_path: Path, tiny_checkpoint: Path, stack_demos: list
) -> None:
    import json
    import shutil

    from assistive_teleop.train.checkpoint import load_checkpoint
    from assistive_teleop.train.loop import _fixed_windows, evaluate
    from assistive_teleop.train.presets import TINY

    ce = _script("candidate_errors")
    run = tmp_path / "run"
    shutil.copytree(tiny_checkpoint.parent, run)  # best/ and last/ of a 12-step run
    steps = sorted({json.loads((run / d / "config.json").read_text())["training"]["steps"] for d in ("best", "last")})
    (run / "selection.json").write_text(json.dumps({"candidates": [{"step": steps[-1], "success_rate": 0.5}]}))
    rows = ce.candidate_errors(run, stack_demos, windows=16)
    assert [r["step"] for r in rows] == steps and rows[-1]["success_rate"] == 0.5
    ck = load_checkpoint(rows[-1]["path"])
    v = evaluate(ck.model, _fixed_windows(stack_demos, TINY, 16, seed=0), TINY)
    assert (rows[-1]["ee_ade"], rows[-1]["ee_ade_near"]) == (v["ee_ade"], v["ee_ade_near"])
    assert ce.spearman([1.0, 2.0, 3.0], [0.3, 0.2, 0.1]) == -1.0
    assert ce.spearman([1.0, 2.0, 3.0], [0.0, 0.0, 0.0]) is None  # no ranking to compare
    # The carried-on baselines, by hand on the same windows: in the window frame the last observed EE is at 0.
    still, moving = ce.carry_on_errors(stack_demos, "tiny", 16, 0.0), ce.carry_on_errors(stack_demos, "tiny", 16, 1.0)
    errs, near_errs = [], []
    for b in _fixed_windows(stack_demos, TINY, 16, seed=0):
        for i in range(len(b.state)):
            tp = int(b.observed[i].sum())
            last, v = b.state[i, tp - 1, :3], b.state[i, tp - 1, :3] - b.state[i, max(tp - 2, 0), :3]
            for t in np.flatnonzero(b.loss_mask[i]):
                k = t - tp + 1
                errs.append(
                    (np.linalg.norm(b.state[i, t, :3] - last), np.linalg.norm(b.state[i, t, :3] - last - k * v))
                )
                if k <= spec.T_EXECUTE:
                    near_errs.append(errs[-1])
    np.testing.assert_allclose([still["ee_ade"], moving["ee_ade"]], np.mean(errs, axis=0), rtol=1e-4)
    np.testing.assert_allclose([still["ee_ade_near"], moving["ee_ade_near"]], np.mean(near_errs, axis=0), rtol=1e-4)


def test_forecast_points_compares_each_forecasts_executed_steps_with_the_demos_own(
    tiny_checkpoint: Path, stack_demos: list
) -> None:
    from assistive_teleop.forecast import Forecaster, History
    from assistive_teleop.forecast.forecaster import Forecast

    fp = _script("forecast_points")
    demo = stack_demos[0]

    class Replay:  # forecasts the demonstration's own future from step len(history) on, `late` steps behind
        def __init__(self, late: int) -> None:
            self.late = late

        def new_history(self) -> History:
            return History()

        def forecast(self, history: History) -> Forecast:
            c = len(history) - self.late
            s, a = demo.state_vec[c : c + 24].copy(), demo.action_vec[c : c + 24].copy()
            a[:, spec.ACTION_GRIPPER] = a[:, spec.ACTION_GRIPPER] > 0.5
            return Forecast(s, a, s[:, 7], a[:, 7], len(history), len(history), 0.0)

    exact = fp.point_errors(Replay(0), [demo], [1, 11, 115])
    assert exact[115]["action_mm"] == []  # 115 + T_e is past the demo's 120 steps
    assert exact[1] == exact[11] == {"action_mm": [0.0], "state_mm": [0.0], "command": [0.0]}
    late = fp.point_errors(Replay(1), [demo], [11])[11]
    want = 1000 * np.linalg.norm(demo.action_vec[10:20, :3] - demo.action_vec[11:21, :3], axis=1).mean()
    np.testing.assert_allclose(late["action_mm"], [want])
    assert want > 1.0
    # The real forecaster, by hand at one point: the history is the demo's first c steps.
    forecaster = Forecaster.load(tiny_checkpoint, fast=False)
    got = fp.point_errors(forecaster, stack_demos[:2], [21])[21]
    history = forecaster.new_history()
    history.extend(stack_demos[1].state_vec[:21], stack_demos[1].action_vec[:21])
    f = forecaster.forecast(history)
    hand = 1000 * np.linalg.norm(f.actions[:10, :3] - stack_demos[1].action_vec[21:31, :3], axis=1).mean()
    np.testing.assert_allclose(got["action_mm"][1], hand, rtol=1e-6)
    rows = fp.summary({21: got, 5: {"action_mm": [], "state_mm": [], "command": []}})
    assert [r["point"] for r in rows] == [21] and rows[0]["episodes"] == 2
    assert rows[0]["action_mm"] == np.mean(got["action_mm"])
    # Closed loop on the demo's own scene: no drift before the first forecast; later, the rollout's own steps.
    from assistive_teleop.forecast.rollout import ForecastController, run_autonomous
    from assistive_teleop.sim import make_task

    loop = fp.closed_loop_errors(forecaster, [demo], [1, 11, 115])
    assert loop[115]["drift_mm"] == [] and loop[1]["drift_mm"][0] < 1e-6
    steps: list[tuple[np.ndarray, np.ndarray]] = []
    task = make_task("stack", seed=demo.seed)
    try:
        run_autonomous(
            task,
            ForecastController(forecaster),
            demo.seed,
            max_steps=21,
            on_step=lambda s, a, m: steps.append((s.copy(), a.copy())),
        )
    finally:
        task.close()
    s, a = (np.array(x) for x in zip(*steps, strict=True))
    np.testing.assert_allclose(loop[11]["drift_mm"], [1000 * np.linalg.norm(s[10, :3] - demo.state_vec[10, :3])])
    hand = 1000 * np.linalg.norm(a[11:21, :3] - demo.action_vec[11:21, :3], axis=1).mean()
    np.testing.assert_allclose(loop[11]["action_mm"], [hand], rtol=1e-6)
    assert loop[11]["drift_mm"][0] > 0.1  # the tiny model's own steps are not the expert's
    # The mixed histories: the rollout's observed states with the demo's actions, and the other way round.
    for key, (hs, ha) in {
        "own_states_demo_actions_mm": (s, demo.action_vec),
        "demo_states_own_actions_mm": (demo.state_vec, a),
    }.items():
        history = forecaster.new_history()
        history.extend(hs[:11], ha[:11])
        mixed = forecaster.forecast(history).actions[:10, :3]
        want = 1000 * np.linalg.norm(mixed - demo.action_vec[11:21, :3], axis=1).mean()
        np.testing.assert_allclose(loop[11][key], [want], rtol=1e-6)
    assert loop[11]["own_states_demo_actions_mm"] != loop[11]["demo_states_own_actions_mm"]
