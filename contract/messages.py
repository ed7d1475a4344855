"""The wire contract: every topic, its key expression, its message type, its version.

All keys live under `reentry/<session>/` so that sessions sharing a zenoh
network never cross. Messages are msgspec Structs encoded as JSON; the JSON
Schema of each comes from the type itself (`schema_of`). Every message carries
`schema_version`; a receiver refuses other versions with a clear reason
(`MessageError`), and the flight log upgrades old ones where it can.

The simulator owns time: `t_ns` is the integer sim time of the state a
message refers to, `step` the control tick it belongs to.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal, Optional

import msgspec

PREFIX = "reentry"


class _Msg(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    schema_version: int


class SimState(_Msg):
    """sim/state, every tick: the vehicle as the simulator has it."""

    step: int
    t_ns: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    speed_mps: float
    fpa_deg: float
    heading_deg: float
    alpha_deg: float
    bank_deg: float
    alpha_cmd_deg: float
    bank_cmd_deg: float
    load_g: float
    heat_rate_wpm2: float
    rad_eq_temp_k: float
    heatsink_temp_k: float
    heat_load_jpm2: float
    density_kgpm3: float
    dyn_pressure_pa: float
    range_m: float
    range_to_go_m: Optional[float]
    phase: Literal["exo", "entry", "ended"]
    drag_body_attached: bool
    paused: bool = False
    # v2: the pilot/control whose command is in effect (alpha_cmd_deg, bank_cmd_deg): the
    # one applied before the tick that led to this state, or while paused at it. It makes
    # the inputs of a real-time session exact for `reentry resim`. -1 / "": none yet.
    control_seq: int = -1
    control_pilot_id: str = ""


class SimEvent(_Msg):
    """sim/event: something happened, at a located sim time."""

    step: int
    t_ns: int
    event: str  # entry_interface, skip_out, load_limit_start, ..., pilot_joined,
    # pilot_lost, control_rejected, control_clamped, pause, resume, reset
    value: float = 0.0
    detail: str = ""


class SimStatus(_Msg):
    """sim/status, about 1 Hz: how the loop is keeping up."""

    step: int
    t_ns: int
    clock: str  # realtime | scaled:N | lockstep
    rate_hz: float
    paused: bool
    overruns: int
    jitter_p50_ms: float
    jitter_p99_ms: float
    jitter_max_ms: float
    real_time_factor: float
    controls_accepted: int
    controls_rejected: int
    controls_clamped: int
    rejected_by_reason: dict[str, int]  # pilot/control reasons; "sim/command <reason>"
    pilot_id: Optional[str]  # who holds control authority
    pilots: list[str]  # pilots whose liveliness token is up
    pilot_silent: bool  # holding the last command: the pilot said nothing in time
    # v2, real time: the round trip of a state to the pilot and of its answer back (the
    # state's publication to the control's arrival, over the last ROUND_TRIP_WINDOW
    # controls; None before any), and the controls that came more than a tick period
    # after the state they answer (taken all the same: the sim does not wait for them)
    controls_late: int = 0
    round_trip_p50_ms: Optional[float] = None
    round_trip_p99_ms: Optional[float] = None
    round_trip_max_ms: Optional[float] = None
    round_trip_jitter_ms: Optional[float] = None  # mean change between successive ones


class ScenarioInfo(_Msg):
    """sim/scenario (queryable): the scenario, so other nodes configure from the bus."""

    name: str
    toml: str
    epoch_ns: int  # wall-clock ns of sim time 0: MCAP log_time = epoch + t_ns
    planet: str
    vehicle: str
    rate_hz: float
    dt_s: float
    seed: int
    destination_lat_deg: Optional[float]
    destination_lon_deg: Optional[float]
    load_limit_g: float
    heat_limit_wpm2: Optional[float]
    alpha_min_deg: float
    alpha_max_deg: float
    bank_max_deg: float
    # v2: how long the sim waits for the pilot's answer to a step (lockstep; None
    # otherwise): a pilot that waits on guidance gives up well before it (guidance_wait_s)
    lockstep_timeout_s: Optional[float] = None


class PilotControl(_Msg):
    """pilot/control: the attitude command. `step` is the sim step it answers
    (lockstep waits for it), or -1."""

    pilot_id: str
    seq: int
    step: int = -1
    alpha_deg: Optional[float] = None
    bank_deg: Optional[float] = None
    jettison: bool = False
    source: str = ""  # e.g. "profile", "autopilot", "autopilot:holding"


class SimCommand(_Msg):
    """sim/command: pause, resume, reset, single step, stop, hand-over of control."""

    action: Literal["pause", "resume", "reset", "step", "stop", "handover"]
    pilot_id: str
    seq: int = 0
    target: str = ""  # handover: the pilot that takes control


class GuidanceFootprint(_Msg):
    """guidance/footprint: the landing area of constant trims from the state of
    `step` (Wingrove & Coate; lecture Fig. 22). The grid is α-major: trim i is
    (alphas_deg[i // len(banks_deg)], banks_deg[i % len(banks_deg)]); constant-α
    and constant-σ lines are its rows and columns."""

    step: int
    t_ns: int
    alphas_deg: list[float]
    banks_deg: list[float]
    landing_lat_deg: list[float]
    landing_lon_deg: list[float]
    peak_load_g: list[float]
    flags: list[int]  # per trim: FLAG_SKIP | FLAG_LOAD | FLAG_HEAT | FLAG_NO_LANDING
    boundary: list[tuple[float, float]]  # (lat_deg, lon_deg) of the reachable area
    destination_lat_deg: Optional[float]
    destination_lon_deg: Optional[float]
    destination_inside: Optional[bool]
    current_lat_deg: float  # where the current trim lands
    current_lon_deg: float
    density_factor: float  # the predictor's estimate from the sensed drag
    trajectories: int
    compute_ms: float


# guidance/command `reason`: why the command is what it is (None: steered, reachable).
# Out of reach (the command is the nearest reachable landing's trim):
#   too_short   the destination is short of every valid landing (load / heating edge)
#   too_long    beyond every valid landing (max L/D, skip-out)
#   sideways    beyond the maximum manoeuvre boundary across the track
#   limits      reachable only by breaking the load or heat limit
# Nothing to steer (the command holds a trim; the prediction is that trim's):
#   coast           above the entry interface: no air to steer with yet (holds the trim flown)
#   no_destination  the scenario has none (the trim flown while it lands within the limits,
#                   else the nearest trim that does)
#   no_lift         the vehicle has no lift to steer with (holds the trim flown)
#   paused          the sim is paused (real time; holds the last command)
#   ended           the entry is over (the last answer of the session)
GuidanceReason = Literal[
    "too_short",
    "too_long",
    "sideways",
    "limits",
    "coast",
    "no_destination",
    "no_lift",
    "paused",
    "ended",
]
NOT_REACHABLE_REASONS = frozenset({"too_short", "too_long", "sideways", "limits"})
HOLD_REASONS = frozenset({"coast", "no_destination", "no_lift", "paused", "ended"})


class GuidanceCommand(_Msg):
    """guidance/command: the recommended constant trim to the destination, or the trim
    held and why (`reason`). Every state guidance is asked to answer gets one."""

    step: int
    t_ns: int
    alpha_deg: float
    bank_deg: float
    mode: Literal["alpha_bank", "bank_only", "predictor_corrector"]
    reachable: bool  # the destination: predicted_miss_m within tolerance
    converged: bool
    reason: Optional[GuidanceReason]
    detail: str
    predicted_lat_deg: float  # where the command lands, as predicted
    predicted_lon_deg: float
    predicted_miss_m: Optional[float]  # to the destination; None without one
    # v3: that miss split along the vehicle's ground track now (+: the landing beyond
    # the destination, long) and across it (+: the landing right of it); None without one
    miss_along_m: Optional[float]
    miss_cross_m: Optional[float]
    # v3: the trim flown now (the state's α, σ held): where it lands and its miss, the
    # same way; None in a log from before v3, and the landing None when the trim flown
    # does not land (skips out)
    current_lat_deg: Optional[float]
    current_lon_deg: Optional[float]
    current_miss_m: Optional[float]
    current_miss_along_m: Optional[float]
    current_miss_cross_m: Optional[float]
    peak_load_g: float
    peak_heat_rate_wpm2: float
    time_to_go_s: float
    density_factor: float
    iterations: int
    trajectories: int
    compute_ms: float


class NodeStatus(_Msg):
    """node/status, about 1 Hz from every node but the sim (which has sim/status):
    what it received and what it refused, so that hostile or broken input is
    visible on the bus and in the log, not only in a node's stderr."""

    role: str  # pilot | guidance | recorder | console | replay | router | foxglove
    node_id: str
    uptime_s: float
    received: int  # payloads taken off the bus
    rejected: int
    rejected_by_reason: dict[str, int]  # "<topic> <reason>" -> count
    detail: str = ""


@dataclass(frozen=True)
class Topic:
    name: str  # key below reentry/<session>/
    type: type
    version: int
    doc: str

    def key(self, session: str) -> str:
        return f"{PREFIX}/{session}/{self.name}"


TOPICS: dict[str, Topic] = {
    t.name: t
    for t in (
        # sim/state v2 (control_seq, control_pilot_id); v1 logs are upgraded by
        # flightlog.upgrade
        Topic("sim/state", SimState, 2, "vehicle state, every tick"),
        Topic(
            "sim/event", SimEvent, 1, "events, at their located time (queryable: the events so far)"
        ),
        # sim/status v2: late controls and the pilot's round trip
        Topic("sim/status", SimStatus, 2, "loop health, ~1 Hz"),
        Topic("sim/scenario", ScenarioInfo, 2, "queryable: the scenario"),  # v2: lockstep_timeout_s
        Topic("sim/command", SimCommand, 1, "pause / resume / reset / step / stop / handover"),
        Topic("pilot/control", PilotControl, 1, "attitude command"),
        Topic("guidance/footprint", GuidanceFootprint, 1, "reachable area of constant trims"),
        # guidance/command v2: reason a closed set, predicted_miss_m None without a
        # destination; v3: the misses along and across the track, and the trim flown's
        Topic(
            "guidance/command",
            GuidanceCommand,
            3,
            "recommended constant trim, or the trim held and why",
        ),
        Topic("node/status", NodeStatus, 1, "inputs received and refused by a node, ~1 Hz"),
    )
}
BY_TYPE = {t.type: t for t in TOPICS.values()}


# Lockstep: the sim waits this long (default) for the pilot's answer to a step, then
# ends the session (outcome "aborted"). A pilot that waits on guidance before it answers
# holds its last command after guidance_wait_s of it, so that the sim never gives up
# first: one timeout derived from the other, whatever the sim is given.
LOCKSTEP_TIMEOUT_S = 10.0
ROUND_TRIP_WINDOW = 1000  # sim/status's round-trip figures: over this many controls
GUIDANCE_WAIT_FRACTION = 0.4


def guidance_wait_s(lockstep_timeout_s: float | None = None) -> float:
    """How long a lockstep pilot waits for guidance before it holds its last command."""
    t = LOCKSTEP_TIMEOUT_S if lockstep_timeout_s is None else float(lockstep_timeout_s)
    return GUIDANCE_WAIT_FRACTION * t


# GuidanceFootprint.flags: the bits of one trim's flag
FLAG_SKIP = 1  # skipped out, or came back within 5 km of the interface
FLAG_LOAD = 2  # over the load limit on the way down
FLAG_HEAT = 4  # over the heat-rate limit
FLAG_NO_LANDING = 8  # did not come down (timeout, numerical error)
FLAG_OVER = FLAG_LOAD | FLAG_HEAT

# sim/event names that end an entry, and the summary's outcome each gives
TERMINAL_EVENTS = {
    "end_of_entry": "landed",
    "skip_out": "skipped_out",
    "ground_impact": "ground_impact",
    "timeout": "timeout",
}

# In lockstep, guidance answers fixed steps: a command every 2 s of sim time and a
# footprint every 20 s (the launchers' and the in-process closed loop's rule).
LOCKSTEP_COMMAND_PERIOD_S = 2.0
LOCKSTEP_FOOTPRINT_PERIOD_S = 20.0
# guidance's rates on a real-time (or scaled) clock: a footprint moves ~7 km of ground
# track per second of flight, so a pilot's display needs several a second
REALTIME_COMMAND_RATE_HZ = 5.0
REALTIME_FOOTPRINT_RATE_HZ = 4.0
MAX_GUIDANCE_RATE_HZ = 50.0


def lockstep_every_steps(rate_hz: float, period_s: float = LOCKSTEP_COMMAND_PERIOD_S) -> int:
    """The steps between two answers of guidance at a control rate (at least 1)."""
    return max(1, round(period_s * rate_hz))


def alive_key(session: str, role: str, node_id: str) -> str:
    """Liveliness token of a node: reentry/<session>/alive/<role>/<id>."""
    return f"{PREFIX}/{session}/alive/{role}/{node_id}"


def topic_of_key(key: str) -> tuple[str, str] | None:
    """(session, topic name) of a key expression, None if not ours."""
    parts = str(key).split("/")
    if len(parts) < 3 or parts[0] != PREFIX:
        return None
    return parts[1], "/".join(parts[2:])


class MessageError(ValueError):
    """A payload that is not a valid message of its topic; str() is the reason."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


_enc = msgspec.json.Encoder()
_decoders = {t.name: msgspec.json.Decoder(t.type) for t in TOPICS.values()}
_version_probe = msgspec.json.Decoder(dict)
MAX_PAYLOAD_BYTES = 64 * 1024


def make(cls, **fields):
    """A message with its topic's schema version filled in."""
    return cls(schema_version=BY_TYPE[cls].version, **fields)


def encode(msg) -> bytes:
    return _enc.encode(msg)


# Value bounds, part of the contract: a well-typed message can still carry a value no
# honest node sends (1e308 m of altitude, a latitude of 1000°, a step of -5). They are
# refused at the edge as `out_of_range`, so a node never computes with them. The bounds
# are wide (physical nonsense, not operating limits: α and σ beyond the vehicle's range
# are the control gate's business, clamped and counted).
FLOAT_ABS_MAX = 1e15  # no field in SI of an entry comes near (heat load ~1e9 J/m²)
INT_ABS_MAX = 2**62  # epoch_ns ~1.8e18 fits; 2**63 and beyond do not
_BOUNDS = {  # field name -> (lo, hi), for every topic that has it
    "lat_deg": (-90.0, 90.0),
    "lon_deg": (-360.0, 360.0),
    "step": (-1, INT_ABS_MAX),
    "seq": (0, INT_ABS_MAX),
}
_SUFFIX_BOUNDS = {"_deg": (-720.0, 720.0), "lat_deg": (-90.0, 90.0), "lon_deg": (-360.0, 360.0)}


@functools.cache  # per field name, not per value: decode is on every hot path
def _bounds_of(name: str):
    if name in _BOUNDS:
        return _BOUNDS[name]
    for suffix in ("lat_deg", "lon_deg", "_deg"):
        if name.endswith(suffix):
            return _SUFFIX_BOUNDS[suffix]
    return None


def _check_value(name: str, v) -> None:
    if isinstance(v, bool) or v is None:
        return
    if isinstance(v, float):
        if not math.isfinite(v):
            raise MessageError("non_finite", f"{name} = {v}")
        if abs(v) > FLOAT_ABS_MAX:
            raise MessageError("out_of_range", f"{name} = {v:g}")
    elif isinstance(v, int):
        if abs(v) > INT_ABS_MAX:
            raise MessageError("out_of_range", f"{name} = {v}")
    else:
        return
    b = _bounds_of(name)
    if b is not None and not b[0] <= v <= b[1]:
        raise MessageError("out_of_range", f"{name} = {v:g}, allowed {b[0]:g} to {b[1]:g}")


def decode(topic: str, payload: bytes):
    """Decode a payload of `topic`, or raise MessageError with a short reason
    (oversized, malformed_json, wrong_type, schema_version, non_finite, out_of_range)."""
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise MessageError("oversized", f"{len(payload)} bytes > {MAX_PAYLOAD_BYTES}")
    t = TOPICS[topic]
    try:
        msg = _decoders[topic].decode(payload)
    except msgspec.ValidationError as e:
        ver = _peek_version(payload)
        if ver is not None and ver != t.version:
            raise MessageError(
                "schema_version", f"{topic} v{ver}, this node speaks v{t.version}"
            ) from None
        raise MessageError("wrong_type", str(e)) from None
    except msgspec.DecodeError as e:
        raise MessageError("malformed_json", str(e)) from None
    if msg.schema_version != t.version:
        raise MessageError(
            "schema_version", f"{topic} v{msg.schema_version}, this node speaks v{t.version}"
        )
    for name in msg.__struct_fields__:
        v = getattr(msg, name)
        if isinstance(v, list):
            for x in v:
                if isinstance(x, tuple):
                    for y in x:
                        _check_value(name, y)
                else:
                    _check_value(name, x)
        elif isinstance(v, dict):
            for x in v.values():
                _check_value(name, x)
        else:
            _check_value(name, v)
    return msg


def _peek_version(payload: bytes):
    try:
        d = _version_probe.decode(payload)
    except (msgspec.DecodeError, msgspec.ValidationError):
        return None
    v = d.get("schema_version")
    return v if isinstance(v, int) else None


# the draft msgspec writes (a tuple is `prefixItems` with `items: false`, which a
# draft-07 validator reads as "no items"): declared, so a tool picks the right validator
JSON_SCHEMA_DRAFT = "https://json-schema.org/draft/2020-12/schema"


def schema_of(topic: str) -> dict:
    """JSON Schema (Draft 2020-12, declared in `$schema`) of a topic's message type."""
    return {"$schema": JSON_SCHEMA_DRAFT, **msgspec.json.schema(TOPICS[topic].type)}
