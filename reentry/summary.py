"""A flight's summary for a person, as `trajectory`, `run` and `fly` print it."""

from __future__ import annotations

from simnode.physics.constants import FT_M, MILE_M, k_to_f


def print_summary(s: dict) -> None:
    """A flight's summary (Simulation.summary) for a person: SI first, imperial beside."""
    ft = lambda m: f"{m:,.0f} m ({m / FT_M:,.0f} ft)" if m is not None else "none"
    print(f"scenario            {s['scenario']}")
    print(f"outcome             {s['outcome']}")
    print(f"time of flight      {s['time_of_flight_s']:.1f} s")
    print(f"peak load           {s['peak_load_g']:.2f} g at {s['t_peak_load_s']:.1f} s")
    print(f"peak heat rate      {s['peak_heat_rate_wpm2'] / 1e4:.1f} W/cm²")
    print(
        f"peak rad-eq temp    {s['peak_rad_eq_temp_k']:.0f} K ({k_to_f(s['peak_rad_eq_temp_k']):.0f} °F)"
    )
    print(f"heat load           {s['heat_load_jpm2'] / 1e7:.2f} kJ/cm²")
    print(f"first dip           {ft(s['first_dip_alt_m'])}")
    print(f"range               {s['range_m'] / 1000:,.1f} km ({s['range_m'] / MILE_M:,.0f} mi)")
    ne = s.get("numerical_error")
    where, miss = _where(s["outcome"], ne)
    print(f"{where:<20}{s['landing_lat_deg']:.4f}°, {s['landing_lon_deg']:.4f}°")
    if s["miss_m"] is not None:
        print(f"{miss:<20}{s['miss_m'] / 1000:,.2f} km")
    for name, d in s["limits_exceeded"].items():
        print(
            f"LIMIT EXCEEDED      {name} > {d['limit']:g} for {d['duration_s']:.1f} s "
            f"(longest {d['longest_s']:.1f} s)"
        )
    if ne:
        print(
            f"NUMERICAL ERROR     {ne['variable']} went non-finite in physics step "
            f"{ne['step']} (from t = {ne['t_s']:.2f} s): the flight ended at the last "
            f"finite state; the figures above are up to there"
        )


def _where(outcome: str, numerical_error) -> tuple[str, str]:
    """What the summary's last point is, and what its distance to the destination is
    called: a landing and its miss only when the flight came down."""
    if numerical_error:
        return "last finite point", "to destination"
    if outcome in ("landed", "ground_impact"):
        return "landing point", "miss"
    if outcome == "skipped_out":
        return "skip-out point", "to destination"
    return "position at stop", "to destination"
