"""Who may fly: TLS, user/password authentication and an access-control list
for a session over a network (`reentry secure-setup DIR`).

What it writes in DIR:
- `ca.pem` (+ `ca.key`, keep it off the machines): a session CA;
- `<role>.pem` / `<role>.key`: a certificate per role, CN = the role, signed by
  the CA (mutual TLS: every link is `tls/...`, both ends show a certificate);
- `passwords.txt`: the user/password dictionary (`user:password` lines), one
  user per role, random passwords;
- `<role>.json5`: the zenoh configuration of a node of that role: its
  certificate, its user and password, the dictionary, and the ACL.

The ACL (zenoh access_control, default deny) is the same on every node and is
enforced by each node on what it receives (peers do not forward, so the
receiver is where a message is judged). Through a router (`reentry router
--zenoh-config DIR/router.json5`, nodes with `--router EP`) every message
arrives on the router's link, so the router judges it on the sending client's
certificate, and the nodes accept from the `router` subject what it forwards.
A subject is a role: its certificate's
CN (the user/password must also match to open a link). Allowed to publish:
- `sim`: `sim/state`, `sim/event`, `sim/status`, and the replies of the
  queryables `sim/scenario` and `sim/event`;
- `pilot`, `console`: `pilot/control` and `sim/command`;
- `guidance`: `guidance/*`;
- `router`: what it forwards (the topics above);
- every role: `node/status`, liveliness tokens, subscriptions, queries.
Everything else is refused: an `observer` may watch but publish nothing, and a
peer without credentials cannot open a link at all.

Nodes take the file with `--zenoh-config DIR/<role>.json5` (or the environment
variable REENTRY_ZENOH_CONFIG); `reentry run --secure DIR` hands each node its own.
Sources: zenoh 1.x manual, "Access Control" and "TLS authentication" (zenoh.io).
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
import secrets
import sys
from pathlib import Path

ROLES = ("sim", "pilot", "console", "guidance", "recorder", "observer", "replay", "router")
_ALL_KEYS = "reentry/**"
_WATCH = [
    "declare_subscriber",
    "declare_queryable",
    "query",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
]


def _acl(roles=ROLES) -> dict:
    # judged on ingress, by the receiver, against the sender's subject (on egress zenoh
    # matches the *receiver's* subject: what we send is judged where it lands)
    def rule(rid, messages, keys, flows=("ingress",)):
        return {
            "id": rid,
            "permission": "allow",
            "flows": list(flows),
            "messages": messages,
            "key_exprs": keys,
        }

    rules = [
        rule("send", _WATCH + ["put", "delete", "reply"], [_ALL_KEYS], flows=("egress",)),
        rule("watch", _WATCH, [_ALL_KEYS]),
        rule("status", ["put"], ["reentry/*/node/status"]),
        rule(
            "sim-publishes",
            ["put", "reply"],
            [
                "reentry/*/sim/state",
                "reentry/*/sim/event",
                "reentry/*/sim/status",
                "reentry/*/sim/scenario",
            ],
        ),
        rule("pilot-commands", ["put"], ["reentry/*/pilot/control", "reentry/*/sim/command"]),
        rule("guidance-publishes", ["put"], ["reentry/*/guidance/**"]),
    ]
    # the subject is the certificate's CN: zenoh 1.10 matches `usernames` subjects only on
    # client links (measured: a peer-to-peer link with a user is not matched), so the
    # user/password is the second check at link open, the certificate the identity
    subjects = [{"id": r, "cert_common_names": [r]} for r in roles]
    policies = [
        {"id": "everyone-watches", "rules": ["send", "watch", "status"], "subjects": list(roles)},
        {"id": "sim", "rules": ["sim-publishes"], "subjects": ["sim", "replay"]},
        {"id": "pilots", "rules": ["pilot-commands"], "subjects": ["pilot", "console"]},
        {"id": "guidance", "rules": ["guidance-publishes"], "subjects": ["guidance", "replay"]},
        # the router has judged each message on its sender's certificate before it forwards
        {
            "id": "router-forwards",
            "rules": ["sim-publishes", "pilot-commands", "guidance-publishes"],
            "subjects": ["router"],
        },
    ]
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def _write_key_cert(path: Path, cn: str, ca_key=None, ca_cert=None):
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])
    now = datetime.datetime.now(datetime.timezone.utc)
    b = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(ca_cert.subject if ca_cert is not None else name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=365))
    )
    if ca_cert is None:
        b = b.add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        b = b.add_extension(
            x509.KeyUsage(
                digital_signature=True,
                key_cert_sign=True,
                crl_sign=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
    else:
        # the name zenoh checks on connect: loopback and "localhost"; links to other hosts
        # set verify_name_on_connect false or add their names here
        b = b.add_extension(
            x509.SubjectAlternativeName(
                [
                    x509.DNSName("localhost"),
                    x509.DNSName(cn),
                    x509.IPAddress(ipaddress.ip_address("127.0.0.1")),
                ]
            ),
            critical=False,
        )
        b = b.add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
    cert = b.sign(ca_key if ca_key is not None else key, hashes.SHA256())
    path.with_suffix(".key").write_bytes(
        key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )
    )
    os.chmod(path.with_suffix(".key"), 0o600)
    path.with_suffix(".pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return key, cert


def node_config(d: Path, role: str, password: str) -> dict:
    """The zenoh config (as a dict) of a node of `role` whose credentials are in d."""
    d = d.resolve()
    tls = {
        "root_ca_certificate": str(d / "ca.pem"),
        "listen_private_key": str(d / f"{role}.key"),
        "listen_certificate": str(d / f"{role}.pem"),
        "connect_private_key": str(d / f"{role}.key"),
        "connect_certificate": str(d / f"{role}.pem"),
        "enable_mtls": True,
        "verify_name_on_connect": False,
    }
    return {
        "transport": {
            "link": {"tls": tls},
            "auth": {
                "usrpwd": {
                    "user": role,
                    "password": password,
                    "dictionary_file": str(d / "passwords.txt"),
                }
            },
        },
        "access_control": _acl(),
    }


def setup(directory: str | Path, roles=ROLES) -> dict[str, Path]:
    """Write the CA, the per-role credentials and configs; {role: config path}."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    ca_key, ca_cert = _write_key_cert(d / "ca", "reentry-session-ca")
    passwords = {r: secrets.token_urlsafe(18) for r in roles}
    (d / "passwords.txt").write_text("".join(f"{r}:{p}\n" for r, p in passwords.items()))
    os.chmod(d / "passwords.txt", 0o600)
    out = {}
    for r in roles:
        _write_key_cert(d / r, r, ca_key, ca_cert)
        out[r] = d / f"{r}.json5"
        out[r].write_text(json.dumps(node_config(d, r, passwords[r]), indent=2) + "\n")
        os.chmod(out[r], 0o600)
    return out


def add_args(ap) -> None:
    ap.add_argument("directory", help="where to write the CA, certificates, passwords, configs")
    ap.add_argument(
        "--roles",
        default=",".join(ROLES),
        help=f"roles to make credentials for (default {','.join(ROLES)})",
    )


def main(args) -> int:
    roles = [r for r in args.roles.split(",") if r]
    bad = [r for r in roles if r not in ROLES]
    if bad:
        print(
            f"reentry secure-setup: unknown role {bad[0]!r}; roles: {', '.join(ROLES)}",
            file=sys.stderr,
        )
        return 2
    try:
        paths = setup(args.directory, roles)
    except ImportError:
        print(
            "reentry secure-setup: needs the 'cryptography' package "
            "(pip install 'reentry[security]')",
            file=sys.stderr,
        )
        return 2
    for r, p in paths.items():
        print(f"{r:10s} --zenoh-config {p}")
    print("links: tls/HOST:PORT endpoints (mutual TLS); keep ca.key and passwords.txt private")
    return 0
