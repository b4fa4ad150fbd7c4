"""Simulated flexure-sensor units (ch. 3) of a hand: the per-joint sensor bank and the per-unit
rig calibrations stored in config/flexure_calibration.yaml (the sensor's config is part of the
hand description: `grasp_nodes.core.hand_description.parse_flexure_sensor`).

Each sensed joint is its own manufactured unit (its seed fixes the manufacturing variation,
§3.2.2 / §3.3.3); its calibration is fitted on a simulated rig run of that same unit and stored
under ``flexure_calibration.units.<hand>.<joint>``. Reading those calibrations is a core concern
(`grasp_nodes.core.flexure_calibration.unit_calibrations`), so that nodes need no simulator.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.flexure_calibration import unit_calibrations
from grasp_nodes.core.flexure_calibration_tool import (
    generate_calibration_run,
    report_dict,
    run_calibration,
    write_calibration_yaml,
)
from grasp_nodes.core.flexure_kinematics import (
    constant_rate_pose,
    euler_xyz_to_matrix,
    matrix_to_rotvec,
)
from grasp_nodes.core.hand_port import HandInfo
from sim_bridge.sensors import flexure_optics as fo
from sim_bridge.sensors.flexure_optics import create_flexure_model, quantise

if TYPE_CHECKING:
    from sim_bridge.hands.base import SimHand

FLEXURE_CALIBRATION_PATH = CONFIG_DIR / "flexure_calibration.yaml"
CALIBRATION_SAMPLES = 2000  # per run, as `grasp calibrate-flexure --simulate 2000`
_FIRST_BLOCK, _MAX_BLOCK = 8, 256  # samples of noise drawn ahead (`_draw_noise`)


def build_flexure_unit(sensor_type: str, unit_seed: int, rate_hz: float = 1000.0):
    """The simulated unit of a joint: built from ``default_rng(unit_seed)`` exactly as
    ``grasp calibrate-flexure --simulate N --seed unit_seed`` builds it."""
    return create_flexure_model(sensor_type, rng=np.random.default_rng(unit_seed),
                                rate_hz=rate_hz)


class FlexureSensorBank:
    """The optical flexure sensors of ch. 3 on named joints: joint angles -> one row of volts.

    Channels "<joint>/<k>", k = 0..C-1 in the channel order of `sim_bridge.sensors.flexure_optics`
    (4 phototransistor, §3.2; 8 fibre, §3.3). Each joint has its own unit (``unit_seeds``);
    the noise of all units comes from ``noise_rng`` (the hand's rng: one stream per scene seed).
    """

    def __init__(self, sensor_type: str, unit_seeds: dict[str, int], rate_hz: float,
                 noise_rng: np.random.Generator) -> None:
        self.sensor_type = sensor_type
        self.joints = tuple(unit_seeds)
        self.units = [build_flexure_unit(sensor_type, s, rate_hz) for s in unit_seeds.values()]
        for unit, rng in zip(self.units, noise_rng.spawn(len(self.units)), strict=True):
            unit.rng = rng  # the unit is built; from now on only its noise draws from it
        if any(u.params != self.units[0].params for u in self.units):
            raise ConfigError("a flexure sensor bank's units share one nominal design")
        self._geometry: dict[str, np.ndarray] | None = None
        self._fibre_constants: dict | None = None
        self._fibre_scalars: list | None = None
        n = self.units[0].n_channels if self.units else 0
        self.channels = tuple(f"{j}/{k}" for j in self.joints for k in range(n))
        self._noise = np.zeros((0, len(self.channels)))  # drawn ahead (`_draw_noise`)
        self._next = 0
        self._block = _FIRST_BLOCK

    def sample(self, theta_xyz: np.ndarray) -> np.ndarray:
        """Joint angles (n_joints, 3) [θx flexion, θy lateral, θz twist] rad -> volts row.

        Every unit in one pass (`_expected`; the fibre sensor's in scalar floats,
        `sample_uniform`); each unit's noise still comes from its own stream, drawn in unit
        order, and the ADC quantisation is elementwise, so this equals sampling the units one
        by one (`_OpticalFlexureModel._measure`)."""
        if not self.units:
            return np.zeros(0)
        t = np.asarray(theta_xyz, dtype=float).reshape(len(self.joints), 3)
        if self.sensor_type == "fibre":
            if not np.isfinite(t).all():
                raise ConfigError("flexure joint angles contain NaN or inf")
            return self.sample_uniform(t[:, 0].tolist(), t[:, 2].tolist())
        return self._measure(self._expected(t))

    def sample_uniform(self, flexion: list[float], twist: list[float]) -> np.ndarray:
        """`sample` of a fibre bank from each joint's flexion θx and twist θz (rad; θy is the
        stiff axis the fibre model drops): `_expected` in scalar floats
        (`flexure_optics.fibre_ir_uniform`), then the same noise and ADC."""
        if self.sensor_type != "fibre":
            raise ConfigError(f"sample_uniform is the fibre sensor's, not {self.sensor_type}'s")
        finite = math.isfinite  # (map over a builtin: a fraction of a generator's cost)
        if not (all(map(finite, flexion)) and all(map(finite, twist))):
            raise ConfigError("flexure joint angles contain NaN or inf")
        c = self._constants()
        if self._fibre_scalars is None:
            self._fibre_scalars = fo.fibre_unit_scalars(c)
        ir = np.array(fo.fibre_ir_uniform(c, self._fibre_scalars, flexion, twist))
        v_max = c["v_max"]
        return self._measure(v_max * np.tanh(ir.reshape(len(self.units), -1)))

    def _measure(self, clean: np.ndarray) -> np.ndarray:
        """Each unit's noise from its own stream (in unit order), then the ADC, elementwise:
        = `_OpticalFlexureModel._measure` unit by unit."""
        if self._next == len(self._noise):
            self._draw_noise(clean.shape[1])
        k = self._next
        self._next = k + 1
        first = self.units[0]
        return quantise(clean.reshape(-1) + self._noise[k], first.params.adc_bits,
                        first.adc_vref)

    def _draw_noise(self, n_channels: int) -> None:
        """The noise of the next samples, drawn ahead: every unit's stream gives the same
        numbers for ``(k, C)`` at once as for k draws of ``(1, C)`` (only this bank draws from
        it once it is built), laid out as k rows of the units' noise in unit order, = the
        per-sample concatenation. Three generator calls and a concatenate less per sample
        (issue #17); blocks grow from `_FIRST_BLOCK` to `_MAX_BLOCK` samples."""
        k = self._block
        self._block = min(2 * k, _MAX_BLOCK)
        self._noise = np.concatenate(
            [u.rng.normal(0.0, u.params.noise_v, (k, n_channels)) for u in self.units], axis=1)
        self._next = 0

    def _constants(self) -> dict:
        """`flexure_optics.fibre_constants` of the units' stacked geometry (computed once)."""
        if self._fibre_constants is None:
            self._fibre_constants = fo.fibre_constants(self.units[0].params, self._stacked())
        return self._fibre_constants

    def _stacked(self) -> dict[str, np.ndarray]:
        """The units' drawn geometry, stacked once."""
        if self._geometry is None:
            keys = fo.FIBRE_GEOMETRY if self.sensor_type == "fibre" else fo.PT_GEOMETRY
            self._geometry = {k: np.stack([getattr(u, k) for u in self.units]) for k in keys}
        return self._geometry

    def _expected(self, t: np.ndarray) -> np.ndarray:
        """Noise-free volts (n_joints, channels) of every unit at its joint's angles."""
        params = self.units[0].params
        if self.sensor_type == "fibre":
            if not np.isfinite(t).all():
                raise ConfigError("flexure joint angles contain NaN or inf")
            # each simulated flexure is one lumped segment: a uniform rate along the joint
            # (`deformation_from_segments` of one segment: [θx, θz, θx, θz])
            return fo.fibre_expected_uniform(self._constants(), t[:, 0:1], t[:, 2:3])
        t = fo._finite(t, (3,), "theta_xyz")
        R, p = constant_rate_pose(matrix_to_rotvec(euler_xyz_to_matrix(t)),
                                  params.joint_length_m)
        return fo.pt_expected_from_pose(params, self._stacked(), R, p)


def simulated_unit_runs(sensor_type: str, unit_seed: int, n: int = CALIBRATION_SAMPLES,
                        loading: str = "pure_moment"):
    """(fit run, held-out run) of the simulated unit ``unit_seed`` on the rig's ``loading``,
    drawn as ``grasp calibrate-flexure --simulate n --seed unit_seed`` draws them."""
    rng = np.random.default_rng(unit_seed)
    model = create_flexure_model(sensor_type, rng=rng)
    return (generate_calibration_run(model, n, rng, loading),
            generate_calibration_run(model, n, rng, loading))


def calibrate_flexure_unit(sensor_type: str, unit_seed: int, n: int = CALIBRATION_SAMPLES):
    """Simulated rig calibration of one unit (ch. 3 sweeps), as the CLI with ``--seed``:
    fit run then a held-out run of the same unit. Returns (calibration, report)."""
    fit, held_out = simulated_unit_runs(sensor_type, unit_seed, n)
    result = run_calibration(fit, sensor_type, evaluation=held_out, verbose=False)
    return result.calibration, result.report


def write_flexure_unit_calibrations(hand: SimHand, path: Path | None = None,
                                    n: int = CALIBRATION_SAMPLES) -> dict[str, dict]:
    """Calibrate every flexure unit of ``hand`` and store them in the calibration YAML.

    Per unit: ``flexure_calibration.units.<hand>.<joint>`` (calibration + unit seed + error
    table). The per-type section (the fallback of `FlexureAngles` for joints without a unit
    calibration) is set to the unit of the hand's first sensed joint. Returns {joint: unit section}.
    """
    info = hand.info()
    cfg = getattr(hand, "flexure_config", None)
    if not info.flexure_joints or cfg is None:
        raise ConfigError(f"hand {hand.name} has no flexure sensors")
    path = Path(path) if path else FLEXURE_CALIBRATION_PATH
    doc = (yaml.safe_load(path.read_text()) or {}) if path.exists() else {}
    section = doc.setdefault("flexure_calibration", {})
    units = section.setdefault("units", {}).setdefault(hand.base_name, {})
    first = None
    for joint in info.flexure_joints:
        seed = cfg["unit_seeds"][joint]
        cal, report = calibrate_flexure_unit(cfg["type"], seed, n)
        entry = cal.to_dict()
        entry["unit_seed"] = seed
        entry["produced_by"] = (
            f"sim_bridge.sensors.flexure_units.write_flexure_unit_calibrations("
            f"{hand.base_name!r}): "
            f"= grasp calibrate-flexure --sensor {cfg['type']} --simulate {n} --seed {seed}")
        entry["evaluation"] = report_dict(report)
        units[joint] = entry
        first = first or (cal, entry["produced_by"], report)
    path.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    write_calibration_yaml(path, first[0], first[1], first[2])  # rebuilds the comment header
    return dict(units)


def load_flexure_unit_calibrations(info: HandInfo, path: Path | None = None) -> dict:
    """{joint: calibration} of a hand's units from ``flexure_calibration.units.<hand>``;
    ConfigError if any sensed joint lacks one."""
    path = Path(path) if path else FLEXURE_CALIBRATION_PATH
    units = unit_calibrations(path, info.name)
    missing = [j for j in info.flexure_joints if j not in units]
    if missing:
        raise ConfigError(f"{path}: hand {info.name} lacks unit calibrations of {missing}")
    return {j: units[j] for j in info.flexure_joints}
