"""The node skeleton (contract.node) on real zenoh sessions in this process: the token
after announce() and gone after the block, node/status published and counting refused
input, the sim/scenario fetch (answered, refused and counted, timed out), and the
signal handlers set inside the block and restored after it."""

import signal
import time
import uuid

import pytest
import zenoh

from contract import bus
from contract import messages as M
from contract.node import Node, NodeConfig


def _config(session, ep_listen, ep_connect=(), **kw):
    return NodeConfig(
        role=kw.pop("role", "guidance"),
        node_id=kw.pop("node_id", "n1"),
        session=session,
        listen=(ep_listen,),
        connect=tuple(ep_connect),
        **kw,
    )


def _alive(z, session, role) -> list[str]:
    key = f"{M.PREFIX}/{session}/alive/{role}/*"
    return [str(r.ok.key_expr) for r in z.liveliness().get(key, timeout=1.0) if r.ok is not None]


@pytest.fixture
def peer():
    """A plain zenoh peer, as another node of the session would be."""
    ep = bus.free_tcp_endpoint()
    z = bus.open_session([ep], [])
    yield ep, z
    z.close()


def _until(pred, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_token_status_and_refused_input(peer):
    ep, z = peer
    session = f"sk{uuid.uuid4().hex[:6]}"
    statuses = []
    sub = z.declare_subscriber(
        M.TOPICS["node/status"].key(session),
        lambda s: statuses.append(M.decode("node/status", s.payload.to_bytes())),
    )
    got = []
    with Node(_config(session, bus.free_tcp_endpoint(), [ep]), log=lambda m: None) as node:
        node.subscribe("sim/state", got.append)
        assert not _alive(z, session, "guidance")  # no token before announce()
        node.announce()
        assert _until(lambda: _alive(z, session, "guidance"))
        z.put(M.TOPICS["sim/state"].key(session), b"not json")
        assert _until(lambda: node.health.rejected == 1)
        assert _until(lambda: any(s.rejected == 1 for s in statuses))
        assert got == []
    assert _until(lambda: not _alive(z, session, "guidance"))  # the token went with the block
    last = statuses[-1]
    assert last.role == "guidance" and last.node_id == "n1"
    assert last.rejected == 1 and [k.split()[0] for k in last.rejected_by_reason] == ["sim/state"]
    sub.undeclare()


def test_scenario_answered_refused_and_timed_out(peer):
    ep, z = peer
    session = f"sk{uuid.uuid4().hex[:6]}"
    cfg = _config(session, bus.free_tcp_endpoint(), [ep], status=False)
    with Node(cfg, log=lambda m: None) as node:
        with pytest.raises(TimeoutError, match="no sim answered"):
            node.scenario(timeout_s=0.5)
    from simnode.scenario import load

    info = load("etkin-glider-earth").info(time.time_ns())
    answers = [b"{garbage", M.encode(info)]
    q = z.declare_queryable(
        M.TOPICS["sim/scenario"].key(session),
        lambda query: query.reply(
            query.key_expr, answers.pop(0) if len(answers) > 1 else answers[0]
        ),
    )
    with Node(cfg, log=lambda m: None) as node:
        got = node.scenario(timeout_s=10.0)
        assert got.name == "etkin-glider-earth" and got.rate_hz == info.rate_hz
        assert node.health.rejected == 1  # the garbage answer, counted
    q.undeclare()


def test_signals_stop_the_node_and_are_restored():
    before = signal.getsignal(signal.SIGTERM)
    session = f"sk{uuid.uuid4().hex[:6]}"
    cfg = NodeConfig(role="pilot", node_id="p", session=session, watch_sim=False, status=False)
    with Node(cfg) as node:
        assert signal.getsignal(signal.SIGTERM) != before
        signal.raise_signal(signal.SIGTERM)
        assert node.stop.wait(2.0)
        assert isinstance(node.z, zenoh.Session)
    assert signal.getsignal(signal.SIGTERM) == before
    assert node.z is None
    node.close()  # closing twice is harmless
