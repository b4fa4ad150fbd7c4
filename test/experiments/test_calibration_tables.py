"""Tables 3.1/3.2 beside the simulation (experiments.calibration_tables, issue #13): the
one-sided "within 2x" verdict, the comparison per run, tables.json, `grasp reproduce
ch3-calibration` and the report's section."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.flexure_calibration import AXES
from grasp_nodes.experiments import calibration_tables as ct
from grasp_nodes.experiments import report

pytestmark = pytest.mark.unit


def test_verdict_is_the_worst_seed_against_twice_the_thesis():
    ok = ct.verdict([0.5, 1.1, 0.9], 0.6)  # worst 1.1 = 1.83x
    assert ok["within"] and not ok["below_half"] and ok["ratio"] == pytest.approx(1.833, 1e-3)
    edge = ct.verdict([1.2], 0.6)  # exactly 2x is within
    assert edge["within"] and edge["ratio"] == 2.0
    over = ct.verdict([0.2, 1.3, 0.3], 0.6)  # one seed over 2x fails the cell
    assert not over["within"] and over["worst"] == 1.3
    low = ct.verdict([0.2, 0.25], 1.3)  # well below the thesis: within, marked
    assert low["within"] and low["below_half"]
    with pytest.raises(ConfigError):
        ct.verdict([], 1.0)
    with pytest.raises(ConfigError):
        ct.verdict([1.0], 0.0)


def _report_dict(rms: tuple[float, float, float], mx: tuple[float, float, float]) -> dict:
    return {"note": "held-out run", "n_samples": 2000,
            **{a: {"range_deg": [-1.0, 1.0], "max_err_deg": m, "rms_err_deg": r}
               for a, r, m in zip(AXES, rms, mx, strict=True)}}


def test_compare_run_says_which_cell_is_over_2x():
    run = ct.RUNS[1]  # phototransistor sweeps: Table 3.1 (flexion 1.7/5.2, lateral 0.6/2.0)
    by_seed = {1: _report_dict((0.5, 0.5, 1.0), (2.0, 1.5, 4.0)),
               2: _report_dict((0.6, 1.5, 1.2), (2.2, 1.9, 4.5))}  # lateral RMS 1.5 = 2.5x
    out = ct.compare_run(run, by_seed)
    cells = {c["mode"]: c for c in out["cells"]}
    assert not cells["lateral"]["rms_err_deg"]["within"]
    assert cells["lateral"]["rms_err_deg"]["ratio"] == pytest.approx(2.5)
    assert cells["lateral"]["max_err_deg"]["within"]  # 1.9 vs 2.0
    assert cells["twist"]["thesis_axis"] == "θy" and cells["twist"]["thesis"]["rms_err_deg"] == 1.3
    assert cells["flexion"]["ours"]["rms_err_deg"] == [0.5, 0.6]
    assert (out["within"], out["of"]) == (5, 6)
    assert out["table"] == "Table 3.1" and "translation" not in out
    assert out["command"] == "grasp calibrate-flexure --sensor phototransistor --simulate 2000 " \
                             "--seed S"


def test_in_thesis_ranges_is_the_tables_box():
    deg = np.array([[0.0, 0.0, 0.0], [60.0, 9.0, 14.0], [62.0, 0.0, 0.0], [0.0, 0.0, -12.0]])
    assert ct.in_thesis_ranges("phototransistor", np.radians(deg)).tolist() == \
        [True, True, False, False]
    assert ct.in_thesis_ranges("fibre", np.radians([[0.0, 0.5, 0.0], [0.0, 0.3, 0.0]])) \
        .tolist() == [False, True]  # Table 3.2 lateral [-0.7, 0.4]


def test_reproduce_ch3_calibration_writes_the_tables_the_report_reads(tmp_path, capsys):
    """The fixed protocol end to end (a few seconds): the string meets Table 3.1 within 2x on
    every cell, the sweeps do not on lateral and twist (docs/status.md), and the report shows
    the numbers beside the thesis'."""
    from grasp_nodes.cli.main import main

    assert main(["reproduce", ct.NAME, "--out", str(tmp_path / ct.NAME)]) == 0
    path = tmp_path / ct.NAME / ct.TABLES_FILE
    assert str(path) in capsys.readouterr().out
    tables = json.loads(path.read_text())
    assert ct.is_current(tables)
    runs = {(r["sensor"], r["loading"]): r for r in tables["runs"]}
    string = runs["phototransistor", "string"]
    assert string["thesis_protocol"] and (string["within"], string["of"]) == (6, 6)
    assert list(string["seeds"]) == ["1", "2", "3"]
    # the same numbers as the CLI's seed 1 (docs/status.md: 0.47/0.38/0.43 deg)
    assert [string["seeds"]["1"][a]["rms_err_deg"] for a in AXES] == \
        pytest.approx([0.47, 0.38, 0.43], abs=0.006)
    sweeps = {c["mode"]: c for c in runs["phototransistor", "pure_moment"]["cells"]}
    assert sweeps["flexion"]["rms_err_deg"]["within"]
    assert not sweeps["lateral"]["rms_err_deg"]["within"]
    assert not sweeps["twist"]["rms_err_deg"]["within"]
    fibre = runs["fibre", "pure_moment"]
    assert fibre["table"] == "Table 3.2" and len(fibre["translation"]["translation_rms_mm"]) == 3

    text = report.calibration_section(tmp_path)
    assert text.startswith("## Calibration tables (thesis ch. 3, Tables 3.1/3.2)")
    rms = " / ".join(f"{v:.2f}" for v in string["cells"][0]["ours"]["rms_err_deg"])
    assert "| Table 3.1, phototransistor string | flexion (θx) | [-4, 61] |" in text
    assert f"| 1.7 | {rms} | yes (" in text
    assert "| lateral (θz) | [-2, 10] | [-2.0, 10.0] | 2 | " in text
    assert "**no** (" in text  # the sweeps' lateral and twist
    assert "Table 3.1, phototransistor string: 6 of 6 error cells within 2x." in text
    assert "Table 3.2, fibre pure-moment: " in text and "(Table 3.2 gives no number" in text
    assert "Not run yet" not in text and "**Warning:**" not in text


def test_the_section_without_tables_or_with_another_protocol(tmp_path):
    text = report.calibration_section(tmp_path)
    assert "**Ours.** Not run yet (`grasp reproduce ch3-calibration --out " \
           "DIR/ch3-calibration`" in text
    tables = {"protocol": {**ct.protocol(), "seeds": [1]},
              "runs": [ct.compare_run(ct.RUNS[2], {1: _report_dict((3.0, 0.2, 1.0),
                                                                   (6.0, 0.5, 3.0))})]}
    (tmp_path / ct.NAME).mkdir()
    (tmp_path / ct.NAME / ct.TABLES_FILE).write_text(json.dumps(tables))
    text = report.calibration_section(tmp_path)
    assert "**Warning:** ch3-calibration/tables.json was computed with another protocol" in text
    assert "| Table 3.2, fibre pure-moment | flexion (θx) | [-24.7, 14.7] | [-1.0, 1.0] | 7 | " \
           "6.00 | yes (0.86x) | 2.4 | 3.00 | yes (1.25x) |" in text
    (tmp_path / ct.NAME / ct.TABLES_FILE).write_text("{not json")
    with pytest.raises(ConfigError, match="cannot read"):
        report.calibration_section(tmp_path)
