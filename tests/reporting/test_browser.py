"""index.html in a real headless Chromium, driven over the DevTools protocol: the page loads with no
console error, every figure renders, a click on a column header sorts its table, and the layout
(element sizes, not pixels) fits the window."""

from __future__ import annotations

import base64
import json
import shutil
import struct
import subprocess
import time
import urllib.request

import numpy as np
import pytest

from olistvrp.evaluation.store import ResultStore
from olistvrp.reporting.index import write_report
from tests.reporting.test_index import make_rows

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium here (Debian package: chromium)")
WIDTH, HEIGHT = 1280, 900


class DevTools:
    """The few DevTools-protocol calls the test needs, over one page's websocket."""

    def __init__(self, url: str) -> None:
        import websocket

        self.ws = websocket.create_connection(url, timeout=60, suppress_origin=True)
        self.events: list[dict] = []
        self.next_id = 0

    def call(self, method: str, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, event: str, timeout_s: float = 60.0) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(e.get("method") == event for e in self.events):
                return next(e for e in self.events if e.get("method") == event)
            self.events.append(json.loads(self.ws.recv()))
        raise TimeoutError(event)

    def js(self, expression: str):
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in result:
            raise RuntimeError(result["exceptionDetails"])
        return result["result"].get("value")


@pytest.fixture(scope="module")
def page_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("page")
    rows, meta = make_rows(np.random.default_rng(4))
    rows = [r for r in rows if r["dataset"] == "sp" and r["tags"] == "{}"]
    rows[0]["dataset"] = rows[0]["dataset"]  # names stay plain here: escaping is tested in test_page
    store = ResultStore(root / "r.parquet")
    store.append(rows, "x")
    store.save_meta({"instances": meta["instances"]})
    store.compact()
    write_report(root / "r.parquet", root / "out", say=lambda m: None)
    return root / "out" / "index.html"


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    profile = tmp_path_factory.mktemp("chromium")
    process = subprocess.Popen(
        [
            CHROMIUM,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--remote-debugging-port=0",
            f"--user-data-dir={profile}",
            f"--window-size={WIDTH},{HEIGHT}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not port_file.exists() or not port_file.read_text().strip():
            assert process.poll() is None and time.monotonic() < deadline, "Chromium did not start"
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30))
        page = next(t for t in targets if t["type"] == "page")
        tools = DevTools(page["webSocketDebuggerUrl"])
        yield tools
        tools.ws.close()
    finally:
        process.terminate()
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture(scope="module")
def loaded(browser, page_file):
    for domain in ("Runtime", "Log", "Page"):
        browser.call(f"{domain}.enable")
    browser.call("Emulation.setDeviceMetricsOverride", width=WIDTH, height=HEIGHT, deviceScaleFactor=1, mobile=False)
    browser.call("Page.navigate", url=page_file.as_uri())
    browser.wait_for("Page.loadEventFired")
    return browser


def test_the_page_loads_without_console_errors(loaded):
    errors = [
        e
        for e in loaded.events
        if e.get("method") == "Runtime.exceptionThrown"
        or (e.get("method") == "Runtime.consoleAPICalled" and e["params"]["type"] in ("error", "assert"))
        or (e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")
    ]
    assert errors == []
    assert loaded.js("document.title") == "olistvrp evaluation report"


def test_every_figure_renders(loaded):
    sizes = loaded.js("""Array.from(document.querySelectorAll('figure.figure')).map(f => {
        const art = f.querySelector('svg, img'); const box = art.getBoundingClientRect();
        return [f.dataset.name, box.width, box.height, art.tagName.toLowerCase() === 'img' ? art.naturalWidth : 1];
    })""")
    names = {name for name, *_ in sizes}
    assert {"fig3_gap_vs_budget", "fig5a_win_ratio", "fig8_maps"} <= names
    assert all(width > 200 and height > 100 and natural > 0 for _, width, height, natural in sizes), sizes


def test_a_click_on_a_header_sorts_the_table(loaded):
    loaded.js("""window.BIGGEST = Array.from(document.querySelectorAll('#leaderboard table'))
                 .sort((a, b) => b.tBodies[0].rows.length - a.tBodies[0].rows.length)[0]; true""")
    column = """Array.from(BIGGEST.tBodies[0].rows).map(r => r.cells[IDX].textContent)"""
    index = loaded.js("""Array.from(BIGGEST.tHead.rows[0].cells)
                        .findIndex(c => c.textContent.startsWith('primal integral'))""")
    assert index >= 0
    click = f"BIGGEST.tHead.rows[0].cells[{index}].click()"
    loaded.js(click)
    up = [float(v.split()[0]) for v in loaded.js(column.replace("IDX", str(index)))]
    loaded.js(click)
    down = [float(v.split()[0]) for v in loaded.js(column.replace("IDX", str(index)))]
    assert len(up) > 1 and up == sorted(up) and down == sorted(up, reverse=True) and up != down


def test_the_layout_fits_the_window(loaded):
    layout = loaded.js("""({
        inner: window.innerWidth, scroll: document.documentElement.scrollWidth,
        body: document.body.getBoundingClientRect().width,
        sections: Array.from(document.querySelectorAll('section')).map(s => [s.id, s.getBoundingClientRect().height]),
        widest: Math.max(...Array.from(document.querySelectorAll('figure.figure, table')).map(
            e => e.getBoundingClientRect().right)),
    })""")
    assert layout["inner"] == WIDTH and layout["scroll"] <= WIDTH  # nothing spills sideways
    assert 900 <= layout["body"] <= 1200 + 2 * 16 and layout["widest"] <= WIDTH
    ids = [s for s, _ in layout["sections"]]
    assert ids[:3] == ["run-summary", "machine", "leaderboard"] and "figures" in ids
    assert all(height > 20 for _, height in layout["sections"])
    shot = base64.b64decode(loaded.call("Page.captureScreenshot", format="png")["data"])
    assert struct.unpack(">II", shot[16:24]) == (WIDTH, HEIGHT)  # the PNG header's size: the window, as laid out
