"""The generality benchmark's figure: success per skill with 95 % Wilson intervals (nominal
pose and offsets inside the basin), and the failures by outcome. Matplotlib's Agg backend."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

COND_STYLE = {"nominal": ("#3a7d44", "nominal pose"), "offset": ("#d08c2e", "offset in basin")}


def _rates(skills: dict, cond: str) -> tuple[np.ndarray, np.ndarray]:
    """Rates [n] and asymmetric error bars [2, n] (NaN where a skill has no trial)."""
    rates, err = [], []
    for s in skills.values():
        r = s[cond]
        if not r["n"]:
            rates.append(np.nan)
            err.append((0.0, 0.0))
            continue
        lo, hi = r["wilson95"]
        rates.append(r["rate"])
        err.append((r["rate"] - lo, hi - r["rate"]))
    return np.array(rates), np.array(err).T


def plot_generality(results: dict, path: str | os.PathLike) -> Path:
    skills = results["summary"]["skills"]
    names = list(skills)
    y = np.arange(len(names))
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 1.0 + 0.55 * len(names)),
                                  gridspec_kw={"width_ratios": [3, 2]}, squeeze=True)
    for k, cond in enumerate(("nominal", "offset")):
        rates, err = _rates(skills, cond)
        colour, label = COND_STYLE[cond]
        ax.barh(y + (k - 0.5) * 0.38, rates, height=0.36, xerr=err, color=colour, label=label,
                capsize=3, error_kw={"elinewidth": 1})
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("success rate (bars: 95 % Wilson interval)")
    n = results["generality"]["n"]
    ax.set_title(f"success over the object class ({n} objects per skill)")
    ax.legend(loc="lower right", fontsize="small")
    outcomes = sorted({o for s in skills.values() for o in s["all"]["failures"]})
    left = np.zeros(len(names))
    cmap = plt.get_cmap("tab10")
    for j, outcome in enumerate(outcomes):
        counts = np.array([s["all"]["failures"].get(outcome, 0) for s in skills.values()])
        ax2.barh(y, counts, left=left, color=cmap(j % 10), label=outcome)
        left += counts
    ax2.set_yticks(y, [""] * len(names))
    ax2.invert_yaxis()
    ax2.set_xlabel("failed trials by outcome (both conditions)")
    if outcomes:
        ax2.legend(loc="lower right", fontsize="small")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110, format="png")
    plt.close(fig)
    return out
