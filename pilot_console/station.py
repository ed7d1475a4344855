"""The pilot station in a browser: one aiohttp server, each tab its own console on the bus.

Every tab that opens the page's WebSocket gets its own `ConsoleLink` (its own zenoh
session and liveliness token, its own pilot id), so the sim's authority rules apply to
a tab exactly as to a terminal console: the holder flies, the others watch, `t` takes
control when it is free, `h` hands it over, `a` gives it to the standby autopilot and
back. A tab opened with `?role=observer` is an observer: it never flies.

Frames go to a tab at FRAME_HZ, built from its link's latest messages (webview.py),
and only while the tab has drawn what it was sent: the page answers each frame it
draws (`ack`), and at most MAX_IN_FLIGHT frames wait for an answer. A hidden tab
(whose page does not draw) or a slow client is sent nothing more until it answers:
its frames are counted as held, and the page shows the count. Nothing is queued for
it, so it cannot slow the server, the sim or any node.

Bound to a loopback address the page is open to this machine only; bound elsewhere,
the page and its WebSocket need the session's token (printed in the URL at start, as
Jupyter does). A WebSocket from a page of another origin is refused either way.

`reentry station --session ID` attaches to a running session (its session file,
`--connect`, or `--router` from another host, with `--zenoh-config` for a secured
session); `reentry fly SCENARIO --web` runs it in place of the terminal console.
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import math
import os
import secrets
import signal
import socket
import sys
import time
from dataclasses import dataclass
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from contract import sessions
from pilot_console.actions import Actions
from pilot_console.link import ConsoleLink, add_attach_args, attach_endpoints
from pilot_console.webview import TabView

STATIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")
FRAME_HZ = 15.0
MAX_IN_FLIGHT = 2  # frames sent and not yet drawn by the page
IDLE_FRAME_S = 1.0  # with nothing new, a frame this often still (ages, warnings)
DEFAULT_PORT = 8766  # beside Foxglove's 8765: `fly --web --foxglove` serves both
MAX_INPUT_BYTES = 4096
# a rate command's step from a gamepad, at most (the page sends ~20 a second)
MAX_MOVE_ALPHA_DEG, MAX_MOVE_BANK_DEG = 5.0, 20.0
KEY_STEPS = {1, -1, 5, -5}
SIMPLE_ACTIONS = ("reverse", "jettison", "autopilot", "take", "hand_over", "pause", "reset")
REFUSAL_NOTE_EVERY_S = 5.0


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True, kw_only=True)
class StationConfig:
    session: str
    connect: tuple[str, ...] = ()
    autopilot_id: str = "autopilot"
    guidance_expected: bool = True
    pilot_prefix: str = "web"  # tab pilot ids: <prefix>-1, -2, ... in the order they come
    observer_prefix: str = "web-observer"
    bind: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    token: str | None = None  # required in the URL when set


class Tab:
    """One browser tab: its link, its view, its frames in flight."""

    def __init__(self, link: ConsoleLink, ws: web.WebSocketResponse):
        self.link = link
        self.ws = ws
        self.view = TabView(link)
        self.actions = Actions(link)
        self.sent_seq = 0
        self.acked_seq = 0
        self.held = 0  # frames due while the page had not drawn the last ones
        self.refused = 0
        self.left = False


class Station:
    def __init__(self, config: StationConfig, log=None):
        self.config = config
        self.tabs: set[Tab] = set()
        self._counts: dict[str, int] = {}
        self._closing: set[asyncio.Future] = set()
        self._log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self._last_refusal_note = -REFUSAL_NOTE_EVERY_S
        self.app = web.Application()
        self.app.add_routes(
            [
                web.get("/", self._index),
                web.get("/ws", self._socket),
                web.static("/static", STATIC, append_version=False),
            ]
        )

    # -- the page ------------------------------------------------------------------
    def _token_ok(self, request) -> bool:
        want = self.config.token
        if want is None:
            return True
        got = request.query.get("token", "")
        return hmac.compare_digest(got.encode(), want.encode())

    async def _index(self, request):
        if not self._token_ok(request):
            return web.Response(
                status=403, text="reentry station: wrong or missing token (use the printed URL)\n"
            )
        return web.FileResponse(os.path.join(STATIC, "station.html"))

    def _same_origin(self, request) -> bool:
        origin = request.headers.get("Origin")
        if origin is None:
            return True  # not a browser page (a browser always sends it on a WebSocket)
        return urlsplit(origin).netloc == request.host

    def _new_id(self, observer: bool) -> str:
        """The next id of its kind, never one this station gave before: the sim refuses a
        pilot's controls numbered below the last it took from that id (`stale_seq`), and
        a tab's link numbers its own from 1."""
        prefix = self.config.observer_prefix if observer else self.config.pilot_prefix
        self._counts[prefix] = n = self._counts.get(prefix, 0) + 1
        return f"{prefix}-{n}"

    async def _socket(self, request):
        if not self._token_ok(request):
            return web.Response(status=403, text="wrong or missing token\n")
        if not self._same_origin(request):
            return web.Response(status=403, text="a page of another origin\n")
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=MAX_INPUT_BYTES)
        await ws.prepare(request)
        observer = request.query.get("role") == "observer"
        pilot_id = self._new_id(observer)
        c = self.config
        try:
            link = await asyncio.to_thread(
                ConsoleLink,
                c.session,
                pilot_id,
                connect=c.connect,
                observer=observer,
                autopilot_id=c.autopilot_id,
                guidance_expected=c.guidance_expected,
            )
        except Exception as e:  # noqa: BLE001 - zenoh's own errors: one line to the page
            await ws.send_str(json.dumps({"type": "error", "text": f"cannot join: {e}"}))
            await ws.close()
            return ws
        tab = Tab(link, ws)
        self.tabs.add(tab)
        self._log(f"station: tab joined as {pilot_id}" + (" (observer)" if observer else ""))
        sender = asyncio.create_task(self._send_frames(tab))
        try:
            await self._receive(tab)
        finally:
            sender.cancel()
            # the link closes whatever happens to this handler (a server shutting down
            # cancels it): a link left open keeps its zenoh session and threads
            closing = asyncio.ensure_future(asyncio.to_thread(link.close))
            self._closing.add(closing)
            closing.add_done_callback(self._closing.discard)
            self.tabs.discard(tab)
            await asyncio.shield(closing)
            self._log(f"station: tab {pilot_id} left")
        return ws

    async def drain(self, timeout_s: float = 10.0) -> None:
        """Until every tab has gone and its link is closed (or the timeout)."""
        deadline = time.monotonic() + timeout_s
        while (self.tabs or self._closing) and time.monotonic() < deadline:
            await asyncio.sleep(0.05)

    # -- frames out ----------------------------------------------------------------
    async def _send_frames(self, tab: Tab) -> None:
        period = 1.0 / FRAME_HZ
        next_t = time.monotonic()
        version, last_sent = None, 0.0
        try:
            while not tab.ws.closed:
                next_t += period
                await asyncio.sleep(max(0.0, next_t - time.monotonic()))
                if next_t < time.monotonic() - period:
                    next_t = time.monotonic()  # fell behind (a loaded machine): no burst
                snap = tab.link.snapshot()
                now = time.monotonic()
                if snap["version"] == version and now - last_sent < IDLE_FRAME_S:
                    continue
                if tab.sent_seq - tab.acked_seq >= MAX_IN_FLIGHT:
                    tab.held += 1
                    continue
                frame = tab.view.frame(snap)
                tab.sent_seq += 1
                frame["seq"] = tab.sent_seq
                frame["server"] = {
                    "frame_hz": FRAME_HZ,
                    "held": tab.held,
                    "refused": tab.refused,
                    "tabs": len(self.tabs),
                }
                version, last_sent = snap["version"], now
                await tab.ws.send_str(json.dumps(frame, allow_nan=False))
        except (ConnectionResetError, asyncio.CancelledError):
            pass
        except Exception as e:  # noqa: BLE001 - a frame that cannot be built: said, not hidden
            self._log(f"station: no more frames for {tab.link.pilot_id}: {e!r}")
            await tab.ws.send_str(json.dumps({"type": "error", "text": f"station error: {e!r}"}))
            await tab.ws.close()

    # -- input in ------------------------------------------------------------------
    async def _receive(self, tab: Tab) -> None:
        async for msg in tab.ws:
            if msg.type != WSMsgType.TEXT:
                if msg.type == WSMsgType.BINARY:
                    self._refuse(tab, "not_text", "binary message")
                continue
            try:
                m = json.loads(msg.data)
                if not isinstance(m, dict):
                    raise ValueError("not an object")
            except ValueError as e:
                self._refuse(tab, "malformed_json", str(e))
                continue
            self._dispatch(tab, m)
            if tab.left:
                await tab.ws.close()
                return

    def _dispatch(self, tab: Tab, m: dict) -> None:
        t = m.get("t")
        if t == "ack":
            seq = m.get("seq")
            if isinstance(seq, int) and tab.acked_seq < seq <= tab.sent_seq:
                tab.acked_seq = seq
            else:
                self._refuse(tab, "bad_ack", repr(seq)[:40])
            return
        if t == "key":
            note = self._key(tab, m)
        elif t == "move":
            note = self._move(tab, m)
            if not note:
                return  # a stick's steady stream: the note stays as it is
        elif t == "leave":
            tab.left = True
            return
        else:
            self._refuse(tab, "unknown_message", repr(t)[:40])
            return
        if note is not None:
            tab.actions.tell(note)

    def _key(self, tab: Tab, m: dict) -> str | None:
        action = m.get("action")
        if action in ("alpha", "bank"):
            steps = m.get("steps")
            if steps not in KEY_STEPS or isinstance(steps, bool):
                self._refuse(tab, "bad_key", f"{action} steps {steps!r}"[:60])
                return None
            return getattr(tab.actions, action)(steps)
        if action in SIMPLE_ACTIONS:
            return getattr(tab.actions, action)()
        self._refuse(tab, "bad_key", repr(action)[:40])
        return None

    def _move(self, tab: Tab, m: dict) -> str | None:
        da, db = m.get("dalpha_deg"), m.get("dbank_deg")
        ok = all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in (da, db)
        )
        if not ok or abs(da) > MAX_MOVE_ALPHA_DEG or abs(db) > MAX_MOVE_BANK_DEG:
            self._refuse(tab, "bad_move", f"{da!r}, {db!r}"[:60])
            return None
        if not (da or db):
            return None
        return tab.actions.move(float(da), float(db))

    def _refuse(self, tab: Tab, reason: str, detail: str) -> None:
        """Counted on the bus (the tab's node/status) and here; a line at most every few
        seconds."""
        tab.refused += 1
        tab.link.health.refuse("station/input", reason, detail)
        now = time.monotonic()
        if now - self._last_refusal_note >= REFUSAL_NOTE_EVERY_S:
            self._last_refusal_note = now
            self._log(f"station: refused input from {tab.link.pilot_id} ({reason}: {detail})")

    # -- running -------------------------------------------------------------------
    async def serve(self, stop: asyncio.Event, on_ready=None, on_stop=None) -> None:
        """Serve until `stop` is set; `on_ready(port)` once listening; then `on_stop()`
        (in a thread: the tabs are still on the bus while it runs) and every tab's link
        closed."""
        runner = web.AppRunner(self.app, handle_signals=False, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, self.config.bind, self.config.port)
        try:
            await site.start()
            port = runner.addresses[0][1]
            if on_ready is not None:
                on_ready(port)
            await stop.wait()
            if on_stop is not None:
                await asyncio.to_thread(on_stop)
        finally:
            for tab in list(self.tabs):
                await tab.ws.close()
            await self.drain()
            await runner.cleanup()


def cannot_listen(bind: str, port: int) -> str | None:
    """Why the station could not listen there (one line), or None: checked before a
    launcher starts its nodes, so that a busy port costs nothing."""
    try:
        infos = socket.getaddrinfo(bind or None, port, type=socket.SOCK_STREAM)
        with socket.socket(infos[0][0], socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(infos[0][4])
    except OSError as e:
        return (
            f"cannot listen on {bind}:{port}: {e.strerror or e} "
            "(--port P picks another; 0: any free port)"
        )
    return None


def token_for(bind: str) -> str | None:
    """No token on a loopback address; a fresh one elsewhere."""
    return None if is_loopback(bind) else secrets.token_urlsafe(16)


def urls(config: StationConfig, port: int) -> tuple[str, str]:
    """(the pilot's URL, the observers') as the server prints them."""
    host = config.bind
    if not is_loopback(host):
        host = socket.gethostname() if host in ("0.0.0.0", "::") else host
    if ":" in host:
        host = f"[{host}]"
    q = f"?token={config.token}" if config.token else ""
    base = f"http://{host}:{port}/"
    return base + q, base + (q + "&" if q else "?") + "role=observer"


def run(config: StationConfig, on_ready=None, extra_stop=None, on_stop=None) -> int:
    """Serve until SIGINT, SIGTERM or SIGHUP (or `extra_stop()` turns true, checked
    twice a second), then `on_stop()` before the tabs leave the bus (Station.serve).
    Returns 0, or 2 when the address cannot be bound (said why)."""

    async def main() -> int:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            loop.add_signal_handler(sig, stop.set)

        async def watch():
            while extra_stop is not None and not stop.is_set():
                if extra_stop():
                    stop.set()
                await asyncio.sleep(0.5)

        watcher = asyncio.create_task(watch())
        try:
            await Station(config).serve(stop, on_ready, on_stop)
        except OSError as e:
            print(
                f"reentry station: cannot listen on {config.bind}:{config.port}: "
                f"{e.strerror or e} (--port P picks another; 0: any free port)",
                file=sys.stderr,
            )
            return 2
        finally:
            watcher.cancel()
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                loop.remove_signal_handler(sig)
        return 0

    return asyncio.run(main())


def print_urls(config: StationConfig, port: int) -> None:
    pilot, observer = urls(config, port)
    print(f"station: {pilot}", flush=True)
    print(f"  observers (watch only): {observer}", flush=True)


# -- `reentry station` -----------------------------------------------------------------
def main(args) -> int:
    try:
        eps = attach_endpoints(args)
        guidance_expected, autopilot_id = True, args.autopilot_id
        if not eps:
            doc = sessions.read(args.session)
            eps = sessions.connect_endpoints(doc)
            guidance_expected = "guidance" in doc["endpoints"]
            autopilot_id = doc.get("autopilot_id") or autopilot_id
    except sessions.SessionError as e:
        print(f"reentry station: {e}", file=sys.stderr)
        return 2
    why = cannot_listen(args.bind, args.port)
    if why is not None:
        print(f"reentry station: {why}", file=sys.stderr)
        return 2
    # a station's own ids (web-3fa-1, ...): another station on the session, or this one
    # restarted, never reuses one the sim has numbered controls from
    prefix = args.id_prefix or f"web-{secrets.token_hex(2)[:3]}"
    config = StationConfig(
        session=args.session,
        connect=tuple(eps),
        autopilot_id=autopilot_id,
        guidance_expected=guidance_expected,
        pilot_prefix=prefix,
        observer_prefix=f"{prefix}-observer",
        bind=args.bind,
        port=args.port,
        token=token_for(args.bind),
    )
    return run(config, on_ready=lambda port: print_urls(config, port))


def add_web_args(ap) -> None:
    """--port and --bind, for `reentry station` and `reentry fly --web`."""
    ap.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"the station's HTTP port (default {DEFAULT_PORT}; 0: any free port)",
    )
    ap.add_argument(
        "--bind",
        default="127.0.0.1",
        metavar="ADDR",
        help="the address to serve on (default 127.0.0.1: this machine only; any other "
        "address needs the token printed in the URL)",
    )


def add_args(ap) -> None:
    add_attach_args(ap)
    add_web_args(ap)
    ap.add_argument("--autopilot-id", default="autopilot", help="the session's standby autopilot")
    ap.add_argument(
        "--id-prefix",
        help="the tabs' pilot ids: PREFIX-1, PREFIX-2, ... (default web-XXX, XXX random)",
    )
