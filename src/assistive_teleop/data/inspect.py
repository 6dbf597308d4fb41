"""Look inside an episode store: counts, lengths, success and intervention share per task; plots of an episode."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from assistive_teleop import spec
from assistive_teleop.data.episode import Episode
from assistive_teleop.data.lerobot_export import state_names
from assistive_teleop.data.store import EpisodeStore
from assistive_teleop.errors import DatasetError

__all__ = ["describe_episode", "describe_store", "inspect_store", "plot_episode"]


def describe_store(summary: dict[str, Any], lengths: list[int]) -> str:
    """A readable report of ``EpisodeStore.summary()`` plus the episode length distribution."""
    s = summary
    lines = [
        f"{s['path']}: {s['episodes']} episodes, {s['frames']} frames ({s['frames'] / 20:.1f} s at 20 Hz)",
        f"success {s['successes']}/{s['episodes']} ({100 * s['success_rate']:.1f}%); "
        f"splits: train {s['train']}, valid {s['valid']}, failed (in neither) {s['episodes'] - s['successes']}",
        f"human-controlled steps {100 * s['human_share']:.1f}%, of which interventions "
        f"{100 * s['intervention_share']:.1f}% of all steps",
    ]
    if lengths:
        q = np.percentile(lengths, [0, 50, 100])
        lines.append(f"length (steps): min {q[0]:.0f}, median {q[1]:.0f}, max {q[2]:.0f}, mean {np.mean(lengths):.1f}")
    lines += [
        "",
        "task | episodes | success rate | mean steps | human share | intervention share",
        "--- | --- | --- | --- | --- | ---",
    ]
    for task, t in sorted(s["per_task"].items()):
        lines.append(
            f"{task} | {t['episodes']} | {100 * t['success_rate']:.1f}% | {t['mean_steps']:.1f} | "
            f"{100 * t['human_share']:.1f}% | {100 * t['intervention_share']:.1f}%"
        )
    return "\n".join(lines)


def describe_episode(name: str, ep: Episode) -> str:
    modes = {m: int(np.sum(ep.action_mode == m)) for m in (-1, 0, 1)}
    ee = ep.state_vec[:, spec.STATE_EE_POSE.start : spec.STATE_EE_POSE.start + 3]
    path_len = float(np.sum(np.linalg.norm(np.diff(ee, axis=0), axis=1)))
    extra = ", ".join(f"{k}={v}" for k, v in sorted(ep.attrs.items()))
    return (
        f"{name}: task {ep.task}, robot {ep.robot}, seed {ep.seed}, {len(ep)} steps ({ep.duration_s:.2f} s), "
        f"success {ep.success}; steps by demo/robot/human {modes[-1]}/{modes[0]}/{modes[1]}; "
        f"EE path {path_len:.3f} m; slots present {int(ep.object_mask[0].sum())}" + (f"; {extra}" if extra else "")
    )


def plot_episode(ep: Episode, out: str | Path, title: str = "") -> Path:
    """Save a figure: the EE path in 3D (coloured by who controlled) and every state dimension over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    t = np.arange(len(ep)) / 20.0
    names = state_names()
    used = [i for i in range(spec.STATE_DIM) if i < 8 or ep.object_mask[0, (i - 8) // spec.POSE_DIM]]
    ncols = 4
    nrows = 2 + int(np.ceil(len(used) / ncols))
    fig = plt.figure(figsize=(4 * ncols, 2.2 * nrows + 2))
    ax3 = fig.add_subplot(nrows, 2, (1, 4), projection="3d")
    ee = ep.state_vec[:, :3]
    colours = {spec.ActionMode.DEMO: "tab:gray", spec.ActionMode.ROBOT: "tab:blue", spec.ActionMode.HUMAN: "tab:red"}
    labels = {spec.ActionMode.DEMO: "demonstration", spec.ActionMode.ROBOT: "robot", spec.ActionMode.HUMAN: "human"}
    for mode, colour in colours.items():
        sel = ep.action_mode == mode
        if np.any(sel):
            ax3.scatter(ee[sel, 0], ee[sel, 1], ee[sel, 2], s=4, c=colour, label=labels[mode])
    ax3.plot(ee[:, 0], ee[:, 1], ee[:, 2], c="k", lw=0.5, alpha=0.5)
    ax3.scatter(*ee[0], c="green", s=40, marker="o", label="start")
    ax3.scatter(*ep.action_vec[:, :3].T, s=1, c="orange", alpha=0.4, label="targets")
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(loc="upper left", fontsize=7)
    ax3.set_title(title or f"{ep.task} seed {ep.seed}: end-effector path")
    for k, i in enumerate(used):
        ax = fig.add_subplot(nrows, ncols, 2 * ncols + k + 1)
        ax.plot(t, ep.state_vec[:, i], lw=1, label="state")
        if i < spec.ACTION_DIM:  # EE pose and gripper have an action counterpart: target pose, gripper command
            ax.plot(t, ep.action_vec[:, i], lw=0.8, ls="--", c="tab:orange", label="action")
        if k == 0:
            ax.legend(fontsize=6)
        ax.set_title(names[i], fontsize=8)
        ax.tick_params(labelsize=6)
    fig.supxlabel("time (s)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def inspect_store(path: str | Path, episode: int | None = None, plot: str | Path | None = None) -> str:
    """The report ``assistive-teleop inspect`` prints; with ``plot``, also save a figure of one episode."""
    with EpisodeStore.open(path) as store:
        text = describe_store(store.summary(), store.lengths())
        if episode is not None or plot is not None:
            index = 0 if episode is None else episode
            if len(store) == 0:
                raise DatasetError(f"{path} holds no episodes to show")
            name = store.names()[index] if -len(store) <= index < len(store) else f"#{index}"
            ep = store.read(index)
            text += "\n\n" + describe_episode(name, ep)
            if plot is not None:
                saved = plot_episode(ep, plot, title=f"{name}: {ep.task} seed {ep.seed}")
                text += f"\nplot written to {saved}"
    return text
