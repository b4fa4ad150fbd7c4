"""The performance record (issue #17): bench/run.py's history line, `grasp bench compare`."""

import importlib.util
import json
import subprocess
from pathlib import Path

import pytest

from grasp_nodes.cli.bench_cli import compare
from grasp_nodes.cli.main import main

pytestmark = pytest.mark.unit
ROOT = Path(__file__).resolve().parent.parent


def _entry(ratio, unit="x"):
    return {"value": 1.0, "unit": unit, "baseline": 1.0, "ratio": ratio, "note": ""}


def _bench_run():
    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "bench" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_run_appends_one_history_line_per_run(tmp_path):
    run = _bench_run()
    out, history = tmp_path / "results.json", tmp_path / "history.jsonl"
    for _ in range(2):  # no benchmark matches: an empty record, still one line per run
        assert run.main(["--only", "no_such_bench", "--out", str(out),
                         "--history", str(history)]) == 0
    lines = [json.loads(line) for line in history.read_text().splitlines()]
    assert len(lines) == 2
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()
    for line in lines:
        assert line["commit"] == head and isinstance(line["dirty"], bool)
        assert line["date"].endswith("+00:00") and line["only"] == ["no_such_bench"]
        assert len(line["load_average_start"]) == 3 and len(line["load_average_end"]) == 3
        assert line["ratios"] == {}
    assert json.loads(out.read_text()) == {}


def test_compare_rows():
    a = {"sim": _entry(0.5), "gone": _entry(2.0), "none": _entry(None)}
    b = {"sim": _entry(0.8), "new": _entry(1.5), "none": _entry(1.0)}
    rows = {r["name"]: r for r in compare(a, b)}
    assert rows["sim"]["change"] == pytest.approx(1.6) and rows["sim"]["where"] == "both"
    assert rows["gone"]["where"] == "only A" and rows["gone"]["change"] is None
    assert rows["new"]["where"] == "only B" and rows["new"]["ratio_b"] == 1.5
    assert rows["none"]["ratio_a"] is None and rows["none"]["change"] is None


def test_cli_compare_prints_changes_and_rejects_bad_files(tmp_path, capsys):
    a, b, bad = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "bad.json"
    a.write_text(json.dumps({"sweep": _entry(1.25)}))
    b.write_text(json.dumps({"sweep": _entry(1.875)}))
    bad.write_text("[1, 2]")
    assert main(["bench", "compare", str(a), str(b)]) == 0
    row = [line for line in capsys.readouterr().out.splitlines() if line.startswith("sweep")]
    assert row and row[0].split()[1:] == ["1.25", "1.88", "1.5"]
    assert main(["bench", "compare", str(a), str(bad)]) == 2
    assert "is no benchmark results file" in capsys.readouterr().err
    assert main(["bench", "compare", str(a), str(tmp_path / "missing.json")]) == 2
