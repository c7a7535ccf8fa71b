"""Vehicle, environment and threat parameters, each with its source.

Values are in SI units (m, s, kg, N, rad) unless the name says otherwise.
Source tags: "paper" = shared/paper/ucav-formation-hp-pseudospectral.md,
"ref" = shared/reference/ucav_model.md (section given), "chosen by us" = a
choice the paper leaves open, reason in the comment.  The scenario schema
(`models.ucav.scenario`) uses these as defaults, so a scenario file can
override any of them.
"""

import math

DEG = math.pi / 180.0

# --- physical constants -----------------------------------------------------
G0 = 9.80665  # m/s^2, standard gravity (ISO 80000-3; ref §6 rounds to 9.81)

# --- airframe: paper Table 2 unless noted ----------------------------------------
WING_AREA_M2 = 49.24  # paper Table 2 ("characteristic area"); = Bryson F-4, 530 ft^2 (ref §3.1)
MASS_MIN_KG = 13760.0  # paper Table 2 "UCAV mass"; it is the empty-mass floor (ref §1.5, §7 item 6)
# Paper Table 2 prints 6.377e-6 without unit; 1/(9.8*1600 s) = 6.3776e-5 kg/(N s)
# (Bryson Isp = 1600 s) -> exponent typo (ref §3.5).
FUEL_COEFF_KG_PER_N_S = 6.377e-5
FUEL_COEFF_PAPER_KG_PER_N_S = 6.377e-6  # paper Table 2 as printed (option)
WEAPON_MASS_KG = 300.0  # paper Table 2
WEAPON_SPEED_M_S = 360.0  # paper Table 2
THRUST_SCALE = 1.0  # k_T, Bryson thrust as is; 1.45 ~ real F-4E (ref §3.5-3.6), chosen by us
# Sideslip: "coordinated" (default) holds beta = beta_dot = 0, the turn is flown by bank alone, as
# a fixed-wing aircraft's turn coordinator (rudder, yaw damper) flies it; "free" keeps the paper's
# beta state and beta_dot control with the side force below.  Chosen by us on physical grounds: with
# beta free the optimiser turns by skidding (up to 5 deg of sideslip, 0.83 g sideways in offline
# case 1), which a pilot or an autopilot avoids; the side force and sideslip drag that would price
# it are not in Bryson's F-4 data (C_Y_beta below is a stability derivative, no drag due to sideslip).
SIDESLIP_MODEL = "coordinated"
SIDE_FORCE_SLOPE_PER_RAD = -0.688  # C_Y_beta, F-4 after Heffley & Jewell 1972 (ref §3.3)
# Sideslip drag C_D_beta = eta_Y |C_Y_beta| beta^2: the side force pays induced drag the way the
# lift does (C_Di = eta C_L_alpha alpha^2) with Bryson's subsonic eta = 0.54.  Chosen by us: ref
# §3.3 calls a sideslip drag "not needed", but without it the side force is drag-free and our
# first solves flew long knife-edge arcs (mu = -60 deg, side force carrying the weight).
SIDESLIP_DRAG_FACTOR = 0.54

# --- flight envelope, eq (6) and Table 2 ---------------------------------------
SPEED_MIN_M_S = 82.0  # paper Table 2
SPEED_MAX_M_S = 590.0  # paper Table 2
ALTITUDE_MAX_M = 12000.0  # paper Table 2 h_max
SAFE_ALTITUDE_M = 200.0  # H_safe, chosen by us: must be <= 300 m (leader end, Table 3) (ref §3.4)
GAMMA_MAX_RAD = 89.0 * DEG  # paper Table 2, |gamma| <= 89 deg
PSI_MAX_RAD = 360.0 * DEG  # paper Table 2 says 180 deg; widened to avoid wrap at +-180 (ref §6)
ALPHA_MIN_RAD = -10.0 * DEG  # paper Table 2
ALPHA_MAX_RAD = 30.0 * DEG  # paper Table 2
BETA_MAX_RAD = 20.0 * DEG  # paper Table 2
MU_MAX_RAD = 60.0 * DEG  # paper Table 2
ALPHA_RATE_MAX_RAD_S = 30.0 * DEG  # paper Table 2
BETA_RATE_MAX_RAD_S = 10.0 * DEG  # paper Table 2
MU_RATE_MAX_RAD_S = 30.0 * DEG  # paper Table 2
LOAD_FACTOR_MAX = 6.8  # paper Table 2 ("6.8 g", a dimensionless load factor) (ref §1.5)
LOAD_FACTOR_MIN = -3.0  # chosen by us, F-4-like negative limit (ref §1.5 "optional realism")
# |n_y| = |Y - T cos(alpha) sin(beta)| / (m g): not in the paper or ref, chosen by us.  Without it
# the optimiser skid-turns at beta = -20 deg: C_Y_beta = -0.688 /rad then gives ~5.7 g of side
# force at 400 m/s (found in our first solves), with no drag or structural penalty.
LATERAL_LOAD_FACTOR_MAX = 1.0
PITCH_RATE_MAX_RAD_S = 20.0 * DEG  # Q_max, chosen by us (ref §3.4)
ROLL_RATE_MAX_RAD_S = 30.0 * DEG  # P_max, chosen by us = paper's mu_dot bound (ref §3.4)
DYNAMIC_PRESSURE_MAX_PA = 90.0e3  # q_max, chosen by us ~ F-4 750 KCAS placard (ref §3.4)
MACH_MAX = 1.8  # validity of the aero/thrust fits (ref §3.3, §3.5), chosen by us

# --- formation (eq 8) ---------------------------------------------------------------
SAFE_DISTANCE_M = 700.0  # R_safe, paper Table 3
COLLISION_WIDTH_M = 50.0  # w_zeta of the smooth collision indicator, chosen by us (ref §5)

# --- threats (eqs 10-11), ref §2.2-2.5, all chosen by us ------------------------
ZONE_MARGIN_M = 100.0  # Delta R added to every hemisphere (ref §2.4)
RADAR_EXPONENT_C1 = 2.0  # Kabamba-type exponent c1 (P = 0.14 on the hemisphere) (ref §2.2)
SAM_P_MAX = 0.9  # ref §2.3
SAM_WIDTH_M = 500.0  # w_K (ref §2.3)
SAM_SPEED_M_S = 600.0  # v_K (ref §2.3)
# type -> (kind, hemisphere radius R_zone [m], radar R50 [m] or None); ref §2.5 table
THREAT_TYPES = {
    "Radar-A": ("radar", 5000.0, 4000.0),
    "Radar-B": ("radar", 4000.0, 3200.0),
    "SAM-A": ("sam", 3000.0, None),
    "SAM-B": ("sam", 2000.0, None),
}

# --- weapon release (ref §4), chosen by us: Hellfire-class semi-active laser missile ---
RELEASE_RANGE_MIN_M = 1000.0
RELEASE_RANGE_MAX_M = 8000.0
RELEASE_CONE_RAD = 30.0 * DEG  # eta_max, off-boresight launch cone

# --- objective (eq 12), ref §5 -------------------------------------------------------
WEIGHT = 0.25  # omega_1..omega_4, paper §5.1
OBJECTIVE_TIME_SCALE_S = 100.0  # T_ref, chosen by us (ref §5): makes every term O(0.1-1)
# weight of int sum (u_rate/u_rate_max)^2 dt, chosen by us (not in the paper): without it the
# rate controls chatter at their bounds (the problem is singular in them) and the collocation
# polynomials overshoot the bounds between nodes; 0.01 changes J by < 1 %.
CONTROL_SMOOTHING = 0.1
