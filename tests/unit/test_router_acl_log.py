"""What `reentry router` counts as a message its access control dropped: the lines of
zenoh 1.10's access-control trace (`reentry.router.denied`), as measured here."""

from contract import messages as M
from reentry.router import denied

S = f"{M.PREFIX}/s"  # a session's keys

_HEAD = (
    "\x1b[2m2026-12-17T11:05:49.862679Z\x1b[0m \x1b[35mTRACE\x1b[0m rx-0 ThreadId(09) "
    "\x1b[2mzenoh::net::routing::interceptor::access_control\x1b[0m\x1b[2m:\x1b[0m "
    "ac5e3c79bff6d605c81ae9f3eec6a788 on Interface(lo)+CertCommonName({cn})+Username({cn})"
    "+Transport(Tls)+ac5e3c79bff6d605c81ae9f3eec6a788 "
)


def test_a_dropped_message_is_counted_with_the_senders_role_and_key():
    line = _HEAD.format(cn="observer") + f"is unauthorized to Put (ingress) on {S}/pilot/control"
    assert denied(line) == ("observer", f"{S}/pilot/control", "Put ingress")


def test_allowed_messages_and_cached_permissions_are_not_counted():
    allowed = _HEAD.format(cn="pilot") + f"is authorized to Put (ingress) on {S}/pilot/control"
    # at a link's start zenoh caches the permissions of a subscription's key
    cached = _HEAD.format(cn="sim") + f"is unauthorized to Put (ingress) on {S}"
    wildcard = _HEAD.format(cn="sim") + f"is unauthorized to Reply (ingress) on {S}/**"
    other = "2026-12-17T11:05:49Z  INFO zenoh::net::runtime: Zenoh can be reached at: tcp/..."
    assert [denied(x) for x in (allowed, cached, wildcard, other)] == [None] * 4


def test_a_sender_without_a_certificate_is_unknown():
    line = f"... 5db0 on Interface(lo)+Transport(Tcp)+5db0 is unauthorized to Put (ingress) on {S}/sim/state"
    assert denied(line) == ("unknown", f"{S}/sim/state", "Put ingress")
