"""Landing-point predictor: constant trims flown to the end of entry, from a live state.

The predictor is the simulator's own kernel (`propagate_batch`, RK4 with
located events) at the guidance step `GUIDANCE_DT_S` (2 s:
tests/validation/test_convergence.py puts its landing points within 50 m of
DOP853 over a whole footprint grid). A batch of trims is one call: every row
starts from the same live state and holds its own command (α, σ) to the end.

What it knows and what it does not (as real entry guidance):

- the model: planet, vehicle, nominal atmosphere, limits — the scenario's,
  but without its dispersions. The true density factor and wind of a
  scenario are the world's, not the vehicle's: the predictor's parameter rows
  start from `density_factor = 1`, no wind.
- the density: estimated from the sensed drag. On every state fed to
  `update`, the measured load factor (`load_g`, what an accelerometer gives)
  is divided by the model's load at the same state, attitude and drag-body
  configuration with density factor 1 (`simnode.physics.dynamics.observe`):
  aerodynamic forces are linear in ρ, so the ratio is the density factor the
  vehicle is flying in. The ratio is filtered to first order (time constant
  `tau_s`, 10 s) and only taken when the dynamic pressure means something
  (`load_g > min_load_g`, 0.05 g). The estimate is written into every
  prediction row (`P_DENS_FACTOR`), so the whole remaining path is flown in
  the scaled atmosphere.
- the wind: not known. It biases the sensed ratio by about (Va/V)² − 1 ≈ 2w/V
  (a 50 m/s headwind at 400 m/s reads as a density factor 1.27). The filter's
  gain is weighted by ε² / (ε² + (2 W / V)²), the inverse-variance weight of a
  measurement whose wind error is 2W/V against the accuracy ε (RATIO_ACCURACY,
  2 %) asked of the estimate, W = WIND_SCALE_MPS (50 m/s): full weight at
  orbital speed, a time constant of minutes below 1.5 km/s, where the ratio
  says more about the wind than about the air. The wind itself is not
  estimated: what it does to the path is part of the miss.
- the lift-to-drag ratio: an α bias (the vehicle trimming off what it is
  told) changes L/D, which the density factor cannot absorb (it scales lift
  and drag alike). From successive states, the drag is D/m = −dV/dt − g sin γ
  (planet-relative speed: Coriolis does no work on it, the centrifugal term is
  under 0.04 m/s²) and the lift L/m = √((n g0)² − (D/m)²) from the sensed
  load; above LD_MIN_LOAD_G (1 g, where those neglected terms are < 0.5 % of
  the drag) the α offset b that makes the model's L/D(α + b) equal the measured
  one is filtered (LD_TAU_S, with the wind weight: the wind tilts the drag off
  the velocity) into `alpha_bias_deg`, bounded ±3°, and every
  prediction (and the density ratio) flies α + b. Not with a drag body
  attached (its drag is not the vehicle's L/D).

Start rows: `Model.initial` at the state's position, velocity and drag-body
flag, then the integrated heat load and the heat-sink temperature of the
state (`x[X_Q]`, `x[X_TS]`), the entered flag from the state's phase ("entry"
or below the entry interface), the clock at the state's time (so `t_max`
counts as in the sim). With `slew=True` (the default for a live state) the
actuator starts at the state's actual α, σ, at rest, and the trim is the
command it moves to under the vehicle's rate and acceleration limits, as the
sim's actuator will; with `slew=False` the attitude starts at the trim,
which is what `Scenario.initial(alpha, bank)` and `reentry trajectory
--alpha-deg --bank-deg` do at the start of a scenario.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np

from simnode.physics import samebits
from simnode.physics.constants import G0_MPS2
from simnode.physics.dynamics import observe
from simnode.physics.integrate import propagate_batch, propagate_batch_threads
from simnode.physics.layout import (
    A_ALPHA,
    A_BANK,
    K_APOGEE_ALT,
    K_ATTACHED,
    K_BAD_VAR,
    K_ENTERED,
    K_OUTCOME,
    K_PEAK_LOAD,
    K_PEAK_Q,
    K_STEP,
    K_T,
    NO,
    O_LOAD,
    OUT_LANDED,
    OUT_NUMERICAL_ERROR,
    OUT_SKIPPED_OUT,
    OUTCOME_NAMES,
    P_DENS_FACTOR,
    P_STOP_APOGEE,
    X_NAMES,
    X_Q,
    X_TS,
)

# The step of the guidance predictor: tests/validation/test_convergence.py
# measures its landing point within 0.06 m of DOP853 at rtol 1e-11 on the
# glider and capsule presets (the criterion is 50 m); 1 s is no better in
# practice and costs twice as much.
GUIDANCE_DT_S = 2.0

DEFAULT_TAU_S = 10.0  # density filter time constant
MIN_LOAD_G = 0.05  # below this the drag is too small to say anything about ρ
WIND_SCALE_MPS = 50.0  # the wind the density estimate is made robust to
RATIO_ACCURACY = 0.02  # the accuracy of the density factor the wind weight is set for
LD_MIN_LOAD_G = 1.0  # the L/D (α bias) estimate only from here up (see update)
LD_TAU_S = 10.0  # its filter's time constant
ALPHA_BIAS_MAX_DEG = 3.0  # and its bound
SKIP_APOGEE_MARGIN_M = 5_000.0  # a landed path climbing back within this of the interface
# is a near skip-out, not a valid trim (Prediction.near_skip)

_MISSING = object()


def _get(state, *names, default=_MISSING):
    """The first of `names` found on a state (attribute or mapping key)."""
    for n in names:
        if isinstance(state, dict):
            if n in state and state[n] is not None:
                return state[n]
        else:
            v = getattr(state, n, None)
            if v is not None:
                return v
    if default is _MISSING:
        raise KeyError(f"state has none of {', '.join(names)}")
    return default


def state_time_s(state) -> float:
    """Sim time of a state: `t_s`, `t`, or `t_ns` (SimState) / 1e9."""
    t = _get(state, "t_s", "t", default=None)
    if t is not None:
        return float(t)
    t_ns = _get(state, "t_ns", default=None)
    return float(t_ns) * 1e-9 if t_ns is not None else 0.0


def current_trim(state) -> tuple[float, float]:
    """The trim the vehicle is flying now: the command if the state says it, else the attitude."""
    return (
        float(_get(state, "alpha_cmd_deg", "alpha_deg")),
        float(_get(state, "bank_cmd_deg", "bank_deg")),
    )


def initial_state(scenario, alpha_deg: float | None = None, bank_deg: float | None = None) -> dict:
    """The scenario's start as a state dict (the fields of SimState the predictor reads)."""
    s, v = scenario.start, scenario.model.vehicle
    a = scenario.alpha_deg if alpha_deg is None else alpha_deg
    b = scenario.bank_deg if bank_deg is None else bank_deg
    return {
        "t_s": 0.0,
        "lat_deg": s.lat_deg,
        "lon_deg": s.lon_deg,
        "alt_m": s.alt_m,
        "speed_mps": s.speed_mps,
        "fpa_deg": s.fpa_deg,
        "heading_deg": s.heading_deg,
        "alpha_deg": a,
        "bank_deg": b,
        "alpha_cmd_deg": a,
        "bank_cmd_deg": b,
        "drag_body_attached": v.drag_body is not None,
        "heat_load_jpm2": 0.0,
        "heatsink_temp_k": v.initial_temp_k,
        "load_g": 0.0,
    }


@dataclass(frozen=True, kw_only=True)
class Prediction:
    """Per-trim results of one batch, arrays of one row per trim."""

    alpha_deg: np.ndarray  # the trim flown (clamped to the vehicle's range)
    bank_deg: np.ndarray
    lat_deg: np.ndarray  # where the trajectory ended (for a skip-out: where it left;
    lon_deg: np.ndarray  # numerical_error: its last finite state); lon in [-180, 180]
    outcome: np.ndarray  # OUT_* codes
    peak_load_g: np.ndarray  # peaks over the predicted path (from the state on)
    peak_heat_rate_wpm2: np.ndarray
    t_end_s: np.ndarray  # sim time at the end
    time_to_go_s: np.ndarray
    heat_load_jpm2: np.ndarray  # at the end (the state's plus the path's)
    load_limit_g: float
    heat_limit_wpm2: float  # 0: none
    density_factor: float  # the one the rows were flown with (their mean if several)
    compute_ms: float
    X: np.ndarray = field(repr=False)  # final states, actuators, trackers (the kernel's rows)
    K: np.ndarray = field(repr=False)
    # a landed path that climbs above this inside the atmosphere is a near skip-out
    near_skip_alt_m: float = math.inf

    def __len__(self) -> int:
        return len(self.alpha_deg)

    # The masks below are read per row inside the steering's loops: each is computed
    # once per Prediction (its arrays are not changed after it is built).

    @cached_property
    def landed(self) -> np.ndarray:
        return self.outcome == OUT_LANDED

    @cached_property
    def skipped_out(self) -> np.ndarray:
        return self.outcome == OUT_SKIPPED_OUT

    @cached_property
    def over_load(self) -> np.ndarray:
        return self.peak_load_g > self.load_limit_g

    @cached_property
    def over_heat(self) -> np.ndarray:
        if self.heat_limit_wpm2 <= 0.0:
            return np.zeros(len(self), bool)
        return self.peak_heat_rate_wpm2 > self.heat_limit_wpm2

    @cached_property
    def numerical_error(self) -> np.ndarray:
        """Rows whose path went non-finite (outcome numerical_error): never valid, and
        their lat/lon is where the path was last finite, not a landing point."""
        return self.outcome == OUT_NUMERICAL_ERROR

    @cached_property
    def near_skip(self) -> np.ndarray:
        """Landed, but a climb inside the atmosphere came back up within
        SKIP_APOGEE_MARGIN_M of the entry interface: a skip-out that the 2 s step
        cannot tell from a landing (the sim's 0.01 s step skipped out from such a plan
        at 121.8 km against an interface at 121.9 km)."""
        return self.landed & (self.K[:, K_APOGEE_ALT] > self.near_skip_alt_m)

    @cached_property
    def valid(self) -> np.ndarray:
        """Landed at the end of entry without breaking the load or heat limit, and not
        a near skip-out."""
        return self.landed & ~self.over_load & ~self.over_heat & ~self.near_skip

    def numerical_error_of(self, i: int) -> dict | None:
        """Where row i went non-finite, as `Simulation.numerical_error` says it (the
        step counted along the predicted path), or None."""
        if not self.numerical_error[i]:
            return None
        j = int(self.K[i, K_BAD_VAR])
        return {
            "step": int(self.K[i, K_STEP]) + 1,
            "t_s": float(self.K[i, K_T]),
            "variable": f"x[{j}] ({X_NAMES[j]})" if 0 <= j < len(X_NAMES) else f"x[{j}]",
        }

    def outcome_name(self, i: int) -> str:
        return OUTCOME_NAMES[int(self.outcome[i])]

    def row(self, i: int) -> dict:
        return {
            "alpha_deg": float(self.alpha_deg[i]),
            "bank_deg": float(self.bank_deg[i]),
            "landing_lat_deg": float(self.lat_deg[i]),
            "landing_lon_deg": float(self.lon_deg[i]),
            "outcome": self.outcome_name(i),
            "peak_load_g": float(self.peak_load_g[i]),
            "peak_heat_rate_wpm2": float(self.peak_heat_rate_wpm2[i]),
            "t_end_s": float(self.t_end_s[i]),
            "time_to_go_s": float(self.time_to_go_s[i]),
            "skipped_out": bool(self.skipped_out[i]),
            "over_load_limit": bool(self.over_load[i]),
            "over_heat_limit": bool(self.over_heat[i]),
            "numerical_error": self.numerical_error_of(i),
            "valid": bool(self.valid[i]),
        }


def wind_weight(speed_mps: float) -> float:
    """ε² / (ε² + (2W/V)²): the weight of a sensed-drag measurement whose wind error is
    about 2W/V against the accuracy ε asked of the estimates (module doc)."""
    e2 = RATIO_ACCURACY * RATIO_ACCURACY
    return e2 / (e2 + (2.0 * WIND_SCALE_MPS / max(speed_mps, 1.0)) ** 2)


def landing_lat_lon(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Geocentric latitude and longitude (deg) of final states, as `frames.to_flight`."""
    r = np.sqrt(np.sum(X[:, :3] ** 2, axis=1))
    lat = np.degrees(samebits.asin(np.clip(X[:, 2] / r, -1.0, 1.0)))
    lon = np.degrees(samebits.atan2(X[:, 1], X[:, 0]))
    return lat, lon


class Predictor:
    """Fly batches of constant trims from live states; estimate the density factor.

    `scenario`: a `simnode.scenario.Scenario` (or a bare `Model`). Counters:
    `trajectories` (rows integrated so far), `batches`.
    """

    def __init__(
        self,
        scenario,
        dt_s: float = GUIDANCE_DT_S,
        tau_s: float = DEFAULT_TAU_S,
        min_load_g: float = MIN_LOAD_G,
        slew: bool = True,
        density_prior: float = 1.0,
        threads: int = 1,
    ):
        """threads: numba threads for the batches (> 1: `propagate_batch_threads`); the
        nodes keep 1, the core beside the sim's."""
        model = getattr(scenario, "model", scenario)
        self.scenario = scenario if model is not scenario else None
        # the world's dispersions are not the vehicle's to know
        self.model = model.with_(density_factor=1.0, wind_mps=0.0)
        self.vehicle = self.model.vehicle
        self.dt_s = float(dt_s)
        self.threads = max(1, int(threads))
        self.tau_s = float(tau_s)
        self.min_load_g = float(min_load_g)
        self.slew = slew
        self.p = self.model.params()
        self.lnrho = self.model.lnrho
        self.aero = self.model.aero
        self._o = np.empty(NO)
        self.trajectories = 0
        self.batches = 0
        self.density_prior = float(density_prior)
        v = self.vehicle
        if v.alpha_max_deg > v.alpha_min_deg:
            self._ld_alpha = np.linspace(
                v.alpha_min_deg,
                v.alpha_max_deg,
                max(2, int(4 * (v.alpha_max_deg - v.alpha_min_deg)) + 1),
            )
            cl, cd = v.coefficients(self._ld_alpha)
            self._ld = np.where(cd > 0, cl / np.where(cd > 0, cd, 1.0), 0.0)
        else:
            self._ld_alpha = None
        self.reset_density()

    # -- density estimate --------------------------------------------------------
    def reset_density(self, value: float | None = None) -> None:
        self._rho_est = self.density_prior if value is None else float(value)
        self._t_prev: float | None = None
        self.density_samples = 0
        self.last_ratio: float | None = None
        self.alpha_bias_deg = 0.0
        self.ld_samples = 0
        self._kin_prev = None

    @property
    def density_factor(self) -> float:
        """The current estimate of ρ_true / ρ_model (1 until the drag says otherwise)."""
        return float(self._rho_est)

    def _start_x(self, state, alpha_deg: float, bank_deg: float):
        """(x, a, c, k) of one row at the state, flying the trim (α, σ) (degrees)."""
        m = self.model
        attached = bool(_get(state, "drag_body_attached", default=m.vehicle.drag_body is not None))
        alt = float(_get(state, "alt_m"))
        x, a, c, k = m.initial(
            alt,
            float(_get(state, "lat_deg")),
            float(_get(state, "lon_deg")),
            float(_get(state, "speed_mps")),
            float(_get(state, "fpa_deg")),
            float(_get(state, "heading_deg")),
            alpha_deg,
            bank_deg,
            attached=attached,
        )
        x[X_Q] = float(_get(state, "heat_load_jpm2", default=0.0))
        x[X_TS] = float(_get(state, "heatsink_temp_k", default=m.vehicle.initial_temp_k))
        phase = _get(state, "phase", default=None)
        if phase is not None:
            k[K_ENTERED] = 1.0 if phase != "exo" else 0.0
        k[K_T] = state_time_s(state)
        return x, a, c, k

    def measured_ratio(self, state) -> float | None:
        """Sensed load over the model's load (density factor 1) at the same state and
        attitude; None when the load is too small (≤ min_load_g) to tell."""
        load = float(_get(state, "load_g", default=0.0))
        if not load > self.min_load_g:
            return None
        al = self._alpha(float(_get(state, "alpha_deg")))
        x, a, c, k = self._start_x(state, al, float(_get(state, "bank_deg")))
        p = self.p.copy()
        p[P_DENS_FACTOR] = 1.0
        observe(
            x,
            a[A_ALPHA],
            math.radians(float(_get(state, "bank_deg"))),
            k[K_ATTACHED],
            p,
            self.lnrho,
            self.aero,
            self._o,
        )
        model_load = self._o[O_LOAD]
        if not model_load > 1e-12:
            return None
        return float(load / model_load)

    def _alpha(self, alpha_deg: float) -> float:
        """The α the model flies for a sensed or commanded α: plus the estimated bias,
        within the vehicle's range."""
        v = self.vehicle
        return min(max(alpha_deg + self.alpha_bias_deg, v.alpha_min_deg), v.alpha_max_deg)

    def _update_ld(self, state, t: float) -> None:
        """The α-bias estimate from the measured L/D (see the module doc)."""
        load = float(_get(state, "load_g", default=0.0))
        kin = (
            t,
            float(_get(state, "speed_mps")),
            math.radians(float(_get(state, "fpa_deg"))),
            float(_get(state, "alt_m")),
            load,
        )
        prev, self._kin_prev = self._kin_prev, kin
        if (
            self._ld_alpha is None
            or prev is None
            or bool(_get(state, "drag_body_attached", default=False))
        ):
            return
        dt = kin[0] - prev[0]
        n = 0.5 * (kin[4] + prev[4])
        if not (dt > 0.0 and n > LD_MIN_LOAD_G and prev[4] > LD_MIN_LOAD_G):
            return
        r = self.model.planet.radius_m + 0.5 * (kin[3] + prev[3])
        g = self.model.planet.mu_m3ps2 / (r * r)
        d = -(kin[1] - prev[1]) / dt - g * math.sin(0.5 * (kin[2] + prev[2]))
        a = n * G0_MPS2
        if not (0.0 < d < a):
            return
        ld_meas = math.sqrt(a * a - d * d) / d
        al = self._alpha(float(_get(state, "alpha_deg")))
        ld = float(np.interp(al, self._ld_alpha, self._ld))
        slope = float(
            np.interp(al, self._ld_alpha[:-1], np.diff(self._ld) / np.diff(self._ld_alpha))
        )
        if abs(slope) < 1e-4:
            return
        b_meas = self.alpha_bias_deg + (ld_meas - ld) / slope
        b_meas = min(max(b_meas, -ALPHA_BIAS_MAX_DEG), ALPHA_BIAS_MAX_DEG)
        w = wind_weight(kin[1])
        self.alpha_bias_deg += (1.0 - math.exp(-w * dt / LD_TAU_S)) * (b_meas - self.alpha_bias_deg)
        self.ld_samples += 1

    def update(self, state) -> float:
        """Feed one sensed state (in time order); returns the density estimate.

        A state earlier than the last one (a sim reset) restarts the estimate."""
        t = state_time_s(state)
        if self._t_prev is not None and t < self._t_prev:
            self.reset_density()
        self._update_ld(state, t)
        ratio = self.measured_ratio(state)
        if ratio is not None:
            self.last_ratio = ratio
            # the first state seen has no interval to weigh it by: it only starts the clock;
            # the gain weighted against the wind's error in the ratio (module doc)
            w = wind_weight(float(_get(state, "speed_mps")))
            gain = (
                0.0
                if self._t_prev is None
                else 1.0 - math.exp(-w * max(0.0, t - self._t_prev) / self.tau_s)
            )
            self._rho_est += gain * (ratio - self._rho_est)
            self.density_samples += 1
        self._t_prev = t
        return self._rho_est

    # -- prediction ------------------------------------------------------------------
    def start_rows(self, state, trims, slew: bool | None = None, density_factor=None):
        """Kernel rows (X, A, C, K, P) for flying each trim (α, σ) (deg) from the state."""
        trims = np.atleast_2d(np.asarray(trims, dtype=float))
        n = trims.shape[0]
        slew = self.slew if slew is None else slew
        x0, a0, c0, k0 = self._start_x(state, float(trims[0, 0]), float(trims[0, 1]))
        X = np.tile(x0, (n, 1))
        A = np.tile(a0, (n, 1))
        C = np.tile(c0, (n, 1))
        K = np.tile(k0, (n, 1))
        v = self.vehicle
        # the α the vehicle will fly: the trim plus the estimated bias
        al = np.radians(
            np.clip(trims[:, 0] + self.alpha_bias_deg, v.alpha_min_deg, v.alpha_max_deg)
        )
        bk = np.radians(np.clip(trims[:, 1], -v.bank_max_deg, v.bank_max_deg))
        C[:, 0], C[:, 1] = al, bk
        if slew:
            A[:, A_ALPHA] = math.radians(self._alpha(float(_get(state, "alpha_deg"))))
            A[:, A_BANK] = math.radians(
                min(max(float(_get(state, "bank_deg")), -v.bank_max_deg), v.bank_max_deg)
            )
        else:
            A[:, A_ALPHA], A[:, A_BANK] = al, bk
        P = np.tile(self.p, (n, 1))
        P[:, P_DENS_FACTOR] = self._rho_est if density_factor is None else density_factor
        return X, A, C, K, P

    def predict(
        self,
        state,
        trims,
        slew: bool | None = None,
        density_factor=None,
        tune=None,
        stop_near_skip: bool = False,
    ) -> Prediction:
        """Fly every trim (rows of (α, σ), degrees) from `state` to the end of entry.

        density_factor: override the estimate (a number, or one per row).
        tune(P): change the rows' parameters before they fly (e.g. a bank law).
        stop_near_skip: a trim that climbs back within SKIP_APOGEE_MARGIN_M of the
        interface ends there, as a skip-out (P_STOP_APOGEE). It is not valid either way
        (a near skip-out, or a skip-out), and a search for the valid trims has no use for
        the rest of its flight, the longest there is (a skip arc, and a glide beyond it).
        The valid trims fly exactly as without it."""
        t0 = time.perf_counter()
        X, A, C, K, P = self.start_rows(state, trims, slew, density_factor)
        if stop_near_skip:
            P[:, P_STOP_APOGEE] = self.model.ei_alt_m - SKIP_APOGEE_MARGIN_M
        if tune is not None:
            tune(P)
        t_start = float(K[0, K_T])
        max_steps = int(max(0.0, self.model.t_max_s - t_start) / self.dt_s) + 10
        if self.threads > 1 and len(X) > 1:
            numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
            propagate_batch_threads(X, A, C, K, P, self.lnrho, self.aero, self.dt_s, max_steps)
        else:
            propagate_batch(X, A, C, K, P, self.lnrho, self.aero, self.dt_s, max_steps)
        self.trajectories += len(X)
        self.batches += 1
        lat, lon = landing_lat_lon(X)
        # a row that went non-finite keeps its last finite state; one that never had a
        # finite step (a non-finite start) is put at the state's point, so that nothing
        # downstream (footprints, the wire) is handed a NaN
        bad = ~(np.isfinite(lat) & np.isfinite(lon))
        if bad.any():
            lat[bad] = float(_get(state, "lat_deg"))
            lon[bad] = (float(_get(state, "lon_deg")) + 180.0) % 360.0 - 180.0
        v = self.vehicle
        trims = np.atleast_2d(np.asarray(trims, dtype=float))
        return Prediction(
            alpha_deg=np.clip(trims[:, 0], v.alpha_min_deg, v.alpha_max_deg),
            bank_deg=np.clip(trims[:, 1], -v.bank_max_deg, v.bank_max_deg),
            lat_deg=lat,
            lon_deg=lon,
            outcome=K[:, K_OUTCOME].astype(int),
            peak_load_g=K[:, K_PEAK_LOAD].copy(),
            peak_heat_rate_wpm2=K[:, K_PEAK_Q].copy(),
            t_end_s=K[:, K_T].copy(),
            time_to_go_s=K[:, K_T] - t_start,
            heat_load_jpm2=X[:, X_Q].copy(),
            load_limit_g=self.model.load_limit_g,
            heat_limit_wpm2=self.model.heat_limit_wpm2,
            density_factor=(
                float(P[0, P_DENS_FACTOR])
                if np.all(P[:, P_DENS_FACTOR] == P[0, P_DENS_FACTOR])
                else float(np.mean(P[:, P_DENS_FACTOR]))
            ),
            compute_ms=(time.perf_counter() - t0) * 1e3,
            X=X,
            K=K,
            near_skip_alt_m=self.model.ei_alt_m - SKIP_APOGEE_MARGIN_M,
        )
