"""Variation budgets (thesis §6.2, Figs. 6.4-6.5) and the mass dynamic range (§5.2, eq. 5.1-5.3).

§6.2: a skill's basin of attraction (the offsets around its template grasp that still succeed)
is a "variation budget" that perception error (centroid, major axis), arm positioning error,
object variation, ... each spend a part of. Every source here is a zero-mean Gaussian over the
offset (x, y, yaw) the skill sees; independent sources add in variance. The budget reports,
for the sources alone and together:

* ``sigma_margin``: the largest k such that the k-sigma ellipsoid of the combined variation
  contains no failed (or unexplored) grid cell: how many "sigmas" of that variation the basin
  holds (the "largest sigma-ellipse that fits");
* ``p_success``: the fraction of Monte-Carlo draws of the variation that land in the basin;
* per axis: the basin half-width b (the smaller side of the contiguous success run through the
  nominal offset), the variance budget (b / k_design)^2, each source's share of it and what
  is left (as a sigma).

ROS-free: numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.errors import ConfigError

AXES = ("x", "y", "yaw")
G = 9.81  # m/s^2
DEFAULT_K_DESIGN = 2.0  # design for 2 sigma (95 % of draws on a single axis) unless told


@dataclass(frozen=True)
class Basin:
    """Success over a regular offset grid: x, y (m), yaw (rad); success[yaw, y, x] (bool)."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    success: np.ndarray

    def __post_init__(self) -> None:
        for name in AXES:
            a = np.asarray(getattr(self, name), dtype=float)
            if a.ndim != 1 or a.size < 1 or not np.all(np.isfinite(a)):
                raise ConfigError(f"basin axis {name} must be a 1-D array of finite numbers")
            if a.size > 1 and np.any(np.diff(a) <= 0):
                raise ConfigError(f"basin axis {name} must be strictly increasing")
            object.__setattr__(self, name, a)
        s = np.asarray(self.success, dtype=bool)
        if s.shape != (self.yaw.size, self.y.size, self.x.size):
            raise ConfigError(f"basin success has shape {s.shape}, expected "
                              f"{(self.yaw.size, self.y.size, self.x.size)} (yaw, y, x)")
        object.__setattr__(self, "success", s)

    def axis(self, name: str) -> np.ndarray:
        return getattr(self, name)

    def swept(self) -> tuple[str, ...]:
        """Axes with more than one grid value (only those constrain or carry variation)."""
        return tuple(a for a in AXES if self.axis(a).size > 1)

    def _step(self, name: str) -> float:
        a = self.axis(name)
        return float(np.min(np.diff(a))) if a.size > 1 else 0.0

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Nearest-cell lookup of points [n, 3] (x, y, yaw); beyond half a step outside the grid
        = failure (unexplored). Axes that were not swept are ignored."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        idx, ok = [], np.ones(len(pts), dtype=bool)
        for k, name in enumerate(AXES):
            a = self.axis(name)
            if a.size == 1:
                idx.append(np.zeros(len(pts), dtype=int))
                continue
            half = self._step(name) / 2
            v = pts[:, k]
            ok &= (v >= a[0] - half) & (v <= a[-1] + half)
            i = np.clip(np.searchsorted(a, v), 1, a.size - 1)
            i = np.where(np.abs(v - a[i - 1]) <= np.abs(a[i] - v), i - 1, i)
            idx.append(i)
        return ok & self.success[idx[2], idx[1], idx[0]]

    def half_width(self, name: str, nominal: Sequence[float] = (0.0, 0.0, 0.0)) -> float:
        """Smaller side of the contiguous success run along `name` through the nominal offset
        (distance to the last successful grid value); 0 if the nominal offset fails."""
        k = AXES.index(name)
        a = self.axis(name)
        i = [int(np.argmin(np.abs(self.axis(n) - nominal[j]))) for j, n in enumerate(AXES)]
        line = {"x": lambda: self.success[i[2], i[1], :], "y": lambda: self.success[i[2], :, i[0]],
                "yaw": lambda: self.success[:, i[1], i[0]]}[name]()
        c = i[k]
        if not line[c]:
            return 0.0
        lo = hi = c
        while lo > 0 and line[lo - 1]:
            lo -= 1
        while hi < a.size - 1 and line[hi + 1]:
            hi += 1
        return float(min(nominal[k] - a[lo], a[hi] - nominal[k]))

    def failure_points(self) -> np.ndarray:
        """Offsets [n, 3] of failed cells plus a ring of unexplored cells just outside the grid
        (the basin is not known to extend past the sweep)."""
        grids = []
        for name in AXES:
            a = self.axis(name)
            if a.size > 1:
                st = self._step(name)
                a = np.concatenate([[a[0] - st], a, [a[-1] + st]])
            grids.append(a)
        X, Y, W = np.meshgrid(grids[0], grids[1], grids[2], indexing="ij")
        pts = np.stack([X.ravel(), Y.ravel(), W.ravel()], axis=1)
        return pts[~self.contains(pts)]

    def mirrored_x(self) -> Basin:
        """The basin of a sweep over x >= 0 reflected to x < 0 (the §2.4 symmetry assumption:
        "symmetry in the positive and negative x direction was assumed")."""
        if self.x.size < 2 or abs(self.x[0]) > 1e-12 or np.any(self.x < 0):
            raise ConfigError("mirroring x needs a sweep that starts at x = 0 and has x >= 0")
        x = np.concatenate([-self.x[:0:-1], self.x])
        success = np.concatenate([self.success[:, :, :0:-1], self.success], axis=2)
        return Basin(x, self.y, self.yaw, success)

    @classmethod
    def from_results(cls, results: dict, min_fraction: float = 0.5) -> Basin:
        """From a sweep's results.json (grasp_nodes.experiments.sweep)."""
        g = results["sweep"]["grid"]
        x, y, yaw = (np.asarray(g[a]["values"], dtype=float) for a in AXES)
        hits = np.zeros(x.size * y.size * yaw.size)
        count = np.zeros_like(hits)
        for t in results["trials"]:
            count[t["grid_index"]] += 1
            hits[t["grid_index"]] += bool(t["success"])
        frac = np.where(count > 0, hits / np.maximum(count, 1), 0.0)
        return cls(x, y, yaw, (frac >= min_fraction).reshape(yaw.size, y.size, x.size))


@dataclass(frozen=True)
class VariationSource:
    """One independent, zero-mean Gaussian variation source over the offset (m, m, rad)."""

    name: str
    sigma_x: float = 0.0
    sigma_y: float = 0.0
    sigma_yaw: float = 0.0
    note: str = ""

    def __post_init__(self) -> None:
        for a in AXES:
            v = getattr(self, f"sigma_{a}")
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"variation {self.name!r}: sigma_{a} must be finite and >= 0 "
                                  f"(got {v!r})")

    @property
    def sigmas(self) -> np.ndarray:
        return np.array([self.sigma_x, self.sigma_y, self.sigma_yaw], dtype=float)


def perception_source(centroid_sigma_m: float, axis_sigma_rad: float = 0.0) -> VariationSource:
    """Perception error (§5.4.1 overhead camera: centroid + major axis of a fitted ellipse)."""
    return VariationSource("perception", centroid_sigma_m, centroid_sigma_m, axis_sigma_rad,
                           "centroid sigma on x and y, major-axis sigma on yaw")


def arm_source(sigma_m: float, sigma_yaw_rad: float = 0.0) -> VariationSource:
    return VariationSource("arm positioning", sigma_m, sigma_m, sigma_yaw_rad)


def object_source(size_sigma_m: float) -> VariationSource:
    """Object variation: a size change of sigma moves the contact surface the hand aligns to
    by sigma/2 on each side (Fig. 6.3c: geometry variation = local surface variation)."""
    return VariationSource("object variation", size_sigma_m / 2, size_sigma_m / 2, 0.0,
                           "half the object-size sigma moves each contact surface")


def sigma_margin(basin: Basin, sigmas: np.ndarray, nominal=(0.0, 0.0, 0.0)) -> float:
    """Largest k with no failed/unexplored cell inside the k-sigma ellipsoid (inf if none can
    ever enter it). Axes the basin does not sweep are ignored."""
    fails = basin.failure_points() - np.asarray(nominal, dtype=float)
    if not len(fails):
        return math.inf
    swept = [AXES.index(a) for a in basin.swept()]
    s = np.asarray(sigmas, dtype=float)[swept]
    f = fails[:, swept]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(s > 0, f / np.where(s > 0, s, 1.0), np.where(np.abs(f) > 1e-12, np.inf, 0.0))
    d = np.sqrt(np.sum(z ** 2, axis=1))
    return float(d.min())


def monte_carlo_success(basin: Basin, sigmas: np.ndarray, n: int = 20000, seed: int = 0,
                        nominal=(0.0, 0.0, 0.0)) -> float:
    rng = np.random.default_rng(seed)
    draws = np.asarray(nominal, dtype=float) + rng.normal(size=(n, 3)) * np.asarray(sigmas)
    return float(basin.contains(draws).mean())


def combined_sigmas(sources: Sequence[VariationSource]) -> np.ndarray:
    return np.sqrt(sum((s.sigmas ** 2 for s in sources), np.zeros(3)))


def variation_budget(basin: Basin, sources: Sequence[VariationSource],
                     k_design: float = DEFAULT_K_DESIGN, nominal=(0.0, 0.0, 0.0),
                     n_draws: int = 20000, seed: int = 0) -> dict:
    """§6.2 budget: what each source consumes of the basin and what is left (JSON-able)."""
    if not (math.isfinite(k_design) and k_design > 0):
        raise ConfigError(f"k_design must be > 0 (got {k_design!r})")
    swept = basin.swept()
    half = {a: basin.half_width(a, nominal) for a in swept}
    budget_var = {a: (half[a] / k_design) ** 2 for a in swept}
    total = combined_sigmas(sources)
    rows = []
    for src in sources:
        share = {a: (src.sigmas[AXES.index(a)] ** 2 / budget_var[a] if budget_var[a] > 0
                     else (math.inf if src.sigmas[AXES.index(a)] > 0 else 0.0)) for a in swept}
        rows.append({"name": src.name, "sigma": dict(zip(AXES, map(float, src.sigmas),
                                                          strict=True)),
                     "budget_share": share,
                     "sigma_margin_alone": sigma_margin(basin, src.sigmas, nominal),
                     "p_success_alone": monte_carlo_success(basin, src.sigmas, n_draws, seed,
                                                            nominal),
                     "note": src.note})
    used = {a: float(sum(r["budget_share"][a] for r in rows)) for a in swept}
    left = {a: max(0.0, 1.0 - used[a]) for a in swept}
    ignored = [a for a in AXES if a not in swept and total[AXES.index(a)] > 0]
    return {
        "k_design": k_design, "nominal": list(map(float, nominal)), "swept_axes": list(swept),
        "basin_half_width": half,
        "sigma_budget": {a: math.sqrt(budget_var[a]) for a in swept},
        "sources": rows,
        "combined_sigma": dict(zip(AXES, map(float, total), strict=True)),
        "budget_used": used,
        "budget_left": left,
        "sigma_left": {a: math.sqrt(left[a] * budget_var[a]) for a in swept},
        "sigma_margin": sigma_margin(basin, total, nominal),
        "p_success": monte_carlo_success(basin, total, n_draws, seed, nominal),
        "fits": all(used[a] <= 1.0 for a in swept),
        "axes_not_covered": ignored,  # variation on axes the basin never swept: not assessed
    }


def budget_markdown(report: dict, title: str = "Variation budget") -> str:
    """The budget as a markdown table (lengths in mm, angles in degrees)."""
    def fmt(axis: str, v: float) -> str:
        if not math.isfinite(v):
            return "inf"
        return f"{math.degrees(v):.1f}°" if axis == "yaw" else f"{v * 1e3:.1f} mm"

    def pct(v: float) -> str:
        return f"{v:.0%}" if math.isfinite(v) else "over (no basin on this axis)"

    axes = report["swept_axes"]
    lines = [f"## {title}", "",
             f"Design level: {report['k_design']:g} sigma (thesis §6.2: the basin of attraction "
             "is a budget spent by the variation sources).", "",
             "| | " + " | ".join(f"{a}: sigma / share" for a in axes) +
             " | k-sigma fit alone | P(success) alone |",
             "|---|" + "---|" * (len(axes) + 2)]
    lines.append("| basin half-width | " + " | ".join(
        fmt(a, report["basin_half_width"][a]) for a in axes) + " | | |")
    for r in report["sources"]:
        cells = [f"{fmt(a, r['sigma'][a])} / {pct(r['budget_share'][a])}" for a in axes]
        lines.append(f"| {r['name']} | " + " | ".join(cells) +
                     f" | {r['sigma_margin_alone']:.2f} | {r['p_success_alone']:.1%} |")
    cells = [f"{fmt(a, report['combined_sigma'][a])} / {pct(report['budget_used'][a])}"
             for a in axes]
    lines.append("| **all sources** | " + " | ".join(cells) +
                 f" | {report['sigma_margin']:.2f} | {report['p_success']:.1%} |")
    lines.append("| left | " + " | ".join(
        f"{fmt(a, report['sigma_left'][a])} / {report['budget_left'][a]:.0%}" for a in axes)
        + " | | |")
    lines += ["", f"Fits the budget: {'yes' if report['fits'] else 'no'}."]
    if report["axes_not_covered"]:
        lines.append(f"Not assessed (basin not swept on): {', '.join(report['axes_not_covered'])}.")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- §5.2


def _positive(name: str, v: float) -> float:
    if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
        raise ConfigError(f"{name} must be a finite number > 0 (got {v!r})")
    return float(v)


def max_mass(k_n_per_m: float, dx_max_m: float, g: float = G) -> float:
    """Eq. 5.1 solved for m_max: dx_max = m_max g / (2 k)  ->  m_max = 2 k dx_max / g."""
    return 2.0 * _positive("k", k_n_per_m) * _positive("dx_max", dx_max_m) / g


def min_mass(k_n_per_m: float, dx_min_m: float, mu: float, g: float = G) -> float:
    """Eq. 5.2 solved for m_min: mu m_min g = k dx_min  ->  m_min = k dx_min / (mu g)."""
    return (_positive("k", k_n_per_m) * _positive("dx_min", dx_min_m)
            / (_positive("mu", mu) * g))


def mass_dynamic_range(dx_max_m: float, dx_min_m: float, mu: float) -> float:
    """Eq. 5.3: m_max / m_min = 2 mu dx_max / dx_min (independent of the stiffness k)."""
    return 2.0 * _positive("mu", mu) * _positive("dx_max", dx_max_m) / _positive("dx_min",
                                                                                   dx_min_m)


def fingertip_stiffness(joint_k_nm_per_rad: Sequence[float], lever_m: Sequence[float]) -> float:
    """Equivalent lateral fingertip stiffness of a serial finger (the k of Fig. 5.2): joint i
    (rotational stiffness k_i, distance L_i from joint to fingertip) yields F L_i^2 / k_i of tip
    travel under a lateral tip force F; compliances add in series. A locked joint: k = inf."""
    compliance = 0.0
    for k, lever in zip(joint_k_nm_per_rad, lever_m, strict=True):
        _positive("lever", lever)
        if math.isinf(k):
            continue
        compliance += lever ** 2 / _positive("joint k", k)
    if compliance == 0.0:
        raise ConfigError("a finger with every joint locked has no finite fingertip stiffness")
    return 1.0 / compliance


def series(*k: float) -> float:
    return 1.0 / sum(1.0 / _positive("stiffness", v) for v in k)


def ihy_fingertip_stiffness(cfg: dict, stiff: bool = False) -> dict:
    """k of Fig. 5.2 for the i-HY model (config/hands/ihy.yaml mapping). Approximation: with
    the servo holding position, the proximal pin joint is held by the tendon (tendon stiffness in
    series with the servo's PD stiffness kp / r_spool^2, acting through r_prox) plus its return
    spring; the distal flexure bends with its own stiffness (the stiff variant locks it, §5.4.2)."""
    geo, spr, ten, srv = cfg["geometry"], cfg["springs"], cfg["tendon"], cfg["servo"]
    k_line = series(ten["k_tendon"], srv["kp"] / srv["r_spool"] ** 2)  # N/m along the tendon
    k_prox = spr["k_prox"] + k_line * ten["r_prox"] ** 2
    k_dist = math.inf if stiff else spr["k_dist"]
    l_prox = geo["proximal_length"] + geo["distal_length"]
    l_dist = geo["distal_length"]
    k_tip = fingertip_stiffness((k_prox, k_dist), (l_prox, l_dist))
    return {"k_tip_n_per_m": k_tip, "k_prox_nm_per_rad": k_prox, "k_dist_nm_per_rad": k_dist,
            "k_tendon_line_n_per_m": k_line, "lever_prox_m": l_prox, "lever_dist_m": l_dist}


@dataclass(frozen=True)
class MassRangeCase:
    """One set of eq. 5.1-5.3 inputs and results."""

    k_n_per_m: float
    dx_max_m: float
    dx_min_m: float
    mu: float

    def evaluate(self) -> dict:
        m_max = max_mass(self.k_n_per_m, self.dx_max_m)
        m_min = min_mass(self.k_n_per_m, self.dx_min_m, self.mu)
        return {"k_n_per_m": self.k_n_per_m, "dx_max_m": self.dx_max_m,
                "dx_min_m": self.dx_min_m, "mu": self.mu, "m_max_kg": m_max, "m_min_kg": m_min,
                "ratio": mass_dynamic_range(self.dx_max_m, self.dx_min_m, self.mu),
                "ratio_check": m_max / m_min}


# §5.2: "at most 1-2 cm" transport displacement, "several mm" localisation, mu "between 0.2 and
# 0.5". Nominal = the middle of each range ("several mm" read as 3 mm); the extremes bound it.
THESIS_DX_MAX_M = (0.010, 0.020)
THESIS_DX_MIN_M = (0.002, 0.005)
THESIS_MU = (0.2, 0.5)


def thesis_mass_range(k_n_per_m: float) -> dict:
    """Eq. 5.1-5.3 for stiffness k at the §5.2 figures: nominal, worst and best case."""
    nominal = MassRangeCase(k_n_per_m, 0.015, 0.003, 0.35).evaluate()
    worst = MassRangeCase(k_n_per_m, THESIS_DX_MAX_M[0], THESIS_DX_MIN_M[1],
                          THESIS_MU[0]).evaluate()
    best = MassRangeCase(k_n_per_m, THESIS_DX_MAX_M[1], THESIS_DX_MIN_M[0],
                         THESIS_MU[1]).evaluate()
    return {"nominal": nominal, "worst": worst, "best": best,
            "thesis_statement": "roughly an order of magnitude (§5.2)"}
