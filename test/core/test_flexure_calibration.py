"""Linear flexure calibrations (thesis §3.2.1, §3.3.3) against Tables 3.1 / 3.2."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from grasp_nodes.cli.calibrate_cli import calibrate_main as main
from grasp_nodes.core.errors import ConfigError, SensorError
from grasp_nodes.core.flexure_calibration import (
    THESIS_TABLES,
    FibreCalibration,
    PhototransistorCalibration,
    calibration_from_dict,
    pair_ratios,
)
from grasp_nodes.core.flexure_calibration_tool import (
    evaluate,
    generate_calibration_run,
    load_calibration_yaml,
    load_recording,
    run_calibration,
)
from sim_bridge.sensors.flexure_optics import create_flexure_model

pytestmark = pytest.mark.unit
CONFIG = Path(__file__).resolve().parents[2] / "config" / "flexure_calibration.yaml"


def calibrated(kind: str, seed: int = 11, n: int = 2000):
    rng = np.random.default_rng(seed)
    model = create_flexure_model(kind, rng=rng)
    fit_run = generate_calibration_run(model, n, rng)
    held_out = generate_calibration_run(model, n, rng)  # same unit, new trajectory and noise
    result = run_calibration(fit_run, kind, evaluation=held_out, verbose=False)
    # RMS of a fit that knows nothing (predicts the calibration run's mean angles)
    dev = held_out.theta_xyz - fit_run.theta_xyz.mean(0)
    baseline = np.degrees(np.sqrt(np.mean(dev**2, axis=0)))
    return model, fit_run, held_out, result, baseline


def rms(report):
    return np.array([r.rms_err_deg for r in report.rows])


def test_phototransistor_fit_on_held_out_run():
    _, fit_run, _held, result, base = calibrated("phototransistor")
    print("\n" + result.table)
    print("in-sample:\n" + evaluate(result.calibration, fit_run, "(in-sample)").to_markdown())
    print("no-information baseline RMS [deg]:", base.round(2))
    e = rms(result.report)
    thesis = np.array([r.rms_err_deg for r in THESIS_TABLES["phototransistor"]])
    # flexion is resolved well (thesis 1.7° RMS)
    assert e[0] < 0.15 * base[0] and e[0] < 3 * thesis[0]
    # lateral and twist both mostly shift the LED across the pairs, a linear fit separates them
    # only partly (§3.2.3: linear Euler fit valid only for small secondary deflections)
    assert e[1] < 0.9 * base[1] and e[2] < 0.9 * base[2]
    rows = result.report.rows
    assert rows[0].range_deg[0] == pytest.approx(-4.0, abs=0.5)  # Table 3.1 range swept
    assert rows[0].range_deg[1] == pytest.approx(61.0, abs=0.5)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_phototransistor_string_loading_within_2x_of_table_3_1(seed):
    """§3.2.2's protocol (a string pulls the tip in varied directions: StringLoading): the
    same first-order fit, held out on a new string run of the unit, is within 2x of Table 3.1
    on every axis; the sweeps' independent lateral and twist (pure_moment) are not, on the
    same unit (docs/status.md: the difference is the protocol, the reason the optics)."""
    thesis = np.array([r.rms_err_deg for r in THESIS_TABLES["phototransistor"]])
    got = {}
    for loading in ("string", "pure_moment"):
        rng = np.random.default_rng(seed)
        model = create_flexure_model("phototransistor", rng=rng)
        fit_run = generate_calibration_run(model, 2000, rng, loading)
        held_out = generate_calibration_run(model, 2000, rng, loading)
        got[loading] = run_calibration(fit_run, evaluation=held_out, verbose=False).report
        print(f"\n{loading}:\n" + got[loading].to_markdown())
    e = rms(got["string"])
    assert np.all(e < 2 * thesis)
    rows = got["string"].rows
    assert rows[0].range_deg[1] > 50.0  # the pulls bend the flexure through Table 3.1's range
    for row, t in zip(rows, THESIS_TABLES["phototransistor"], strict=True):
        assert t.range_deg[0] - 1.5 < row.range_deg[0] and row.range_deg[1] < t.range_deg[1] + 1.5
    sweep = rms(got["pure_moment"])
    assert sweep[0] < 2 * thesis[0] and sweep[1] > 2 * thesis[1] and sweep[2] > 2 * thesis[2]


def test_string_loading_is_for_the_phototransistor_rig_only():
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError):
        generate_calibration_run(create_flexure_model("fibre", rng=rng), 100, rng, "string")
    with pytest.raises(ConfigError):
        generate_calibration_run(create_flexure_model("phototransistor", rng=rng), 100, rng,
                                 "tip_load")


def test_fibre_fit_on_held_out_run_with_translation():
    _, fit_run, _held, result, base = calibrated("fibre")
    print("\n" + result.table)
    print("in-sample:\n" + evaluate(result.calibration, fit_run, "(in-sample)").to_markdown())
    print("no-information baseline RMS [deg]:", base.round(2))
    e = rms(result.report)
    thesis = np.array([r.rms_err_deg for r in THESIS_TABLES["fibre"]])
    assert e[0] < 0.25 * base[0] and e[0] < 3 * thesis[0]  # flexion (thesis 2.4°)
    assert e[2] < 0.25 * base[2] and e[2] < 3 * thesis[2]  # twist (thesis θy 1.2°)
    assert e[1] < base[1] and e[1] < 1.0  # lateral: not sensed, follows from composition
    assert result.report.translation_rms_mm < 1.0  # eq. 3.2 translation across the 17 mm joint
    assert result.report.translation_max_mm < 3.0


@pytest.mark.parametrize("kind", ["phototransistor", "fibre"])
def test_a_broken_fit_fails_the_bands(kind):
    rng = np.random.default_rng(4)
    model = create_flexure_model(kind, rng=rng)
    run = generate_calibration_run(model, 1200, rng)
    shuffled = run.theta_xyz[rng.permutation(len(run.theta_xyz))]
    cal = (PhototransistorCalibration() if kind == "phototransistor" else FibreCalibration())
    cal.fit(run.voltages, shuffled)
    good = run_calibration(run, kind, verbose=False)
    base = np.degrees(np.std(run.theta_xyz, axis=0))
    broken = evaluate(cal, run)
    assert rms(broken)[0] > 0.9 * base[0]  # would fail the flexion band above
    assert rms(good.report)[0] < 0.25 * base[0]


@pytest.mark.parametrize("kind", ["phototransistor", "fibre"])
def test_dict_roundtrip_keeps_predictions(kind):
    _, fit_run, _, result, _ = calibrated(kind, seed=3, n=800)
    cal = result.calibration
    again = calibration_from_dict(yaml.safe_load(yaml.safe_dump(cal.to_dict())))
    np.testing.assert_allclose(again.predict(fit_run.voltages), cal.predict(fit_run.voltages))
    assert again.predict(fit_run.voltages[0]).shape == (3,)


def _valid(kind):
    if kind == "phototransistor":
        return PhototransistorCalibration(np.zeros((3, 5))).to_dict()
    return FibreCalibration(proximal=np.zeros((2, 3)), distal=np.zeros((2, 3))).to_dict()


@pytest.mark.parametrize(
    ("kind", "change"),
    [
        ("phototransistor", {"coefficients": [[0.0] * 5] * 2}),
        ("phototransistor", {"coefficients": [[0.0] * 4] * 3}),
        ("phototransistor", {"coefficients": [[float("nan")] * 5] * 3}),
        ("phototransistor", {"coefficients": "abc"}),
        ("phototransistor", {"coefficients": None}),
        ("phototransistor", {"sensor_type": "fibre"}),
        ("fibre", {"proximal": [[0.0] * 3]}),
        ("fibre", {"proximal": None}),
        ("fibre", {"distal": [[0.0, 0.0, float("inf")]] * 2}),
        ("fibre", {"joint_length_m": -0.01}),
        ("fibre", {"joint_length_m": "long"}),
        ("fibre", {"n_steps": 5.5}),
        ("fibre", {"n_steps": True}),
        ("fibre", {"n_steps": 0}),
        ("fibre", {"sensor_type": "magnetic"}),
    ],
)
def test_malformed_calibration_dict_rejected(kind, change):
    d = _valid(kind)
    d.update(change)
    with pytest.raises(ConfigError):
        calibration_from_dict(d)


def test_missing_keys_and_bad_inputs_rejected():
    cases = (("phototransistor", "coefficients"), ("fibre", "distal"), ("fibre", "n_steps"))
    for kind, key in cases:
        d = _valid(kind)
        del d[key]
        with pytest.raises(ConfigError):
            calibration_from_dict(d)
    with pytest.raises(ConfigError):
        calibration_from_dict(["not", "a", "dict"])
    with pytest.raises(ConfigError):
        PhototransistorCalibration().predict(np.zeros(4))  # not fitted
    cal = PhototransistorCalibration(np.zeros((3, 5)))
    with pytest.raises(SensorError):
        cal.predict(np.array([1.0, np.nan, 1.0, 1.0]))
    with pytest.raises(SensorError):
        cal.predict(np.zeros((2, 5)))
    with pytest.raises(ConfigError):
        PhototransistorCalibration().fit(np.zeros((50, 4)), np.zeros((49, 3)))
    with pytest.raises(ConfigError):
        PhototransistorCalibration().fit(np.ones((50, 4)), np.zeros((50, 3)))  # rank-deficient
    with pytest.raises(SensorError):
        pair_ratios(np.zeros((1, 8)))


def test_tool_files_yaml_and_cli(tmp_path, capsys):
    rng = np.random.default_rng(2)
    for kind in ("phototransistor", "fibre"):
        model = create_flexure_model(kind, rng=rng)
        run = generate_calibration_run(model, 400, rng)
        for suffix in (".npz", ".csv"):
            path = tmp_path / f"{kind}{suffix}"
            run.save(path)
            back = load_recording(path)
            assert back.sensor_type == kind
            np.testing.assert_allclose(back.voltages, run.voltages, rtol=1e-8)
            np.testing.assert_allclose(back.theta_xyz, run.theta_xyz, rtol=1e-8, atol=1e-12)
        out = tmp_path / "cal.yaml"
        res = run_calibration(tmp_path / f"{kind}.csv", kind, out, header="test run")
        assert "| theta_x |" in capsys.readouterr().out
        loaded = load_calibration_yaml(out, kind)
        expected = res.calibration.predict(run.voltages)
        np.testing.assert_allclose(loaded.predict(run.voltages), expected)
    doc = yaml.safe_load(out.read_text())
    assert set(doc["flexure_calibration"]) == {"phototransistor", "fibre"}  # sections kept
    assert out.read_text().startswith("#")
    with pytest.raises(ConfigError):
        run_calibration(tmp_path / "fibre.csv", "phototransistor", verbose=False)
    with pytest.raises(ConfigError):
        load_recording(tmp_path / "missing.npz")
    cli_out = tmp_path / "cli.yaml"
    assert main(["--sensor", "fibre", "--simulate", "300", "--out", str(cli_out)]) == 0
    assert "fibre" in load_calibration_yaml(cli_out, "fibre").sensor_type
    assert main(["--recording", str(tmp_path / "nope.csv"), "--sensor", "fibre"]) == 2


def test_shipped_config_is_valid():
    for kind in ("phototransistor", "fibre"):
        cal = load_calibration_yaml(CONFIG, kind)
        assert cal.sensor_type == kind
    assert CONFIG.read_text().startswith("#")
