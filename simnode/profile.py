"""Command profiles: time-tagged α, σ and jettison, played open loop.

File format (CSV, documented in the README): a header line naming the
columns `t_s,alpha_deg,bank_deg` and optionally `jettison` (0/1), then one
row per change, t_s increasing. A command holds from its t_s until the next
row (zero-order hold), sampled at the start of each control tick; before the
first row the scenario's trim holds. TOML works too: `[[command]]` tables
with the same keys.
"""

from __future__ import annotations

import bisect
import csv
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path


class ProfileError(ValueError):
    pass


@dataclass(frozen=True)
class Command:
    t_s: float
    alpha_deg: float | None
    bank_deg: float | None
    jettison: bool = False


class Profile:
    def __init__(self, commands: list[Command], src: str = "<profile>"):
        self.src = src
        self.commands = commands
        self._times = [c.t_s for c in commands]

    def at(self, t_s: float) -> Command | None:
        """The command in force at t_s (None before the first row)."""
        i = bisect.bisect_right(self._times, t_s + 1e-9) - 1
        return self.commands[i] if i >= 0 else None

    @classmethod
    def load(cls, path: str | Path) -> "Profile":
        p = Path(path)
        try:
            text = p.read_text()
        except (OSError, UnicodeDecodeError) as e:
            raise ProfileError(f"{path}: cannot read: {e}") from None
        rows: list[tuple[str, dict]]  # (where, {column: value})
        if p.suffix.lower() == ".toml":
            rows = _toml_rows(path, text)
        else:
            rows = _csv_rows(path, text)
        out: list[Command] = []
        for where, row in rows:

            def num(key, required=False):
                v = row.get(key)
                if v is None or v == "":
                    if required:
                        raise ProfileError(f"{path}: {where}: missing {key} (a number)")
                    return None
                if isinstance(v, bool):
                    raise ProfileError(f"{path}: {where}: {key} = {v!r} is not a number")
                try:
                    f = float(v)
                except (TypeError, ValueError):
                    raise ProfileError(f"{path}: {where}: {key} = {v!r} is not a number") from None
                if not math.isfinite(f):
                    raise ProfileError(
                        f"{path}: {where}: {key} = {v!r} is not finite; expected a finite number"
                    )
                return f

            t = num("t_s", True)
            if out and t < out[-1].t_s:
                raise ProfileError(
                    f"{path}: {where}: t_s = {t:g} goes back in time "
                    f"(after {out[-1].t_s:g}); rows must be in time order"
                )
            jet = row.get("jettison")
            word = str(jet).strip().lower() if not isinstance(jet, bool) else str(jet).lower()
            if jet is None or word in ("", "0", "false", "no"):
                jettison = False
            elif word in ("1", "true", "yes"):
                jettison = True
            else:
                raise ProfileError(
                    f"{path}: {where}: jettison = {jet!r} is not allowed; "
                    f"expected 0 or 1 (or true/false, yes/no)"
                )
            out.append(Command(t, num("alpha_deg"), num("bank_deg"), jettison))
        if not out:
            raise ProfileError(f"{path}: no commands (expected at least one row)")
        return cls(out, str(path))


_COLUMNS = ("t_s", "alpha_deg", "bank_deg", "jettison")


def _csv_rows(path, text: str) -> list[tuple[str, dict]]:
    lines = [
        (n, line)
        for n, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise ProfileError(
            f"{path}: empty file: expected a header line "
            f"t_s,alpha_deg,bank_deg[,jettison] and one row per command"
        )
    (hn, hline), data = lines[0], lines[1:]
    header = [h.strip() for h in next(csv.reader([hline]))]
    if "t_s" not in header:
        raise ProfileError(
            f"{path}: line {hn} (header): the first line must name the "
            f"columns t_s,alpha_deg,bank_deg[,jettison], not {hline.strip()!r}"
        )
    unknown = [h for h in header if h not in _COLUMNS]
    if unknown:
        raise ProfileError(
            f"{path}: line {hn} (header): unknown column(s) {unknown}; "
            f"allowed: {', '.join(_COLUMNS)}"
        )
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise ProfileError(f"{path}: line {hn} (header): column(s) {dup} named twice")
    rows = []
    for i, (n, line) in enumerate(data, start=1):
        values = [v.strip() for v in next(csv.reader([line]))]
        where = f"row {i} (line {n})"
        if len(values) > len(header):
            raise ProfileError(
                f"{path}: {where}: {len(values)} values for the "
                f"{len(header)} columns {','.join(header)}"
            )
        rows.append((where, dict(zip(header, values))))
    return rows


def _toml_rows(path, text: str) -> list[tuple[str, dict]]:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ProfileError(f"{path}: not valid TOML: {e}") from None
    if not doc:
        raise ProfileError(
            f"{path}: empty file: expected [[command]] tables with keys {', '.join(_COLUMNS)}"
        )
    unknown = sorted(set(doc) - {"command"})
    if unknown:
        raise ProfileError(f"{path}: unknown key(s) {unknown}; allowed: [[command]] tables")
    cmds = doc.get("command", [])
    if not isinstance(cmds, list):
        raise ProfileError(
            f"{path}: key `command` = {cmds!r} is not allowed; expected "
            f"[[command]] tables with keys {', '.join(_COLUMNS)}"
        )
    rows = []
    for i, row in enumerate(cmds, start=1):
        where = f"row {i} ([[command]] {i})"
        if not isinstance(row, dict):
            raise ProfileError(
                f"{path}: {where}: {row!r} is not a table; expected "
                f"[[command]] tables with keys {', '.join(_COLUMNS)}"
            )
        bad = [k for k in row if k not in _COLUMNS]
        if bad:
            raise ProfileError(
                f"{path}: {where}: unknown key(s) {bad}; allowed: {', '.join(_COLUMNS)}"
            )
        rows.append((where, row))
    return rows
