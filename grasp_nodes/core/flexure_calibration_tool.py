"""Calibrate a flexure joint-angle sensor from a recorded run and write the YAML config (ch. 3).

Recording format (what a calibration rig — sensor + electromagnetic tracker, §3.2.2/§3.3.3 —
or `generate_calibration_run` produces), one row per time-aligned sample:

* ``.npz`` with arrays ``voltages`` (n, C) [V] (C = 4 phototransistor, 8 fibre, channel order of
  `sim_bridge.sensors.flexure_optics`), ``theta_xyz`` (n, 3) [rad] tracker orientation of the
  distal end in the proximal end frame as intrinsic X-Y-Z Euler angles (x flexion, y lateral,
  z twist), optional ``position_m`` (n, 3) [m] tracker translation, ``sensor_type`` (str),
  ``joint_length_m`` (scalar), optional ``phase`` (n,) str labels of the sweep segments.
* ``.csv``: first line ``# sensor_type=<type> joint_length_m=<L>``, then a header
  ``v1,...,vC,theta_x,theta_y,theta_z[,p_x,p_y,p_z]`` (rad, m) and one numeric row per sample.

The YAML (``config/flexure_calibration.yaml``) holds one section per sensor type under
``flexure_calibration:``; writing one type keeps the other's section.

CLI: ``grasp calibrate-flexure`` (`grasp_nodes.cli.calibrate_cli`, which also simulates a run
with the simulator's sensor model: the tools layer may, core may not).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.flexure_calibration import (
    THESIS_TABLE_3_1,
    THESIS_TABLE_3_2,
    CalibrationReport,
    FibreCalibration,
    PhototransistorCalibration,
    calibration_from_dict,
    calibration_report,
    new_calibration,
)
from grasp_nodes.core.flexure_kinematics import (
    constant_rate_pose,
    euler_xyz_to_matrix,
    integrate_joint,
    matrix_to_euler_xyz,
    matrix_to_rotvec,
)

SENSOR_TYPES = ("phototransistor", "fibre")
N_CHANNELS = {"phototransistor": 4, "fibre": 8}
TRUTH_STEPS = 400  # fine integration of the simulated joint's true rate field (ground truth)


@dataclass
class Recording:
    """A time-aligned calibration run (see module docstring)."""

    sensor_type: str
    voltages: np.ndarray
    theta_xyz: np.ndarray
    joint_length_m: float
    position_m: np.ndarray | None = None
    phase: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.sensor_type not in SENSOR_TYPES:
            raise ConfigError(f"unknown sensor_type {self.sensor_type!r}")
        self.voltages = np.asarray(self.voltages, dtype=float)
        self.theta_xyz = np.asarray(self.theta_xyz, dtype=float)
        n_ch = N_CHANNELS[self.sensor_type]
        n = self.voltages.shape[0] if self.voltages.ndim == 2 else -1
        if self.voltages.ndim != 2 or self.voltages.shape[1] != n_ch:
            raise ConfigError(f"voltages must be (n, {n_ch}), got {self.voltages.shape}")
        if self.theta_xyz.shape != (n, 3):
            raise ConfigError(f"theta_xyz must be ({n}, 3), got {self.theta_xyz.shape}")
        if self.position_m is not None:
            self.position_m = np.asarray(self.position_m, dtype=float)
            if self.position_m.shape != (n, 3):
                raise ConfigError(f"position_m must be ({n}, 3), got {self.position_m.shape}")
        if not (np.isfinite(self.joint_length_m) and self.joint_length_m > 0):
            raise ConfigError(f"joint_length_m must be > 0, got {self.joint_length_m}")

    def save(self, path: str | Path) -> None:
        path = Path(path)
        if path.suffix == ".npz":
            extra: dict[str, Any] = {}
            if self.position_m is not None:
                extra["position_m"] = self.position_m
            if self.phase is not None:
                extra["phase"] = np.asarray(self.phase, dtype=str)
            np.savez(
                path, sensor_type=self.sensor_type, voltages=self.voltages,
                theta_xyz=self.theta_xyz, joint_length_m=self.joint_length_m, **extra,
            )
        elif path.suffix == ".csv":
            n_ch = self.voltages.shape[1]
            cols = [f"v{k + 1}" for k in range(n_ch)] + ["theta_x", "theta_y", "theta_z"]
            data = [self.voltages, self.theta_xyz]
            if self.position_m is not None:
                cols += ["p_x", "p_y", "p_z"]
                data.append(self.position_m)
            buf = io.StringIO()
            buf.write(f"# sensor_type={self.sensor_type} joint_length_m={self.joint_length_m}\n")
            buf.write(",".join(cols) + "\n")
            np.savetxt(buf, np.hstack(data), delimiter=",", fmt="%.9g")
            path.write_text(buf.getvalue())
        else:
            raise ConfigError(f"recording must be .npz or .csv, got {path}")


def load_recording(path: str | Path, sensor_type: str | None = None) -> Recording:
    """Read a .npz or .csv recording; ``sensor_type`` overrides/supplies the stored one."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"recording {path} does not exist")
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                kind = sensor_type or (str(z["sensor_type"]) if "sensor_type" in z else None)
                return Recording(
                    sensor_type=str(kind),
                    voltages=z["voltages"],
                    theta_xyz=z["theta_xyz"],
                    joint_length_m=float(z["joint_length_m"]) if "joint_length_m" in z else 0.017,
                    position_m=z["position_m"] if "position_m" in z else None,
                    phase=z["phase"] if "phase" in z else None,
                )
        if path.suffix == ".csv":
            return _load_csv(path, sensor_type)
    except KeyError as exc:
        raise ConfigError(f"recording {path} lacks array {exc}") from None
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"recording {path} is malformed: {exc}") from None
    raise ConfigError(f"recording must be .npz or .csv, got {path}")


def _load_csv(path: Path, sensor_type: str | None) -> Recording:
    text = path.read_text().splitlines()
    meta: dict[str, str] = {}
    if text and text[0].startswith("#"):
        for tok in text[0][1:].split():
            if "=" in tok:
                k, v = tok.split("=", 1)
                meta[k] = v
        text = text[1:]
    rows = list(csv.reader(text))
    if not rows:
        raise ConfigError(f"recording {path} has no header")
    header = [h.strip() for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float).reshape(
        -1, len(header)
    )
    col = {h: i for i, h in enumerate(header)}
    vcols = sorted((h for h in header if h.startswith("v")), key=lambda h: int(h[1:]))
    missing = [h for h in ("theta_x", "theta_y", "theta_z") if h not in col]
    if missing or not vcols:
        raise ConfigError(f"recording {path}: header lacks {missing or 'voltage columns v1..'}")
    pos = None
    if all(h in col for h in ("p_x", "p_y", "p_z")):
        pos = data[:, [col["p_x"], col["p_y"], col["p_z"]]]
    return Recording(
        sensor_type=str(sensor_type or meta.get("sensor_type")),
        voltages=data[:, [col[h] for h in vcols]],
        theta_xyz=data[:, [col["theta_x"], col["theta_y"], col["theta_z"]]],
        joint_length_m=float(meta.get("joint_length_m", 0.017)),
        position_m=pos,
    )


# ----------------------------------------------------------------------- simulated rig runs
def _sweep(lo: float, hi: float, n: int) -> np.ndarray:
    """A slow back-and-forth sweep rest -> hi -> lo -> rest (degrees -> rad), like a string pull."""
    s = np.sin(np.linspace(0.0, 2.0 * np.pi, n, endpoint=False))
    return np.radians(np.where(s >= 0, s * hi, -s * lo))


def _phases(n: int, names: tuple[str, ...]) -> list[tuple[str, int]]:
    base = [n // len(names)] * len(names)
    base[-1] += n - sum(base)
    return list(zip(names, base, strict=True))


@dataclass(frozen=True)
class StringLoading:
    """The §3.2.2 rig: "The finger is loaded from the tip using a string" (Fig. 3.3).

    A string tied at one point of the fingertip pulls in a direction that varies from pull to
    pull; each pull ramps the tension up and back down. The flexure answers with the rotation
    K⁻¹ (r × F) of a linear-elastic beam (small strain; the pose is the constant-rate bend of
    that rotation vector, as the pure-moment sweeps). K is the beam stiffness of the §3.2.1
    cavity (16 mm wide along x, 6 mm thick along y, 17 mm long) in urethane (G = E/3, ν = 0.5):
    flexion E·w t³/12, lateral E·t w³/12 (7.1× stiffer), twist G·β w t³ with β(w/t = 2.67) =
    0.254 (≈ flexion: §3.3, Fig. 3.5, twist and flexion are the soft modes). E cancels: each
    pull's peak tension is drawn so its angles stay inside Table 3.1's box.

    The consequence that matters for the first-order fit: r × F ⊥ r, so with one tie point the
    three angles lie near a plane (twist tied to flexion and lateral), which is how string
    loading lets a linear fit separate lateral from twist where the optics alone cannot
    (`PhototransistorFlexureModel.sensitivity`).
    """

    width_m: float = 0.016  # §3.2.1 cavity 16 x 6 x 17 mm
    thickness_m: float = 0.006
    joint_length_m: float = 0.017
    # §3.2.3: "the flexure and distal link are roughly ten times longer than the flexure is
    # thick": the tip 60 mm from the proximal end of the flexure
    tip_m: float = 0.060
    # the tie point on the fingertip pad: half the link thickness (config/hands/sdm.yaml
    # link_thickness_m 12 mm) on the inner (-y) side, on the finger's centre line (one string)
    tie_y_m: float = -0.006
    tie_x_m: float = 0.0
    torsion_beta: float = 0.254  # St-Venant torsion constant of a 2.67:1 rectangle
    samples_per_pull: int = 50  # a slow pull, sampled like the 50 Hz tracker

    def stiffness(self) -> np.ndarray:
        """Rotational stiffness diag(kx, ky, kz) / E [m³] of the flexure."""
        w, t, L = self.width_m, self.thickness_m, self.joint_length_m
        return np.diag([w * t**3 / 12, t * w**3 / 12, self.torsion_beta * w * t**3 / 3]) / L

    def rotvecs(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, 3) rotation vectors of the flexure over successive pulls."""
        K = self.stiffness()
        # the moment about the middle of the flexure (a constant-rate bend's mean)
        r = np.array([self.tie_x_m, self.tie_y_m, self.tip_m - self.joint_length_m / 2])
        lo, hi = (np.radians([row.range_deg[i] for row in THESIS_TABLE_3_1]) for i in (0, 1))
        ramp = np.sin(np.linspace(0.0, np.pi, self.samples_per_pull))
        out, total = [], 0
        while total < n:
            u = rng.normal(size=3)
            w1 = np.linalg.solve(K, np.cross(r, u / np.linalg.norm(u)))  # per unit tension
            with np.errstate(divide="ignore"):
                to_edge = np.where(w1 > 0, hi / w1, np.where(w1 < 0, lo / w1, np.inf)).min()
            out.append(np.outer(rng.uniform(0.3, 1.0) * to_edge * ramp, w1))
            total += self.samples_per_pull
        return np.vstack(out)[:n]


LOADINGS = {"phototransistor": ("pure_moment", "string"), "fibre": ("pure_moment", "tip_load")}


def generate_calibration_run(
    model: Any, n: int, rng: np.random.Generator, loading: str = "pure_moment"
) -> Recording:
    """Sweep a simulated joint through flexion, lateral (phototransistor only), twist, combined.

    Ranges are those of Table 3.1 (§3.2.2, phototransistor) and Table 3.2 (§3.3.3, fibre), in
    our axis names. The phototransistor unit reads the distal pose (Euler angles of a
    pure-moment bend): with ``loading="pure_moment"`` each angle swept alone then all three
    drawn independently over the table's ranges (a stricter run than the thesis': lateral and
    twist vary independently), with ``loading="string"`` the thesis' own protocol
    (`StringLoading`). The fibre unit is loaded with pure moments (uniform rates, §3.3.3) or,
    with ``loading="tip_load"``, with rate distributions that differ between the ends (the
    limitation of Fig. 3.14). Ground truth = the tracker: the true distal pose.
    """
    if n < 40:
        raise ConfigError(f"a calibration run needs at least 40 samples, got {n}")
    kind = model.sensor_type
    if loading not in LOADINGS.get(kind, ()):
        raise ConfigError(f"unknown loading {loading!r} for a {kind} sensor "
                          f"(one of {LOADINGS.get(kind, ())})")
    L = float(model.joint_length_m)
    if kind == "phototransistor" and loading == "string":
        w = StringLoading(joint_length_m=L).rotvecs(n, rng)
        R, p = constant_rate_pose(w, L)
        volts = model.sample_pose_batch(R, p)
        return Recording(kind, volts, matrix_to_euler_xyz(R), L, p, np.full(n, "string"))
    if kind == "phototransistor":
        (fx, lat, tw) = (r.range_deg for r in THESIS_TABLE_3_1)
        theta, phase = [], []
        for name, m in _phases(n, ("flexion", "lateral", "twist", "combined")):
            t = np.zeros((m, 3))
            if name == "flexion":
                t[:, 0] = _sweep(*fx, m)
            elif name == "lateral":
                t[:, 1] = _sweep(*lat, m)
            elif name == "twist":
                t[:, 2] = _sweep(*tw, m)
            else:
                t = np.radians(rng.uniform([fx[0], lat[0], tw[0]], [fx[1], lat[1], tw[1]], (m, 3)))
            theta.append(t)
            phase += [name] * m
        theta_xyz = np.vstack(theta)
        R, p = constant_rate_pose(matrix_to_rotvec(euler_xyz_to_matrix(theta_xyz)), L)
        volts = model.sample_pose_batch(R, p)
        return Recording(kind, volts, theta_xyz, L, p, np.array(phase))
    if kind == "fibre":
        (fx, _lat, tw) = (r.range_deg for r in THESIS_TABLE_3_2)
        defs, phase = [], []
        for name, m in _phases(n, ("flexion", "twist", "combined")):
            k = np.zeros((m, 2))
            if name == "flexion":
                k[:, 0] = _sweep(*fx, m)
            elif name == "twist":
                k[:, 1] = _sweep(*tw, m)
            else:
                k = np.radians(rng.uniform([fx[0], tw[0]], [fx[1], tw[1]], (m, 2)))
            d = np.hstack([k, k])
            if loading == "tip_load":  # same total, deformation shifted towards one end
                beta = rng.uniform(-0.5, 0.5, (m, 1))
                d = np.hstack([k * (1 + beta), k * (1 - beta)])
            defs.append(d)
            phase += [name] * m
        deformation = np.vstack(defs)
        R, p = integrate_joint(deformation, L, TRUTH_STEPS)
        volts = model.sample_batch(deformation)
        return Recording(kind, volts, matrix_to_euler_xyz(R), L, p, np.array(phase))
    raise ConfigError(f"unknown flexure sensor type {kind!r}")


# ------------------------------------------------------------------------------ calibration
@dataclass
class CalibrationResult:
    calibration: PhototransistorCalibration | FibreCalibration
    report: CalibrationReport

    @property
    def table(self) -> str:
        return self.report.to_markdown()


def evaluate(
    calibration: PhototransistorCalibration | FibreCalibration, run: Recording, note: str = ""
) -> CalibrationReport:
    """Table 3.1/3.2 of ``calibration`` on ``run`` (plus translation error for the fibre)."""
    if isinstance(calibration, FibreCalibration):
        R, p = calibration.predict_pose(run.voltages)
        return calibration_report(
            run.sensor_type, run.theta_xyz, matrix_to_euler_xyz(R), run.position_m, p, note
        )
    return calibration_report(
        run.sensor_type, run.theta_xyz, calibration.predict(run.voltages), note=note
    )


def _as_recording(source: Recording | str | Path | dict, sensor_type: str | None) -> Recording:
    if isinstance(source, Recording):
        return source
    if isinstance(source, dict):
        d = dict(source)
        d.setdefault("sensor_type", sensor_type)
        d.setdefault("joint_length_m", 0.017)
        return Recording(**d)
    return load_recording(source, sensor_type)


def report_dict(report: CalibrationReport) -> dict:
    out: dict = {"note": report.note.strip("() "), "n_samples": report.n_samples}
    for r in report.rows:
        out[r.axis] = {
            "range_deg": [round(r.range_deg[0], 2), round(r.range_deg[1], 2)],
            "max_err_deg": round(r.max_err_deg, 3),
            "rms_err_deg": round(r.rms_err_deg, 3),
        }
    if report.translation_rms_mm is not None:
        out["translation_max_mm"] = round(report.translation_max_mm, 3)
        out["translation_rms_mm"] = round(report.translation_rms_mm, 3)
    return out


def _comment_lines(kind: str, sec: dict) -> list[str]:
    lines = ["", f"[{kind}] {sec.get('produced_by', '')}".rstrip()]
    ev = sec.get("evaluation")
    if isinstance(ev, dict):
        lines.append(f"error on {ev.get('n_samples')} samples ({ev.get('note', '')}):")
        for axis in ("theta_x", "theta_y", "theta_z"):
            if isinstance(ev.get(axis), dict):
                a = ev[axis]
                lines.append(
                    f"  {axis}: range {a.get('range_deg')} deg, max {a.get('max_err_deg')} deg, "
                    f"RMS {a.get('rms_err_deg')} deg"
                )
        if "translation_rms_mm" in ev:
            lines.append(
                f"  translation: max {ev['translation_max_mm']} mm, "
                f"RMS {ev['translation_rms_mm']} mm"
            )
    return lines


def write_calibration_yaml(
    path: str | Path,
    calibration: PhototransistorCalibration | FibreCalibration,
    produced_by: str = "",
    report: CalibrationReport | None = None,
) -> None:
    """Store ``calibration`` as ``flexure_calibration.<sensor_type>``, keeping other sections.

    ``produced_by`` (how it was made) and ``report`` (its error table) are stored in the section
    and summarised in the comment header, which is rebuilt from every section since YAML
    loaders drop comments.
    """
    path = Path(path)
    doc: dict = {}
    if path.exists():
        loaded = yaml.safe_load(path.read_text()) or {}
        if not isinstance(loaded, dict):
            raise ConfigError(f"{path} is not a YAML mapping")
        doc = loaded
    section = doc.setdefault("flexure_calibration", {})
    if not isinstance(section, dict):
        raise ConfigError(f"{path}: 'flexure_calibration' is not a mapping")
    entry = calibration.to_dict()
    if produced_by:
        entry["produced_by"] = produced_by
    if report is not None:
        entry["evaluation"] = report_dict(report)
    section[calibration.sensor_type] = entry
    lines = [
        "Flexure joint-angle sensor calibrations (thesis ch. 3, §3.2.1 and §3.3.3), written by",
        "grasp_nodes.core.flexure_calibration_tool (grasp calibrate-flexure).",
        "Angles: x flexion, y lateral, z twist (frame of grasp_nodes.core.flexure_kinematics).",
    ]
    for kind, sec in section.items():
        if isinstance(sec, dict):
            lines += _comment_lines(kind, sec)
    comment = "".join(f"# {line}\n".replace("# \n", "#\n") for line in lines)
    body = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, allow_unicode=True)
    path.write_text(comment + body)


def load_calibration_yaml(
    path: str | Path, sensor_type: str
) -> PhototransistorCalibration | FibreCalibration:
    """Read one sensor type's section of ``config/flexure_calibration.yaml``."""
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read {path}: {exc}") from None
    try:
        data = doc["flexure_calibration"][sensor_type]
    except (TypeError, KeyError):
        raise ConfigError(f"{path} has no flexure_calibration.{sensor_type} section") from None
    return calibration_from_dict(data)


def run_calibration(
    recording: Recording | str | Path | dict,
    sensor_type: str | None = None,
    out_yaml: str | Path | None = None,
    evaluation: Recording | str | Path | dict | None = None,
    header: str = "",
    verbose: bool = True,
) -> CalibrationResult:
    """Fit coefficients from ``recording``, write them to ``out_yaml``, return/print the table.

    ``recording``: a `Recording`, a .npz/.csv path, or a dict of its fields. The table is
    computed on ``evaluation`` (a held-out run of the same unit) if given, else in-sample.
    """
    run = _as_recording(recording, sensor_type)
    if sensor_type is not None and run.sensor_type != sensor_type:
        raise ConfigError(f"recording is {run.sensor_type!r}, asked for {sensor_type!r}")
    cal = new_calibration(run.sensor_type, run.joint_length_m).fit(run.voltages, run.theta_xyz)
    if evaluation is not None:
        report = evaluate(cal, _as_recording(evaluation, run.sensor_type), "(held-out run)")
    else:
        report = evaluate(cal, run, "(in-sample)")
    if out_yaml is not None:
        write_calibration_yaml(out_yaml, cal, header, report)
    result = CalibrationResult(cal, report)
    if verbose:
        print(result.table)
    return result
