"""Headless Chromium driven over the DevTools protocol on a pipe (no port, no network, no extra package).

For checking the report as a user's browser sees it: console errors, uncaught exceptions, every
request the page makes, JS evaluation (clicks, filter changes) and screenshots. Chromium reads
commands from fd 3 and writes replies to fd 4, NUL-terminated JSON (`--remote-debugging-pipe`).
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import json
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome")
# Offline, deterministic, root-safe flags (root needs --no-sandbox).
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--hide-scrollbars", "--mute-audio", "--remote-debugging-pipe")


def find_chromium() -> str | None:
    """Path of a Chromium binary on this machine, or None."""
    for p in CHROMIUM_CANDIDATES:
        if os.access(p, os.X_OK):
            return p
    return shutil.which("chromium")


def _above_4(fd: int) -> int:
    """The same open file on a descriptor number >= 10 (the original is closed)."""
    high = fcntl.fcntl(fd, fcntl.F_DUPFD, 10)
    os.close(fd)
    return high


class BrowserError(RuntimeError):
    """Chromium failed to start, answered with an error, or timed out."""


class HeadlessPage:
    """One Chromium with one page. Use as a context manager; `open(url)` before anything else.

    Collected while the page lives: `console_errors` (console.error/assert, uncaught exceptions, and
    browser log entries of level error such as failed loads) and `requests` (every URL requested).
    """

    def __init__(self, width_px: int = 1280, height_px: int = 900, timeout_s: float = 30.0,
                 binary: str | None = None) -> None:
        self.width_px, self.height_px, self.timeout_s = width_px, height_px, timeout_s
        self.binary = binary or find_chromium()
        if self.binary is None:
            raise BrowserError("no Chromium binary found (tried " + ", ".join(CHROMIUM_CANDIDATES) + ")")
        self.console_errors: list[str] = []
        self.requests: list[str] = []
        self._events: queue.Queue = queue.Queue()
        self._next_id = 0
        self._session: str | None = None
        self._backlog: list[dict] = []

    def __enter__(self) -> HeadlessPage:
        self._profile = tempfile.mkdtemp(prefix="bopask-chromium-")
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        cmd_r, out_w = _above_4(cmd_r), _above_4(out_w)  # else `3<&4 4>&3` style redirections could cross
        args = [*FLAGS, f"--user-data-dir={self._profile}", f"--window-size={self.width_px},{self.height_px}",
                "about:blank"]
        # bash (dash takes single-digit fds only) maps our pipe ends onto fds 3 and 4, where Chromium expects them
        self._log = Path(self._profile) / "chromium.log"
        with open(self._log, "wb") as log:
            self._proc = subprocess.Popen(
                ["/bin/bash", "-c", f'exec "$0" "$@" 3<&{cmd_r} 4>&{out_w}', self.binary, *args],
                pass_fds=(cmd_r, out_w), stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True)
        os.close(cmd_r)
        os.close(out_w)
        threading.Thread(target=self._reader, daemon=True).start()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self._send("Browser.close", session=False, wait=False)
            self._proc.wait(timeout=10)
        except (BrowserError, OSError, subprocess.TimeoutExpired):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self._proc.pid, signal.SIGKILL)  # our own process group only
            self._proc.wait()
        finally:
            os.close(self._cmd_w)
            shutil.rmtree(self._profile, ignore_errors=True)

    def _log_tail(self) -> str:
        lines = self._log.read_text(errors="replace").strip().splitlines() if self._log.is_file() else []
        return " | ".join(lines[-3:]) or "no output"

    def _reader(self) -> None:
        buf = b""
        while True:
            chunk = os.read(self._out_r, 1 << 16)
            if not chunk:
                self._events.put(None)
                os.close(self._out_r)
                return
            buf += chunk
            *msgs, buf = buf.split(b"\0")
            for m in msgs:
                self._events.put(json.loads(m))

    def _send(self, method: str, params: dict | None = None, session: bool = True, wait: bool = True) -> dict:
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = self._session
        try:
            os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        except BrokenPipeError:
            raise BrowserError(f"Chromium is gone ({self._log_tail()})") from None
        if not wait:
            return {}
        return self._wait(lambda m: m.get("id") == msg["id"], f"reply to {method}")

    def _wait(self, match, what: str) -> dict:
        """The first message (seen already, or still to come) that `match`es; it is consumed."""
        for k, m in enumerate(self._backlog):
            if match(m):
                del self._backlog[k]
                return self._result(m, what)
        deadline = time.monotonic() + self.timeout_s
        while True:
            left = deadline - time.monotonic()
            try:
                m = self._events.get(timeout=max(left, 0.01))
            except queue.Empty:
                raise BrowserError(f"timed out after {self.timeout_s} s waiting for {what}") from None
            if m is None:
                raise BrowserError(f"Chromium exited while waiting for {what} ({self._log_tail()})")
            self._record(m)
            if match(m):
                return self._result(m, what)
            if "method" in m:  # an event someone may wait for later (e.g. a load that beat a reply)
                self._backlog.append(m)

    @staticmethod
    def _result(m: dict, what: str) -> dict:
        if "error" in m:
            raise BrowserError(f"{what}: {m['error'].get('message')}")
        return m.get("result", m.get("params", {}))

    def _record(self, m: dict) -> None:
        method, p = m.get("method"), m.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            self.console_errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))
        elif method == "Runtime.exceptionThrown":
            d = p["exceptionDetails"]
            self.console_errors.append(d.get("exception", {}).get("description") or d.get("text", "exception"))
        elif method == "Log.entryAdded" and p["entry"]["level"] == "error":
            self.console_errors.append(f"{p['entry']['text']} {p['entry'].get('url', '')}".strip())
        elif method == "Network.requestWillBeSent":
            self.requests.append(p["request"]["url"])

    def open(self, url: str) -> None:
        """Open url in a fresh tab and wait for the load event of that navigation."""
        target = self._send("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
        self._session = self._send("Target.attachToTarget", {"targetId": target, "flatten": True},
                                   session=False)["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self._send(f"{domain}.enable")
        self._send("Emulation.setDeviceMetricsOverride", {"width": self.width_px, "height": self.height_px,
                                                          "deviceScaleFactor": 1, "mobile": False})
        self._send("Page.setLifecycleEventsEnabled", {"enabled": True})
        self._backlog.clear()  # events of about:blank
        nav = self._send("Page.navigate", {"url": url})
        if nav.get("errorText"):
            raise BrowserError(f"cannot open {url}: {nav['errorText']}")
        self._wait(lambda m: m.get("method") == "Page.lifecycleEvent" and m["params"].get("name") == "load"
                   and m["params"].get("loaderId") == nav.get("loaderId"), f"load of {url}")

    def evaluate(self, expression: str) -> Any:
        """Value of a JS expression in the page (promises awaited); a thrown error raises BrowserError."""
        r = self._send("Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True})
        if "exceptionDetails" in r:
            raise BrowserError(f"JS error: {r['exceptionDetails'].get('exception', {}).get('description')}")
        return r["result"].get("value")

    def screenshot(self, path: Path, full_page: bool = False) -> Path:
        """Write a PNG of the viewport (or of the whole page) to path."""
        params: dict[str, Any] = {"format": "png"}
        if full_page:
            params["captureBeyondViewport"] = True
            h = self.evaluate("document.documentElement.scrollHeight")
            params["clip"] = {"x": 0, "y": 0, "width": self.width_px, "height": h, "scale": 1}
        data = self._send("Page.captureScreenshot", params)["data"]
        Path(path).write_bytes(base64.b64decode(data))
        return Path(path)
