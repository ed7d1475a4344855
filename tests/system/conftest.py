"""Real processes on a real zenoh network (loopback), for the system tests."""

import asyncio
import os
import re
import signal
import subprocess
import sys
import threading
import time
import uuid

import pytest

from contract import bus
from contract import messages as M


def until(pred, timeout=10.0, poll_s=0.01):
    """pred()'s first truthy value within timeout seconds, else None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(poll_s)
    return None


def wait_for(pred, timeout, what):
    """until(), or an AssertionError that says what did not come."""
    v = until(pred, timeout)
    if not v:
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
    return v


class Proc:
    """A node process; killed at the end of the test whatever happens."""

    def __init__(self, *args, stdout=subprocess.PIPE):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.p = subprocess.Popen(
            [sys.executable, "-m", *args], stdout=stdout, stderr=subprocess.PIPE, env=env
        )

    def wait(self, timeout):
        out, err = self.p.communicate(timeout=timeout)
        self.out = (out or b"").decode()
        self.err = (err or b"").decode()
        return self.p.returncode

    def kill(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()


@pytest.fixture
def procs():
    started = []

    def start(*args, **kw):
        pr = Proc(*args, **kw)
        started.append(pr)
        return pr

    yield start
    for pr in started:
        pr.kill()


class Output:
    """A process's output lines, read as they come."""

    def __init__(self, stream):
        self.lines: list[str] = []
        self._t = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._t.start()

    def _read(self, stream):
        for line in iter(stream.readline, b""):
            self.lines.append(line.decode(errors="replace"))

    def find(self, pattern: str) -> str | None:
        for line in self.lines:
            m = re.search(pattern, line)
            if m:
                return m.group(1)
        return None

    def text(self) -> str:
        return "".join(self.lines)

    def all(self, timeout=30.0) -> str:
        """Everything, once the process has closed its end (or after timeout s)."""
        self._t.join(timeout)
        return self.text()


def interrupt(p, timeout=30.0) -> None:
    """Ctrl-C to a process started with start_new_session, and wait for it; its whole
    group killed if it has not ended within timeout s."""
    if p.poll() is not None:
        return
    p.send_signal(signal.SIGINT)
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()


async def station_frames(ws, timeout=60.0):
    """The frames a station sends a tab on WebSocket `ws`, each answered as the page
    answers what it draws; AssertionError once timeout s have passed in all."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        assert left > 0, f"the station's frames for {timeout:g} s and no end"
        m = await asyncio.wait_for(ws.receive_json(), left)
        if m.get("type") == "frame":
            await ws.send_json({"t": "ack", "seq": m["seq"]})
            yield m


def said_once(msgs: list) -> list:
    """The messages without those equal to the one before them: a lockstep sim says a
    state again when no answer came within a second (under load: a slow first answer),
    and its pilot answers it again with the same control. The flight is the same."""
    return [m for i, m in enumerate(msgs) if i == 0 or m != msgs[i - 1]]


# the node processes of a launcher (reentry.launch.NODE_MODULES), by their command line
NODES = (
    r"-m (simnode\.sim|flightlog\.recorder|flightlog\.live|guidance_node\.node|pilot_node\.node) "
)


def nodes_left(session):
    """The pids of the session's node processes still running."""
    r = subprocess.run(
        ["pgrep", "-f", "--", NODES + f".*{session}"], capture_output=True, text=True
    )
    assert r.returncode in (0, 1), r.stderr
    return r.stdout.split()


class Observer:
    """A test's own zenoh peer: records every message of a session, in order,
    and holds a liveliness token of role 'observer' (the sim can wait for it)."""

    def __init__(self, session, connect, zenoh_config=None, listen=None, token=True, mode=None):
        """mode "client": a client of the router in `connect` (else the process's mode)."""
        import zenoh

        self.session = session
        self.z = bus.open_session(
            listen=listen,
            connect=[connect] if isinstance(connect, str) else connect,
            zenoh_config=zenoh_config,
            mode=mode,
        )
        self.lock = threading.Lock()
        self.msgs: list[tuple[float, str, object]] = []
        # not its own puts: what it hears came over a link
        self.sub = self.z.declare_subscriber(
            f"{M.PREFIX}/{session}/**", self._on, allowed_origin=zenoh.Locality.REMOTE
        )
        self.token = (
            self.z.liveliness().declare_token(M.alive_key(session, "observer", "test"))
            if token
            else None
        )

    def _on(self, sample):
        key = M.topic_of_key(sample.key_expr)
        if key is None or key[1] not in M.TOPICS:
            return
        try:
            msg = M.decode(key[1], sample.payload.to_bytes())
        except M.MessageError:
            msg = None
        with self.lock:
            self.msgs.append((time.monotonic(), key[1], msg))

    def of(self, topic):
        with self.lock:
            return [(t, m) for t, tp, m in self.msgs if tp == topic]

    _cmd_seq = 0

    def command(self, action, pilot_id="operator", **kw):
        """A sim/command from this peer, numbered as a console numbers them."""
        self._cmd_seq += 1
        self.put(
            "sim/command",
            M.make(M.SimCommand, action=action, pilot_id=pilot_id, seq=self._cmd_seq, **kw),
        )

    def put(self, topic, msg):
        self.z.put(M.TOPICS[topic].key(self.session), M.encode(msg))

    def close(self):
        if self.token is not None:
            self.token.undeclare()
        self.z.close()


@pytest.fixture
def session_net():
    """(session id, loopback endpoint the sim will listen on)."""
    return f"t-{uuid.uuid4().hex[:8]}", bus.free_tcp_endpoint()
