//! The `MRISPH_PARAM_*` codes and their choices, generated from the parameter table in
//! `src/step/settings.rs` by `bash scripts/regenerate.sh`: do not edit by hand (a test fails when
//! this file and the table disagree).

use std::ffi::c_int;

/// Parameter: reference density rho0 in kg/m^3 (default 1000; accepted (0, inf)).
pub const MRISPH_PARAM_DENSITY: c_int = 0;

/// Parameter: kinematic viscosity nu in m^2/s (default 1e-6; accepted [0, inf)).
pub const MRISPH_PARAM_VISCOSITY: c_int = 1;

/// Parameter: body force per unit mass, x component, in m/s^2 (default 0; accepted (-inf, inf)).
pub const MRISPH_PARAM_GRAVITY_X: c_int = 2;

/// Parameter: body force per unit mass, y component, in m/s^2 (default 0; accepted (-inf, inf)).
pub const MRISPH_PARAM_GRAVITY_Y: c_int = 3;

/// Parameter: relative residual the PPE solve must reach (default 1e-8; accepted (0, 1)).
pub const MRISPH_PARAM_PPE_TOLERANCE: c_int = 4;

/// Parameter: iteration limit of the iterative PPE solvers (default 2000; a whole number in [1,
/// 1000000000]).
pub const MRISPH_PARAM_PPE_MAX_ITERATIONS: c_int = 5;

/// Parameter: coefficient A of the Fickian shifting term, D = A h |u| dt (0 turns the Fickian term
/// off; the close-pair separation is a parameter of its own) (default 2; accepted [0, inf)).
pub const MRISPH_PARAM_SHIFTING_COEFFICIENT: c_int = 6;

/// Parameter: smoothing ratio k = h / d (default 1.3; accepted [1, 2]).
pub const MRISPH_PARAM_SMOOTHING_RATIO: c_int = 7;

/// Parameter: coefficient A_own of a Fickian own-scale shifting term on (h_i + h_j)/2, added in the
/// hybrid mode where the main term runs on h_large; it keeps fine particles from clumping but also
/// pushes interface particles (the close-pair separation is the default remedy instead) (default 0;
/// accepted [0, inf)).
pub const MRISPH_PARAM_SHIFTING_OWN_SCALE: c_int = 8;

/// Parameter: smoothing length of the Fickian shifting term, an MRISPH_SMOOTHING_* code (default
/// MRISPH_SMOOTHING_MODE).
pub const MRISPH_PARAM_SHIFTING_SMOOTHING: c_int = 9;

/// Parameter: smoothing length of the PPE source, an MRISPH_SMOOTHING_* code (default
/// MRISPH_SMOOTHING_MODE).
pub const MRISPH_PARAM_SOURCE_SMOOTHING: c_int = 10;

/// Parameter: PPE source form, an MRISPH_SOURCE_* code (default MRISPH_SOURCE_HIGH_ORDER).
pub const MRISPH_PARAM_SOURCE_FORM: c_int = 11;

/// Parameter: PPE solver, an MRISPH_PPE_* code (default MRISPH_PPE_BICGSTAB_AMG).
pub const MRISPH_PARAM_PPE_SOLVER: c_int = 12;

/// Parameter: least-squares weight of the high-order operators, an MRISPH_WEIGHT_* code (default
/// MRISPH_WEIGHT_PAPER).
pub const MRISPH_PARAM_TAYLOR_WEIGHT: c_int = 13;

/// Parameter: largest accepted 1-norm condition number of a particle's scaled moment matrix before
/// its stencil falls back to a lower order (default 1e6; accepted [1, inf)).
pub const MRISPH_PARAM_MAX_CONDITION: c_int = 14;

/// Parameter: largest shift per step as a fraction of h_i (default 0.1; accepted (0, inf)).
pub const MRISPH_PARAM_SHIFTING_LIMIT: c_int = 15;

/// Parameter: largest CFL number dt |u*| / d a step may have before it is refused with
/// MRISPH_ERROR_TIME_STEP (default 1; accepted (0, inf)).
pub const MRISPH_PARAM_MAX_CFL: c_int = 16;

/// Parameter: largest fraction of particles on lower-order stencil fallbacks before a step is
/// refused with MRISPH_ERROR_DEFICIENT_STENCILS (1 never refuses) (default 0.1; accepted [0, 1]).
pub const MRISPH_PARAM_MAX_FALLBACK_FRACTION: c_int = 17;

/// Parameter: gamma of the close-pair separation on the particles' own scale, every MR mode (pairs
/// closer than beta (d_i + d_j)/2 pushed apart by gamma times the shortfall; 0 turns it off)
/// (default 0.5; accepted [0, 1]).
pub const MRISPH_PARAM_SEPARATION_COEFFICIENT: c_int = 18;

/// Parameter: beta of the close-pair separation (default 0.9; accepted [0, 1]).
pub const MRISPH_PARAM_SEPARATION_THRESHOLD: c_int = 19;

/// Parameter: epsilon of the scale-selective velocity filter in the hybrid mode, u <- u - epsilon
/// L(L u) / L_ii^2 after each correction, clipped to the velocity's range over the stencil (0 turns
/// it off; the variable and fixed modes have their own: MRISPH_PARAM_HYPERVISCOSITY_VARIABLE,
/// MRISPH_PARAM_HYPERVISCOSITY_FIXED) (default 0.01; accepted [0, 0.5]).
pub const MRISPH_PARAM_HYPERVISCOSITY: c_int = 20;

/// Parameter: anti-clumping weight R of the shifting concentration gradient (default 0.2; accepted
/// [0, inf)).
pub const MRISPH_PARAM_ANTI_CLUMPING_WEIGHT: c_int = 21;

/// Parameter: anti-clumping exponent n of the shifting concentration gradient (default 4; a whole
/// number in [1, 16]).
pub const MRISPH_PARAM_ANTI_CLUMPING_EXPONENT: c_int = 22;

/// Parameter: 1: the speed in D = A h |u| dt is the largest of the set (shifting stays active at
/// stagnation points); 0: each particle's own speed (default 0; 0 or 1).
pub const MRISPH_PARAM_SHIFTING_GLOBAL_SPEED: c_int = 23;

/// Parameter: order of the Taylor expansion that corrects the velocity carried by a shifted
/// particle: 1 u' = u + grad u . dr, 2 adding dr . H(u) . dr / 2 (the Hessian of the derivative
/// stencils), 0 not corrected (default 1; a whole number in [0, 2]).
pub const MRISPH_PARAM_SHIFTING_VELOCITY_CORRECTION: c_int = 24;

/// Parameter: free-surface detection (free-surface particles get p = 0 in the PPE), an
/// MRISPH_FREE_SURFACE_* code (default MRISPH_FREE_SURFACE_AUTO).
pub const MRISPH_PARAM_FREE_SURFACE: c_int = 25;

/// Parameter: the divergence of position below which a fluid particle is a free-surface candidate
/// (D in the fluid's interior, about D - 1 on a flat surface; a candidate is on the surface when
/// nothing lies one smoothing length out along its normal); the default is 1.75 for a 2-D solver
/// and 2.75 for a 3-D one, and a 2-D solver refuses values of 2 or more (default 1.75; accepted (0,
/// 3)).
pub const MRISPH_PARAM_FREE_SURFACE_THRESHOLD: c_int = 26;

/// Parameter: how far beyond the walls' bounding box, as a fraction of its size, a fluid particle
/// may go before a step is refused with MRISPH_ERROR_LEFT_DOMAIN (sets with walls) (default 0.5;
/// accepted [0, inf)).
pub const MRISPH_PARAM_DOMAIN_MARGIN: c_int = 27;

/// Parameter: with a free surface, a wall particle is wet when a fluid particle within its
/// extrapolation support lies at most this many of its spacings below it (against gravity); a dry
/// one (above the fluid) gets p = 0 and is left out of the fluid's operators (default 1; accepted
/// [0, 10]).
pub const MRISPH_PARAM_DRY_WALL_HEIGHT: c_int = 28;

/// Parameter: the wall gap: no fluid particle ends a step nearer a wall surface than this times its
/// spacing (its approach is limited, and one left nearer after shifting is put back at the gap; 0:
/// off) (default 0.25; accepted [0, 1)).
pub const MRISPH_PARAM_WALL_GAP: c_int = 29;

/// Parameter: 1: with a free surface, negative pressures from the PPE are set to 0 (the ambient
/// pressure) before the velocity correction; 0: kept (default 1; 0 or 1).
pub const MRISPH_PARAM_CLAMP_NEGATIVE_PRESSURE: c_int = 30;

/// Parameter: 1: wall particles enter the velocity's derivatives (PPE source, velocity filter,
/// shifting correction) with the fluid's tangential velocity; 0: with their own (the viscous term
/// always sees no-slip) (default 1; 0 or 1).
pub const MRISPH_PARAM_SLIP_WALLS: c_int = 31;

/// Parameter: fluid particles within this many smoothing lengths h_i of a free-surface particle
/// (and those particles), where the surface cuts the kernel support, use first-order derivative
/// stencils when their second-order Laplacian's negativity exceeds MRISPH_PARAM_SURFACE_NEGATIVITY;
/// 0: second order everywhere (default 2; accepted [0, 2]).
pub const MRISPH_PARAM_SURFACE_FIRST_ORDER_RADIUS: c_int = 32;

/// Parameter: near a free surface, a second-order stencil whose Laplacian weights have negative
/// parts summing to more than this times the net weight drops to first order (0: every row with a
/// negative weight) (default 0.5; accepted [0, 100]).
pub const MRISPH_PARAM_SURFACE_NEGATIVITY: c_int = 33;

/// Parameter: theta in the fixed and hybrid modes where free-surface detection is off: the PPE and
/// the pressure gradient are evaluated at r^n + theta dt u* with the source (rho0 / (theta dt)) div
/// u*, less the carried divergence (MRISPH_PARAM_PPE_CARRIED_DIVERGENCE) (1, default: the study's
/// predicted positions r*; below 1 the projection keeps the fraction 2 theta - 1 of its first-order
/// energy loss: with 0.6 a full-resolution hybrid run ends with half the pressure error of 1, but
/// one with 0.01 % longer steps ended t = 1 s with larger errors than 1; with 0.75 both beat 1 in
/// every figure, but the fixed mode, which has no velocity filter, ends with a larger interface
/// error); the step ends at r^n + dt u^{n+1} (default 1; accepted [0.5, 1]).
pub const MRISPH_PARAM_PPE_POSITION_FRACTION: c_int = 34;

/// Parameter: theta where free-surface detection is on (MRISPH_PARAM_FREE_SURFACE) and in the
/// variable mode; default 1, the study's: with 0.6 (the carried divergence removed) the standing
/// wave and the variable-mode Taylor-Green vortex gain accuracy, but the dam break blew up or was
/// refused in every layout (with 0.75: in the uniform and MR fixed layouts) (default 1; accepted
/// [0.5, 1]).
pub const MRISPH_PARAM_PPE_POSITION_FRACTION_OTHER: c_int = 35;

/// Parameter: epsilon of the velocity filter (MRISPH_PARAM_HYPERVISCOSITY) in the variable mode:
/// its pair-mean source amplifies particle-scale modes at resolution interfaces faster than 0.01
/// damps them (with 0.01 the still tank's velocity grew 0.9 % per step; 0.03 also keeps the
/// full-resolution Taylor-Green interface error at the hybrid mode's); 0.01 is the study's
/// comparison with the hybrid mode (default 0.03; accepted [0, 0.5]).
pub const MRISPH_PARAM_HYPERVISCOSITY_VARIABLE: c_int = 36;

/// Parameter: epsilon of the velocity filter (MRISPH_PARAM_HYPERVISCOSITY) in the fixed mode, whose
/// projection on h_large does not amplify on a periodic lattice (0: no filter); 0.005 carries the
/// multi-resolution dam break to T = 8 (front 5.6 % from the uniform run's) with the
/// multi-resolution channel's steady error at 5.4e-3 (3.8e-4 without), but the standing wave still
/// loses its period; 0.05 keeps it oscillating (period 2.3 % long) but raises the channel's error
/// to 4.5e-2 (default 0; accepted [0, 0.5]).
pub const MRISPH_PARAM_HYPERVISCOSITY_FIXED: c_int = 37;

/// Parameter: body force per unit mass, z component, in m/s^2 (3-D sets only: a 2-D solver refuses
/// a non-zero value) (default 0; accepted (-inf, inf)).
pub const MRISPH_PARAM_GRAVITY_Z: c_int = 38;

/// Parameter: solves that share one multigrid hierarchy of the AMG PPE solver (1: rebuilt for every
/// solve); the hierarchy preconditions only, so each solve still reaches the PPE tolerance on its
/// own matrix; it is rebuilt early when the boundary rows change, when a solve with it fails, and
/// after a checkpoint is written (so a run restarted from the checkpoint repeats the uninterrupted
/// one bitwise) (default 4; a whole number in [1, 1000]).
pub const MRISPH_PARAM_PPE_MULTIGRID_REUSE: c_int = 39;

/// Parameter: 1: where theta (MRISPH_PARAM_PPE_POSITION_FRACTION, ..._OTHER) is below 1, the PPE
/// source subtracts (rho0 / dt) (1/theta - 1) div u^n at r^n (high-order, on the source rule), so
/// that a divergence carried from earlier steps is removed as with theta = 1 while the 1/theta
/// scaling still serves the step's own growth (one more fit per step); 0: the plain (rho0 / (theta
/// dt)) div u*, which multiplies a carried divergence by 1 - 1/theta per step; no effect at theta =
/// 1 (default 1; 0 or 1).
pub const MRISPH_PARAM_PPE_CARRIED_DIVERGENCE: c_int = 40;

/// Parameter: degree of the polynomial in time through the last pressures whose value at the new
/// time is the PPE solve's initial guess: 0 the last pressure p^n, 1 the line through p^(n-1) and
/// p^n, 2 the parabola through p^(n-2), p^(n-1), p^n (fewer iterations; the solve still reaches the
/// PPE tolerance on its own matrix, and the last pressure is taken instead where it leaves the
/// smaller starting residual); lower while fewer pressures are held: after the pressure, positions
/// or mode are set and after a checkpoint is written (so a run restarted from the checkpoint
/// repeats the uninterrupted one bitwise); not used by the direct solver (default 2; a whole number
/// in [0, 2]).
pub const MRISPH_PARAM_PPE_WARM_START_ORDER: c_int = 41;

/// Smoothing-length choice: as the MR mode's table says.
pub const MRISPH_SMOOTHING_MODE: c_int = 0;

/// Smoothing-length choice: h_large for every pair.
pub const MRISPH_SMOOTHING_LARGE: c_int = 1;

/// Smoothing-length choice: the pair mean (h_i + h_j) / 2.
pub const MRISPH_SMOOTHING_PAIR_MEAN: c_int = 2;

/// PPE source: the high-order divergence of the predicted velocity (HS source).
pub const MRISPH_SOURCE_HIGH_ORDER: c_int = 0;

/// PPE source: the classical kernel-gradient density rate (zeroth order; for comparison).
pub const MRISPH_SOURCE_KERNEL_GRADIENT: c_int = 1;

/// PPE solver: BiCGSTAB with a Jacobi preconditioner, warm-started.
pub const MRISPH_PPE_BICGSTAB_JACOBI: c_int = 0;

/// PPE solver: sparse LU (direct; small sets only).
pub const MRISPH_PPE_SPARSE_LU: c_int = 1;

/// PPE solver: BiCGSTAB preconditioned by a smoothed-aggregation algebraic multigrid V-cycle,
/// warm-started (the default).
pub const MRISPH_PPE_BICGSTAB_AMG: c_int = 2;

/// Least-squares weight V_j |dW/dr| of the source paper (default).
pub const MRISPH_WEIGHT_PAPER: c_int = 0;

/// Least-squares weight V_j |dW/dr| / r (Bonet-Lok-like, about 15 % more accurate).
pub const MRISPH_WEIGHT_OVER_R: c_int = 1;

/// Free surface: detected when the domain has an axis that is not periodic (default).
pub const MRISPH_FREE_SURFACE_AUTO: c_int = 0;

/// Free surface: always detected.
pub const MRISPH_FREE_SURFACE_ON: c_int = 1;

/// Free surface: never detected (a closed or periodic domain).
pub const MRISPH_FREE_SURFACE_OFF: c_int = 2;
