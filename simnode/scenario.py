"""Scenario files (TOML) → a validated Model, initial state, trim and destination.

Every way a file can be wrong ends in one `ScenarioError` whose message names
the file, the key, the value found and what is allowed. The schema is the
msgspec Structs below; presets fill what the file leaves out.

Beyond the types and ranges of the schema, a scenario is bounded to what the
model holds, each bound with its reason in the message (the constants below):
entry speed (3 × the planet's escape speed: the model is made for returns
from orbit, the Moon and the planets), start and orbit altitude (100 planet
radii: the model's gravity is the planet's alone; and a start above the
interface must coast down to it within sim.t_max_s), planet size and mass
(float64 altitudes, Newtonian gravity, a surface orbit the fixed steps can
follow), the exponential atmosphere (a gas, with a scale height the step can
resolve), the ballistic coefficient (the drag's time constant, at the start and
at the terminal descent near the end of entry, within the stability limit of
the RK4 step), nose radius (Sutton–Graves' continuum stagnation flow), the aero
table's α (an angle of attack) and the deorbit burn with its errors (a retro
burn). A vehicle's `steering` (bank_only, alpha_bank) is what the guidance may
command; alpha_bank needs an α range.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, Optional

import msgspec
import numpy as np

from contract import messages as M
from simnode.physics import atmosphere as atm
from simnode.physics.frames import from_flight
from simnode.physics.layout import AERO_CONSTANT, AERO_TABLE
from simnode.physics.model import DEFAULT_END_ALT_M, Model
from simnode.physics.orbit import coast_time_s, coast_to_interface, perigee_alt_m
from simnode.physics.planets import PLANETS
from simnode.physics.transition import NoMatch, glide_match_cd_area
from simnode.physics.vehicles import VEHICLES, DragBody, Vehicle

Pos = Annotated[float, msgspec.Meta(gt=0)]
NonNeg = Annotated[float, msgspec.Meta(ge=0)]
Lat = Annotated[float, msgspec.Meta(ge=-90, le=90)]
Lon = Annotated[float, msgspec.Meta(ge=-180, le=360)]
Heading = Annotated[float, msgspec.Meta(ge=0, lt=360)]
Frac = Annotated[float, msgspec.Meta(gt=0, le=1)]

# --- the bounds of what the model holds (module doc); each message gives the reason
SPEED_MAX_ESCAPE = 3.0  # entry speed ≤ this × the planet's (surface) escape speed
ALT_MAX_RADII = 100.0  # start and orbit altitude ≤ this × the planet's radius
RADIUS_MAX_M = 1e12  # float64 holds r − R to ~0.1 mm up to here
ESCAPE_MAX_MPS = 0.01 * 299_792_458.0  # Newtonian gravity: (v/c)² ≤ 1e-4
SURFACE_PERIOD_MIN_S = 100.0  # 50 steps of the predictor's 2 s to a surface orbit
RHO0_MAX_KGPM3 = 1000.0  # an exponential atmosphere denser than water is no gas
SCALE_HEIGHT_MIN_M = 1000.0  # ~100 m a step at 11 km/s and 0.01 s
NOSE_RADIUS_MIN_M = 1e-3  # Sutton–Graves: a continuum stagnation flow
RK4_STABILITY = 2.785  # classical RK4 is stable for a decay rate λ with λ dt ≤ this


class _S(msgspec.Struct, forbid_unknown_fields=True, omit_defaults=True):
    pass


class PlanetSection(_S):
    name: Literal["venus", "earth", "mars", "jupiter"] = "earth"
    atmosphere: Optional[Literal["etkin1961", "modern", "us1976", "exponential"]] = None
    rho0_kgpm3: Optional[Pos] = None
    scale_height_m: Optional[Pos] = None
    radius_m: Optional[Pos] = None
    mu_m3ps2: Optional[Pos] = None
    rotating: bool = True
    gravity: Literal["inverse_square", "constant", "none"] = "inverse_square"
    entry_interface_m: Optional[Pos] = None


class DragBodySection(_S):
    # with jettison = "glide_match" and no cd_area_m2, the body is sized for the match
    # (simnode/physics/transition.py: the lecture's family of transition paths)
    cd_area_m2: Optional[Pos] = None
    mass_kg: NonNeg = 0.0
    jettison: Literal["command", "match_point", "glide_match"] = "command"


class VehicleSection(_S):
    preset: Literal["etkin-glider", "capsule", "ballistic", "custom"] = "etkin-glider"
    mass_kg: Optional[Pos] = None
    area_m2: Optional[Pos] = None
    cd: Optional[Pos] = None
    cl: Optional[NonNeg] = None
    aero_table: Optional[list[Annotated[list[float], msgspec.Meta(min_length=3, max_length=3)]]] = (
        None
    )
    nose_radius_m: Optional[Pos] = None
    emissivity: Optional[Frac] = None
    heatsink_mass_fraction: Optional[Frac] = None
    heatsink_cp_jpkgk: Optional[Pos] = None
    heatsink_area_m2: Optional[Pos] = None
    heatsink_q_fraction: Optional[Frac] = None
    initial_temp_k: Optional[Pos] = None
    alpha_min_deg: Optional[Annotated[float, msgspec.Meta(ge=-180, le=180)]] = None
    alpha_max_deg: Optional[Annotated[float, msgspec.Meta(ge=-180, le=180)]] = None
    bank_max_deg: Optional[Annotated[float, msgspec.Meta(ge=0, le=180)]] = None
    bank_rate_dps: Optional[NonNeg] = None
    bank_accel_dps2: Optional[NonNeg] = None
    alpha_rate_dps: Optional[NonNeg] = None
    alpha_accel_dps2: Optional[NonNeg] = None
    steering: Optional[Literal["bank_only", "alpha_bank"]] = None
    drag_body: Optional[DragBodySection] = None


class EntrySection(_S):
    speed_mps: Pos
    fpa_deg: Annotated[float, msgspec.Meta(ge=-90, le=90)]
    altitude_m: Optional[Pos] = None
    heading_deg: Heading = 90.0
    lat_deg: Lat = 0.0
    lon_deg: Lon = 0.0


class OrbitSection(_S):
    altitude_m: Pos
    lat_deg: Lat = 0.0
    lon_deg: Lon = 0.0
    heading_deg: Heading = 90.0


class DeorbitSection(_S):
    dv_mps: Pos
    pitch_deg: Annotated[float, msgspec.Meta(ge=-90, le=90)] = 0.0
    dv_error_mps: float = 0.0
    pitch_error_deg: float = 0.0


class ControlSection(_S):
    alpha_deg: Optional[Annotated[float, msgspec.Meta(ge=-180, le=180)]] = None
    bank_deg: Annotated[float, msgspec.Meta(ge=-180, le=180)] = 0.0


class DestinationSection(_S):
    lat_deg: Lat
    lon_deg: Lon
    name: str = ""


class EndSection(_S):
    altitude_m: Optional[NonNeg] = None
    speed_mps: Optional[NonNeg] = None


class LimitsSection(_S):
    load_g: Pos = 10.0
    heat_rate_wpm2: Optional[Pos] = None


class DispersionsSection(_S):
    density_factor: Annotated[float, msgspec.Meta(ge=0.1, le=10)] = 1.0
    wind_mps: Annotated[float, msgspec.Meta(ge=0, le=300)] = 0.0
    wind_from_deg: Heading = 270.0
    seed: Annotated[int, msgspec.Meta(ge=0)] = 0


class SimSection(_S):
    rate_hz: Annotated[float, msgspec.Meta(gt=0, le=10_000)] = 50.0
    dt_max_s: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.01
    t_max_s: Annotated[float, msgspec.Meta(gt=0, le=86_400)] = 4 * 3600.0


class MetaSection(_S):
    name: str = ""
    description: str = ""


class ScenarioFile(_S):
    planet: PlanetSection = msgspec.field(default_factory=PlanetSection)
    vehicle: VehicleSection = msgspec.field(default_factory=VehicleSection)
    entry: Optional[EntrySection] = None
    orbit: Optional[OrbitSection] = None
    deorbit: Optional[DeorbitSection] = None
    control: ControlSection = msgspec.field(default_factory=ControlSection)
    destination: Optional[DestinationSection] = None
    end: EndSection = msgspec.field(default_factory=EndSection)
    limits: LimitsSection = msgspec.field(default_factory=LimitsSection)
    dispersions: DispersionsSection = msgspec.field(default_factory=DispersionsSection)
    sim: SimSection = msgspec.field(default_factory=SimSection)
    meta: MetaSection = msgspec.field(default_factory=MetaSection)


class ScenarioError(ValueError):
    """A scenario file that cannot be flown; the message says where and why."""


@dataclass(frozen=True)
class Start:
    alt_m: float
    lat_deg: float
    lon_deg: float
    speed_mps: float
    fpa_deg: float
    heading_deg: float

    def initial(self, model, alpha_deg: float, bank_deg: float):
        """(x, a, c, k) rows of model at this start, at the trim given."""
        return model.initial(
            self.alt_m,
            self.lat_deg,
            self.lon_deg,
            self.speed_mps,
            self.fpa_deg,
            self.heading_deg,
            alpha_deg,
            bank_deg,
        )


@dataclass(frozen=True)
class Scenario:
    path: str
    name: str
    spec: ScenarioFile
    model: Model
    start: Start
    alpha_deg: float
    bank_deg: float
    destination: tuple[float, float] | None
    rate_hz: float
    dt_s: float  # physics step: the largest ≤ dt_max_s that divides the tick
    substeps: int
    seed: int
    toml_text: str

    def initial(self, alpha_deg: float | None = None, bank_deg: float | None = None):
        """(x, a, c, k) rows at the start, at the scenario's trim or the one given."""
        return self.start.initial(
            self.model,
            self.alpha_deg if alpha_deg is None else alpha_deg,
            self.bank_deg if bank_deg is None else bank_deg,
        )

    def with_rate(self, rate_hz: float | None) -> "Scenario":
        """The same scenario ticked at another control rate (physics step re-derived)."""
        if rate_hz is None or rate_hz == self.rate_hz:
            return self
        if not (0 < rate_hz <= 10_000):
            raise ScenarioError(f"rate {rate_hz!r} Hz: expected a number > 0 and ≤ 10000")
        n = _substeps(rate_hz, self.spec.sim.dt_max_s)
        return replace(self, rate_hz=rate_hz, substeps=n, dt_s=1.0 / (rate_hz * n))

    def info(self, epoch_ns: int):
        """The sim/scenario message: what other nodes configure themselves from."""
        m, v, dest = self.model, self.model.vehicle, self.destination
        return M.make(
            M.ScenarioInfo,
            name=self.name,
            toml=self.toml_text,
            epoch_ns=epoch_ns,
            planet=m.planet.name,
            vehicle=v.name,
            rate_hz=self.rate_hz,
            dt_s=self.dt_s,
            seed=self.seed,
            destination_lat_deg=dest[0] if dest else None,
            destination_lon_deg=dest[1] if dest else None,
            load_limit_g=m.load_limit_g,
            heat_limit_wpm2=m.heat_limit_wpm2 or None,
            alpha_min_deg=v.alpha_min_deg,
            alpha_max_deg=v.alpha_max_deg,
            bank_max_deg=v.bank_max_deg,
        )

    def to_dict(self) -> dict:
        return msgspec.to_builtins(self.spec)


# ---------------------------------------------------------------------------
def _describe(ti) -> str:
    """What a msgspec type admits, in words."""
    i = msgspec.inspect
    if isinstance(ti, i.UnionType):
        parts = [_describe(t) for t in ti.types if not isinstance(t, i.NoneType)]
        return " or ".join(parts)
    if isinstance(ti, i.LiteralType):
        return "one of " + ", ".join(repr(v) for v in ti.values)
    if isinstance(ti, (i.FloatType, i.IntType)):
        kind = "a number" if isinstance(ti, i.FloatType) else "a whole number"
        bounds = []
        for attr, sym in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            v = getattr(ti, attr)
            if v is not None:
                bounds.append(f"{sym} {v:g}")
        return kind + (" " + " and ".join(bounds) if bounds else "")
    if isinstance(ti, i.BoolType):
        return "true or false"
    if isinstance(ti, i.StrType):
        return "a string"
    if isinstance(ti, i.StructType):
        return "a table with keys " + ", ".join(f.name for f in ti.fields)
    if isinstance(ti, i.ListType):
        n0, n1 = ti.min_length, ti.max_length
        size = (
            f" of exactly {n0} items"
            if n0 is not None and n0 == n1
            else f" of at least {n0} items"
            if n0 is not None and n1 is None
            else f" of at most {n1} items"
            if n1 is not None and n0 is None
            else f" of {n0} to {n1} items"
            if n0 is not None
            else ""
        )
        return f"a list{size}, each {_describe(ti.item_type)}"
    return str(ti)


def _field_type(path: list[str]):
    ti = msgspec.inspect.type_info(ScenarioFile)
    for name in path:
        while isinstance(ti, msgspec.inspect.UnionType):
            ti = next(t for t in ti.types if not isinstance(t, msgspec.inspect.NoneType))
        if isinstance(ti, msgspec.inspect.ListType) and name.isdigit():
            ti = ti.item_type
            continue
        if not isinstance(ti, msgspec.inspect.StructType):
            return ti
        f = {f.name: f for f in ti.fields}.get(name)
        if f is None:
            return None
        ti = f.type
    return ti


def _non_finite(raw, path=()):
    """(dotted path, value) of every NaN or ±inf in the parsed TOML."""
    if isinstance(raw, float) and not math.isfinite(raw):
        yield list(path), raw
    elif isinstance(raw, dict):
        for k, v in raw.items():
            yield from _non_finite(v, path + (str(k),))
    elif isinstance(raw, list):
        for n, v in enumerate(raw):
            yield from _non_finite(v, path + (str(n),))


def _lookup(raw, path):
    cur = raw
    for k in path:
        if isinstance(cur, dict) and k in cur:
            cur = cur[k]
        elif isinstance(cur, list) and k.isdigit() and int(k) < len(cur):
            cur = cur[int(k)]
        else:
            return None
    return cur


def _validation_message(src: str, raw: dict, err: msgspec.ValidationError) -> str:
    text = str(err)
    where = text.split(" - at `$", 1)
    path = (
        [p for p in where[1].rstrip("`").replace("[", ".").replace("]", "").split(".") if p]
        if len(where) == 2
        else []
    )
    what = where[0]
    if what.startswith("Object contains unknown field"):
        name = what.split("`")[1]
        full = path + [name]
        parent = _field_type(path) if path else msgspec.inspect.type_info(ScenarioFile)
        allowed = _describe(parent) if parent is not None else "?"
        return (
            f"{src}: unknown key `{'.'.join(full)}` = {_lookup(raw, full)!r}; "
            f"allowed here: {allowed.removeprefix('a table with keys ')}"
        )
    if what.startswith("Object missing required field"):
        name = what.split("`")[1]
        full = path + [name]
        ti = _field_type(full)
        return (
            f"{src}: missing key `{'.'.join(full)}` (required: "
            f"{_describe(ti) if ti is not None else 'a value'})"
        )
    ti = _field_type(path)
    allowed = _describe(ti) if ti is not None else what
    return (
        f"{src}: key `{'.'.join(path)}` = {_lookup(raw, path)!r} is not allowed; expected {allowed}"
    )


def _err(src, key, value, allowed) -> ScenarioError:
    return ScenarioError(f"{src}: key `{key}` = {value!r} is not allowed; expected {allowed}")


def _vehicle(src: str, v: VehicleSection) -> Vehicle:
    if v.preset == "custom":
        for key in ("mass_kg", "area_m2"):
            if getattr(v, key) is None:
                raise ScenarioError(
                    f"{src}: missing key `vehicle.{key}` (required for preset "
                    f"'custom': a number > 0)"
                )
        if v.cd is None and v.aero_table is None:
            raise ScenarioError(
                f"{src}: missing key `vehicle.cd` (preset 'custom' needs "
                f"`cd` (and `cl`) or an `aero_table` of [alpha_deg, cl, cd] rows)"
            )
        base = Vehicle(
            "custom",
            v.mass_kg,
            v.area_m2,
            AERO_TABLE if v.aero_table else AERO_CONSTANT,
            cl=v.cl or 0.0,
            cd=v.cd or 0.0,
            alpha_min_deg=0.0,
            alpha_max_deg=0.0,
        )
    else:
        base = VEHICLES[v.preset]
        if v.aero_table is not None or v.cl is not None:
            if base.aero_mode != AERO_CONSTANT and v.aero_table is None:
                raise _err(
                    src,
                    "vehicle.cl",
                    v.cl,
                    f"no `cl` for preset {v.preset!r} (its "
                    f"lift comes from its aero model; use preset 'custom')",
                )
    over = {
        k: getattr(v, k)
        for k in (
            "mass_kg",
            "area_m2",
            "nose_radius_m",
            "emissivity",
            "heatsink_mass_fraction",
            "heatsink_cp_jpkgk",
            "heatsink_area_m2",
            "heatsink_q_fraction",
            "initial_temp_k",
            "alpha_min_deg",
            "alpha_max_deg",
            "bank_max_deg",
            "bank_rate_dps",
            "bank_accel_dps2",
            "alpha_rate_dps",
            "alpha_accel_dps2",
            "steering",
        )
        if getattr(v, k) is not None
    }
    if v.cd is not None:
        over["cd"] = v.cd
    if v.cl is not None and base.aero_mode == AERO_CONSTANT:
        over["cl"] = v.cl
    if v.aero_table is not None:
        rows = [tuple(r) for r in v.aero_table]
        alphas = [r[0] for r in rows]
        if any(not -180.0 <= a <= 180.0 for a in alphas):
            raise _err(
                src,
                "vehicle.aero_table",
                v.aero_table,
                "every row's alpha_deg from -180 to 180 (an angle of attack: the "
                "vehicle's α range is bounded so, and a row outside it is never flown)",
            )
        if len(rows) < 2 or any(b <= a for a, b in zip(alphas, alphas[1:])):
            raise _err(
                src,
                "vehicle.aero_table",
                v.aero_table,
                "at least two [alpha_deg, cl, cd] rows with alpha increasing",
            )
        if any(r[2] <= 0 for r in rows):
            raise _err(src, "vehicle.aero_table", v.aero_table, "cd > 0 in every row")
        over.update(aero_mode=AERO_TABLE, aero_table=tuple(rows))
        if v.alpha_min_deg is None:
            over["alpha_min_deg"] = alphas[0]
        if v.alpha_max_deg is None:
            over["alpha_max_deg"] = alphas[-1]
    if v.drag_body is not None:
        db = v.drag_body
        if db.cd_area_m2 is None and db.jettison != "glide_match":
            raise _err(
                src,
                "vehicle.drag_body.cd_area_m2",
                None,
                "a number > 0 (or none, with jettison = 'glide_match': the body sized "
                "so that the transition meets the equilibrium glide)",
            )
        # NaN until parse sizes it, once the start and the trim are known
        cda = math.nan if db.cd_area_m2 is None else db.cd_area_m2
        over["drag_body"] = DragBody(cda, db.mass_kg, db.jettison)
    veh = base.with_(**over)
    if veh.nose_radius_m < NOSE_RADIUS_MIN_M:
        raise _err(
            src,
            "vehicle.nose_radius_m",
            veh.nose_radius_m,
            f"a nose radius of at least {NOSE_RADIUS_MIN_M:g} m: the model's heating "
            f"(Sutton–Graves, q ∝ 1/√Rn) is a correlation for the continuum "
            f"stagnation flow of a blunt nose, and grows without bound for a sharp one",
        )
    if veh.alpha_min_deg > veh.alpha_max_deg:
        raise _err(
            src,
            "vehicle.alpha_min_deg",
            veh.alpha_min_deg,
            f"a number ≤ vehicle.alpha_max_deg ({veh.alpha_max_deg:g})",
        )
    if veh.steering == "alpha_bank" and veh.alpha_max_deg <= veh.alpha_min_deg:
        raise _err(
            src,
            "vehicle.steering",
            veh.steering,
            f"'bank_only' for an α range of one value ({veh.alpha_min_deg:g}°): "
            f"alpha_bank steers α too and needs vehicle.alpha_min_deg < alpha_max_deg",
        )
    return veh


def _duration(t_s: float) -> str:
    if t_s < 3 * 3600.0:
        return f"{t_s:,.0f} s"
    if t_s < 3 * 86_400.0:
        return f"{t_s / 3600.0:.1f} h"
    return f"{t_s / 86_400.0:,.1f} days"


def _check_planet(src: str, pl: PlanetSection, planet) -> None:
    """Radius and μ (file overrides): a body the model's float64 altitudes, Newtonian
    gravity and fixed steps hold."""
    if pl.radius_m is None and pl.mu_m3ps2 is None:
        return
    if planet.radius_m > RADIUS_MAX_M:
        raise _err(
            src,
            "planet.radius_m",
            pl.radius_m,
            f"a radius of at most {RADIUS_MAX_M:g} m (Jupiter's: 6.99e+07 m): beyond "
            f"it the model's float64 holds the altitude r − R to less than 0.1 mm",
        )
    key, value = (
        ("planet.mu_m3ps2", pl.mu_m3ps2)
        if pl.mu_m3ps2 is not None
        else ("planet.radius_m", pl.radius_m)
    )
    v_esc = planet.escape_speed_mps()
    if v_esc > ESCAPE_MAX_MPS:
        raise _err(
            src,
            key,
            value,
            f"a planet whose escape speed √(2μ/R) is at most 1 % of the speed of light "
            f"({ESCAPE_MAX_MPS / 1000:,.0f} km/s; this one's: {v_esc / 1000:,.0f} km/s): "
            f"the model's gravity is Newtonian, off by (v/c)² beyond",
        )
    period = 2.0 * math.pi * math.sqrt(math.pow(planet.radius_m, 3) / planet.mu_m3ps2)
    if period < SURFACE_PERIOD_MIN_S:
        raise _err(
            src,
            key,
            value,
            f"a planet whose surface orbit period 2π√(R³/μ) is at least "
            f"{SURFACE_PERIOD_MIN_S:g} s (Earth's: 5,061 s; this one's: {period:.3g} s): "
            f"the fixed steps (the guidance predictor's: 2 s) must follow an orbit "
            f"in 50 or more",
        )


def _check_altitude(src: str, key: str, alt_m: float, planet) -> None:
    top = ALT_MAX_RADII * planet.radius_m
    if alt_m > top:
        raise _err(
            src,
            key,
            alt_m,
            f"an altitude of at most {ALT_MAX_RADII:g} planet radii ({top / 1000:,.0f} km "
            f"for {planet.name}): the model's gravity is the planet's alone, and "
            f"farther out the Sun's pull (5 % of Earth's at 100 radii) is not small "
            f"beside it",
        )


def _check_burn(
    src: str, d: DeorbitSection, o: OrbitSection, model, v_max: float, speed_why: str
) -> None:
    """The deorbit burn with its errors: a retro burn, leaving a speed the model holds."""
    dv = d.dv_mps + d.dv_error_mps
    if dv <= 0.0:
        raise _err(
            src,
            "deorbit.dv_error_mps",
            d.dv_error_mps,
            f"an error that leaves a retro burn, deorbit.dv_mps + dv_error_mps > 0 "
            f"(this one: {dv:g} m/s): the burn is against the orbital velocity",
        )
    pitch = d.pitch_deg + d.pitch_error_deg
    if abs(pitch) > 90.0:
        raise _err(
            src,
            "deorbit.pitch_error_deg",
            d.pitch_error_deg,
            f"an error that keeps deorbit.pitch_deg + pitch_error_deg within ±90° "
            f"(this one: {pitch:g}°): past it the impulse points forward, no retro burn",
        )
    pl = model.planet
    r0 = pl.radius_m + o.altitude_m
    vc = math.sqrt(pl.mu_m3ps2 / r0)
    pt = math.radians(pitch)
    v_burn = math.hypot(vc - dv * math.cos(pt), dv * math.sin(pt))
    r_ei = pl.radius_m + model.ei_alt_m
    gain = {
        "inverse_square": 2.0 * pl.mu_m3ps2 * (1.0 / r_ei - 1.0 / r0),
        "constant": 2.0 * pl.surface_gravity_mps2 * (r0 - r_ei),
        "none": 0.0,
    }[model.gravity]
    v_ei = math.sqrt(v_burn * v_burn + gain)  # energy: the inertial speed at the interface
    if v_ei > v_max + pl.omega_radps * r_ei:  # (planet-relative: within Ω r of it)
        raise _err(
            src,
            "deorbit.dv_mps",
            d.dv_mps,
            f"a burn after which the entry speed is {speed_why} (this one: {v_ei / 1000:.1f} km/s)",
        )


def _check_ballistic(src: str, spec: ScenarioFile, model, start: Start) -> None:
    """A ballistic coefficient β = m/(CD S) whose drag the physics step can follow.

    The drag's time constant on the speed, dV/dt = −ρV²/(2β) + ..., is β/(ρV); the
    classical RK4 step dt is stable only while dt ρV/β ≤ RK4_STABILITY. Along an entry
    from the interface, ρV peaks either at the start (a start deep in the atmosphere)
    or at the end, where the vehicle falls at its terminal speed V_t = √(2βg/ρ) (the
    time constant V_t/2g); in between (the deceleration pulse) it is V sin γ /(√e H),
    whatever β, well inside the limit. So β is bounded at the start state and at the
    lowest altitude flown (the end altitude, or the ground), with the largest CD of the
    α range and the drag body on."""
    v = model.vehicle
    g = 0.0 if model.gravity == "none" else model.planet.surface_gravity_mps2
    dt = spec.sim.dt_max_s
    alphas = np.linspace(v.alpha_min_deg, v.alpha_max_deg, 181)
    if v.aero_table:
        nodes = [r[0] for r in v.aero_table if v.alpha_min_deg <= r[0] <= v.alpha_max_deg]
        alphas = np.concatenate([alphas, nodes])
    cd = float(np.max(v.coefficients(alphas)[1]))
    db = v.drag_body
    cda = cd * v.area_m2 + (db.cd_area_m2 if db else 0.0)
    beta = (v.mass_kg + (db.mass_kg if db else 0.0)) / cda if cda > 0.0 else math.inf
    rho0 = float(model.atmosphere.density(start.alt_m)[0]) * model.density_factor
    h_low = max(model.end_alt_m, 0.0)
    rho_low = float(model.atmosphere.density(h_low)[0]) * model.density_factor
    at_start = rho0 * start.speed_mps * dt / RK4_STABILITY
    at_end = 2.0 * rho_low * g * dt * dt / RK4_STABILITY**2
    floor = max(at_start, at_end)
    if beta >= floor:
        return
    if at_start >= at_end:
        where = f"at the start ({start.alt_m:,.0f} m, {start.speed_mps:,.0f} m/s)"
        tau = beta / (rho0 * start.speed_mps)
    else:
        vt = math.sqrt(2.0 * beta * g / rho_low)
        where = f"at {h_low:,.0f} m, falling at its terminal speed ({vt:.3g} m/s),"
        tau = vt / (2.0 * g)
    key = next(
        (k for k in ("mass_kg", "area_m2", "cd") if getattr(spec.vehicle, k) is not None), "mass_kg"
    )
    value = getattr(spec.vehicle, key)
    raise _err(
        src,
        f"vehicle.{key}",
        value if value is not None else v.mass_kg,
        f"a ballistic coefficient m/(CD S) of at least {floor:.3g} kg/m² (this "
        f"vehicle's{' with its drag body' if db else ''}: {beta:.3g} kg/m² at CD "
        f"{cd:.3g}): lighter, its drag {where} changes its speed with a time constant "
        f"of {tau:.3g} s, under 1/{RK4_STABILITY:.1f} of the physics step "
        f"(sim.dt_max_s = {dt:g} s): past the stability limit of the model's RK4",
    )


def parse(text: str, src: str = "<scenario>", check_step: bool = True) -> Scenario:
    """Validate TOML text into a Scenario, or raise ScenarioError. `check_step=False`
    leaves out the one check that runs the compiled kernels (the ballistic
    coefficient against the RK4 step), for a text the sim has already loaded."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{src}: not valid TOML: {e}") from None
    for path, value in _non_finite(raw):
        ti = _field_type(path)
        if ti is not None:  # an unknown key is reported as such by msgspec below
            allowed = _describe(ti)
            raise _err(
                src,
                ".".join(path),
                value,
                allowed.replace("a number", "a finite number")
                if "a number" in allowed
                else allowed,
            )
    try:
        spec = msgspec.convert(raw, ScenarioFile)
    except msgspec.ValidationError as e:
        raise ScenarioError(_validation_message(src, raw, e)) from None

    pl = spec.planet
    planet = PLANETS[pl.name]
    if pl.radius_m is not None or pl.mu_m3ps2 is not None:
        planet = replace(
            planet, radius_m=pl.radius_m or planet.radius_m, mu_m3ps2=pl.mu_m3ps2 or planet.mu_m3ps2
        )
    _check_planet(src, pl, planet)
    aname = pl.atmosphere or ("us1976" if pl.name == "earth" else "modern")
    if aname == "exponential":
        for key in ("rho0_kgpm3", "scale_height_m"):
            if getattr(pl, key) is None:
                raise ScenarioError(
                    f"{src}: missing key `planet.{key}` (required with "
                    f"atmosphere = 'exponential': a number > 0)"
                )
        if pl.rho0_kgpm3 > RHO0_MAX_KGPM3:
            raise _err(
                src,
                "planet.rho0_kgpm3",
                pl.rho0_kgpm3,
                f"a surface density of at most {RHO0_MAX_KGPM3:g} kg/m³ (Venus's: 65): "
                f"the exponential law is an isothermal gas's, and a fluid denser "
                f"than water is no gas",
            )
        if pl.scale_height_m < SCALE_HEIGHT_MIN_M:
            raise _err(
                src,
                "planet.scale_height_m",
                pl.scale_height_m,
                f"a scale height of at least {SCALE_HEIGHT_MIN_M:g} m (real "
                f"atmospheres: 5 to 60 km): the fixed step (110 m of path at 11 km/s "
                f"and 0.01 s) must be a small part of the length over which the "
                f"density changes",
            )
        atmos = atm.exponential(pl.rho0_kgpm3, pl.scale_height_m)
    else:
        if pl.rho0_kgpm3 is not None or pl.scale_height_m is not None:
            key = "rho0_kgpm3" if pl.rho0_kgpm3 is not None else "scale_height_m"
            raise _err(
                src,
                f"planet.{key}",
                getattr(pl, key),
                "no value unless planet.atmosphere = 'exponential'",
            )
        try:
            atmos = atm.preset(pl.name, aname)
        except ValueError:
            raise _err(
                src,
                "planet.atmosphere",
                aname,
                f"'etkin1961', 'modern' or 'exponential' for {pl.name} ('us1976' is Earth's only)",
            ) from None
    veh = _vehicle(src, spec.vehicle)
    end_alt = (
        spec.end.altitude_m
        if spec.end.altitude_m is not None
        else (DEFAULT_END_ALT_M if spec.end.speed_mps is None else 0.0)
    )
    lim = spec.limits
    disp = spec.dispersions
    model = Model(
        planet,
        atmos,
        veh,
        rotating=pl.rotating,
        gravity=pl.gravity,
        entry_interface_m=pl.entry_interface_m,
        end_alt_m=end_alt,
        end_speed_mps=spec.end.speed_mps or 0.0,
        load_limit_g=lim.load_g,
        heat_limit_wpm2=lim.heat_rate_wpm2 or 0.0,
        density_factor=disp.density_factor,
        wind_mps=disp.wind_mps,
        wind_from_deg=disp.wind_from_deg,
        t_max_s=spec.sim.t_max_s,
    )

    if spec.entry is not None and (spec.orbit is not None or spec.deorbit is not None):
        raise _err(
            src,
            "orbit" if spec.orbit is not None else "deorbit",
            msgspec.to_builtins(spec.orbit or spec.deorbit),
            "either [entry] or [orbit] with [deorbit], not both",
        )
    v_max = SPEED_MAX_ESCAPE * planet.escape_speed_mps()
    speed_why = (
        f"at most {SPEED_MAX_ESCAPE:g} × the planet's escape speed "
        f"({v_max / 1000:.1f} km/s for {planet.name}): the model (Sutton–Graves "
        f"convective heating only, a fixed step) is made for returns from orbit, the "
        f"Moon and the planets, all under 2 × escape speed"
    )
    if spec.entry is not None:
        e = spec.entry
        if e.speed_mps > v_max:
            raise _err(src, "entry.speed_mps", e.speed_mps, "an entry speed of " + speed_why)
        if e.altitude_m is not None:
            _check_altitude(src, "entry.altitude_m", e.altitude_m, planet)
        start = Start(
            e.altitude_m if e.altitude_m is not None else model.ei_alt_m,
            e.lat_deg,
            e.lon_deg,
            e.speed_mps,
            e.fpa_deg,
            e.heading_deg,
        )
    elif spec.orbit is not None and spec.deorbit is not None:
        o, d = spec.orbit, spec.deorbit
        if o.altitude_m <= model.ei_alt_m:
            raise _err(
                src,
                "orbit.altitude_m",
                o.altitude_m,
                f"a number > the entry interface ({model.ei_alt_m:.0f} m)",
            )
        _check_altitude(src, "orbit.altitude_m", o.altitude_m, planet)
        _check_burn(src, d, o, model, v_max, speed_why)
        st = coast_to_interface(
            model,
            o.altitude_m,
            o.lat_deg,
            o.lon_deg,
            o.heading_deg,
            d.dv_mps + d.dv_error_mps,
            d.pitch_deg + d.pitch_error_deg,
        )
        if st is None:
            errs = "".join(
                f" with deorbit.{k} = {getattr(d, k)!r}"
                for k in ("dv_error_mps", "pitch_error_deg")
                if getattr(d, k)
            )
            raise _err(
                src,
                "deorbit.dv_mps",
                d.dv_mps,
                "a burn that brings the vacuum perigee below the entry interface "
                f"({model.ei_alt_m:.0f} m): this one{errs} never reaches the atmosphere",
            )
        start = Start(*st)
        if start.speed_mps > v_max:
            raise _err(
                src,
                "deorbit.dv_mps",
                d.dv_mps,
                f"a burn after which the entry speed is {speed_why} (this one: "
                f"{start.speed_mps / 1000:.1f} km/s)",
            )
    else:
        missing = (
            "entry"
            if spec.orbit is None and spec.deorbit is None
            else ("deorbit" if spec.deorbit is None else "orbit")
        )
        raise ScenarioError(
            f"{src}: missing table `[{missing}]` (a scenario needs [entry] "
            f"with speed_mps and fpa_deg, or [orbit] with [deorbit])"
        )

    if start.alt_m <= end_alt:
        raise _err(
            src,
            "entry.altitude_m",
            start.alt_m,
            f"a start above the end-of-entry altitude ({end_alt:.0f} m)",
        )
    x6 = from_flight(
        start.alt_m,
        start.lat_deg,
        start.lon_deg,
        start.speed_mps,
        start.fpa_deg,
        start.heading_deg,
        planet.radius_m,
    )
    perigee = perigee_alt_m(x6, model)
    at_ei = abs(start.alt_m - model.ei_alt_m) <= 1e-3
    if at_ei and (start.fpa_deg > 0.0 or perigee >= model.ei_alt_m - 1.0):
        # counted as entered at once, then outbound: a skip-out at t = 0
        raise _err(
            src,
            "entry.fpa_deg",
            start.fpa_deg,
            f"a number < 0 at the entry interface ({model.ei_alt_m / 1000:.1f} km): "
            f"this entry {'climbs' if start.fpa_deg > 0.0 else 'grazes'} out at once "
            f"and never reaches the atmosphere",
        )
    if perigee > model.ei_alt_m and start.alt_m >= model.ei_alt_m:
        raise _err(
            src,
            "entry.fpa_deg",
            start.fpa_deg,
            f"an entry that reaches the atmosphere: this one's vacuum perigee is "
            f"{perigee / 1000:.1f} km, above the entry interface "
            f"({model.ei_alt_m / 1000:.1f} km)",
        )
    if start.alt_m > model.ei_alt_m and not at_ei:
        t = coast_time_s(x6, model, model.ei_alt_m)
        if t is not None and t > model.t_max_s:
            took = (
                "never comes down to it (gravity 'none': a straight line)"
                if math.isinf(t)
                else f"takes {_duration(t)} in vacuum"
            )
            raise _err(
                src,
                "entry.altitude_m",
                start.alt_m,
                f"a start whose coast down to the entry interface "
                f"({model.ei_alt_m / 1000:.1f} km) ends within sim.t_max_s "
                f"({model.t_max_s:g} s), the flight's time limit: this one {took}",
            )

    v = veh
    alpha = (
        spec.control.alpha_deg
        if spec.control.alpha_deg is not None
        else (
            v.default_alpha_deg
            if v.alpha_min_deg <= v.default_alpha_deg <= v.alpha_max_deg
            else v.alpha_min_deg
        )
    )
    if not v.alpha_min_deg <= alpha <= v.alpha_max_deg:
        raise _err(
            src,
            "control.alpha_deg",
            alpha,
            f"a number from {v.alpha_min_deg:g} to {v.alpha_max_deg:g} "
            f"(the range of vehicle {v.name!r})",
        )
    if abs(spec.control.bank_deg) > v.bank_max_deg:
        raise _err(
            src,
            "control.bank_deg",
            spec.control.bank_deg,
            f"a number from {-v.bank_max_deg:g} to {v.bank_max_deg:g} "
            f"(the bank limit of vehicle {v.name!r})",
        )
    if v.drag_body is not None and math.isnan(v.drag_body.cd_area_m2):
        model = _sized_for_glide_match(src, spec, model, start, alpha)
    if check_step:
        _check_ballistic(src, spec, model, start)
    dest = (spec.destination.lat_deg, spec.destination.lon_deg) if spec.destination else None
    rate = spec.sim.rate_hz
    substeps = _substeps(rate, spec.sim.dt_max_s)
    return Scenario(
        src,
        spec.meta.name or Path(src).stem,
        spec,
        model,
        start,
        alpha,
        spec.control.bank_deg,
        dest,
        rate,
        1.0 / (rate * substeps),
        substeps,
        disp.seed,
        text,
    )


def _sized_for_glide_match(src, spec, model, start, alpha_deg):
    """The model with its drag body sized so that the transition from the start meets
    the equilibrium glide at the match point (transition.glide_match_cd_area)."""
    row = start.initial(model, alpha_deg, spec.control.bank_deg)
    try:
        cda = glide_match_cd_area(model, row, alpha_deg)
    except NoMatch as e:
        raise ScenarioError(f"{src}: vehicle.drag_body (jettison = 'glide_match'): {e}") from None
    veh = model.vehicle
    return replace(model, vehicle=veh.with_(drag_body=replace(veh.drag_body, cd_area_m2=cda)))


def _substeps(rate_hz: float, dt_max_s: float) -> int:
    """Physics steps per control tick: the fewest that keep the step ≤ dt_max_s."""
    return max(1, math.ceil(1.0 / (rate_hz * dt_max_s) - 1e-9))


def load(path: str | Path) -> Scenario:
    """A scenario by file path or by the name of a shipped preset."""
    p = Path(path)
    if not p.exists():
        preset = resources.files("simnode.scenarios").joinpath(f"{path}.toml")
        if preset.is_file():
            return parse(preset.read_text(), f"{path}.toml")
        raise ScenarioError(
            f"{path}: no such file, and no preset of that name "
            f"(presets: {', '.join(preset_names())})"
        )
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: cannot read: {e}") from None
    return parse(text, str(path))


def preset_names() -> list[str]:
    d = resources.files("simnode.scenarios")
    return sorted(f.name[:-5] for f in d.iterdir() if f.name.endswith(".toml"))


def from_info(info) -> Scenario:
    """The Scenario of the sim's sim/scenario message, at the sim's control rate: what
    every node configures itself from (ScenarioError if the text does not parse).
    The sim has checked this text against its step: a node configured from it does
    not load the compiled kernels before it joins (the console and the recorder never
    load them; guidance does in its first cycle)."""
    return parse(info.toml, info.name, check_step=False).with_rate(info.rate_hz)
