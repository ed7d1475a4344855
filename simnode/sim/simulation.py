"""The simulation as a pure object: state, commands, one control tick at a time.

No clocks and no I/O: the sim node calls `tick()` from its loop, `reentry
trajectory` calls it from a plain loop, and both get the same numbers. A tick
holds the command for `substeps` physics steps (the command applies from the
step after it was accepted).
"""

from __future__ import annotations

import math

import numpy as np

from contract import messages as M
from simnode.physics.dynamics import observe
from simnode.physics.frames import great_circle_m
from simnode.physics.integrate import SCRATCH_SHAPE, advance
from simnode.physics.layout import (
    A_ALPHA,
    A_BANK,
    C_ALPHA,
    C_ATTACHED,
    C_BANK,
    EVENT_NAMES,
    K_ATTACHED,
    K_BAD_VAR,
    K_DIP_ALT,
    K_DIP_FOUND,
    K_ENTERED,
    K_HEAT_OVER_MAX_S,
    K_HEAT_OVER_S,
    K_LAT0,
    K_LOAD_OVER_MAX_S,
    K_LOAD_OVER_S,
    K_LON0,
    K_NEV,
    K_OUTCOME,
    K_PEAK_LOAD,
    K_PEAK_Q,
    K_PEAK_TRAD,
    K_PEAK_TS,
    K_STEP,
    K_T,
    K_T_JETTISON,
    K_T_PEAK_LOAD,
    NO,
    O_ALT,
    O_FPA,
    O_HEADING,
    O_LAT,
    O_LOAD,
    O_LON,
    O_Q,
    O_QDYN,
    O_QLOAD,
    O_RHO,
    O_SPEED,
    O_TRAD,
    O_TS,
    OUT_FLYING,
    OUT_NUMERICAL_ERROR,
    OUTCOME_NAMES,
    X_NAMES,
)
from simnode.scenario import Scenario

PHASES = ("exo", "entry", "ended")


class Simulation:
    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.model = scenario.model
        self.p = self.model.params()
        self.lnrho = self.model.lnrho
        self.aero = self.model.aero
        self.dt = scenario.dt_s
        self.substeps = scenario.substeps
        self._w = np.empty(SCRATCH_SHAPE)
        self._ev = np.zeros((32, 3))
        self._o = np.empty(NO)
        self.reset()

    def reset(self, alpha_deg: float | None = None, bank_deg: float | None = None) -> None:
        """Start over, at the scenario's trim or another one (the attitude at rest there)."""
        self.x, self.a, self.c, self.k = self.scenario.initial(alpha_deg, bank_deg)
        self.tick_index = 0
        self.events: list[dict] = []
        if self.k[K_ENTERED] > 0:
            self.events.append(
                {"event": "entry_interface", "t_s": 0.0, "value": self.scenario.start.speed_mps}
            )

    # -- commands ------------------------------------------------------------
    def command(
        self, alpha_deg: float | None = None, bank_deg: float | None = None, jettison: bool = False
    ) -> None:
        """Set the command for the next tick (None keeps the current one)."""
        if alpha_deg is not None:
            self.c[C_ALPHA] = math.radians(alpha_deg)
        if bank_deg is not None:
            self.c[C_BANK] = math.radians(bank_deg)
        if jettison:
            self.c[C_ATTACHED] = 0.0

    @property
    def done(self) -> bool:
        return self.k[K_OUTCOME] != OUT_FLYING

    @property
    def t_s(self) -> float:
        return float(self.k[K_T])

    def tick(self) -> list[dict]:
        """Advance one control tick; returns the events located inside it."""
        new: list[dict] = []
        left = self.substeps
        while left > 0 and not self.done:
            self.k[K_NEV] = 0
            left -= advance(
                self.x,
                self.a,
                self.c,
                self.k,
                self.p,
                self.lnrho,
                self.aero,
                self.dt,
                left,
                self._ev,
                self._w,
            )
            for i in range(int(self.k[K_NEV])):
                code, t, val = self._ev[i]
                new.append({"event": EVENT_NAMES[int(code)], "t_s": float(t), "value": float(val)})
        self.k[K_NEV] = 0
        self.tick_index += 1
        self.events.extend(new)
        return new

    # -- observation -----------------------------------------------------------
    def observe(self) -> dict:
        o = self._o
        observe(
            self.x,
            self.a[A_ALPHA],
            self.a[A_BANK],
            self.k[K_ATTACHED],
            self.p,
            self.lnrho,
            self.aero,
            o,
        )
        k = self.k
        lat, lon = math.degrees(o[O_LAT]), math.degrees(o[O_LON])
        R = self.model.planet.radius_m
        phase = 2 if self.done else (1 if k[K_ENTERED] > 0 else 0)
        st = {
            "step": self.tick_index,
            "t_s": float(k[K_T]),
            "lat_deg": lat,
            "lon_deg": lon,
            "alt_m": float(o[O_ALT]),
            "speed_mps": float(o[O_SPEED]),
            "fpa_deg": math.degrees(o[O_FPA]),
            "heading_deg": math.degrees(o[O_HEADING]),
            "alpha_deg": math.degrees(self.a[A_ALPHA]),
            "bank_deg": math.degrees(self.a[A_BANK]),
            "alpha_cmd_deg": math.degrees(self.c[C_ALPHA]),
            "bank_cmd_deg": math.degrees(self.c[C_BANK]),
            "load_g": float(o[O_LOAD]),
            "heat_rate_wpm2": float(o[O_Q]),
            "rad_eq_temp_k": float(o[O_TRAD]),
            "heatsink_temp_k": float(o[O_TS]),
            "heat_load_jpm2": float(o[O_QLOAD]),
            "density_kgpm3": float(o[O_RHO]),
            "dyn_pressure_pa": float(o[O_QDYN]),
            "range_m": great_circle_m(float(k[K_LAT0]), float(k[K_LON0]), lat, lon, R),
            "phase": PHASES[phase],
            "drag_body_attached": bool(k[K_ATTACHED] > 0),
        }
        dest = self.scenario.destination
        st["range_to_go_m"] = (
            great_circle_m(lat, lon, float(dest[0]), float(dest[1]), R) if dest else None
        )
        return st

    def state_message(
        self, paused: bool = False, control_seq: int = -1, control_pilot_id: str = ""
    ):
        """The sim/state message of the current tick (t_ns: sim time, integer ns);
        control_*: which pilot/control set the command in effect (the node knows)."""
        d = self.observe()
        t_ns = round(d.pop("t_s") * 1e9)
        return M.make(
            M.SimState,
            t_ns=t_ns,
            paused=paused,
            control_seq=control_seq,
            control_pilot_id=control_pilot_id,
            **d,
        )

    def numerical_error(self) -> dict | None:
        """Where the flight went non-finite (outcome numerical_error), else None: the
        physics step that failed (counted from 1), the sim time it started from (the
        last finite state's, where the flight ended) and the first state variable it
        made non-finite, e.g. "x[7] (heatsink_temp_k)"."""
        k = self.k
        if int(k[K_OUTCOME]) != OUT_NUMERICAL_ERROR:
            return None
        i = int(k[K_BAD_VAR])
        return {
            "step": int(k[K_STEP]) + 1,
            "t_s": float(k[K_T]),
            "variable": f"x[{i}] ({X_NAMES[i]})" if 0 <= i < len(X_NAMES) else f"x[{i}]",
        }

    def summary(self) -> dict:
        """The outcome and figures of `reentry trajectory --json` (after a numerical
        error, the landing_* figures are the last finite state's)."""
        k = self.k
        st = self.observe()
        lim = {}
        if k[K_LOAD_OVER_S] > 0:
            lim["load_g"] = {
                "limit": self.model.load_limit_g,
                "duration_s": float(k[K_LOAD_OVER_S]),
                "longest_s": float(k[K_LOAD_OVER_MAX_S]),
            }
        if k[K_HEAT_OVER_S] > 0:
            lim["heat_rate_wpm2"] = {
                "limit": self.model.heat_limit_wpm2,
                "duration_s": float(k[K_HEAT_OVER_S]),
                "longest_s": float(k[K_HEAT_OVER_MAX_S]),
            }
        dest = self.scenario.destination
        return {
            "scenario": self.scenario.name,
            "outcome": OUTCOME_NAMES[int(k[K_OUTCOME])],
            "numerical_error": self.numerical_error(),
            "limits_exceeded": lim,
            "peak_load_g": float(k[K_PEAK_LOAD]),
            "t_peak_load_s": float(k[K_T_PEAK_LOAD]),
            "peak_heat_rate_wpm2": float(k[K_PEAK_Q]),
            "peak_rad_eq_temp_k": float(k[K_PEAK_TRAD]),
            "peak_heatsink_temp_k": float(k[K_PEAK_TS]),
            "heat_load_jpm2": st["heat_load_jpm2"],
            "first_dip_alt_m": float(k[K_DIP_ALT]) if k[K_DIP_FOUND] > 0 else None,
            "time_of_flight_s": float(k[K_T]),
            "range_m": st["range_m"],
            "landing_lat_deg": st["lat_deg"],
            "landing_lon_deg": st["lon_deg"],
            "landing_alt_m": st["alt_m"],
            "landing_speed_mps": st["speed_mps"],
            "miss_m": st["range_to_go_m"],
            "destination": list(dest) if dest else None,
            "jettison_t_s": float(k[K_T_JETTISON]) if k[K_T_JETTISON] >= 0 else None,
            "steps": int(k[K_STEP]),
            "dt_s": self.dt,
            "events": self.events,
        }
