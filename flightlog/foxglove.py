"""Foxglove well-known types, as JSON Schemas (jsonschema encoding in MCAP), and builders.

Field names follow foxglove/foxglove-sdk schemas/jsonschema/{LocationFix,GeoJSON,Log}.json
(required fields kept; the optional newer ones we do not fill, such as color,
metadata, message_id and lineage, are left out of the schemas).
"""

from __future__ import annotations

import json
import math

import msgspec

from contract.messages import JSON_SCHEMA_DRAFT
from flightlog import WARN_EVENTS

# Foxglove's own default for a WebSocket connection (its app opens ws://localhost:8765)
DEFAULT_PORT = 8765

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
}

LOCATION_FIX = {
    "title": "foxglove.LocationFix",
    "description": "A navigation satellite fix for any Global Navigation Satellite System",
    "type": "object",
    "properties": {
        "timestamp": dict(_TIME, description="Timestamp of the message"),
        "frame_id": {"type": "string"},
        "latitude": {"type": "number", "description": "Latitude in degrees"},
        "longitude": {"type": "number", "description": "Longitude in degrees"},
        "altitude": {"type": "number", "description": "Altitude in meters"},
        "position_covariance": {
            "type": "array",
            "items": {"type": "number"},
            "minItems": 9,
            "maxItems": 9,
        },
        "position_covariance_type": {
            "title": "foxglove.PositionCovarianceType",
            "oneOf": [
                {"title": "UNKNOWN", "const": 0},
                {"title": "APPROXIMATED", "const": 1},
                {"title": "DIAGONAL_KNOWN", "const": 2},
                {"title": "KNOWN", "const": 3},
            ],
        },
        "heading": {
            "type": "number",
            "description": "Heading (yaw angle), in radians, measured clockwise from north",
        },
    },
    "required": [
        "timestamp",
        "frame_id",
        "latitude",
        "longitude",
        "altitude",
        "position_covariance",
        "position_covariance_type",
    ],
}

GEOJSON = {
    "title": "foxglove.GeoJSON",
    "description": "GeoJSON data for annotating maps",
    "type": "object",
    "properties": {
        "geojson": {"type": "string", "description": "GeoJSON data encoded as a UTF-8 string"}
    },
    "required": ["geojson"],
}

LOG_DEBUG, LOG_INFO, LOG_WARNING, LOG_ERROR = 1, 2, 3, 4
LOG = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": dict(_TIME, description="Timestamp of log message"),
        "level": {
            "title": "foxglove.LogLevel",
            "oneOf": [
                {"title": "UNKNOWN", "const": 0},
                {"title": "DEBUG", "const": 1},
                {"title": "INFO", "const": 2},
                {"title": "WARNING", "const": 3},
                {"title": "ERROR", "const": 4},
                {"title": "FATAL", "const": 5},
            ],
        },
        "message": {"type": "string"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
    "required": ["timestamp", "level", "message", "name", "file", "line"],
}

# each declares its draft, as our own topics' schemas do (contract.messages.schema_of)
SCHEMAS = {
    name: {"$schema": JSON_SCHEMA_DRAFT, **schema}
    for name, schema in (
        ("foxglove.LocationFix", LOCATION_FIX),
        ("foxglove.GeoJSON", GEOJSON),
        ("foxglove.Log", LOG),
    )
}

_enc = msgspec.json.Encoder()
_ZERO9 = [0.0] * 9


def stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def wrap_lon(lon_deg: float) -> float:
    """Longitude in [-180, 180) for maps (scenarios allow up to 360)."""
    return (lon_deg + 180.0) % 360.0 - 180.0


def location_fix(
    log_time_ns: int,
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    heading_deg: float | None = None,
    frame_id: str = "vehicle",
) -> bytes:
    d = {
        "timestamp": stamp(log_time_ns),
        "frame_id": frame_id,
        "latitude": lat_deg,
        "longitude": wrap_lon(lon_deg),
        "altitude": alt_m,
        "position_covariance": _ZERO9,
        "position_covariance_type": 0,
    }
    if heading_deg is not None and math.isfinite(heading_deg):
        d["heading"] = math.radians(heading_deg)
    return _enc.encode(d)


def geojson(features: list[dict]) -> bytes:
    return _enc.encode({"geojson": json.dumps({"type": "FeatureCollection", "features": features})})


def point_feature(lat_deg: float, lon_deg: float, **properties) -> dict:
    return {
        "type": "Feature",
        "properties": properties,
        "geometry": {"type": "Point", "coordinates": [wrap_lon(lon_deg), lat_deg]},
    }


def polygon_feature(lat_lon: list[tuple[float, float]], **properties) -> dict:
    ring = [[wrap_lon(lon), lat] for lat, lon in lat_lon]
    if ring and ring[0] != ring[-1]:
        ring.append(ring[0])
    return {
        "type": "Feature",
        "properties": properties,
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }


def log(log_time_ns: int, level: int, message: str, name: str = "sim") -> bytes:
    return _enc.encode(
        {
            "timestamp": stamp(log_time_ns),
            "level": level,
            "message": message,
            "name": name,
            "file": "",
            "line": 0,
        }
    )


# the channels of Foxglove's own types that a session's messages give, and their schemas
TOPICS = {
    "foxglove/vehicle": "foxglove.LocationFix",
    "foxglove/destination": "foxglove.GeoJSON",
    "foxglove/footprint": "foxglove.GeoJSON",
    "foxglove/events": "foxglove.Log",
}
FIX_PERIOD_NS = 200_000_000  # foxglove.LocationFix at ~5 Hz of sim time


class Derived:
    """The Foxglove messages of a session's messages, for the MCAP and the live server
    alike: each call returns [(foxglove topic, payload)] for one message of ours, at
    `log_time` (ns since the Unix epoch)."""

    def __init__(self):
        self.scenario = None
        self._last_fix_t: int | None = None

    def _destination(self) -> list[dict]:
        info = self.scenario
        if info is None or info.destination_lat_deg is None or info.destination_lon_deg is None:
            return []
        return [
            point_feature(info.destination_lat_deg, info.destination_lon_deg, name="destination")
        ]

    def scenario_info(self, info) -> list[tuple[str, bytes]]:
        self.scenario = info
        dest = self._destination()
        return [("foxglove/destination", geojson(dest))] if dest else []

    def message(self, name: str, msg, log_time: int) -> list[tuple[str, bytes]]:
        if name == "sim/state":
            t_ns, lf = msg.t_ns, self._last_fix_t
            if lf is None or t_ns - lf >= FIX_PERIOD_NS or t_ns < lf or msg.phase == "ended":
                self._last_fix_t = t_ns
                fix = location_fix(log_time, msg.lat_deg, msg.lon_deg, msg.alt_m, msg.heading_deg)
                return [("foxglove/vehicle", fix)]
        elif name == "sim/event":
            text = f"{msg.event} value={msg.value:g}" + (f" ({msg.detail})" if msg.detail else "")
            level = LOG_WARNING if msg.event in WARN_EVENTS else LOG_INFO
            return [("foxglove/events", log(log_time, level, text))]
        elif name == "guidance/footprint":
            feats = []
            if len(msg.boundary) >= 3:
                feats.append(
                    polygon_feature(
                        msg.boundary, name="footprint", destination_inside=msg.destination_inside
                    )
                )
            return [("foxglove/footprint", geojson(feats + self._destination()))]
        return []
