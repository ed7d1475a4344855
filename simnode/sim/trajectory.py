"""Open-loop flight of a scenario without a bus: `reentry trajectory`.

The same `Simulation.tick()` as the sim node, driven by the scenario's trim,
overrides, or a command profile sampled at the start of each tick.
"""

from __future__ import annotations

from simnode.profile import Profile
from simnode.scenario import Scenario
from simnode.sim.simulation import Simulation

CSV_COLUMNS = (
    "step",
    "t_s",
    "lat_deg",
    "lon_deg",
    "alt_m",
    "speed_mps",
    "fpa_deg",
    "heading_deg",
    "alpha_deg",
    "bank_deg",
    "load_g",
    "heat_rate_wpm2",
    "rad_eq_temp_k",
    "heatsink_temp_k",
    "heat_load_jpm2",
    "range_m",
    "phase",
    "drag_body_attached",
)


def fly(
    scenario: Scenario,
    alpha_deg: float | None = None,
    bank_deg: float | None = None,
    profile: Profile | None = None,
    record: bool = False,
    on_tick=None,
):
    """Fly to the end; returns (summary dict, list of per-tick state dicts if record)."""
    sim = Simulation(scenario)
    sim.reset(alpha_deg, bank_deg)
    rows = [sim.observe()] if record else []
    while not sim.done:
        if profile is not None:
            cmd = profile.at(sim.t_s)
            if cmd is not None:
                sim.command(cmd.alpha_deg, cmd.bank_deg, cmd.jettison)
        sim.tick()
        if record:
            rows.append(sim.observe())
        if on_tick is not None:
            on_tick(sim)
    return sim.summary(), rows
