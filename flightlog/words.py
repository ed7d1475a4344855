"""What the Rerun views say in words: events with their units, the predicted miss,
the margins to the limits. Pure functions of `contract.messages` objects.

The units of a sim/event's `value` are the sim's (simnode/physics/integrate.py and
simnode/sim/node.py, where the events are emitted): entry_interface, skip_out,
end_of_entry and ground_impact carry the speed (m/s); load_limit_start the load
limit (g) and heat_limit_start the heat-rate limit (W/m²); *_limit_end the time
spent over the limit (s); first_dip and match_point the altitude (m);
numerical_error the index of the state variable that went bad; aborted the step.

The miss wording follows the pilot console's (long / short along the ground track,
left / right across it) and its threshold: a part under MISS_ON_M is not worth a word.
"""

from __future__ import annotations

import math

from contract import messages as m

MISS_ON_M = 50.0


def speed_words(v_mps: float) -> str:
    """7.91 km/s; 612 m/s below 1 km/s."""
    return f"{v_mps / 1e3:.2f} km/s" if abs(v_mps) >= 1e3 else f"{v_mps:.0f} m/s"


def km_words(d_m: float) -> str:
    """A distance: 0.2 km, 12.3 km, 612 km, 1,234 km."""
    km = abs(d_m) / 1e3
    return f"{km:.1f} km" if km < 100.0 else f"{km:,.0f} km"


def _g(v: float) -> str:
    return f"{v:.1f} g"


def _wpcm2(v_wpm2: float) -> str:
    return f"{v_wpm2 / 1e4:.0f} W/cm²"


_EVENTS = {
    "entry_interface": lambda v: f"entry interface at {speed_words(v)}",
    "skip_out": lambda v: f"skip out at {speed_words(v)}",
    "end_of_entry": lambda v: f"end of entry at {speed_words(v)}",
    "ground_impact": lambda v: f"ground impact at {speed_words(v)}",
    "load_limit_start": lambda v: f"load limit start: over {_g(v)}",
    "load_limit_end": lambda v: f"load limit end: {v:.1f} s over it",
    "heat_limit_start": lambda v: f"heat limit start: over {_wpcm2(v)}",
    "heat_limit_end": lambda v: f"heat limit end: {v:.1f} s over it",
    "first_dip": lambda v: f"first dip {v / 1e3:.1f} km",
    "match_point": lambda v: f"match point at {v / 1e3:.1f} km",
    "jettison": lambda v: "drag body jettisoned",
    "timeout": lambda v: "timeout: still flying at the time limit",
    "numerical_error": lambda v: f"numerical error (state variable {int(v)})",
    "aborted": lambda v: f"lockstep aborted at step {int(v)}",
}


def event_words(e: m.SimEvent) -> str:
    """'first dip 72.3 km', 'load limit start: over 10.0 g', 'pilot joined (pilot-1)'."""
    if e.event == "aborted" and e.detail:
        return e.detail  # the sim's own line: "lockstep aborted at step K: why"
    say = _EVENTS.get(e.event)
    if say is not None:
        text = say(e.value)
    else:
        text = e.event.replace("_", " ") + (f" {e.value:g}" if e.value else "")
    return text + (f" ({e.detail})" if e.detail else "")


def miss_words(along_m: float | None, cross_m: float | None) -> str:
    """A landing against the destination: '12.3 km long, 4.1 km left' (along the
    ground track long or short, across it left or right); 'on target' when both
    parts are under MISS_ON_M."""
    parts = []
    if along_m is not None and abs(along_m) >= MISS_ON_M:
        parts.append(f"{km_words(along_m)} {'long' if along_m > 0 else 'short'}")
    if cross_m is not None and abs(cross_m) >= MISS_ON_M:
        parts.append(f"{km_words(cross_m)} {'right' if cross_m > 0 else 'left'}")
    return ", ".join(parts) or "on target"


def landing_words(g: m.GuidanceCommand) -> str:
    """'MISS now 12.3 km long, 4.1 km left · rec 0.2 km short' (the trim flown, then
    guidance's recommendation), or why there is none."""
    if g.predicted_miss_m is None:
        return "no destination: landing predicted, no miss"
    if g.current_miss_m is not None:
        now = miss_words(g.current_miss_along_m, g.current_miss_cross_m)
    elif g.current_lat_deg is None and g.schema_version >= 3:
        now = "no landing (skips out)"
    else:
        now = "?"
    rec = miss_words(g.miss_along_m, g.miss_cross_m)
    text = f"MISS now {now} · rec {rec}"
    if g.reason in m.NOT_REACHABLE_REASONS:
        text += f" (out of reach: {g.reason.replace('_', ' ')})"
    return text


def limit_words(
    what: str, now: float, peak: float, peak_t_s: float, limit: float | None, unit: str
) -> str:
    """'load 2.10 g · peak 2.32 g at 435 s · 23 % of the 10.0 g limit'."""
    text = f"{what} {now:.2f} {unit} · peak {peak:.2f} {unit} at {peak_t_s:.0f} s"
    if limit is None or not (limit > 0 and math.isfinite(limit)):
        return text + " · no limit set"
    return text + f" · {100.0 * peak / limit:.0f} % of the {limit:g} {unit} limit"
