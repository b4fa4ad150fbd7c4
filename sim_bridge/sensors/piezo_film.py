"""Piezofilm contact-pad sensor model (thesis §2.2, Fig. 2.1, Fig. 2.2, §2.6).

Physics. A PVDF film (MSI DT1-028K/L) produces a charge proportional to the normal strain of the
fingerpad, i.e. to the pad normal force. Terminated by a load resistor R (10 MΩ, §2.2) the film
capacitance C discharges through R, so the voltage is a first-order HIGH-PASS of the force:

    tau * dv/dt + v = -S * tau * dF/dt,        tau = R * C

There is no static response (§2.2). With C ≈ 1.4 nF (MSI data sheet value for the DT1-028K;
not given in the thesis) tau ≈ 14 ms, i.e. a 11 Hz corner: a step applied faster than ~10 ms
(the thesis' "fall time under 10 ms" characterisation) gives a peak of ≈ S * ΔF, S = 1.38 V/N;
a ramp slower than tau gives only v ≈ S * tau * dF/dt, which is why slow, soft contacts are
missed (§2.6). Sign (Fig. 2.2): loading gives a negative voltage, unloading a positive peak.
Sensor noise: white, 0.015 N RMS equivalent (§2.2), i.e. 0.015 * S V RMS at the output.

The discretisation is the exact response of the RC high-pass to a force that changes stepwise
just before each sample instant: v[k] = a * v[k-1] - S * (F[k] - F[k-1]), a = exp(-dt/tau),
so an instantaneous step ΔF reads exactly -S * ΔF at the next sample (the 1.38 V/N figure).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from grasp_nodes.core.first_order_filter import first_order_iir_columns

# §2.2: 10 MΩ load resistor; capacitance of the DT1-028K from the MSI data sheet (assumption).
LOAD_RESISTANCE_OHM = 10e6
FILM_CAPACITANCE_F = 1.38e-9


class PiezoFilmModel:
    """Voltage of each piezofilm pad, sampled at `rate_hz`, given each pad's normal force."""

    def __init__(
        self,
        pad_names: Sequence[str],
        rate_hz: float = 1000.0,
        sensitivity_v_per_n: float = 1.38,
        noise_n_rms: float = 0.015,
        tau_s: float = LOAD_RESISTANCE_OHM * FILM_CAPACITANCE_F,
        saturation_v: float = 10.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        if rate_hz <= 0 or tau_s <= 0 or sensitivity_v_per_n <= 0 or noise_n_rms < 0:
            raise ValueError("piezo model: rate, tau and sensitivity must be > 0, noise >= 0")
        self.pad_names = tuple(pad_names)
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz
        self.sensitivity_v_per_n = float(sensitivity_v_per_n)
        self.noise_v_rms = float(noise_n_rms) * self.sensitivity_v_per_n
        self.tau_s = float(tau_s)
        self.saturation_v = float(saturation_v)  # amplifier rail (assumption, not in thesis)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._a = float(np.exp(-self.period / self.tau_s))
        n = len(self.pad_names)
        self._last_force = np.zeros(n)
        self._v = np.zeros(n)  # noise-free film voltage (filter state)

    @property
    def n_pads(self) -> int:
        return len(self.pad_names)

    def reset(self) -> None:
        self._last_force[:] = 0.0
        self._v[:] = 0.0

    def sample(self, normal_force_n: np.ndarray) -> np.ndarray:
        """One sample (V per pad) given the pads' current normal force (N, >= 0)."""
        force = np.asarray(normal_force_n, dtype=float).reshape(self.n_pads)
        return self.sample_batch(force[np.newaxis, :])[0]

    def sample_batch(self, forces: np.ndarray) -> np.ndarray:
        """Samples [n_samples, n_pads] in V for consecutive forces [n_samples, n_pads] in N."""
        forces = np.asarray(forces, dtype=float)
        if forces.ndim != 2 or forces.shape[1] != self.n_pads:
            raise ValueError(f"forces must be [n_samples, {self.n_pads}], got {forces.shape}")
        if not np.isfinite(forces).all():  # (nan_to_num costs ~10 us a call: only if needed)
            forces = np.nan_to_num(forces, nan=0.0)
        forces = np.maximum(forces, 0.0)  # pads only push
        # per pad in scalar floats, the operations of the array form (issue #17: a 10 x 8
        # batch was ~15 array calls): step = F[k] - F[k-1] (F[-1]: the last batch's last
        # force), drive = -S step, then v[k] = a v[k-1] + drive[k] as first_order_iir(1, -a)
        # from z = a v[-1]; the state kept is z / a, as before
        a, gain = self._a, -self.sensitivity_v_per_n
        drives = []
        for col, prev in zip(forces.T.tolist(), self._last_force.tolist(), strict=True):
            drive = []
            for f in col:
                drive.append(gain * (f - prev))
                prev = f
            drives.append(drive)
        clean_cols, z_end = first_order_iir_columns(1.0, -a, drives,
                                                    [a * v for v in self._v.tolist()])
        v_end = [z / a for z in z_end]
        clean = (np.ascontiguousarray(np.array(clean_cols, dtype=float).T) if clean_cols
                 else np.zeros(forces.shape))
        self._v = np.array(v_end, dtype=float)
        self._last_force = forces[-1].copy() if len(forces) else self._last_force
        noise = self.rng.normal(0.0, self.noise_v_rms, size=clean.shape)
        # = np.clip(., -sat, sat) (NaN propagates alike) without its wrapper's overhead
        return np.minimum(np.maximum(clean + noise, -self.saturation_v), self.saturation_v)
