"""The long fuzz of the default graph (test/fuzz/test_graph_fuzz.py, profile `long`).

`make test` runs the same fuzz with bounded examples and a fixed seed; here it runs with many
more examples and a fresh seed each time, so new inputs are tried on every bench run. The
figure is the share of calls (the hostile ones, and the good requests and node checks after
them) the graph answered within their bounds; baseline: the calls made, in the same run. Any
failed property (a dead node, a missing answer, a good request refused afterwards, a logged
traceback) fails the benchmark with pytest's report.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 3600.0


def run() -> dict[str, dict]:
    env = dict(os.environ, GRASP_FUZZ_PROFILE="long")
    started = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-s", "-x", "-p", "no:randomly",
         "-o", f"timeout={int(TIMEOUT_S)}", "test/fuzz/test_graph_fuzz.py"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=TIMEOUT_S + 120)
    wall = time.monotonic() - started
    out = proc.stdout + proc.stderr
    if proc.returncode != 0:
        failure = "\n".join(line for line in out.splitlines() if line.startswith(("E ", "FAILED")))
        raise RuntimeError(f"the long fuzz failed (exit {proc.returncode}):\n{failure[-4000:]}")
    found = re.search(r"fuzz profile long: (\d+) calls, (\d+) answered", out)
    if found is None:
        raise RuntimeError("the fuzz ran but did not report its call counts:\n" + out[-2000:])
    calls, answered = int(found.group(1)), int(found.group(2))
    return {"fuzz.answered_calls": {
        "value": answered, "unit": "calls", "baseline": calls, "ratio": answered / calls,
        "note": f"profile long: hostile requests, messages and parameter updates on the default "
                f"graph; {calls} calls in {wall:.0f} s, every property held"}}


if __name__ == "__main__":
    print(run())
