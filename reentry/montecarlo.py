"""Dispersed closed-loop runs of the guidance (`reentry montecarlo`): one run, the
summary of a table of runs, the landing map.

Each run flies the scenario to the end of entry with the guidance in the
loop, as `reentry run SCENARIO --clock lockstep --pilot autopilot` does, but
in one process:

- the truth is `simnode.sim.simulation.Simulation`, the object the sim node steps
  (`tick()`, `command()`, `state_message()`, `summary()`), on a dispersed
  copy of the scenario;
- the guidance is the guidance node's: one `Predictor` per run, fed every
  state (`Predictor.update`, the sensed-drag density estimate) except the
  final one, and `steer(predictor, state, destination, start=last)` with the
  node's warm start (the last answer that converged or was reachable) on the
  states whose step is a multiple of the guidance period, while in the entry
  phase (as the node in lockstep, `--every-steps`);
- the pilot is `AutopilotPilot`'s lockstep semantics: the command for state k
  is the one computed at the last guidance step at or before k; it is given
  to the Simulation before the tick that follows state k, so it applies from
  the next tick on (as the sim node's `_apply_control` then `tick`).
  Between guidance steps, and after a guidance cycle that raised (the node
  reports it and goes on), the last command is held.

Runs are in-process because a run over the bus is serial across real
processes (the sim waits on the pilot, which waits on the guidance, at every
guidance step): it would cost wall time and add nothing to the physics or the
guidance being measured. The bus path itself is tested by
tests/system/test_guidance_loop.py; the nominal glider there (`reentry run
etkin-glider-earth --clock lockstep --rate-hz 10 --pilot autopilot`) and here
(`fly` at 10 Hz, a command every 2 s) gave identical summaries (miss 2.136 m,
same landing point, peak load and time of flight to the last digit).

Dispersions, per run, from `numpy.random.Generator(PCG64(seed))` drawn in run
order (five numbers per run: run i's dispersion depends only on the seed and
i, not on how many runs there are), all uniform:

- density factor 0.7 to 1.3: the truth's `Model.density_factor`. The guidance
  is not told: its predictor flies density factor 1 until the sensed drag
  says otherwise (its estimate, as the live node's).
- entry flight-path angle ±0.2° about the scenario's (the state at the start;
  the guidance reads it from the states, as it does live).
- α bias ±1°: the vehicle flies the commanded α + bias (the biased value is
  what is commanded to the Simulation, and where it starts at rest), while
  the guidance believes it flies what it commanded: the states it sees report
  α and the α command minus the bias. The bias shows up only through the
  sensed drag (in the density estimate) and the landing.
- wind 0 to 50 m/s from a direction uniform over 0-360° (the truth's
  `Model.wind_mps`, `wind_from_deg`; the predictor has no wind).

They replace whatever the scenario's [dispersions] table says (the seed
defaults to its `seed`). Everything is deterministic: the same seed gives
identical runs, whatever the number of workers and the chunk size.

`--mode`: `wingrove` (the footprint of constant trims and the constant-trim
steering of `guidance_node.steering`, re-flown every guidance period) or
`predictor-corrector` (`guidance_node.fnpeg`: a bank profile linear in speed
corrected to zero range-to-go every guidance period, α in the corrector on a
vehicle flown in α, bank reversals from a cross-track corridor, the load and
heat-rate limits held by an altitude-rate feedback flown in the predictions);
the steering mode each maps to is `STEER_MODES`.

Every run also says whether its destination is inside the true footprint
(`destination_inside`: told the dispersed world, the two one-sign bank plans
that null the range land on either side of the destination), and the summary
gives the misses over those runs apart: the target, p95 < 5 km, holds "while the
destination stays inside the footprint". It is a property of the
world, the same for both modes.

A scenario without a [destination] has nothing to guide to: the guidance
answers every cycle with the scenario's trim (reason `no_destination`), so
each run holds that trim (plus its α bias) from start to end, through the
same dispersions. Its row has no miss (`miss_m`, `east_km`, `north_km`,
`destination_inside`, `reach` are null) but the landing point's
`downrange_m` and `crossrange_m` along and across the nominal start's ground
track; the summary gives the landing dispersion instead of the misses
(`summarize_landings`): the spread about the mean landing point of the runs
that came down, downrange and crossrange RMS and the largest distance from
the mean, in m, with the peak loads, limits exceeded and outcomes.

Outcomes are counted by name as `Simulation.summary()` gives them (a run
the physics ends as `numerical_error` is counted as such); a run whose miss
or landing point is not a finite number counts as a miss beyond every
target and is left out of the landing dispersion.

This module flies one run (`fly`), a campaign's runs one after the other in this
process (`run`), summarizes a table of rows and draws its landing map; the campaign
engine on Dask is `reentry.campaign`, its files `reentry.runstore`, the command
`reentry.montecarlo_cli`.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass, replace

import msgspec
import numpy as np
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    TextColumn,
    TimeElapsedColumn,
)
from rich.progress import Progress as RP

from contract import messages as M
from guidance_node.fnpeg import one_sign_reach
from guidance_node.footprint import TrackFrame, east_north_m
from guidance_node.predictor import Predictor, initial_state
from guidance_node.results import SteeringMemory
from guidance_node.steering import auto_mode, steer
from reentry.warm import warm
from simnode.physics.layout import P_WIND_E, P_WIND_N
from simnode.sim.simulation import Simulation

MODES = ("wingrove", "predictor-corrector")
IMPLEMENTED_MODES = ("wingrove", "predictor-corrector")
STEER_MODES = {"wingrove": "auto", "predictor-corrector": "predictor_corrector"}
TARGET_MISS_M = 5000.0  # the target: p95 miss < 5 km
OPEN_LOOP = "open-loop"  # the result's mode of an open-loop campaign (reentry.openloop)


@dataclass(frozen=True)
class Bounds:
    """The dispersion ranges (all drawn uniform)."""

    density_factor: tuple[float, float] = (0.7, 1.3)
    fpa_deg: float = 0.2  # ± about the scenario's entry flight-path angle
    alpha_bias_deg: float = 1.0  # ±
    wind_max_mps: float = 50.0  # 0 .. this, from any direction

    def to_dict(self) -> dict:
        return {
            "density_factor": list(self.density_factor),
            "fpa_deg": [-self.fpa_deg, self.fpa_deg],
            "alpha_bias_deg": [-self.alpha_bias_deg, self.alpha_bias_deg],
            "wind_mps": [0.0, self.wind_max_mps],
            "wind_from_deg": [0.0, 360.0],
        }


BOUNDS = Bounds()


@dataclass(frozen=True)
class Dispersion:
    run: int
    density_factor: float
    fpa_delta_deg: float
    alpha_bias_deg: float
    wind_mps: float
    wind_from_deg: float

    @classmethod
    def nominal(cls, run: int = 0) -> "Dispersion":
        return cls(run, 1.0, 0.0, 0.0, 0.0, 270.0)


def draw(n: int, seed: int, bounds: Bounds = BOUNDS) -> list[Dispersion]:
    """n dispersions from Generator(PCG64(seed)), five uniform numbers per run in run
    order. Drawn as one (n, 5) array: the generator gives the same doubles in one call
    as in n calls of five (tested), and a campaign of 10^5 runs draws in milliseconds."""
    rng = np.random.Generator(np.random.PCG64(seed))
    u = rng.random((n, 5))
    lo, hi = bounds.density_factor
    cols = (
        lo + (hi - lo) * u[:, 0],
        bounds.fpa_deg * (2.0 * u[:, 1] - 1.0),
        bounds.alpha_bias_deg * (2.0 * u[:, 2] - 1.0),
        bounds.wind_max_mps * u[:, 3],
        360.0 * u[:, 4],
    )
    return [Dispersion(i, *v) for i, v in enumerate(zip(*(c.tolist() for c in cols)))]


def truth_scenario(scenario, d: Dispersion):
    """The world of run d: the scenario with its density factor, wind and entry angle."""
    model = scenario.model.with_(
        density_factor=d.density_factor, wind_mps=d.wind_mps, wind_from_deg=d.wind_from_deg % 360.0
    )
    start = replace(scenario.start, fpa_deg=scenario.start.fpa_deg + d.fpa_delta_deg)
    return replace(scenario, model=model, start=start)


def truth_predictor(scenario, d: Dispersion):
    """A predictor of run d's world that is told it: the true density factor, α bias and
    wind (the guidance's own predictors are told none of them)."""

    truth = truth_scenario(scenario, d)
    pr = Predictor(truth)
    pr.reset_density(d.density_factor)
    pr.alpha_bias_deg = d.alpha_bias_deg
    tp = truth.model.params()
    pr.p[P_WIND_E], pr.p[P_WIND_N] = tp[P_WIND_E], tp[P_WIND_N]
    return pr


def destination_inside(scenario, d: Dispersion) -> dict:
    """Is the destination inside the true footprint of run d, laterally? From the
    dispersed start, told the true world, the two one-sign bank plans that null the
    range (`fnpeg.one_sign_reach`) must land on either side of it. Mode-independent: a
    property of the world, not of the guidance. (The issue's α × σ grid of constant
    trims would not do for the capsule: it spans α 0-30°, which a capsule flown at trim
    cannot fly.)"""
    truth = truth_scenario(scenario, d)
    pr = truth_predictor(scenario, d)
    alpha_ref = scenario.alpha_deg if auto_mode(pr.vehicle) == "alpha_bank" else None
    st = initial_state(truth, alpha_deg=scenario.alpha_deg, bank_deg=scenario.bank_deg)
    (ok_l, c_l), (ok_r, c_r) = one_sign_reach(pr, st, scenario.destination, alpha_ref)
    return {
        "inside": bool(ok_l and ok_r and c_l * c_r <= 0.0),
        "cross_track_left_m": c_l,
        "cross_track_right_m": c_r,
    }


def _sensed(st, bias: float):
    """The state as the guidance sees it: α and α command without the bias."""
    if bias == 0.0:
        return st
    return msgspec.structs.replace(
        st, alpha_deg=st.alpha_deg - bias, alpha_cmd_deg=st.alpha_cmd_deg - bias
    )


def fly(
    scenario,
    d: Dispersion | None = None,
    guidance_period_s: float = 2.0,
    on_cycle=None,
    mode: str = "wingrove",
    steer_options: dict | None = None,
) -> dict:
    """One closed-loop run of `scenario` (the nominal one: the guidance's view) in the
    world of dispersion d (default none). Returns its row of the per-run table.

    on_cycle(state, steering): called after every guidance cycle (the state as the
    guidance saw it), e.g. to keep states or timings; it must not change them.
    mode: wingrove or predictor-corrector (`MODES`); steer_options: `steer`'s pc_options
    (e.g. {"limit_feedback": False})."""

    if mode not in IMPLEMENTED_MODES:
        raise ValueError(refusal(mode))
    steer_mode = STEER_MODES[mode]
    d = d or Dispersion.nominal()
    t_wall = time.perf_counter()
    dest = scenario.destination
    truth = truth_scenario(scenario, d)
    sim = Simulation(truth)
    bias = d.alpha_bias_deg
    sim.reset(alpha_deg=scenario.alpha_deg + bias, bank_deg=scenario.bank_deg)
    if dest is None:
        # nothing to guide to: the guidance answers with the scenario's trim (reason
        # no_destination), which the autopilot holds from the start; no estimate is asked
        # of the predictor, so none is made (it would be 70 % of the run's time)
        while not sim.done:
            sim.tick()
        return _row_without_destination(scenario, truth, d, sim.summary(), t_wall)
    pred = Predictor(scenario)  # density factor 1, no wind: its own estimate
    every = M.lockstep_every_steps(scenario.rate_hz, guidance_period_s)
    last = None  # the warm start, as Guidance._warm
    memory = SteeringMemory()  # and the steering memory, as Guidance.memory
    cycles = unconverged = errors = reversals = 0
    sign = 0.0
    first_error = None
    steer_ms: list[float] = []
    s = None
    while True:
        st = _sensed(sim.state_message(), bias)
        if st.phase == "ended":
            break
        pred.update(st)
        if st.phase == "entry" and st.step % every == 0:
            try:
                s_new = steer(
                    pred,
                    st,
                    dest,
                    start=last,
                    mode=steer_mode,
                    pc_options=steer_options,
                    memory=memory,
                )
            except Exception as e:  # noqa: BLE001
                # as the node: the cycle is reported, not fatal; the autopilot, with no
                # command for this step, holds its last one
                errors += 1
                first_error = first_error or f"t {st.t_ns * 1e-9:.1f} s: {e!r}"
            else:
                s = s_new
                cycles += 1
                steer_ms.append(s.compute_ms)
                if s.converged or s.reachable:
                    last = (s.alpha_deg, s.bank_deg)
                else:
                    unconverged += 1
                if s.bank_deg != 0.0:
                    reversals += int(sign != 0.0 and math.copysign(1.0, s.bank_deg) != sign)
                    sign = math.copysign(1.0, s.bank_deg)
                # the autopilot's command, flown from the next tick (with the vehicle's bias)
                sim.command(s.alpha_deg + bias, s.bank_deg)
                if on_cycle is not None:
                    on_cycle(st, s)
        sim.tick()
    sm = sim.summary()
    R = truth.model.planet.radius_m
    ms = np.array(steer_ms) if steer_ms else np.zeros(1)
    reach = destination_inside(scenario, d)
    e, n = east_north_m(sm["landing_lat_deg"], sm["landing_lon_deg"], dest[0], dest[1], R)
    return {
        "run": d.run,
        "dispersion": {
            **{k: v for k, v in asdict(d).items() if k != "run"},
            "entry_fpa_deg": truth.start.fpa_deg,
        },
        "outcome": sm["outcome"],
        "miss_m": sm["miss_m"],
        "east_km": float(e) / 1000.0,
        "north_km": float(n) / 1000.0,
        "landing_lat_deg": sm["landing_lat_deg"],
        "landing_lon_deg": sm["landing_lon_deg"],
        "peak_load_g": sm["peak_load_g"],
        "t_peak_load_s": sm["t_peak_load_s"],
        "peak_heat_rate_wpm2": sm["peak_heat_rate_wpm2"],
        "heat_load_jpm2": sm["heat_load_jpm2"],
        "limits_exceeded": sm["limits_exceeded"],
        "time_of_flight_s": sm["time_of_flight_s"],
        # the destination inside the true footprint (laterally; `destination_inside`)
        "destination_inside": reach["inside"],
        "reach": reach,
        "guidance": {
            "steer_mode": s.mode if s is not None else None,
            "cycles": cycles,
            "unconverged_cycles": unconverged,
            "errors": errors,
            "first_error": first_error,
            "bank_reversals": reversals,
            # the last cycle's prediction: its miss, along / across the ground track then
            "last_predicted_miss_m": s.predicted_miss_m if s is not None else None,
            "last_along_track_m": s.along_track_miss_m if s is not None else None,
            "last_cross_track_m": s.cross_track_miss_m if s is not None else None,
            "last_reason": s.reason if s is not None else None,
            "density_estimate": pred.density_factor,
            "alpha_bias_estimate_deg": pred.alpha_bias_deg,
        },
        # wall-clock figures: the only part of a row that differs between identical runs
        "timing": {
            "wall_s": time.perf_counter() - t_wall,
            "steer_ms_mean": float(ms.mean()),
            "steer_ms_p95": float(np.percentile(ms, 95)),
            "steer_ms_max": float(ms.max()),
        },
    }


def _row_without_destination(scenario, truth, d: Dispersion, sm: dict, t_wall: float) -> dict:
    """The per-run row of a scenario without a destination: the keys of a guided run's
    row, the miss and reach null, the landing along and across the nominal ground track
    (`downrange_m`, `crossrange_m`), no guidance cycles and no estimates."""
    st, R = scenario.start, scenario.model.planet.radius_m
    lat, lon = sm["landing_lat_deg"], sm["landing_lon_deg"]
    along = cross = None
    if math.isfinite(lat) and math.isfinite(lon):
        a, c = TrackFrame(st.lat_deg, st.lon_deg, st.heading_deg, R).coords(lat, lon)
        along, cross = float(a), float(c)
    return {
        "run": d.run,
        "dispersion": {
            **{k: v for k, v in asdict(d).items() if k != "run"},
            "entry_fpa_deg": truth.start.fpa_deg,
        },
        "outcome": sm["outcome"],
        "miss_m": None,
        "east_km": None,
        "north_km": None,
        "downrange_m": along,
        "crossrange_m": cross,
        "landing_lat_deg": lat,
        "landing_lon_deg": lon,
        "peak_load_g": sm["peak_load_g"],
        "t_peak_load_s": sm["t_peak_load_s"],
        "peak_heat_rate_wpm2": sm["peak_heat_rate_wpm2"],
        "heat_load_jpm2": sm["heat_load_jpm2"],
        "limits_exceeded": sm["limits_exceeded"],
        "time_of_flight_s": sm["time_of_flight_s"],
        "destination_inside": None,
        "reach": None,
        "guidance": {
            "steer_mode": None,
            "cycles": 0,
            "unconverged_cycles": 0,
            "errors": 0,
            "first_error": None,
            "bank_reversals": 0,
            "last_predicted_miss_m": None,
            "last_along_track_m": None,
            "last_cross_track_m": None,
            # what the guidance answers without a destination (it commands the trim held)
            "last_reason": "no_destination",
            "density_estimate": None,
            "alpha_bias_estimate_deg": None,
        },
        "timing": {
            "wall_s": time.perf_counter() - t_wall,
            "steer_ms_mean": 0.0,
            "steer_ms_p95": 0.0,
            "steer_ms_max": 0.0,
        },
    }


# --------------------------------------------------------------------------- many runs


class Progress:
    """A progress line on stderr: done/total runs, runs/s and the ETA (from this
    session's runs: a resumed campaign starts at the runs already done), with the miss
    so far; rich's bar on a terminal, else a carriage-return line; off a terminal, a
    line at every tenth of the runs."""

    def __init__(
        self,
        total: int,
        label: str = "montecarlo",
        stream=None,
        enabled: bool = True,
        done: int = 0,
    ):
        self.total, self.label, self.n, self.done0 = total, label, done, done
        self.stream = stream or sys.stderr
        self.enabled = enabled and total > 0
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.misses: list[float] = []
        self._rich = None
        self._next_line = done + max(1, total // 10)

    def start(self) -> None:
        """Show the bar (rich starts a refresh thread)."""
        self.t0 = time.perf_counter()
        if not (self.enabled and self.tty) or self._rich is not None:
            return
        self._rich = RP(
            TextColumn(self.label),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TextColumn("{task.fields[info]}"),
            console=Console(file=self.stream),
            transient=True,
        )
        self._task = self._rich.add_task(self.label, total=self.total, completed=self.n, info="")
        self._rich.start()

    def _info(self) -> str:
        m = [x for x in self.misses if x is not None and math.isfinite(x)]
        if not m:
            return ""
        return f"miss p50 {np.percentile(m, 50) / 1e3:.2f} km, max {max(m) / 1e3:.2f} km"

    def rate_eta(self) -> tuple[float, float]:
        """Runs per second of this session, and the seconds left at that rate."""
        el = max(time.perf_counter() - self.t0, 1e-9)
        rate = (self.n - self.done0) / el
        return rate, (self.total - self.n) / rate if rate > 0 else math.inf

    def advance(self, row: dict) -> None:
        self.advance_by(1, [row.get("miss_m")])

    def advance_by(self, n: int, misses=()) -> None:
        """Count n more runs done (a finished chunk's), with their misses (m or None)."""
        self.n += n
        if len(self.misses) < 10_000:  # the p50 of the first ten thousand says enough
            self.misses.extend(misses)
        if not self.enabled:
            return
        rate, eta = self.rate_eta()
        speed = f"{rate:.3g} runs/s, eta {_duration(eta)}"
        info = "; ".join(x for x in (speed, self._info()) if x)
        if self._rich is not None:
            self._rich.update(self._task, completed=self.n, info=info)
            return
        el = time.perf_counter() - self.t0
        line = f"{self.label}: {self.n}/{self.total} runs, {el:.0f} s, {info}"
        if self.tty:
            w = 30
            k = round(w * self.n / self.total)
            self.stream.write(f"\r[{'#' * k}{'.' * (w - k)}] {line}\033[K")
            self.stream.flush()
        elif self.n >= self._next_line or self.n == self.total:
            self._next_line = self.n + max(1, self.total // 10)
            # one write: a Ctrl-C between a line and its newline (print's two writes)
            # glued the interruption's message onto the progress line
            self.stream.write(line + "\n")
            self.stream.flush()

    def close(self) -> None:
        if not self.enabled:
            return
        if self._rich is not None:
            self._rich.stop()
        elif self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "-"
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def summarize(rows: list[dict]) -> dict:
    """Miss p50/p95/max, peak load p50/max, limits exceeded, outcomes of a per-run table.
    A miss that is null or not finite (a run the physics could not finish) counts as
    infinite: beyond every target (null in the JSON)."""
    miss = np.array([_finite(r["miss_m"], math.inf) for r in rows], float)
    load = np.array([_finite(r["peak_load_g"]) for r in rows], float)
    load = load[np.isfinite(load)]
    limits = Counter(k for r in rows for k in r["limits_exceeded"])

    def pct(a, q):
        if not len(a):
            return None
        with np.errstate(invalid="ignore"):  # inf − inf between two infinite misses
            v = float(np.percentile(a, q))
        return math.inf if math.isnan(v) else v  # (the misses hold no NaN: see above)

    p95 = pct(miss, 95)
    ins = np.array([bool(r.get("destination_inside", True)) for r in rows], bool)
    mi = miss[ins]
    p95_in = pct(mi, 95)
    return {
        "miss_m": {
            "p50": pct(miss, 50),
            "p95": p95,
            "max": float(miss.max()) if len(miss) else None,
            "mean": float(miss.mean()) if len(miss) else None,
        },
        "within_target": int(np.sum(miss < TARGET_MISS_M)),
        "target_miss_m": TARGET_MISS_M,
        "p95_within_target": bool(p95 is not None and p95 < TARGET_MISS_M),
        "peak_load_g": {"p50": pct(load, 50), "max": float(load.max()) if len(load) else None},
        "limits_exceeded": sum(1 for r in rows if r["limits_exceeded"]),
        "limits": dict(sorted(limits.items())),
        "outcomes": dict(sorted(Counter(r["outcome"] for r in rows).items())),
        "guidance_errors": sum(r["guidance"]["errors"] for r in rows),
        # the runs whose destination is inside the true footprint, the targets' population
        "inside": {
            "runs": int(ins.sum()),
            "miss_m": {
                "p50": pct(mi, 50),
                "p95": p95_in,
                "max": float(mi.max()) if len(mi) else None,
            },
            "within_target": int(np.sum(mi < TARGET_MISS_M)),
            "p95_within_target": bool(p95_in is not None and p95_in < TARGET_MISS_M),
            "limits_exceeded": sum(1 for r, k in zip(rows, ins) if k and r["limits_exceeded"]),
        },
    }


def _finite(v, default=math.nan) -> float:
    """v as a float, `default` when it is None or not finite."""
    return float(v) if v is not None and math.isfinite(v) else default


def summarize_landings(rows: list[dict]) -> dict:
    """The summary of runs without a destination: the landing dispersion about the mean
    landing point of the runs that came down (landed or ground impact, at a finite
    point), in the along / cross-track plane of the nominal start's ground track
    (`downrange_m`, `crossrange_m` of the rows): the mean, the RMS of each about it and
    the largest distance from it; the peak loads, limits exceeded and outcomes of all."""
    down = [
        r
        for r in rows
        if r["outcome"] in ("landed", "ground_impact")
        and r["downrange_m"] is not None
        and r["crossrange_m"] is not None
    ]
    load = np.array([_finite(r["peak_load_g"]) for r in rows], float)
    load = load[np.isfinite(load)]
    limits = Counter(k for r in rows for k in r["limits_exceeded"])
    landing = {
        "runs": len(down),
        "mean_downrange_m": None,
        "mean_crossrange_m": None,
        "mean_lat_deg": None,
        "mean_lon_deg": None,
        "downrange_rms_m": None,
        "crossrange_rms_m": None,
        "max_from_mean_m": None,
    }
    if down:
        a = np.array([r["downrange_m"] for r in down], float)
        c = np.array([r["crossrange_m"] for r in down], float)
        la, lo = (
            np.radians([r["landing_lat_deg"] for r in down]),
            np.radians([r["landing_lon_deg"] for r in down]),
        )
        u = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)]).mean(1)
        da, dc = a - a.mean(), c - c.mean()
        landing.update(
            mean_downrange_m=float(a.mean()),
            mean_crossrange_m=float(c.mean()),
            mean_lat_deg=math.degrees(math.atan2(u[2], math.hypot(u[0], u[1]))),
            mean_lon_deg=math.degrees(math.atan2(u[1], u[0])),
            downrange_rms_m=float(np.sqrt(np.mean(da * da))),
            crossrange_rms_m=float(np.sqrt(np.mean(dc * dc))),
            max_from_mean_m=float(np.max(np.hypot(da, dc))),
        )
    return {
        "landing": landing,
        "peak_load_g": {
            "p50": float(np.percentile(load, 50)) if len(load) else None,
            "max": float(load.max()) if len(load) else None,
        },
        "limits_exceeded": sum(1 for r in rows if r["limits_exceeded"]),
        "limits": dict(sorted(limits.items())),
        "outcomes": dict(sorted(Counter(r["outcome"] for r in rows).items())),
        "guidance_errors": sum(r["guidance"]["errors"] for r in rows),
    }


def run(
    scenario,
    runs: int,
    seed: int | None = None,
    guidance_period_s: float = 2.0,
    mode: str = "wingrove",
    bounds: Bounds = BOUNDS,
    progress: bool | Progress = False,
) -> dict:
    """`runs` dispersed closed-loop runs of `scenario` (its rate as given: see
    `Scenario.with_rate`), one after the other in this process (the campaign engine,
    `reentry.campaign`, flies them on Dask workers). Returns the result: settings,
    summary, per-run table."""
    if mode not in IMPLEMENTED_MODES:
        raise ValueError(refusal(mode))
    seed = scenario.seed if seed is None else int(seed)
    t0 = time.perf_counter()
    disp = draw(runs, seed, bounds)
    warm(scenario)  # the kernels loaded once, before timing
    bar = progress if isinstance(progress, Progress) else Progress(runs, enabled=bool(progress))
    rows: list[dict] = []
    try:
        bar.start()
        for d in disp:
            rows.append(fly(scenario, d, guidance_period_s, mode=mode))
            bar.advance(rows[-1])
    finally:
        bar.close()
    return assemble(scenario, rows, seed, guidance_period_s, mode, bounds, 1, t0)


def assemble(
    scenario,
    rows: list[dict],
    seed: int,
    guidance_period_s: float,
    mode: str,
    bounds: Bounds,
    workers: int,
    t0: float,
) -> dict:
    """The result of a campaign's rows (in run order): its settings, summary and table;
    wall_s from t0 (`time.perf_counter`)."""
    every = M.lockstep_every_steps(scenario.rate_hz, guidance_period_s)
    # open loop nothing steers to the destination: the landing dispersion is the summary
    guided = scenario.destination is not None and mode != OPEN_LOOP
    return {
        "scenario": scenario.name,
        "mode": mode,
        "seed": seed,
        "n_runs": len(rows),
        "guidance_period_s": every / scenario.rate_hz,
        "rate_hz": scenario.rate_hz,
        "every_steps": every,
        "destination": list(scenario.destination) if guided else None,
        "dispersions": bounds.to_dict(),
        "load_limit_g": scenario.model.load_limit_g,
        "heat_limit_wpm2": scenario.model.heat_limit_wpm2 or None,
        "summary": summarize(rows) if guided else summarize_landings(rows),
        "runs": rows,
        "workers": max(1, workers),
        "wall_s": time.perf_counter() - t0,
    }


def refusal(mode: str) -> str:
    return f"--mode {mode!r}: expected one of {', '.join(IMPLEMENTED_MODES)}"


# --------------------------------------------------------------------------- the map

OUTCOME_COLORS = {
    "landed": "#27ae60",
    "skipped_out": "#c0392b",
    "ground_impact": "#8e44ad",
    "timeout": "#7f8c8d",
    "flying": "#7f8c8d",
    "numerical_error": "#000000",
}
# the marker of each outcome, whatever the colouring (coloured by a dispersion, the
# outcomes stay apart by shape)
OUTCOME_MARKERS = {
    "landed": "o",
    "ground_impact": "s",
    "skipped_out": "^",
    "timeout": "D",
    "flying": "D",
    "numerical_error": "X",
}
CAME_DOWN = ("landed", "ground_impact")  # the outcomes whose end point is a landing
LIMIT_NAMES = {"load_g": "load", "heat_rate_wpm2": "heat-rate"}  # a row's limits_exceeded keys
REQUIREMENT_COLOR = "#1f3b73"
LIMIT_COLOR = "#e67e22"


@dataclass(frozen=True)
class ColorBy:
    """A dispersion the landing points can be coloured by: its key in a row's
    `dispersion`, the key of its drawn range in the result's `dispersions` (the colour bar
    spans the range the runs were drawn from, so that two campaigns' colours compare), the
    colour bar's label (the quantity and its unit) and its colour map."""

    key: str
    range_key: str
    label: str
    cmap: str


COLOR_BY = {
    "density": ColorBy(
        "density_factor", "density_factor", "density factor: true / model (ratio)", "RdBu_r"
    ),
    "wind": ColorBy("wind_mps", "wind_mps", "wind speed (m/s, from any direction)", "viridis"),
    "alpha_bias": ColorBy(
        "alpha_bias_deg", "alpha_bias_deg", "α bias: α flown − α commanded (deg)", "PuOr_r"
    ),
    "fpa": ColorBy(
        "fpa_delta_deg", "fpa_deg", "entry flight-path angle offset (deg, < 0: steeper)", "PiYG"
    ),
}
COLOR_BY_CHOICES = ("outcome", *COLOR_BY)


def normal_2d_within(k_sigma: float) -> float:
    """The probability that a 2-D normal falls inside its k-σ ellipse, 1 − exp(−k²/2)
    (the squared Mahalanobis distance of a 2-D normal is χ² with 2 degrees of freedom):
    39.3 % at 1σ and 86.5 % at 2σ, not the 68 % and 95 % of one dimension."""
    return 1.0 - math.exp(-0.5 * k_sigma * k_sigma)


@dataclass(frozen=True)
class Ellipse:
    """The k-σ ellipse of a 2-D covariance about a centre: the points at Mahalanobis
    distance k. Its semi-axes are k·sqrt of the covariance's eigenvalues, along their
    eigenvectors; km in the map's frame."""

    k_sigma: float
    center_x_km: float
    center_y_km: float
    semi_major_km: float
    semi_minor_km: float
    major_axis_deg: float  # the major axis from +x toward +y, in (-90, 90]
    probability: float  # of a 2-D normal falling inside (`normal_2d_within`)

    @property
    def area_km2(self) -> float:
        return math.pi * self.semi_major_km * self.semi_minor_km

    def outline_km(self, n: int = 181) -> tuple[np.ndarray, np.ndarray]:
        """x, y (km) of n points around the ellipse, the first repeated last."""
        t = np.linspace(0.0, 2.0 * math.pi, n)
        c, s = (
            math.cos(math.radians(self.major_axis_deg)),
            math.sin(math.radians(self.major_axis_deg)),
        )
        u, v = self.semi_major_km * np.cos(t), self.semi_minor_km * np.sin(t)
        return self.center_x_km + c * u - s * v, self.center_y_km + s * u + c * v


def sigma_ellipse(cov_km2, k_sigma: float, center_km=(0.0, 0.0)) -> Ellipse:
    """The k-σ ellipse of the 2×2 covariance cov_km2 (km²) about center_km (x, y km)."""
    cov = np.asarray(cov_km2, float)
    if cov.shape != (2, 2) or not np.all(np.isfinite(cov)) or cov[0, 1] != cov[1, 0]:
        raise ValueError(f"a covariance is a finite symmetric 2×2 matrix, not {cov.tolist()}")
    w, v = np.linalg.eigh(cov)  # eigenvalues ascending
    w = np.clip(w, 0.0, None)  # a degenerate sample's round-off below zero
    ang = math.degrees(math.atan2(v[1, 1], v[0, 1]))
    ang = ang - 180.0 if ang > 90.0 else ang + 180.0 if ang <= -90.0 else ang
    return Ellipse(
        k_sigma=float(k_sigma),
        center_x_km=float(center_km[0]),
        center_y_km=float(center_km[1]),
        semi_major_km=float(k_sigma * math.sqrt(w[1])),
        semi_minor_km=float(k_sigma * math.sqrt(w[0])),
        major_axis_deg=ang,
        probability=normal_2d_within(k_sigma),
    )


def _landings_km(pts) -> np.ndarray:
    """(n, 2) x, y (km) of the plotted points that are landings (`CAME_DOWN`)."""
    return np.array([(x, y) for r, x, y in pts if r["outcome"] in CAME_DOWN], float).reshape(-1, 2)


def landing_ellipses(pts, ks=(1.0, 2.0)) -> list[Ellipse]:
    """The k-σ ellipses (1σ and 2σ) of the landings among the plotted points (runs that
    came down, `CAME_DOWN`), from their sample covariance (n − 1) about their mean, in the
    map's km frame (`_plot_xy_km`); none from fewer than 3 landings."""
    xy = _landings_km(pts)
    if len(xy) < 3:
        return []
    cov, c = np.cov(xy.T, ddof=1), xy.mean(axis=0)
    return [sigma_ellipse(cov, k, (float(c[0]), float(c[1]))) for k in ks]


def _plot_xy_km(result: dict) -> list[tuple[dict, float, float]]:
    """(row, x, y) in km of the runs drawn: east / north of the destination (the local
    level frame at the destination, `east_north_m`), or, without one, crossrange /
    downrange from the mean landing point along the nominal start's ground track; runs
    without a finite landing are left out."""
    out = []
    if result["destination"] is not None:
        for r in result["runs"]:
            x, y = _finite(r["east_km"]), _finite(r["north_km"])
            if math.isfinite(x) and math.isfinite(y):
                out.append((r, x, y))
        return out
    ld = result["summary"]["landing"]
    if ld["mean_downrange_m"] is None:
        return out
    for r in result["runs"]:
        if r["downrange_m"] is None or r["crossrange_m"] is None:
            continue
        out.append(
            (
                r,
                (r["crossrange_m"] - ld["mean_crossrange_m"]) / 1000.0,
                (r["downrange_m"] - ld["mean_downrange_m"]) / 1000.0,
            )
        )
    return out


@dataclass(frozen=True)
class View:
    """A square panel's window on the map: its centre and half-width, km."""

    center_x_km: float
    center_y_km: float
    half_width_km: float

    def contains(self, x_km: float, y_km: float) -> bool:
        h = self.half_width_km
        return abs(x_km - self.center_x_km) <= h and abs(y_km - self.center_y_km) <= h


CLOSE_UP_BELOW = 0.4  # a close-up when the landings fill less of the overview than this
CLOSE_UP_SIGMA = 3.0  # the close-up shows the points within this many σ of the landings


def _within_sigma(pts, e: Ellipse, k_sigma: float) -> np.ndarray:
    """Which points lie within k σ of the ellipse e's covariance (Mahalanobis distance)."""
    xy = np.array([(x, y) for _, x, y in pts], float).reshape(-1, 2)
    d = xy - (e.center_x_km, e.center_y_km)
    a = math.radians(e.major_axis_deg)
    u = d[:, 0] * math.cos(a) + d[:, 1] * math.sin(a)
    v = -d[:, 0] * math.sin(a) + d[:, 1] * math.cos(a)
    sa, sb = (max(s / e.k_sigma, 1e-12) for s in (e.semi_major_km, e.semi_minor_km))
    return (u / sa) ** 2 + (v / sb) ** 2 <= k_sigma * k_sigma


def map_views(pts, ellipses: list[Ellipse], guided: bool) -> tuple[View, View | None]:
    """The overview (every point and the outer ellipse about the origin, with the
    requirement circle when guided) and, when the landings fill less than `CLOSE_UP_BELOW` of its width, a
    close-up: the outer ellipse, the points within `CLOSE_UP_SIGMA` σ of the landings
    (every point without ellipses) and the origin, with a margin. None for the close-up
    when the overview shows the landings well enough."""
    xs, ys = np.array([x for _, x, _ in pts]), np.array([y for _, _, y in pts])
    reach = [xs, ys, [1e-3, TARGET_MISS_M / 1000.0 if guided else 1e-3]]
    if ellipses:
        reach += list(ellipses[-1].outline_km())
    overview = View(0.0, 0.0, 1.15 * float(np.max(np.abs(np.concatenate(reach)))))
    if not pts:
        return overview, None
    if ellipses:
        near = _within_sigma(pts, ellipses[-1], CLOSE_UP_SIGMA)
        ex, ey = ellipses[-1].outline_km()
        xs, ys = np.concatenate([xs[near], ex]), np.concatenate([ys[near], ey])
    xs, ys = np.append(xs, 0.0), np.append(ys, 0.0)
    half = 0.55 * max(float(np.ptp(xs)), float(np.ptp(ys)), 0.02)
    if half >= CLOSE_UP_BELOW * overview.half_width_km:
        return overview, None
    mid = (float(xs.max() + xs.min()) / 2.0, float(ys.max() + ys.min()) / 2.0)
    return overview, View(mid[0], mid[1], half)


def _point_colors(result: dict, pts, color_by: str):
    """The RGBA colour of each point, and the colour bar's mappable (None by outcome)."""
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize, to_rgba

    if color_by == "outcome":
        return [to_rgba(OUTCOME_COLORS.get(r["outcome"], "black")) for r, _, _ in pts], None
    cb = COLOR_BY[color_by]
    lo, hi = result["dispersions"][cb.range_key]
    sm = ScalarMappable(Normalize(lo, hi), matplotlib.colormaps[cb.cmap])
    return [tuple(sm.to_rgba(r["dispersion"][cb.key])) for r, _, _ in pts], sm


def _plot_points(a, pts, colors) -> None:
    """The landing points on axes a, each outcome its marker, those over a limit ringed."""
    for outcome in sorted({r["outcome"] for r, _, _ in pts}):
        sel = [i for i, (r, _, _) in enumerate(pts) if r["outcome"] == outcome]
        a.scatter(
            [pts[i][1] for i in sel],
            [pts[i][2] for i in sel],
            c=[colors[i] for i in sel],
            marker=OUTCOME_MARKERS.get(outcome, "o"),
            s=30,
            edgecolors="0.2",
            linewidths=0.4,
            zorder=3,
        )
    over = [(x, y) for r, x, y in pts if r["limits_exceeded"]]
    if over:
        a.scatter(
            [x for x, _ in over],
            [y for _, y in over],
            s=110,
            facecolors="none",
            edgecolors=LIMIT_COLOR,
            linewidths=1.5,
            zorder=4,
        )


ELLIPSE_STYLES = ("-", (0, (5, 2)))  # 1σ solid, 2σ dashed


def _draw_panel(a, view: View, pts, colors, ellipses: list[Ellipse], guided: bool) -> None:
    """One panel of the map: the requirement circle, the origin, the ellipses, the points."""
    if guided:
        th = np.linspace(0.0, 2.0 * math.pi, 361)
        r_km = TARGET_MISS_M / 1000.0
        a.plot(r_km * np.cos(th), r_km * np.sin(th), color=REQUIREMENT_COLOR, lw=1.3, ls="--")
    a.plot(0.0, 0.0, "+", color="black", ms=14, mew=1.3, zorder=2)
    for e, ls in zip(ellipses, ELLIPSE_STYLES):
        a.plot(*e.outline_km(), color="black", lw=1.1, ls=ls, zorder=5)
    if guided and ellipses:
        a.plot(ellipses[0].center_x_km, ellipses[0].center_y_km, "x", color="black", zorder=6)
    _plot_points(a, pts, colors)
    h = view.half_width_km
    a.set_xlim(view.center_x_km - h, view.center_x_km + h)
    a.set_ylim(view.center_y_km - h, view.center_y_km + h)
    a.set_aspect("equal", adjustable="box")
    a.axhline(0.0, color="0.85", lw=0.6, zorder=0)
    a.axvline(0.0, color="0.85", lw=0.6, zorder=0)
    a.grid(True, lw=0.3, color="0.85")
    if guided:
        a.set_xlabel("east of the destination (km)")
        a.set_ylabel("north of the destination (km)")
    else:
        a.set_xlabel("crossrange from the mean landing point (km, + right of the ground track)")
        a.set_ylabel("downrange from the mean landing point (km)")


def _mark_close_up(a, close: View) -> None:
    """The close-up's square on the overview's axes a."""
    from matplotlib.patches import Rectangle

    h = close.half_width_km
    a.add_patch(
        Rectangle(
            (close.center_x_km - h, close.center_y_km - h),
            2.0 * h,
            2.0 * h,
            fill=False,
            edgecolor="0.55",
            lw=0.9,
            zorder=1,
        )
    )


def _ellipse_label(e: Ellipse, first: bool) -> str:
    p = f"{100.0 * e.probability:.0f} %"
    return f"{e.k_sigma:g}σ ellipse ({p} of a 2-D normal)" if first else f"{e.k_sigma:g}σ ({p})"


def _legend_handles(pts, ellipses: list[Ellipse], guided: bool, color_by: str) -> list:
    """The legend's entries, one per kind of mark on the map."""
    from matplotlib.lines import Line2D

    def mark(label, **kw):
        return Line2D([], [], ls=kw.pop("ls", "none"), label=label, **kw)

    h = [mark("destination" if guided else "mean landing point", marker="+", color="black")]
    if guided:
        r_km = TARGET_MISS_M / 1000.0
        h.append(
            mark(f"requirement: {r_km:g} km (miss p95 target)", ls="--", color=REQUIREMENT_COLOR)
        )
    for outcome in sorted({r["outcome"] for r, _, _ in pts}):
        n = sum(1 for r, _, _ in pts if r["outcome"] == outcome)
        color = OUTCOME_COLORS.get(outcome, "black") if color_by == "outcome" else "0.6"
        h.append(
            mark(
                f"{outcome} ({n})", marker=OUTCOME_MARKERS.get(outcome, "o"), color=color, mec="0.2"
            )
        )
    over = sum(1 for r, _, _ in pts if r["limits_exceeded"])
    if over:
        kinds = sorted({LIMIT_NAMES.get(k, k) for r, _, _ in pts for k in r["limits_exceeded"]})
        h.append(
            mark(
                f"over the {' or '.join(kinds)} limit ({over})",
                marker="o",
                mfc="none",
                mec=LIMIT_COLOR,
                ms=10,
            )
        )
    if guided and ellipses:
        h.append(mark("mean landing point", marker="x", color="black"))
    for i, (e, ls) in enumerate(zip(ellipses, ELLIPSE_STYLES)):
        h.append(mark(_ellipse_label(e, i == 0), ls=ls, color="black"))
    return h


def _overview_title(drawn: int, runs: int) -> str:
    if drawn == runs:
        return f"all {runs} runs"
    if drawn == 0:
        return f"none of the {runs} runs has a landing point"
    return f"{drawn} of {runs} runs ({runs - drawn} without a landing point)"


def _title(result: dict) -> str:
    sm = result["summary"]
    if result["destination"] is not None:
        m = sm["miss_m"]
        return (
            f"{result['scenario']}: {result['n_runs']} dispersed runs, mode "
            f"{result['mode']}, seed {result['seed']}, guidance every "
            f"{result['guidance_period_s']:g} s\nmiss p50 {_km(m['p50'])}, p95 "
            f"{_km(m['p95'])}, max {_km(m['max'])}; {sm['within_target']} of "
            f"{result['n_runs']} within {sm['target_miss_m'] / 1000.0:g} km"
        )
    ld = sm["landing"]
    why = "open loop" if result["mode"] == OPEN_LOOP else "no destination"
    return (
        f"{result['scenario']}: {result['n_runs']} dispersed runs at the scenario's trim "
        f"({why}), seed {result['seed']}\ndownrange RMS "
        f"{_km(ld['downrange_rms_m'])}, crossrange RMS {_km(ld['crossrange_rms_m'])}, "
        f"farthest from the mean {_km(ld['max_from_mean_m'])}"
    )


def build_figure(result: dict, color_by: str = "outcome"):
    """The landing dispersion map of a Monte Carlo result (`run`'s dict) as a matplotlib
    Figure: the landing points (east / north of the destination in km, or, without one,
    crossrange / downrange from their mean), by outcome or coloured by one dispersion
    (`COLOR_BY`, with its colour bar), the runs over a load or heat limit ringed, the 1σ
    and 2σ ellipses of the landings (`landing_ellipses`) and the requirement circle
    (`TARGET_MISS_M`); beside it, when the landings are small on that scale, a close-up
    (`map_views`). The legend is under the panels: nothing covers a label or a point."""
    from matplotlib.figure import Figure

    if color_by not in COLOR_BY_CHOICES:
        raise ValueError(f"color_by {color_by!r}: expected one of {', '.join(COLOR_BY_CHOICES)}")
    guided = result["destination"] is not None
    pts = _plot_xy_km(result)
    ellipses = landing_ellipses(pts)
    overview, close = map_views(pts, ellipses, guided)
    views = [overview] + ([close] if close is not None else [])
    colors, mappable = _point_colors(result, pts, color_by)
    bar_in = 0.5 if mappable is None else 1.5  # the width of the colour bar and its label
    fig = Figure(figsize=(bar_in + 6.0 * len(views), 7.6), layout="constrained")
    fig.get_layout_engine().set(h_pad=0.1, w_pad=0.1)  # inches of white between the parts
    axes = fig.subplots(1, len(views), squeeze=False)[0]
    for a, view in zip(axes, views):
        _draw_panel(a, view, pts, colors, ellipses, guided)
    axes[0].set_title(_overview_title(len(pts), result["n_runs"]), fontsize=9)
    if close is not None:
        _mark_close_up(axes[0], close)
        beyond = sum(1 for _, x, y in pts if not close.contains(x, y))
        axes[1].set_title(
            "close-up of the grey square"
            + (
                f" ({beyond} run{'s' * (beyond > 1)} beyond it: see the left panel)"
                if beyond
                else ""
            ),
            fontsize=9,
        )
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes), shrink=0.8, label=COLOR_BY[color_by].label)
    handles = _legend_handles(pts, ellipses, guided, color_by)
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(2 + len(views), len(handles)),
        fontsize=8,
        frameon=False,
        title=(
            f"the ellipses: from the sample covariance of the {len(_landings_km(pts))} landings"
            if ellipses
            else None
        ),
        title_fontsize=8,
    )
    fig.suptitle(_title(result), fontsize=10)
    return fig


def draw_png(result: dict, path: str, color_by: str = "outcome") -> None:
    """`build_figure(result, color_by)` written to path as a PNG."""
    build_figure(result, color_by).savefig(path, dpi=100)


# --------------------------------------------------------------------------- the text


def _km(m) -> str:
    return "-" if m is None or not math.isfinite(m) else f"{m / 1000:.2f} km"


def _print(res: dict) -> None:
    sm = res["summary"]
    m = sm["miss_m"]
    b = res["dispersions"]
    print(f"scenario            {res['scenario']} (mode {res['mode']}, seed {res['seed']})")
    print(
        f"runs                {res['n_runs']}, guidance every {res['guidance_period_s']:g} s "
        f"of sim time, sim at {res['rate_hz']:g} Hz, {res['workers']} worker(s), "
        f"{res['wall_s']:.1f} s"
    )
    print(
        f"dispersions         density factor {b['density_factor'][0]:g}-"
        f"{b['density_factor'][1]:g}, entry angle ±{b['fpa_deg'][1]:g}°, α bias "
        f"±{b['alpha_bias_deg'][1]:g}°, wind 0-{b['wind_mps'][1]:g} m/s from anywhere"
    )
    print("outcomes            " + ", ".join(f"{k} {v}" for k, v in sm["outcomes"].items()))
    tgt = sm["target_miss_m"] / 1000.0
    print(
        f"miss                p50 {_km(m['p50'])}, p95 {_km(m['p95'])}, max {_km(m['max'])}; "
        f"{sm['within_target']} of {res['n_runs']} within {tgt:g} km "
        f"(p95 target < {tgt:g} km: "
        f"{'PASS' if sm['p95_within_target'] else 'MISS'})"
    )
    si = sm["inside"]
    mi = si["miss_m"]
    print(
        f"inside footprint    {si['runs']} of {res['n_runs']} runs (the destination within "
        f"the true world's lateral reach): miss p50 {_km(mi['p50'])}, p95 {_km(mi['p95'])}, "
        f"max {_km(mi['max'])} ({'PASS' if si['p95_within_target'] else 'MISS'}); limits "
        f"exceeded {si['limits_exceeded']}"
    )
    _print_loads(res)
    _print_runs("worst runs", "miss   ", res["runs"], lambda r: _finite(r["miss_m"], math.inf), 8)


def _print_runs(title: str, column: str, runs: list, by, width: int) -> None:
    """The five runs with the largest by(run) (m), their dispersions and outcomes."""
    print(
        f"{title:<20}run  density  Δfpa°   α bias°  wind m/s  from°  outcome      {column}  peak g"
    )
    for r in sorted(runs, key=lambda r: -by(r))[:5]:
        d = r["dispersion"]
        print(
            f"                    {r['run']:3d}  {d['density_factor']:7.3f}  "
            f"{d['fpa_delta_deg']:+.3f}  {d['alpha_bias_deg']:+7.3f}  {d['wind_mps']:8.1f}  "
            f"{d['wind_from_deg']:5.0f}  {r['outcome']:11s}  {_km(by(r)):>{width}s}  "
            f"{_g(r['peak_load_g'])}"
        )


def _g(v) -> str:
    return "     -" if v is None or not math.isfinite(v) else f"{v:6.2f}"


def _print_loads(res: dict) -> None:
    sm = res["summary"]
    pl = sm["peak_load_g"]
    print(
        f"peak load           p50 {_g(pl['p50']).strip()} g, max {_g(pl['max']).strip()} g "
        f"(limit {res['load_limit_g']:g} g)"
    )
    lim = ", ".join(f"{k} {v}" for k, v in sm["limits"].items())
    print(f"limits exceeded     {sm['limits_exceeded']} run(s)" + (f" ({lim})" if lim else ""))
    if sm["guidance_errors"]:
        print(f"guidance errors     {sm['guidance_errors']} cycle(s) raised (command held)")


def _print_landings(res: dict) -> None:
    """The text summary of runs without a destination: the landing dispersion."""
    sm = res["summary"]
    b = res["dispersions"]
    why = "open loop" if res["mode"] == OPEN_LOOP else "no destination"
    print(
        f"scenario            {res['scenario']} ({why}: each run holds the "
        f"scenario's trim; seed {res['seed']})"
    )
    print(
        f"runs                {res['n_runs']}, sim at {res['rate_hz']:g} Hz, "
        f"{res['workers']} worker(s), {res['wall_s']:.1f} s"
    )
    print(
        f"dispersions         density factor {b['density_factor'][0]:g}-"
        f"{b['density_factor'][1]:g}, entry angle ±{b['fpa_deg'][1]:g}°, α bias "
        f"±{b['alpha_bias_deg'][1]:g}°, wind 0-{b['wind_mps'][1]:g} m/s from anywhere"
    )
    print("outcomes            " + ", ".join(f"{k} {v}" for k, v in sm["outcomes"].items()))
    ld = sm["landing"]
    if ld["runs"]:
        print(
            f"landing dispersion  {ld['runs']} run(s) down, about the mean landing point "
            f"{ld['mean_lat_deg']:.4f}°, {ld['mean_lon_deg']:.4f}° "
            f"({ld['mean_downrange_m'] / 1000:,.1f} km downrange)"
        )
        print(
            f"                    downrange RMS {_km(ld['downrange_rms_m'])}, crossrange RMS "
            f"{_km(ld['crossrange_rms_m'])}, largest distance from the mean "
            f"{_km(ld['max_from_mean_m'])}"
        )
    else:
        print("landing dispersion  none: no run came down")
    _print_loads(res)
    mean = (ld["mean_downrange_m"], ld["mean_crossrange_m"])

    def off(r):
        if r["downrange_m"] is None or mean[0] is None:
            return math.inf
        return math.hypot(r["downrange_m"] - mean[0], r["crossrange_m"] - mean[1])

    _print_runs("farthest runs", "from mean", res["runs"], off, 9)
