"""The zenoh modes of `contract.bus.config`: a peer of the mesh by default, a client of
the router that `--router` names (listening on nothing, the router first), or a router;
and the launchers' `Mesh` with a router (every node its client, the router the one
endpoint others join)."""

import json

from contract import bus, sessions
from reentry.launch import Mesh


def _get(c, key):
    return json.loads(c.get_json(key))


def test_a_peer_by_default_listens_on_loopback(monkeypatch):
    monkeypatch.delenv(bus.ROUTER_ENV, raising=False)
    c = bus.config(connect=["tcp/127.0.0.1:7000"])
    assert _get(c, "mode") == "peer"
    assert _get(c, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert _get(c, "connect/endpoints") == ["tcp/127.0.0.1:7000"]


def test_with_a_router_named_a_node_is_its_client(monkeypatch):
    monkeypatch.setenv(bus.ROUTER_ENV, "tcp/198.51.100.10:7447")
    c = bus.config(listen=["tcp/127.0.0.1:7001"], connect=["tcp/198.51.100.11:7447"])
    assert _get(c, "mode") == "client"
    assert _get(c, "listen/endpoints") == []
    assert _get(c, "connect/endpoints") == ["tcp/198.51.100.10:7447", "tcp/198.51.100.11:7447"]


def test_a_router_listens_on_zenohs_port_everywhere(monkeypatch):
    monkeypatch.setenv(bus.ROUTER_ENV, "tcp/198.51.100.10:7447")  # not its own client
    c = bus.config(mode="router")
    assert _get(c, "mode") == "router"
    assert _get(c, "listen/endpoints") == [f"tcp/0.0.0.0:{bus.DEFAULT_ROUTER_PORT}"]
    assert _get(c, "connect/endpoints") == []


def test_a_mesh_with_a_router_makes_every_node_its_client():
    ep = "tcp/198.51.100.10:7447"
    mesh = Mesh(["sim", "recorder", "pilot"], router=ep)
    assert mesh.net("sim") == ["--router", ep] and mesh.peers("pilot") == [ep]
    doc = {"endpoints": mesh.session_endpoints()}
    assert sessions.connect_endpoints(doc) == [ep]
    assert {"sim", "recorder", "pilot", "router"} == set(doc["endpoints"])
