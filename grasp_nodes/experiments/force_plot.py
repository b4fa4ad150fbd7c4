"""Grasp forces per condition: a strip of every trial's largest planar force (thesis §2.6's
"unbalanced contact forces", §5.4.4 / Fig. 5.10's disturbance force on the F/T mount).

One column per condition, one dot per trial with a recorded force (filled: the grasp held,
hollow: it failed), the median of each column as a bar, and the thesis' force band shaded
where the thesis gives one (§2.6 reactive: 3-5 N). A condition whose trials recorded no force
(object not on the F/T mount) gets an empty column labelled so, never a made-up zero.
Matplotlib's Agg backend only.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

JITTER = 0.28  # half-width of a column's horizontal scatter (x units: one per condition)


FORCE_KEY = "max_planar_force_n"  # the whole skill's maximum; a preset may plot another measure


YLABEL = {FORCE_KEY: "largest planar force of the trial (N)",
          "max_planar_force_before_lift_n": "largest planar force before the lift (N)"}


def trial_forces(results: dict, key: str = FORCE_KEY) -> list[tuple[float, bool]]:
    """(force N, held) of every trial whose force `key` (a trial field) is a finite number."""
    out = []
    for t in results["trials"]:
        f = t.get(key)
        if isinstance(f, int | float) and math.isfinite(f):
            out.append((float(f), bool(t["success"])))
    return out


def has_forces(results: list[dict], key: str = FORCE_KEY) -> bool:
    return any(trial_forces(r, key) for r in results)


def _jitter(n: int) -> np.ndarray:
    """Horizontal spread from a fixed seed: a figure re-made from the same files is the same."""
    return np.random.default_rng(0).uniform(-JITTER, JITTER, n)


def plot_forces(results: list[dict], path: str | os.PathLike, labels: list[str],
                bands: list[tuple[float, float] | None] | None = None,
                title: str = "", key: str = FORCE_KEY) -> Path:
    """Write the strip plot of `results` (one per label) to `path` (PNG); `key`: the trial
    field plotted (the whole trial's maximum, or the preset's measure such as the largest
    force before the lift)."""
    bands = bands or [None] * len(results)
    fig, ax = plt.subplots(figsize=(2.8 + 1.9 * len(results), 4.2), layout="constrained")
    seen: set[str] = set()

    def once(label: str) -> str | None:  # one legend entry per kind, not one per column
        if label in seen:
            return None
        seen.add(label)
        return label

    for i, (res, band) in enumerate(zip(results, bands, strict=True)):
        if band is not None:
            ax.fill_between([i - 0.45, i + 0.45], band[0], band[1], color="tab:blue",
                            alpha=0.15, linewidth=0, label=once("thesis band"))
        pts = trial_forces(res, key)
        if not pts:
            ax.text(i, 0.5, "no force\nrecorded", ha="center", va="center", fontsize=8,
                    color="0.4", transform=ax.get_xaxis_transform())
            continue
        f = np.array([p[0] for p in pts])
        held = np.array([p[1] for p in pts])
        x = i + _jitter(len(f))
        if held.any():
            ax.scatter(x[held], f[held], s=14, color="tab:green", edgecolors="k",
                       linewidths=0.3, label=once("held"), zorder=3)
        if (~held).any():
            ax.scatter(x[~held], f[~held], s=14, facecolors="none", edgecolors="tab:red",
                       linewidths=0.8, label=once("failed"), zorder=3)
        ax.hlines(float(np.median(f)), i - 0.4, i + 0.4, colors="k", linewidth=1.5,
                  zorder=4, label=once("median"))
    ax.set_xticks(range(len(results)), labels)
    ax.set_xlim(-0.6, len(results) - 0.4)
    ax.set_ylim(bottom=0)
    ax.set_ylabel(YLABEL.get(key, key))
    if title:
        ax.set_title(title, fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        # outside the axes: a legend inside would hide the dots it explains
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


__all__ = ["has_forces", "plot_forces", "trial_forces"]
