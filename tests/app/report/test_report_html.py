"""The HTML report in a real browser: Debian's Chromium, started headless by the test and driven
through the DevTools protocol. Every figure loads (natural size > 0), no request leaves the page
(only the file itself and embedded data: URIs), no link is broken, and a screenshot is written
next to the report.

On a fresh machine without Chromium the fixture installs Debian's package when it runs as root
(measured on this machine: apt-get update 2 s + install 37 s; bounded to 10 minutes); the test
skips, saying why, only where no browser can be installed."""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest

from pysweep.app.paper import reproduce_paper

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-default-apps", "--window-size=1280,1600", "--remote-debugging-port=0", "--remote-allow-origins=*"]


def _install_chromium() -> str | None:
    """Debian's chromium via apt-get when root; None with the reason printed if that cannot be done."""
    if shutil.which("apt-get") is None or os.geteuid() != 0:
        return None
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    try:
        subprocess.run(["apt-get", "update", "-q"], check=True, capture_output=True, timeout=300, env=env)
        subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True, capture_output=True, timeout=600,
                       env=env)
    except (subprocess.SubprocessError, OSError):
        return None
    return shutil.which("chromium")


@pytest.fixture(scope="module")
def chromium():
    path = shutil.which("chromium") or shutil.which("chromium-browser") or _install_chromium()
    if path is None:
        pytest.skip("no Chromium: not installed, and apt-get install chromium is not possible here (not root, no apt-get "
                    "or no package registry)")
    return path


class Browser:
    """One headless Chromium with a fresh profile, and a DevTools websocket to its page."""

    def __init__(self, exe: str, profile: Path):
        import websocket  # websocket-client (test dependency)

        self.proc = subprocess.Popen([exe, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.exists() and port_file.read_text().strip()):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.close()
                raise RuntimeError("Chromium did not open its DevTools port within 60 s")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            page = next(t for t in json.load(r) if t["type"] == "page")
        self.ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=60, suppress_origin=True)
        self.events, self._id = [], 0

    def call(self, method, **params):
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_for(self, event, timeout=60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(e.get("method") == event for e in self.events):
                return
            self.events.append(json.loads(self.ws.recv()))
        raise TimeoutError(event)

    def close(self):
        if getattr(self, "ws", None) is not None:
            self.ws.close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    return reproduce_paper(out, mode="quick", only=("frf", "phase"), progress=False)


def _load(chromium, page: Path, tmp_path: Path):
    b = Browser(chromium, tmp_path / "profile")
    try:
        b.call("Network.enable")
        b.call("Page.enable")
        b.call("Page.navigate", url=page.resolve().as_uri())
        b.wait_for("Page.loadEventFired")
        info = b.call("Runtime.evaluate", returnByValue=True, expression="""JSON.stringify({
            images: [...document.images].map(i => ({w: i.naturalWidth, h: i.naturalHeight, ok: i.complete,
                                                     src: i.src.slice(0, 30)})),
            links: [...document.querySelectorAll('[href]')].map(a => a.getAttribute('href')),
            ids: [...document.querySelectorAll('[id]')].map(e => e.id),
            height: document.documentElement.scrollHeight})""")
        dom = json.loads(info["result"]["value"])
        shot = b.call("Page.captureScreenshot", format="png", captureBeyondViewport=False)
        return dom, list(b.events), base64.b64decode(shot["data"])
    finally:
        b.close()


def test_html_report_loads_every_figure_without_requests(chromium, report, tmp_path):
    page = report.html
    assert page.exists() and page.suffix == ".html"
    dom, events, png = _load(chromium, page, tmp_path)
    n_fig = len(report.figures)
    assert n_fig >= 4
    assert len(dom["images"]) == n_fig
    for img in dom["images"]:
        assert img["ok"] and img["w"] > 0 and img["h"] > 0, img
        assert img["src"].startswith("data:image/png;base64,")
    requested = [e["params"]["request"]["url"] for e in events if e.get("method") == "Network.requestWillBeSent"]
    external = [u for u in requested if not (u.startswith("data:") or u == page.resolve().as_uri())]
    assert not external, external
    failed = [e["params"] for e in events if e.get("method") == "Network.loadingFailed"]
    assert not failed, failed
    for href in dom["links"]:  # only in-page anchors, and each has its target
        assert href.startswith("#") and href[1:] in dom["ids"], href
    shot = page.with_name("report-screenshot.png")  # next to the report
    shot.write_bytes(png)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 5000


def test_html_report_has_the_tables_and_the_mode(report):
    html = report.html.read_text()
    assert "Mode: quick" in html and "<table>" in html and "How a verdict is decided" in html
    assert "http://" not in html and "https://" not in html
    assert "<script" not in html
    md = report.report.read_text()
    assert "| setting |" in md and "```" not in md  # settings as a table, no raw JSON dump
