"""MEMS-barometer taxel model (thesis §5.3, TakkTile strips of §5.4.1 and §6.3).

Each taxel is an MPL115A2 barometer cast under rubber. It reads absolute pressure: the
atmosphere plus a per-taxel offset (rubber pre-load from casting) plus the pressure that contact
forces on the rubber surface transmit to it. The rubber spreads a point load over a few mm
(§5.3: spatial resolution 3-5 mm); we model the fraction of a normal force F at distance d that
reaches the taxel as a Gaussian kernel exp(-d²/(2·spread²)), so a load right above the taxel
reads its full value (as in a calibration with an indentor over the taxel).

Figures: sensitivity < 0.01 N and bandwidth > 100 Hz (§5.3); MPL115A2 range 50-115 kPa with a
resolution of 0.15 kPa (§5.3). The nominal sensitivity `newton_per_pa` is chosen so that one
0.15 kPa count equals the stated 0.01 N sensitivity (6.7e-5 N/Pa; our derivation, the thesis
gives no N/Pa figure). Noise is white, `noise_n` (N equivalent, default 5 mN < 0.01 N).
Offsets drift slowly: a random walk per taxel (temperature of each chip) plus a common random
walk (weather/ambient pressure), `drift_n_per_sqrt_s` N/√s each (assumption: no thesis figure).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from grasp_nodes.core.tactile_contact import MPL115A2_RANGE_PA

ATMOSPHERE_PA = 101_325.0
RANGE_PA = MPL115A2_RANGE_PA  # MPL115A2 (§5.3)
RESOLUTION_PA = 150.0  # MPL115A2 resolution, 0.15 kPa (§5.3)
SENSITIVITY_N = 0.01  # §5.3: "excellent sensitivity (<0.01 N)"


class BarometerTaxelModel:
    """Raw pressure of each taxel given the normal contact forces on the links."""

    def __init__(
        self,
        taxels: Sequence[tuple[str, str, float]],
        rate_hz: float = 100.0,
        spread_m: float = 0.004,
        noise_n: float = 0.005,
        quantization_pa: float = RESOLUTION_PA,
        newton_per_pa: float = SENSITIVITY_N / RESOLUTION_PA,
        offset_sd_pa: float = 500.0,
        drift_n_per_sqrt_s: float = 0.001,
        rng: np.random.Generator | None = None,
    ) -> None:
        if rate_hz <= 0 or spread_m <= 0 or newton_per_pa <= 0 or noise_n < 0:
            raise ValueError("barometer model: rate, spread, newton_per_pa must be > 0")
        if quantization_pa < 0 or drift_n_per_sqrt_s < 0 or offset_sd_pa < 0:
            raise ValueError("barometer model: quantization, drift and offset must be >= 0")
        self.taxel_names = tuple(t[0] for t in taxels)
        self.link_names = tuple(t[1] for t in taxels)
        self.positions_m = np.array([float(t[2]) for t in taxels])
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz
        self.spread_m = float(spread_m)
        self.newton_per_pa = float(newton_per_pa)
        self.noise_pa = float(noise_n) / self.newton_per_pa
        self.quantization_pa = float(quantization_pa)
        self.drift_pa_per_sqrt_s = float(drift_n_per_sqrt_s) / self.newton_per_pa
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.offset_pa = ATMOSPHERE_PA + self.rng.normal(0.0, offset_sd_pa, len(self.taxel_names))
        self._drift = np.zeros(len(self.taxel_names))
        self._common = 0.0
        self._by_link: dict[str, np.ndarray] = {}
        for i, link in enumerate(self.link_names):
            self._by_link.setdefault(link, np.zeros(0, dtype=int))
            self._by_link[link] = np.append(self._by_link[link], i)
        # per link: its taxels as a row slice when they are consecutive (a hand's strips are),
        # else as an index array; the positions of all taxels as one column (gathered once)
        self._link_rows: dict[str, slice | np.ndarray] = {
            link: (slice(int(idx[0]), int(idx[-1]) + 1)
                   if np.array_equal(idx, np.arange(idx[0], idx[-1] + 1)) else idx)
            for link, idx in self._by_link.items()}
        self._taxel_col = self.positions_m[:, None]
        self._drift_step = float(np.sqrt(self.period) * self.drift_pa_per_sqrt_s)

    @property
    def n_taxels(self) -> int:
        return len(self.taxel_names)

    def true_forces(self, link_contacts: Mapping[str, Sequence[tuple[float, float]]]) -> np.ndarray:
        """Noise-free normal force (N) each taxel transmits from the given contacts.

        Taxel i on link L: sum over L's contacts j of exp(-d_ij^2 / (2 spread^2)) * max(F_j, 0).
        The kernel of every (taxel, contact) pair in one array pass, then per link one
        matrix-vector product of its block (a view: the same BLAS product on the same numbers
        as a separate per-link array, so bit-equal to it); the per-link array calls cost more
        than the arithmetic at 100 Hz (issue #17)."""
        out = self._contact_forces(link_contacts)
        return np.zeros(self.n_taxels) if out is None else out

    def _contact_forces(self, link_contacts) -> np.ndarray | None:
        """`true_forces`, None where no contact reaches a taxel (all zero)."""
        pos: list[float] = []
        force: list[float] = []
        spans: list[tuple[slice | np.ndarray, int, int]] = []
        for link, contacts in link_contacts.items():
            if len(contacts) == 0 or link not in self._link_rows:
                continue
            start = len(pos)
            try:
                for x, f in contacts:
                    pos.append(x)
                    force.append(f)
            except (TypeError, ValueError):  # not pairs: read as numbers, two by two
                del pos[start:], force[start:]
                c = np.asarray(contacts, dtype=float).reshape(-1, 2)
                pos.extend(c[:, 0].tolist())
                force.extend(c[:, 1].tolist())
            spans.append((self._link_rows[link], start, len(pos)))
        if not spans:
            return None
        f_all = np.maximum(np.array(force, dtype=float), 0.0)
        d = self._taxel_col - np.array(pos, dtype=float)[None, :]
        kernel = np.exp(-0.5 * (d / self.spread_m) ** 2)
        out = np.zeros(self.n_taxels)
        for rows, a, b in spans:  # links own disjoint taxels: = out[rows] += (0 + x = x)
            out[rows] = kernel[rows, a:b] @ f_all[a:b]
        return out

    def sample(self, link_contacts: Mapping[str, Sequence[tuple[float, float]]]) -> np.ndarray:
        """One reading per taxel in Pa (raw: offset + drift + signal + noise, quantised)."""
        step = self._drift_step
        self._drift += self.rng.normal(0.0, step, self.n_taxels)
        self._common += float(self.rng.normal(0.0, step))
        forces = self._contact_forces(link_contacts)
        p = self.offset_pa + self._drift + self._common
        if forces is not None:  # (no contact: + 0.0 changes no reading, skipped)
            p = p + forces / self.newton_per_pa
        p = p + self.rng.normal(0.0, self.noise_pa, self.n_taxels)
        if self.quantization_pa > 0:
            p = (p / self.quantization_pa).round() * self.quantization_pa
        return np.minimum(np.maximum(p, RANGE_PA[0]), RANGE_PA[1])  # = np.clip, less overhead
