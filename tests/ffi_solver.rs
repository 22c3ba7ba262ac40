//! The solver's C ABI: bad input gives documented statuses and messages; a failing step leaves
//! every field as it was; fields round-trip in insertion order.

mod common;

use std::ffi::CStr;
use std::ptr::{null, null_mut};

use common::{c_state as all_fields, c_taylor_green, expect_status as expect};
use mrisph::ffi::*;

/// A periodic Taylor-Green solver on the band layout at resolution 0.2 (1,000 particles).
fn tg_solver() -> (*mut MrisphSolver, usize) {
    c_taylor_green(0.05, 0.025, 1)
}

#[test]
fn creation_errors() {
    let mut s = null_mut();
    // SAFETY: NULLs are documented errors.
    unsafe {
        expect(
            mrisph_solver_create(null(), &mut s),
            MRISPH_ERROR_NULL_POINTER,
            "particle set handle",
        );
        assert!(s.is_null());
        let mut p = null_mut();
        assert_eq!(mrisph_particles_create(&mut p), MRISPH_OK);
        expect(
            mrisph_solver_create(p, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "out",
        );
        expect(
            mrisph_solver_create(p, &mut s),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "empty",
        );
        assert!(s.is_null());
        mrisph_particles_destroy(p);
        mrisph_solver_destroy(null_mut());
    }
}

#[test]
fn parameters_fields_and_modes_are_validated() {
    let (s, n) = tg_solver();
    let before = all_fields(s, n);
    // SAFETY: live handle, buffers sized as passed, NULLs documented.
    unsafe {
        expect(
            mrisph_solver_set_mr_mode(s, 9),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "unknown MR mode 9",
        );
        expect(
            mrisph_solver_set_mr_mode(null_mut(), 0),
            MRISPH_ERROR_NULL_POINTER,
            "solver handle",
        );
        expect(
            mrisph_solver_set_parameter(s, 999, 1.0),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "unknown parameter 999",
        );
        let bad = [
            (
                MRISPH_PARAM_DENSITY,
                -1.0,
                "density rho0 in kg/m^3): -1 is not in (0, inf)",
            ),
            (MRISPH_PARAM_DENSITY, f64::NAN, "NaN is not in"),
            (MRISPH_PARAM_VISCOSITY, -1e-3, "MRISPH_PARAM_VISCOSITY"),
            (
                MRISPH_PARAM_GRAVITY_X,
                f64::INFINITY,
                "MRISPH_PARAM_GRAVITY_X",
            ),
            (MRISPH_PARAM_PPE_TOLERANCE, 2.0, "not in (0, 1)"),
            (
                MRISPH_PARAM_PPE_MAX_ITERATIONS,
                0.0,
                "whole number in [1, 1000000000]",
            ),
            (MRISPH_PARAM_PPE_MAX_ITERATIONS, 2.5, "whole number"),
            (
                MRISPH_PARAM_SHIFTING_COEFFICIENT,
                -2.0,
                "MRISPH_PARAM_SHIFTING_COEFFICIENT",
            ),
            (
                MRISPH_PARAM_SMOOTHING_RATIO,
                3.0,
                "smoothing ratio k = h / d): 3 is not in [1, 2]",
            ),
            (
                MRISPH_PARAM_SHIFTING_SMOOTHING,
                7.0,
                "7 is not one of the codes MRISPH_SMOOTHING_MODE 0",
            ),
            (MRISPH_PARAM_SOURCE_FORM, 0.5, "not one of the codes"),
            (MRISPH_PARAM_PPE_SOLVER, 5.0, "MRISPH_PPE_BICGSTAB_AMG 2"),
            (MRISPH_PARAM_TAYLOR_WEIGHT, 3.0, "MRISPH_WEIGHT_OVER_R 1"),
            (MRISPH_PARAM_MAX_CONDITION, 0.5, "condition number"),
            (
                MRISPH_PARAM_SHIFTING_GLOBAL_SPEED,
                2.0,
                "not 0 (off) or 1 (on)",
            ),
        ];
        for (param, value, needle) in bad {
            expect(
                mrisph_solver_set_parameter(s, param, value),
                MRISPH_ERROR_INVALID_ARGUMENT,
                needle,
            );
        }
        let mut v = 0.0;
        assert_eq!(
            mrisph_solver_get_parameter(s, MRISPH_PARAM_DENSITY, &mut v),
            MRISPH_OK
        );
        assert_eq!(v, 1000.0);
        assert_eq!(
            mrisph_solver_get_parameter(s, MRISPH_PARAM_SHIFTING_OWN_SCALE, &mut v),
            MRISPH_OK
        );
        assert_eq!(v, 0.0);
        assert_eq!(
            mrisph_solver_get_parameter(s, MRISPH_PARAM_SEPARATION_COEFFICIENT, &mut v),
            MRISPH_OK
        );
        assert_eq!(v, 0.5);
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_SOLVER, 1.0),
            MRISPH_OK
        );
        assert_eq!(
            mrisph_solver_get_parameter(s, MRISPH_PARAM_PPE_SOLVER, &mut v),
            MRISPH_OK
        );
        assert_eq!(v, 1.0);
        assert_eq!(
            mrisph_solver_set_int_parameter(s, MRISPH_PARAM_PPE_SOLVER, MRISPH_PPE_BICGSTAB_JACOBI),
            MRISPH_OK
        );
        let mut code = -1;
        assert_eq!(
            mrisph_solver_get_int_parameter(s, MRISPH_PARAM_PPE_SOLVER, &mut code),
            MRISPH_OK
        );
        assert_eq!(code, MRISPH_PPE_BICGSTAB_JACOBI);
        assert_eq!(
            mrisph_solver_get_int_parameter(s, MRISPH_PARAM_PPE_MAX_ITERATIONS, &mut code),
            MRISPH_OK
        );
        assert_eq!(code, 2000);
        expect(
            mrisph_solver_get_parameter(s, -3, &mut v),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "unknown parameter -3",
        );
        expect(
            mrisph_solver_get_parameter(s, 0, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "value",
        );

        let mut len = 0;
        expect(
            mrisph_solver_field_len(s, 42, &mut len),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "unknown field 42",
        );
        assert_eq!(
            mrisph_solver_field_len(s, MRISPH_FIELD_VELOCITY, &mut len),
            MRISPH_OK
        );
        assert_eq!(len, 2 * n);
        let mut buf = vec![0.0; 2 * n];
        expect(
            mrisph_solver_get_field(s, MRISPH_FIELD_VELOCITY, buf.as_mut_ptr(), 2 * n - 1),
            MRISPH_ERROR_BUFFER_SIZE,
            "needs exactly",
        );
        expect(
            mrisph_solver_get_field(s, MRISPH_FIELD_VELOCITY, null_mut(), 2 * n),
            MRISPH_ERROR_NULL_POINTER,
            "out",
        );
        expect(
            mrisph_solver_set_field(s, MRISPH_FIELD_SPACING, buf.as_ptr(), n),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "read only",
        );
        expect(
            mrisph_solver_set_field(s, MRISPH_FIELD_PRESSURE, buf.as_ptr(), n + 1),
            MRISPH_ERROR_BUFFER_SIZE,
            "needs exactly",
        );
        buf[7] = f64::NAN;
        expect(
            mrisph_solver_set_field(s, MRISPH_FIELD_VELOCITY, buf.as_ptr(), 2 * n),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "particle 3",
        );
        buf[7] = 0.0;
        expect(
            mrisph_solver_set_field(s, MRISPH_FIELD_DENSITY, buf.as_ptr(), n),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "read only",
        );
        // The typed setters: integral parameters only.
        let mut code = 0;
        expect(
            mrisph_solver_set_int_parameter(s, MRISPH_PARAM_DENSITY, 2),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "real-valued",
        );
        expect(
            mrisph_solver_get_int_parameter(s, MRISPH_PARAM_VISCOSITY, &mut code),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "real-valued",
        );
        expect(
            mrisph_solver_set_int_parameter(s, MRISPH_PARAM_PPE_SOLVER, 9),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "not one of the codes",
        );
        expect(
            mrisph_solver_get_int_parameter(s, MRISPH_PARAM_PPE_SOLVER, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "value",
        );
        for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            expect(
                mrisph_solver_step(s, dt),
                MRISPH_ERROR_INVALID_ARGUMENT,
                "time step",
            );
        }
        expect(
            mrisph_solver_step(null_mut(), 1e-3),
            MRISPH_ERROR_NULL_POINTER,
            "solver handle",
        );
        expect(
            mrisph_solver_time(s, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "t is NULL",
        );
        expect(
            mrisph_solver_get_stats(s, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "out",
        );
        expect(
            mrisph_solver_set_threads(s, 1 << 20),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "limit",
        );
    }
    assert_eq!(
        all_fields(s, n),
        before,
        "a rejected call changed the solver"
    );
    // SAFETY: live handle.
    unsafe { mrisph_solver_destroy(s) };
}

/// A step that fails (iteration limit 1) returns MRISPH_ERROR_SOLVER and leaves every field
/// bitwise as before; with the limit restored the same step succeeds, and the stats say so.
#[test]
fn failed_step_is_atomic_through_the_abi() {
    let (s, n) = tg_solver();
    // SAFETY: live handle, valid pointers.
    unsafe {
        assert_eq!(mrisph_solver_set_threads(s, 2), MRISPH_OK);
        assert_eq!(mrisph_solver_step(s, 3.75e-3), MRISPH_OK);
        let before = all_fields(s, n);
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_MAX_ITERATIONS, 1.0),
            MRISPH_OK
        );
        expect(
            mrisph_solver_step(s, 3.75e-3),
            MRISPH_ERROR_SOLVER,
            "did not converge",
        );
        assert_eq!(all_fields(s, n), before);
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_MAX_ITERATIONS, 2000.0),
            MRISPH_OK
        );
        assert_eq!(mrisph_solver_step(s, 3.75e-3), MRISPH_OK);
        // A size the library does not know (a layout of another version) is refused and the
        // struct is left untouched, bit for bit.
        for size in [0, std::mem::size_of::<MrisphStats>() - 8, 1 << 20] {
            let mut st = MrisphStats {
                size,
                steps: 77,
                energy_shifting: -3.5,
                ..MrisphStats::default()
            };
            let untouched = st;
            expect(
                mrisph_solver_get_stats(s, &mut st),
                MRISPH_ERROR_BUFFER_SIZE,
                "set it to sizeof(MrisphStats)",
            );
            assert_eq!(format!("{st:?}"), format!("{untouched:?}"));
        }
        let mut st = MrisphStats::default();
        assert_eq!(mrisph_solver_get_stats(s, &mut st), MRISPH_OK);
        assert_eq!(st.size, std::mem::size_of::<MrisphStats>());
        assert_eq!((st.steps, st.failed_steps), (2, 1));
        assert!(st.total_ppe_iterations > 0 && st.last_ppe_residual <= 1e-8);
        assert!(st.time_ppe_solve > 0.0 && st.time_prediction > 0.0 && st.time_shifting > 0.0);
        assert!(
            (st.time_correction
                - (st.time_ppe_build + st.time_ppe_solve + st.time_pressure_gradient))
                .abs()
                < 1e-12
        );
        assert!(st.last_ppe_nonzeros > 0);
        let mut t = 0.0;
        assert_eq!(mrisph_solver_time(s, &mut t), MRISPH_OK);
        assert!((t - 7.5e-3).abs() < 1e-15);
        mrisph_solver_destroy(s);
    }
}

/// Fields come back in the order the particles were added; spacing and h = k d are read back.
#[test]
fn fields_round_trip() {
    let (s, n) = tg_solver();
    let (pos, spacing) = mrisph::layout::band_layout(0.05, 0.025, 0.0);
    // SAFETY: live handle, buffers sized as passed.
    unsafe {
        let mut buf = vec![0.0; 2 * n];
        assert_eq!(
            mrisph_solver_get_field(s, MRISPH_FIELD_POSITION, buf.as_mut_ptr(), 2 * n),
            MRISPH_OK
        );
        assert_eq!(buf, pos);
        let mut d = vec![0.0; n];
        assert_eq!(
            mrisph_solver_get_field(s, MRISPH_FIELD_SPACING, d.as_mut_ptr(), n),
            MRISPH_OK
        );
        assert_eq!(d, spacing);
        assert_eq!(
            mrisph_solver_get_field(s, MRISPH_FIELD_SMOOTHING_LENGTH, d.as_mut_ptr(), n),
            MRISPH_OK
        );
        assert!(d
            .iter()
            .zip(&spacing)
            .all(|(h, s)| (h - 1.3 * s).abs() < 1e-15));
        let p: Vec<f64> = (0..n).map(|i| i as f64).collect();
        assert_eq!(
            mrisph_solver_set_field(s, MRISPH_FIELD_PRESSURE, p.as_ptr(), n),
            MRISPH_OK
        );
        assert_eq!(
            mrisph_solver_get_field(s, MRISPH_FIELD_PRESSURE, d.as_mut_ptr(), n),
            MRISPH_OK
        );
        assert_eq!(d, p);
        mrisph_solver_destroy(s);
    }
}

/// Positions read back from a periodic set are wrapped into the box, through the solver and the
/// particle set alike; the solver keeps what it was given (the next step starts from it).
#[test]
fn periodic_positions_are_read_back_wrapped() {
    let (s, n) = tg_solver();
    let (pos, _) = mrisph::layout::band_layout(0.05, 0.025, 0.0);
    // Move every particle by whole and half box lengths, in both directions.
    let shifted: Vec<f64> = pos
        .iter()
        .enumerate()
        .map(|(k, &c)| c + [1.0, -2.0, 3.0, -1.0][k % 4])
        .collect();
    // SAFETY: live handle, buffers sized as passed.
    unsafe {
        assert_eq!(
            mrisph_solver_set_field(s, MRISPH_FIELD_POSITION, shifted.as_ptr(), 2 * n),
            MRISPH_OK
        );
        let mut back = vec![0.0; 2 * n];
        assert_eq!(
            mrisph_solver_get_field(s, MRISPH_FIELD_POSITION, back.as_mut_ptr(), 2 * n),
            MRISPH_OK
        );
        for (k, (&b, &p)) in back.iter().zip(&pos).enumerate() {
            assert!(
                (0.0..1.0).contains(&b),
                "coordinate {k}: {b} outside the box"
            );
            assert!((b - p).abs() < 1e-12, "coordinate {k}: {b} vs {p}");
        }
        let mut p = null_mut();
        assert_eq!(mrisph_particles_create(&mut p), MRISPH_OK);
        assert_eq!(
            mrisph_particles_add(p, n, shifted.as_ptr(), vec![0.05; n].as_ptr()),
            MRISPH_OK
        );
        assert_eq!(
            mrisph_particles_set_periodic(p, 0.0, 0.0, 1.0, 1.0),
            MRISPH_OK
        );
        let mut from_set = vec![0.0; 2 * n];
        assert_eq!(
            mrisph_particles_get_positions(p, from_set.as_mut_ptr(), 2 * n),
            MRISPH_OK
        );
        assert_eq!(from_set, back);
        // The step runs from the unwrapped positions it was given, and still succeeds.
        assert_eq!(mrisph_solver_step(s, 3.75e-3), MRISPH_OK);
        mrisph_particles_destroy(p);
        mrisph_solver_destroy(s);
    }
}

/// Messages collected by the test's log callback.
static LOG: std::sync::Mutex<Vec<(i32, String)>> = std::sync::Mutex::new(Vec::new());

unsafe extern "C" fn collect(
    level: i32,
    message: *const std::ffi::c_char,
    user_data: *mut std::ffi::c_void,
) {
    assert_eq!(user_data as usize, 0xfeed);
    // SAFETY: the library passes a valid NUL-terminated message.
    let text = unsafe { CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    LOG.lock().unwrap().push((level, text));
}

/// The log callback receives per-step information at MRISPH_LOG_INFO and the cause of a failed
/// step at MRISPH_LOG_ERROR, with the host's user data; NULL switches it off.
#[test]
fn log_callback_routes_messages() {
    let (s, _) = tg_solver();
    let user = 0xfeed as *mut std::ffi::c_void;
    // SAFETY: live handle; the callback stays valid for the whole test.
    unsafe {
        expect(
            mrisph_solver_set_log_callback(s, Some(collect), user, 9),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "log level 9",
        );
        assert_eq!(
            mrisph_solver_set_log_callback(s, Some(collect), user, MRISPH_LOG_INFO),
            MRISPH_OK
        );
        assert_eq!(mrisph_solver_step(s, 3.75e-3), MRISPH_OK);
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_MAX_ITERATIONS, 1.0),
            MRISPH_OK
        );
        assert_eq!(mrisph_solver_step(s, 3.75e-3), MRISPH_ERROR_SOLVER);
        assert_eq!(
            mrisph_solver_set_log_callback(s, None, null_mut(), MRISPH_LOG_INFO),
            MRISPH_OK
        );
        assert_eq!(mrisph_solver_step(s, 3.75e-3), MRISPH_ERROR_SOLVER);
        mrisph_solver_destroy(s);
    }
    let log = LOG.lock().unwrap();
    assert_eq!(log.len(), 2, "{log:?}");
    assert_eq!(log[0].0, MRISPH_LOG_INFO);
    assert!(
        log[0].1.contains("step 1") && log[0].1.contains("PPE"),
        "{}",
        log[0].1
    );
    assert_eq!(log[1].0, MRISPH_LOG_ERROR);
    assert!(log[1].1.contains("did not converge"), "{}", log[1].1);
}

/// A 3-D solver on a 5 x 5 x 5 lattice (spacing 0.2), non-periodic, at rest.
fn solver_3d() -> *mut MrisphSolver {
    let (mut p, mut s) = (null_mut(), null_mut());
    // SAFETY: valid out-pointers and a live handle.
    unsafe {
        assert_eq!(mrisph_particles_create_dim(3, &mut p), MRISPH_OK);
        assert_eq!(
            mrisph_particles_add_block_3d(p, MRISPH_KIND_FLUID, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.2),
            MRISPH_OK
        );
        let status = mrisph_solver_create(p, &mut s);
        assert_eq!(status, MRISPH_OK, "{}", common::last_error());
        mrisph_particles_destroy(p);
    }
    s
}

/// A 3-D solver's fields carry 3 values per particle; its dimension is read back; a checkpoint
/// keeps the dimension, and one of the other dimension is refused naming both (2-D as 3-D and
/// back), while the plain load takes the file's.
#[test]
fn three_d_fields_and_checkpoints() {
    let dir = std::env::temp_dir().join(format!("mrisph-ffi-3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = |name: &str| std::ffi::CString::new(dir.join(name).to_str().unwrap()).unwrap();
    let (p2, p3) = (path("two.ckpt"), path("three.ckpt"));
    // SAFETY: buffers as long as the lengths passed; live handles.
    unsafe {
        let s3 = solver_3d();
        let (s2, n2) = tg_solver();
        let mut dim = 0;
        assert_eq!(mrisph_solver_dim(s3, &mut dim), MRISPH_OK);
        assert_eq!(dim, 3);
        assert_eq!(mrisph_solver_dim(s2, &mut dim), MRISPH_OK);
        assert_eq!(dim, 2);
        expect(
            mrisph_solver_dim(s3, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "dim",
        );
        let mut len = 0;
        assert_eq!(
            mrisph_solver_field_len(s3, MRISPH_FIELD_VELOCITY, &mut len),
            MRISPH_OK
        );
        assert_eq!(len, 375);
        assert_eq!(
            mrisph_solver_field_len(s3, MRISPH_FIELD_PRESSURE, &mut len),
            MRISPH_OK
        );
        assert_eq!(len, 125);
        let mut buf = vec![0.0; 375];
        expect(
            mrisph_solver_set_field(s3, MRISPH_FIELD_VELOCITY, buf.as_ptr(), 250),
            MRISPH_ERROR_BUFFER_SIZE,
            "needs exactly 375",
        );
        let w: Vec<f64> = (0..375)
            .map(|k| if k % 3 == 2 { 1e-3 } else { 0.0 })
            .collect();
        assert_eq!(
            mrisph_solver_set_field(s3, MRISPH_FIELD_VELOCITY, w.as_ptr(), 375),
            MRISPH_OK
        );
        assert_eq!(
            mrisph_solver_get_field(s3, MRISPH_FIELD_VELOCITY, buf.as_mut_ptr(), 375),
            MRISPH_OK
        );
        assert_eq!(buf, w);
        assert_eq!(
            mrisph_solver_get_field(s3, MRISPH_FIELD_POSITION, buf.as_mut_ptr(), 375),
            MRISPH_OK
        );
        assert_eq!(&buf[..3], &[0.1, 0.1, 0.1]);
        assert_eq!(
            mrisph_solver_save(s3, p3.as_ptr()),
            MRISPH_OK,
            "{}",
            common::last_error()
        );
        assert_eq!(
            mrisph_solver_save(s2, p2.as_ptr()),
            MRISPH_OK,
            "{}",
            common::last_error()
        );
        let mut loaded = 0x10 as *mut MrisphSolver;
        expect(
            mrisph_solver_load_dim(p2.as_ptr(), 3, &mut loaded),
            MRISPH_ERROR_CHECKPOINT,
            "the checkpoint is 2-D, but a 3-D solver",
        );
        assert!(loaded.is_null());
        expect(
            mrisph_solver_load_dim(p3.as_ptr(), 2, &mut loaded),
            MRISPH_ERROR_CHECKPOINT,
            "the checkpoint is 3-D, but a 2-D solver",
        );
        expect(
            mrisph_solver_load_dim(p3.as_ptr(), 4, &mut loaded),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "dim = 4",
        );
        for (file, want) in [(&p2, 2), (&p3, 3)] {
            assert_eq!(mrisph_solver_load(file.as_ptr(), &mut loaded), MRISPH_OK);
            assert_eq!(mrisph_solver_dim(loaded, &mut dim), MRISPH_OK);
            assert_eq!(dim, want);
            mrisph_solver_destroy(loaded);
            assert_eq!(
                mrisph_solver_load_dim(file.as_ptr(), want, &mut loaded),
                MRISPH_OK
            );
            mrisph_solver_destroy(loaded);
        }
        assert_eq!(mrisph_solver_load(p3.as_ptr(), &mut loaded), MRISPH_OK);
        assert_eq!(
            mrisph_solver_get_field(loaded, MRISPH_FIELD_VELOCITY, buf.as_mut_ptr(), 375),
            MRISPH_OK
        );
        assert_eq!(buf, w, "the 3-D checkpoint keeps w");
        mrisph_solver_destroy(loaded);
        let _ = n2;
        mrisph_solver_destroy(s2);
        mrisph_solver_destroy(s3);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
