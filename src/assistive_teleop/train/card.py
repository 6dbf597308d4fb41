"""Model cards: what produced a checkpoint (command, data, seed, training) and what it scores."""

from __future__ import annotations

import json
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from assistive_teleop.errors import CheckpointError

__all__ = ["CardCommand", "model_card", "write_model_card"]


@dataclass(frozen=True)
class CardCommand:
    """Write CHECKPOINT/MODEL_CARD.md from its config.json and, optionally, evaluation results."""

    checkpoint: Path
    results: tuple[Path, ...] = ()
    """results.json files of `eval` / `forecast-quality` runs of this checkpoint, quoted in the card."""
    notes: str = ""
    """Free text: known limitations, what the numbers mean."""


def _load(path: Path) -> dict[str, Any]:
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, json.JSONDecodeError) as e:
        raise CheckpointError(f"cannot read {path}: {e}") from e


def model_card(checkpoint: Path, results: tuple[Path, ...] = (), notes: str = "") -> str:
    meta = _load(checkpoint / "config.json")
    tr = meta.get("training", {})
    m = meta.get("model", {})
    cmd = tr.get("command")
    clock = " (CPU time: --budget-clock cpu)" if "--budget-clock cpu" in str(cmd) else ""
    lines = [
        f"# Model card: `{checkpoint}`",
        "",
        "Forecasting transformer of *Assistive Tele-op* (Clever et al. 2021), as implemented in this repository.",
        "",
        "## How it was made",
        "",
        f"- command: `{shlex.join(cmd) if isinstance(cmd, list) else cmd}`",
        f"- preset: `{tr.get('preset')}`, seed {tr.get('seed')}, initialised from: `{tr.get('init')}`",
        f"- steps: {tr.get('steps')} (best validation at step {tr.get('best_step')}), "
        f"{tr.get('elapsed_s')} s of training{clock}, bf16 autocast: {tr.get('bf16')}, "
        f"world size {tr.get('world_size')}",
        f"- episodes: {tr.get('train_episodes')} train, {tr.get('valid_episodes')} validation",
    ]
    sel = tr.get("selected_by", {})
    if sel.get("rule") == "rollouts":
        first, last = sel.get("seeds", ["?", "?"])
        lines.append(
            f"- chosen by `assistive-teleop select` among the run's checkpoints: these weights "
            f"(step {sel.get('step')}) solved {sel.get('success_rate', float('nan')):.2f} of dev scenes "
            f"{first}..{last} of {', '.join(sel.get('tasks', []))} alone, the most of any"
        )
    lines.append("- data:")
    for d in tr.get("data", []):
        lines.append(f"  - `{d.get('path')}` sha256 `{d.get('sha256')}`")
    for task, seeds in tr.get("data_seeds", {}).items():
        lines.append(f"  - task `{task}`: scene seeds {min(seeds)}..{max(seeds)} ({len(seeds)} scenes)")
    lines += [
        "",
        "## Architecture",
        "",
        f"{m.get('n_layer')} layers, {m.get('n_head')} heads, width {m.get('n_embd')}, window T_s = "
        f"{m.get('block_size')}; rollout T_p = {meta.get('rollout', {}).get('past')}, T_f = "
        f"{meta.get('rollout', {}).get('future')}; causal: {m.get('causal')}; position token: "
        f"{m.get('use_position_token')}, index embedding: {m.get('use_index_embedding')}.",
        "",
        "## Final losses (validation)",
        "",
    ]
    if isinstance(tr.get("valid_step"), int) and tr["valid_step"] >= 0:
        vs, steps = tr["valid_step"], tr.get("steps")
        lines += [f"Validation run at step {vs}; these weights are of step {steps}; train: the running mean.", ""]
    for k, v in tr.get("final_losses", {}).items():
        lines.append(f"- {k}: {v:.4f}" if isinstance(v, float) else f"- {k}: {v}")
    for r in results:
        res = _load(r)
        lines += ["", f"## Scores: `{r}`", ""]
        if "command" in res:
            lines.append(f"command: `{res['command']}`")
            lines.append("")
        table = r.parent / "table.md"
        if table.is_file():
            lines.append(table.read_text().strip())
        else:
            lines.append("```json\n" + json.dumps(res, indent=2) + "\n```")
    if notes:
        lines += ["", "## Notes", "", notes]
    return "\n".join(lines) + "\n"


def write_model_card(cmd: CardCommand) -> Path:
    out = cmd.checkpoint / "MODEL_CARD.md"
    out.write_text(model_card(cmd.checkpoint, cmd.results, cmd.notes))
    return out
