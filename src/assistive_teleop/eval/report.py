"""Aggregate evaluation episodes into the paper's Table 1: JSON, CSV, markdown and a bar chart."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from assistive_teleop.eval.harness import MODES, EpisodeResult

__all__ = ["PAPER_TABLE1", "aggregate", "read_episodes", "write_report"]

# Paper Table 1, per task: success rates (manual, auto_scratch, auto_pretrained, assistive) and manual
# demonstration times in seconds (manual, assistive); auto modes take 0 s. NaN: not reported.
_PAPER_ROWS: dict[str, tuple[tuple[float, float, float, float], tuple[float, float]]] = {
    "stack": ((1.00, 0.60, 0.74, 1.00), (14.5, 3.5)),
    "nut_round": ((1.00, 0.38, 0.70, 0.94), (72.3, 7.9)),
    "kit_hexagon": ((1.00, 0.00, 0.10, 0.92), (38.5, 5.6)),
    "drawer_open": ((1.00, 0.98, 1.00, 1.00), (14.0, float("nan"))),
    "bowl_in_drawer": ((1.00, 0.52, 0.64, 1.00), (28.3, 4.5)),
    "itch_scratch": ((1.00, 0.46, 0.70, 0.93), (23.0, 4.2)),
    "drinking": ((1.00, 0.68, 0.82, 0.94), (18.8, 7.7)),
    "average": ((1.000, 0.517, 0.671, 0.961), (29.9, 5.5)),
}


def _paper_cells(row: tuple[tuple[float, float, float, float], tuple[float, float]]) -> dict[str, tuple[float, float]]:
    (sm, ss, sp, sa), (tm, ta) = row
    return {"manual": (sm, tm), "auto_scratch": (ss, 0.0), "auto_pretrained": (sp, 0.0), "assistive": (sa, ta)}


# task: mode -> (success_rate, manual_time_s)
PAPER_TABLE1: dict[str, dict[str, tuple[float, float]]] = {t: _paper_cells(r) for t, r in _PAPER_ROWS.items()}

TASK_LETTERS = {
    "stack": "A. Block stacking",
    "nut_round": "B. Round nut assembly",
    "kit_hexagon": "C. Assembly kit - hexagon",
    "drawer_open": "D. Cabinet drawer opening",
    "bowl_in_drawer": "E. Put bowl in drawer",
    "itch_scratch": "F. Humanoid itch scratching",
    "drinking": "G. Humanoid drinking",
}


def aggregate(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """``{"tasks": {task: {mode: {...}}}, "average": {mode: {...}}}`` from episode results."""
    tasks: dict[str, dict[str, dict[str, Any]]] = {}
    order = list(TASK_LETTERS)  # the paper's A-G first, then any other task in the order met
    seen = list(dict.fromkeys(r.task for r in results))
    for task in sorted(seen, key=lambda t: (order.index(t) if t in order else len(order), seen.index(t))):
        tasks[task] = {}
        for mode in MODES:
            rs = [r for r in results if r.task == task and r.mode == mode]
            if not rs:
                continue
            tasks[task][mode] = {
                "success_rate": float(np.mean([r.success for r in rs])),
                "episodes": len(rs),
                "manual_time_s": float(np.mean([r.manual_time_s for r in rs])),
                "interventions": float(np.mean([r.interventions for r in rs])),
                "help_requests": float(np.mean([r.help_requests for r in rs])),
                "mean_steps": float(np.mean([r.steps for r in rs])),
            }
    average: dict[str, dict[str, Any]] = {}
    for mode in MODES:
        rows = [t[mode] for t in tasks.values() if mode in t]
        if rows:
            average[mode] = {
                "success_rate": float(np.mean([r["success_rate"] for r in rows])),
                "episodes": int(sum(r["episodes"] for r in rows)),
                "manual_time_s": float(np.mean([r["manual_time_s"] for r in rows])),
                "tasks": len(rows),
            }
    return {"tasks": tasks, "average": average}


def _fmt(x: float | None, digits: int = 2) -> str:
    return "-" if x is None or np.isnan(x) else f"{x:.{digits}f}"


def table_markdown(summary: dict[str, Any], paper: bool = True) -> str:
    """Table 1's layout: success per mode, manual demonstration time per mode, the average row."""
    modes = [m for m in MODES if m != "assistive_ask" or m in summary["average"]]  # beyond the paper: if run
    head = ["Task", "Episodes"] + [f"Success: {m}" for m in modes] + [f"Manual time (s): {m}" for m in modes]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    n_tasks = len(summary["tasks"])

    def row(name: str, cells: dict[str, Any], paper_cells: dict[str, tuple[float, float]] | None) -> str:
        n = max((c.get("episodes", 0) for c in cells.values()), default=0)
        out = [name, str(n)]
        for key, idx in (("success_rate", 0), ("manual_time_s", 1)):
            for m in modes:
                ours = _fmt(cells[m][key], 2 if idx == 0 else 1) if m in cells else "-"
                if m in cells and cells[m].get("tasks", n_tasks) < n_tasks:  # an average over fewer tasks
                    ours += f" [{cells[m]['tasks']} tasks]"
                if paper and paper_cells and m in paper_cells:
                    ours += f" ({_fmt(paper_cells[m][idx], 2 if idx == 0 else 1)})"
                out.append(ours)
        return "| " + " | ".join(out) + " |"

    for task, cells in summary["tasks"].items():
        lines.append(row(TASK_LETTERS.get(task, task), cells, PAPER_TABLE1.get(task)))
    avg_paper = {
        "manual": (1.0, 29.9),
        "auto_scratch": (0.517, 0.0),
        "auto_pretrained": (0.671, 0.0),
        "assistive": (0.961, 5.5),
    }
    label = "Average" if n_tasks >= len(TASK_LETTERS) else f"Average ({n_tasks} of {len(TASK_LETTERS)} tasks)"
    lines.append(row(label, summary["average"], avg_paper))
    if paper:
        lines.append("")
        lines.append("Ours, measured; the paper's Table 1 in parentheses (their average is over A-G).")
    return "\n".join(lines) + "\n"


def write_report(results: Sequence[EpisodeResult], out: Path, meta: dict[str, Any]) -> dict[str, Any]:
    """Write results.json, results.csv, episodes.csv, table.md and success.png under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    summary = {**aggregate(results), **meta}
    (out / "results.json").write_text(json.dumps(summary, indent=2) + "\n")
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["task", "mode", "episodes", "success_rate", "manual_time_s", "interventions", "mean_steps"])
        for task, cells in summary["tasks"].items():
            for mode, c in cells.items():
                w.writerow(
                    [
                        task,
                        mode,
                        c["episodes"],
                        f"{c['success_rate']:.4f}",
                        f"{c['manual_time_s']:.3f}",
                        f"{c['interventions']:.3f}",
                        f"{c['mean_steps']:.1f}",
                    ]
                )
    with open(out / "episodes.csv", "w", newline="") as f:
        fields = list(EpisodeResult.__dataclass_fields__)
        dw = csv.DictWriter(f, fieldnames=fields)
        dw.writeheader()
        for r in sorted(results, key=lambda r: (r.task, r.mode, r.seed)):
            dw.writerow({k: getattr(r, k) for k in fields})
    (out / "table.md").write_text(table_markdown(summary))
    _plot(summary, out / "success.png")
    return summary


def read_episodes(path: Path) -> list[EpisodeResult]:
    """The episodes of an ``episodes.csv`` written by ``write_report`` (to merge reports of separate runs)."""
    from assistive_teleop.errors import DatasetError

    fields = EpisodeResult.__dataclass_fields__
    parse = {"int": int, "float": float, "str": str, "bool": lambda v: {"True": True, "False": False}[v]}
    out = []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None or set(reader.fieldnames) != set(fields):
            raise DatasetError(f"{path} is not an episodes.csv of this version (columns {reader.fieldnames})")
        for i, row in enumerate(reader):
            try:
                out.append(EpisodeResult(**{k: parse[str(fields[k].type)](row[k]) for k in fields}))  # type: ignore[operator]
            except (KeyError, ValueError) as e:
                raise DatasetError(f"{path} row {i + 2}: cannot read {e}") from e
    return out


def _plot(summary: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(summary["tasks"]) + ["average"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    width = 0.8 / len(MODES)
    for i, mode in enumerate(MODES):
        cells = [summary["tasks"][t].get(mode) if t != "average" else summary["average"].get(mode) for t in tasks]
        x = np.arange(len(tasks)) + i * width
        axes[0].bar(x, [c["success_rate"] if c else 0 for c in cells], width, label=mode)
        axes[1].bar(x, [c["manual_time_s"] if c else 0 for c in cells], width, label=mode)
    for ax, title in zip(axes, ("success rate", "manual demonstration time (s)"), strict=True):
        ax.set_xticks(np.arange(len(tasks)) + 0.4 - width / 2, tasks, rotation=30, ha="right")
        ax.set_title(title)
    axes[0].set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
