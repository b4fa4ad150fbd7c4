"""Raw voltage models of the two optical flexure joint-angle sensors of thesis ch. 3.

Both models work in the joint frame of `grasp_nodes.core.flexure_kinematics` (z along the joint,
x flexion, y lateral, z twist) and return volts as the ADC reads them: a nonlinear optical path
(irradiance falling off with distance and angle), a saturating phototransistor circuit, ambient
light, Gaussian noise, ADC quantisation, and per-unit manufacturing variation drawn from an rng
at construction (so two units built with different seeds calibrate to different coefficients).

* `PhototransistorFlexureModel` (§3.2): one IR LED on the distal face shines across the joint
  onto two pairs of tilted phototransistors on the proximal face (Fig. 3.1); each
  photodarlington pulls its output down from Vcc over a 220 Ω pull-up, ~1 V of swing (§3.2.1).
  Input: (θx, θy, θz) Euler angles of the distal end (pure-moment pose), or any distal pose.
* `FibreFlexureModel` (§3.3.2): at each of the four corners of the joint an embedded optical
  fibre shines onto a pair of phototransistors (Fig. 3.8) — two pairs at the proximal end (v1..v4)
  and two at the distal end (v5..v8), eq. 3.3. A local bend at that end tilts the fibre tip and
  moves its light spot across the pair. Input: the end rotation rates of eq. 3.1-3.2
  (`flexure_kinematics` deformation ``[kx_p, kz_p, kx_d, kz_d]``).

Physical constants are the thesis' where it gives them (cavity 16x6x17 mm, 220 Ω / 512 Ω / 222 Ω
resistors, 3.3 V supply, 10-bit ADC, 500 µm fibre); the rest (LED/PT angular patterns, cavity
depth, spacings, variation spreads) are stated assumptions of a plausible part, not fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.flexure_kinematics import (
    constant_rate_pose,
    deformation_from_euler,
    deformation_from_segments,
    euler_xyz_to_matrix,
    matrix_to_rotvec,
)

DEG = np.pi / 180.0


def quantise(v: np.ndarray, bits: int | None, vref: float) -> np.ndarray:
    if not bits:
        return v
    lsb = vref / (2**bits)
    # = np.clip(., 0, 2**bits - 1) (NaN propagates alike) without its wrapper's overhead
    return np.minimum(np.maximum((v / lsb).round(), 0.0), 2**bits - 1) * lsb


def _finite(x: np.ndarray, shape_tail: tuple[int, ...], what: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape[-len(shape_tail) :] != shape_tail:
        raise ConfigError(f"{what} must end in shape {shape_tail}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ConfigError(f"{what} contains NaN or inf")
    return a


# ------------------------------------------------------------------ §3.2 phototransistors
# One unit's drawn geometry (`PhototransistorFlexureModel._build_unit`). The model functions
# below take these arrays with a leading axis: 1 (one unit, any number of poses) or one row per
# pose (a bank of units, one pose each: the sensor bank of a hand, sampled in one pass).
PT_GEOMETRY = ("led_pos", "led_dir", "pt_pos", "pt_normal", "pt_gain", "ambient")


def _pt_irradiance(pp, g: dict[str, np.ndarray], R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Relative irradiance (n, 4) at the PTs for distal poses R (n,3,3), p (n,3)."""
    led = p + (R @ g["led_pos"][..., np.newaxis])[..., 0]  # (n, 3)
    axis = (R @ g["led_dir"][..., np.newaxis])[..., 0]  # (n, 3)
    d = g["pt_pos"] - led[:, None, :]  # LED -> PT, (n, 4, 3)
    r2 = np.sum(d * d, axis=-1)
    u = d / np.sqrt(r2)[..., None]
    cos_led = np.einsum("nkc,nc->nk", u, axis)
    cos_pt = -np.sum(u * g["pt_normal"], axis=-1)
    # = np.clip(., 0, None), which is np.maximum(., 0) behind a wrapper (numpy's _clip)
    pattern = np.maximum(cos_led, 0.0) ** pp.led_lambert_m
    accept = np.maximum(cos_pt, 0.0) ** pp.pt_cos_n
    return pattern * accept / r2


def pt_expected_from_pose(pp, g: dict[str, np.ndarray], R: np.ndarray,
                          p: np.ndarray) -> np.ndarray:
    """Noise-free, unquantised voltages (n, 4) of units ``g`` (see PT_GEOMETRY) at poses."""
    irr_ref = 1.0 / pp.joint_length_m**2  # I*R normalisation: facing the LED at rest
    drop = pp.drop_at_rest_v * g["pt_gain"] * _pt_irradiance(pp, g, R, p) / irr_ref
    drop = drop + g["ambient"]
    head = pp.vcc - pp.v_ce_sat
    return pp.vcc - head * (1.0 - np.exp(-drop / head))  # photodarlington saturates


@dataclass
class PhototransistorParams:
    """Nominal design of the §3.2 sensor (SI units)."""

    joint_length_m: float = 0.017  # §3.2.1: flexure cavity 16 mm x 6 mm x 17 mm
    # LED beside the 6 mm thick flexure (half thickness + 2 mm) on the inner side of the bend,
    # so flexion brings it towards the PTs; geometry below chosen (as the thesis' designers did
    # by iteration, §3.3.2) so that each channel is monotonic over `working_range_deg`
    led_offset_y_m: float = -0.005
    led_lambert_m: float = 1.0  # VLMD3100: ±60° half-intensity angle -> cos^1 pattern
    pt_cos_n: float = 3.0  # assumed phototransistor angular response cos^3 (±37° half angle)
    pair_offset_x_m: float = 0.003  # the two pairs, either side across the 16 mm width
    pt_offset_y_m: float = 0.0025  # within a pair, PTs ±2.5 mm along y about the LED line
    pt_tilt_rad: float = 45.0 * DEG  # the "different angles" of the two PTs of a pair (§3.2.1)
    pair_tilt_rad: float = 20.0 * DEG  # pairs face slightly outwards across the width
    vcc: float = 5.0  # Arduino Micro supply/ADC reference (§3.2.2)
    r_pullup_ohm: float = 220.0  # §3.2.1
    v_ce_sat: float = 0.9  # photodarlington saturation voltage
    drop_at_rest_v: float = 1.2  # I*R of a PT facing the LED at rest: "~1 V response" (§3.2.1)
    ambient_v: float = 0.03  # filtered room IR (I*R equivalent), per unit
    noise_v: float = 0.004  # rms electrical noise
    adc_bits: int | None = 10  # §3.2.2: 10-bit Arduino
    # per-unit manufacturing spread (1 sigma)
    led_gain_sd: float = 0.15
    pt_gain_sd: float = 0.10
    pt_angle_sd_rad: float = 2.0 * DEG
    pos_sd_m: float = 0.0002
    ambient_sd_v: float = 0.01


class _OpticalFlexureModel:
    """What both optical sensor models share: a unit drawn once from its rng (manufacturing
    variation), a sample rate, and the joint it spans."""

    PARAMS: ClassVar[type] = object

    def __init__(self, params=None, rng: np.random.Generator | None = None,
                 rate_hz: float = 1000.0) -> None:
        self.params = params or self.PARAMS()
        self.rate_hz = float(rate_hz)
        self.rng = rng if rng is not None else np.random.default_rng()
        self._build_unit()

    @property
    def joint_length_m(self) -> float:
        return self.params.joint_length_m

    @property
    def adc_vref(self) -> float:
        """The ADC's reference voltage (full scale of the quantisation)."""
        raise NotImplementedError

    def _build_unit(self) -> None:
        raise NotImplementedError

    def _measure(self, v: np.ndarray) -> np.ndarray:
        """Noise (from this unit's stream) and ADC quantisation of noise-free volts ``v``."""
        v = v + self.rng.normal(0.0, self.params.noise_v, v.shape)
        return quantise(v, self.params.adc_bits, self.adc_vref)


class PhototransistorFlexureModel(_OpticalFlexureModel):
    """§3.2 sensor: (θx, θy, θz) -> 4 voltages [pair A: v1, v2, pair B: v3, v4]."""

    PARAMS: ClassVar[type] = PhototransistorParams

    sensor_type = "phototransistor"
    n_channels = 4
    # Working range (deg) over which every channel is monotonic in flexion and twist; it covers
    # Table 3.1 (flexion [-4, 61], twist = thesis θy [-11, 15], lateral = thesis θz [-2, 10]).
    working_range_deg: ClassVar[dict[str, tuple[float, float]]] = {
        "flexion": (-5.0, 65.0),
        "lateral": (-10.0, 10.0),
        "twist": (-15.0, 15.0),
    }

    def _build_unit(self) -> None:
        pp, r = self.params, self.rng
        self.led_pos = np.array([0.0, pp.led_offset_y_m, 0.0]) + r.normal(0, pp.pos_sd_m, 3)
        self.led_pos[2] = 0.0  # on the distal end face
        tilt = r.normal(0, pp.pt_angle_sd_rad, 2)
        self.led_dir = np.array([np.sin(tilt[0]), np.sin(tilt[1]), -1.0])
        self.led_dir /= np.linalg.norm(self.led_dir)
        pos, nrm = [], []
        for sx in (-1.0, 1.0):  # pair A at -x, pair B at +x
            for sy in (1.0, -1.0):  # PT 1 at +y tilted to -y, PT 2 at -y tilted to +y
                y = pp.led_offset_y_m + sy * pp.pt_offset_y_m
                p = np.array([sx * pp.pair_offset_x_m, y, 0.0])
                ax = -sy * pp.pt_tilt_rad + r.normal(0, pp.pt_angle_sd_rad)
                ay = sx * pp.pair_tilt_rad + r.normal(0, pp.pt_angle_sd_rad)
                n = np.array([np.sin(ay) * np.cos(ax), np.sin(ax), np.cos(ax) * np.cos(ay)])
                pos.append(p + r.normal(0, pp.pos_sd_m, 3) * np.array([1, 1, 0]))
                nrm.append(n / np.linalg.norm(n))
        self.pt_pos = np.array(pos)
        self.pt_normal = np.array(nrm)
        gain = (1 + r.normal(0, pp.led_gain_sd)) * (1 + r.normal(0, pp.pt_gain_sd, 4))
        self.pt_gain = np.clip(gain, 0.3, None)
        self.ambient = np.clip(pp.ambient_v + r.normal(0, pp.ambient_sd_v, 4), 0.0, None)

    def geometry(self) -> dict[str, np.ndarray]:
        """This unit's drawn geometry with a leading axis of 1 (`pt_expected_from_pose`)."""
        return {k: getattr(self, k)[np.newaxis] for k in PT_GEOMETRY}

    def _irradiance(self, R: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Relative irradiance (n, 4) at the PTs for distal poses R (n,3,3), p (n,3)."""
        return _pt_irradiance(self.params, self.geometry(), R, p)

    def expected_from_pose(self, R: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Noise-free, unquantised voltages (n, 4) for distal poses."""
        return pt_expected_from_pose(self.params, self.geometry(), R, p)

    def expected_batch(self, theta_xyz: np.ndarray) -> np.ndarray:
        """Noise-free voltages (n, 4) for Euler angles (n, 3) of a pure-moment pose."""
        t = _finite(theta_xyz, (3,), "theta_xyz").reshape(-1, 3)
        R, p = constant_rate_pose(matrix_to_rotvec(euler_xyz_to_matrix(t)), self.joint_length_m)
        return self.expected_from_pose(R, p)

    def sensitivity(self, theta_xyz: np.ndarray, step_rad: float = 1e-4) -> np.ndarray:
        """d(volts)/d(θx, θy, θz) (4, 3) [V/rad] of the noise-free unit at one pose (central
        differences). Its lateral and twist columns are nearly parallel: both modes mostly
        move the one LED along x, across the x-separated pairs (twist swings the LED, 5 mm off
        the axis in y, along x; lateral shifts the distal face along x, and tilts the broad
        cos¹ beam), so over its noise a first-order fit cannot tell them apart from the optics
        alone (measured: test_flexure_optics, docs/status.md)."""
        t = _finite(theta_xyz, (3,), "theta_xyz").reshape(3)
        dt = np.eye(3) * step_rad
        v = self.expected_batch(np.vstack([t + dt, t - dt]))
        return (v[:3] - v[3:]).T / (2.0 * step_rad)

    @property
    def adc_vref(self) -> float:
        return self.params.vcc

    def sample_batch(self, theta_xyz: np.ndarray) -> np.ndarray:
        """Measured voltages (n, 4) (noise + ADC) for Euler angles (n, 3)."""
        return self._measure(self.expected_batch(theta_xyz))

    def sample(self, theta_xyz: np.ndarray) -> np.ndarray:
        """Measured voltages (4,) for one (θx, θy, θz) in rad."""
        return self.sample_batch(np.asarray(theta_xyz, dtype=float)[None])[0]

    def sample_pose_batch(self, R: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Measured voltages (n, 4) for arbitrary distal poses (e.g. a simulated chain)."""
        R = _finite(R, (3, 3), "R").reshape(-1, 3, 3)
        p = _finite(p, (3,), "p").reshape(-1, 3)
        return self._measure(self.expected_from_pose(R, p))


# ------------------------------------------------------------------ §3.3 optical fibres
# One unit's drawn geometry (`FibreFlexureModel._build_unit`); leading axis as PT_GEOMETRY's.
FIBRE_GEOMETRY = ("corner_x", "embed", "depth", "tip_offset", "gain", "ambient", "sigma")


def fibre_constants(fp, g: dict[str, np.ndarray]) -> dict[str, np.ndarray | float]:
    """The terms of `fibre_expected` that depend on the design ``fp`` and the units' geometry
    ``g`` only (a sensor bank computes them once, not per sample)."""
    sig = np.repeat(g["sigma"], 2, axis=-1)
    ref_sigma = fp.fibre_radius_m + fp.cavity_depth_m * np.tan(np.arcsin(fp.fibre_na)) / 2
    return {
        "joint_length": fp.joint_length_m, "embed": g["embed"], "half_embed": 0.5 * g["embed"],
        "corner_x": g["corner_x"], "depth": g["depth"], "tip_offset": g["tip_offset"],
        "pts": np.tile([fp.pt_half_spacing_m, -fp.pt_half_spacing_m], 4),  # PT a +y, b -y
        "two_sigma_sq": 2 * sig**2,
        # Gaussian spot; its peak falls as the spot spreads (power conserved over sigma^2)
        "spread": (ref_sigma / sig) ** 2,
        "peak_gain": fp.peak_v * g["gain"], "ambient": g["ambient"], "v_max": fp.v_max,
        # the same per PT (each spot offset falls on the 2 PTs of its pair): (n, 8)
        **{f"{k}_pt": np.repeat(g[k] if k != "half_embed" else 0.5 * g["embed"], 2, axis=-1)
           for k in ("embed", "half_embed", "corner_x", "depth", "tip_offset")},
    }


def _spot_offset(c: dict, d: np.ndarray) -> np.ndarray:
    L = c["joint_length"]
    kx = d[:, [0, 0, 2, 2]] / L  # local flexion rate at that end, rad/m
    kz = d[:, [1, 1, 3, 3]] / L  # local twist rate
    # fibre tip slope in the pair's plane: bend over its embedded length + the shear of a
    # fibre at lateral offset x under twist (a point at (x, z) moves by τ z x in y)
    slope = kx * c["embed"] + kz * c["corner_x"]
    return c["depth"] * np.tan(slope) + c["half_embed"] * slope + c["tip_offset"]


def fibre_spot_offset(fp, g: dict[str, np.ndarray], d: np.ndarray) -> np.ndarray:
    """Light-spot displacement (n, 4) across each PT pair [m] (p1, p2, d1, d2)."""
    return _spot_offset(fibre_constants(fp, g), d)


def fibre_expected(fp, g: dict[str, np.ndarray], d: np.ndarray,
                   constants: dict | None = None) -> np.ndarray:
    """Noise-free, unquantised voltages (n, 8) of units ``g`` for deformations d (n, 4);
    ``constants``: `fibre_constants(fp, g)` if the caller keeps them."""
    c = constants if constants is not None else fibre_constants(fp, g)
    return _volts(c, np.repeat(_spot_offset(c, d), 2, axis=1))  # one column per PT


def fibre_expected_uniform(c: dict, flexion: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """`fibre_expected` of a uniform deformation d = [θx, θz, θx, θz] per unit (one lumped
    segment; ``flexion``, ``twist``: (n, 1) rad), on the per-PT constants of
    `fibre_constants` ``c``: the same operations per element, fewer array calls (a hand's
    sensor bank samples at 100 Hz-1 kHz)."""
    L = c["joint_length"]
    slope = (flexion / L) * c["embed_pt"] + (twist / L) * c["corner_x_pt"]
    u = c["depth_pt"] * np.tan(slope) + c["half_embed_pt"] * slope + c["tip_offset_pt"]
    return _volts(c, u)


def fibre_unit_scalars(c: dict) -> list[list[tuple[float, ...]]]:
    """The per-PT constants of `fibre_constants` ``c`` as plain floats, per unit and PT:
    (embed, corner_x, depth, half_embed, tip_offset, pt, two_sigma_sq, spread, peak_gain,
    ambient), for `fibre_ir_uniform`."""
    keys = ("embed_pt", "corner_x_pt", "depth_pt", "half_embed_pt", "tip_offset_pt")
    n = np.shape(c["embed_pt"])[0]
    cols = [np.broadcast_to(c[k], (n, 8)).tolist() for k in keys]
    cols.append(np.broadcast_to(c["pts"], (n, 8)).tolist())
    cols += [np.broadcast_to(c[k], (n, 8)).tolist()
             for k in ("two_sigma_sq", "spread", "peak_gain", "ambient")]
    return [list(zip(*(col[i] for col in cols), strict=True)) for i in range(n)]


def fibre_ir_uniform(c: dict, units: list[list[tuple[float, ...]]], flexion, twist
                     ) -> list[float]:
    """``ir / v_max`` of `_volts` for a uniform deformation (see `fibre_expected_uniform`),
    one unit per (flexion, twist) pair, flattened unit by unit: the same IEEE operations per
    element in scalar floats (math.tan/exp equal numpy's on this machine's libm; the tanh
    stays numpy's, in the caller). 24 elements: scalar floats cost a fraction of the ~20
    array calls of the vector form (issue #17)."""
    L, v_max = c["joint_length"], c["v_max"]
    tan, exp = math.tan, math.exp
    out: list[float] = []
    for pts, fl, tw in zip(units, flexion, twist, strict=True):
        a, b = fl / L, tw / L
        for embed, corner, depth, half_embed, tip, pt, tss, spread, gain, ambient in pts:
            slope = a * embed + b * corner
            x = depth * tan(slope) + half_embed * slope + tip - pt
            out.append((gain * (exp(-(x * x) / tss) * spread) + ambient) / v_max)
    return out


def _volts(c: dict, u: np.ndarray) -> np.ndarray:
    """Voltages (n, 8) of spot offsets ``u`` (n, 8: each PT's pair offset)."""
    irr = np.exp(-((u - c["pts"]) ** 2) / c["two_sigma_sq"]) * c["spread"]
    ir = c["peak_gain"] * irr + c["ambient"]
    return c["v_max"] * np.tanh(ir / c["v_max"])  # output saturates below the supply


@dataclass
class FibreParams:
    """Nominal design of the §3.3 sensor (SI units)."""

    joint_length_m: float = 0.017  # assumed same cavity as §3.2 (i-HY joint size not given)
    corner_offset_x_m: float = 0.006  # fibres at the corners of the 16 mm wide joint
    fibre_embed_m: float = 0.003  # bent fibre length that follows the local bend
    cavity_depth_m: float = 0.0010  # fibre tip to PT plane (the critical depth, §3.3.2)
    fibre_radius_m: float = 0.00025  # 500 µm fibre (§3.3.2)
    fibre_na: float = 0.5  # assumed numerical aperture of the plastic fibre
    pt_half_spacing_m: float = 0.0008  # the two PTs of a pair at ±0.8 mm
    v_supply: float = 3.3  # §3.3.2: 3.3 V supply
    r_pulldown_ohm: float = 512.0  # §3.3.2
    v_max: float = 3.0  # output saturation (supply minus PT saturation)
    peak_v: float = 1.5  # I*R with the spot centred on a PT
    ambient_v: float = 0.002  # encapsulated, IR-dyed rubber (§3.3.2): almost none
    noise_v: float = 0.003
    adc_bits: int | None = 10  # assumed same 10-bit acquisition as §3.2.2
    # per-unit manufacturing spread (1 sigma)
    led_gain_sd: float = 0.15  # one LED per end
    fibre_gain_sd: float = 0.10
    pt_gain_sd: float = 0.10
    tip_offset_sd_m: float = 0.00005
    geometry_sd: float = 0.08  # relative spread of embed length and cavity depth


class FibreFlexureModel(_OpticalFlexureModel):
    """§3.3 sensor: end rotation rates [kx_p, kz_p, kx_d, kz_d] -> 8 voltages.

    Channels: v1, v2 (proximal pair 1, -x corner), v3, v4 (proximal pair 2, +x corner), then
    v5..v8 the same at the distal end, so eq. 3.3 is α_p1 = (v1-v2)/(v1+v2) etc.
    """

    PARAMS: ClassVar[type] = FibreParams

    sensor_type = "fibre"
    n_channels = 8
    # Working range (deg, each alone) over which every channel is monotonic; covers Table 3.2
    # (flexion [-24.7, 14.7], twist = thesis θy [-17.4, 21.8]) with margin.
    working_range_deg: ClassVar[dict[str, tuple[float, float]]] = {
        "flexion": (-30.0, 30.0),
        "twist": (-25.0, 25.0),
    }

    def _build_unit(self) -> None:
        fp, r = self.params, self.rng
        self.corner_x = np.array([-1.0, 1.0, -1.0, 1.0]) * fp.corner_offset_x_m
        self.embed = fp.fibre_embed_m * (1 + r.normal(0, fp.geometry_sd, 4))
        self.depth = fp.cavity_depth_m * (1 + r.normal(0, fp.geometry_sd, 4))
        self.tip_offset = r.normal(0, fp.tip_offset_sd_m, 4)
        led = 1 + r.normal(0, fp.led_gain_sd, 2)  # proximal LED, distal LED
        fibre = 1 + r.normal(0, fp.fibre_gain_sd, 4)
        pt = 1 + r.normal(0, fp.pt_gain_sd, 8)
        self.gain = np.clip(np.repeat(np.repeat(led, 2) * fibre, 2) * pt, 0.3, None)
        self.ambient = np.clip(fp.ambient_v + r.normal(0, fp.ambient_v, 8), 0.0, None)
        # spot radius at the PT plane: fibre core plus the NA cone (Gaussian sigma)
        self.sigma = fp.fibre_radius_m + self.depth * np.tan(np.arcsin(fp.fibre_na)) / 2.0

    def geometry(self) -> dict[str, np.ndarray]:
        """This unit's drawn geometry with a leading axis of 1 (`fibre_expected`)."""
        return {k: getattr(self, k)[np.newaxis] for k in FIBRE_GEOMETRY}

    def spot_offset(self, deformation: np.ndarray) -> np.ndarray:
        """Light-spot displacement (n, 4) across each PT pair [m] (p1, p2, d1, d2)."""
        d = np.asarray(deformation, dtype=float).reshape(-1, 4)
        return fibre_spot_offset(self.params, self.geometry(), d)

    def expected_batch(self, deformation: np.ndarray) -> np.ndarray:
        """Noise-free, unquantised voltages (n, 8)."""
        d = _finite(deformation, (4,), "deformation").reshape(-1, 4)
        return fibre_expected(self.params, self.geometry(), d)

    @property
    def adc_vref(self) -> float:
        return self.params.v_supply

    def sample_batch(self, deformation: np.ndarray) -> np.ndarray:
        """Measured voltages (n, 8) (noise + ADC) for deformations (n, 4)."""
        return self._measure(self.expected_batch(deformation))

    def sample(self, deformation: np.ndarray) -> np.ndarray:
        """Measured voltages (8,) for one deformation [kx_p, kz_p, kx_d, kz_d] (rad)."""
        return self.sample_batch(np.asarray(deformation, dtype=float)[None])[0]

    @staticmethod
    def deformation_from_euler(theta_xyz: np.ndarray) -> np.ndarray:
        """Lumped (θx, θy, θz) -> uniform deformation (θy dropped: the stiff axis)."""
        return deformation_from_euler(theta_xyz)

    @staticmethod
    def deformation_from_segments(segment_angles: np.ndarray) -> np.ndarray:
        """Per-segment angles of a simulated revolute chain -> end rates (see kinematics)."""
        return deformation_from_segments(segment_angles)


def create_flexure_model(
    sensor_type: str, rng: np.random.Generator | None = None, rate_hz: float = 1000.0
) -> PhototransistorFlexureModel | FibreFlexureModel:
    """Model by ``HandInfo.flexure_sensor_type`` name."""
    if sensor_type == "phototransistor":
        return PhototransistorFlexureModel(rng=rng, rate_hz=rate_hz)
    if sensor_type == "fibre":
        return FibreFlexureModel(rng=rng, rate_hz=rate_hz)
    raise ConfigError(f"unknown flexure sensor type {sensor_type!r}")
