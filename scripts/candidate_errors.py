"""Does a held-out forecast error rank a run's checkpoints the way their success alone does?

    .venv/bin/python scripts/candidate_errors.py RUN --data DEMOS.hdf5 [DEMOS2.hdf5 ...] [--windows 512]
        [--carry-on D [D ...]] [--json F]

For every candidate of a training run (``train.select.candidates``: ``steps/step_*``, the validation pick and
``last/``), the held-out error over windows drawn from every episode of ``--data`` (both splits: pass
demonstrations the run did not train on, e.g. ``collect --seed 3000000`` on the dev scenes), as the training's
validation computes it (``train.loop.evaluate``, the run's own preset): ``ee_ade`` over the whole forecast and
``ee_ade_near`` over its first T_e = 10 steps, the ones a rollout executes. Next to them, each candidate's
success alone on the dev scenes from ``RUN/selection.json`` (``assistive-teleop select``), where there is one,
and the Spearman rank correlation of each error with that success over the candidates (negative: a lower error
goes with more success).

``--carry-on D ...`` adds, on the same windows, the errors of forecasting no model at all: the last observed
end-effector position carried on at its last velocity with decay D (``ModelConfig.residual_ee``; D = 0: it stays
where it is, D = 1: constant velocity), the baseline a forecaster has to beat.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.model.network import carry_on
from assistive_teleop.train.checkpoint import load_checkpoint
from assistive_teleop.train.loop import _fixed_windows, batch_to_torch, ee_error_sums, evaluate
from assistive_teleop.train.presets import PRESETS, TINY
from assistive_teleop.train.select import candidates


def _ranks(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    r = np.empty(len(x))
    r[order] = np.arange(len(x))
    for v in np.unique(x):  # ties share their mean rank
        r[x == v] = r[x == v].mean()
    return r


def spearman(a: list[float], b: list[float]) -> float | None:
    """Rank correlation of ``a`` and ``b``; None where either is constant (no ranking to compare)."""
    x, y = np.asarray(a, float), np.asarray(b, float)
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    return float(np.corrcoef(_ranks(x), _ranks(y))[0, 1])


NAMED = {**PRESETS, "tiny": TINY}  # the tests' runs use the tiny preset


def candidate_errors(run: Path, episodes: list[Episode], windows: int) -> list[dict[str, Any]]:
    """One row per candidate of ``run``: step, path, ``ee_ade``, ``ee_ade_near`` on windows of ``episodes``, and
    ``success_rate`` where ``RUN/selection.json`` has one."""
    sel = run / "selection.json"
    selection = json.loads(sel.read_text()) if sel.is_file() else {}
    success = {int(c["step"]): c["success_rate"] for c in selection.get("candidates", [])}
    rows: list[dict[str, Any]] = []
    for cand in candidates(run):
        ck = load_checkpoint(cand.path)
        preset = NAMED[ck.training["preset"].split("-")[0]]  # "cpu-finetune": the windows are the cpu preset's
        v = evaluate(ck.model, _fixed_windows(episodes, preset, windows, seed=0), preset)
        row = {"step": cand.step, "path": str(cand.path), "ee_ade": v["ee_ade"], "ee_ade_near": v["ee_ade_near"]}
        rows.append(row | ({"success_rate": success[cand.step]} if cand.step in success else {}))
    return rows


def carry_on_errors(episodes: list[Episode], preset_name: str, windows: int, decay: float) -> dict[str, float]:
    """``ee_ade`` and ``ee_ade_near`` (metres) of the carried-on last position on ``candidate_errors``' windows."""
    preset = NAMED[preset_name]
    err_sum = near_sum = n = n_near = 0.0
    for b in _fixed_windows(episodes, preset, windows, seed=0):
        t = batch_to_torch(b, torch.device("cpu"))
        zero = torch.zeros_like(t["state"])
        pred = carry_on(zero, t["state"], t["observed"], 0, decay, 0, torch.zeros(spec.STATE_DIM))  # (B, T, 36)
        sums = ee_error_sums(pred, t)
        err_sum, n, near_sum, n_near = err_sum + sums[0], n + sums[1], near_sum + sums[2], n_near + sums[3]
    return {"ee_ade": err_sum / max(n, 1.0), "ee_ade_near": near_sum / max(n_near, 1.0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--data", type=Path, nargs="+", required=True)
    ap.add_argument("--windows", type=int, default=512)
    ap.add_argument("--carry-on", type=float, nargs="*", default=[], metavar="D")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()

    episodes: list[Episode] = []
    for p in args.data:
        with EpisodeStore.open(p) as store:
            episodes += list(store.episodes("train")) + list(store.episodes("valid"))
    rows = candidate_errors(args.run, episodes, args.windows)
    for r in rows:
        s = f"{r['success_rate']:.2f}" if "success_rate" in r else "-"
        ade, near = 1000 * r["ee_ade"], 1000 * r["ee_ade_near"]
        print(f"step {r['step']:5d}  ee_ade {ade:6.1f} mm  near {near:6.1f} mm  dev {s}")
    scored = [r for r in rows if "success_rate" in r]
    corr = {k: spearman([r[k] for r in scored], [r["success_rate"] for r in scored]) for k in ("ee_ade", "ee_ade_near")}
    print("Spearman with dev success:", {k: None if v is None else round(v, 2) for k, v in corr.items()})
    preset_name = load_checkpoint(rows[0]["path"]).training["preset"].split("-")[0] if rows else "cpu"
    carried = {str(d): carry_on_errors(episodes, preset_name, args.windows, d) for d in args.carry_on}
    for d, v in carried.items():
        print(f"carried on, decay {d}:  ee_ade {1000 * v['ee_ade']:6.1f} mm  near {1000 * v['ee_ade_near']:6.1f} mm")
    if args.json:
        out = {"run": str(args.run), "data": [str(p) for p in args.data], "windows": args.windows}
        out |= {"candidates": rows, "spearman": corr, "carry_on": carried}
        args.json.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
