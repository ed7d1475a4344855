"""A campaign's files: `DIR/runs/` (Parquet, one part per finished chunk) and
`DIR/summary.json`.

The per-run rows of `reentry.montecarlo.fly` are nested dicts (the dispersion, the
guidance's figures, the limits exceeded...). On disk each is one flat record of the
columns `COLUMNS` (`flatten`), so that `pyarrow.dataset.dataset(DIR / "runs")` reads
every part as one table with one row per run, and `unflatten` gives the nested row back
(the round trip is exact: the tests compare them). A limit exceeded is two columns, the
time over it and its longest interval (0 when it was not exceeded).

A part is written to a hidden file (a leading dot: pyarrow's dataset skips it) and
renamed into place, so a campaign stopped at any moment leaves whole parts only; the
runs in the parts are the runs done (`done_runs`), and a resumed campaign flies the
others. The client writes the files: a worker never needs DIR.
"""

from __future__ import annotations

import importlib.metadata
import json
import math
import os
import platform
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as pads
import pyarrow.parquet as pq

from simnode.sources import sources_digest

RUNS_DIR = "runs"
SUMMARY = "summary.json"
PICTURE = "campaign.png"

# (column, the row's keys down to it, its type); the order is the table's
_F, _I, _S, _B = pa.float64(), pa.int64(), pa.string(), pa.bool_()
FIELDS = (
    ("run", ("run",), _I),
    ("density_factor", ("dispersion", "density_factor"), _F),
    ("fpa_delta_deg", ("dispersion", "fpa_delta_deg"), _F),
    ("alpha_bias_deg", ("dispersion", "alpha_bias_deg"), _F),
    ("wind_mps", ("dispersion", "wind_mps"), _F),
    ("wind_from_deg", ("dispersion", "wind_from_deg"), _F),
    ("entry_fpa_deg", ("dispersion", "entry_fpa_deg"), _F),
    ("outcome", ("outcome",), _S),
    ("miss_m", ("miss_m",), _F),
    ("east_km", ("east_km",), _F),
    ("north_km", ("north_km",), _F),
    ("downrange_m", ("downrange_m",), _F),
    ("crossrange_m", ("crossrange_m",), _F),
    ("landing_lat_deg", ("landing_lat_deg",), _F),
    ("landing_lon_deg", ("landing_lon_deg",), _F),
    ("peak_load_g", ("peak_load_g",), _F),
    ("t_peak_load_s", ("t_peak_load_s",), _F),
    ("peak_heat_rate_wpm2", ("peak_heat_rate_wpm2",), _F),
    ("heat_load_jpm2", ("heat_load_jpm2",), _F),
    ("time_of_flight_s", ("time_of_flight_s",), _F),
    ("destination_inside", ("destination_inside",), _B),
    ("reach_cross_track_left_m", ("reach", "cross_track_left_m"), _F),
    ("reach_cross_track_right_m", ("reach", "cross_track_right_m"), _F),
    ("steer_mode", ("guidance", "steer_mode"), _S),
    ("guidance_cycles", ("guidance", "cycles"), _I),
    ("unconverged_cycles", ("guidance", "unconverged_cycles"), _I),
    ("guidance_errors", ("guidance", "errors"), _I),
    ("first_error", ("guidance", "first_error"), _S),
    ("bank_reversals", ("guidance", "bank_reversals"), _I),
    ("last_predicted_miss_m", ("guidance", "last_predicted_miss_m"), _F),
    ("last_along_track_m", ("guidance", "last_along_track_m"), _F),
    ("last_cross_track_m", ("guidance", "last_cross_track_m"), _F),
    ("last_reason", ("guidance", "last_reason"), _S),
    ("density_estimate", ("guidance", "density_estimate"), _F),
    ("alpha_bias_estimate_deg", ("guidance", "alpha_bias_estimate_deg"), _F),
    ("wall_s", ("timing", "wall_s"), _F),
    ("steer_ms_mean", ("timing", "steer_ms_mean"), _F),
    ("steer_ms_p95", ("timing", "steer_ms_p95"), _F),
    ("steer_ms_max", ("timing", "steer_ms_max"), _F),
)
# the limits a row can exceed: its key in `limits_exceeded`, and its columns' stem
LIMITS = (("load_g", "load"), ("heat_rate_wpm2", "heat_rate"))
LIMIT_FIELDS = tuple(
    (f"{stem}_{what}", key, what)
    for key, stem in LIMITS
    for what in ("over_s", "over_longest_s", "limit")
)
SCHEMA = pa.schema(
    [pa.field(c, t) for c, _, t in FIELDS] + [pa.field(c, _F) for c, _, _ in LIMIT_FIELDS]
)
COLUMNS = tuple(SCHEMA.names)
TIMING_COLUMNS = ("wall_s", "steer_ms_mean", "steer_ms_p95", "steer_ms_max")


class StoreError(Exception):
    """A campaign directory that cannot be used as asked (one line for the user)."""


def flatten(row: dict) -> dict:
    """The flat record of a per-run row (`FIELDS`, `LIMIT_FIELDS`)."""
    out = {}
    for col, path, _ in FIELDS:
        v = row
        for k in path:
            v = v.get(k) if isinstance(v, dict) else None
        out[col] = v
    lim = row["limits_exceeded"]
    for col, key, what in LIMIT_FIELDS:
        got = lim.get(key)
        out[col] = (
            0.0
            if got is None
            else {"over_s": got["duration_s"], "over_longest_s": got["longest_s"]}.get(
                what, got["limit"]
            )
        )
    return out


def unflatten(rec: dict) -> dict:
    """The nested per-run row of a flat record: the keys `fly` gives (a guided row has
    no downrange / crossrange, a row without a destination no reach)."""
    row: dict = {}
    for col, path, _ in FIELDS:
        d = row
        for k in path[:-1]:
            d = d.setdefault(k, {})
        d[path[-1]] = rec[col]
    guided = row["destination_inside"] is not None
    if guided:
        del row["downrange_m"], row["crossrange_m"]
        row["reach"] = {
            "inside": row["destination_inside"],
            "cross_track_left_m": rec["reach_cross_track_left_m"],
            "cross_track_right_m": rec["reach_cross_track_right_m"],
        }
    else:
        row["reach"] = None
    lim = {}
    for key, stem in LIMITS:
        if rec[f"{stem}_over_s"] > 0.0:
            lim[key] = {
                "limit": rec[f"{stem}_limit"],
                "duration_s": rec[f"{stem}_over_s"],
                "longest_s": rec[f"{stem}_over_longest_s"],
            }
    row["limits_exceeded"] = lim
    return row


def table(rows: list[dict]) -> pa.Table:
    """The rows as one table of `SCHEMA`."""
    recs = [flatten(r) for r in rows]
    return pa.Table.from_pylist(recs, schema=SCHEMA)


def rows_of(t: pa.Table) -> list[dict]:
    """The nested rows of a table of `SCHEMA`, in its order."""
    return [unflatten(r) for r in t.to_pylist()]


@dataclass(frozen=True)
class RunStore:
    """The files of a campaign in `root` (DIR)."""

    root: Path

    @property
    def runs_dir(self) -> Path:
        return self.root / RUNS_DIR

    @property
    def summary_path(self) -> Path:
        return self.root / SUMMARY

    @property
    def picture_path(self) -> Path:
        return self.root / PICTURE

    def create(self, resume: bool) -> None:
        """Make the directories; a fresh campaign refuses a DIR that holds runs already."""
        try:
            self.runs_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise StoreError(f"--out {self.root}: {e.strerror or e}") from None
        if not resume and self.parts():
            raise StoreError(
                f"--out {self.root}: holds {len(self.parts())} part(s) of runs already; "
                "give --resume to fly the missing runs, or another DIR"
            )

    def parts(self) -> list[Path]:
        if not self.runs_dir.is_dir():
            return []
        return sorted(p for p in self.runs_dir.glob("part-*.parquet"))

    def write_part(self, part: pa.Table) -> Path:
        """One finished chunk's rows (a table of `SCHEMA`) as a part, whole or not at all."""
        first = pc.min(part.column("run")).as_py()
        name = f"part-{first:09d}-{len(part):06d}.parquet"
        path = self.runs_dir / name
        if path.exists():
            raise StoreError(f"{path} exists already: its runs are done")
        tmp = self.runs_dir / f".{name}.{os.getpid()}.tmp"
        pq.write_table(part, tmp)
        os.replace(tmp, path)
        return path

    def read(self) -> pa.Table:
        """Every part as one table, sorted by run; a run in two parts (never written so:
        a chunk's rows are written once, when it finished) is refused."""
        if not self.parts():
            return SCHEMA.empty_table()
        t = pads.dataset(self.runs_dir, format="parquet", schema=SCHEMA).to_table()
        t = t.sort_by("run")
        runs = t.column("run").to_numpy()
        if len(runs) > 1 and (runs[1:] == runs[:-1]).any():
            dup = int(runs[1:][runs[1:] == runs[:-1]][0])
            raise StoreError(f"{self.runs_dir}: run {dup} is in more than one part")
        return t

    def done_runs(self) -> set[int]:
        if not self.parts():
            return set()
        t = pads.dataset(self.runs_dir, format="parquet", schema=SCHEMA).to_table(columns=["run"])
        return set(t.column("run").to_pylist())

    def rows(self) -> list[dict]:
        """The nested rows of every run in the parts, in run order."""
        return rows_of(self.read())

    def read_summary(self) -> dict:
        try:
            return json.loads(self.summary_path.read_text())
        except FileNotFoundError:
            raise StoreError(f"{self.root}: no {SUMMARY} (not a campaign directory)") from None
        except (OSError, ValueError) as e:
            raise StoreError(f"{self.summary_path}: {e}") from None

    def write_summary(self, doc: dict) -> None:
        tmp = self.root / f".{SUMMARY}.tmp"
        tmp.write_text(json.dumps(_json_safe(doc), indent=1, allow_nan=False) + "\n")
        os.replace(tmp, self.summary_path)


def _json_safe(v):
    """NaN and infinities as null (JSON has neither)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return v


_DISTRIBUTIONS = ("reentry", "numpy", "numba", "dask", "distributed", "pyarrow")


def versions() -> dict[str, str]:
    """Python, the physics (the hash of its sources) and the packages that fly and
    store the runs."""
    out = {"python": platform.python_version(), "physics": sources_digest()}
    for dist in _DISTRIBUTIONS:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out
