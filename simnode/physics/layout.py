"""Packed layouts of the vectors the compiled kernels exchange.

The kernels (numba) take plain float64 arrays; these integer offsets name the
slots. Module-level ints are compile-time constants to numba.

State x (planet-fixed Cartesian frame, z along the spin axis): position and
planet-relative velocity, then the integrated heat load and the heat-sink
temperature (their names in X_NAMES). Cartesian rather than (r, θ, φ, V, γ, ψ) because Vinh's
spherical form is singular at the poles (cos φ) and in a vertical plunge
(cos γ); the two are the same equations (tests/unit/test_dynamics.py checks
the derivative against Vinh's form term by term).
"""

# --- state x -----------------------------------------------------------------
X_RX, X_RY, X_RZ, X_VX, X_VY, X_VZ, X_Q, X_TS = range(8)
NX = 8
X_NAMES = (
    "rx_m",
    "ry_m",
    "rz_m",
    "vx_mps",
    "vy_mps",
    "vz_mps",
    "heat_load_jpm2",
    "heatsink_temp_k",
)

# --- attitude actuator a (actual attitude and its rates) ---------------------
A_ALPHA, A_BANK, A_ALPHA_RATE, A_BANK_RATE = range(4)
NA = 4

# --- commands c ----------------------------------------------------------------
C_ALPHA, C_BANK, C_ATTACHED = range(3)
NC = 3

# --- parameters p (one row per trajectory) ------------------------------------
(
    P_MU,
    P_RADIUS,
    P_OMEGA,
    P_GRAV_MODE,
    P_G_CONST,
    P_ATM_MODE,
    P_RHO0,
    P_INV_H,
    P_DENS_FACTOR,
    P_WIND_E,
    P_WIND_N,
    P_MASS,
    P_AREA,
    P_AERO_MODE,
    P_CL_CONST,
    P_CD_CONST,
    P_DB_CDA,
    P_DB_MASS,
    P_NOSE_R,
    P_K_SG,
    P_EMISS,
    P_HS_MCP,
    P_HS_AREA,
    P_HS_QFRAC,
    P_ALPHA_MIN,
    P_ALPHA_MAX,
    P_BANK_MAX,
    P_ALPHA_RATE_MAX,
    P_ALPHA_ACC_MAX,
    P_BANK_RATE_MAX,
    P_BANK_ACC_MAX,
    P_H_EI,
    P_H_END,
    P_V_END,
    P_LOAD_LIMIT,
    P_HEAT_LIMIT,
    P_T_MAX,
    P_JETTISON_MODE,
    P_H_TABLE0,
    P_H_TABLE_STEP,
    P_BANK_LAW,
    P_LAW_SIG0,
    P_LAW_SIGF,
    P_LAW_V0,
    P_LAW_VF,
    P_LAW_SIGN,
    P_LAW_NMAX,
    P_LAW_QMAX,
    P_LAW_TAU,
    P_LAW_TAUH,
    P_STOP_APOGEE,
) = range(51)
NP = 51
# P_STOP_APOGEE: > 0, a trajectory whose climb inside the atmosphere (K_APOGEE_ALT) comes
# above this altitude (m) ends at that step, as skipped out: for a search of the trims that
# land without coming near a skip-out, the rest of such a flight (a skip arc and a glide
# beyond it, the longest flights there are) tells nothing. 0: off (the sim)

# P_BANK_LAW: the bank command a trajectory flies (integrate.advance).
#   BANK_LAW_OFF     the command row's C_BANK, as set (the sim; the constant-trim predictor)
#   BANK_LAW_LINEAR  |σ| linear in the planet-relative speed V, from P_LAW_SIG0 (rad) at
#                    P_LAW_V0 to P_LAW_SIGF at P_LAW_VF (m/s), clipped to [0, bank max],
#                    of sign P_LAW_SIGN (±1): the predictor-corrector's bank profile.
#                    Written into C_BANK before every step's actuation, so the profile
#                    is flown under the same actuator limits as any command.
#   With the law on and P_LAW_NMAX > 0 (or P_LAW_QMAX > 0), the altitude-rate limit
#   feedback (integrate.limit_feedback) lifts the profile's bank toward lift up when ḣ
#   is under the reference that brings the load (heat rate) to P_LAW_NMAX g
#   (P_LAW_QMAX W/m²) with no overshoot: P_LAW_TAU (s) the approach time constant,
#   P_LAW_TAUH (s) the ḣ loop's.
BANK_LAW_OFF, BANK_LAW_LINEAR = 0, 1

GRAV_INVERSE_SQUARE, GRAV_CONSTANT, GRAV_NONE = 0, 1, 2
ATM_EXPONENTIAL, ATM_TABLE, ATM_VACUUM = 0, 1, 2
AERO_NEWTONIAN_DELTA, AERO_TABLE, AERO_CONSTANT = 0, 1, 2
# the drag body goes: on command; at the match point where lift + centrifugal force comes
# up to weight at the bottom of the first dip (the path at its steepest: the utia-transition
# preset); or where it comes down to weight as the path levels off into the equilibrium
# glide (the lecture's family of transition paths, Figs. 23-27)
JETTISON_COMMAND, JETTISON_MATCH_POINT, JETTISON_GLIDE_MATCH = 0, 1, 2

# --- tracker k: what one trajectory has done so far ---------------------------
(
    K_T,
    K_STEP,
    K_ENTERED,
    K_OUTCOME,
    K_ATTACHED,
    K_PEAK_LOAD,
    K_T_PEAK_LOAD,
    K_PEAK_Q,
    K_T_PEAK_Q,
    K_PEAK_TRAD,
    K_PEAK_TS,
    K_DIP_ALT,
    K_T_DIP,
    K_DIP_FOUND,
    K_LOAD_OVER,
    K_LOAD_OVER_T0,
    K_LOAD_OVER_S,
    K_LOAD_OVER_MAX_S,
    K_HEAT_OVER,
    K_HEAT_OVER_T0,
    K_HEAT_OVER_S,
    K_HEAT_OVER_MAX_S,
    K_LOAD_PREV1,
    K_LOAD_PREV2,
    K_T_JETTISON,
    K_NEV,
    K_JETT_PENDING,
    K_LAT0,
    K_LON0,
    K_BAD_VAR,
    K_APOGEE_ALT,
    K_MATCH_ALT,
    K_MATCH_SPEED,
    K_MATCH_VR,
) = range(34)
NK = 34
# K_MATCH_ALT, K_MATCH_SPEED, K_MATCH_VR: the located match point (altitude m, speed m/s,
# radial speed m/s, at which the flight-path angle is asin(VR/V)); 0 until there
# K_APOGEE_ALT: the highest altitude at a step's end while climbing inside the atmosphere (0
# until it climbs): how near the entry interface a skip arc comes back up
# K_BAD_VAR: with outcome OUT_NUMERICAL_ERROR, the index into x of the first state
# variable the failed step made non-finite (or, all finite but the radius or speed
# overflowing, the largest of position and velocity); the failed step is K_STEP + 1,
# x and K_T are the last finite state's

# each over-limit slot (K_LOAD_OVER, K_HEAT_OVER) is followed by its start time,
# total and longest duration; each limit's END event code is its START code + 1.

# outcomes (K_OUTCOME)
OUT_FLYING, OUT_LANDED, OUT_SKIPPED_OUT, OUT_GROUND_IMPACT, OUT_TIMEOUT, OUT_NUMERICAL_ERROR = (
    range(6)
)
OUTCOME_NAMES = ("flying", "landed", "skipped_out", "ground_impact", "timeout", "numerical_error")

# events written to the event buffer (code, t_s, value)
(
    EV_ENTRY_INTERFACE,
    EV_SKIP_OUT,
    EV_END_OF_ENTRY,
    EV_GROUND_IMPACT,
    EV_LOAD_LIMIT_START,
    EV_LOAD_LIMIT_END,
    EV_HEAT_LIMIT_START,
    EV_HEAT_LIMIT_END,
    EV_FIRST_DIP,
    EV_MATCH_POINT,
    EV_JETTISON,
    EV_TIMEOUT,
    EV_NUMERICAL_ERROR,
) = range(13)
EVENT_NAMES = (
    "entry_interface",
    "skip_out",
    "end_of_entry",
    "ground_impact",
    "load_limit_start",
    "load_limit_end",
    "heat_limit_start",
    "heat_limit_end",
    "first_dip",
    "match_point",
    "jettison",
    "timeout",
    "numerical_error",
)
# EV_NUMERICAL_ERROR's value: K_BAD_VAR (the index into x)
NEV_FIELDS = 3

# observables o (derived from state and attitude; what sim/state publishes)
(
    O_ALT,
    O_LAT,
    O_LON,
    O_SPEED,
    O_FPA,
    O_HEADING,
    O_LOAD,
    O_Q,
    O_TRAD,
    O_TS,
    O_QLOAD,
    O_RHO,
    O_QDYN,
    O_LIFT_RESID,
    O_VR,
) = range(15)
NO = 15
