"""Valid random scenarios, seeded: the scenario space users write, for tests and benches.

`generate(seed)` draws one scenario file (TOML text) from `random.Random(seed)`:

- planet (Venus, Earth, Mars, Jupiter) and atmosphere (the lecture's 1961
  model, the modern exponential, U.S. 1976 on Earth, a custom exponential),
  rotating or not;
- vehicle: the glider, the capsule, a custom capsule-like vehicle (the
  capsule's numbers under preset "custom", steered in bank only), a custom
  lifting body, or the ballistic body;
- entry speed from circular speed to 1.05 × escape speed at the interface;
  the flight-path angle inside the corridor (`guidance_node.corridor`) of that
  planet, vehicle and speed, away from its edges by a tenth of its width;
- heading, latitude and longitude anywhere: a share of starts near a pole and
  across the date line;
- a start at the interface or above it (coasting down to it first);
- a destination inside the footprint of the start (`kind` "inside"), outside
  it ("outside"), or none ("none"): inside is a convex combination of the
  landings of valid constant trims (a grid triangle's interior for a vehicle
  flown in α and σ; between the two signs of one constant bank for a vehicle
  steered in bank only), outside is beyond the longest valid landing.

Draws that cannot fly (no corridor at that speed, a footprint with no valid
trim) are drawn again from the same generator, so a seed always gives the same
scenario. The result is parsed by `simnode.scenario.parse`, as a user's file is.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np

from guidance_node.corridor import corridor
from guidance_node.footprint import TrackFrame, footprint, has_lift
from guidance_node.predictor import Predictor, initial_state
from guidance_node.steering import auto_mode
from reentry import closedloop
from simnode.physics.planets import PLANETS
from simnode.scenario import ScenarioError, parse

PLANET_WEIGHTS = {"earth": 0.55, "mars": 0.2, "venus": 0.15, "jupiter": 0.1}
ATMOSPHERES = {
    "earth": ("us1976", "etkin1961", "modern", "exponential"),
    "mars": ("etkin1961", "modern", "exponential"),
    "venus": ("etkin1961", "modern", "exponential"),
    "jupiter": ("modern", "exponential"),
}
# a custom exponential near the planet's modern one: rho0 kg/m³, scale height m
EXPONENTIAL = {
    "earth": (1.225, 7_200.0),
    "mars": (0.020, 11_100.0),
    "venus": (65.0, 15_900.0),
    "jupiter": (0.16, 27_000.0),
}
VEHICLE_WEIGHTS = {
    "glider": 0.35,
    "capsule": 0.25,
    "custom-capsule": 0.15,
    "custom-lifting": 0.15,
    "ballistic": 0.10,
}
KIND_WEIGHTS = {"inside": 0.65, "outside": 0.2, "none": 0.15}
CAPSULE_TABLE = [[0.0, 0.0, 1.60], [10.0, 0.20, 1.50], [20.0, 0.39, 1.30], [30.0, 0.52, 1.05]]
MAX_DRAWS = 40


@dataclass(frozen=True)
class Generated:
    seed: int
    name: str
    toml: str
    kind: str  # inside | outside | none: the destination's draw
    planet: str
    vehicle: str  # the VEHICLE_WEIGHTS key
    bank_only: bool
    above_interface: bool
    corridor_fpa_deg: tuple[float, float]  # (undershoot, overshoot) at the interface

    def scenario(self):
        return parse(self.toml, f"{self.name}.toml")


def _pick(rng: random.Random, weights: dict) -> str:
    return rng.choices(list(weights), weights=list(weights.values()))[0]


def _vehicle_toml(kind: str, rng: random.Random) -> tuple[str, str, bool]:
    """([vehicle] and [control] tables, the trim α line, bank only?)."""
    if kind == "glider":
        a = rng.uniform(25.0, 60.0)
        return 'preset = "etkin-glider"\n', f"alpha_deg = {a:.3f}\n", False
    if kind == "capsule":
        return 'preset = "capsule"\n', "alpha_deg = 20.0\n", True
    if kind == "custom-capsule":
        mass = rng.uniform(3_000.0, 9_000.0)
        return (
            'preset = "custom"\nsteering = "bank_only"\n'
            f"mass_kg = {mass:.1f}\narea_m2 = 12.0\nnose_radius_m = 4.7\n"
            f"aero_table = {CAPSULE_TABLE}\nalpha_min_deg = 0.0\nalpha_max_deg = 30.0\n"
            "bank_max_deg = 180.0\nbank_rate_dps = 20.0\n",
            "alpha_deg = 20.0\n",
            True,
        )
    if kind == "custom-lifting":
        ld = rng.uniform(0.6, 1.6)
        cd = rng.uniform(0.6, 1.2)
        mass = rng.uniform(2_000.0, 12_000.0)
        table = [
            [0.0, 0.0, cd * 0.6],
            [20.0, 0.6 * ld * cd, 0.8 * cd],
            [40.0, ld * cd, cd],
            [60.0, 0.7 * ld * cd, 1.3 * cd],
        ]
        tbl = "[" + ", ".join(f"[{a:.1f}, {cl:.4f}, {c:.4f}]" for a, cl, c in table) + "]"
        return (
            'preset = "custom"\n'
            f"mass_kg = {mass:.1f}\narea_m2 = 20.0\nnose_radius_m = 1.0\n"
            f"aero_table = {tbl}\nalpha_min_deg = 5.0\nalpha_max_deg = 60.0\n"
            "bank_max_deg = 80.0\n",
            f"alpha_deg = {rng.uniform(25.0, 45.0):.3f}\n",
            False,
        )
    return 'preset = "ballistic"\n', "", False


def _start(rng: random.Random) -> tuple[float, float, float]:
    """(lat, lon, heading) anywhere, with a share near a pole and across the date line."""
    u = rng.random()
    if u < 0.15:
        lat = math.copysign(rng.uniform(80.0, 89.5), rng.random() - 0.5)
    else:
        lat = math.degrees(math.asin(rng.uniform(-1.0, 1.0)))
    lon = rng.uniform(170.0, 189.0) if rng.random() < 0.2 else rng.uniform(-180.0, 180.0)
    if lon > 180.0:
        lon -= 360.0
    return lat, lon, rng.uniform(0.0, 359.9)


def _toml(
    name, planet, atmos, rotating, vehicle, control, speed, fpa, alt, lat, lon, hdg, dest, load_g
):
    lines = [
        f'[meta]\nname = "{name}"\ndescription = "generated"\n',
        f'[planet]\nname = "{planet}"\natmosphere = "{atmos}"\n'
        f"rotating = {'true' if rotating else 'false'}\n",
    ]
    if atmos == "exponential":
        rho0, h = EXPONENTIAL[planet]
        lines[-1] += f"rho0_kgpm3 = {rho0}\nscale_height_m = {h}\n"
    lines.append("[vehicle]\n" + vehicle)
    entry = (
        f"[entry]\nspeed_mps = {speed:.3f}\nfpa_deg = {fpa:.5f}\nheading_deg = {hdg:.4f}\n"
        f"lat_deg = {lat:.5f}\nlon_deg = {lon:.5f}\n"
    )
    if alt is not None:
        entry += f"altitude_m = {alt:.1f}\n"
    lines.append(entry)
    lines.append("[control]\n" + control + "bank_deg = 0.0\n")
    if dest is not None:
        lines.append(
            f'[destination]\nname = "target"\nlat_deg = {dest[0]:.6f}\nlon_deg = {dest[1]:.6f}\n'
        )
    lines.append(f"[limits]\nload_g = {load_g:g}\n")
    return "\n".join(lines)


def _destination(sc, bank_only: bool, kind: str, rng: random.Random):
    """(lat, lon) inside or outside the footprint of the start, or None if it has no
    valid trim."""

    pr = Predictor(sc)
    st = initial_state(sc)
    R = sc.model.planet.radius_m
    if bank_only:
        mags = np.linspace(0.0, min(sc.model.vehicle.bank_max_deg, 170.0), 35)
        trims = [(sc.alpha_deg, m) for m in mags] + [(sc.alpha_deg, -m) for m in mags]
        p = pr.predict(st, trims, slew=False)
        n = len(mags)
        both = [i for i in range(n) if p.valid[i] and p.valid[n + i]]
        if not both:
            return None
        pts = [(p.lat_deg[i], p.lon_deg[i]) for i in range(2 * n) if p.valid[i]]
        if kind == "inside":
            # a constant bank well inside the valid magnitudes: the edge ones are where a
            # limit or a skip-out bounds the footprint, which no mission aims at
            k = len(both)
            i = rng.choice(both[k // 5 : k - k // 5] or both)
            w = rng.uniform(0.25, 0.75)
            return _mix(R, (p.lat_deg[i], p.lon_deg[i]), (p.lat_deg[n + i], p.lon_deg[n + i]), w)
    else:
        fp = footprint(pr, st, destination=None, slew=False)
        if not len(fp.cells):
            return None
        if kind == "inside":
            # a triangle whose corners are interior trims (their grid neighbours all valid)
            na, nb = fp.shape
            ok = fp.grid.valid.reshape(na, nb)
            inner = np.zeros_like(ok)
            inner[1:-1, 1:-1] = (
                ok[1:-1, 1:-1] & ok[:-2, 1:-1] & ok[2:, 1:-1] & ok[1:-1, :-2] & ok[1:-1, 2:]
            )
            a_ax, b_ax = np.asarray(fp.alphas_deg), np.asarray(fp.banks_deg)

            def interior(trim):
                i = int(np.argmin(np.abs(a_ax - trim[0])))
                j = int(np.argmin(np.abs(b_ax - trim[1])))
                return bool(inner[i, j])

            cells = [
                c for c in range(len(fp.cells)) if all(interior(t) for t in fp.cell_trims[c])
            ] or list(range(len(fp.cells)))
            k = rng.choice(cells)
            w = np.array([rng.uniform(0.2, 1.0) for _ in range(3)])
            w /= w.sum()
            uv = w @ fp.cells[k]
            lat, lon = fp.plane.back(uv)
            return float(lat), float(lon)
        g = fp.grid
        pts = [(g.lat_deg[i], g.lon_deg[i]) for i in np.flatnonzero(g.valid)]
    # outside: beyond the longest valid landing along the track, by a third of the span
    frame = TrackFrame.of_state(st, R)
    along = [float(frame.coords(a, b)[0]) for a, b in pts]
    far = pts[int(np.argmax(along))]
    near = pts[int(np.argmin(along))]
    return _mix(R, near, far, 1.0 + rng.uniform(0.3, 0.6))


def _mix(radius_m, a, b, w):
    """The point a fraction w of the way from a to b on their great circle (w > 1: beyond)."""

    def unit(lat, lon):
        la, lo = np.radians(lat), np.radians(lon)
        return np.array([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])

    ua, ub = unit(*a), unit(*b)
    ang = math.acos(max(-1.0, min(1.0, float(ua @ ub))))
    if ang < 1e-9:
        return float(a[0]), float(a[1])
    s = math.sin(ang)
    u = (math.sin((1 - w) * ang) * ua + math.sin(w * ang) * ub) / s
    u /= np.linalg.norm(u)
    return (
        float(math.degrees(math.asin(max(-1.0, min(1.0, u[2]))))),
        float(math.degrees(math.atan2(u[1], u[0]))),
    )


def generate(seed: int) -> Generated:
    """One valid scenario from the seed (see the module doc)."""
    rng = random.Random(seed)
    name = f"gen-{seed}"
    for _ in range(MAX_DRAWS):
        planet = _pick(rng, PLANET_WEIGHTS)
        atmos = rng.choice(ATMOSPHERES[planet])
        rotating = rng.random() < 0.7
        vkind = _pick(rng, VEHICLE_WEIGHTS)
        vehicle, control, bank_only = _vehicle_toml(vkind, rng)
        kind = "none" if vkind == "ballistic" else _pick(rng, KIND_WEIGHTS)
        lat, lon, hdg = _start(rng)
        pl = PLANETS[planet]
        # a ballistic body needs the lecture's load allowance only at shallow angles
        load_g = 10.0 if vkind != "ballistic" else 400.0
        probe = _toml(
            name,
            planet,
            atmos,
            rotating,
            vehicle,
            control,
            pl.circular_speed_mps(0.0),
            -5.0,
            None,
            lat,
            lon,
            hdg,
            None,
            load_g,
        )
        try:
            sc0 = parse(probe)
        except ScenarioError:
            continue
        ei = sc0.model.ei_alt_m
        v_c, v_e = pl.circular_speed_mps(ei), pl.escape_speed_mps(ei)
        speed = rng.uniform(v_c, 1.05 * v_e)
        try:
            sc1 = parse(
                _toml(
                    name,
                    planet,
                    atmos,
                    rotating,
                    vehicle,
                    control,
                    speed,
                    -5.0,
                    None,
                    lat,
                    lon,
                    hdg,
                    None,
                    load_g,
                )
            )
        except ScenarioError:
            continue
        c = corridor(sc1)
        if not c.get("exists"):
            continue
        under, over = c["undershoot_fpa_deg"], c["overshoot_fpa_deg"]
        width = over - under
        fpa = rng.uniform(under + 0.1 * width, over - 0.1 * width)
        above = rng.random() < 0.25
        alt = None
        if above:
            # up to 60 km above the interface: the coast steepens the angle by a fraction
            # of a degree, well inside the corridor's margins
            alt = ei + rng.uniform(5_000.0, 60_000.0)
        text = _toml(
            name,
            planet,
            atmos,
            rotating,
            vehicle,
            control,
            speed,
            fpa,
            alt,
            lat,
            lon,
            hdg,
            None,
            load_g,
        )
        try:
            sc = parse(text, f"{name}.toml")
        except ScenarioError:
            continue
        dest = None
        if kind != "none":
            dest = _destination(sc, bank_only, kind, rng)
            if dest is None:
                continue
            text = _toml(
                name,
                planet,
                atmos,
                rotating,
                vehicle,
                control,
                speed,
                fpa,
                alt,
                lat,
                lon,
                hdg,
                dest,
                load_g,
            )
            try:
                parse(text, f"{name}.toml")
            except ScenarioError:
                continue
        return Generated(
            seed=seed,
            name=name,
            toml=text,
            kind=kind,
            planet=planet,
            vehicle=vkind,
            bank_only=bank_only,
            above_interface=above,
            corridor_fpa_deg=(float(under), float(over)),
        )
    raise RuntimeError(f"scenario seed {seed}: no flyable draw in {MAX_DRAWS} tries")


# --------------------------------------------------------------------------- flying them

COMPLETE = ("landed", "skipped_out", "ground_impact")
INSIDE_MISS_M = {"alpha_bank": 1_000.0, "bank_only": 5_000.0}  # the targets, by steering


@dataclass(frozen=True)
class Result:
    """One generated scenario flown closed loop (`reentry.closedloop.fly`)."""

    seed: int
    planet: str
    vehicle: str
    steering: str  # alpha_bank | bank_only (| none without lift)
    kind: str  # the destination's draw: inside | outside | none
    above_interface: bool
    mode: str  # the guidance mode
    pilot: str
    outcome: str
    complete: bool  # ended as a flight ends (not aborted, not an error)
    miss_m: float | None
    peak_load_g: float
    limits_exceeded: list[str]
    limits_foreseen: bool  # guidance said "limits" (no valid trim) before the end
    reasons: dict[str, int]
    pilot_holding_steps: int
    commands: int
    within_target: bool | None  # inside: the miss under INSIDE_MISS_M; else None
    wall_s: float

    @property
    def failure(self) -> str | None:
        """Why this run misses the bench's targets, or None."""
        if not self.complete:
            return f"outcome {self.outcome}"
        if self.pilot_holding_steps:
            return f"the pilot held for want of guidance {self.pilot_holding_steps} steps"
        if self.limits_exceeded and not self.limits_foreseen:
            return f"limit exceeded unforeseen: {', '.join(self.limits_exceeded)}"
        if self.within_target is False:
            return f"inside, missed by {self.miss_m / 1000:.2f} km"
        return None


def fly(
    g: Generated, mode: str = "wingrove", pilot: str = "autopilot", rate_hz: float = 10.0
) -> Result:
    """Fly a generated scenario closed loop in process, as the nodes in lockstep would."""
    sc = g.scenario()
    f = closedloop.fly(sc, pilot, mode=mode, rate_hz=rate_hz)
    s = f.summary
    v = sc.model.vehicle
    steering = auto_mode(v) if has_lift(v) else "none"
    inside = g.kind == "inside" and s["miss_m"] is not None
    return Result(
        seed=g.seed,
        planet=g.planet,
        vehicle=g.vehicle,
        steering=steering,
        kind=g.kind,
        above_interface=g.above_interface,
        mode=mode,
        pilot=pilot,
        outcome=s["outcome"],
        complete=s["outcome"] in COMPLETE,
        miss_m=s["miss_m"],
        peak_load_g=s["peak_load_g"],
        limits_exceeded=sorted(s["limits_exceeded"]),
        limits_foreseen=f.reasons.get("limits", 0) > 0,
        reasons=f.reasons,
        pilot_holding_steps=f.pilot_holding_steps,
        commands=f.commands,
        within_target=(s["miss_m"] <= INSIDE_MISS_M.get(steering, 1_000.0)) if inside else None,
        wall_s=f.wall_s,
    )
