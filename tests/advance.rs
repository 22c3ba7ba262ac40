//! The stepping loop (`Solver::advance`, `mrisph_solver_advance`) against independent facts:
//! the steps a hand-written loop takes, the step count to an end time, the retry and blow-up
//! rules as documented, the host's stop, atomic failures; and the C ABI's size checks,
//! defaults and argument checks.

mod common;

use std::ffi::{c_int, c_void};
use std::ops::ControlFlow;
use std::ptr::{null, null_mut};

use common::{c_state, c_taylor_green, expect_status as expect, state_bits};
use mrisph::ffi::*;
use mrisph::layout::band_layout;
use mrisph::step::{AdvancePolicy, StopReason};
use mrisph::taylor_green::TaylorGreen;
use mrisph::{Error, ParticleSet, Solver};

/// The Taylor-Green vortex at Re = 1e6 on the band layout at resolution 0.2 (1,000 particles;
/// |u| up to 1 m/s, no body force: the suggested step is the CFL limit).
fn tg_solver() -> Solver {
    let (pos, spacing) = band_layout(0.05, 0.025, 0.0);
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    TaylorGreen::RE_1E6.solver(&p).unwrap()
}

fn no_host(_: &Solver) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// The default policy with some fields changed (the policy is `#[non_exhaustive]`).
fn policy_with(change: impl FnOnce(&mut AdvancePolicy)) -> AdvancePolicy {
    let mut policy = AdvancePolicy::default();
    change(&mut policy);
    policy
}

/// A fixed step lands on t_end exactly in ceil((t_end - t) / dt) steps, the last one shortened
/// to the remainder, and every step is the one a hand-written loop takes (bitwise).
#[test]
fn fixed_steps_that_round_short_of_the_end_still_land_on_it() {
    // Ten steps of 3e-3 s add up to 0.029999999999999995, 3.5e-18 s short of 0.03: a remainder
    // below 1e-9 of the step is rounding, not an eleventh step, and the time is set to t_end.
    let mut s = tg_solver();
    let report = s
        .advance(0.03, &AdvancePolicy::fixed(3e-3), no_host)
        .unwrap();
    assert_eq!(report.stop, StopReason::ReachedEnd);
    assert_eq!(report.steps, 10);
    assert_eq!((s.time(), report.time), (0.03, 0.03));
    let mut by_hand = tg_solver();
    for _ in 0..10 {
        by_hand.step(3e-3).unwrap();
    }
    assert_eq!(by_hand.time(), 0.029999999999999995);
}

/// A step too short to change the time (below half an ulp of it) is refused: the loop would
/// never end.
#[test]
fn a_step_that_does_not_advance_the_time_is_refused() {
    let mut s = tg_solver();
    s.step(3.75e-3).unwrap();
    let before = state_bits(&s);
    let e = s
        .advance(1.0, &AdvancePolicy::fixed(1e-20), no_host)
        .unwrap_err();
    assert!(
        matches!(&e.error, Error::InvalidArgument(m) if m.contains("does not change the time")),
        "{e}"
    );
    assert_eq!(e.report.steps, 0);
    assert_eq!(state_bits(&s), before);
}

/// A fixed step lands on t_end exactly in ceil((t_end - t) / dt) steps, the last one shortened
/// to the remainder, and every step is the one a hand-written loop takes (bitwise).
#[test]
fn fixed_step_lands_on_the_end_time_in_ceil_steps() {
    let dt = 3.75e-3;
    let t_end = 0.01; // 2 full steps and 0.0025
    let mut s = tg_solver();
    let report = s
        .advance(t_end, &AdvancePolicy::fixed(dt), no_host)
        .unwrap();
    assert_eq!(report.stop, StopReason::ReachedEnd);
    assert_eq!(report.steps, (t_end / dt).ceil() as u64);
    assert_eq!(report.steps, 3);
    assert_eq!(s.time(), t_end);
    assert_eq!(report.time, t_end);
    assert_eq!(report.retries, 0);
    assert_eq!(report.max_dt, dt);
    let mut by_hand = tg_solver();
    by_hand.step(dt).unwrap();
    by_hand.step(dt).unwrap();
    let last = t_end - by_hand.time();
    by_hand.step(last).unwrap();
    assert_eq!(report.min_dt, last);
    assert_eq!(report.last_dt, last);
    assert_eq!(state_bits(&s), state_bits(&by_hand));
    // At t_end already: no step, reached.
    let again = s
        .advance(t_end, &AdvancePolicy::fixed(dt), no_host)
        .unwrap();
    assert_eq!((again.steps, again.stop), (0, StopReason::ReachedEnd));
}

/// The suggested step is `suggest_dt(cfl)` before every step (bitwise the loop the dam-break
/// driver wrote), and the report's smallest and largest steps are those steps'.
#[test]
fn suggested_steps_are_the_hand_written_loop() {
    let mut s = tg_solver();
    let policy = policy_with(|p| {
        p.max_steps = Some(4);
    });
    let mut seen = Vec::new();
    let report = s
        .advance(1.0, &policy, |solver| {
            seen.push(solver.time());
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(report.stop, StopReason::MaxSteps);
    assert_eq!((report.steps, seen.len()), (4, 4));
    let mut by_hand = tg_solver();
    let (mut min_dt, mut max_dt, mut first) = (f64::INFINITY, 0.0f64, None);
    for (k, &t_seen) in seen.iter().enumerate() {
        let dt = by_hand.suggest_dt(0.2).unwrap();
        first.get_or_insert(dt);
        min_dt = min_dt.min(dt);
        max_dt = max_dt.max(dt);
        by_hand.step(dt).unwrap();
        assert_eq!(t_seen, by_hand.time(), "the host saw step {k}");
    }
    assert_eq!(state_bits(&s), state_bits(&by_hand));
    assert_eq!((report.min_dt, report.max_dt), (min_dt, max_dt));
    assert_eq!(report.reference_dt, first.unwrap());
    // The Taylor-Green speed is 1 m/s at most and decays slowly: the CFL step is about
    // 0.2 d_min / 1 = 5e-3 s (measured min 5.0e-3, max 5.0e-3).
    assert!((4.9e-3..5.2e-3).contains(&report.min_dt), "{report:?}");
}

/// A step the CFL guard refuses is retried at retry_factor times the step: with the guard at
/// 0.15 the suggested step at CFL 0.2 is refused and its half (CFL about 0.1) accepted, with
/// the guard at 0.06 it takes two halvings. Each refused try changed nothing: the run equals
/// hand-written steps of the accepted lengths.
#[test]
fn refused_steps_are_retried_at_a_fraction_of_the_step() {
    for (max_cfl, halvings) in [(0.15, 1u32), (0.06, 2)] {
        let mut s = tg_solver();
        s.set_settings({
            let mut settings = *s.settings();
            settings.max_cfl = max_cfl;
            settings
        })
        .unwrap();
        let dt0 = s.suggest_dt(0.2).unwrap();
        let policy = policy_with(|p| {
            p.max_steps = Some(3);
        });
        let report = s.advance(1.0, &policy, no_host).unwrap();
        assert_eq!(report.steps, 3);
        assert_eq!(report.retries, 3 * halvings as u64, "{report:?}");
        assert_eq!(s.stats().failed_steps, 3 * halvings as u64);
        // The first step is the largest suggestion (the vortex decays): dt0 / 2^k exactly.
        assert_eq!(report.max_dt, dt0 / 2f64.powi(halvings as i32));
        let mut by_hand = tg_solver();
        by_hand
            .set_settings({
                let mut settings = *by_hand.settings();
                settings.max_cfl = max_cfl;
                settings
            })
            .unwrap();
        let mut min_dt = f64::INFINITY;
        for _ in 0..3 {
            let dt = by_hand.suggest_dt(0.2).unwrap() / 2f64.powi(halvings as i32);
            min_dt = min_dt.min(dt);
            by_hand.step(dt).unwrap();
        }
        assert_eq!(report.min_dt, min_dt);
        assert_eq!(state_bits(&s), state_bits(&by_hand));
    }
}

/// When the retries run out, the run fails with the guard's error, the report counts the
/// tries, and the solver is bitwise at its last accepted step.
#[test]
fn a_step_refused_after_its_retries_fails_and_changes_nothing() {
    let mut s = tg_solver();
    s.step(5e-3).unwrap();
    s.set_settings({
        let mut settings = *s.settings();
        settings.max_cfl = 0.06;
        settings
    })
    .unwrap();
    let before = state_bits(&s);
    let policy = policy_with(|p| {
        p.max_retries = 1;
    });
    let e = s.advance(1.0, &policy, no_host).unwrap_err();
    assert!(
        matches!(e.error, Error::TimeStepTooLarge { limit, .. } if limit == 0.06),
        "{e}"
    );
    assert_eq!(e.report.stop, StopReason::Error);
    assert_eq!((e.report.steps, e.report.retries), (0, 1));
    assert_eq!(e.report.time, s.time());
    assert_eq!(state_bits(&s), before);
    // An error other than the guard's is not retried: the PPE's iteration limit.
    s.set_settings({
        let mut settings = *s.settings();
        settings.max_cfl = 1.0;
        settings.ppe_max_iterations = 1;
        settings
    })
    .unwrap();
    let e = s
        .advance(1.0, &AdvancePolicy::default(), no_host)
        .unwrap_err();
    assert!(matches!(e.error, Error::PpeNotConverged { .. }), "{e}");
    assert_eq!(e.report.retries, 0);
    assert_eq!(state_bits(&s), before);
}

/// A suggested step below blow_up_fraction of the reference stops the run before any step;
/// at the reference just below dt / fraction it does not.
#[test]
fn blow_up_stops_when_the_suggested_step_falls_below_the_fraction() {
    let mut s = tg_solver();
    let dt = s.suggest_dt(0.2).unwrap();
    let before = state_bits(&s);
    let policy = policy_with(|p| {
        p.reference_dt = Some(dt / 1e-3 * 1.001);
    });
    let report = s.advance(1.0, &policy, no_host).unwrap();
    assert_eq!(report.stop, StopReason::BlownUp);
    assert_eq!(report.steps, 0);
    assert_eq!(report.suggested_dt, dt);
    assert_eq!(report.reference_dt, dt / 1e-3 * 1.001);
    assert_eq!(state_bits(&s), before);
    let policy = policy_with(|p| {
        p.reference_dt = Some(dt / 1e-3 * 0.999);
        p.max_steps = Some(1);
    });
    let report = s.advance(1.0, &policy, no_host).unwrap();
    assert_eq!((report.stop, report.steps), (StopReason::MaxSteps, 1));
    // Switched off (fraction 0): no blow-up whatever the reference.
    let policy = policy_with(|p| {
        p.reference_dt = Some(1e9);
        p.blow_up_fraction = 0.0;
        p.max_steps = Some(1);
    });
    let report = s.advance(1.0, &policy, no_host).unwrap();
    assert_eq!(report.stop, StopReason::MaxSteps);
}

/// The host's Break stops the run after the step it was called for.
#[test]
fn the_host_stops_the_run() {
    let mut s = tg_solver();
    let mut calls = 0;
    let report = s
        .advance(1.0, &AdvancePolicy::fixed(2e-3), |_| {
            calls += 1;
            if calls == 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert_eq!((report.stop, report.steps, calls), (StopReason::Host, 2, 2));
    let mut by_hand = tg_solver();
    by_hand.step(2e-3).unwrap();
    by_hand.step(2e-3).unwrap();
    assert_eq!(state_bits(&s), state_bits(&by_hand));
}

/// Out-of-range arguments fail before any step.
#[test]
fn bad_arguments_fail_before_any_step() {
    let mut s = tg_solver();
    s.step(2e-3).unwrap();
    let before = state_bits(&s);
    let bad = [
        (1e-3, AdvancePolicy::default(), "before the solver's time"),
        (f64::NAN, AdvancePolicy::default(), "finite"),
        (f64::INFINITY, AdvancePolicy::default(), "finite"),
        (
            1.0,
            policy_with(|p| {
                p.cfl = 0.0;
            }),
            "CFL",
        ),
        (1.0, AdvancePolicy::fixed(-1.0), "fixed time step"),
        (1.0, policy_with(|p| p.max_retries = 65), "max retries"),
        (
            1.0,
            policy_with(|p| {
                p.retry_factor = 1.0;
            }),
            "retry factor",
        ),
        (
            1.0,
            policy_with(|p| {
                p.blow_up_fraction = f64::NAN;
            }),
            "blow-up fraction",
        ),
    ];
    for (t_end, policy, needle) in bad {
        let e = s.advance(t_end, &policy, no_host).unwrap_err();
        assert!(
            matches!(&e.error, Error::InvalidArgument(m) if m.contains(needle)),
            "{e}"
        );
        assert_eq!((e.report.steps, e.report.stop), (0, StopReason::Error));
        assert_eq!(state_bits(&s), before);
    }
}

/// The C ABI's options: size checks, defaults.
#[test]
fn c_options_are_size_checked_and_defaulted() {
    // SAFETY: pointers to live locals; NULL is a documented error.
    unsafe {
        expect(
            mrisph_advance_options_default(null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "options",
        );
        let mut o: MrisphAdvanceOptions = std::mem::zeroed();
        o.size = 8;
        o.cfl = 7.0;
        expect(
            mrisph_advance_options_default(&mut o),
            MRISPH_ERROR_BUFFER_SIZE,
            "sizeof(MrisphAdvanceOptions)",
        );
        assert_eq!(o.cfl, 7.0, "a refused call wrote the options");
        o.size = std::mem::size_of::<MrisphAdvanceOptions>();
        assert_eq!(mrisph_advance_options_default(&mut o), MRISPH_OK);
        let p = AdvancePolicy::default();
        assert_eq!(
            (o.cfl, o.fixed_dt, o.max_retries, o.retry_factor),
            (0.2, 0.0, 3, 0.5)
        );
        assert_eq!(
            (o.blow_up_fraction, o.reference_dt, o.max_steps),
            (1e-3, 0.0, 0)
        );
        assert_eq!((p.cfl, p.blow_up_fraction), (o.cfl, o.blow_up_fraction));
        assert!(o.on_step.is_none() && o.user_data.is_null());
    }
}

unsafe extern "C" fn stop_at_third(s: *const MrisphSolver, user_data: *mut c_void) -> c_int {
    // SAFETY: the test passes a pointer to a live counter; `s` is the live solver.
    let calls = unsafe { &mut *(user_data as *mut u32) };
    *calls += 1;
    let mut t = 0.0;
    // SAFETY: reading the solver through its handle is what the callback may do.
    assert_eq!(unsafe { mrisph_solver_time(s, &mut t) }, MRISPH_OK);
    (*calls == 3) as c_int
}

fn c_report() -> MrisphAdvanceReport {
    // SAFETY: a plain-data struct; zero is a valid bit pattern for every field.
    let mut r: MrisphAdvanceReport = unsafe { std::mem::zeroed() };
    r.size = std::mem::size_of::<MrisphAdvanceReport>();
    r
}

/// NULL options are the defaults: the steps of a hand-written loop through the ABI
/// (suggested step at CFL 0.2, the last shortened to the remainder), bitwise; the host's
/// function gets its user data and stops the run; a fixed step; max_steps.
#[test]
fn c_advance_runs_the_policy() {
    let (s, n) = c_taylor_green(0.05, 0.025, 1);
    let (by_hand, _) = c_taylor_green(0.05, 0.025, 1);
    let t_end = 0.012;
    let (mut steps, mut min_dt, mut max_dt, mut first) = (0u64, f64::INFINITY, 0.0f64, 0.0);
    // SAFETY: live handles, valid out-pointers.
    unsafe {
        loop {
            let (mut t, mut dt) = (0.0, 0.0);
            assert_eq!(mrisph_solver_time(by_hand, &mut t), MRISPH_OK);
            assert_eq!(mrisph_solver_suggest_dt(by_hand, 0.2, &mut dt), MRISPH_OK);
            if first == 0.0 {
                first = dt;
            }
            if t_end - t <= 1e-9 * dt {
                break;
            }
            let step = dt.min(t_end - t);
            assert_eq!(mrisph_solver_step(by_hand, step), MRISPH_OK);
            steps += 1;
            min_dt = min_dt.min(step);
            max_dt = max_dt.max(step);
        }
    }
    let mut r = c_report();
    // SAFETY: live handle, report sized; NULL options are documented.
    unsafe {
        assert_eq!(mrisph_solver_advance(s, t_end, null(), &mut r), MRISPH_OK);
    }
    assert_eq!((r.stop, r.status), (MRISPH_STOP_REACHED_END, MRISPH_OK));
    // 0.012 s at about 5e-3 s per step: 3 steps (measured 3, the last 2.0e-3 s).
    assert_eq!((r.steps, r.retries), (steps, 0));
    assert_eq!(steps, 3);
    assert_eq!((r.time, r.min_dt, r.max_dt), (t_end, min_dt, max_dt));
    assert_eq!(r.reference_dt, first);
    assert_eq!(c_state(s, n), c_state(by_hand, n));
    // SAFETY: a live handle.
    unsafe { mrisph_solver_destroy(by_hand) };

    // A fixed step and the host's stop after its third call.
    let mut calls = 0u32;
    // SAFETY: zeroed, then the library's defaults.
    let mut o: MrisphAdvanceOptions = unsafe { std::mem::zeroed() };
    o.size = std::mem::size_of::<MrisphAdvanceOptions>();
    // SAFETY: sized options.
    assert_eq!(unsafe { mrisph_advance_options_default(&mut o) }, MRISPH_OK);
    o.fixed_dt = 1e-3;
    o.on_step = Some(stop_at_third);
    o.user_data = &mut calls as *mut u32 as *mut c_void;
    let mut r = c_report();
    // SAFETY: live handle, sized options and report; the callback's user data outlives the call.
    unsafe {
        assert_eq!(mrisph_solver_advance(s, 1.0, &o, &mut r), MRISPH_OK);
    }
    assert_eq!((r.stop, r.steps, calls), (MRISPH_STOP_HOST, 3, 3));
    assert_eq!((r.min_dt, r.max_dt, r.suggested_dt), (1e-3, 1e-3, 0.0));
    // No report at all is fine; max_steps stops it.
    o.on_step = None;
    o.max_steps = 2;
    // SAFETY: as above.
    unsafe {
        assert_eq!(mrisph_solver_advance(s, 1.0, &o, null_mut()), MRISPH_OK);
    }
    let mut st = MrisphStats::default();
    // SAFETY: a valid out-pointer.
    unsafe { assert_eq!(mrisph_solver_get_stats(s, &mut st), MRISPH_OK) };
    assert_eq!(st.steps, 3 + 5);
    // SAFETY: a live handle.
    unsafe { mrisph_solver_destroy(s) };
}

/// Bad arguments through the C ABI: NULL or dead handles, unknown sizes, bad t_end and
/// options; the report is written on failure (stop MRISPH_STOP_ERROR with the status), and
/// the state is unchanged.
#[test]
fn c_advance_refuses_bad_arguments() {
    let (s, n) = c_taylor_green(0.05, 0.025, 1);
    common::c_steps(s, 1, 2e-3);
    let before = c_state(s, n);
    // SAFETY: live handle, sized structs; every bad input is documented.
    unsafe {
        let mut r = c_report();
        expect(
            mrisph_solver_advance(null_mut(), 1.0, null(), &mut r),
            MRISPH_ERROR_NULL_POINTER,
            "solver handle",
        );
        assert_eq!(
            (r.stop, r.status),
            (MRISPH_STOP_ERROR, MRISPH_ERROR_NULL_POINTER)
        );
        let mut r = c_report();
        for (t_end, needle) in [(1e-3, "before the solver's time"), (f64::NAN, "finite")] {
            expect(
                mrisph_solver_advance(s, t_end, null(), &mut r),
                MRISPH_ERROR_INVALID_ARGUMENT,
                needle,
            );
            assert_eq!(
                (r.stop, r.status),
                (MRISPH_STOP_ERROR, MRISPH_ERROR_INVALID_ARGUMENT)
            );
            assert_eq!((r.steps, r.time), (0, 2e-3));
        }
        let mut o: MrisphAdvanceOptions = std::mem::zeroed();
        o.size = std::mem::size_of::<MrisphAdvanceOptions>();
        assert_eq!(mrisph_advance_options_default(&mut o), MRISPH_OK);
        for (field, needle) in [
            (0, "max_retries"),
            (1, "CFL"),
            (2, "retry factor"),
            (3, "fixed time step"),
            (4, "reference time step"),
        ] {
            let mut bad = o;
            match field {
                0 => bad.max_retries = -1,
                1 => bad.cfl = 1.5,
                2 => bad.retry_factor = 0.0,
                3 => bad.fixed_dt = f64::NAN,
                _ => bad.reference_dt = -1.0,
            }
            expect(
                mrisph_solver_advance(s, 1.0, &bad, &mut r),
                MRISPH_ERROR_INVALID_ARGUMENT,
                needle,
            );
        }
        let mut wrong = o;
        wrong.size = 0;
        expect(
            mrisph_solver_advance(s, 1.0, &wrong, &mut r),
            MRISPH_ERROR_BUFFER_SIZE,
            "MrisphAdvanceOptions.size",
        );
        // A report of an unknown size is refused and not written.
        let mut r = c_report();
        r.size += 8;
        r.steps = 77;
        expect(
            mrisph_solver_advance(s, 1.0, &o, &mut r),
            MRISPH_ERROR_BUFFER_SIZE,
            "MrisphAdvanceReport.size",
        );
        assert_eq!(r.steps, 77);
        // A refused step after its retries: the guard at 0.06 with one retry.
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_MAX_CFL, 0.06),
            MRISPH_OK
        );
        o.max_retries = 1;
        let mut r = c_report();
        expect(
            mrisph_solver_advance(s, 1.0, &o, &mut r),
            MRISPH_ERROR_TIME_STEP,
            "stopped at t = 2.000000e-3 s after 0 steps (1 retries)",
        );
        assert_eq!(
            (r.stop, r.status, r.retries),
            (MRISPH_STOP_ERROR, MRISPH_ERROR_TIME_STEP, 1)
        );
        assert_eq!(c_state(s, n), before);
        mrisph_solver_destroy(s);
        // A destroyed handle.
        expect(
            mrisph_solver_advance(s, 1.0, null(), null_mut()),
            MRISPH_ERROR_INVALID_HANDLE,
            "not a live handle",
        );
    }
}

/// Messages collected by the test's log callback.
static LOG: std::sync::Mutex<Vec<(i32, String)>> = std::sync::Mutex::new(Vec::new());

unsafe extern "C" fn collect(level: i32, message: *const std::ffi::c_char, _user: *mut c_void) {
    // SAFETY: the library passes a valid NUL-terminated message.
    let text = unsafe { std::ffi::CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    LOG.lock().unwrap().push((level, text));
}

/// Through the ABI the loop logs as `mrisph_solver_step` does: a line per accepted step at
/// MRISPH_LOG_INFO, a warning for a step it retried, the error that stopped it.
#[test]
fn c_advance_logs_every_step_and_its_retries() {
    let (s, _) = c_taylor_green(0.05, 0.025, 1);
    // SAFETY: live handle, sized structs; the callback stays valid for the whole test.
    unsafe {
        assert_eq!(
            mrisph_solver_set_log_callback(s, Some(collect), null_mut(), MRISPH_LOG_INFO),
            MRISPH_OK
        );
        // The guard at 0.15 refuses the suggested step at CFL 0.2 and accepts its half.
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_MAX_CFL, 0.15),
            MRISPH_OK
        );
        let mut o: MrisphAdvanceOptions = std::mem::zeroed();
        o.size = std::mem::size_of::<MrisphAdvanceOptions>();
        assert_eq!(mrisph_advance_options_default(&mut o), MRISPH_OK);
        o.max_steps = 2;
        let mut r = c_report();
        assert_eq!(mrisph_solver_advance(s, 1.0, &o, &mut r), MRISPH_OK);
        assert_eq!((r.steps, r.retries, r.stop), (2, 2, MRISPH_STOP_MAX_STEPS));
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_MAX_ITERATIONS, 1.0),
            MRISPH_OK
        );
        expect(
            mrisph_solver_advance(s, 1.0, &o, &mut r),
            MRISPH_ERROR_SOLVER,
            "after 0 steps (1 retries)",
        );
        mrisph_solver_destroy(s);
    }
    let log = LOG.lock().unwrap();
    let levels: Vec<i32> = log.iter().map(|l| l.0).collect();
    assert_eq!(
        levels,
        [
            MRISPH_LOG_WARNING,
            MRISPH_LOG_INFO,
            MRISPH_LOG_WARNING,
            MRISPH_LOG_INFO,
            MRISPH_LOG_WARNING,
            MRISPH_LOG_ERROR
        ],
        "{log:?}"
    );
    assert!(log[0].1.contains("retried 1 times"), "{}", log[0].1);
    assert!(
        log[1].1.contains("step 1") && log[1].1.contains("PPE"),
        "{}",
        log[1].1
    );
    assert!(log[5].1.contains("did not converge"), "{}", log[5].1);
}
