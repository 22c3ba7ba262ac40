//! C ABI for the ISPH solver.

use std::ffi::{c_char, c_int, c_void, CString};
use std::sync::atomic::{AtomicU64, Ordering};

use super::handles::{self, Kind};
use super::operators::mr_mode;
use super::particles::{particles_ref, resolve_threads, thread_pool};
use super::{expect_len, guard, input_slice, output_slice, write_out, Failure};
use crate::mr::SmoothingRule;
use crate::operators::TaylorWeight;
use crate::ppe::PpeSolverKind;
use crate::solver::{Solver, SolverSettings, SourceForm};

/// Parameter: reference density rho0 in kg/m^3 (default 1000; > 0).
pub const MRISPH_PARAM_DENSITY: c_int = 0;
/// Parameter: kinematic viscosity nu in m^2/s (default 1e-6; >= 0).
pub const MRISPH_PARAM_VISCOSITY: c_int = 1;
/// Parameter: body force per unit mass, x component, m/s^2 (default 0).
pub const MRISPH_PARAM_GRAVITY_X: c_int = 2;
/// Parameter: body force per unit mass, y component, m/s^2 (default 0).
pub const MRISPH_PARAM_GRAVITY_Y: c_int = 3;
/// Parameter: relative residual the PPE solve must reach (default 1e-8; in (0, 1)).
pub const MRISPH_PARAM_PPE_TOLERANCE: c_int = 4;
/// Parameter: iteration limit of the iterative PPE solver (default 2000; a whole number >= 1).
pub const MRISPH_PARAM_PPE_MAX_ITERATIONS: c_int = 5;
/// Parameter: shifting coefficient A in D = A h |u| dt (default 2; >= 0, 0 disables shifting).
pub const MRISPH_PARAM_SHIFTING_COEFFICIENT: c_int = 6;
/// Parameter: smoothing ratio k = h / d (default 1.3; in [1, 2]).
pub const MRISPH_PARAM_SMOOTHING_RATIO: c_int = 7;
/// Parameter: coefficient A_own of a Fickian own-scale shifting term on (h_i + h_j)/2, added in
/// the hybrid mode where the main term runs on h_large (default 0; >= 0). It keeps fine
/// particles from clumping but also pushes interface particles (the pair mean breaks the
/// partition of unity there); the close-pair separation is the default remedy instead.
pub const MRISPH_PARAM_SHIFTING_OWN_SCALE: c_int = 8;
/// Parameter: smoothing length of particle shifting, an `MRISPH_SMOOTHING_*` code (default
/// `MRISPH_SMOOTHING_MODE`: the MR mode's table).
pub const MRISPH_PARAM_SHIFTING_SMOOTHING: c_int = 9;
/// Parameter: smoothing length of the PPE source, an `MRISPH_SMOOTHING_*` code (default
/// `MRISPH_SMOOTHING_MODE`).
pub const MRISPH_PARAM_SOURCE_SMOOTHING: c_int = 10;
/// Parameter: PPE source form, `MRISPH_SOURCE_HIGH_ORDER` (default) or
/// `MRISPH_SOURCE_KERNEL_GRADIENT`.
pub const MRISPH_PARAM_SOURCE_FORM: c_int = 11;
/// Parameter: PPE solver, `MRISPH_PPE_BICGSTAB_AMG` (default), `MRISPH_PPE_BICGSTAB_JACOBI` or
/// `MRISPH_PPE_SPARSE_LU`.
pub const MRISPH_PARAM_PPE_SOLVER: c_int = 12;
/// Parameter: least-squares weight, `MRISPH_WEIGHT_PAPER` (default) or `MRISPH_WEIGHT_OVER_R`.
pub const MRISPH_PARAM_TAYLOR_WEIGHT: c_int = 13;
/// Parameter: largest accepted moment-matrix condition number before a stencil falls back to a
/// lower order (default 1e6; >= 1).
pub const MRISPH_PARAM_MAX_CONDITION: c_int = 14;
/// Parameter: largest shift per step as a fraction of h_i (default 0.1; > 0).
pub const MRISPH_PARAM_SHIFTING_LIMIT: c_int = 15;

/// Parameter: largest CFL number dt |u*| / d a step may have before it is refused with
/// `MRISPH_ERROR_TIME_STEP` (default 1; > 0).
pub const MRISPH_PARAM_MAX_CFL: c_int = 16;
/// Parameter: largest fraction of particles on lower-order stencil fallbacks before a step is
/// refused with `MRISPH_ERROR_DEFICIENT_STENCILS` (default 0.1; in [0, 1], 1 never refuses).
pub const MRISPH_PARAM_MAX_FALLBACK_FRACTION: c_int = 17;

/// Parameter: gamma of the hybrid mode's close-pair separation on the particles' own scale
/// (pairs closer than beta (d_i + d_j)/2 pushed apart by gamma times the shortfall; default 0.5;
/// in [0, 1]; 0 together with `MRISPH_PARAM_SHIFTING_OWN_SCALE` 0 gives the paper's form).
pub const MRISPH_PARAM_SEPARATION_COEFFICIENT: c_int = 18;
/// Parameter: beta of the close-pair separation (default 0.9; in [0, 1]).
pub const MRISPH_PARAM_SEPARATION_THRESHOLD: c_int = 19;

/// Parameter: epsilon of the scale-selective velocity filter of the pair-mean modes (variable,
/// hybrid), u <- u - epsilon L(L u) / L_ii^2 after each correction (default 0.01; in [0, 0.5];
/// 0 switches it off). It outweighs a slight amplification of particle-scale modes by the
/// pair-mean projection, which otherwise makes long runs blow up.
pub const MRISPH_PARAM_HYPERVISCOSITY: c_int = 20;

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
/// PPE solver: sparse LU (direct).
pub const MRISPH_PPE_SPARSE_LU: c_int = 1;
/// PPE solver: BiCGSTAB preconditioned by a smoothed-aggregation algebraic multigrid V-cycle,
/// warm-started (the default).
pub const MRISPH_PPE_BICGSTAB_AMG: c_int = 2;

/// Field: positions, 2 values per particle (x, y).
pub const MRISPH_FIELD_POSITION: c_int = 0;
/// Field: velocity, 2 values per particle (u, v).
pub const MRISPH_FIELD_VELOCITY: c_int = 1;
/// Field: pressure, 1 value per particle (zero volume-weighted mean after a step).
pub const MRISPH_FIELD_PRESSURE: c_int = 2;
/// Field: density by kernel summation, 1 value per particle (computed, on the solver's threads,
/// when first read after a step).
pub const MRISPH_FIELD_DENSITY: c_int = 3;
/// Field: spacing d, 1 value per particle (read only).
pub const MRISPH_FIELD_SPACING: c_int = 4;
/// Field: smoothing length h = k d, 1 value per particle (read only).
pub const MRISPH_FIELD_SMOOTHING_LENGTH: c_int = 5;

/// Log level: a step failed (the message says why).
pub const MRISPH_LOG_ERROR: c_int = 0;
/// Log level: something worth attention (stencil fallbacks).
pub const MRISPH_LOG_WARNING: c_int = 1;
/// Log level: a line per step (time, PPE iterations and residual).
pub const MRISPH_LOG_INFO: c_int = 2;

/// A host's log function: receives a level (`MRISPH_LOG_*`), a NUL-terminated message valid
/// only during the call, and the user data given with it. Called on the thread that called into
/// mrisph, never concurrently for one solver.
pub type MrisphLogCallback =
    Option<unsafe extern "C" fn(level: c_int, message: *const c_char, user_data: *mut c_void)>;

/// An opaque ISPH solver: its own copy of the particles, their fields, the settings, the
/// statistics and a thread pool of its own.
pub struct MrisphSolver {
    solver: Solver,
    pub(super) pool: rayon::ThreadPool,
    threads: usize,
    /// Output seconds added by functions that only read the solver (f64 bits).
    output_seconds: AtomicU64,
    log: MrisphLogCallback,
    log_user_data: *mut c_void,
    log_level: c_int,
}

impl MrisphSolver {
    /// The solver.
    pub(crate) fn solver(&self) -> &Solver {
        &self.solver
    }

    /// Adds output time through a shared reference (output functions take a const handle).
    pub(crate) fn add_output_time(&self, seconds: f64) {
        let _ = self
            .output_seconds
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |bits| {
                Some((f64::from_bits(bits) + seconds).to_bits())
            });
    }

    fn log(&self, level: c_int, message: impl FnOnce() -> String) {
        if let Some(callback) = self.log {
            if level <= self.log_level {
                let text = CString::new(message().replace('\0', " ")).unwrap_or_default();
                // SAFETY: the host registered this function for these arguments.
                unsafe { callback(level, text.as_ptr(), self.log_user_data) };
            }
        }
    }
}

/// Statistics of a solver (`mrisph_solver_get_stats`). Times are accumulated wall-clock seconds.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MrisphStats {
    /// Successful steps.
    pub steps: u64,
    /// Steps that failed and were rolled back.
    pub failed_steps: u64,
    /// Prediction phase (viscous term, gravity, predicted positions).
    pub time_prediction: f64,
    /// Correction phase, PPE build (neighbour lists, stencils, source, matrix).
    pub time_ppe_build: f64,
    /// Correction phase, PPE solve.
    pub time_ppe_solve: f64,
    /// Correction phase, pressure gradient and velocity/position update.
    pub time_pressure_gradient: f64,
    /// Correction phase in total (the three above).
    pub time_correction: f64,
    /// Particle shifting and velocity correction (the density is computed when read).
    pub time_shifting: f64,
    /// Output written through the library.
    pub time_output: f64,
    /// PPE iterations of the last step.
    pub last_ppe_iterations: u64,
    /// Final relative PPE residual of the last step.
    pub last_ppe_residual: f64,
    /// PPE iterations over all successful steps.
    pub total_ppe_iterations: u64,
    /// Largest final relative PPE residual over all successful steps.
    pub max_ppe_residual: f64,
    /// Off-diagonal non-zeros of the last PPE matrix.
    pub last_ppe_nonzeros: u64,
    /// Particles on a lower-order stencil fallback in the last step.
    pub last_fallbacks: u64,
    /// Stencil fallbacks summed over all successful steps.
    pub total_fallbacks: u64,
}

/// # Safety
/// `s` must be NULL or a live solver handle.
pub(crate) unsafe fn solver_ref<'a>(s: *const MrisphSolver) -> Result<&'a MrisphSolver, Failure> {
    // SAFETY: the registry admits only live handles; one thread at a time by contract.
    unsafe { handles::get(Kind::Solver, s) }
}

/// # Safety
/// `s` must be NULL or a live, unaliased solver handle.
unsafe fn solver_mut<'a>(s: *mut MrisphSolver) -> Result<&'a mut MrisphSolver, Failure> {
    // SAFETY: the registry admits only live handles; one thread at a time by contract.
    unsafe { handles::get_mut(Kind::Solver, s) }
}

/// Creates a solver over a copy of the particle set `p` (positions, spacings, periodic box,
/// operator settings and thread count are copied; later changes to `p` do not affect it). The
/// flow starts at rest with zero pressure, density rho0, time 0, hybrid MR mode and default
/// parameters. `*out` is set to NULL first. Errors: NULL pointers, an empty set.
///
/// # Safety
/// `p` must be NULL or a live particle handle; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_create(
    p: *const super::MrisphParticles,
    out: *mut *mut MrisphSolver,
) -> c_int {
    guard("mrisph_solver_create", || {
        // SAFETY: by contract.
        unsafe { write_out(out, std::ptr::null_mut(), "out")? };
        // SAFETY: by contract.
        let particles = unsafe { particles_ref(p)? };
        let mut solver = Solver::new(&particles.set)?;
        let settings = SolverSettings {
            operators: particles.settings,
            ..*solver.settings()
        };
        solver.set_settings(settings)?;
        let handle = Box::new(MrisphSolver {
            solver,
            pool: thread_pool(particles.threads)?,
            threads: particles.threads,
            output_seconds: AtomicU64::new(0),
            log: None,
            log_user_data: std::ptr::null_mut(),
            log_level: MRISPH_LOG_WARNING,
        });
        // SAFETY: checked non-null above.
        unsafe { *out = handles::publish(Kind::Solver, handle) };
        Ok(())
    })
}

/// Destroys a solver. NULL, a pointer that is not a live solver, and a second destroy of the
/// same handle are no-ops.
///
/// # Safety
/// `s` must be NULL or a live solver handle, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_destroy(s: *mut MrisphSolver) {
    // SAFETY: one thread at a time by contract; the registry ignores anything not live.
    unsafe { handles::destroy(Kind::Solver, s) };
}

/// Sets the MR mode (`MRISPH_MR_FIXED`, `MRISPH_MR_VARIABLE` or `MRISPH_MR_HYBRID`).
///
/// # Safety
/// `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_mr_mode(s: *mut MrisphSolver, mr_mode: c_int) -> c_int {
    guard("mrisph_solver_set_mr_mode", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        h.solver.set_mode(self::mr_mode(mr_mode)?);
        Ok(())
    })
}

/// Sets the number of worker threads of this solver (default: the particle set's; 0 means every
/// core the process may use). Results are bitwise identical whatever the count.
///
/// # Safety
/// `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_threads(s: *mut MrisphSolver, threads: usize) -> c_int {
    guard("mrisph_solver_set_threads", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        let n = resolve_threads(threads)?;
        if n != h.threads {
            h.pool = thread_pool(n)?;
            h.threads = n;
        }
        Ok(())
    })
}

fn whole_code(value: f64, what: &str) -> Result<c_int, Failure> {
    if value.fract() == 0.0 && value.abs() < 1e6 {
        Ok(value as c_int)
    } else {
        Err(Failure::invalid(format!(
            "{what} code {value} is not a whole number"
        )))
    }
}

fn smoothing_choice(value: f64) -> Result<Option<SmoothingRule>, Failure> {
    match whole_code(value, "smoothing")? {
        MRISPH_SMOOTHING_MODE => Ok(None),
        MRISPH_SMOOTHING_LARGE => Ok(Some(SmoothingRule::Large)),
        MRISPH_SMOOTHING_PAIR_MEAN => Ok(Some(SmoothingRule::PairMean)),
        other => Err(Failure::invalid(format!(
            "unknown smoothing choice {other} (expected MRISPH_SMOOTHING_MODE 0, \
             MRISPH_SMOOTHING_LARGE 1 or MRISPH_SMOOTHING_PAIR_MEAN 2)"
        ))),
    }
}

fn smoothing_code(rule: Option<SmoothingRule>) -> f64 {
    f64::from(match rule {
        None => MRISPH_SMOOTHING_MODE,
        Some(SmoothingRule::Large) => MRISPH_SMOOTHING_LARGE,
        Some(SmoothingRule::PairMean) => MRISPH_SMOOTHING_PAIR_MEAN,
    })
}

/// Sets one `MRISPH_PARAM_*` parameter. Enumerated parameters take their `int` code as a whole
/// double. An unknown parameter or a value outside its documented range gives
/// `MRISPH_ERROR_INVALID_ARGUMENT` and changes nothing.
///
/// # Safety
/// `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_parameter(
    s: *mut MrisphSolver,
    parameter: c_int,
    value: f64,
) -> c_int {
    guard("mrisph_solver_set_parameter", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        let mut st = *h.solver.settings();
        if value.is_nan() {
            return Err(Failure::invalid(format!(
                "parameter {parameter}: value is NaN"
            )));
        }
        match parameter {
            MRISPH_PARAM_DENSITY => st.density = value,
            MRISPH_PARAM_VISCOSITY => st.viscosity = value,
            MRISPH_PARAM_GRAVITY_X => st.gravity[0] = value,
            MRISPH_PARAM_GRAVITY_Y => st.gravity[1] = value,
            MRISPH_PARAM_PPE_TOLERANCE => st.ppe_tolerance = value,
            MRISPH_PARAM_PPE_MAX_ITERATIONS => {
                if !(value.fract() == 0.0 && (1.0..=1e9).contains(&value)) {
                    return Err(Failure::invalid(format!(
                        "PPE iteration limit {value} must be a whole number in [1, 1e9]"
                    )));
                }
                st.ppe_max_iterations = value as usize;
            }
            MRISPH_PARAM_SHIFTING_COEFFICIENT => st.shifting.coefficient = value,
            MRISPH_PARAM_SMOOTHING_RATIO => st.operators.smoothing_ratio = value,
            MRISPH_PARAM_SHIFTING_OWN_SCALE => st.shifting.own_scale_coefficient = value,
            MRISPH_PARAM_SHIFTING_SMOOTHING => st.shifting.rule = smoothing_choice(value)?,
            MRISPH_PARAM_SOURCE_SMOOTHING => st.source_rule = smoothing_choice(value)?,
            MRISPH_PARAM_SOURCE_FORM => {
                st.source_form = match whole_code(value, "source form")? {
                    MRISPH_SOURCE_HIGH_ORDER => SourceForm::HighOrder,
                    MRISPH_SOURCE_KERNEL_GRADIENT => SourceForm::KernelGradient,
                    other => return Err(Failure::invalid(format!("unknown source form {other}"))),
                }
            }
            MRISPH_PARAM_PPE_SOLVER => {
                st.ppe_solver = match whole_code(value, "PPE solver")? {
                    MRISPH_PPE_BICGSTAB_JACOBI => PpeSolverKind::BiCgStabJacobi,
                    MRISPH_PPE_SPARSE_LU => PpeSolverKind::SparseLu,
                    MRISPH_PPE_BICGSTAB_AMG => PpeSolverKind::BiCgStabAmg,
                    other => return Err(Failure::invalid(format!("unknown PPE solver {other}"))),
                }
            }
            MRISPH_PARAM_TAYLOR_WEIGHT => {
                st.operators.weight = match whole_code(value, "weight")? {
                    super::MRISPH_WEIGHT_PAPER => TaylorWeight::Paper,
                    super::MRISPH_WEIGHT_OVER_R => TaylorWeight::OverR,
                    other => return Err(Failure::invalid(format!("unknown weight {other}"))),
                }
            }
            MRISPH_PARAM_MAX_CONDITION => st.operators.max_condition = value,
            MRISPH_PARAM_SHIFTING_LIMIT => st.shifting.max_fraction = value,
            MRISPH_PARAM_MAX_CFL => st.max_cfl = value,
            MRISPH_PARAM_MAX_FALLBACK_FRACTION => st.max_fallback_fraction = value,
            MRISPH_PARAM_SEPARATION_COEFFICIENT => st.shifting.separation_coefficient = value,
            MRISPH_PARAM_SEPARATION_THRESHOLD => st.shifting.separation_threshold = value,
            MRISPH_PARAM_HYPERVISCOSITY => st.hyperviscosity = value,
            other => {
                return Err(Failure::invalid(format!(
                    "unknown parameter {other} (see the MRISPH_PARAM_* constants)"
                )))
            }
        }
        h.solver.set_settings(st)?;
        Ok(())
    })
}

/// Reads one `MRISPH_PARAM_*` parameter into `*value` (enumerated ones as their code).
///
/// # Safety
/// `s` must be NULL or a live solver handle; `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_get_parameter(
    s: *const MrisphSolver,
    parameter: c_int,
    value: *mut f64,
) -> c_int {
    guard("mrisph_solver_get_parameter", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        let st = h.solver.settings();
        let v = match parameter {
            MRISPH_PARAM_DENSITY => st.density,
            MRISPH_PARAM_VISCOSITY => st.viscosity,
            MRISPH_PARAM_GRAVITY_X => st.gravity[0],
            MRISPH_PARAM_GRAVITY_Y => st.gravity[1],
            MRISPH_PARAM_PPE_TOLERANCE => st.ppe_tolerance,
            MRISPH_PARAM_PPE_MAX_ITERATIONS => st.ppe_max_iterations as f64,
            MRISPH_PARAM_SHIFTING_COEFFICIENT => st.shifting.coefficient,
            MRISPH_PARAM_SMOOTHING_RATIO => st.operators.smoothing_ratio,
            MRISPH_PARAM_SHIFTING_OWN_SCALE => st.shifting.own_scale_coefficient,
            MRISPH_PARAM_SHIFTING_SMOOTHING => smoothing_code(st.shifting.rule),
            MRISPH_PARAM_SOURCE_SMOOTHING => smoothing_code(st.source_rule),
            MRISPH_PARAM_SOURCE_FORM => f64::from(match st.source_form {
                SourceForm::HighOrder => MRISPH_SOURCE_HIGH_ORDER,
                SourceForm::KernelGradient => MRISPH_SOURCE_KERNEL_GRADIENT,
            }),
            MRISPH_PARAM_PPE_SOLVER => f64::from(match st.ppe_solver {
                PpeSolverKind::BiCgStabJacobi => MRISPH_PPE_BICGSTAB_JACOBI,
                PpeSolverKind::SparseLu => MRISPH_PPE_SPARSE_LU,
                PpeSolverKind::BiCgStabAmg => MRISPH_PPE_BICGSTAB_AMG,
            }),
            MRISPH_PARAM_TAYLOR_WEIGHT => f64::from(match st.operators.weight {
                TaylorWeight::Paper => super::MRISPH_WEIGHT_PAPER,
                TaylorWeight::OverR => super::MRISPH_WEIGHT_OVER_R,
            }),
            MRISPH_PARAM_MAX_CONDITION => st.operators.max_condition,
            MRISPH_PARAM_SHIFTING_LIMIT => st.shifting.max_fraction,
            MRISPH_PARAM_MAX_CFL => st.max_cfl,
            MRISPH_PARAM_MAX_FALLBACK_FRACTION => st.max_fallback_fraction,
            MRISPH_PARAM_SEPARATION_COEFFICIENT => st.shifting.separation_coefficient,
            MRISPH_PARAM_SEPARATION_THRESHOLD => st.shifting.separation_threshold,
            MRISPH_PARAM_HYPERVISCOSITY => st.hyperviscosity,
            other => {
                return Err(Failure::invalid(format!(
                    "unknown parameter {other} (see the MRISPH_PARAM_* constants)"
                )))
            }
        };
        // SAFETY: by contract.
        unsafe { write_out(value, v, "value") }
    })
}

/// Values per particle of a field code.
fn field_width(field: c_int) -> Result<usize, Failure> {
    match field {
        MRISPH_FIELD_POSITION | MRISPH_FIELD_VELOCITY => Ok(2),
        MRISPH_FIELD_PRESSURE
        | MRISPH_FIELD_DENSITY
        | MRISPH_FIELD_SPACING
        | MRISPH_FIELD_SMOOTHING_LENGTH => Ok(1),
        other => Err(Failure::invalid(format!(
            "unknown field {other} (see the MRISPH_FIELD_* constants)"
        ))),
    }
}

/// Stores the number of values of a field (particles times its width) in `*len`.
///
/// # Safety
/// `s` must be NULL or a live solver handle; `len` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_field_len(
    s: *const MrisphSolver,
    field: c_int,
    len: *mut usize,
) -> c_int {
    guard("mrisph_solver_field_len", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        let width = field_width(field)?;
        // SAFETY: by contract.
        unsafe { write_out(len, width * h.solver.len(), "len") }
    })
}

/// Copies a field into `out` (`len` must equal `mrisph_solver_field_len`), particles in the
/// order they were added; 2-component fields are interleaved (x0, y0, x1, y1, ...).
///
/// # Safety
/// `s` must be NULL or a live solver handle; `out` NULL or `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_get_field(
    s: *const MrisphSolver,
    field: c_int,
    out: *mut f64,
    len: usize,
) -> c_int {
    guard("mrisph_solver_get_field", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        let solver = &h.solver;
        let width = field_width(field)?;
        expect_len("out", len, width * solver.len())?;
        // SAFETY: by contract.
        let out = unsafe { output_slice(out, len, "out")? };
        let p = solver.particles();
        let interleave = |out: &mut [f64], a: &[f64], b: &[f64]| {
            for (o, (x, y)) in out.chunks_exact_mut(2).zip(a.iter().zip(b)) {
                o[0] = *x;
                o[1] = *y;
            }
        };
        match field {
            MRISPH_FIELD_POSITION => interleave(out, p.x(), p.y()),
            MRISPH_FIELD_VELOCITY => {
                let (u, v) = solver.velocity();
                interleave(out, u, v)
            }
            MRISPH_FIELD_PRESSURE => out.copy_from_slice(solver.pressure()),
            // Computed on first read after a step, on the handle's threads.
            MRISPH_FIELD_DENSITY => h.pool.install(|| out.copy_from_slice(solver.density())),
            MRISPH_FIELD_SPACING => out.copy_from_slice(p.spacing()),
            _ => {
                let k = solver.settings().operators.smoothing_ratio;
                for (o, d) in out.iter_mut().zip(p.spacing()) {
                    *o = k * d;
                }
            }
        }
        Ok(())
    })
}

/// Sets a field from `values` (`len` must equal `mrisph_solver_field_len`): position, velocity,
/// pressure (the next PPE warm start) or density. Every value must be finite (density also
/// positive); spacing and smoothing length are read only. On error nothing changes.
///
/// # Safety
/// `s` must be NULL or a live solver handle; `values` NULL or `len` readable doubles.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_field(
    s: *mut MrisphSolver,
    field: c_int,
    values: *const f64,
    len: usize,
) -> c_int {
    guard("mrisph_solver_set_field", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        let width = field_width(field)?;
        if field == MRISPH_FIELD_SPACING || field == MRISPH_FIELD_SMOOTHING_LENGTH {
            return Err(Failure::invalid(
                "spacing and smoothing length are read only (set them when adding particles)",
            ));
        }
        expect_len("values", len, width * h.solver.len())?;
        // SAFETY: by contract.
        let values = unsafe { input_slice(values, len, "values")? };
        match field {
            MRISPH_FIELD_POSITION => h.solver.set_positions(values)?,
            MRISPH_FIELD_VELOCITY => h.solver.set_velocity(values)?,
            MRISPH_FIELD_PRESSURE => h.solver.set_pressure(values)?,
            _ => h.solver.set_density(values)?,
        }
        Ok(())
    })
}

/// Advances the flow by one projection step of `dt` seconds (finite, > 0). On failure
/// (`MRISPH_ERROR_SOLVER`: the PPE did not converge; `MRISPH_ERROR_NON_FINITE`: a NaN or
/// infinity appeared; `MRISPH_ERROR_INVALID_ARGUMENT`: bad dt or a periodic box too small) every
/// field and the time are exactly as before the call, so the caller may change a setting and
/// retry.
///
/// # Safety
/// `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_step(s: *mut MrisphSolver, dt: f64) -> c_int {
    guard("mrisph_solver_step", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        let solver = &mut h.solver;
        let result = h.pool.install(|| solver.step(dt));
        match &result {
            Ok(()) => {
                let st = h.solver.stats();
                if st.last_fallbacks > 0 {
                    h.log(MRISPH_LOG_WARNING, || {
                        format!(
                            "step {}: {} particles on lower-order stencils",
                            st.steps, st.last_fallbacks
                        )
                    });
                }
                h.log(MRISPH_LOG_INFO, || {
                    format!(
                        "step {} t = {:.6e} s: PPE {} iterations, relative residual {:.2e}",
                        st.steps,
                        h.solver.time(),
                        st.last_ppe_iterations,
                        st.last_ppe_residual
                    )
                });
            }
            Err(e) => h.log(MRISPH_LOG_ERROR, || {
                format!("step at t = {:.6e} s failed: {e}", h.solver.time())
            }),
        }
        result?;
        Ok(())
    })
}

/// Routes the solver's messages to a host function: `callback` (NULL switches logging off)
/// receives every message whose level is at most `max_level` (`MRISPH_LOG_ERROR`,
/// `MRISPH_LOG_WARNING` or `MRISPH_LOG_INFO`) together with `user_data`. Off by default.
///
/// # Safety
/// `s` must be NULL or a live solver handle; `callback` must be safe to call with these
/// arguments until it is replaced or the solver destroyed.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_log_callback(
    s: *mut MrisphSolver,
    callback: MrisphLogCallback,
    user_data: *mut c_void,
    max_level: c_int,
) -> c_int {
    guard("mrisph_solver_set_log_callback", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        if !(MRISPH_LOG_ERROR..=MRISPH_LOG_INFO).contains(&max_level) {
            return Err(Failure::invalid(format!(
                "unknown log level {max_level} (expected MRISPH_LOG_ERROR 0 to MRISPH_LOG_INFO 2)"
            )));
        }
        h.log = callback;
        h.log_user_data = user_data;
        h.log_level = max_level;
        Ok(())
    })
}

/// Stores the simulated time in `*t`.
///
/// # Safety
/// `s` must be NULL or a live solver handle; `t` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_time(s: *const MrisphSolver, t: *mut f64) -> c_int {
    guard("mrisph_solver_time", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        // SAFETY: by contract.
        unsafe { write_out(t, h.solver.time(), "t") }
    })
}

/// Copies the solver's statistics into `*out`.
///
/// # Safety
/// `s` must be NULL or a live solver handle; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_get_stats(
    s: *const MrisphSolver,
    out: *mut MrisphStats,
) -> c_int {
    guard("mrisph_solver_get_stats", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        let st = h.solver.stats();
        let t = st.times;
        let stats = MrisphStats {
            steps: st.steps,
            failed_steps: st.failed_steps,
            time_prediction: t.prediction,
            time_ppe_build: t.ppe_build,
            time_ppe_solve: t.ppe_solve,
            time_pressure_gradient: t.pressure_gradient,
            time_correction: t.correction(),
            time_shifting: t.shifting,
            time_output: t.output + f64::from_bits(h.output_seconds.load(Ordering::Relaxed)),
            last_ppe_iterations: st.last_ppe_iterations as u64,
            last_ppe_residual: st.last_ppe_residual,
            total_ppe_iterations: st.total_ppe_iterations,
            max_ppe_residual: st.max_ppe_residual,
            last_ppe_nonzeros: st.last_ppe_nonzeros as u64,
            last_fallbacks: st.last_fallbacks as u64,
            total_fallbacks: st.total_fallbacks,
        };
        // SAFETY: by contract.
        unsafe { write_out(out, stats, "out") }
    })
}

/// Saves the solver's whole state (particles, fields, time, MR mode, every parameter, the
/// statistics and the thread count) to a checkpoint file: a versioned binary format with a
/// CRC-32, written to a temporary file and renamed over `path`, so that a crash mid-write never
/// destroys the previous checkpoint. Errors: NULL pointers, `MRISPH_ERROR_IO`.
///
/// # Safety
/// `s` must be NULL or a live solver handle; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_save(s: *const MrisphSolver, path: *const c_char) -> c_int {
    guard("mrisph_solver_save", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        // SAFETY: by contract.
        let path = unsafe { super::output::c_path(path)? };
        let t0 = std::time::Instant::now();
        let (solver, threads) = (&h.solver, h.threads);
        let result = h
            .pool
            .install(|| crate::io::checkpoint::save(solver, threads, &path));
        h.add_output_time(t0.elapsed().as_secs_f64());
        result?;
        Ok(())
    })
}

/// Creates a solver from a checkpoint written by `mrisph_solver_save`; continuing it gives
/// bitwise the same results as the run that was saved. The log callback is not saved (set it
/// again). `*out` is set to NULL first. Errors: NULL pointers, `MRISPH_ERROR_IO` (cannot read),
/// `MRISPH_ERROR_CHECKPOINT` (truncated, corrupted, another format version, not a checkpoint).
///
/// # Safety
/// `path` must be NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_load(
    path: *const c_char,
    out: *mut *mut MrisphSolver,
) -> c_int {
    guard("mrisph_solver_load", || {
        // SAFETY: by contract.
        unsafe { write_out(out, std::ptr::null_mut(), "out")? };
        // SAFETY: by contract.
        let path = unsafe { super::output::c_path(path)? };
        let (solver, threads) = crate::io::checkpoint::load(&path)?;
        let threads = resolve_threads(threads.max(1))?;
        let handle = Box::new(MrisphSolver {
            solver,
            pool: thread_pool(threads)?,
            threads,
            output_seconds: AtomicU64::new(0),
            log: None,
            log_user_data: std::ptr::null_mut(),
            log_level: MRISPH_LOG_WARNING,
        });
        // SAFETY: checked non-null above.
        unsafe { *out = handles::publish(Kind::Solver, handle) };
        Ok(())
    })
}
