"""Hosts for a test: Linux network namespaces joined by veth pairs to a middle one.

    with Hosts(["sim", "pilot", "obs"]) as hosts:     # and "router", the middle
        hosts.start("sim", "-m", "simnode.sim", ...)  # a process on that host
        hosts.ip("pilot")                             # its address
        hosts.link("pilot", up=False)                 # pull its cable

Each host is a namespace with one veth to the router's namespace, on its own /24
of 198.18.0.0/15 (RFC 2544's range for benchmark tests, routed nowhere): the
router is .1 on each, the host .2. Names carry the test's pid, so two runs never
share one. Leaving the block kills every process started here and deletes the
namespaces (their veths go with them), also when the test failed.

`unavailable()` says why namespaces cannot be made here (not root, no `ip`, no
netns support), or None.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import uuid

NET = "198.18"


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


def unavailable() -> str | None:
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    if os.geteuid() != 0:
        return "network namespaces need root"
    name = f"r16probe{os.getpid()}"
    r = _ip("netns", "add", name, check=False)
    if r.returncode != 0:
        return f"`ip netns add` failed: {r.stderr.strip()}"
    _ip("netns", "del", name, check=False)
    return None


class Hosts:
    def __init__(self, hosts: list[str]):
        tag = f"{os.getpid() % 100000}{uuid.uuid4().hex[:3]}"
        self.hosts = list(hosts)
        self.ns = {h: f"r16-{h}-{tag}" for h in ["router", *self.hosts]}
        self._tag = tag
        self.procs: list[subprocess.Popen] = []

    def ip(self, host: str) -> str:
        """The host's address (the router's address on the host's link: router_ip)."""
        return f"{NET}.{self.hosts.index(host) + 1}.2"

    def router_ip(self, host: str) -> str:
        return f"{NET}.{self.hosts.index(host) + 1}.1"

    def _veth(self, host: str) -> tuple[str, str]:
        i = self.hosts.index(host)
        return f"v{self._tag}r{i}", f"v{self._tag}h{i}"  # router's end, host's end

    def __enter__(self) -> "Hosts":
        try:
            for ns in self.ns.values():
                _ip("netns", "add", ns)
                _ip("-n", ns, "link", "set", "lo", "up")
            rns = self.ns["router"]
            for h in self.hosts:
                r_end, h_end = self._veth(h)
                # made in the router's namespace, then the host's end moved to the host
                _ip("-n", rns, "link", "add", r_end, "type", "veth", "peer", "name", h_end)
                _ip("-n", rns, "link", "set", h_end, "netns", self.ns[h])
                _ip("-n", rns, "addr", "add", f"{self.router_ip(h)}/24", "dev", r_end)
                _ip("-n", self.ns[h], "addr", "add", f"{self.ip(h)}/24", "dev", h_end)
                _ip("-n", rns, "link", "set", r_end, "up")
                _ip("-n", self.ns[h], "link", "set", h_end, "up")
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def link(self, host: str, up: bool) -> None:
        """Plug or pull the host's cable (its end of the veth)."""
        _ip("-n", self.ns[host], "link", "set", self._veth(host)[1], "up" if up else "down")

    def start(self, host: str, *args: str, stdout=subprocess.PIPE, stderr=subprocess.PIPE):
        """`python ARGS` on the host (the router's namespace for "router")."""
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        p = subprocess.Popen(
            ["ip", "netns", "exec", self.ns[host], sys.executable, *args],
            stdout=stdout,
            stderr=stderr,
            stdin=subprocess.DEVNULL,
            env=env,
        )
        self.procs.append(p)
        return p

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        self.procs.clear()
        for ns in self.ns.values():
            _ip("netns", "del", ns, check=False)
