"""Forecast uncertainty (spread from truncated histories), the ask-for-help rule, and where it is used:
the session (pause + wait), the simulated operator (answers by taking over) and the eval mode assistive_ask."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from assistive_teleop.errors import ConfigError
from assistive_teleop.eval.harness import Job, run_job
from assistive_teleop.eval.uncertainty import correlations, spread_vs_error
from assistive_teleop.experts import make_expert
from assistive_teleop.forecast import Forecaster
from assistive_teleop.forecast.rollout import ForecastController
from assistive_teleop.teleop.help import AskForHelp
from assistive_teleop.teleop.operator import SimulatedOperator, TakeoverReason, run_assisted
from assistive_teleop.teleop.session import ForecastPolicy, Mode, SessionConfig, TeleopSession
from assistive_teleop.train.presets import TINY


@pytest.fixture(scope="module")
def task(stack_task):
    return stack_task


@pytest.fixture(scope="module")
def episodes(stack_demos):
    return stack_demos


def _history(fc: Forecaster, ep, t: int):
    h = fc.new_history()
    h.extend(ep.state_vec[:t], ep.action_vec[:t])
    return h


# ---- the spread --------------------------------------------------------------------------------------------


def test_spread_is_the_largest_gap_to_forecasts_from_shorter_histories(tiny_checkpoint, episodes):
    ep = episodes[0]
    fast = Forecaster.load(tiny_checkpoint, fast=False)
    unsure = Forecaster.load(tiny_checkpoint, fast=False, uncertainty=True, truncations=(0.5, 0.25))
    h = _history(fast, ep, 60)  # more than T_p = 40: the window is the last 40 steps
    plain, f = fast.forecast(h), unsure.forecast(h)
    assert plain.spread is None and plain.command_disagreement is None
    # The executed forecast is the same with or without the uncertainty rows in the batch.
    np.testing.assert_allclose(f.states, plain.states, atol=1e-4)
    np.testing.assert_array_equal(f.actions[:, 7], plain.actions[:, 7])
    # Reference: separate forecasters that see only the last 20 and 10 steps.
    gaps, cmds = [], []
    for m in (20, 10):
        g = Forecaster.load(tiny_checkpoint, fast=False, past_steps=m).forecast(h)
        gaps.append(np.linalg.norm(g.states[:, :3] - plain.states[:, :3], axis=-1))
        cmds.append(g.actions[:, 7] != plain.actions[:, 7])
    assert f.spread is not None and f.command_disagreement is not None
    assert f.spread.shape == (unsure.future_steps,)
    np.testing.assert_allclose(f.spread, np.max(gaps, axis=0), atol=1e-4)
    np.testing.assert_allclose(f.command_disagreement, np.mean(cmds, axis=0))
    assert f.spread.max() > 0
    assert f.max_spread(0, 5) == pytest.approx(float(f.spread[:5].max()))
    assert plain.max_spread() is None


def test_a_one_step_history_has_zero_spread_and_bad_truncations_are_refused(tiny_checkpoint, episodes):
    fc = Forecaster.load(tiny_checkpoint, uncertainty=True)
    f = fc.forecast(_history(fc, episodes[0], 1))
    assert f.spread is not None
    np.testing.assert_array_equal(f.spread, np.zeros(fc.future_steps))
    with pytest.raises(ConfigError, match=r"truncations must be fractions in \(0, 1\)"):
        Forecaster.load(tiny_checkpoint, uncertainty=True, truncations=(1.5,))


def test_correlations_match_scipy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=50)
    y = x + rng.normal(size=50)
    y[:5] = y[5]  # ties
    c = correlations(x, y)
    assert c["pearson"] == pytest.approx(stats.pearsonr(x, y)[0])
    assert c["spearman"] == pytest.approx(stats.spearmanr(x, y)[0])
    with pytest.raises(ConfigError, match="equal length"):
        correlations(x, y[:10])


def test_spread_vs_error_measures_on_held_out_windows(tiny_checkpoint, episodes):
    fc = Forecaster.load(tiny_checkpoint, uncertainty=True)
    r = spread_vs_error(fc, episodes[2:], stride=10, window=10)
    assert r["cuts"] == len(range(10, len(episodes[2]) - 10, 10))
    # The same pairs, built here from the forecaster directly: the spread of each forecast's first 10 steps
    # against its error there, so the correlation is of the right numbers (correlations() is tested above).
    ep, spreads, errors = episodes[2], [], []
    for t in range(10, len(ep) - 10, 10):
        h = fc.new_history()
        h.extend(ep.state_vec[:t], ep.action_vec[:t])
        f = fc.forecast(h)
        true = ep.state_vec[t : t + fc.future_steps, :3]
        spreads.append(f.spread[:10].max())
        errors.append(np.linalg.norm(f.states[: len(true), :3] - true, axis=-1)[:10].mean())
    assert r["per_forecast"] == pytest.approx(correlations(np.array(spreads), np.array(errors)))
    assert r["error_m"]["mean"] == pytest.approx(np.mean(errors))
    assert r["per_step"]["n"] > r["cuts"]
    with pytest.raises(ConfigError, match="uncertainty=True"):
        spread_vs_error(Forecaster.load(tiny_checkpoint), episodes[2:])


# ---- the rule ----------------------------------------------------------------------------------------------


def test_ask_for_help_rule_reads_the_spread_of_the_steps_still_to_execute(tiny_checkpoint, episodes):
    with pytest.raises(ConfigError, match="threshold must be a positive number of metres"):
        AskForHelp(threshold=0.0)
    fc = Forecaster.load(tiny_checkpoint, uncertainty=True)
    f = fc.forecast(_history(fc, episodes[0], 30))
    assert f.spread is not None
    rule = AskForHelp(threshold=float(f.spread[3:8].max()) * 0.999, steps=5)
    assert rule.score(f, 3) == pytest.approx(float(f.spread[3:8].max()))
    assert rule.asks(f, 3)
    assert not AskForHelp(threshold=float(f.spread[3:8].max()) * 1.001, steps=5).asks(f, 3)
    no_spread = Forecaster.load(tiny_checkpoint).forecast(_history(fc, episodes[0], 30))
    assert rule.score(no_spread) is None and not rule.asks(no_spread)


# ---- the session: pause, highlight, wait ------------------------------------------------------------------


def _session(task, checkpoint: Path, threshold: float) -> TeleopSession:
    policy = ForecastPolicy(ForecastController(Forecaster.load(checkpoint, uncertainty=True), t_execute=5))
    cfg = SessionConfig(start_paused=False, ask_for_help=AskForHelp(threshold, steps=10, cooldown_s=0.5))
    return TeleopSession(task, policy, None, None, cfg)


def test_session_asks_for_help_and_waits_until_continue(task, tiny_checkpoint):
    s = _session(task, tiny_checkpoint, threshold=1e-9)  # every forecast is "unsure"
    for _ in range(12):  # a one-step history has no spread; the forecast after T_e = 5 steps asks
        s.tick()
        if s.asking_help:
            break
    v = s.view()
    assert v.asking_help and v.paused and "asks for help" in v.pause_reason
    n = v.steps
    for _ in range(5):
        assert s.tick()[1] is False  # held while waiting: nothing recorded
    assert s.view().steps == n
    s.resume()  # "continue"
    assert not s.asking_help and not s.paused
    for _ in range(10):  # cooldown 0.5 s = 10 steps: the robot drives on without asking
        assert s.tick()[1] is True
    assert s._episode_attrs()["help_requests"] == 1
    for _ in range(10):  # after the cooldown the next new forecast asks again
        s.tick()
        if s.asking_help:
            break
    assert s.asking_help
    s.take_over()  # answering by taking over: the human drives at once
    assert s.mode is Mode.HUMAN and not s.paused and not s.asking_help
    assert s.tick()[1] is True
    assert s._episode_attrs()["help_requests"] == 2


def test_session_never_asks_below_the_threshold_or_when_off(task, tiny_checkpoint):
    s = _session(task, tiny_checkpoint, threshold=100.0)
    assert all(s.tick()[1] for _ in range(1, 12)) and not s.asking_help
    v = s.view()
    assert v.forecast_spread is not None and v.forecast_spread.shape == (TINY.rollout_future,)
    assert s._episode_attrs()["help_requests"] == 0


# ---- the simulated operator and the eval mode ---------------------------------------------------------------


@pytest.mark.slow
def test_operator_answers_requests_by_taking_over(task, tiny_checkpoint):
    fc = Forecaster.load(tiny_checkpoint, uncertainty=True)
    op = SimulatedOperator(task, make_expert("stack", 10_000_007), ask_for_help=AskForHelp(1e-9))
    r = run_assisted(task, ForecastController(fc, t_execute=5), op, seed=7)
    assert r.help_requests >= 1
    assert TakeoverReason.HELP in r.reasons
    assert r.human_steps > 0
    quiet = SimulatedOperator(task, make_expert("stack", 10_000_007), ask_for_help=AskForHelp(100.0))
    q = run_assisted(task, ForecastController(fc, t_execute=5), quiet, seed=7)
    assert q.help_requests == 0 and TakeoverReason.HELP not in q.reasons


@pytest.mark.slow
def test_eval_mode_assistive_ask_counts_requests(tiny_checkpoint):
    r = run_job(Job("stack", "assistive_ask", 7, str(tiny_checkpoint), ask_threshold=1e-9, t_execute=5))
    assert r.mode == "assistive_ask" and r.help_requests >= 1 and "robot asked for help" in r.reasons
    with pytest.raises(ConfigError, match=r"needs Job\.ask_threshold"):
        run_job(Job("stack", "assistive_ask", 7, str(tiny_checkpoint)))
