"""A session through `reentry router`: every node a zenoh client of the router
(`--router EP`), nothing listening but the router. Real processes.

- with the credentials of `reentry secure-setup`, the router enforces the ACL on each
  client's certificate: a client of another role (guidance) or an observer sends a
  pilot/control, the router drops it (the sim never sees it: it rejects nothing) and
  counts it in its node/status as `pilot/control acl_denied:<role>`;
- the authorised pilot flies through the router, and a client without a certificate
  cannot link at all;
- a node pointed at a router that is not there says so in one line and gives up.
"""

import asyncio
import json
import os
import signal
import subprocess
import sys
import time

from contract import bus
from contract import messages as M
from tests.conftest import BIN
from tests.system.conftest import Observer, interrupt, station_frames, wait_for

SPOOF_BANK = 77.0


def _spoof(peer, n, seq0):
    for i in range(n):
        peer.put(
            "pilot/control",
            M.make(
                M.PilotControl,
                pilot_id="pilot-1",
                seq=seq0 + i,
                alpha_deg=10.0,
                bank_deg=SPOOF_BANK,
            ),
        )
        time.sleep(0.02)


def _router_status(obs, session):
    got = [m for _, m in obs.of("node/status") if m is not None and m.role == "router"]
    return got[-1] if got else None


def test_the_router_enforces_the_acl_on_each_clients_certificate(tmp_path, monkeypatch):
    creds = tmp_path / "creds"
    r = subprocess.run(
        [BIN, "secure-setup", str(creds)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    assert (creds / "router.json5").is_file()
    ep = bus.free_tcp_endpoint().replace("tcp/", "tls/")
    session = "rt"
    router = subprocess.Popen(
        [BIN, "router", "--listen", ep, "--zenoh-config", str(creds / "router.json5")]
        + ["--session", session],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    run = obs = intruders = None
    try:
        line = router.stdout.readline()
        assert f"listening on {ep}" in line and "access control on" in line, line
        run = subprocess.Popen(
            [BIN, "run", "etkin-glider-earth", "--clock", "scaled:2", "--session", session]
            + ["--secure", str(creds), "--router", ep, "--wait-for", "observer", "--json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        monkeypatch.setenv(bus.ROUTER_ENV, ep)
        obs = Observer(session, [], zenoh_config=str(creds / "observer.json5"))
        wait_for(lambda: len(obs.of("sim/state")) > 20, 60, "states through the router")
        wait_for(lambda: _router_status(obs, session), 10, "the router's node/status")
        intruders = {
            "guidance": Observer(
                session, [], zenoh_config=str(creds / "guidance.json5"), token=False
            ),
        }
        time.sleep(0.5)
        _spoof(intruders["guidance"], 15, 10**9)
        _spoof(obs, 5, 2 * 10**9)
        time.sleep(1.0)

        # nothing of theirs reached anyone: not the observer, not the sim
        assert not [m for _, m in obs.of("pilot/control") if m is not None and m.seq >= 10**9]
        states = [m for _, m in obs.of("sim/state")]
        assert not any(s.bank_cmd_deg == SPOOF_BANK for s in states)
        # ... and the real pilot's controls did, through the router
        assert len([m for _, m in obs.of("pilot/control") if m is not None]) > 20
        assert obs.of("sim/status")[-1][1].controls_rejected == 0
        # the router dropped them, and counted each, by role
        wait_for(
            lambda: (
                _router_status(obs, session).rejected_by_reason.get(
                    "pilot/control acl_denied:guidance", 0
                )
                >= 15
            ),
            5,
            "the router's count of guidance's dropped controls",
        )
        st = _router_status(obs, session)
        assert st.rejected_by_reason.get("pilot/control acl_denied:observer") == 5, st
        assert st.rejected_by_reason["pilot/control acl_denied:guidance"] == 15, st

        # the console's stop goes through (an observer's command would not)
        console = Observer(session, [], zenoh_config=str(creds / "console.json5"), token=False)
        intruders["console"] = console
        time.sleep(0.5)
        console.command("stop")
        out, err = run.communicate(timeout=60)
        assert run.returncode == 0, err
    finally:
        for p in [obs, *(intruders or {}).values()]:
            if p is not None:
                p.close()
        for p in (run, router):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["nodes_failed"] == {}


def test_a_client_whose_router_does_not_answer_says_so_in_one_line():
    ep = bus.free_tcp_endpoint()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.run(
        [sys.executable, "-c", PROBE, ep],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert lines[0] == f"waiting for the zenoh router at {ep} ...", lines
    assert lines[-1] == f"reentry guidance: no zenoh router answered at {ep} within 2 s", lines
    assert "Traceback" not in p.stderr


# the guidance node's command line with the router's wait cut to 2 s
PROBE = """
import sys
from contract import bus
from reentry import cli
bus.ROUTER_WAIT_S = 2.0
sys.exit(cli.main(["guidance", "--session", "nobody", "--router", sys.argv[1]]))
"""


def test_a_station_on_another_host_joins_a_secured_session_through_the_router(tmp_path):
    """`reentry station --router EP --zenoh-config console.json5` where no session file is
    (the host of the pilot, not of the sim): its tab gets the sim's states through the
    router, and the sim counts the tab among its pilots; Ctrl-C ends the station."""
    creds = tmp_path / "creds"
    r = subprocess.run(
        [BIN, "secure-setup", str(creds)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    ep = bus.free_tcp_endpoint().replace("tcp/", "tls/")
    session = "rt-station"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.pop(bus.ROUTER_ENV, None)
    elsewhere = dict(env, REENTRY_RUNTIME_DIR=str(tmp_path / "another-host"))
    procs = []

    def start(*args, e=env, out=subprocess.PIPE):
        p = subprocess.Popen(
            [BIN, *args],
            stdout=out,
            stderr=subprocess.STDOUT,
            text=True,
            env=e,
            start_new_session=True,
        )
        procs.append(p)
        return p

    obs = None
    try:
        router = start("router", "--listen", ep, "--zenoh-config", str(creds / "router.json5"))
        assert f"listening on {ep}" in router.stdout.readline()
        start(
            "run", "etkin-glider-earth", "--clock", "scaled:2", "--session", session,
            "--secure", str(creds), "--router", ep, "--wait-for", "observer",
            out=(tmp_path / "run.log").open("w"),
        )  # fmt: skip
        station = start(
            "station", "--session", session, "--router", ep, "--port", "0",
            "--zenoh-config", str(creds / "console.json5"), "--id-prefix", "far",
            e=elsewhere,
        )  # fmt: skip
        url = station.stdout.readline()
        assert url.startswith("station: http://127.0.0.1:"), url
        obs = Observer(session, [ep], zenoh_config=str(creds / "observer.json5"), mode="client")

        def pilots():
            st = [m for _, m in obs.of("sim/status") if m is not None]
            return st[-1].pilots if st else []

        # the tab is a pilot on the bus while its page is open
        frames = asyncio.run(_tab(url.split()[1] + "ws", lambda: "far-1" in pilots()))
        assert frames[0]["me"] == "far-1", frames[0]
        ts = [f["state"]["t_ns"] for f in frames]
        assert ts == sorted(ts) and ts[-1] > ts[0], ts
        assert "far-1" in pilots(), pilots()
        station.send_signal(signal.SIGINT)
        assert station.wait(timeout=30) == 0, station.stdout.read()
    finally:
        if obs is not None:
            obs.close()
        for p in reversed(procs):  # the station, the run (its nodes with it), the router
            interrupt(p)


async def _tab(ws_url, also):
    """Three frames with a sim/state that a tab of the station is sent, the tab kept
    open until `also()`."""
    import aiohttp

    got = []
    async with aiohttp.ClientSession() as http, http.ws_connect(ws_url) as ws:
        async for f in station_frames(ws):
            if f["state"] is not None:
                got.append(f)
            if len(got) >= 3 and also():
                return got
