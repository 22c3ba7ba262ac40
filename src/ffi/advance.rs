//! C ABI of the stepping loop (`mrisph::step::advance`): step to an end time with the suggested
//! or a fixed time step, retry a refused step with a shorter one, stop a blown-up run, report.

use std::ffi::{c_int, c_void};
use std::mem::size_of;

use super::dim::dims;
use super::solver::{MrisphSolver, MRISPH_LOG_ERROR, MRISPH_LOG_INFO, MRISPH_LOG_WARNING};
use super::{caller_struct_size, guard, handles, Failure, MRISPH_OK};
use crate::step::{Advance, AdvancePolicy, AdvanceReport, Progress, StopReason};

/// Stop reason: the solver's time is `t_end`.
pub const MRISPH_STOP_REACHED_END: c_int = 0;
/// Stop reason: the host's `on_step` function returned nonzero (after the step it was called
/// for).
pub const MRISPH_STOP_HOST: c_int = 1;
/// Stop reason: the suggested step fell below `blow_up_fraction` of the reference step (the
/// flow has blown up); no step was taken with it.
pub const MRISPH_STOP_BLOWN_UP: c_int = 2;
/// Stop reason: `max_steps` accepted steps were taken.
pub const MRISPH_STOP_MAX_STEPS: c_int = 3;
/// Stop reason: an error (the status returned, also in the report's `status`): a step refused
/// after its retries, no step could be suggested, or an argument out of range.
pub const MRISPH_STOP_ERROR: c_int = 4;

/// A host function `mrisph_solver_advance` calls after every accepted step, with the solver
/// and the options' `user_data`; nonzero stops the run there (`MRISPH_STOP_HOST`). It may read
/// the solver through any function taking a const handle (fields, time, statistics, VTK
/// output); it must not destroy the solver.
pub type MrisphStepCallback =
    Option<unsafe extern "C" fn(solver: *const MrisphSolver, user_data: *mut c_void) -> c_int>;

/// How `mrisph_solver_advance` chooses, retries and stops steps. Set `size` to
/// `sizeof(MrisphAdvanceOptions)`, then fill the defaults with `mrisph_advance_options_default`
/// and change what you need.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MrisphAdvanceOptions {
    /// `sizeof(MrisphAdvanceOptions)`, set by the caller.
    pub size: usize,
    /// CFL number of the suggested step (`mrisph_solver_suggest_dt`), in (0, 1]; default 0.2.
    pub cfl: f64,
    /// A fixed step in seconds (finite, > 0) instead of the suggested one; 0 (default): the
    /// suggested step.
    pub fixed_dt: f64,
    /// Retries of a step the CFL guard refused (`MRISPH_ERROR_TIME_STEP`), 0 to 64; default 3.
    /// No other refusal is retried: it comes from the particles' configuration, which a shorter
    /// step from the same state does not change.
    pub max_retries: c_int,
    /// Factor of the step at each retry, in (0, 1); default 0.5.
    pub retry_factor: f64,
    /// With the suggested step: a suggested step below this fraction of the reference stops
    /// the run (`MRISPH_STOP_BLOWN_UP`); in [0, 1), 0 switches the test off; default 1e-3.
    /// Not used with a fixed step.
    pub blow_up_fraction: f64,
    /// The blow-up test's reference step in seconds (finite, > 0); 0 (default): the first
    /// suggested step of this call. Pass the report's `reference_dt` to continue a run.
    pub reference_dt: f64,
    /// Accepted steps after which the call stops (`MRISPH_STOP_MAX_STEPS`); 0 (default): no
    /// limit.
    pub max_steps: u64,
    /// Called after every accepted step; NULL (default): none.
    pub on_step: MrisphStepCallback,
    /// Passed to `on_step`; default NULL.
    pub user_data: *mut c_void,
}

/// What a call of `mrisph_solver_advance` did. Set `size` to `sizeof(MrisphAdvanceReport)`.
/// Times in seconds.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MrisphAdvanceReport {
    /// `sizeof(MrisphAdvanceReport)`, set by the caller.
    pub size: usize,
    /// Why the call stopped: an `MRISPH_STOP_*` value.
    pub stop: c_int,
    /// The status the call returned (`MRISPH_OK` unless `stop` is `MRISPH_STOP_ERROR`).
    pub status: c_int,
    /// Accepted steps.
    pub steps: u64,
    /// Retries: refused steps tried again with a shorter step.
    pub retries: u64,
    /// The solver's time at the end (NaN when the handle was refused).
    pub time: f64,
    /// The shortest accepted step (0 when none was taken).
    pub min_dt: f64,
    /// The longest accepted step (0 when none was taken).
    pub max_dt: f64,
    /// The last accepted step (0 when none was taken).
    pub last_dt: f64,
    /// The last suggested step (0 with a fixed step); on a blow-up, the one that fell below
    /// the bound.
    pub suggested_dt: f64,
    /// The blow-up test's reference (the options' or the first suggested step; 0 while there
    /// is none).
    pub reference_dt: f64,
}

/// The library's defaults.
fn default_options() -> MrisphAdvanceOptions {
    let p = AdvancePolicy::default();
    MrisphAdvanceOptions {
        size: size_of::<MrisphAdvanceOptions>(),
        cfl: p.cfl,
        fixed_dt: 0.0,
        max_retries: p.max_retries as c_int,
        retry_factor: p.retry_factor,
        blow_up_fraction: p.blow_up_fraction,
        reference_dt: 0.0,
        max_steps: 0,
        on_step: None,
        user_data: std::ptr::null_mut(),
    }
}

/// The policy of C options; the fixed step, reference and step limit are checked by the
/// policy's own validation (0 means "none" for each).
fn policy(o: &MrisphAdvanceOptions) -> Result<AdvancePolicy, Failure> {
    if o.max_retries < 0 {
        return Err(Failure::invalid(format!(
            "max_retries {} must be >= 0",
            o.max_retries
        )));
    }
    let nonzero = |x: f64| (x != 0.0).then_some(x);
    let p = AdvancePolicy {
        cfl: o.cfl,
        fixed_dt: nonzero(o.fixed_dt),
        max_retries: o.max_retries as u32,
        retry_factor: o.retry_factor,
        blow_up_fraction: o.blow_up_fraction,
        reference_dt: nonzero(o.reference_dt),
        max_steps: (o.max_steps != 0).then_some(o.max_steps),
    };
    p.validate()?;
    Ok(p)
}

fn stop_code(stop: StopReason) -> c_int {
    match stop {
        StopReason::ReachedEnd => MRISPH_STOP_REACHED_END,
        StopReason::Host => MRISPH_STOP_HOST,
        StopReason::BlownUp => MRISPH_STOP_BLOWN_UP,
        StopReason::MaxSteps => MRISPH_STOP_MAX_STEPS,
        StopReason::Error => MRISPH_STOP_ERROR,
    }
}

fn c_report(r: &AdvanceReport, status: c_int) -> MrisphAdvanceReport {
    MrisphAdvanceReport {
        size: size_of::<MrisphAdvanceReport>(),
        stop: stop_code(r.stop),
        status,
        steps: r.steps,
        retries: r.retries,
        time: r.time,
        min_dt: if r.steps > 0 { r.min_dt } else { 0.0 },
        max_dt: r.max_dt,
        last_dt: r.last_dt,
        suggested_dt: r.suggested_dt,
        reference_dt: r.reference_dt,
    }
}

/// Fills `*options` with the library's defaults (suggested step at CFL 0.2, up to 3 retries
/// at half the step, blow-up below 1e-3 of the first suggested step, no step limit, no
/// callback). The caller sets `options->size = sizeof(MrisphAdvanceOptions)` first.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`options`), MRISPH_ERROR_BUFFER_SIZE (`options->size` is
/// not a size this library knows; nothing else is written).
///
/// Safety: `options` must be NULL or point to a writable `MrisphAdvanceOptions` whose `size`
/// is set.
#[no_mangle]
pub unsafe extern "C" fn mrisph_advance_options_default(
    options: *mut MrisphAdvanceOptions,
) -> c_int {
    guard("mrisph_advance_options_default", || {
        if options.is_null() {
            return Err(Failure::null("options"));
        }
        // SAFETY: non-null; `size` is the first member, readable by contract.
        unsafe {
            caller_struct_size(
                std::ptr::addr_of!((*options).size),
                "MrisphAdvanceOptions",
                &[size_of::<MrisphAdvanceOptions>()],
            )?
        };
        // SAFETY: the caller's struct has this layout (its size says so) and is writable.
        unsafe { options.write(default_options()) };
        Ok(())
    })
}

/// Steps the flow to `t_end` seconds, the loop every host writes:
/// - each step is `options->fixed_dt`, or with `fixed_dt` 0 the suggested step
///   (`mrisph_solver_suggest_dt(options->cfl)`);
/// - the last step is shortened to land on `t_end`, and the time is then `t_end` exactly; a
///   remainder of at most 1e-9 of the step counts as reached (the time is set to `t_end`);
/// - a step the CFL guard refuses (`MRISPH_ERROR_TIME_STEP`) is retried up to
///   `max_retries` times, each time with the step times `retry_factor`; every try is atomic
///   (a refused step leaves every field as before). Other refusals are not retried;
/// - with the suggested step, a suggested step below `blow_up_fraction` of the reference (the
///   first suggested step of this call, or `reference_dt`) stops the run: `MRISPH_STOP_BLOWN_UP`;
/// - `on_step`, when set, is called after every accepted step; nonzero stops the run:
///   `MRISPH_STOP_HOST`; `max_steps` accepted steps stop it: `MRISPH_STOP_MAX_STEPS`.
///
/// A run that stops for any of these reasons returns `MRISPH_OK`: check `report->stop` to
/// know whether it reached `t_end`. `options` NULL: the defaults. `report` may be NULL; when
/// given (with `size` set), it is written on every return past its own size check, on
/// failure too (with `stop` `MRISPH_STOP_ERROR` and the status). Messages are routed to the
/// log callback as by `mrisph_solver_step` (one line per accepted step, a warning for steps
/// retried, the error that stopped the run).
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_BUFFER_SIZE (`options->size` or `report->size` not a size this library
/// knows), MRISPH_ERROR_INVALID_ARGUMENT (`t_end` not finite or before the solver's time, an
/// option out of its range, a step too short to change the time (below its rounding), or
/// nothing limits the suggested step: fluid at rest with no body force and no viscosity), and the refusals of the last try of a step, as
/// `mrisph_solver_step` gives them: MRISPH_ERROR_TIME_STEP, MRISPH_ERROR_DEFICIENT_STENCILS,
/// MRISPH_ERROR_SOLVER, MRISPH_ERROR_PPE_DIVERGED, MRISPH_ERROR_NON_FINITE,
/// MRISPH_ERROR_LEFT_DOMAIN. On each, the solver is at its last accepted step, and
/// `mrisph_last_error_message` says at which time, after how many steps and why.
///
/// Safety: `s` must be NULL or a live solver handle, used by no other thread during the call;
/// `options` NULL or a readable `MrisphAdvanceOptions` whose `on_step`, if set, is safe to call
/// with `user_data`; `report` NULL or a writable `MrisphAdvanceReport` whose `size` is set.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_advance(
    s: *mut MrisphSolver,
    t_end: f64,
    options: *const MrisphAdvanceOptions,
    report: *mut MrisphAdvanceReport,
) -> c_int {
    let mut written: Option<MrisphAdvanceReport> = None;
    let mut report_ok = false;
    let status = guard("mrisph_solver_advance", || {
        if !report.is_null() {
            // SAFETY: non-null; `size` is the first member, readable by contract.
            unsafe {
                caller_struct_size(
                    std::ptr::addr_of!((*report).size),
                    "MrisphAdvanceReport",
                    &[size_of::<MrisphAdvanceReport>()],
                )?
            };
            report_ok = true;
        }
        written = Some(c_report(&AdvanceReport::empty(f64::NAN), MRISPH_OK));
        // SAFETY: by contract. The handle is borrowed afresh for each step and no borrow is
        // held while `on_step` runs, which reads the solver through the same handle.
        let h = unsafe { handles::get::<MrisphSolver>(handles::Kind::Solver, s)? };
        let time = dims!(&h.solver, solver => solver.time());
        written = Some(c_report(&AdvanceReport::empty(time), MRISPH_OK));
        let o = if options.is_null() {
            default_options()
        } else {
            // SAFETY: non-null; `size` is the first member, readable by contract.
            unsafe {
                caller_struct_size(
                    std::ptr::addr_of!((*options).size),
                    "MrisphAdvanceOptions",
                    &[size_of::<MrisphAdvanceOptions>()],
                )?
            };
            // SAFETY: its size says it has this layout; readable by contract.
            unsafe { options.read() }
        };
        let policy = policy(&o)?;
        let mut run = {
            // SAFETY: as above.
            let h = unsafe { handles::get(handles::Kind::Solver, s)? };
            dims!(&h.solver, solver => Advance::new(solver, t_end, &policy))?
        };
        loop {
            let retries_before = run.report().retries;
            let progress = {
                // SAFETY: as above; this borrow ends before `on_step` is called.
                let h = unsafe { handles::get_mut(handles::Kind::Solver, s)? };
                let progress = dims!(&mut h.solver, solver => run.step(solver));
                written = Some(c_report(run.report(), MRISPH_OK));
                log_progress(h, &progress, run.report(), retries_before);
                progress.map_err(|e| {
                    let r = run.report();
                    let mut failure = Failure::from(e);
                    failure.message = format!(
                        "stopped at t = {:.6e} s after {} steps ({} retries): {}",
                        r.time, r.steps, r.retries, failure.message
                    );
                    failure
                })?
            };
            match progress {
                Progress::Stopped(_) => return Ok(()),
                Progress::Stepped => {
                    if let Some(callback) = o.on_step {
                        // SAFETY: the host registered this function for these arguments.
                        if unsafe { callback(s, o.user_data) } != 0 {
                            run.stop_by_host();
                            written = Some(c_report(run.report(), MRISPH_OK));
                            return Ok(());
                        }
                    }
                }
            }
        }
    });
    if report_ok {
        if let Some(mut r) = written {
            r.status = status;
            if status != MRISPH_OK {
                r.stop = MRISPH_STOP_ERROR;
            }
            // SAFETY: checked non-null with a known size above; writable by contract.
            unsafe { report.write(r) };
        }
    }
    status
}

/// The per-step messages of `mrisph_solver_step`, and a warning for retried steps.
fn log_progress(
    h: &MrisphSolver,
    progress: &crate::error::Result<Progress>,
    report: &AdvanceReport,
    retries_before: u64,
) {
    if report.retries > retries_before {
        h.log(MRISPH_LOG_WARNING, || {
            format!(
                "step at t = {:.6e} s refused by the CFL guard and retried {} times",
                report.time,
                report.retries - retries_before
            )
        });
    }
    match progress {
        Ok(Progress::Stepped) => {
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
                    st.steps,
                    dims!(&h.solver, solver => solver.time()),
                    st.last_ppe_iterations,
                    st.last_ppe_residual
                )
            });
        }
        Ok(Progress::Stopped(_)) => {}
        Err(e) => h.log(MRISPH_LOG_ERROR, || {
            format!(
                "step at t = {:.6e} s failed: {e}",
                dims!(&h.solver, solver => solver.time())
            )
        }),
    }
}
