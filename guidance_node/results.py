"""What guidance's steering answers: a `Steering`, built by the constant-trim
search (`steering.py`) and by the predictor-corrector (`fnpeg.py`), read by the
guidance node (`guidance.py`) and the campaigns.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True, kw_only=True)
class Steering:
    """One steering answer: the recommended trim, where it lands, and why it cannot
    reach when it cannot. Built by `steering.steer` and `fnpeg`; the guidance node
    turns it into a guidance/command."""

    mode: str  # alpha_bank | bank_only | predictor_corrector
    alpha_deg: float  # the recommended constant trim
    bank_deg: float
    predicted_lat_deg: float
    predicted_lon_deg: float
    predicted_miss_m: float  # great circle, predicted landing to destination
    along_track_miss_m: float  # landing − destination along the current ground track
    cross_track_miss_m: float  # and across it (positive: landing right of the destination)
    peak_load_g: float  # on the recommended path
    peak_heat_rate_wpm2: float
    outcome: str
    near_skip: bool  # the path climbs back to within a margin of the interface first
    time_to_go_s: float
    reachable: bool
    converged: bool
    reason: str | None  # None, too_short, too_long, sideways, limits
    detail: str
    nearest_reachable: tuple[float, float] | None  # (lat, lon) when out of reach
    destination: tuple[float, float]
    iterations: int
    trajectories: int
    residual_m: tuple[float, float]  # (along, cross) of the last evaluation
    density_factor: float
    compute_ms: float

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("nearest_reachable", "destination", "residual_m"):
            if d[k] is not None:
                d[k] = [float(v) for v in d[k]]
        return d


@dataclass
class SteeringMemory:
    """What the steering carries from one guidance cycle to the next, for one flight:
    the owner (the guidance node's `Guidance`, a campaign's run) passes the same object
    to every `steer` of the flight and starts a new one when the flight starts over.
    A `steer` without one remembers nothing."""

    pc_knob: object = None  # predictor-corrector: the last solution's knob u
    pc_final_speed_mps: float | None = None  # the speed at the end of the last landing plan
    pc_terminal: tuple[float, float] | None = None  # the terminal phase's last (α, σ), deg
    pc_alpha_ref_deg: float | None = None  # the α the corrector returns to
    # bank only: ((sign flown, destination), the other sign's reach) of the last cycle
    lateral: tuple | None = None
