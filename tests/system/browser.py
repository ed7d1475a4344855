"""A .rrd in the Rerun web viewer, in headless Chromium, as a picture: what a person sees.

`served(rrd)` serves a recording with the real viewer binary (`rerun --serve-web`, bound
to 127.0.0.1) and gives the viewer's address; `Chromium` drives a headless Chromium
over the DevTools protocol on a pipe (stdlib only: `--remote-debugging-pipe`, JSON
messages ended by a NUL byte) and takes screenshots, so a test waits on what the page
shows, not on a fixed sleep. `Chromium.new_tab()` opens another page in a window of its
own (each is visible, so each draws); a `Tab` evaluates JavaScript, types keys as a
person does (DevTools input events) and runs a script before the page's own.

    python -m tests.system.browser out/demo.rrd docs/rerun-layout.png [--size 1600x1000]
    python -m tests.system.browser out/report.html docs/report.png --size 1200x1700

takes the pictures of the README: the whole flight in the viewer (the time cursor at
the end), or the top of a page (a `reentry report`) as a browser shows it.
"""

from __future__ import annotations

import argparse
import base64
import fcntl
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from urllib.request import urlopen

import numpy as np
from PIL import Image

from flightlog.views import web_viewer

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",  # WebGL on the CPU
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--mute-audio",
    "--hide-scrollbars",
    "--remote-debugging-pipe",
)


def find_chromium() -> str | None:
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


class BrowserError(RuntimeError):
    pass


class Chromium:
    """A headless Chromium with one page, driven over the DevTools pipe."""

    def __init__(self, exe: str, width: int, height: int):
        self.profile = tempfile.mkdtemp(prefix="reentry-chromium-")
        cmd_r, self._cmd_w = os.pipe()  # we write commands, Chromium reads fd 3
        self._resp_r, resp_w = os.pipe()  # Chromium writes fd 4, we read
        # fd 3 and 4 are where Chromium looks for the pipe: bash puts the child's ends
        # there, from copies at 10 and up (clear of 3 and 4 whatever this process holds)
        child_r, child_w = (fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (cmd_r, resp_w))
        for fd in (cmd_r, resp_w):
            os.close(fd)
        args = [exe, *CHROMIUM_FLAGS, f"--user-data-dir={self.profile}", "about:blank"]
        shim = f'exec "$0" "$@" 3<&{child_r} 4>&{child_w} {child_r}<&- {child_w}>&-'
        self.proc = subprocess.Popen(
            ["bash", "-c", shim, *args],
            pass_fds=(child_r, child_w),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        os.close(child_r)
        os.close(child_w)
        self._buf = b""
        self._id = 0
        self.session: str | None = None
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]
        self.call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        self.call("Page.enable")
        self.first = Tab(self, self.session, target)

    def call(self, method: str, timeout_s: float = 30.0, _session=None, **params) -> dict:
        """One DevTools command (to page `_session`, default the first page); its result
        (events in between are dropped)."""
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        session = _session or self.session
        if session is not None and not method.startswith(("Target.", "Browser.")):
            msg["sessionId"] = session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            while b"\0" not in self._buf:
                if time.monotonic() > deadline:
                    raise BrowserError(f"{method}: no answer within {timeout_s:g} s")
                chunk = os.read(self._resp_r, 1 << 20)
                if not chunk:
                    raise BrowserError(f"{method}: Chromium closed the DevTools pipe")
                self._buf += chunk
            line, self._buf = self._buf.split(b"\0", 1)
            reply = json.loads(line)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def new_tab(self, width: int, height: int) -> "Tab":
        """Another page, in a window of its own (a background tab would not draw)."""
        target = self.call("Target.createTarget", url="about:blank", newWindow=True)["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        tab = Tab(self, session, target)
        tab.call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        tab.call("Page.enable")
        return tab

    def open(self, url: str, timeout_s: float = 30.0) -> None:
        self.first.open(url, timeout_s)

    def evaluate(self, expression: str, timeout_s: float = 30.0):
        """The value of a JavaScript expression in the page (a promise awaited), or
        BrowserError with the exception it threw."""
        r = self.call(
            "Runtime.evaluate",
            timeout_s=timeout_s,
            expression=expression,
            returnByValue=True,
            awaitPromise=True,
        )
        if "exceptionDetails" in r:
            raise BrowserError(f"{expression[:60]}...: {r['exceptionDetails'].get('text')}")
        return r.get("result", {}).get("value")

    def screenshot(self) -> Image.Image:
        return self.first.screenshot()

    def close(self) -> None:
        try:
            self.call("Browser.close", timeout_s=5.0)
        except (BrowserError, OSError):
            pass
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=5)
        for fd in (self._cmd_w, self._resp_r):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)


# DevTools key events: key -> (code, Windows virtual key code, text typed)
KEYS = {
    "ArrowUp": ("ArrowUp", 38, ""),
    "ArrowDown": ("ArrowDown", 40, ""),
    "ArrowLeft": ("ArrowLeft", 37, ""),
    "ArrowRight": ("ArrowRight", 39, ""),
    " ": ("Space", 32, " "),
}


class Tab:
    """One page of a Chromium: navigate, evaluate, type, screenshot, close."""

    def __init__(self, browser: Chromium, session: str, target: str):
        self.browser, self.session, self.target = browser, session, target

    def call(self, method: str, timeout_s: float = 30.0, **params) -> dict:
        return self.browser.call(method, timeout_s, _session=self.session, **params)

    def open(self, url: str, timeout_s: float = 30.0) -> None:
        """Navigate, and wait until the document has loaded (while the page changes
        process on the way, the page answers nothing but 'not attached')."""
        self.call("Page.navigate", url=url)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                if self.evaluate("document.readyState") == "complete":
                    return
            except BrowserError:
                pass
            if time.monotonic() > deadline:
                raise BrowserError(f"{url}: not loaded within {timeout_s:g} s")
            time.sleep(0.2)

    def evaluate(self, expression: str):
        """The value of a JavaScript expression (JSON-able), or BrowserError with the
        page's exception."""
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in r:
            raise BrowserError(f"{expression[:60]}: {r['exceptionDetails'].get('text')}")
        return r.get("result", {}).get("value")

    def before_each_page(self, source: str) -> None:
        """Run `source` in every document this tab loads, before the page's own scripts."""
        self.call("Page.addScriptToEvaluateOnNewDocument", source=source)

    def press(self, key: str, shift: bool = False) -> None:
        """A key down and up, as a keyboard sends them: "ArrowUp", " ", or a character."""
        code, vk, text = KEYS.get(key) or (f"Key{key.upper()}", ord(key.upper()), key)
        common = dict(key=key, code=code, windowsVirtualKeyCode=vk, nativeVirtualKeyCode=vk)
        if shift:
            common["modifiers"] = 8
        self.call("Input.dispatchKeyEvent", type="keyDown", text=text, **common)
        self.call("Input.dispatchKeyEvent", type="keyUp", **common)

    def screenshot(self) -> Image.Image:
        data = self.call("Page.captureScreenshot", format="png")["data"]
        return Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")

    def close(self) -> None:
        self.browser.call("Target.closeTarget", targetId=self.target)


@contextmanager
def chromium(width: int = 1600, height: int = 1000):
    exe = find_chromium()
    if exe is None:
        raise BrowserError("no Chromium on PATH (apt-get install -y chromium)")
    b = Chromium(exe, width, height)
    try:
        yield b
    finally:
        b.close()


@dataclass(frozen=True)
class Served:
    url: str  # the web viewer, with the recording's gRPC address and renderer=webgl
    viewer_port: int


@contextmanager
def served(rrd: str, timeout_s: float = 30.0):
    """The recording in the web viewer (`rerun --serve-web FILE` on 127.0.0.1)."""
    web = web_viewer(str(rrd))
    web_port = web.web_port
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        web.command,
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=log,
        start_new_session=True,
        env=dict(os.environ, RERUN_ANALYTICS="0"),
    )
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                with urlopen(f"http://127.0.0.1:{web_port}/", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                log.seek(0)
                raise BrowserError("the web viewer did not start:\n" + log.read().decode()[-2000:])
            time.sleep(0.1)
        yield Served(web.page_url + "&renderer=webgl", web_port)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5)
        log.close()


def near_colour(img: Image.Image, rgb: tuple[int, int, int], tol: int = 24) -> np.ndarray:
    """(row, column) of the pixels within tol of rgb in every channel."""
    a = np.asarray(img, dtype=np.int16)
    hit = np.all(np.abs(a - np.asarray(rgb, dtype=np.int16)) <= tol, axis=2)
    return np.argwhere(hit)


def wait_for_picture(b: Chromium, ready, timeout_s: float, poll_s: float = 0.5):
    """Screenshots until ready(image) is truthy: (image, its value); the last image and
    None at the timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        img = b.screenshot()
        v = ready(img)
        if v or time.monotonic() > deadline:
            return img, (v or None)
        time.sleep(poll_s)


def settled(b: Chromium, timeout_s: float, quiet_s: float = 6.0, poll_s: float = 2.0):
    """Screenshots until the picture has not changed for quiet_s (the recording is
    loaded and drawn): the last one, and whether it settled within timeout_s."""
    deadline = time.monotonic() + timeout_s
    prev, since = None, None
    while True:
        img = b.screenshot()
        a = np.asarray(img, dtype=np.int16)
        now = time.monotonic()
        if prev is None or (np.abs(a - prev) > 8).any():
            prev, since = a, now
        elif now - since >= quiet_s:
            return img, True
        if now > deadline:
            return img, False
        time.sleep(poll_s)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rrd", help="a recording (.rrd), or a page (.html)")
    ap.add_argument("png")
    ap.add_argument("--size", default="1600x1000", help="WIDTHxHEIGHT in pixels")
    ap.add_argument("--timeout-s", type=float, default=600.0, help="at most this long to load it")
    args = ap.parse_args(argv)
    if not os.path.isfile(args.rrd):
        print(f"{args.rrd}: no such file", file=sys.stderr)
        return 2
    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
    except ValueError:
        print(f"--size {args.size!r}: expected WIDTHxHEIGHT, e.g. 1600x1000", file=sys.stderr)
        return 2
    try:
        if args.rrd.endswith(".html"):
            with chromium(w, h) as b:
                b.open("file://" + os.path.abspath(args.rrd))
                img, done = settled(b, args.timeout_s, quiet_s=1.0, poll_s=0.5)
        else:
            with served(args.rrd) as s, chromium(w, h) as b:
                b.open(s.url)
                img, done = settled(b, args.timeout_s)
    except BrowserError as e:
        print(f"screenshot: {e}", file=sys.stderr)
        return 1
    img.save(args.png, optimize=True)
    print(args.png + ("" if done else f" (still changing after {args.timeout_s:g} s)"))
    return 0 if done else 1


if __name__ == "__main__":
    sys.exit(main())
