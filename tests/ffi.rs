//! The C ABI driven from Rust: every function with bad input returns its documented status and
//! a message, never crashes, and leaves the handle as it was.

mod common;

use std::ffi::CStr;
use std::ptr::{null, null_mut};

use common::last_error;
use mrisph::ffi::*;

/// Asserts a failing status and that the message names the function and mentions `needle`.
fn expect_failure(status: i32, expected: i32, function: &str, needle: &str) {
    assert_eq!(status, expected, "{function}: {}", last_error());
    let msg = last_error();
    assert!(
        msg.starts_with(function),
        "message {msg:?} should name {function}"
    );
    assert!(
        msg.contains(needle),
        "message {msg:?} should mention {needle:?}"
    );
}

/// A handle holding a 10 x 10 lattice of spacing 0.1.
fn lattice() -> *mut MrisphParticles {
    let mut p = null_mut();
    // SAFETY: valid out-pointer.
    assert_eq!(unsafe { mrisph_particles_create(&mut p) }, MRISPH_OK);
    let mut pos = Vec::new();
    for j in 0..10 {
        for i in 0..10 {
            pos.extend([i as f64 * 0.1, j as f64 * 0.1]);
        }
    }
    let spacing = vec![0.1; 100];
    // SAFETY: buffers of 200 and 100 doubles.
    assert_eq!(
        unsafe { mrisph_particles_add(p, 100, pos.as_ptr(), spacing.as_ptr()) },
        MRISPH_OK
    );
    p
}

fn len(p: *const MrisphParticles) -> usize {
    let mut n = usize::MAX;
    // SAFETY: live handle, valid out-pointer.
    assert_eq!(unsafe { mrisph_particles_len(p, &mut n) }, MRISPH_OK);
    n
}

#[test]
fn version_agrees_with_macros() {
    let (mut a, mut b, mut c) = (-1, -1, -1);
    // SAFETY: valid pointers.
    unsafe { mrisph_version(&mut a, &mut b, &mut c) };
    assert_eq!(
        (a, b, c),
        (
            MRISPH_VERSION_MAJOR,
            MRISPH_VERSION_MINOR,
            MRISPH_VERSION_PATCH
        )
    );
    // SAFETY: NULL pointers are documented as allowed.
    unsafe { mrisph_version(null_mut(), null_mut(), null_mut()) };
}

#[test]
fn create_and_destroy() {
    // SAFETY: NULL out-pointer and NULL handle are documented.
    unsafe {
        expect_failure(
            mrisph_particles_create(null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_create",
            "NULL",
        );
        mrisph_particles_destroy(null_mut());
    }
    let p = lattice();
    assert_eq!(len(p), 100);
    // SAFETY: live handle, destroyed once.
    unsafe { mrisph_particles_destroy(p) };
}

#[test]
fn add_rejects_bad_input_and_leaves_the_set_untouched() {
    let p = lattice();
    let good_pos = [0.5, 0.5, 0.6, 0.6];
    let good_d = [0.1, 0.1];
    let cases: Vec<(Vec<f64>, Vec<f64>, i32, &str)> = vec![
        (
            vec![f64::NAN, 0.0, 0.0, 0.0],
            good_d.to_vec(),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "particle 100",
        ),
        (
            vec![0.0, 0.0, 0.0, f64::INFINITY],
            good_d.to_vec(),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "particle 101",
        ),
        (
            good_pos.to_vec(),
            vec![0.1, 0.0],
            MRISPH_ERROR_INVALID_ARGUMENT,
            "spacing",
        ),
        (
            good_pos.to_vec(),
            vec![-0.1, 0.1],
            MRISPH_ERROR_INVALID_ARGUMENT,
            "spacing",
        ),
        (
            good_pos.to_vec(),
            vec![f64::NAN, 0.1],
            MRISPH_ERROR_INVALID_ARGUMENT,
            "spacing",
        ),
    ];
    for (pos, d, status, needle) in cases {
        // SAFETY: buffers of 2n and n doubles.
        let s = unsafe { mrisph_particles_add(p, 2, pos.as_ptr(), d.as_ptr()) };
        expect_failure(s, status, "mrisph_particles_add", needle);
        assert_eq!(len(p), 100);
    }
    // SAFETY: NULL buffers and handles are documented errors.
    unsafe {
        let s = mrisph_particles_add(p, 2, null(), good_d.as_ptr());
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_add",
            "positions",
        );
        let s = mrisph_particles_add(p, 2, good_pos.as_ptr(), null());
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_add",
            "spacing",
        );
        let s = mrisph_particles_add(null_mut(), 2, good_pos.as_ptr(), good_d.as_ptr());
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_add",
            "handle",
        );
        let s = mrisph_particles_add(p, 0, good_pos.as_ptr(), good_d.as_ptr());
        expect_failure(
            s,
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_particles_add",
            "at least 1",
        );
        let s = mrisph_particles_add(p, usize::MAX, good_pos.as_ptr(), good_d.as_ptr());
        expect_failure(s, MRISPH_ERROR_BUFFER_SIZE, "mrisph_particles_add", "large");
        let s = mrisph_particles_len(null(), null_mut());
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_len",
            "handle",
        );
        let s = mrisph_particles_len(p, null_mut());
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_len",
            "n is NULL",
        );
    }
    assert_eq!(len(p), 100);
    // SAFETY: live handle.
    unsafe { mrisph_particles_destroy(p) };
}

#[test]
fn settings_reject_out_of_range_values() {
    let p = lattice();
    // SAFETY: live handle; NULL handles are documented errors.
    unsafe {
        for k in [f64::NAN, 0.5, 2.5, f64::INFINITY] {
            let s = mrisph_particles_set_smoothing_ratio(p, k);
            expect_failure(
                s,
                MRISPH_ERROR_INVALID_ARGUMENT,
                "mrisph_particles_set_smoothing_ratio",
                "smoothing ratio",
            );
        }
        assert_eq!(mrisph_particles_set_smoothing_ratio(p, 1.5), MRISPH_OK);
        let s = mrisph_particles_set_taylor_weight(p, 7);
        expect_failure(
            s,
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_particles_set_taylor_weight",
            "unknown weight 7",
        );
        assert_eq!(
            mrisph_particles_set_taylor_weight(p, MRISPH_WEIGHT_OVER_R),
            MRISPH_OK
        );
        for c in [0.5, f64::NAN, f64::INFINITY, -1.0] {
            let s = mrisph_particles_set_max_condition(p, c);
            expect_failure(
                s,
                MRISPH_ERROR_INVALID_ARGUMENT,
                "mrisph_particles_set_max_condition",
                "condition",
            );
        }
        let s = mrisph_particles_set_threads(p, 1 << 20);
        expect_failure(
            s,
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_particles_set_threads",
            "limit",
        );
        assert_eq!(mrisph_particles_set_threads(p, 2), MRISPH_OK);
        for (x0, y0, x1, y1) in [
            (0.0, 0.0, 0.0, 1.0),
            (0.0, 0.0, 1.0, -1.0),
            (f64::NAN, 0.0, 1.0, 1.0),
            (0.0, 0.0, f64::INFINITY, 1.0),
        ] {
            let s = mrisph_particles_set_periodic(p, x0, y0, x1, y1);
            expect_failure(
                s,
                MRISPH_ERROR_INVALID_ARGUMENT,
                "mrisph_particles_set_periodic",
                "periodic box",
            );
        }
        let s = mrisph_particles_set_smoothing_ratio(null_mut(), 1.3);
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_set_smoothing_ratio",
            "handle",
        );
        let s = mrisph_particles_set_taylor_weight(null_mut(), 0);
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_set_taylor_weight",
            "handle",
        );
        let s = mrisph_particles_set_max_condition(null_mut(), 10.0);
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_set_max_condition",
            "handle",
        );
        let s = mrisph_particles_set_threads(null_mut(), 1);
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_set_threads",
            "handle",
        );
        let s = mrisph_particles_set_periodic(null_mut(), 0.0, 0.0, 1.0, 1.0);
        expect_failure(
            s,
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_set_periodic",
            "handle",
        );
        mrisph_particles_destroy(p);
    }
}

type DerivativeFn = unsafe extern "C" fn(
    *const MrisphParticles,
    i32,
    i32,
    *const f64,
    usize,
    *mut f64,
    usize,
) -> i32;

#[test]
fn operators_reject_bad_input_and_do_not_write() {
    let p = lattice();
    let phi: Vec<f64> = (0..100).map(|i| i as f64).collect();
    let functions: [(DerivativeFn, &str, usize); 3] = [
        (mrisph_gradient, "mrisph_gradient", 2),
        (mrisph_laplacian, "mrisph_laplacian", 1),
        (mrisph_hessian, "mrisph_hessian", 3),
    ];
    for (f, name, width) in functions {
        let mut out = vec![-7.0; width * 100];
        let ol = out.len();
        let hi = MRISPH_OPERATOR_HIGH_ORDER;
        // SAFETY: buffers sized as passed; NULLs are documented errors.
        unsafe {
            expect_failure(
                f(null(), 0, hi, phi.as_ptr(), 100, out.as_mut_ptr(), ol),
                MRISPH_ERROR_NULL_POINTER,
                name,
                "handle",
            );
            expect_failure(
                f(p, 0, hi, null(), 100, out.as_mut_ptr(), ol),
                MRISPH_ERROR_NULL_POINTER,
                name,
                "phi",
            );
            expect_failure(
                f(p, 0, hi, phi.as_ptr(), 100, null_mut(), ol),
                MRISPH_ERROR_NULL_POINTER,
                name,
                "out",
            );
            expect_failure(
                f(p, 3, hi, phi.as_ptr(), 100, out.as_mut_ptr(), ol),
                MRISPH_ERROR_INVALID_ARGUMENT,
                name,
                "unknown MR mode 3",
            );
            expect_failure(
                f(p, -1, hi, phi.as_ptr(), 100, out.as_mut_ptr(), ol),
                MRISPH_ERROR_INVALID_ARGUMENT,
                name,
                "unknown MR mode -1",
            );
            expect_failure(
                f(p, 0, 2, phi.as_ptr(), 100, out.as_mut_ptr(), ol),
                MRISPH_ERROR_INVALID_ARGUMENT,
                name,
                "unknown operator order 2",
            );
            expect_failure(
                f(p, 0, hi, phi.as_ptr(), 99, out.as_mut_ptr(), ol),
                MRISPH_ERROR_BUFFER_SIZE,
                name,
                "field values",
            );
            expect_failure(
                f(p, 0, hi, phi.as_ptr(), 100, out.as_mut_ptr(), ol - 1),
                MRISPH_ERROR_BUFFER_SIZE,
                name,
                "output buffer",
            );
            let mut bad = phi.clone();
            bad[17] = f64::NAN;
            expect_failure(
                f(p, 0, hi, bad.as_ptr(), 100, out.as_mut_ptr(), ol),
                MRISPH_ERROR_INVALID_ARGUMENT,
                name,
                "particle 17",
            );
        }
        assert!(out.iter().all(|&v| v == -7.0), "{name} wrote on failure");
    }
    // SAFETY: buffers sized as passed.
    unsafe {
        let mut out = vec![0.0; 300];
        expect_failure(
            mrisph_hessian(
                p,
                0,
                MRISPH_OPERATOR_ZEROTH_ORDER,
                phi.as_ptr(),
                100,
                out.as_mut_ptr(),
                300,
            ),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_hessian",
            "high-order",
        );
        // An empty set.
        let mut empty = null_mut();
        assert_eq!(mrisph_particles_create(&mut empty), MRISPH_OK);
        expect_failure(
            mrisph_gradient(empty, 0, 1, null(), 0, null_mut(), 0),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_gradient",
            "empty",
        );
        expect_failure(
            mrisph_stencil_fallbacks(empty, 0, null_mut(), null_mut()),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_stencil_fallbacks",
            "empty",
        );
        mrisph_particles_destroy(empty);
        // A periodic box smaller than twice the interaction radius.
        assert_eq!(
            mrisph_particles_set_periodic(p, 0.0, 0.0, 0.4, 1.0),
            MRISPH_OK
        );
        expect_failure(
            mrisph_laplacian(p, 0, 1, phi.as_ptr(), 100, out.as_mut_ptr(), 100),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_laplacian",
            "periodic box",
        );
        mrisph_particles_destroy(p);
    }
}

#[test]
fn operators_compute_through_the_abi() {
    let p = lattice();
    // SAFETY: buffers sized as passed.
    unsafe {
        let mut pos = vec![0.0; 200];
        assert_eq!(
            mrisph_particles_get_positions(p, pos.as_mut_ptr(), 200),
            MRISPH_OK
        );
        let mut d = vec![0.0; 100];
        assert_eq!(
            mrisph_particles_get_spacing(p, d.as_mut_ptr(), 100),
            MRISPH_OK
        );
        assert!(d.iter().all(|&v| v == 0.1));
        expect_failure(
            mrisph_particles_get_positions(p, pos.as_mut_ptr(), 199),
            MRISPH_ERROR_BUFFER_SIZE,
            "mrisph_particles_get_positions",
            "200",
        );
        expect_failure(
            mrisph_particles_get_spacing(p, d.as_mut_ptr(), 101),
            MRISPH_ERROR_BUFFER_SIZE,
            "mrisph_particles_get_spacing",
            "100",
        );
        // phi = x^2 + 3 x y: gradient (2x + 3y, 3x), Laplacian 2, Hessian (2, 3, 0).
        let phi: Vec<f64> = pos
            .chunks(2)
            .map(|q| q[0] * q[0] + 3.0 * q[0] * q[1])
            .collect();
        for mode in [MRISPH_MR_FIXED, MRISPH_MR_VARIABLE, MRISPH_MR_HYBRID] {
            let mut g = vec![0.0; 200];
            assert_eq!(
                mrisph_gradient(
                    p,
                    mode,
                    MRISPH_OPERATOR_HIGH_ORDER,
                    phi.as_ptr(),
                    100,
                    g.as_mut_ptr(),
                    200
                ),
                MRISPH_OK
            );
            let mut l = vec![0.0; 100];
            assert_eq!(
                mrisph_laplacian(
                    p,
                    mode,
                    MRISPH_OPERATOR_HIGH_ORDER,
                    phi.as_ptr(),
                    100,
                    l.as_mut_ptr(),
                    100
                ),
                MRISPH_OK
            );
            let mut h = vec![0.0; 300];
            assert_eq!(
                mrisph_hessian(
                    p,
                    mode,
                    MRISPH_OPERATOR_HIGH_ORDER,
                    phi.as_ptr(),
                    100,
                    h.as_mut_ptr(),
                    300
                ),
                MRISPH_OK
            );
            // Exact to round-off: measured 1.3e-14 (gradient), 1.1e-13 (Laplacian) and 1.5e-13
            // (Hessian) at most, in every mode; bound 1e-12.
            for i in 0..100 {
                let (x, y) = (pos[2 * i], pos[2 * i + 1]);
                assert!((g[2 * i] - (2.0 * x + 3.0 * y)).abs() <= 1e-12);
                assert!((g[2 * i + 1] - 3.0 * x).abs() <= 1e-12);
                assert!((l[i] - 2.0).abs() <= 1e-12);
                assert!(
                    (h[3 * i] - 2.0).abs() <= 1e-12
                        && (h[3 * i + 1] - 3.0).abs() <= 1e-12
                        && h[3 * i + 2].abs() <= 1e-12
                );
            }
            let (mut f1, mut f0) = (usize::MAX, usize::MAX);
            assert_eq!(
                mrisph_stencil_fallbacks(p, mode, &mut f1, &mut f0),
                MRISPH_OK
            );
            assert_eq!((f1, f0), (0, 0));
        }
        // Zeroth order runs too; on the lattice interior its gradient of a linear field is
        // close to exact, but not to round-off.
        let lin: Vec<f64> = pos.chunks(2).map(|q| q[0]).collect();
        let mut g = vec![0.0; 200];
        assert_eq!(
            mrisph_gradient(
                p,
                MRISPH_MR_FIXED,
                MRISPH_OPERATOR_ZEROTH_ORDER,
                lin.as_ptr(),
                100,
                g.as_mut_ptr(),
                200
            ),
            MRISPH_OK
        );
        let centre = 5 * 10 + 5;
        // Measured 0.974 (2.6 % low); bound 3 %.
        assert!((g[2 * centre] - 1.0).abs() <= 0.03, "{}", g[2 * centre]);
        mrisph_particles_destroy(p);
    }
}

#[test]
fn status_names() {
    for (code, name) in [
        (MRISPH_OK, "MRISPH_OK"),
        (MRISPH_ERROR_NULL_POINTER, "MRISPH_ERROR_NULL_POINTER"),
        (
            MRISPH_ERROR_INVALID_ARGUMENT,
            "MRISPH_ERROR_INVALID_ARGUMENT",
        ),
        (MRISPH_ERROR_BUFFER_SIZE, "MRISPH_ERROR_BUFFER_SIZE"),
        (MRISPH_ERROR_INTERNAL, "MRISPH_ERROR_INTERNAL"),
        (12345, "unknown status"),
    ] {
        // SAFETY: a static C string.
        let got = unsafe { CStr::from_ptr(mrisph_status_name(code)) };
        assert_eq!(got.to_str().unwrap(), name);
    }
    // Every status the header defines has its own name.
    let mut named = 0;
    for line in common::header().lines() {
        let Some(rest) = line.strip_prefix("#define MRISPH_ERROR_") else {
            continue;
        };
        let (suffix, value) = rest.split_once(' ').unwrap();
        // SAFETY: a static C string.
        let got = unsafe { CStr::from_ptr(mrisph_status_name(value.trim().parse().unwrap())) };
        assert_eq!(got.to_str().unwrap(), format!("MRISPH_ERROR_{suffix}"));
        named += 1;
    }
    assert_eq!(
        named, MRISPH_ERROR_ABI_MISMATCH as usize,
        "statuses 1..=15 are all defined"
    );
}

/// A 3-D handle holding a 5 x 5 x 5 lattice of spacing 0.2.
fn lattice_3d() -> *mut MrisphParticles {
    let mut p = null_mut();
    // SAFETY: valid out-pointer.
    assert_eq!(unsafe { mrisph_particles_create_dim(3, &mut p) }, MRISPH_OK);
    // SAFETY: live handle; a box of 1 x 1 x 1 at spacing 0.2.
    assert_eq!(
        unsafe {
            mrisph_particles_add_block_3d(p, MRISPH_KIND_FLUID, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.2)
        },
        MRISPH_OK
    );
    p
}

/// The dimension is chosen at creation (2 or 3, anything else refused naming the value) and
/// read back; today's creation is 2-D.
#[test]
fn dimension_is_chosen_at_creation() {
    // SAFETY: valid and NULL pointers as each call documents.
    unsafe {
        for bad in [0, 1, 4, -2] {
            let mut p = 0x10 as *mut MrisphParticles;
            expect_failure(
                mrisph_particles_create_dim(bad, &mut p),
                MRISPH_ERROR_INVALID_ARGUMENT,
                "mrisph_particles_create_dim",
                &format!("dim = {bad}"),
            );
            assert!(p.is_null(), "out is set to NULL first");
        }
        expect_failure(
            mrisph_particles_create_dim(3, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_create_dim",
            "out",
        );
        let p2 = lattice();
        let p3 = lattice_3d();
        let mut dim = 0;
        assert_eq!(mrisph_particles_dim(p2, &mut dim), MRISPH_OK);
        assert_eq!(dim, 2);
        assert_eq!(mrisph_particles_dim(p3, &mut dim), MRISPH_OK);
        assert_eq!(dim, 3);
        expect_failure(
            mrisph_particles_dim(p3, null_mut()),
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_dim",
            "dim",
        );
        expect_failure(
            mrisph_particles_dim(null(), &mut dim),
            MRISPH_ERROR_NULL_POINTER,
            "mrisph_particles_dim",
            "particle set handle",
        );
        assert_eq!(len(p3), 125);
        let mut pos = vec![0.0; 375];
        assert_eq!(
            mrisph_particles_get_positions(p3, pos.as_mut_ptr(), 375),
            MRISPH_OK
        );
        assert_eq!(&pos[..6], &[0.1, 0.1, 0.1, 0.30000000000000004, 0.1, 0.1]);
        assert_eq!(pos[374], 0.9);
        mrisph_particles_destroy(p2);
        mrisph_particles_destroy(p3);
    }
}

/// Arrays of a 3-D set carry 3 values per particle (a Hessian 6): a 2-D width is refused; a
/// function whose arguments are 2-D by nature refuses a 3-D set naming its 3-D counterpart,
/// and back.
#[test]
fn three_d_arrays_and_functions_are_checked() {
    // SAFETY: buffers as long as the lengths passed.
    unsafe {
        let p = lattice_3d();
        let n = 125;
        let mut buf = vec![0.0; 6 * n];
        expect_failure(
            mrisph_particles_get_positions(p, buf.as_mut_ptr(), 2 * n),
            MRISPH_ERROR_BUFFER_SIZE,
            "mrisph_particles_get_positions",
            "needs exactly 375",
        );
        let phi: Vec<f64> = (0..n).map(|k| k as f64).collect();
        expect_failure(
            mrisph_gradient(
                p,
                MRISPH_MR_HYBRID,
                MRISPH_OPERATOR_HIGH_ORDER,
                phi.as_ptr(),
                n,
                buf.as_mut_ptr(),
                2 * n,
            ),
            MRISPH_ERROR_BUFFER_SIZE,
            "mrisph_gradient",
            "output buffer",
        );
        expect_failure(
            mrisph_hessian(
                p,
                MRISPH_MR_HYBRID,
                MRISPH_OPERATOR_HIGH_ORDER,
                phi.as_ptr(),
                n,
                buf.as_mut_ptr(),
                3 * n,
            ),
            MRISPH_ERROR_BUFFER_SIZE,
            "mrisph_hessian",
            "output buffer",
        );
        // A quadratic's Hessian, xx, yy, zz, xy, xz, yz, on an interior particle.
        let quad: Vec<f64> = {
            let mut pos = vec![0.0; 3 * n];
            assert_eq!(
                mrisph_particles_get_positions(p, pos.as_mut_ptr(), 3 * n),
                MRISPH_OK
            );
            pos.chunks(3)
                .map(|r| r[0] * r[0] + 2.0 * r[1] * r[2] + 0.5 * r[2] * r[2])
                .collect()
        };
        let status = mrisph_hessian(
            p,
            MRISPH_MR_HYBRID,
            MRISPH_OPERATOR_HIGH_ORDER,
            quad.as_ptr(),
            n,
            buf.as_mut_ptr(),
            6 * n,
        );
        assert_eq!(status, MRISPH_OK, "{}", last_error());
        let centre = 2 + 5 * 2 + 25 * 2;
        let h = &buf[6 * centre..6 * centre + 6];
        for (got, want) in h.iter().zip([2.0, 0.0, 1.0, 0.0, 0.0, 2.0]) {
            assert!((got - want).abs() < 1e-8, "Hessian {h:?}");
        }
        // A 3-D set takes 3 values per particle when particles are added.
        let three = [0.5, 0.5, 2.0, 0.6, 0.5, 2.0];
        assert_eq!(
            mrisph_particles_add(p, 2, three.as_ptr(), [0.2, 0.2].as_ptr()),
            MRISPH_OK
        );
        assert_eq!(len(p), n + 2);
        expect_failure(
            mrisph_particles_add_block(p, MRISPH_KIND_FLUID, 0.0, 0.0, 1.0, 1.0, 0.1),
            MRISPH_ERROR_UNSUPPORTED,
            "mrisph_particles_add_block",
            "mrisph_particles_add_block_3d",
        );
        expect_failure(
            mrisph_particles_add_tank_walls(p, 0.0, 0.0, 1.0, 1.0, 0.1, 3),
            MRISPH_ERROR_UNSUPPORTED,
            "mrisph_particles_add_tank_walls",
            "mrisph_particles_add_tank_walls_3d",
        );
        expect_failure(
            mrisph_particles_set_periodic(p, 0.0, 0.0, 1.0, 1.0),
            MRISPH_ERROR_UNSUPPORTED,
            "mrisph_particles_set_periodic",
            "mrisph_particles_set_periodic_3d",
        );
        expect_failure(
            mrisph_particles_set_periodic_axes(p, 1, 0, 0.0, 0.0, 1.0, 1.0),
            MRISPH_ERROR_UNSUPPORTED,
            "mrisph_particles_set_periodic_axes",
            "mrisph_particles_set_periodic_axes_3d",
        );
        expect_failure(
            mrisph_particles_set_periodic_axes_3d(p, 0, 0, 2, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0),
            MRISPH_ERROR_INVALID_ARGUMENT,
            "mrisph_particles_set_periodic_axes_3d",
            "periodic_z = 2",
        );
        assert_eq!(
            mrisph_particles_set_periodic_axes_3d(p, 0, 0, 1, 0.0, 0.0, 0.0, 1.0, 1.0, 3.0),
            MRISPH_OK
        );
        assert_eq!(
            mrisph_particles_set_periodic_3d(p, 0.0, 0.0, 0.0, 1.0, 1.0, 3.0),
            MRISPH_OK
        );
        assert_eq!(len(p), n + 2, "the refusals added nothing");
        let p2 = lattice();
        expect_failure(
            mrisph_particles_add_block_3d(p2, MRISPH_KIND_FLUID, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.1),
            MRISPH_ERROR_UNSUPPORTED,
            "mrisph_particles_add_block_3d",
            "mrisph_particles_add_block",
        );
        expect_failure(
            mrisph_particles_add_tank_walls_3d(p2, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.1, 3),
            MRISPH_ERROR_UNSUPPORTED,
            "mrisph_particles_add_tank_walls_3d",
            "2-D",
        );
        expect_failure(
            mrisph_particles_set_periodic_3d(p2, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0),
            MRISPH_ERROR_UNSUPPORTED,
            "mrisph_particles_set_periodic_3d",
            "mrisph_particles_set_periodic",
        );
        assert_eq!(len(p2), 100);
        // Tank walls in 3-D: a 1 x 1 x 1 inside at 0.25 with 2 layers, five walls: the bottom
        // 8 x 8 x 2, across x 2 x 8 x 4 each, across y 4 x 2 x 4 each.
        let mut t = null_mut();
        assert_eq!(mrisph_particles_create_dim(3, &mut t), MRISPH_OK);
        assert_eq!(
            mrisph_particles_add_tank_walls_3d(t, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.25, 2),
            MRISPH_OK
        );
        assert_eq!(len(t), 8 * 8 * 2 + 2 * (2 * 8 * 4) + 2 * (4 * 2 * 4));
        mrisph_particles_destroy(t);
        mrisph_particles_destroy(p);
        mrisph_particles_destroy(p2);
    }
}
