"""DIR/index.html of `grasp reproduce all` (#15 part 4): the report as an offline page, opened
in headless Chromium (Debian's chromium-headless-shell, installed by `make chromium`, which
`make test` runs): it renders the sections and tables, every image loads, nothing is fetched
from anywhere but DIR. The browser's screenshot is kept under pytest's tmp dir (path printed).

The browser is driven over the DevTools protocol on a pipe (--remote-debugging-pipe: fds 3
and 4, NUL-terminated JSON), so no port is opened; results are the fake ones of test_report.
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from experiments.test_report import write_fake_preset
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.experiments import report, report_html

BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser")
# the fixture: two presets with forces (one with the thesis' force band), one whose trials
# recorded none (object not on the mount, as on the table in ch. 6), one not run
RUN = ("ch2-cylinder", "ch5-forces", "ch6-wrench")
NOT_RUN = "ch2-block"
NAMES = ["ch2-cylinder", "ch2-block", "ch5-forces", "ch6-wrench"]


def make_fixture(out: Path) -> Path:
    """Fake results of RUN on the quick grids, real PNGs drawn from them, then the report."""
    for name in RUN:
        write_fake_preset(out, name, quick=True)
        (out / name / report.FIGURE_FILE).unlink()  # the fake run's placeholder: re-drawn
    for res_path in (out / "ch6-wrench").glob("*/results.json"):
        res = json.loads(res_path.read_text())
        for t in res["trials"]:
            t["max_planar_force_n"] = None  # as a real trial off the F/T mount records it
        res_path.write_text(json.dumps(res))
    return report.write_report(out, NAMES)


@pytest.mark.unit
def test_index_html_is_the_report_as_an_offline_page(tmp_path):
    md = make_fixture(tmp_path).read_text()
    page = (tmp_path / report_html.HTML_FILE).read_text()
    # forces plotted where trials recorded them, said so where they did not
    assert (tmp_path / "ch2-cylinder" / report.FORCES_FILE).stat().st_size > 1000
    assert (tmp_path / "ch5-forces" / report.FORCES_FILE).stat().st_size > 1000
    assert not (tmp_path / "ch6-wrench" / report.FORCES_FILE).exists()
    assert "![ch2-cylinder forces](ch2-cylinder/forces.png)" in md
    assert "**Grasp forces:** no trial recorded one" in md
    assert "## Calibration tables (thesis ch. 3, Tables 3.1/3.2)" in md
    # the same content: every section heading, every table, every image of REPORT.md
    for name in NAMES:
        assert f"<code>{name}</code>)</h2>" in page
    assert page.count("<table>") == md.count("\n|---|") > 0
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert srcs == re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert "ch2-cylinder/comparison.png" in srcs and "ch5-forces/forces.png" in srcs
    assert all((tmp_path / s).is_file() for s in srcs)
    # offline: no script, nothing named by URL, and a policy that lets the browser load nothing
    # but local images
    assert "<script" not in page and "http://" not in page and "https://" not in page
    assert "Content-Security-Policy" in page and "default-src 'none'" in page
    # the Wilson intervals and the thesis quotes came through as text (HTML in them escaped)
    assert re.search(r"<td>\d+/\d+ = \d+% \[\d+%-\d+%\] of cells \(trials \d+/\d+\)</td>",
                     page)
    assert 'href="#calibration-tables-thesis-ch-3-tables-3-1-3-2"' in page
    # --report-only re-makes both from the files alone
    (tmp_path / report_html.HTML_FILE).unlink()
    report.write_report(tmp_path, NAMES)
    assert (tmp_path / report_html.HTML_FILE).read_text() == page


@pytest.mark.unit
@pytest.mark.parametrize("src", ["/etc/x.png", "http://example.com/a.png", "../a.png",
                                 "data:image/png;base64,AA", "missing.png", ""])
def test_an_image_that_would_not_load_offline_is_refused(tmp_path, src):
    with pytest.raises(ConfigError, match="report image"):
        report_html.write_html(tmp_path, f"# r\n\n![x]({src})\n", "r")
    assert not (tmp_path / report_html.HTML_FILE).exists()


@pytest.mark.unit
def test_force_plot_leaves_a_condition_without_forces_empty(tmp_path):
    from grasp_nodes.experiments import force_plot

    with_f = {"trials": [{"success": True, "max_planar_force_n": 4.0},
                         {"success": False, "max_planar_force_n": 9.5}]}
    without = {"trials": [{"success": True, "max_planar_force_n": None},
                          {"success": True, "max_planar_force_n": float("nan")}]}
    assert force_plot.trial_forces(with_f) == [(4.0, True), (9.5, False)]
    assert force_plot.trial_forces(without) == [] and not force_plot.has_forces([without])
    path = force_plot.plot_forces([with_f, without], tmp_path / "f.png", ["a", "b"],
                                  [(3.0, 5.0), None])
    assert path.read_bytes()[:4] == b"\x89PNG"


# ----------------------------------------------------------------------------- the browser


def find_browser() -> str | None:
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


class DevToolsPipe:
    """A headless Chromium driven over --remote-debugging-pipe (fd 3: commands in, fd 4:
    replies and events out)."""

    def __init__(self, binary: str, profile: Path, width: int = 1280, height: int = 1600):
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def fds_3_and_4() -> None:  # in the child, before exec
            a, b = os.dup(to_child_r), os.dup(from_child_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [binary, "--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe",
             f"--user-data-dir={profile}", f"--window-size={width},{height}",
             "--no-first-run", "--no-default-browser-check", "--disable-extensions",
             "--disable-background-networking", "--disable-component-update",
             "--disable-sync", "--disable-dev-shm-usage",
             # no internet: any host name fails to resolve, whatever the page asked for
             "--host-resolver-rules=MAP * ~NOTFOUND", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            close_fds=False, preexec_fn=fds_3_and_4)
        os.close(to_child_r)
        os.close(from_child_w)
        self._buf = b""
        self._next_id = 0
        self.events: list[dict] = []

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            if time.monotonic() > deadline:
                raise TimeoutError("no answer from chromium over the DevTools pipe")
            chunk = os.read(self._from_child, 1 << 20)
            if not chunk:
                err = self.proc.stderr.read().decode(errors="replace") if self.proc.stderr \
                    else ""
                raise RuntimeError(f"chromium closed the DevTools pipe: {err[-2000:]}")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 60.0) -> dict:
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]
            self.events.append(reply)

    def wait_event(self, method: str, timeout: float = 60.0) -> dict:
        deadline = time.monotonic() + timeout
        for i, e in enumerate(self.events):
            if e.get("method") == method:
                return self.events.pop(i)
        while True:
            e = self._read_message(deadline)
            if e.get("method") == method:
                return e
            self.events.append(e)

    def close(self) -> None:
        try:
            os.write(self._to_child, json.dumps(
                {"id": 0, "method": "Browser.close", "params": {}}).encode() + b"\0")
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait(timeout=10)
        finally:
            os.close(self._to_child)
            os.close(self._from_child)


PROBE = """(() => ({
  title: document.title,
  h2: [...document.querySelectorAll('h2')].map(h => h.textContent),
  tables: document.querySelectorAll('table').length,
  rows: document.querySelectorAll('tbody tr').length,
  toc: [...document.querySelectorAll('nav a')].map(a => a.getAttribute('href')),
  images: [...document.images].map(i => ({src: i.getAttribute('src'), complete: i.complete,
                                          w: i.naturalWidth, h: i.naturalHeight})),
  scripts: document.scripts.length,
  height: document.documentElement.scrollHeight,
}))()"""


@pytest.mark.integration
@pytest.mark.timeout(300)
def test_index_html_renders_in_headless_chromium(tmp_path):
    binary = find_browser()
    if binary is None:
        pytest.skip("headless Chromium is not installed (none of " + ", ".join(BROWSERS) +
                    " on PATH): `make chromium` installs Debian's chromium-headless-shell "
                    "with apt-get; it failed or was not run")
    out = tmp_path / "report"
    out.mkdir()
    md = make_fixture(out).read_text()
    url = (out / report_html.HTML_FILE).resolve().as_uri()
    browser = DevToolsPipe(binary, tmp_path / "profile")
    try:
        target = browser.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = browser.call("Target.attachToTarget",
                               {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Network", "Log"):
            browser.call(f"{domain}.enable", session=session)
        browser.call("Page.navigate", {"url": url}, session=session)
        browser.wait_event("Page.loadEventFired")
        dom = browser.call("Runtime.evaluate", {"expression": PROBE, "returnByValue": True},
                           session=session)["result"]["value"]
        height = min(int(dom["height"]), 12000)
        shot = browser.call("Page.captureScreenshot", {
            "format": "png", "captureBeyondViewport": True,
            "clip": {"x": 0, "y": 0, "width": 1280, "height": height, "scale": 1}},
            session=session)
        requests = [e["params"]["request"]["url"] for e in browser.events
                    if e.get("method") == "Network.requestWillBeSent"]
        failed = [e["params"] for e in browser.events
                  if e.get("method") == "Network.loadingFailed"]
        logs = [e["params"]["entry"] for e in browser.events
                if e.get("method") == "Log.entryAdded"]
    finally:
        browser.close()
    shot_path = tmp_path / "index_html_screenshot.png"
    shot_path.write_bytes(base64.b64decode(shot["data"]))
    print(f"\nscreenshot of {url}: {shot_path} ({shot_path.stat().st_size} bytes, "
          f"1280x{height} px)")

    # it renders: the title, every section (with its table of contents), the tables
    assert dom["title"].startswith("Reproduction report")
    for name in NAMES:
        assert any(f"({name})" in h for h in dom["h2"]), (name, dom["h2"])
    assert any(h.startswith("Calibration tables") for h in dom["h2"])
    assert len(dom["toc"]) == len(dom["h2"])
    assert dom["tables"] == md.count("\n|---|") and dom["rows"] > 10
    assert dom["scripts"] == 0
    # every image loaded: the basin plot of each preset run, the force plots where forces were
    # recorded (ch6-wrench's were not)
    srcs = [i["src"] for i in dom["images"]]
    assert srcs == [
        "ch2-cylinder/comparison.png", "ch2-cylinder/forces.png",
        "ch5-forces/comparison.png", "ch5-forces/forces.png", "ch6-wrench/comparison.png"]
    bad = [i for i in dom["images"] if not (i["complete"] and i["w"] > 0 and i["h"] > 0)]
    assert not bad, f"images that did not load: {bad}"
    # offline: the page and its images only, all from DIR; nothing failed, nothing blocked
    assert requests and all(u.startswith(out.resolve().as_uri()) for u in requests), requests
    assert not failed, failed
    assert not [e for e in logs if e.get("level") == "error"], logs
    assert shot_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and height > 1600
