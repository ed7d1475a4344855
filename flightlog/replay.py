"""`reentry replay`: a flight log into Rerun, or back onto the bus.

    reentry replay FILE.mcap --rrd OUT | --viewer spawn|web|URL
    reentry replay FILE.mcap --bus [--speed N|max] [--session ID] [--loop]
                   [--timing sim|wall] [--paused] [--wait-for ROLES] [--listen EP] [--connect EP]
                   [--router EP]

Into Rerun: every message, in the order the recorder received it, through
`views.FlightViews` — the recorder's own view code — so the replayed recording
has the live one's entities and rows. As fast as it goes (the viewer's
timeline plays it back).

Onto the bus: every topic of contract.messages is published again under
`reentry/<session>/` (default session `replay-<recorded session>`, so that a
replay never steers a live session of the same name), and the sim/scenario
queryable answers with the recorded scenario, so a console or any node can
join as it would a live session. The replayer is a zenoh peer that listens
(it prints its endpoint: `--connect` there) and holds the liveliness token
`alive/replay/<id>`.

Timing: `--timing sim` (default) paces by sim time: the clock advances with
the sim/state times (a reset, where sim time goes back, costs no time; a pause,
where it stands still, is skipped), every other message goes out right after
the state before it. `--timing wall` paces by the recorded receive times
(publish_time): the session as it happened, pauses included — for a lockstep
session, as fast as it ran. `--speed N` divides the delays (N > 0); `max`
sends as fast as the bus takes it.

Pause and resume: a `sim/command` on the replayed session (`pause`, `resume`,
`step` = on to the next sim/state, `stop`; any pilot_id: a replay steers
nothing) from any other peer — a console's pause key, or a test — or, when
stdin is a pipe or the terminal in the foreground, a line on stdin (Enter
toggles; p, r, s, q). The replayer ignores its own republished sim/commands
(subscribed remote-only). `--paused` starts paused; `--wait-for observer,...`
starts once nodes of these roles hold a liveliness token on the session.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import stat
import sys
import threading
import time
import uuid

import zenoh

from contract import bus
from contract import messages as m
from contract.node import Node, NodeConfig
from flightlog import views
from flightlog.logtool import Flight, LogError, load


# -- into Rerun ------------------------------------------------------------------------------
def to_rerun(
    fl: Flight,
    rrd: str | None = None,
    viewer: str | None = None,
    say=print,
    recording_id: str | None = None,
    linger: bool | None = None,
) -> dict:
    """Feed the log to the live view code; returns counts and seconds."""
    t0 = time.perf_counter()
    rid = recording_id or f"{fl.session or 'session'}-replay"
    out = views.open_output(rid, rrd=rrd, viewer=viewer, say=say)
    if out is None:
        raise LogError(
            "no Rerun output: the native viewer could not be spawned "
            "(no display?); use --viewer web or --rrd"
        )
    fv = views.FlightViews(out.rec, live=out.live)
    n = 0
    last_state_t = 0
    try:
        for topic, _, _, msg in fl.records:
            # as the recorder: messages without t_ns are at the last state's sim time
            t_ns = getattr(msg, "t_ns", None)
            if topic == "sim/state":
                last_state_t = t_ns
            fv.log(topic, msg, last_state_t if t_ns is None else t_ns)
            n += 1
        fv.close()
        seconds = time.perf_counter() - t0
        if out.child is not None and (linger if linger is not None else True):
            say(f"replayed {n} messages; the viewer keeps serving at {out.address} until Ctrl-C")
            try:
                while out.child.poll() is None:
                    time.sleep(0.5)
            except KeyboardInterrupt:
                pass
    finally:
        out.close()
    return {"messages": n, "seconds": seconds}


# -- onto the bus ----------------------------------------------------------------------------
def schedule(fl: Flight, timing: str = "sim") -> list[tuple[str, float, bytes]]:
    """(topic, offset in seconds of log time, payload) of every message but sim/scenario,
    in file order; offsets never decrease (see the module doc for the two timings)."""
    out = []
    pos = 0.0
    prev = None
    for topic, _, pub_ns, msg in fl.records:
        if topic == "sim/scenario":
            continue
        if timing == "sim":
            if topic == "sim/state":
                if prev is not None and msg.t_ns > prev:
                    pos += (msg.t_ns - prev) * 1e-9
                prev = msg.t_ns
        else:
            if prev is None:
                prev = pub_ns
            pos = max(pos, (pub_ns - prev) * 1e-9)
        out.append((topic, pos, m.encode(msg)))  # current schema: upgraded if it was old
    return out


def parse_speed(text: str) -> float:
    """'max' → inf; a number > 0; ValueError otherwise."""
    if text.strip().lower() in ("max", "inf"):
        return math.inf
    v = float(text)
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"--speed {text!r}: expected a number > 0, or max")
    return v


class BusReplay:
    """Publishes a schedule on a zenoh session, paced, pausable."""

    def __init__(
        self,
        fl: Flight,
        session: str,
        *,
        speed: float = 1.0,
        loop: bool = False,
        timing: str = "sim",
        listen=(),
        connect=(),
        wait_for=(),
        wait_timeout_s: float = 30.0,
        paused: bool = False,
        node_id: str | None = None,
        say=print,
    ):
        self.fl = fl
        self.session = session
        self.speed = speed
        self.loop = loop
        self.items = schedule(fl, timing)
        self.listen = list(listen) or [bus.free_tcp_endpoint()]
        self.connect = list(connect)
        self.wait_for = [r for r in wait_for if r]
        self.wait_timeout_s = wait_timeout_s
        self.node_id = node_id or f"replay-{os.getpid()}"
        self.say = say
        self.sent = 0
        self.passes = 0
        self._cv = threading.Condition()
        self._paused = paused
        self._stepping = False
        self._stop = False
        self._pos = 0.0  # log seconds at _wall (frozen while paused)
        self._sent_offset = 0.0  # log seconds of the last message sent
        self._wall = time.monotonic()
        self._z = None

    # -- control (any thread) -----------------------------------------------------------
    def _position(self, now: float) -> float:
        if self._paused and not self._stepping:
            return self._pos
        if math.isinf(self.speed):  # unpaced: as far as it got
            return self._sent_offset
        return self._pos + (now - self._wall) * self.speed

    def command(self, action: str) -> None:
        with self._cv:
            now = time.monotonic()
            if action == "pause" and not self._paused:
                self._pos, self._wall, self._paused = self._position(now), now, True
                self.say(f"replay: paused at {self._pos:.2f} s")
            elif action == "resume" and self._paused:
                self._wall, self._paused, self._stepping = now, False, False
                self.say(f"replay: resumed at {self._pos:.2f} s")
            elif action == "step" and self._paused:
                self._stepping = True
            elif action == "stop":
                self._stop = True
            self._cv.notify_all()

    def stop(self) -> None:
        self.command("stop")

    def _on_command(self, sample) -> None:
        try:
            cmd = m.decode("sim/command", sample.payload.to_bytes())
        except m.MessageError:
            return
        if cmd.action in ("pause", "resume", "step", "stop"):
            self.command(cmd.action)

    def _stdin_loop(self) -> None:
        keys = {
            "": None,
            "p": "pause",
            "pause": "pause",
            "r": "resume",
            "resume": "resume",
            "s": "step",
            "step": "step",
            "q": "stop",
            "quit": "stop",
            "stop": "stop",
        }
        for line in sys.stdin:
            k = line.strip().lower()
            if k not in keys:
                self.say("replay: keys: Enter toggles pause; p pause, r resume, s step, q stop")
                continue
            action = keys[k] or ("resume" if self._paused else "pause")
            self.command(action)
            if action == "stop":
                return

    # -- the loop ------------------------------------------------------------------------
    def open(self) -> None:
        self._node = Node(
            NodeConfig(
                role="replay",
                node_id=self.node_id,
                session=self.session,
                listen=tuple(self.listen),
                connect=tuple(self.connect),
                status=False,
                watch_sim=False,
                signals=False,
            )
        ).open()
        z = self._z = self._node.z
        block = zenoh.CongestionControl.BLOCK
        self._pubs = {
            name: z.declare_publisher(
                t.key(self.session),
                congestion_control=block,
                reliability=zenoh.Reliability.RELIABLE,
            )
            for name, t in m.TOPICS.items()
            if name != "sim/scenario"
        }
        self._sub = z.declare_subscriber(
            m.TOPICS["sim/command"].key(self.session),
            self._on_command,
            allowed_origin=zenoh.Locality.REMOTE,
        )
        if self.fl.scenario is not None:
            payload = m.encode(self.fl.scenario)
            self._queryable = z.declare_queryable(
                m.TOPICS["sim/scenario"].key(self.session), lambda q: q.reply(q.key_expr, payload)
            )
        self._node.announce()

    def _wait_for_roles(self) -> bool:
        deadline = time.monotonic() + self.wait_timeout_s
        for role in self.wait_for:
            key = f"{m.PREFIX}/{self.session}/alive/{role}/*"
            while True:
                if any(r.ok is not None for r in self._z.liveliness().get(key, timeout=0.5)):
                    break
                if time.monotonic() > deadline or self._stop:
                    return False
                time.sleep(0.05)
        time.sleep(0.1)  # let their subscriptions reach us
        return True

    def _wait_until(self, offset: float) -> bool:
        """Block until the replay clock reaches `offset`; False if stopped."""
        with self._cv:
            while not self._stop:
                if math.isinf(self.speed) and not (self._paused and not self._stepping):
                    return True
                now = time.monotonic()
                pos = self._position(now)
                if self._paused and not self._stepping:
                    self._cv.wait(0.1)
                    continue
                if self._stepping or pos >= offset:
                    return True
                self._cv.wait(min((offset - pos) / self.speed, 0.05))
            return False

    def _play_once(self) -> bool:
        with self._cv:
            self._pos, self._wall = 0.0, time.monotonic()
        for topic, offset, payload in self.items:
            if not self._wait_until(offset):
                return False
            self._pubs[topic].put(payload)
            self.sent += 1
            self._sent_offset = offset
            if self._stepping and topic == "sim/state":
                with self._cv:  # one state on: paused again there
                    self._stepping = False
                    self._pos, self._wall = offset, time.monotonic()
        return True

    def run(self) -> int:
        if self.wait_for and not self._wait_for_roles():
            self.say(
                f"replay: no {', '.join(self.wait_for)} joined session "
                f"{self.session!r} within {self.wait_timeout_s:g} s",
                file=sys.stderr,
            )
            return 3
        t0 = time.perf_counter()
        while True:
            done = self._play_once()
            self.passes += 1
            if not done or not self.loop:
                break
            self.say(f"replay: pass {self.passes} done; again")
        self.elapsed_s = time.perf_counter() - t0
        time.sleep(0.2)  # let the last samples leave before the session closes
        return 0

    def close(self) -> None:
        if self._z is not None:
            self._node.close()
            self._z = None


def _stdin_usable() -> bool:
    """A pipe, or the terminal with us in its foreground (reading it in the background
    would stop the process with SIGTTIN)."""
    try:
        fd = sys.stdin.fileno()
        mode = os.fstat(fd).st_mode
        if stat.S_ISFIFO(mode):
            return True
        return os.isatty(fd) and os.tcgetpgrp(fd) == os.getpgrp()
    except (OSError, ValueError, AttributeError):
        return False


# -- the command -----------------------------------------------------------------------------
def _say_where(rp, session: str) -> None:
    """Where others join the replayed session: its router, or the replayer's listener."""
    router = bus.router_endpoint()
    if router:
        _say(
            f"replay: a client of the router at {router}  (e.g. reentry console "
            f"--session {session} --router {router})"
        )
    else:
        _say(
            f"replay: listening on {' '.join(rp.listen)}  (e.g. reentry console --session "
            f"{session} --connect {rp.listen[0]})"
        )


def add_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("file", help="flight log (.mcap) written by `reentry record`")
    ap.add_argument("--rrd", metavar="OUT", help="write the Rerun views of the log to this .rrd")
    ap.add_argument(
        "--viewer",
        metavar="spawn|web|URL",
        help="show the Rerun views: spawn the native viewer, serve the web viewer "
        "on 127.0.0.1 (until Ctrl-C), or send to a rerun+http://…/proxy URL",
    )
    ap.add_argument(
        "--bus", action="store_true", help="republish every topic on zenoh with the recorded timing"
    )
    ap.add_argument("--speed", default="1", help="bus: N times the recorded pace, or max")
    ap.add_argument(
        "--timing",
        choices=("sim", "wall"),
        default="sim",
        help="bus: pace by sim time (default) or by the recorded receive times",
    )
    ap.add_argument("--loop", action="store_true", help="bus: start over at the end, until stopped")
    ap.add_argument(
        "--paused",
        action="store_true",
        help="bus: start paused (resume: sim/command resume, or Enter)",
    )
    ap.add_argument(
        "--wait-for",
        default="",
        help="bus: roles to wait for before the first message, e.g. observer,pilot",
    )
    ap.add_argument("--wait-timeout-s", type=float, default=30.0)
    ap.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="bus: zenoh endpoint to listen on (default: a free loopback port)",
    )
    ap.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="bus: zenoh endpoint to connect to (repeatable)",
    )
    bus.add_router_arg(ap)
    ap.add_argument(
        "--session", help="bus: session id to publish under (default replay-<recorded session>)"
    )
    ap.add_argument("--id", dest="node_id", help="bus: replayer id in its liveliness token")


def _say(text: str, file=None) -> None:
    print(text, file=file or sys.stdout, flush=True)


def main(args: argparse.Namespace) -> int:
    def fail(msg):
        print(f"reentry replay: {msg}", file=sys.stderr)
        return 2

    if not (args.rrd or args.viewer or args.bus):
        return fail("say where to: --rrd OUT, --viewer spawn|web|URL, or --bus")
    if args.bus and (args.rrd or args.viewer):
        return fail("--bus replays onto zenoh; --rrd / --viewer into Rerun: one at a time")
    viewer = args.viewer
    if (
        viewer
        and viewer not in ("spawn", "web")
        and not viewer.startswith(("rerun://", "rerun+http://", "rerun+https://"))
    ):
        return fail(
            f"--viewer {viewer!r}: expected spawn, web or a rerun+http://host:port/proxy URL"
        )
    if args.rrd:
        d = os.path.dirname(os.path.abspath(args.rrd))
        if not os.path.isdir(d):
            return fail(f"--rrd {args.rrd}: no directory {d}")
    try:
        speed = parse_speed(args.speed)
    except ValueError:
        return fail(f"--speed {args.speed!r}: expected a number > 0, or max")
    try:
        fl = load(args.file)
    except LogError as e:
        return fail(str(e))
    for n in fl.notes():
        _say(f"replay: note: {n}", file=sys.stderr)
    if not args.bus:

        def interrupt(*_):
            raise KeyboardInterrupt

        # SIGTERM as Ctrl-C: the web viewer child must go with us
        previous = signal.signal(signal.SIGTERM, interrupt)
        try:
            r = to_rerun(fl, rrd=args.rrd, viewer=viewer, say=_say)
        except LogError as e:
            return fail(str(e))
        except KeyboardInterrupt:
            return 130
        finally:
            signal.signal(signal.SIGTERM, previous)
        _say(
            f"replayed {r['messages']} messages into Rerun in {r['seconds']:.2f} s"
            + (f" → {args.rrd}" if args.rrd else "")
        )
        return 0

    session = args.session or f"replay-{fl.session or uuid.uuid4().hex[:8]}"
    rp = BusReplay(
        fl,
        session,
        speed=speed,
        loop=args.loop,
        timing=args.timing,
        listen=args.listen,
        connect=args.connect,
        wait_for=args.wait_for.split(","),
        wait_timeout_s=args.wait_timeout_s,
        paused=args.paused,
        node_id=args.node_id,
        say=_say,
    )
    previous = {
        sig: signal.signal(sig, lambda *a: rp.stop()) for sig in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        rp.open()
        span = rp.items[-1][1] if rp.items else 0.0
        _say(
            f"replay {fl.path}: {len(rp.items)} messages, {span:.1f} s of "
            f"{args.timing} time → session {session!r} at speed {args.speed}"
            + (", looping" if args.loop else "")
            + (", paused" if args.paused else "")
        )
        _say_where(rp, session)
        _say(
            "replay: pause/resume/step/stop: sim/command on the session"
            + (", or Enter / p r s q on stdin" if _stdin_usable() else "")
        )
        if _stdin_usable():
            threading.Thread(target=rp._stdin_loop, name="replay-stdin", daemon=True).start()
        code = rp.run()
    finally:
        rp.close()
        for sig, h in previous.items():
            signal.signal(sig, h)
    if code == 0:
        _say(f"replayed {rp.sent} messages in {rp.elapsed_s:.2f} s ({rp.passes} pass(es))")
    return code


if __name__ == "__main__":
    _ap = argparse.ArgumentParser(
        prog="reentry replay",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_args(_ap)
    sys.exit(main(_ap.parse_args()))
