"""Run a graph of long jobs on a fixed number of single-thread worker processes, resumably.

``reproduce`` is a few dozen jobs (collect, train, evaluate) with dependencies between them. Running its stages
one after another leaves a core idle whenever a stage is a single training; here every job gets one core and
the next job whose inputs exist starts as soon as a core frees up (on two cores a 1-thread training loses only
~17% against 2 threads, benchmarks/results/train_cpu.json, so packing jobs wins).

A job that completed writes ``DIR/<name>.json`` with what it returned; a later run skips it. A job killed half
way is simply run again: the jobs are themselves resumable (collection skips stored seeds, training resumes from
its last checkpoint). Each job's output goes to ``DIR/logs/<name>.log``. A failed job fails the jobs that need
it; independent ones still run, and the run raises at the end naming every failure.

How long the whole graph took, over every run that worked on it, is in ``DIR/runs.json`` (``elapsed``): each run
appends its span and refreshes its end once a minute, so a run that was killed counts up to its last minute.
"""

from __future__ import annotations

import calendar
import json
import multiprocessing as mp
import os
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from assistive_teleop.errors import AssistiveTeleopError, ConfigError

__all__ = ["Job", "JobFailed", "elapsed", "run_graph", "stamp_seconds"]

SPAN_REFRESH_S = 60.0  # how often a run re-writes its span's end in runs.json (a kill loses at most this)


class JobFailed(AssistiveTeleopError):
    """One or more jobs of a graph failed (their logs say why)."""


@dataclass(frozen=True)
class Job:
    """``fn(**kwargs)`` once ``after`` are done; ``fn`` must be a module-level function returning a JSON dict."""

    name: str  # also its marker and log file name; "/" makes sub-folders ("train/stack")
    fn: Callable[..., dict[str, Any]]
    kwargs: dict[str, Any] = field(default_factory=dict)
    after: tuple[str, ...] = ()


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)
    # Progress bars go to log files: one line every 30 s instead of one per update (tqdm reads TQDM_*).
    os.environ.setdefault("TQDM_MININTERVAL", "30")


def _run_logged(fn: Callable[..., dict[str, Any]], kwargs: dict[str, Any], log: str) -> dict[str, Any]:
    """In the worker: run one job with its stdout and stderr going to its log file."""
    Path(log).parent.mkdir(parents=True, exist_ok=True)
    with open(log, "a", buffering=1) as f:
        old = sys.stdout, sys.stderr
        sys.stdout = sys.stderr = f
        try:
            print(f"=== start {time.strftime('%Y-%m-%d %H:%M:%S')}")
            out = fn(**kwargs)
            print(f"=== done {time.strftime('%Y-%m-%d %H:%M:%S')}")
            return out
        except BaseException:
            traceback.print_exc(file=f)
            raise
        finally:
            sys.stdout, sys.stderr = old


def _marker(root: Path, name: str) -> Path:
    return root / f"{name}.json"


def done_jobs(root: Path, jobs: Sequence[Job]) -> dict[str, dict[str, Any]]:
    """What each already completed job of ``jobs`` returned."""
    out = {}
    for job in jobs:
        p = _marker(root, job.name)
        if p.is_file():
            out[job.name] = json.loads(p.read_text())
    return out


def _write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` to ``path`` atomically (a kill leaves the old file or the new one, never half of one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=str) + "\n")
    tmp.replace(path)


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def stamp_seconds(stamp: str) -> float:
    """Seconds since the epoch of one of this module's UTC stamps (``_now``'s format)."""
    return calendar.timegm(time.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ"))


def elapsed(root: Path) -> dict[str, Any]:
    """Every run's span on the graph in ``root`` and their total wall time (``{"runs": [], "wall_s": 0}`` if none)."""
    path = root / "runs.json"
    runs: list[dict[str, Any]] = json.loads(path.read_text())["runs"] if path.is_file() else []
    wall = sum(stamp_seconds(r["last_seen"]) - stamp_seconds(r["started"]) for r in runs)
    return {"runs": runs, "wall_s": float(wall)}


class _Span:
    """This run's entry in ``root/runs.json``: started, last seen alive, jobs done by then, finished or not."""

    def __init__(self, root: Path, jobs_done: int) -> None:
        self.path, self.last = root / "runs.json", 0.0
        self.runs = elapsed(root)["runs"]
        self.runs.append({"started": _now(), "last_seen": _now(), "jobs_done": jobs_done, "finished": False})
        self.update(jobs_done, force=True)

    def update(self, jobs_done: int, finished: bool = False, force: bool = False) -> None:
        if not (force or finished or time.monotonic() - self.last >= SPAN_REFRESH_S):
            return
        self.last = time.monotonic()
        self.runs[-1].update(last_seen=_now(), jobs_done=jobs_done, finished=finished)
        _write_json(self.path, {"runs": self.runs})


def run_graph(
    jobs: Sequence[Job],
    root: Path,
    workers: int = 2,
    on_done: Callable[[str, dict[str, Any]], None] | None = None,
    rerun: Callable[[str], bool] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run ``jobs`` (in list order of priority among those ready) on ``workers`` processes; returns each result.

    ``on_done(name, result)`` runs in this process after each job completes (e.g. to refresh a report).
    Jobs for which ``rerun(name)`` is true run again although they completed before, and so does every job
    that waits on them (e.g. longer training budgets: the training resumes, its evaluation is redone).
    """
    names = [j.name for j in jobs]
    if len(set(names)) != len(names):
        raise ConfigError(f"job names must be unique: {sorted(n for n in names if names.count(n) > 1)}")
    root.mkdir(parents=True, exist_ok=True)
    results = done_jobs(root, jobs)
    for job in jobs:  # a job may wait on one outside ``jobs`` that completed in an earlier run
        for d in job.after:
            if d not in names and d not in results:
                if not _marker(root, d).is_file():
                    raise ConfigError(f"job {job.name!r} waits on unknown job {d!r} (not listed, never completed)")
                results[d] = json.loads(_marker(root, d).read_text())
    if rerun is not None:
        again = {j.name for j in jobs if rerun(j.name)}
        changed = True
        while changed:
            changed = False
            for job in jobs:
                if job.name not in again and any(d in again for d in job.after):
                    again.add(job.name)
                    changed = True
        for name in again:
            results.pop(name, None)
    for name in results:
        print(f"[jobs] {name}: done before, skipping", flush=True)
    failed: dict[str, str] = {}
    pending = [j for j in jobs if j.name not in results]

    def n_done() -> int:
        return sum(n in results for n in names)

    span = _Span(root, n_done())
    running: dict[Future[dict[str, Any]], tuple[Job, float, str]] = {}
    ctx = mp.get_context("spawn")  # a clean interpreter per worker: no inherited simulator, threads or locks
    with ProcessPoolExecutor(max(1, workers), mp_context=ctx, initializer=_init_worker) as pool:
        while pending or running:
            changed = True
            while changed:  # fail what can no longer run (transitively)
                changed = False
                for job in list(pending):
                    if any(d in failed for d in job.after):
                        failed[job.name] = f"needs failed job(s) {[d for d in job.after if d in failed]}"
                        pending.remove(job)
                        changed = True
                        print(f"[jobs] {job.name}: skipped, {failed[job.name]}", flush=True)
            for job in list(pending):  # start what can, in priority order
                if len(running) < workers and all(d in results for d in job.after):
                    log = str(root / "logs" / f"{job.name}.log")
                    running[pool.submit(_run_logged, job.fn, job.kwargs, log)] = (job, time.time(), _now())
                    pending.remove(job)
                    print(f"[jobs] {job.name}: started (log {log})", flush=True)
            if not running:
                if pending:
                    raise ConfigError(f"jobs {[j.name for j in pending]} wait on each other (a cycle)")
                break
            finished, _ = wait(running, timeout=SPAN_REFRESH_S, return_when=FIRST_COMPLETED)
            span.update(n_done())
            for fut in finished:
                job, t0, started = running.pop(fut)
                wall = round(time.time() - t0, 1)
                try:
                    out = dict(fut.result())
                except Exception as e:  # the job's traceback is in its log
                    failed[job.name] = f"{type(e).__name__}: {e}"
                    print(f"[jobs] {job.name}: FAILED after {wall} s: {failed[job.name]}", flush=True)
                    continue
                out.update(wall_s=wall, started=started, finished=_now())
                _write_json(_marker(root, job.name), out)
                results[job.name] = out
                print(f"[jobs] {job.name}: done in {wall} s ({n_done()}/{len(jobs)})", flush=True)
                span.update(n_done(), force=True)
                if on_done is not None:
                    on_done(job.name, out)
    span.update(n_done(), finished=not failed)
    if failed:
        lines = "\n".join(f"  {n}: {why}" for n, why in failed.items())
        raise JobFailed(f"{len(failed)} job(s) failed (logs under {root / 'logs'}):\n{lines}")
    return results
