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
        rows: list[dict]
        if p.suffix.lower() == ".toml":
            try:
                rows = tomllib.loads(text).get("command", [])
            except tomllib.TOMLDecodeError as e:
                raise ProfileError(f"{path}: not valid TOML: {e}") from None
        else:
            reader = csv.DictReader(line for line in text.splitlines()
                                    if line.strip() and not line.lstrip().startswith("#"))
            if reader.fieldnames is None or "t_s" not in reader.fieldnames:
                raise ProfileError(f"{path}: the first line must name the columns "
                                   f"t_s,alpha_deg,bank_deg[,jettison]")
            unknown = set(reader.fieldnames) - {"t_s", "alpha_deg", "bank_deg", "jettison"}
            if unknown:
                raise ProfileError(f"{path}: unknown column(s) {sorted(unknown)}; allowed: "
                                   f"t_s, alpha_deg, bank_deg, jettison")
            rows = list(reader)
        out: list[Command] = []
        for n, row in enumerate(rows, start=1):
            def num(key, required=False):
                v = row.get(key)
                if v is None or v == "":
                    if required:
                        raise ProfileError(f"{path}: row {n}: missing {key}")
                    return None
                try:
                    f = float(v)
                except (TypeError, ValueError):
                    raise ProfileError(f"{path}: row {n}: {key} = {v!r} is not a number") from None
                if not math.isfinite(f):
                    raise ProfileError(f"{path}: row {n}: {key} = {v!r} is not finite")
                return f
            t = num("t_s", True)
            if out and t < out[-1].t_s:
                raise ProfileError(f"{path}: row {n}: t_s = {t:g} goes back in time "
                                   f"(after {out[-1].t_s:g}); rows must be in time order")
            jet = row.get("jettison", 0)
            out.append(Command(t, num("alpha_deg"), num("bank_deg"),
                               str(jet).strip().lower() in ("1", "true", "yes")))
        if not out:
            raise ProfileError(f"{path}: no commands")
        return cls(out, str(path))
