"""`reentry fly SCENARIO --web --router EP --foxglove PORT`: a person's flight from a
browser, its nodes clients of a router that runs already, served live to Foxglove too.
Real processes; the tab and the Foxglove client speak their protocols (aiohttp's
WebSocket, `websockets`), no browser (tests/system/test_station_web.py has one).

- the first tab is pilot-1 and holds control; a key it sends moves the commanded α on
  the bus, as the test's own client of the router hears it;
- a Foxglove client is advertised the session's channels and receives its states;
- Ctrl-C stops every node: exit 0, none left running.
"""

import asyncio
import os
import signal
import subprocess
import time
import uuid

import aiohttp

from contract import bus
from contract import messages as M
from tests.conftest import BIN
from tests.system import foxglove_client as fox
from tests.system.conftest import (
    Observer,
    Output,
    interrupt,
    nodes_left,
    station_frames,
    until,
    wait_for,
)


async def _fly_a_key(ws_url, obs):
    """The tab's first frame with a state, then one α key; whether the sim flies the
    commanded α it asks for within 15 s, as the bus says (the tab answering its frames
    meanwhile)."""
    async with aiohttp.ClientSession() as http, http.ws_connect(ws_url) as ws:
        first = None
        async for f in station_frames(ws, timeout=90.0):
            if first is None:
                if f["state"] is not None and f["role"] == "PILOT":
                    first, t_key = f, time.monotonic()
                    a0 = first["state"]["alpha_cmd_deg"]
                    await ws.send_json({"t": "key", "action": "alpha", "steps": 1})
                continue
            st = [s for _, s in obs.of("sim/state") if s is not None]
            moved = bool(st) and abs(st[-1].alpha_cmd_deg - (a0 + 0.5)) < 1e-9
            if moved or time.monotonic() > t_key + 15.0:
                return first, a0, moved


async def _foxglove_states(port):
    ws = await fox.connect(port)
    try:
        chans = await fox.channels(ws)
        subs = await fox.subscribe(ws, chans, ["sim/state"])
        got: list = []
        await fox.read(ws, subs, got, 2.0)
        return chans, got
    finally:
        await ws.close()


def test_fly_from_a_browser_through_a_router_and_live_into_foxglove(tmp_path):
    ep = bus.free_tcp_endpoint()
    session = f"flyrt-{uuid.uuid4().hex[:6]}"
    fox_port = fox.free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1", REENTRY_RUNTIME_DIR=str(tmp_path / "run"))
    env.pop(bus.ROUTER_ENV, None)
    router = subprocess.Popen(
        [BIN, "router", "--listen", ep],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        start_new_session=True,
    )
    fly = obs = None
    try:
        assert f"listening on {ep}" in router.stdout.readline()
        fly = subprocess.Popen(
            [BIN, "fly", "etkin-glider-earth", "--web", "--port", "0", "--no-rrd"]
            + ["--router", ep, "--foxglove", str(fox_port), "--session", session]
            + ["--out", str(tmp_path / "out")],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
        out = Output(fly.stdout)
        url = until(lambda: out.find(r"station: (http://\S+/)\s*$"), 90, 0.1)
        assert url, "no station URL printed:\n" + out.text()[-3000:]
        obs = Observer(session, [ep], mode="client")
        first, a0, moved = asyncio.run(_fly_a_key(url + "ws", obs))
        assert first["me"] == "pilot-1", first
        assert moved, (a0, [s.alpha_cmd_deg for _, s in obs.of("sim/state") if s][-3:])
        chans, got = asyncio.run(_foxglove_states(fox_port))
        assert {"sim/state", "foxglove/vehicle"} <= set(chans)
        states = [M.decode("sim/state", p) for topic, _, _, p in got if topic == "sim/state"]
        assert len(states) > 10, len(states)
        fly.send_signal(signal.SIGINT)
        assert fly.wait(timeout=90) == 0, out.text()[-3000:]
        wait_for(lambda: nodes_left(session) == [], 30, "every node of the session to end")
    finally:
        if obs is not None:
            obs.close()
        for p in (fly, router):
            if p is not None:
                interrupt(p)
