"""Every numerical tolerance the tests use, in one place, each with its reason.

Sections belong to the pipeline layers. Add a constant to your layer's section
with a comment that says why the value is what it is.
"""

# --- design and model -------------------------------------------------------
# Kinematics computed by MuJoCo (float64 forward kinematics) against hand
# formulas: only round-off separates them.
KINEMATICS_ATOL_M = 1e-12
# qfrc_actuator against r_j * T, and spring torque against -k (q - q_ref):
# both are exact products in MuJoCo, so round-off only (relative).
TORQUE_RTOL = 1e-12
# The settled pose must respect joint limits within this, rad (issue 2).
LIMIT_VIOLATION_RAD = 1e-3

# --- statics (exact quasi-static reference) ----------------------------------

# --- field (method 3) --------------------------------------------------------

# --- region (superposition, acquisition) -------------------------------------
# Superposition of a linear synthetic field (trilinear interpolation is exact
# for it) and of rotated copies (the same arithmetic on rotated inputs): only
# round-off of forces of order 1 N, N.
SUPERPOSE_EXACT_ATOL_N = 1e-9

# --- methods 1 and 2 ----------------------------------------------------------

# --- planar (Analysis I, coupled tendon) ---------------------------------------
# Eqs. (2)-(4) against hand-computed values: closed forms in float64, so
# round-off only (relative); cos(asin(.)) loses a few more digits, see the tests.
TRANSMISSION_RTOL = 1e-12

# --- study ---------------------------------------------------------------------
