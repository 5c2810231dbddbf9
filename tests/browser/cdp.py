"""A small client of the Chrome DevTools protocol over --remote-debugging-pipe (stdlib only).

Debian's chromium runs headless with software WebGL (SwiftShader through ANGLE, see
../shared/BUILD-NOTES.md). Messages are JSON texts ended by a NUL byte: Chromium reads them on
its fd 3 and writes on its fd 4. One Browser per test module; pages are targets attached in
flat mode, so every command names its session.
"""

import base64
import fcntl
import json
import os
import queue
import shutil
import subprocess
import tempfile
import threading
import time

import numpy as np

CHROMIUM = "/usr/bin/chromium"

# Flags that work on this closed network (../.library/env/machines/cpp.md): no background
# connections, a fresh profile; WebGL in software (BUILD-NOTES: SwiftShader, verified).
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--hide-scrollbars",
    "--mute-audio",
]


class CdpError(RuntimeError):
    pass


class Browser:
    """Chromium with a DevTools pipe. `extra_flags` are added to FLAGS."""

    def __init__(self, extra_flags=(), timeout=60.0):
        self.timeout = timeout
        self.profile = tempfile.mkdtemp(prefix="pf-chromium-")
        to_chrome_r, to_chrome_w = os.pipe()
        from_chrome_r, from_chrome_w = os.pipe()

        def child_fds():
            # Out of the way first, so that dup2 onto 3 and 4 cannot close the other end.
            a = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.process = subprocess.Popen(
            [CHROMIUM, *FLAGS, *extra_flags, "--user-data-dir=" + self.profile,
             "--remote-debugging-pipe", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=child_fds, pass_fds=(3, 4), close_fds=True)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._out = os.fdopen(to_chrome_w, "wb", buffering=0)
        self._in = from_chrome_r
        self._next_id = 0
        self._lock = threading.Lock()
        self._replies = {}
        self._reply_ready = threading.Condition()
        self.events = queue.Queue()
        self._reader = threading.Thread(target=self._read_loop, daemon=True)
        self._reader.start()

    def _read_loop(self):
        buffer = b""
        while True:
            try:
                chunk = os.read(self._in, 1 << 16)
            except OSError:
                chunk = b""
            if not chunk:
                with self._reply_ready:
                    self._replies[None] = "closed"
                    self._reply_ready.notify_all()
                return
            buffer += chunk
            while b"\0" in buffer:
                text, buffer = buffer.split(b"\0", 1)
                message = json.loads(text)
                if "id" in message:
                    with self._reply_ready:
                        self._replies[message["id"]] = message
                        self._reply_ready.notify_all()
                else:
                    self.events.put(message)

    def send(self, method, params=None, session=None, timeout=None):
        with self._lock:
            self._next_id += 1
            ident = self._next_id
        message = {"id": ident, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        self._out.write(json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + (timeout or self.timeout)
        with self._reply_ready:
            while ident not in self._replies:
                if None in self._replies:
                    raise CdpError("chromium closed the pipe during " + method)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise CdpError("no answer to " + method)
                self._reply_ready.wait(left)
            reply = self._replies.pop(ident)
        if "error" in reply:
            raise CdpError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def new_page(self, width=1280, height=900):
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        return Page(self, target, session, width, height)

    def close(self):
        try:
            self.send("Browser.close", timeout=5)
        except CdpError:
            pass
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self._out.close()
        shutil.rmtree(self.profile, ignore_errors=True)


class Page:
    """One tab: navigation, script evaluation, screenshots, real mouse input, console errors."""

    def __init__(self, browser, target, session, width, height):
        self.browser = browser
        self.target = target
        self.session = session
        self.errors = []  # console errors, uncaught exceptions, failed loads (Log domain)
        for domain in ("Page", "Runtime", "Log"):
            self.send(domain + ".enable")
        self.resize(width, height)

    def send(self, method, params=None, timeout=None):
        return self.browser.send(method, params, self.session, timeout)

    def resize(self, width, height):
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})

    def _drain(self, until=None, timeout=30.0):
        """Reads events into self.errors; returns the first event whose method is `until`."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if until is None:
                left = 0
            try:
                event = self.browser.events.get(timeout=max(left, 0.001))
            except queue.Empty:
                if until is None:
                    return None
                raise CdpError("timed out waiting for " + until)
            if event.get("sessionId") != self.session:
                continue
            method, params = event["method"], event.get("params", {})
            if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                texts = [a.get("value", a.get("description", "")) for a in params.get("args", [])]
                self.errors.append("console." + params["type"] + ": " + " ".join(map(str, texts)))
            elif method == "Runtime.exceptionThrown":
                details = params.get("exceptionDetails", {})
                self.errors.append("exception: " + details.get("exception", {}).get(
                    "description", details.get("text", "")))
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                entry = params["entry"]
                self.errors.append("log: " + entry.get("text", "") + " " + entry.get("url", ""))
            if method == until:
                return event

    def navigate(self, url, timeout=60.0):
        self.send("Page.navigate", {"url": url})
        self._drain(until="Page.loadEventFired", timeout=timeout)

    def evaluate(self, expression, timeout=60.0):
        """The value of `expression` (awaited when it is a promise), by value."""
        result = self.send("Runtime.evaluate", {"expression": expression, "awaitPromise": True,
                                                "returnByValue": True}, timeout=timeout)
        self._drain()
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            raise CdpError(details.get("exception", {}).get("description", details.get("text")))
        return result["result"].get("value")

    def collect_errors(self):
        self._drain()
        return list(self.errors)

    def rect(self, selector):
        """{x, y, width, height} of the first element matching `selector`, page coordinates."""
        return self.evaluate(
            "(() => { const r = document.querySelector(%s).getBoundingClientRect();"
            " return {x: r.left + scrollX, y: r.top + scrollY, width: r.width, height: r.height}; })()"
            % json.dumps(selector))

    def screenshot(self, clip=None):
        """PNG bytes of the page, or of `clip` ({x, y, width, height}, page coordinates)."""
        params = {"format": "png", "captureBeyondViewport": clip is None}
        if clip:
            # In view first: a clip in the viewport is captured without a relayout (10x faster).
            self.evaluate("scrollTo(%f, %f)" % (max(0, clip["x"] - 20), max(0, clip["y"] - 20)))
            params["clip"] = dict(clip, scale=1)
        return base64.b64decode(self.send("Page.captureScreenshot", params)["data"])

    def pixels(self, png):
        """(h, w, 4) uint8 RGBA of PNG bytes, decoded by Chromium itself (a data: URL is never
        cross-origin, so its pixels can be read): fast where NumPy's decoder (images.py) is not."""
        data = self.evaluate(
            "(async () => { const i = new Image(); i.src = 'data:image/png;base64,%s'; await i.decode();"
            " const c = document.createElement('canvas'); c.width = i.width; c.height = i.height;"
            " const g = c.getContext('2d'); g.drawImage(i, 0, 0);"
            " const d = g.getImageData(0, 0, c.width, c.height).data; let s = '';"
            " for (let k = 0; k < d.length; k += 32768) s += String.fromCharCode.apply(null, d.subarray(k, k + 32768));"
            " return [c.width, c.height, btoa(s)]; })()" % base64.b64encode(png).decode())
        width, height, raw = data
        return np.frombuffer(base64.b64decode(raw), np.uint8).reshape(height, width, 4)

    def mouse(self, kind, x, y, button="none", buttons=0, **extra):
        self.send("Input.dispatchMouseEvent", dict(type=kind, x=x, y=y, button=button,
                                                   buttons=buttons, clickCount=1, **extra))

    def drag(self, x0, y0, x1, y1, button="left", steps=8):
        """A real mouse drag (viewport coordinates): press, `steps` moves, release."""
        mask = {"left": 1, "right": 2, "middle": 4}[button]
        self.mouse("mouseMoved", x0, y0)
        self.mouse("mousePressed", x0, y0, button, mask)
        for i in range(1, steps + 1):
            t = i / steps
            self.mouse("mouseMoved", x0 + t * (x1 - x0), y0 + t * (y1 - y0), button, mask)
        self.mouse("mouseReleased", x1, y1, button, 0)

    def wheel(self, x, y, delta_y):
        self.mouse("mouseWheel", x, y, deltaX=0, deltaY=delta_y)

    def viewport_rect(self, selector):
        """Scrolls the element into view; its {x, y, width, height} in viewport coordinates."""
        return self.evaluate(
            "(() => { const e = document.querySelector(%s); e.scrollIntoView({block: 'center'});"
            " const r = e.getBoundingClientRect();"
            " return {x: r.left, y: r.top, width: r.width, height: r.height}; })()"
            % json.dumps(selector))

    def click(self, selector):
        r = self.viewport_rect(selector)
        x, y = r["x"] + r["width"] / 2, r["y"] + r["height"] / 2
        self.mouse("mouseMoved", x, y)
        self.mouse("mousePressed", x, y, "left", 1)
        self.mouse("mouseReleased", x, y, "left", 0)
