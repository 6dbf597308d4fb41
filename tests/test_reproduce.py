"""The reproduce pipeline: the job graph runs each job once, resumes, isolates failures; the table merges jobs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from assistive_teleop.cli import main
from assistive_teleop.errors import ConfigError, DatasetError
from assistive_teleop.eval.harness import EpisodeResult
from assistive_teleop.eval.report import read_episodes, write_report
from assistive_teleop.jobgraph import Job, JobFailed, run_graph
from assistive_teleop.reproduce import EVAL_SEED, ReproduceCommand, _eval_job, _jobs, _ship_job, reproduce, write_table

# Job functions run in spawned worker processes, so they live at module level and leave traces in files.


def _touch(path: str, value: int) -> dict[str, int]:
    with open(path, "a") as f:
        f.write(f"{value}\n")
    return {"value": value}


def _boom(path: str) -> dict[str, int]:
    with open(path, "a") as f:
        f.write("boom\n")
    raise RuntimeError("killed half-way")


def test_jobs_run_once_in_dependency_order_and_are_skipped_on_a_rerun(tmp_path: Path) -> None:
    trace = str(tmp_path / "trace.txt")
    jobs = [
        Job("b", _touch, dict(path=trace, value=2), after=("a",)),
        Job("a", _touch, dict(path=trace, value=1)),
        Job("c/x", _touch, dict(path=trace, value=3), after=("a", "b")),
    ]
    seen = []
    out = run_graph(jobs, tmp_path / "stages", workers=2, on_done=lambda n, r: seen.append(n))
    assert {k: v["value"] for k, v in out.items()} == {"a": 1, "b": 2, "c/x": 3}
    assert Path(trace).read_text().split() == ["1", "2", "3"]
    assert seen == ["a", "b", "c/x"]
    assert json.loads((tmp_path / "stages" / "c" / "x.json").read_text())["value"] == 3
    assert "=== done" in (tmp_path / "stages" / "logs" / "c" / "x.log").read_text()
    run_graph(jobs, tmp_path / "stages", workers=2)
    assert Path(trace).read_text().split() == ["1", "2", "3"]  # nothing ran again
    run_graph(jobs, tmp_path / "stages", workers=2, rerun=lambda name: name == "b")
    assert Path(trace).read_text().split() == ["1", "2", "3", "2", "3"]  # b again, and c/x which waits on it


def test_a_failed_job_fails_its_dependents_only_and_reruns_next_time(tmp_path: Path) -> None:
    trace = str(tmp_path / "trace.txt")
    jobs = [
        Job("bad", _boom, dict(path=trace)),
        Job("after_bad", _touch, dict(path=trace, value=1), after=("bad",)),
        Job("after_after", _touch, dict(path=trace, value=2), after=("after_bad",)),
        Job("independent", _touch, dict(path=trace, value=3)),
    ]
    with pytest.raises(JobFailed) as e:
        run_graph(jobs, tmp_path / "stages", workers=1)
    assert "bad: RuntimeError: killed half-way" in str(e.value)
    assert "after_after: needs failed job(s) ['after_bad']" in str(e.value)
    assert sorted(Path(trace).read_text().split()) == ["3", "boom"]
    assert "RuntimeError: killed half-way" in (tmp_path / "stages" / "logs" / "bad.log").read_text()
    assert not (tmp_path / "stages" / "bad.json").exists()
    with pytest.raises(JobFailed):  # a re-run tries the failed job again, and skips the one that completed
        run_graph(jobs, tmp_path / "stages", workers=1)
    assert sorted(Path(trace).read_text().split()) == ["3", "boom", "boom"]


def test_bad_graphs_are_refused(tmp_path: Path) -> None:
    t = str(tmp_path / "t")
    done = tmp_path / "done"  # a job outside the list that completed before satisfies its dependents
    run_graph([Job("a", _touch, dict(path=t, value=1))], done)
    assert run_graph([Job("b", _touch, dict(path=t, value=2), after=("a",))], done)["b"]["value"] == 2
    with pytest.raises(ConfigError, match="unknown job"):
        run_graph([Job("a", _touch, dict(path=t, value=1), after=("nope",))], tmp_path)
    with pytest.raises(ConfigError, match="unique"):
        run_graph([Job("a", _touch, dict(path=t, value=1)), Job("a", _touch, dict(path=t, value=1))], tmp_path)
    cycle = [
        Job("a", _touch, dict(path=t, value=1), after=("b",)),
        Job("b", _touch, dict(path=t, value=1), after=("a",)),
    ]
    with pytest.raises(ConfigError, match="cycle"):
        run_graph(cycle, tmp_path)


def test_the_paper_graph(tmp_path: Path) -> None:
    jobs = {j.name: j for j in _jobs(ReproduceCommand(out=tmp_path), tmp_path / "cpu", tmp_path / "results")}
    assert jobs["pretrain"].after == ("corpus",)
    assert jobs["corpus"].kwargs["robot"] == "Sawyer" and jobs["corpus"].kwargs["max_steps"] == 899
    assert set(jobs["train/kit_hexagon/finetuned"].after) == {"pretrain", "demos/kit_hexagon"}
    assert jobs["train/kit_hexagon/scratch"].after == ("demos/kit_hexagon",)
    assert "init" not in jobs["train/kit_hexagon/scratch"].kwargs
    ft, sc = jobs["train/stack/finetuned"].kwargs, jobs["train/stack/scratch"].kwargs
    assert ft["time_budget_min"] == sc["time_budget_min"] and ft["threads"] == sc["threads"] == 1
    assert jobs["eval/stack/manual"].after == ()
    assert jobs["eval/stack/auto_scratch"].after == ("train/stack/scratch",)
    assert jobs["eval/stack/assistive"].after == ("train/stack/finetuned",)
    assert jobs["ablation/train"].kwargs["object_loss"] is False
    modes = ("manual", "auto_scratch", "auto_pretrained", "assistive")
    # Every model card shows the whole table, so it is written after every task's evaluations.
    assert set(jobs["ship/stack"].after) == {f"eval/{t}/{m}" for t in ReproduceCommand().tasks for m in modes}
    assert jobs["ship/stack"].kwargs["dest"] == Path("checkpoints") / "cpu" / "stack"
    assert all(j.kwargs.get("budget_clock") == "cpu" for n, j in jobs.items() if n.startswith(("train/", "pretrain")))
    demo_seeds = max(j.kwargs["seed"] + j.kwargs["episodes"] for n, j in jobs.items() if n.startswith("demos/"))
    assert demo_seeds < EVAL_SEED
    assert [n for n in jobs if n.startswith("demos/")] == [f"demos/{t}" for t in ReproduceCommand().tasks]
    trains = [n for n in jobs if n.startswith(("train/", "pretrain", "ablation/train"))]
    assert not any(jobs[n].kwargs["object_pointer"] for n in trains)
    assert not any(jobs[n].kwargs.get("horizon_tau") for n in trains)
    near = {j.name: j for j in _jobs(ReproduceCommand(out=tmp_path, horizon_tau=20.0), tmp_path, tmp_path)}
    assert all(near[n].kwargs["horizon_tau"] == 20.0 for n in trains if n != "pretrain")
    assert "horizon_tau" not in near["pretrain"].kwargs  # pretraining keeps the paper's loss
    with pytest.raises(ConfigError, match="--horizon-tau must be >= 0"):
        _jobs(ReproduceCommand(out=tmp_path, horizon_tau=-1.0), tmp_path, tmp_path)
    pointed = {j.name: j for j in _jobs(ReproduceCommand(out=tmp_path, object_pointer=True), tmp_path, tmp_path)}
    assert all(pointed[n].kwargs["object_pointer"] for n in trains)
    framed = {j.name: j for j in _jobs(ReproduceCommand(out=tmp_path, pointer_in_object_frame=True, t_execute=40),
                                       tmp_path, tmp_path)}  # fmt: skip
    assert all(framed[n].kwargs["pointer_in_object_frame"] for n in trains)
    evals = [j for j in framed.values() if j.fn is _eval_job]
    assert len(evals) == 7 * 4 + 3 and all(j.kwargs["t_execute"] == 40 for j in evals)
    assert all(j.kwargs["t_execute"] == 10 and j.kwargs["through_event"] is None
               for j in jobs.values() if j.fn is _eval_job)  # fmt: skip
    through = _jobs(ReproduceCommand(out=tmp_path, t_execute=40, through_event=80), tmp_path, tmp_path)
    assert all(j.kwargs["through_event"] == 80 for j in through if j.fn is _eval_job)
    with pytest.raises(ConfigError, match="through-event 40 must be more than --t-execute 40"):
        _jobs(ReproduceCommand(out=tmp_path, t_execute=40, through_event=40), tmp_path, tmp_path)
    stepped = {j.name: j for j in _jobs(ReproduceCommand(out=tmp_path, finetune_steps=930), tmp_path, tmp_path)}
    models = [n for n in trains if n != "pretrain"]  # pretraining keeps its time budget
    assert all(stepped[n].kwargs["steps"] == 930 and "time_budget_min" not in stepped[n].kwargs for n in models)
    assert "steps" not in jobs["train/stack/finetuned"].kwargs
    for bad in (ReproduceCommand(finetune_steps=0), ReproduceCommand(finetune_steps=930, finetune_min=12.0)):
        with pytest.raises(ConfigError, match="finetune-steps"):
            _jobs(bad, tmp_path, tmp_path)
    # Without --select-episodes nothing is selected and no training keeps step checkpoints.
    assert not any(n.startswith("select/") for n in jobs) and all(jobs[n].kwargs["keep_every"] == 0 for n in models)
    chosen = {j.name: j for j in _jobs(ReproduceCommand(out=tmp_path, select_episodes=20), tmp_path, tmp_path)}
    assert (
        all(chosen[n].kwargs["keep_every"] == 200 for n in models)
        and chosen["pretrain"].kwargs.get("keep_every") is None
    )
    for task in ReproduceCommand().tasks:
        for model in ("finetuned", "scratch"):
            sel = chosen[f"select/{task}/{model}"]
            assert (
                sel.after == (f"train/{task}/{model}",) and sel.kwargs["run"] == tmp_path / "checkpoints" / model / task
            )
            assert sel.kwargs["tasks"] == (task,) and sel.kwargs["episodes"] == 20
            assert sel.kwargs["seed_start"] >= EVAL_SEED + 57  # dev scenes: none of Table 1's
        assert chosen[f"eval/{task}/auto_scratch"].after == (f"select/{task}/scratch",)
        assert (
            chosen[f"eval/{task}/assistive"].after
            == chosen[f"eval/{task}/auto_pretrained"].after
            == (f"select/{task}/finetuned",)
        )
    assert chosen["ablation/eval"].after == ("ablation/select",)
    assert chosen["ablation/select"].kwargs["run"] == tmp_path / "checkpoints" / "no_object_loss" / "nut_round"
    with pytest.raises(ConfigError, match="select-episodes must be >= 0"):
        _jobs(ReproduceCommand(select_episodes=-1), tmp_path, tmp_path)


def test_unknown_stage_and_missing_inputs_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown stage"):
        reproduce(ReproduceCommand(out=tmp_path, stages=("corpus", "magic")))
    with pytest.raises(ConfigError, match="unknown stage"):
        reproduce(ReproduceCommand(out=tmp_path, rerun=("trian",)))
    with pytest.raises(ConfigError, match=r"job pretrain needs \['corpus'\].*add their stage"):
        reproduce(ReproduceCommand(out=tmp_path, stages=("pretrain",)))


def test_cli_reports_project_errors_without_a_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--out", str(tmp_path), "--stages", "magic"])
    assert e.value.code == 2
    assert "error: unknown stage(s) ['magic']" in capsys.readouterr().err


def _ep(task: str, mode: str, seed: int, success: bool) -> EpisodeResult:
    return EpisodeResult(task, mode, seed, success, 100, 1.5 if mode == "assistive" else 0.0, 1, 10, "a; b", 0)


def test_the_table_merges_completed_eval_jobs_only(tmp_path: Path) -> None:
    root = tmp_path / "cpu"
    for task, mode, ok, marked in [
        ("stack", "manual", [True, True], True),
        ("stack", "assistive", [True, False], True),
        ("nut_round", "manual", [False, True], False),  # still running: no marker yet
    ]:
        write_report([_ep(task, mode, 7 + i, s) for i, s in enumerate(ok)], root / "eval" / task / mode, {})
        if marked:
            (root / "stages" / "eval" / task).mkdir(parents=True, exist_ok=True)
            (root / "stages" / "eval" / task / f"{mode}.json").write_text("{}")
    table = write_table(root, tmp_path / "table1", {"command": "x"})
    assert table is not None
    assert set(table["tasks"]) == {"stack"}
    assert table["tasks"]["stack"]["assistive"]["success_rate"] == 0.5
    assert table["tasks"]["stack"]["assistive"]["manual_time_s"] == 1.5
    md = (tmp_path / "table1" / "table.md").read_text()
    assert "| Average (1 of 7 tasks) |" in md


def test_table_rows_follow_the_papers_order() -> None:
    from assistive_teleop.eval.report import aggregate

    eps = [_ep(t, "manual", 1, True) for t in ("drinking", "pick_place", "stack", "nut_round")]
    assert list(aggregate(eps)["tasks"]) == ["stack", "nut_round", "drinking", "pick_place"]


def test_episodes_csv_round_trips_and_foreign_files_are_refused(tmp_path: Path) -> None:
    eps = [_ep("stack", "assistive", 3, True), _ep("stack", "manual", 4, False)]
    write_report(eps, tmp_path, {})
    assert sorted(read_episodes(tmp_path / "episodes.csv"), key=lambda r: r.seed) == eps
    (tmp_path / "foreign.csv").write_text("a,b\n1,2\n")
    with pytest.raises(DatasetError, match=r"not an episodes\.csv"):
        read_episodes(tmp_path / "foreign.csv")
    bad = (tmp_path / "episodes.csv").read_text().replace("True", "maybe")
    (tmp_path / "bad.csv").write_text(bad)
    with pytest.raises(DatasetError, match=r"row 2"):
        read_episodes(tmp_path / "bad.csv")


def test_shipping_copies_the_checkpoint_and_writes_its_card(tmp_path: Path, tiny_checkpoint: Path) -> None:
    from assistive_teleop.forecast import Forecaster

    dest = tmp_path / "checkpoints" / "cpu" / "stack"
    dest.mkdir(parents=True)
    (dest / "stale.txt").write_text("from an older model")
    write_report([_ep("stack", "assistive", 3, True)], tmp_path / "table1", {"command": "assistive-teleop eval x"})
    out = _ship_job(tiny_checkpoint, dest, (tmp_path / "table1" / "results.json", tmp_path / "missing.json"), "n")
    card = (dest / "MODEL_CARD.md").read_text()
    assert out["checkpoint"] == str(dest) and "assistive-teleop eval x" in card and "| A. Block stacking |" in card
    assert not (dest / "stale.txt").exists() and not dest.with_name("stack.tmp").exists()
    Forecaster.load(dest)  # a complete checkpoint


def test_the_average_row_says_when_a_mode_covers_fewer_tasks(tmp_path: Path) -> None:
    episodes = [_ep("stack", "auto_pretrained", 7, True), _ep("drawer_open", "auto_pretrained", 7, False)]
    episodes.append(_ep("stack", "auto_scratch", 7, True))
    write_report(episodes, tmp_path, {})
    average = (tmp_path / "table.md").read_text().splitlines()[-3]
    assert average.startswith("| Average (2 of 7 tasks) |")
    assert "| 0.50 (0.67) |" in average  # both tasks
    assert "| 1.00 [1 tasks] (0.52) |" in average  # stack only: not an average over the table's tasks


def _sleep(seconds: float) -> dict[str, float]:
    import time

    time.sleep(seconds)
    return {"slept": seconds}


def test_every_run_on_a_graph_adds_its_span_and_a_killed_one_counts_to_its_last_refresh(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from assistive_teleop import jobgraph

    root = tmp_path / "stages"
    run_graph([Job("a", _sleep, dict(seconds=1.2))], root, workers=1)
    marker = json.loads((root / "a.json").read_text())
    assert marker["started"] <= marker["finished"] and marker["wall_s"] >= 1.2
    first = jobgraph.elapsed(root)
    assert len(first["runs"]) == 1 and first["runs"][0]["finished"] and first["runs"][0]["jobs_done"] == 1
    assert 1.0 <= first["wall_s"] <= 60.0  # whole seconds
    # A run killed half-way leaves its span with the end it last wrote; the next run adds its own.
    runs = json.loads((root / "runs.json").read_text())["runs"]
    runs.append({"started": "2026-01-01T10:00:00Z", "last_seen": "2026-01-01T11:30:00Z", "jobs_done": 1,
                 "finished": False})  # fmt: skip
    (root / "runs.json").write_text(json.dumps({"runs": runs}))
    monkeypatch.setattr(jobgraph, "SPAN_REFRESH_S", 0.2)  # refreshed while a job runs, not only when one ends
    writes = []
    real_update = jobgraph._Span.update

    def spy(self: jobgraph._Span, jobs_done: int, finished: bool = False, force: bool = False) -> None:
        before = self.last
        real_update(self, jobs_done, finished, force)
        if self.last != before:
            writes.append((jobs_done, force or finished))

    monkeypatch.setattr(jobgraph._Span, "update", spy)
    run_graph([Job("a", _sleep, dict(seconds=1.2)), Job("b", _sleep, dict(seconds=1.5))], root, workers=1)
    total = jobgraph.elapsed(root)
    assert [r["finished"] for r in total["runs"]] == [True, False, True]
    assert total["runs"][-1]["jobs_done"] == 2
    assert total["wall_s"] >= first["wall_s"] + 5400 + 1  # the killed run's 90 minutes are counted
    # Written at the start, when each job ends and at the end (4), and on the clock while "b" ran.
    assert sum(not forced for _, forced in writes) >= 2 and len(writes) >= 6
