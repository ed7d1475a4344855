"""A live session in Foxglove: `reentry run --foxglove PORT` serves it on foxglove-sdk's
WebSocket server, and clients speaking Foxglove's protocol (subprotocol foxglove.sdk.v1,
with the `websockets` package) watch it. Real processes.

- the server advertises the MCAP's channels (our topics with their JSON schemas, and
  foxglove/vehicle, destination, footprint, events);
- a client subscribes and receives states equal, byte for byte, to the sim/state that an
  observer on the bus receives, every one of them in a stretch of the flight;
- a client that never reads and one that vanishes without a goodbye do not slow the
  session: the sim keeps its 50 Hz and the reading client keeps receiving every state.
"""

import asyncio
import json
import subprocess
import time

from contract import bus
from contract import messages as M
from flightlog import foxglove as fx
from tests.conftest import BIN
from tests.system.conftest import Observer
from tests.system.foxglove_client import channels, connect, free_port, read, subscribe


async def _watch(port):
    good = await connect(port)
    chans = await channels(good)
    subs = await subscribe(good, chans, ["sim/state", "foxglove/vehicle", "foxglove/events"])
    got: list = []
    await read(good, subs, got, 1.5)
    # a client that never reads, and one that vanishes without closing
    slow = await connect(port, stalled=True)
    slow_chans = await channels(slow)
    await subscribe(slow, slow_chans, list(slow_chans))
    gone = await connect(port)
    gone_chans = await channels(gone)
    await subscribe(gone, gone_chans, list(gone_chans))
    await asyncio.sleep(0.5)
    gone.transport.abort()
    t_slow = time.monotonic()
    await read(good, subs, got, 4.0)
    await good.close()
    slow.transport.abort()
    return chans, got, t_slow


def test_a_foxglove_client_watches_the_live_session(tmp_path):
    port, sid, ep = free_port(), f"fx-{int(time.time())}", bus.free_tcp_endpoint()
    run = subprocess.Popen(
        [BIN, "run", "lunar-return-capsule", "--clock", "realtime", "--session", sid]
        + ["--listen", ep, "--foxglove", str(port), "--wait-for", "observer", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    obs = None
    try:
        obs = Observer(sid, ep)
        chans, got, t_slow = asyncio.run(_watch(port))
        obs.command("stop")
        out, err = run.communicate(timeout=60)
    finally:
        if obs is not None:
            obs.close()
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 0, err[-3000:]
    assert json.loads(out.strip().splitlines()[-1])["nodes_failed"] == {}

    # the MCAP's channels, with their schemas
    st = chans["sim/state"]
    assert st["encoding"] == "json" and st["schemaEncoding"] == "jsonschema"
    assert json.loads(st["schema"]) == M.schema_of("sim/state")
    assert chans["foxglove/vehicle"]["schemaName"] == "foxglove.LocationFix"
    assert json.loads(chans["foxglove/events"]["schema"]) == fx.SCHEMAS["foxglove.Log"]

    # the states the client got are the bus's, byte for byte, and none is missing
    bus_states = {m.step: m for _, m in obs.of("sim/state") if m is not None}
    states = [(t, M.decode("sim/state", p)) for topic, _, t, p in got if topic == "sim/state"]
    assert len(states) > 150, len(states)  # about 5 s at 50 Hz, less the wait for t = 0
    for _, s in states:
        assert bus_states[s.step] == s
    steps = [s.step for _, s in states]
    assert steps == list(range(steps[0], steps[0] + len(steps))), "a state was lost"
    fixes = [json.loads(p) for topic, _, _, p in got if topic == "foxglove/vehicle"]
    assert fixes and {"latitude", "longitude", "altitude"} <= set(fixes[-1])

    # with a client that never reads and one gone: the reading client still gets 50 Hz,
    # and so does the bus (the sim's own clock)
    after = [(t, s) for t, s in states if t > t_slow + 1.0]
    rate = (len(after) - 1) / (after[-1][0] - after[0][0])
    assert rate > 40.0, f"{rate:.1f} states/s to the reading client"
    status = [m for _, m in obs.of("sim/status") if m is not None][-1]
    assert status.real_time_factor > 0.95, status
    print(f"foxglove: {rate:.1f} states/s to the reading client beside a stalled and a gone one")
