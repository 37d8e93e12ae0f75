"""report.html in a real browser: headless Chromium loads it from disk, as a reviewer would.

Checks: no console errors, no network requests (the file itself is the only load), every
image loads (including the PNG parts embedded in the SVG figures), every in-page anchor
resolves, and the screenshot is not blank.  Chromium is driven through the DevTools protocol
with a minimal websocket client from the standard library, so no extra package is needed.
apfcheck itself runs as a subprocess, as a user runs it: importing ``apfcheck.cli`` here would
load codac (through the equilibria commands) and its FPU rounding mode into the test process.

Chromium comes from Debian's ``chromium`` package (``.ci/run`` installs it).  Without it this
test FAILS when ``CI=true`` and is skipped, saying why, everywhere else.
"""

import base64
import io
import json
import os
import re
import shutil
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

# Every test here reads the session's one quick audit: keep them on one xdist worker, so
# it is computed once.
pytestmark = pytest.mark.xdist_group("quick-audit")

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
    "--disable-default-apps", "--disable-extensions", "--mute-audio", "--disable-dev-shm-usage",
)
TIMEOUT_S = 60.0
ROOT = Path(__file__).resolve().parents[2]


def _chromium() -> str:
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    message = ("headless Chromium is not installed (Debian: apt-get install -y chromium); "
               "the browser test of report.html needs it")
    if os.environ.get("CI") == "true":
        pytest.fail(f"{message}. In CI this is a failure: .ci/run must install chromium.")
    pytest.skip(f"{message}. Skipped because CI is not 'true'; in CI this test fails instead.")


# -- a minimal DevTools-protocol client --------------------------------------------------


class DevTools:
    """One websocket connection to Chromium's browser endpoint, with flattened sessions."""

    def __init__(self, url: str) -> None:
        match = re.fullmatch(r"ws://([^:/]+):(\d+)(/.*)", url)
        assert match, url
        host, port, path = match.group(1), int(match.group(2)), match.group(3)
        self.sock = socket.create_connection((host, port), timeout=TIMEOUT_S)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\n"
                           "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
                           ).encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            assert chunk, "DevTools closed the connection during the handshake"
            head += chunk
        assert head.startswith(b"HTTP/1.1 101"), head
        self.next_id = 0
        self.events: list[dict] = []

    def close(self) -> None:
        self.sock.close()

    def _send_frame(self, payload: bytes) -> None:
        header = bytearray([0x81])  # FIN, text frame
        n = len(payload)
        if n < 126:
            header.append(0x80 | n)
        elif n < 1 << 16:
            header += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            header += bytes([0x80 | 127]) + struct.pack(">Q", n)
        mask = os.urandom(4)  # clients must mask (RFC 6455)
        header += mask
        self.sock.sendall(bytes(header) + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def _recv_exact(self, n: int) -> bytes:
        data = bytearray()
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            assert chunk, "DevTools closed the connection"
            data += chunk
        return bytes(data)

    def _recv_message(self) -> dict:
        message = bytearray()
        while True:
            b0, b1 = self._recv_exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._recv_exact(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._recv_exact(8))[0]
            payload = self._recv_exact(n)
            opcode = b0 & 0x0F
            if opcode == 0x8:
                raise AssertionError("DevTools closed the websocket")
            if opcode in (0x9, 0xA):  # ping/pong: nothing to do for this client
                continue
            message += payload
            if b0 & 0x80:
                return json.loads(message.decode())

    def call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        self._send_frame(json.dumps(msg).encode())
        while True:
            reply = self._recv_message()
            if reply.get("id") == self.next_id:
                assert "error" not in reply, (method, reply["error"])
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, method: str, deadline: float) -> dict:
        for event in self.events:
            if event.get("method") == method:
                return event
        while time.monotonic() < deadline:
            event = self._recv_message()
            self.events.append(event)
            if event.get("method") == method:
                return event
        raise AssertionError(f"no {method} event within {TIMEOUT_S} s")


def _launch(chromium: str, profile: Path) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen(
        [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--remote-debugging-port=0",
         "--window-size=1280,900", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    deadline = time.monotonic() + TIMEOUT_S
    lines = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line and proc.poll() is not None:
            break
        lines.append(line)
        match = re.search(r"DevTools listening on (ws://\S+)", line)
        if match:
            return proc, match.group(1)
    proc.kill()
    raise AssertionError("Chromium did not start its DevTools endpoint:\n" + "".join(lines[-20:]))


PAGE_CHECKS = """
(async () => {
  const images = [...document.images].map(i => ({src: i.src.slice(0, 40),
                                                 ok: i.complete && i.naturalWidth > 0}));
  const embedded = await Promise.all([...document.querySelectorAll('svg image')].map(el => {
    const im = new Image();
    im.src = el.getAttribute('xlink:href') || el.getAttribute('href') || '';
    return im.decode().then(() => im.naturalWidth > 0, () => false);
  }));
  const figures = [...document.querySelectorAll('figure svg')].map(s => {
    const r = s.getBoundingClientRect();
    return {id: s.id, w: r.width, h: r.height, marks: s.querySelectorAll('path,image').length};
  });
  const hrefs = [...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'));
  const broken = hrefs.filter(h => h.startsWith('#')
                                   && !document.getElementById(decodeURIComponent(h.slice(1))));
  return {images, embedded, figures, hrefs: hrefs.length, broken,
          external: hrefs.filter(h => !h.startsWith('#')),
          scripts: document.scripts.length, text: document.body.innerText};
})()
"""


def browse(chromium: str, page: Path, profile: Path) -> dict:
    """Load ``page`` in a fresh headless Chromium; return what the browser saw."""
    proc, url = _launch(chromium, profile)
    try:
        tools = DevTools(url)
        try:
            target = tools.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            session = tools.call("Target.attachToTarget",
                                 {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log", "Network"):
                tools.call(f"{domain}.enable", session=session)
            tools.call("Emulation.setDeviceMetricsOverride",
                       {"width": 1280, "height": 900, "deviceScaleFactor": 1, "mobile": False},
                       session=session)
            tools.events.clear()
            tools.call("Page.navigate", {"url": page.resolve().as_uri()}, session=session)
            tools.wait_for("Page.loadEventFired", time.monotonic() + TIMEOUT_S)
            checks = tools.call("Runtime.evaluate", {"expression": PAGE_CHECKS,
                                                     "awaitPromise": True,
                                                     "returnByValue": True},
                                session=session)["result"]["value"]
            shot = tools.call("Page.captureScreenshot", {"format": "png"}, session=session)
            events = list(tools.events)
        finally:
            tools.close()
    finally:
        proc.kill()
        proc.wait(timeout=TIMEOUT_S)
    return {"checks": checks, "events": events, "png": base64.b64decode(shot["data"])}


def problems(events: list[dict]) -> list[str]:
    out = []
    for e in events:
        method, params = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            out.append(f"console {params['type']}: {params.get('args')}")
        elif method == "Runtime.exceptionThrown":
            out.append(f"exception: {params.get('exceptionDetails', {}).get('text')}")
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            out.append(f"log error: {params['entry'].get('text')}")
        elif method == "Page.javascriptDialogOpening":
            out.append(f"dialog: {params.get('message')}")
    return out


def requests(events: list[dict]) -> list[str]:
    return [e["params"]["request"]["url"] for e in events
            if e.get("method") == "Network.requestWillBeSent"]


# -- the tests ------------------------------------------------------------------------



@pytest.fixture(scope="module")
def chromium():
    return _chromium()


@pytest.fixture(scope="module")
def report(fresh_quick_audit, tmp_path_factory, chromium):
    page = fresh_quick_audit / "report.html"
    assert page.is_file()
    seen = browse(chromium, page, tmp_path_factory.mktemp("chromium-profile"))
    return page, seen


def test_no_console_errors(report):
    _, seen = report
    assert problems(seen["events"]) == []


def test_no_network_requests(report):
    page, seen = report
    # The document itself is the one load; data: images inside the SVG figures are not fetched.
    others = [u for u in requests(seen["events"])
              if u != page.resolve().as_uri() and not u.startswith("data:")]
    assert others == []
    assert page.resolve().as_uri() in requests(seen["events"])
    assert seen["checks"]["scripts"] == 0
    assert seen["checks"]["external"] == []


def test_every_image_loads(report):
    checks = report[1]["checks"]
    assert [i for i in checks["images"] if not i["ok"]] == []
    assert checks["embedded"] and all(checks["embedded"])
    assert len(checks["figures"]) >= 3  # at least the paper's Fig. 1-3 for each preset
    for figure in checks["figures"]:
        assert figure["w"] > 100 and figure["h"] > 100 and figure["marks"] > 10, figure


def test_anchors_resolve(report):
    checks = report[1]["checks"]
    assert checks["hrefs"] > 20
    assert checks["broken"] == []


def test_the_page_reads_as_an_audit(report):
    text = report[1]["checks"]["text"]
    for heading in ("Summary", "Claims", "Paper vs code", "Figures", "Scenario assumptions"):
        assert heading in text
    assert "REFUTED" in text and "Reproduce:" in text


def test_screenshot_is_not_blank(report):
    from matplotlib.image import imread

    pixels = imread(io.BytesIO(report[1]["png"]), format="png")[..., :3]
    assert pixels.shape[:2] == (900, 1280)
    not_white = (pixels < 0.95).any(axis=-1).mean()
    colours = len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert not_white > 0.02, not_white
    assert colours > 20, colours


#: A claims file with one claim that always holds.
OK_CLAIM = ("from apfcheck.claims import Verdict, claim\n"
            "@claim(id='demo.ok', source='s', statement='t', scenarios='any')\n"
            "def ok(ctx):\n    return Verdict.proved('fine')\n")


def verify_html(scenario, claims, out, *extra):
    """``apfcheck verify`` of ``scenario`` with ``claims`` into ``out`` as html, run as a user
    runs it; returns ``out``."""
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "verify", "--scenario",
                           str(scenario), "--claims", str(claims), "--out", str(out),
                           "--format", "html", *extra],
                          capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_scenario_named_script_does_not_run(tmp_path, chromium, write_claims):
    (tmp_path / "evil.toml").write_text(
        'name = "<script>alert(1)</script>"\n'
        'description = "<img src=x onerror=alert(2)>"\n', encoding="utf-8")
    claims = write_claims(OK_CLAIM)
    out = verify_html(tmp_path / "evil.toml", claims, tmp_path / "out")
    seen = browse(chromium, out / "report.html", tmp_path / "profile")
    assert problems(seen["events"]) == []
    assert "<script>alert(1)</script>" in seen["checks"]["text"]
    assert "<img src=x onerror=alert(2)>" in seen["checks"]["text"]
    assert seen["checks"]["scripts"] == 0


def three_box_paving(fractions, lower_right):
    """A paving file of k_rep x rho0 in three boxes: the left half proved, the right half
    undecided above rho0 = 0.225 and ``lower_right`` (status, detail, witness) below."""
    return {"kind": "apfcheck.paving", "scenario": "s", "goals": ["dock"],
            "params": ["k_rep", "rho0"], "domain": {"k_rep": [0.1, 0.4], "rho0": [0.15, 0.3]},
            "depth": 1, "property": "no false minimum", "base": {"k_rep": 0.3, "rho0": 0.2},
            "fractions": fractions, "boxes": [
                {"bounds": {"k_rep": [0.1, 0.25], "rho0": [0.15, 0.3]}, "status": "proved",
                 "detail": "", "witness_params": None},
                {"bounds": {"k_rep": [0.25, 0.4], "rho0": [0.15, 0.225]}, **lower_right},
                {"bounds": {"k_rep": [0.25, 0.4], "rho0": [0.225, 0.3]},
                 "status": "undecided", "detail": "", "witness_params": None}]}


def test_where_it_holds_section_renders(tmp_path, chromium):
    # A paving with one box of each status, drawn by `apfcheck where` as a user runs it.
    paving = three_box_paving({"proved": 0.5, "refuted": 0.25, "undecided": 0.25}, {
        "status": "refuted", "detail": "goal dock: certified minimum at (0, 0)",
        "witness_params": {"k_rep": 0.325, "rho0": 0.1875}})
    (tmp_path / "p.json").write_text(json.dumps(paving), encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "where", "--paving",
                           str(tmp_path / "p.json"), "--out", str(tmp_path / "w")],
                          capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr
    seen = browse(chromium, tmp_path / "w" / "where-it-holds.html", tmp_path / "profile")
    assert problems(seen["events"]) == [] and requests(seen["events"])[1:] == []
    text = seen["checks"]["text"]
    assert "Where it holds" in text and "50% of the parameter area is certified" in text
    assert seen["checks"]["scripts"] == 0
    (fig,) = seen["checks"]["figures"]
    assert fig["w"] > 100 and fig["h"] > 100


def test_verify_report_shows_where_it_holds(tmp_path, chromium, write_claims):
    # `verify --where DIR` puts the section inside report.html, linked from the contents.
    paving = three_box_paving({"proved": 0.75, "refuted": 0.0, "undecided": 0.25},
                              {"status": "proved", "detail": "", "witness_params": None})
    (tmp_path / "wd").mkdir()
    (tmp_path / "wd" / "p.json").write_text(json.dumps(paving), encoding="utf-8")
    claims = write_claims(OK_CLAIM)
    (tmp_path / "s.toml").write_text('name = "plain"\n', encoding="utf-8")
    out = verify_html(tmp_path / "s.toml", claims, tmp_path / "out",
                      "--where", str(tmp_path / "wd"))
    seen = browse(chromium, out / "report.html", tmp_path / "profile")
    checks = seen["checks"]
    assert problems(seen["events"]) == [] and checks["scripts"] == 0
    assert checks["broken"] == [] and checks["external"] == []
    assert "Where it holds" in checks["text"]
    assert "75% of the parameter area is certified" in checks["text"]
    (fig,) = [f for f in checks["figures"] if f["id"] == "where-svg-1"]
    assert fig["w"] > 100 and fig["h"] > 100
