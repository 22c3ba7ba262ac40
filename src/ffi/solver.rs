//! C ABI for the ISPH solver: creation, mode, threads, parameters, fields, stepping, logging,
//! statistics.

use std::ffi::{c_char, c_int, c_void, CString};

use super::dim::{dims, dims_map, Dims};
use super::handles::{self, Kind};
use super::operators::mr_mode;
use super::particles::particles_ref;
use super::{expect_len, guard, input_slice, output_slice, write_out, Failure};
use crate::space::{D2, D3};
use crate::step::{parameter, ParameterKind, Solver, SolverSettings};

/// A solver of either dimension.
pub(crate) type AnySolver = Dims<Solver<D2>, Solver<D3>>;

/// Field: positions, D values per particle (x, y in 2-D; x, y, z in 3-D). In a periodic set
/// they are read back wrapped into the box.
pub const MRISPH_FIELD_POSITION: c_int = 0;
/// Field: velocity, D values per particle (u, v in 2-D; u, v, w in 3-D).
pub const MRISPH_FIELD_VELOCITY: c_int = 1;
/// Field: pressure, 1 value per particle (zero volume-weighted mean after a step).
pub const MRISPH_FIELD_PRESSURE: c_int = 2;
/// Field: density by kernel summation at the current positions, 1 value per particle (read
/// only; computed on the solver's threads when first read after a change).
pub const MRISPH_FIELD_DENSITY: c_int = 3;
/// Field: spacing d, 1 value per particle (read only).
pub const MRISPH_FIELD_SPACING: c_int = 4;
/// Field: smoothing length h = k d, 1 value per particle (read only).
pub const MRISPH_FIELD_SMOOTHING_LENGTH: c_int = 5;
/// Field: each particle's kind, `MRISPH_KIND_FLUID` or `MRISPH_KIND_WALL` (1 value, read only).
pub const MRISPH_FIELD_KIND: c_int = 6;
/// Field: 1 on the fluid particles that are on a free surface at the current positions, else 0
/// (1 value, read only; all 0 when free-surface detection is off). The step's PPE used the
/// flags of its predicted positions r*, which differ by at most one step's motion.
pub const MRISPH_FIELD_FREE_SURFACE: c_int = 7;

/// Log level: a step failed (the message says why).
pub const MRISPH_LOG_ERROR: c_int = 0;
/// Log level: something worth attention (stencil fallbacks).
pub const MRISPH_LOG_WARNING: c_int = 1;
/// Log level: a line per step (time, PPE iterations and residual).
pub const MRISPH_LOG_INFO: c_int = 2;

/// A host's log function: receives a level (`MRISPH_LOG_*`), a NUL-terminated message valid
/// only during the call, and the user data given with it. Called on the thread that called into
/// mrisph, never concurrently for one solver. It must not call mrisph functions on the solver
/// that logs (the call that logs is still using it); other handles and
/// `mrisph_status_name` are fine.
pub type MrisphLogCallback =
    Option<unsafe extern "C" fn(level: c_int, message: *const c_char, user_data: *mut c_void)>;

/// An opaque ISPH solver: its dimension (that of the particle set it was created from, or of
/// its checkpoint), its own copy of the particles, their fields, the settings, the statistics
/// and a thread pool of its own.
pub struct MrisphSolver {
    pub(crate) solver: AnySolver,
    log: MrisphLogCallback,
    log_user_data: *mut c_void,
    log_level: c_int,
}

impl MrisphSolver {
    /// A handle around a solver, with logging off.
    pub(crate) fn new(solver: AnySolver) -> Self {
        Self {
            solver,
            log: None,
            log_user_data: std::ptr::null_mut(),
            log_level: MRISPH_LOG_WARNING,
        }
    }

    pub(super) fn log(&self, level: c_int, message: impl FnOnce() -> String) {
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
///
/// The struct may grow in later versions, so it carries its size: set `size` to
/// `sizeof(MrisphStats)` before the call (a layout the library does not know is refused with
/// MRISPH_ERROR_BUFFER_SIZE).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MrisphStats {
    /// Set by the caller to `sizeof(MrisphStats)` before `mrisph_solver_get_stats`; the library
    /// writes the layout of that size.
    pub size: usize,
    /// Successful steps.
    pub steps: u64,
    /// Steps that failed and were rolled back.
    pub failed_steps: u64,
    /// Prediction phase (viscous term, gravity, predicted positions).
    pub time_prediction: f64,
    /// Correction phase, PPE build (stencils, source, matrix).
    pub time_ppe_build: f64,
    /// Correction phase, PPE solve.
    pub time_ppe_solve: f64,
    /// Correction phase, pressure gradient, velocity filter and velocity/position update.
    pub time_pressure_gradient: f64,
    /// Correction phase in total (the three above).
    pub time_correction: f64,
    /// Particle shifting and velocity correction (the density is computed when read).
    pub time_shifting: f64,
    /// Output written through the library (VTK, checkpoints).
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
    /// Particles on a lower-order stencil fallback in the last step (largest over the viscous,
    /// derivative and source stencils).
    pub last_fallbacks: u64,
    /// Stencil fallbacks summed over all successful steps.
    pub total_fallbacks: u64,
    /// Kinetic-energy budget over all successful steps (fluid, rho0 V_i |u_i|^2 / 2 summed, J per
    /// metre of depth): the change caused by the prediction (viscous term, body force).
    pub energy_prediction: f64,
    /// The change caused by the projection (pressure gradient).
    pub energy_projection: f64,
    /// The change caused by the velocity filter (0 where it does not run: the fixed mode by
    /// default).
    pub energy_filter: f64,
    /// The change caused by shifting (the Taylor correction of velocity, and with walls the
    /// clearance's removal of approach speeds).
    pub energy_shifting: f64,
}

impl Default for MrisphStats {
    /// Zero statistics with `size` set to this layout's size, ready for `mrisph_solver_get_stats`.
    fn default() -> Self {
        Self {
            size: std::mem::size_of::<Self>(),
            steps: 0,
            failed_steps: 0,
            time_prediction: 0.0,
            time_ppe_build: 0.0,
            time_ppe_solve: 0.0,
            time_pressure_gradient: 0.0,
            time_correction: 0.0,
            time_shifting: 0.0,
            time_output: 0.0,
            last_ppe_iterations: 0,
            last_ppe_residual: 0.0,
            total_ppe_iterations: 0,
            max_ppe_residual: 0.0,
            last_ppe_nonzeros: 0,
            last_fallbacks: 0,
            total_fallbacks: 0,
            energy_prediction: 0.0,
            energy_projection: 0.0,
            energy_filter: 0.0,
            energy_shifting: 0.0,
        }
    }
}

/// The `MrisphStats` layouts this library can write (sizes in bytes): today only the current one.
const STATS_LAYOUTS: [usize; 1] = [std::mem::size_of::<MrisphStats>()];

/// Safety: `s` must be NULL or a live solver handle.
pub(crate) unsafe fn solver_ref<'a>(s: *const MrisphSolver) -> Result<&'a MrisphSolver, Failure> {
    // SAFETY: the registry admits only live handles; one thread at a time by contract.
    unsafe { handles::get(Kind::Solver, s) }
}

/// Safety: `s` must be NULL or a live, unaliased solver handle.
unsafe fn solver_mut<'a>(s: *mut MrisphSolver) -> Result<&'a mut MrisphSolver, Failure> {
    // SAFETY: the registry admits only live handles; one thread at a time by contract.
    unsafe { handles::get_mut(Kind::Solver, s) }
}

/// Creates a solver over a copy of the particle set `p` (positions, spacings, kinds, periodic
/// box, operator settings and thread count are copied; later changes to `p` do not affect it).
/// The flow starts at rest with zero pressure, time 0, hybrid MR mode and default parameters.
/// A set with wall particles is checked first: it must hold fluid, no fluid particle may lie
/// closer than half a spacing to a wall particle, every wall must be deep enough for the
/// widest kernel support (2 h_large - d/2 behind its surface, with the set's smoothing ratio),
/// and no wall may close a periodic axis; the message names
/// the first particle (or pair) at fault. `*out` is set to NULL first. Destroy with
/// `mrisph_solver_destroy`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p` or `out`), MRISPH_ERROR_INVALID_HANDLE (`p` is not a
/// live particle set), MRISPH_ERROR_INVALID_ARGUMENT (an empty set, a wall-only set, fluid
/// inside a wall, a wall too thin, a wall across a periodic axis, a periodic box shorter than
/// twice the interaction radius).
///
/// Safety: `p` must be NULL or a live particle handle; `out` NULL or writable.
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
        let solver = dims_map!(&particles.set, set => {
            let mut solver = Solver::new(set)?;
            let settings = SolverSettings {
                operators: particles.settings,
                ..*solver.settings()
            };
            solver.set_settings(settings)?;
            solver.set_threads(particles.threads)?;
            solver
        });
        let handle = handles::publish(Kind::Solver, Box::new(MrisphSolver::new(solver)))?;
        // SAFETY: checked non-null above.
        unsafe { *out = handle };
        Ok(())
    })
}

/// Destroys a solver. Afterwards the handle value is dead: the caller's copy of it dangles, must
/// not be used again, and is refused by every function (MRISPH_ERROR_INVALID_HANDLE) even after
/// new handles are created (handle values are never reused). NULL, a dead handle and a handle
/// of another kind are no-ops.
///
/// Safety: no other thread may be using `s` during the call.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_destroy(s: *mut MrisphSolver) {
    // SAFETY: one thread at a time by contract; the registry ignores anything not live.
    unsafe { handles::destroy(Kind::Solver, s) };
}

/// Stores the solver's dimension (2 or 3: that of the particle set it was created from, or of
/// the checkpoint it was loaded from) in `*dim`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `dim`), MRISPH_ERROR_INVALID_HANDLE.
///
/// Safety: `s` must be NULL or a live solver handle; `dim` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_dim(s: *const MrisphSolver, dim: *mut c_int) -> c_int {
    guard("mrisph_solver_dim", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        // SAFETY: by contract.
        unsafe { write_out(dim, h.solver.dim(), "dim") }
    })
}

/// Sets the MR mode (`MRISPH_MR_FIXED`, `MRISPH_MR_VARIABLE` or `MRISPH_MR_HYBRID`).
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (an unknown mode).
///
/// Safety: `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_mr_mode(s: *mut MrisphSolver, mr_mode: c_int) -> c_int {
    guard("mrisph_solver_set_mr_mode", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        let mode = self::mr_mode(mr_mode)?;
        dims!(&mut h.solver, solver => solver.set_mode(mode));
        Ok(())
    })
}

/// Sets the number of worker threads of this solver (default: the particle set's; 0 means every
/// core the process may use). Results are bitwise identical whatever the count.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (more than 256 threads, or the threads cannot be started).
///
/// Safety: `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_threads(s: *mut MrisphSolver, threads: usize) -> c_int {
    guard("mrisph_solver_set_threads", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        dims!(&mut h.solver, solver => solver.set_threads(threads))?;
        Ok(())
    })
}

/// Sets one `MRISPH_PARAM_*` parameter. Each parameter's constant documents its range and
/// default. Enumerated parameters (choices of `MRISPH_SMOOTHING_*`, `MRISPH_SOURCE_*`,
/// `MRISPH_PPE_*`, `MRISPH_WEIGHT_*`), whole-number parameters and on/off flags take their
/// value as an exactly integral double (2.0, not 2.5; `mrisph_solver_set_int_parameter` takes
/// an int instead). On error nothing changes.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (an unknown parameter, or a value outside its range; the message gives the range).
///
/// Safety: `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_parameter(
    s: *mut MrisphSolver,
    parameter: c_int,
    value: f64,
) -> c_int {
    guard("mrisph_solver_set_parameter", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        dims!(&mut h.solver, solver => solver.set_parameter(parameter, value))?;
        Ok(())
    })
}

/// Reads one `MRISPH_PARAM_*` parameter into `*value` (enumerated parameters as their code,
/// flags as 0 or 1).
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `value`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an unknown parameter).
///
/// Safety: `s` must be NULL or a live solver handle; `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_get_parameter(
    s: *const MrisphSolver,
    parameter: c_int,
    value: *mut f64,
) -> c_int {
    guard("mrisph_solver_get_parameter", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        let v = dims!(&h.solver, solver => solver.parameter(parameter))?;
        // SAFETY: by contract.
        unsafe { write_out(value, v, "value") }
    })
}

/// The table entry of an integer-valued parameter, or the reason it is not one.
fn integral_parameter(code: c_int) -> Result<&'static crate::step::Parameter, Failure> {
    let p = parameter(code).ok_or_else(|| {
        Failure::invalid(format!(
            "unknown parameter {code} (see the MRISPH_PARAM_* constants)"
        ))
    })?;
    if matches!(p.kind, ParameterKind::Real { .. }) {
        return Err(Failure::invalid(format!(
            "parameter MRISPH_PARAM_{} is real-valued: use mrisph_solver_set_parameter and \
             mrisph_solver_get_parameter",
            p.name
        )));
    }
    Ok(p)
}

/// Sets one enumerated, whole-number or on/off `MRISPH_PARAM_*` parameter from an int (for
/// example `MRISPH_PARAM_PPE_SOLVER` to `MRISPH_PPE_BICGSTAB_JACOBI`). On error nothing
/// changes.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (an unknown or real-valued parameter, or a value outside its range).
///
/// Safety: `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_set_int_parameter(
    s: *mut MrisphSolver,
    parameter: c_int,
    value: c_int,
) -> c_int {
    guard("mrisph_solver_set_int_parameter", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        let p = integral_parameter(parameter)?;
        dims!(&mut h.solver, solver => solver.set_parameter(p.code, f64::from(value)))?;
        Ok(())
    })
}

/// Reads one enumerated, whole-number or on/off `MRISPH_PARAM_*` parameter into `*value`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `value`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an unknown or real-valued parameter, or one whose value does
/// not fit an int).
///
/// Safety: `s` must be NULL or a live solver handle; `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_get_int_parameter(
    s: *const MrisphSolver,
    parameter: c_int,
    value: *mut c_int,
) -> c_int {
    guard("mrisph_solver_get_int_parameter", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        let p = integral_parameter(parameter)?;
        let v = (p.get)(dims!(&h.solver, solver => solver.settings()));
        if !(f64::from(c_int::MIN)..=f64::from(c_int::MAX)).contains(&v) {
            return Err(Failure::invalid(format!(
                "MRISPH_PARAM_{} = {v} does not fit an int: use mrisph_solver_get_parameter",
                p.name
            )));
        }
        // SAFETY: by contract.
        unsafe { write_out(value, v as c_int, "value") }
    })
}

/// Values per particle of a field code in `dim` dimensions.
fn field_width(field: c_int, dim: usize) -> Result<usize, Failure> {
    match field {
        MRISPH_FIELD_POSITION | MRISPH_FIELD_VELOCITY => Ok(dim),
        MRISPH_FIELD_PRESSURE
        | MRISPH_FIELD_DENSITY
        | MRISPH_FIELD_SPACING
        | MRISPH_FIELD_SMOOTHING_LENGTH
        | MRISPH_FIELD_KIND
        | MRISPH_FIELD_FREE_SURFACE => Ok(1),
        other => Err(Failure::invalid(format!(
            "unknown field {other} (see the MRISPH_FIELD_* constants)"
        ))),
    }
}

/// Stores the number of values of a field (particles times its width: D for positions and
/// velocities, 1 for the others) in `*len`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `len`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an unknown field).
///
/// Safety: `s` must be NULL or a live solver handle; `len` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_field_len(
    s: *const MrisphSolver,
    field: c_int,
    len: *mut usize,
) -> c_int {
    guard("mrisph_solver_field_len", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        let width = field_width(field, h.solver.dim() as usize)?;
        let n = dims!(&h.solver, solver => solver.len());
        // SAFETY: by contract.
        unsafe { write_out(len, width * n, "len") }
    })
}

/// Copies a field into `out` (`len` must equal `mrisph_solver_field_len`), particles in the
/// order they were added; D-component fields are interleaved (x0, y0, x1, y1, ... in 2-D; x0,
/// y0, z0, x1, ... in 3-D). Positions of a periodic set are wrapped into the box.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s`, or `out` with `len` > 0), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an unknown field, a misaligned `out`), MRISPH_ERROR_BUFFER_SIZE
/// (`len` is not the field's length).
///
/// Safety: `s` must be NULL or a live solver handle; `out` NULL or `len` writable doubles.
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
        dims!(&h.solver, solver => {
            let width = field_width(field, h.solver.dim() as usize)?;
            expect_len("out", len, width * solver.len())?;
            // SAFETY: by contract.
            let out = unsafe { output_slice(out, len, "out")? };
            let p = solver.particles();
            match field {
                MRISPH_FIELD_POSITION => {
                    for (i, o) in out.chunks_exact_mut(width).enumerate() {
                        o.copy_from_slice(p.wrapped(i).as_ref());
                    }
                }
                MRISPH_FIELD_VELOCITY => {
                    let velocity = solver.velocity();
                    for (i, o) in out.chunks_exact_mut(width).enumerate() {
                        for (value, column) in o.iter_mut().zip(velocity) {
                            *value = column[i];
                        }
                    }
                }
                MRISPH_FIELD_PRESSURE => out.copy_from_slice(solver.pressure()),
                MRISPH_FIELD_DENSITY => out.copy_from_slice(solver.density()),
                MRISPH_FIELD_SPACING => out.copy_from_slice(p.spacing()),
                MRISPH_FIELD_KIND => {
                    for (o, kind) in out.iter_mut().zip(p.kinds()) {
                        *o = f64::from(kind.code());
                    }
                }
                MRISPH_FIELD_FREE_SURFACE => {
                    for (o, &flag) in out.iter_mut().zip(solver.free_surface()) {
                        *o = if flag { 1.0 } else { 0.0 };
                    }
                }
                _ => {
                    let k = solver.settings().operators.smoothing_ratio;
                    for (o, d) in out.iter_mut().zip(p.spacing()) {
                        *o = k * d;
                    }
                }
            }
            Ok(())
        })
    })
}

/// Sets a field from `values` (`len` must equal `mrisph_solver_field_len`): position (in a set
/// with walls the walls are checked again as by `mrisph_solver_create`), velocity (on wall
/// particles: the wall's prescribed velocity, with which it moves) or pressure (the next PPE
/// warm start). Every value must be finite. Density, spacing and
/// smoothing length are read only. On error nothing changes.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s`, or `values` with `len` > 0),
/// MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT (an unknown or read-only field, a
/// non-finite value: the message names the particle, a misaligned `values`),
/// MRISPH_ERROR_BUFFER_SIZE (`len` is not the field's length).
///
/// Safety: `s` must be NULL or a live solver handle; `values` NULL or `len` readable doubles.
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
        let width = field_width(field, h.solver.dim() as usize)?;
        if matches!(
            field,
            MRISPH_FIELD_DENSITY
                | MRISPH_FIELD_SPACING
                | MRISPH_FIELD_SMOOTHING_LENGTH
                | MRISPH_FIELD_KIND
                | MRISPH_FIELD_FREE_SURFACE
        ) {
            return Err(Failure::invalid(
                "density, spacing, smoothing length, kind and free-surface flag are read only \
                 (the density is the kernel sum of the positions; spacings and kinds are set \
                 when particles are added; the flags by the step)",
            ));
        }
        dims!(&mut h.solver, solver => {
            expect_len("values", len, width * solver.len())?;
            // SAFETY: by contract.
            let values = unsafe { input_slice(values, len, "values")? };
            match field {
                MRISPH_FIELD_POSITION => solver.set_positions(values)?,
                MRISPH_FIELD_VELOCITY => solver.set_velocity(values)?,
                _ => solver.set_pressure(values)?,
            }
            Ok(())
        })
    })
}

/// Advances the flow by one projection step of `dt` seconds (finite, > 0) on the solver's
/// threads. On failure every field and the time are exactly as before the call, so the caller
/// may change a setting or `dt` and retry.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (`dt` not finite and positive, a periodic box too small for the smoothing length),
/// MRISPH_ERROR_TIME_STEP (a particle would move further than `MRISPH_PARAM_MAX_CFL` spacings),
/// MRISPH_ERROR_DEFICIENT_STENCILS (more than `MRISPH_PARAM_MAX_FALLBACK_FRACTION` of the
/// particles on lower-order stencils), MRISPH_ERROR_SOLVER (the PPE did not converge within its
/// iteration limit), MRISPH_ERROR_PPE_DIVERGED (the PPE solve broke down or diverged),
/// MRISPH_ERROR_NON_FINITE (a NaN or infinity appeared), MRISPH_ERROR_LEFT_DOMAIN (a fluid
/// particle would leave the domain the walls enclose). Each message names the particle.
///
/// Safety: `s` must be NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_step(s: *mut MrisphSolver, dt: f64) -> c_int {
    guard("mrisph_solver_step", || {
        // SAFETY: by contract.
        let h = unsafe { solver_mut(s)? };
        let result = dims!(&mut h.solver, solver => solver.step(dt));
        let time = dims!(&h.solver, solver => solver.time());
        match &result {
            Ok(()) => {
                let st = dims!(&h.solver, solver => solver.stats());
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
                        st.steps, time, st.last_ppe_iterations, st.last_ppe_residual
                    )
                });
            }
            Err(e) => h.log(MRISPH_LOG_ERROR, || {
                format!("step at t = {time:.6e} s failed: {e}")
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
/// Errors: MRISPH_ERROR_NULL_POINTER (`s`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an unknown level).
///
/// Safety: `s` must be NULL or a live solver handle; `callback` must be safe to call with these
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

/// Stores in `*dt` a time step that keeps the next step stable: the smallest of the CFL limit
/// `cfl` d_i / |u_i| over the particles, the viscous limit 0.125 d_min^2 / nu and the body-force
/// limit cfl sqrt(d_min / |g|) (a particle starting from rest falls cfl^2 d_min / 2 in it).
/// `cfl` must lie in (0, 1]; 0.2 to 0.3 suits the defaults. Call it before every step when
/// speeds change during a run (a dam break). On error `*dt` is unchanged.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `dt`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (`cfl` outside (0, 1], or nothing limits the step: fluid at
/// rest with no body force and no viscosity).
///
/// Safety: `s` must be NULL or a live solver handle; `dt` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_suggest_dt(
    s: *const MrisphSolver,
    cfl: f64,
    dt: *mut f64,
) -> c_int {
    guard("mrisph_solver_suggest_dt", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        if dt.is_null() {
            return Err(Failure::null("dt"));
        }
        let value = dims!(&h.solver, solver => solver.suggest_dt(cfl))?;
        // SAFETY: by contract.
        unsafe { write_out(dt, value, "dt") }
    })
}

/// Stores the simulated time in `*t`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `t`), MRISPH_ERROR_INVALID_HANDLE.
///
/// Safety: `s` must be NULL or a live solver handle; `t` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_time(s: *const MrisphSolver, t: *mut f64) -> c_int {
    guard("mrisph_solver_time", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        // SAFETY: by contract.
        unsafe { write_out(t, dims!(&h.solver, solver => solver.time()), "t") }
    })
}

/// Copies the solver's statistics into `*out`. Set `out->size` to `sizeof(MrisphStats)` first;
/// the rest of `*out` is written.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `out`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_BUFFER_SIZE (`out->size` is not a layout of `MrisphStats` this library knows:
/// `*out` is left untouched and the message says what to set).
///
/// Safety: `s` must be NULL or a live solver handle; `out` NULL or valid for reading its `size`
/// and writing `out->size` bytes.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_get_stats(
    s: *const MrisphSolver,
    out: *mut MrisphStats,
) -> c_int {
    guard("mrisph_solver_get_stats", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: non-null; by contract its `size` member is readable.
        let size = unsafe {
            super::caller_struct_size(
                std::ptr::addr_of!((*out).size),
                "MrisphStats",
                &STATS_LAYOUTS,
            )?
        };
        let st = dims!(&h.solver, solver => solver.stats());
        let t = st.times;
        let stats = MrisphStats {
            size,
            steps: st.steps,
            failed_steps: st.failed_steps,
            time_prediction: t.prediction,
            time_ppe_build: t.ppe_build,
            time_ppe_solve: t.ppe_solve,
            time_pressure_gradient: t.pressure_gradient,
            time_correction: t.correction(),
            time_shifting: t.shifting,
            time_output: t.output,
            last_ppe_iterations: st.last_ppe_iterations as u64,
            last_ppe_residual: st.last_ppe_residual,
            total_ppe_iterations: st.total_ppe_iterations,
            max_ppe_residual: st.max_ppe_residual,
            last_ppe_nonzeros: st.last_ppe_nonzeros as u64,
            last_fallbacks: st.last_fallbacks as u64,
            total_fallbacks: st.total_fallbacks,
            energy_prediction: st.energy.prediction,
            energy_projection: st.energy.projection,
            energy_filter: st.energy.filter,
            energy_shifting: st.energy.shifting,
        };
        // SAFETY: by contract.
        unsafe { write_out(out, stats, "out") }
    })
}
