"""Who may fly: a session with TLS links, user/password authentication
and the access-control list of `reentry secure-setup`, started by
`reentry run --secure`. Real processes; intruders are real zenoh peers.

- a peer without credentials (plain tcp, or tls without a certificate of the
  session's CA, or the right certificate with a wrong password) cannot open a
  link at all: nothing it sends arrives anywhere;
- a peer with valid credentials of another role (guidance) links, but the ACL
  drops its `pilot/control` and `sim/state` at every receiver;
- an observer sees everything and can command nothing;
- the authorised console can: its `sim/command` pause and stop take effect.
"""

import json
import os
import subprocess
import time

from contract import bus
from contract import messages as M
from tests.conftest import BIN
from tests.system.conftest import Observer, wait_for

SPOOF_BANK = 77.0


class Peer(Observer):
    """A zenoh peer with (or without) credentials: listens, and sends what an intruder would."""

    def __init__(self, connect, config=None, session="sec", listen=None):
        super().__init__(session, connect, zenoh_config=config, listen=listen, token=False)

    def of(self, topic):
        return [m for _, m in super().of(topic) if m is not None]

    def inject(self, n=20):
        """What an intruder would send: a spoofed control of the pilot that holds
        authority, a forged state, a pause."""
        for i in range(n):
            self.put(
                "pilot/control",
                M.make(
                    M.PilotControl,
                    pilot_id="pilot-1",
                    seq=10**9 + i,
                    alpha_deg=10.0,
                    bank_deg=SPOOF_BANK,
                ),
            )
            self.put("sim/state", M.make(M.SimState, **{**_forged_state(), "step": 10**6 + i}))
            self.put("sim/command", M.make(M.SimCommand, action="pause", pilot_id="operator"))
            time.sleep(0.02)


def _forged_state():
    from reentry.fuzz import sample

    d = sample("sim/state")
    d.pop("schema_version")
    return d


def test_only_credentialed_roles_fly_a_secure_session(tmp_path):
    creds = tmp_path / "creds"
    r = subprocess.run(
        [BIN, "secure-setup", str(creds)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    ep = bus.free_tcp_endpoint().replace("tcp/", "tls/")
    run = subprocess.Popen(
        [
            BIN,
            "run",
            "etkin-glider-earth",
            "--clock",
            "scaled:2",
            "--session",
            "sec",
            "--secure",
            str(creds),
            "--listen",
            ep,
            "--mcap",
            str(tmp_path / "sec.mcap"),
            "--json",
            "--wait-for",
            "observer",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    plain_ep = ep.replace("tls/", "tcp/")
    # a certificate of the right CA and role, but the wrong password
    bad_pw = json.loads((creds / "pilot.json5").read_text())
    bad_pw["transport"]["auth"]["usrpwd"]["password"] = "guessed"
    (tmp_path / "badpw.json5").write_text(json.dumps(bad_pw))
    # TLS that trusts the session's CA but shows no certificate of its own
    no_cert = json.loads((creds / "pilot.json5").read_text())
    for k in (
        "connect_private_key",
        "connect_certificate",
        "listen_private_key",
        "listen_certificate",
    ):
        no_cert["transport"]["link"]["tls"].pop(k)
    no_cert.pop("access_control")
    (tmp_path / "nocert.json5").write_text(json.dumps(no_cert))

    obs = intruders = console = None
    try:
        obs = Peer([ep], str(creds / "observer.json5"))
        tok = obs.z.liveliness().declare_token(M.alive_key("sec", "observer", "o"))
        wait_for(lambda: len(obs.of("sim/state")) > 20, 60, "states at the observer")
        intruders = {
            "plain_tcp": Peer([plain_ep]),
            "no_certificate": Peer(
                [ep], str(tmp_path / "nocert.json5"), listen=["tcp/127.0.0.1:0"]
            ),
            "wrong_password": Peer([ep], str(tmp_path / "badpw.json5")),
            "other_role": Peer([ep], str(creds / "guidance.json5")),
        }
        time.sleep(1.5)
        # only the peer with credentials got a link: it alone hears the session
        heard = {n: len(p.of("sim/state")) for n, p in intruders.items()}
        assert heard["other_role"] > 0, heard
        assert heard["plain_tcp"] == heard["no_certificate"] == heard["wrong_password"] == 0, heard
        for p in intruders.values():
            p.inject()
        obs.inject(5)  # an observer may watch, not command
        time.sleep(1.0)

        # nothing of theirs reached the observer, and the sim flew on unpaused with the
        # real pilot's commands
        assert not [m for m in obs.of("pilot/control") if m.seq >= 10**9]
        assert not [m for m in obs.of("sim/state") if m.step >= 10**6]
        states = obs.of("sim/state")
        assert not any(s.paused for s in states)
        assert not any(s.bank_cmd_deg == SPOOF_BANK for s in states)
        assert not [m for m in obs.of("sim/event") if m.event in ("pause", "command_rejected")]
        status = obs.of("sim/status")[-1]
        assert status.controls_rejected == 0, status.rejected_by_reason

        # the authorised console can command the session
        console = Peer([ep], str(creds / "console.json5"))
        time.sleep(1.0)
        console.put("sim/command", M.make(M.SimCommand, action="pause", pilot_id="operator"))
        wait_for(lambda: any(s.paused for s in obs.of("sim/state")), 10, "the console's pause")
        console.put("sim/command", M.make(M.SimCommand, action="stop", pilot_id="operator"))
        out, err = run.communicate(timeout=60)
        assert run.returncode == 0, err
        tok.undeclare()
    finally:
        for p in [obs, console, *(intruders or {}).values()]:
            if p is not None:
                p.close()
        if run.poll() is None:
            run.kill()
            run.wait()
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["nodes_failed"] == {}
    # the recorder (credentials of its own role) wrote the session, no intruder in it
    from flightlog.reader import read_mcap

    ctl = [m for _, _, m in read_mcap(str(tmp_path / "sec.mcap"), "pilot/control")]
    assert ctl and not [m for m in ctl if m.seq >= 10**9]
    assert os.stat(tmp_path / "creds" / "passwords.txt").st_mode & 0o077 == 0
