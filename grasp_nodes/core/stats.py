"""Interval estimates for success rates, shared by every experiment that reports one.

Experiments report a success rate k/n with a 95 % Wilson score interval (issue #13: "every rate
carries a 95 % interval"): unlike the normal approximation it stays inside [0, 1] and is not
degenerate at k = 0 or k = n, which the small per-cell samples of the thesis protocols (2 or 3
trials per offset, §5.4.2, §6.3.1) hit all the time.
"""

from __future__ import annotations

CONFIDENCE = 0.95


def wilson_interval(successes: int, n: int, confidence: float = CONFIDENCE,
                    ) -> tuple[float, float] | None:
    """Wilson score interval of a binomial proportion (scipy); None without trials."""
    from scipy.stats import binomtest  # scipy.stats costs ~0.3 s of import; only reports need it

    if n <= 0:
        return None
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence,
                                                         method="wilson")
    return float(ci.low), float(ci.high)


__all__ = ["CONFIDENCE", "wilson_interval"]
