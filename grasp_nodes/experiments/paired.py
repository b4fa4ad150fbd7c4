"""Paired comparisons of two skills on the same trials (same object, offset and trial seed).

`grasp generality` pairs skills that share an object class and a basin (issue #18); the
thesis' claims compare them on more than final success. §5.4.3: "The admissible offset in the
primary grasp was larger than both open loop cases because the fingers stopped against the
object rather than pushing it way" names three measures, all taken per trial:

* "success": the judge's final success (lifted and held through the shake);
* "primary_success": success in the primary grasp, edge pinches counted as failures
  (cells.primary_success, the ch5-tape preset's predicate);
* "close_displacement": how far the hand moved the object before the lift (the trial record's
  `close_displacement_m`, grasp_nodes.experiments.close_displacement); lower is better.

Binary measures: exact two-sided McNemar on the discordant pairs; the displacement: Wilcoxon
signed-rank (two-sided, zero differences dropped) on d = b - a, so d > 0 means `a` moved the
object less. Pairs where either record lacks the measure are left out (n counts the pairs
used). A thesis direction (a better than b) "holds" only with its sign and p < ALPHA.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from grasp_nodes.core.stats import wilson_interval
from grasp_nodes.experiments.cells import primary_success

ALPHA = 0.05
BINARY_MEASURES: dict[str, Callable[[dict], bool | None]] = {
    "success": lambda t: bool(t["success"]),
    "primary_success": primary_success,
}
DISPLACEMENT_KEY = "close_displacement_m"
MEASURES = (*BINARY_MEASURES, "close_displacement")
MEASURE_TEXT = {
    "success": "final success",
    "primary_success": "primary-grasp success (edge pinches failed)",
    "close_displacement": "object displacement before the lift",
}


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar test on the discordant pairs (binomial, p = 1/2)."""
    from scipy.stats import binomtest  # scipy.stats: ~0.3 s of import, only for the statistics

    n = only_a + only_b
    return 1.0 if n == 0 else float(binomtest(only_a, n, 0.5).pvalue)


def signed_rank_p(d: Sequence[float]) -> float:
    """Two-sided Wilcoxon signed-rank p of paired differences, zero differences dropped
    ("wilcox"); 1.0 when no difference is non-zero (nothing to rank)."""
    from scipy.stats import wilcoxon  # scipy.stats: ~0.3 s of import, only for the statistics

    arr = np.asarray(d, dtype=float)
    if arr.size == 0 or not np.any(arr != 0):
        return 1.0
    return float(wilcoxon(arr, zero_method="wilcox", alternative="two-sided").pvalue)


def _finite(v) -> float | None:
    return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None


def compare_binary(pairs: Sequence[tuple[dict, dict]], measure: str) -> dict:
    """McNemar on `measure` (a BINARY_MEASURES key) over the (a, b) record pairs."""
    value = BINARY_MEASURES[measure]
    vals = [(value(ta), value(tb)) for ta, tb in pairs]
    vals = [(va, vb) for va, vb in vals if va is not None and vb is not None]
    n = len(vals)
    ka, kb = sum(va for va, _ in vals), sum(vb for _, vb in vals)
    only_a = sum(va and not vb for va, vb in vals)
    only_b = sum(vb and not va for va, vb in vals)
    return {"measure": measure, "test": "McNemar", "n": n,
            "k_a": int(ka), "k_b": int(kb),
            "rate_a": ka / n if n else None, "rate_b": kb / n if n else None,
            "wilson95_a": _ci(ka, n), "wilson95_b": _ci(kb, n),
            "only_a": int(only_a), "only_b": int(only_b), "p": mcnemar_p(only_a, only_b),
            "a_better": None if only_a == only_b else only_a > only_b}


def compare_displacement(pairs: Sequence[tuple[dict, dict]]) -> dict:
    """Wilcoxon signed-rank on d = b - a of the records' close displacement (m)."""
    vals = [(_finite(ta.get(DISPLACEMENT_KEY)), _finite(tb.get(DISPLACEMENT_KEY)))
            for ta, tb in pairs]
    vals = [(va, vb) for va, vb in vals if va is not None and vb is not None]
    d = np.array([vb - va for va, vb in vals])
    med = float(np.median(d)) if d.size else None
    return {"measure": "close_displacement", "test": "Wilcoxon", "n": len(vals),
            "n_nonzero": int(np.count_nonzero(d)),
            "median_a_m": float(np.median([va for va, _ in vals])) if vals else None,
            "median_b_m": float(np.median([vb for _, vb in vals])) if vals else None,
            "median_b_minus_a_m": med,
            "a_less": int(np.sum(d > 0)), "b_less": int(np.sum(d < 0)),
            "p": signed_rank_p(d),
            "a_better": None if not med else med > 0}


def compare_measures(pairs: Sequence[tuple[dict, dict]]) -> dict[str, dict]:
    """Every measure of MEASURES on the same (a, b) record pairs."""
    out = {m: compare_binary(pairs, m) for m in BINARY_MEASURES}
    out["close_displacement"] = compare_displacement(pairs)
    return out


def _ci(k: int, n: int) -> list[float] | None:
    ci = wilson_interval(int(k), int(n))
    return list(ci) if ci else None


def measure_verdict(m: dict, thesis: bool, alpha: float = ALPHA, a: str = "a",
                    b: str = "b") -> str:
    """The thesis' direction (a better than b), or where the thesis claims nothing (another
    pair, or the nominal pose: its claim is about offsets) the observed direction; 'not
    measured' when no pair had the measure."""
    if m["n"] == 0:
        return "not measured (no pair has it: records made before the measure existed)"
    sig = m["p"] < alpha
    if not thesis:
        side = ("no difference" if m["a_better"] is None else
                f"{a} better" if m["a_better"] else f"{b} better")
        return f"no thesis claim; {side}{f' (p < {alpha:g})' if sig else ', not significant'}"
    if m["a_better"] and sig:
        return f"as the thesis (p < {alpha:g})"
    if m["a_better"]:
        return f"the thesis' sign, not significant at {1 - alpha:.0%}"
    if m["a_better"] is None:
        return "NOT as the thesis (no difference)"
    return "NOT as the thesis" + (f" (the other way, p < {alpha:g})" if sig else "")


def measure_text(m: dict, a: str, b: str) -> str:
    """One measure's numbers, for the summary lines."""
    if m["n"] == 0:
        return f"{MEASURE_TEXT[m['measure']]}: n 0"
    if m["test"] == "McNemar":
        return (f"{MEASURE_TEXT[m['measure']]}: {m['k_a']} vs {m['k_b']} of {m['n']} "
                f"(only {a} {m['only_a']}, only {b} {m['only_b']}, McNemar p {m['p']:.2g})")
    return (f"{MEASURE_TEXT[m['measure']]}: median {m['median_a_m'] * 1e3:.1f} vs "
            f"{m['median_b_m'] * 1e3:.1f} mm over {m['n']} pairs, {b} - {a} median "
            f"{m['median_b_minus_a_m'] * 1e3:+.1f} mm ({a} less in {m['a_less']}, {b} less in "
            f"{m['b_less']}, Wilcoxon p {m['p']:.2g})")


__all__ = ["ALPHA", "MEASURES", "compare_binary", "compare_displacement", "compare_measures",
           "mcnemar_p", "measure_text", "measure_verdict", "signed_rank_p"]
