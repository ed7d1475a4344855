"""free_tcp_endpoint: ports for nodes to listen on, out of the way of outgoing links."""

import socket

from contract import bus


def test_listen_ports_are_outside_the_ephemeral_range_and_never_repeat():
    """Port 0's choice is an ephemeral port, which the kernel also gives to outgoing
    connections: between the check and a node's bind, a zenoh link being opened could
    take it. The ports handed out are outside that range, distinct, and bindable."""
    lo, hi = bus.ephemeral_range()
    eps = [bus.free_tcp_endpoint() for _ in range(200)]
    ports = [int(e.rsplit(":", 1)[1]) for e in eps]
    assert all(e.startswith("tcp/127.0.0.1:") for e in eps)
    assert len(set(ports)) == len(ports)
    assert not any(lo <= p <= hi for p in ports) and all(p >= 10_000 for p in ports)
    with socket.socket() as s:
        s.bind(("127.0.0.1", ports[-1]))


def test_a_port_in_use_is_not_handed_out(monkeypatch):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        monkeypatch.setattr(bus, "_listen_candidates", lambda: [taken, 23_456])
        monkeypatch.setattr(bus, "_HANDED_OUT", set())
        # (23456 could be in use on some machine: then the fallback, port 0's, is taken)
        ep = bus.free_tcp_endpoint()
        assert ep != f"tcp/127.0.0.1:{taken}"
