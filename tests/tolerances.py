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
# A joint counts as "at its limit" in the settle test when within this, rad: the
# test must show the limit is actually reached (pressed), not merely respected.
AT_LIMIT_RAD = 1e-2
# Fingertip sites vs hand kinematics after the finger-to-hand transform: a few
# more float64 operations (quaternion of the base body) than in the finger frame.
HAND_FRAME_ATOL_M = 1e-9

# --- statics (exact quasi-static reference) ----------------------------------
# Sphere-phalanx gaps against MuJoCo's mj_geomDistance: both are closed-form
# float64 distances on ~0.1 m coordinates (measured 1e-16 m), so round-off only.
STATICS_GAP_ATOL_M = 1e-12
# Analytic gap gradients and Hessians against central differences of the gap
# and gradient with h = 1e-6 rad: truncation h^2 * |d3 gap| and round-off
# eps / h are both ~1e-10 (measured 1e-10 on entries of order 1).
STATICS_DERIVATIVE_ATOL = 1e-7
# Joint-torque balance of a solved pose relative to the largest tendon or
# spring torque: the SQP stops when its Newton step is below 1e-12 rad, so only
# the round-off floor remains (measured <= 3e-12).
STATICS_KKT_RTOL = 1e-9
# The same balance rebuilt independently from MuJoCo's kinematics, spring and
# actuator forces and contact Jacobians at the solved pose: round-off on both
# sides (measured ~1e-12).
STATICS_MUJOCO_BALANCE_RTOL = 1e-8
# Closed-form one-phalanx force and angle: the solver is exact to its step
# tolerance (1e-12 rad), so round-off only.
STATICS_CLOSED_FORM_RTOL = 1e-9
# Largest penetration of a solved pose into the sphere or palm, m: the
# linearised constraints hold exactly at the converged Newton step.
STATICS_PENETRATION_M = 1e-12
# A feasible perturbation of a solved pose may lower the potential only by
# round-off of potentials of order 0.1 J.
STATICS_ENERGY_SLACK_J = 1e-13

# --- field (method 3) --------------------------------------------------------
# The compiled exact-statics engine against handeval.statics.solve_points (forces relative to the largest
# force, poses in rad): the same SQP in another order of float64 operations, both converged to a 1e-12 rad
# step, so round-off only (measured 1.8e-13 relative on the 2,205 benchmark points).
STATICS_ENGINE_RTOL = 1e-9
# Closed form of a one-phalanx finger: the settled pose sits deeper than the
# rigid one by the stiff contact's penetration (~10 um at these forces), which
# moves the lever arm by ~1e-4 relative; 1e-3 leaves room for the settle tolerance.
FIELD_CLOSED_FORM_RTOL = 1e-3
# Direction of that force against the closed-form contact normal (unit vectors):
# the penetration tilts the normal by ~penetration / lever arm.
FIELD_DIRECTION_ATOL = 1e-3
# A free joint (spring against tendon, no contact) stops settling once its speed
# is below SettleSettings.velocity_tolerance (3e-3 rad/s); it is then within
# about speed * damping / stiffness (3e-3 * 0.01 / 0.1 = 3e-4 rad) of rest.
FIELD_FREE_ANGLE_ATOL_RAD = 6e-4
# Moment about the centre of a frictionless sphere, N*m: every contact force
# passes through the centre, so only round-off of (pos - c) x F remains
# (|pos - c| ~ 0.05 m, |F| ~ 10 N, eps ~ 1e-16 -> 1e-15; 1e-9 is far above it).
FIELD_MOMENT_ATOL_NM = 1e-9
# Mirror symmetry y -> -y of the planar finger, N: MuJoCo's collision of the
# mirrored geometry is not bit-symmetric; the settle tolerance (1e-3 rad/s over
# the window) bounds the pose difference, so forces agree to ~1e-4 N.
FIELD_MIRROR_ATOL_N = 1e-3
# Accuracy against handeval.statics (issue 3): median and 99th percentile of the
# relative force error over the points in contact.
FIELD_STATICS_MEDIAN_RTOL = 1e-3
FIELD_STATICS_P99_RTOL = 1e-2
# Point-levels the engine may flag (step-capped or penetrated after its reruns)
# in that test: snap-through events of the cylinder tip on the palm that even a
# 4x smaller step does not settle (SettleSettings.retries = 1); 2 % keeps the field usable.
FIELD_FLAGGED_FRACTION = 0.02
# Contact classification may differ at snap-through branch points, where the
# statics continuation and the dynamic settle can end on different equilibria
# (seen: 1 of 2350 point-levels, the fingertip slipping off the sphere at the
# last level in the statics but holding in MuJoCo). 0.1 % allows two such.
FIELD_BRANCH_FRACTION = 1e-3
# A finger that let go of its object and settled where the shared free closing
# settled takes the free closing's later levels (handeval.field.free_closing):
# both poses are settled to the speed tolerance, so they agree within the
# engine's REJOIN_TOLERANCE (1e-3 rad); the palm contact depth then differs by at
# most that angle times the finger's length (0.125 m): 1.3e-4 m, bounded by 2e-4 m.
FIELD_REJOIN_QPOS_ATOL_RAD = 1e-3
FIELD_REJOIN_DEPTH_ATOL_M = 2e-4
# A level whose state repeats skips to its last call (handeval.field.cycles): the
# state it restores is the one its cycle repeats within CYCLE_QPOS_TOL (1e-9 rad) and
# CYCLE_QVEL_TOL (1e-7 rad/s), so everything after differs by that mismatch carried
# on: measured on the bench hand, poses within 5e-9 rad and forces within 6e-10 of
# the largest; bounds 1e-7 rad and 1e-8.
FIELD_CYCLE_QPOS_ATOL_RAD = 1e-7
FIELD_CYCLE_FORCE_RTOL = 1e-8
# A converged level's force on the object against the tendons' total pull (n_fingers x actuator force): a
# finger's lever arms can multiply its pull a few times, never a hundredfold; the fingers locked inside each
# other or thrown through the object (tests/field/test_locked_fingers.py) pressed with 90 and 500 times it.
FIELD_TENDON_PULL_FACTOR = 5.0

# --- region (superposition, acquisition) -------------------------------------
# Acquisition region (owner: region). The region of a synthetic sink of radius
# R_c is the set of elements with a vertex inside the ball, so it overshoots the
# ball by an O(h) layer: measured +2.5% (2-D, h = R_c/40); 3-D +16.3% (h = R_c/10),
# +8.24% (R_c/20), +5.61% (R_c/30), +4.18% (R_c/40, the test's fine grid).
# The bound at fine resolution is 5%.
REGION_BALL_RTOL = 0.05
# The 3-D error is O(h): the Richardson limit 2 V(h/2) - V(h) removes it, measured
# +0.16% (R_c/10, R_c/20) and +0.12% (R_c/20, R_c/40); bound 1%.
REGION_BALL_RICHARDSON_RTOL = 0.01
# Halving the spacing changes the volume by at most this (the criterion).
REGION_CONVERGENCE_RTOL = 0.05
# Sector spread (max-min)/mean of the sink region with scattered points (the
# issue's bound; measured 0.6% with 5,000 Sobol points).
REGION_SECTOR_SPREAD = 0.02
# Rotating a grid input changes its triangulation (a rotated grid is no longer
# axis aligned, so Qhull splits the co-spherical cells differently) and the
# ray-exit ties: the grid artefact. Measured 0.2% on the test's sink (rotation
# and Qhull-vs-Kuhn meshes of the same grid); bound 2%.
REGION_ROTATION_GRID_RTOL = 0.02
# Rotating scattered points leaves the Delaunay mesh the same (no ties); only
# round-off in the volumes and the ray tests remains.
REGION_ROTATION_SCATTERED_RTOL = 1e-9
# Lean of the region of a uniform, slightly tilted force (slope 0.2) against the
# straight streamline's x = -0.2 (z - r), on the upper part of the column: the
# region is a staircase of elements around the exact oblique column, and the
# restart after every LOOKAHEAD crossings adds a lateral error of about half an
# element. Measured 0.98 (5 mm grid) and 0.97 (12,700 Sobol points); bound 15%. The
# paper's one-crossing rule gives no lean at all on the grid (-> 0).
REGION_DRIFT_RTOL = 0.15
# Basin of a synthetic stable seat (inward within R_c of the palm axis, outward beyond)
# under the stable goal, against the exact cylinder (disc band in 2-D), at h = R_c/8:
# the region is the elements whose paths end at the seat, a staircase around the
# cylinder's wall, an O(h) error. Measured -1.1% (3-D, R_c/8) and +4.2% (2-D, R_c/6); bound 10%.
STABLE_BASIN_RTOL = 0.10
# Superposition of a linear synthetic field (trilinear interpolation is exact
# for it) and of rotated copies (the same arithmetic on rotated inputs): only
# round-off of forces of order 1 N, N.
SUPERPOSE_EXACT_ATOL_N = 1e-9
# Full-hand field against superposition where no interpolation enters (hand
# points on the palm axis map to one finger node) and the fingers do not touch
# each other: measured 1e-16 relative (the engine steps each finger alike);
# 1e-9 still catches any coupling, which is of order 1 (55-107% where the
# fingers meet), relative.
SUPERPOSE_FULL_HAND_RTOL = 1e-9

# --- methods 1 and 2 ----------------------------------------------------------
# Method 2 brackets the pull-out force between the last force held and the
# first that released; with the default schedule (growth 1.5, 4 bisections) the
# bracket's width is 1.5**(1/16) - 1 = 2.6% of the force. Two pull-out forces
# differ only when they differ by more than twice that.
PULLOUT_BRACKET_RTOL = 1.5 ** (1 / 16) - 1
# Full hand vs superposition with far-apart fingers on coinciding nodes: the
# fingers interact only through finger-finger contact (the object is fixed).
# With the field engine of commit efcd924 (discrete, 10 ms) the whole-hand and
# one-finger models settle to slightly different equilibria: measured median
# 3e-4, 95th percentile 1.4e-3, max 3e-3 relative on the test's 16 points. It is
# not the settle residual (a 100x tighter velocity tolerance leaves it as it
# is); a 2 ms step lowers the max to 1.3e-3. (The engine before that commit:
# median 4e-8, 95th percentile 7e-5.) 1e-2 still separates this from a real
# interference error, which is of order 1.
SUPERPOSITION_P95_RTOL = 1e-2
# An untouched object in a fluid at rest with gravity off feels no force at all:
# its final position equals its start to round-off, m.
UNTOUCHED_DRIFT_M = 1e-12

# --- planar (Analysis I, coupled tendon) ---------------------------------------
# Eqs. (2)-(4) against hand-computed values: closed forms in float64, so
# round-off only (relative); cos(asin(.)) loses a few more digits, see the tests.
TRANSMISSION_RTOL = 1e-12
# Each joint's tension from its settled torque balance vs the coupled tension:
# the settle stops at joint speeds below 1e-4 rad/s, whose damping torque and
# the soft contacts' residual motion leave ~3e-5 (measured); bound 1e-3.
PLANAR_JOINT_TENSION_RTOL = 1e-3
# The free finger's settled angles vs k (q - q_ref) = r T: it creeps in at the
# speed tolerance (1e-4 rad/s x damping/stiffness 0.2 s = 2e-5 rad, measured
# 2e-5); bound 2e-4 rad.
PLANAR_FREE_FINGER_RAD = 2e-4
# Settled finger vs the exact statics at the same T: soft, stiff contacts
# (timeconst 2 ms) and the speed tolerance, measured 4e-5 rad and 1.3e-4 of
# the force; bounds 5e-4 rad and 2e-3.
PLANAR_STATICS_Q_RAD = 5e-4
PLANAR_STATICS_FORCE_RTOL = 2e-3
# How far past the travel limit (L_gap below x_gap) the locked tendon goes: its
# length limit is soft (timeconst 2 ms) and the clipped tension (20 F_act)
# presses on it; measured 28 um at F_act = 10 N; bound 0.1 mm.
PLANAR_TRAVEL_LIMIT_M = 1e-4
# Mirror images of the symmetric hand's field: the same simulations mirrored,
# which differ only in round-off and contact ordering; forces of ~1 N, N.
PLANAR_MIRROR_ATOL_N = 1e-6
# The region's two halves (x < 0, x > 0): the grid's triangles all have the
# same diagonal, so a half can gain or lose a triangle along the edge of the
# region; bound 20% of the area on the 20 mm test grid.
PLANAR_MIRROR_REGION_RTOL = 0.2

# --- study ---------------------------------------------------------------------

# --- report (HTML pages in a real browser) ---------------------------------------
# A figure "renders" when its screenshot (or a 3-D scene's part of it) shows at least
# this many distinct colours: a blank or failed plotly div is one flat colour (white,
# or white plus a border); a drawn scene has antialiased axes, grid and traces, hundreds.
BROWSER_MIN_COLOURS = 16
# ... and at least this fraction of its pixels not near-white (channel < 235): an empty
# 3-D scene still shows its shaded axis planes (about a quarter of the scene), so 2% is
# far below a drawn one and far above a blank one (0).
BROWSER_MIN_INK_FRACTION = 0.02

# --- optimize ------------------------------------------------------------------
# The toy objective (a smooth Gaussian peak over theta and s) is reached to within this fraction
# by 32 seeded TPE trials: a sampler's resolution at that budget, not physics.
OPTIMIZE_TOY_REL = 0.05
