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

import math
from collections.abc import Mapping, Sequence

import numpy as np

from grasp_nodes.core.tactile_contact import MPL115A2_RANGE_PA

ATMOSPHERE_PA = 101_325.0
RANGE_PA = MPL115A2_RANGE_PA  # MPL115A2 (§5.3)
RESOLUTION_PA = 150.0  # MPL115A2 resolution, 0.15 kPa (§5.3)
SENSITIVITY_N = 0.01  # §5.3: "excellent sensitivity (<0.01 N)"
_FIRST_BLOCK, _MAX_BLOCK = 8, 256  # samples of noise drawn ahead (`_draw_block`)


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
        draw_ahead: bool = False,
    ) -> None:
        """``draw_ahead``: ``rng`` is this model's own (nothing else draws from it), so the
        noise of coming samples may be drawn in blocks (`_draw_block`); otherwise each sample
        draws its own, when it is taken."""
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
        # else as an index array, and their positions
        self._link_rows: dict[str, slice | np.ndarray] = {
            link: (slice(int(idx[0]), int(idx[-1]) + 1)
                   if np.array_equal(idx, np.arange(idx[0], idx[-1] + 1)) else idx)
            for link, idx in self._by_link.items()}
        self._taxel_x = {link: self.positions_m[rows].tolist()
                         for link, rows in self._link_rows.items()}  # per link, plain floats
        self._drift_step = float(np.sqrt(self.period) * self.drift_pa_per_sqrt_s)
        # the random part of the coming samples, drawn ahead in blocks (`_draw_block`)
        self._base = self._noise = self._quiet = np.zeros((0, len(self.taxel_names)))
        self._next = 0
        self._block = _FIRST_BLOCK if draw_ahead else 1
        self._walk = (np.zeros(len(self.taxel_names)), 0.0)  # both walks after the last draw

    @property
    def n_taxels(self) -> int:
        return len(self.taxel_names)

    def true_forces(self, link_contacts: Mapping[str, Sequence[tuple[float, float]]]) -> np.ndarray:
        """Noise-free normal force (N) each taxel transmits from the given contacts.

        Taxel i on link L: sum over L's contacts j of exp(-d_ij^2 / (2 spread^2)) * max(F_j, 0)
        (`_contact_forces`)."""
        out = self._contact_forces(link_contacts)
        return np.zeros(self.n_taxels) if out is None else out

    def _contact_forces(self, link_contacts) -> np.ndarray | None:
        """`true_forces`, None where no contact reaches a taxel (all zero).

        Per contacted link, the kernel of its own taxels and contacts in scalar floats (the
        operations of the array form ``exp(-0.5 * ((x - p) / spread) ** 2)``: ``** 2`` is
        numpy's square, ``math.exp`` gives numpy's exp on this machine), the force clamp as
        ``np.maximum(f, 0.0)`` does it (-0.0 and NaN kept), then the link's matrix-vector
        product through numpy (BLAS) as before; a single contact is the plain product, which
        is what BLAS returns for it (checked bit-equal). A link's 3-5 taxels and 1-3 contacts
        cost a fraction of the ~20 array calls of the whole-array kernel (100 Hz, issue #17)."""
        out = None
        spread, exp, cols = self.spread_m, math.exp, self._taxel_x
        for link, contacts in link_contacts.items():
            if len(contacts) == 0 or link not in self._link_rows:
                continue
            try:
                pairs = [(x, f) for x, f in contacts]
            except (TypeError, ValueError):  # not pairs: read as numbers, two by two
                pairs = np.asarray(contacts, dtype=float).reshape(-1, 2).tolist()
            rows = self._link_rows[link]
            taxel_x = cols[link]
            if out is None:
                out = np.zeros(self.n_taxels)
            if len(pairs) == 1:
                x0, f0 = pairs[0]
                f0 = float(f0)
                f0 = f0 if f0 >= 0.0 or f0 != f0 else 0.0
                x0 = float(x0)
                vals = []
                for x in taxel_x:
                    q = (x - x0) / spread
                    vals.append(exp(-0.5 * (q * q)) * f0)
                out[rows] = vals
                continue
            forces = []
            for _, f0 in pairs:
                f0 = float(f0)
                forces.append(f0 if f0 >= 0.0 or f0 != f0 else 0.0)
            kernel = []
            for x in taxel_x:
                row = []
                for x0, _ in pairs:
                    q = (x - float(x0)) / spread
                    row.append(exp(-0.5 * (q * q)))
                kernel.append(row)
            out[rows] = np.array(kernel) @ np.array(forces)
        return out

    def _draw_block(self) -> None:
        """The random part of the next samples at once: per sample the same draws, in the
        same order and with the same operations, as one sample at a time (drift walk of every
        taxel, the common walk, then the white noise: ``normal(0, s, n)`` is
        ``0.0 + s * standard_normal(n)`` of the same stream; the walks are running sums, which
        ``cumsum`` adds in the same sequence), plus each sample's reading without contact.
        A sample then costs a few array calls instead of ~15 (100 Hz, issue #17). With
        ``draw_ahead`` blocks grow from `_FIRST_BLOCK` to `_MAX_BLOCK` samples (a short scene
        draws little ahead); without it a block is the one sample being taken."""
        n, k, step = self.n_taxels, self._block, self._drift_step
        if k > 1:
            self._block = min(2 * k, _MAX_BLOCK)
        z = self.rng.standard_normal((k, 2 * n + 1))
        drift = np.cumsum(np.vstack([self._walk[0][None, :], z[:, :n] * step + 0.0]), axis=0)[1:]
        common = np.cumsum(np.concatenate([[self._walk[1]], z[:, n] * step + 0.0]))[1:]
        self._walk = (drift[-1], float(common[-1]))
        self._base = (self.offset_pa + drift) + common[:, None]
        self._noise = z[:, n + 1:] * self.noise_pa + 0.0
        self._quiet = self._finish(self._base + self._noise)
        self._next = 0

    def _finish(self, p: np.ndarray) -> np.ndarray:
        """Quantisation and the sensor range of raw pressures (any shape)."""
        if self.quantization_pa > 0:
            p = (p / self.quantization_pa).round() * self.quantization_pa
        return np.minimum(np.maximum(p, RANGE_PA[0]), RANGE_PA[1])  # = np.clip, less overhead

    def sample(self, link_contacts: Mapping[str, Sequence[tuple[float, float]]]) -> np.ndarray:
        """One reading per taxel in Pa (raw: offset + drift + signal + noise, quantised)."""
        if self._next == len(self._base):
            self._draw_block()
        k = self._next
        self._next = k + 1
        forces = self._contact_forces(link_contacts)
        if forces is None:  # (no contact: + 0.0 changes no reading, skipped)
            return self._quiet[k]  # a row of its own: no later sample reads it
        return self._finish((self._base[k] + forces / self.newton_per_pa) + self._noise[k])
