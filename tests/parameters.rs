//! The parameter table end to end through the C ABI: every entry of
//! `mrisph::step::PARAMETERS` starts at its documented default, takes a valid non-default value
//! (as a double and, for enumerated, whole-number and on/off parameters, as an int), reads back
//! exactly, and survives a checkpoint save and load.

mod common;

use std::ffi::CString;

use common::{c_taylor_green, last_error};
use mrisph::ffi::*;
use mrisph::step::{ParameterKind, PARAMETERS};

/// A valid value other than the default.
fn other_value(p: &mrisph::step::Parameter) -> f64 {
    match p.kind {
        ParameterKind::Real { .. } => {
            let v = if p.default == 0.0 {
                0.25
            } else {
                p.default * 0.5
            };
            if p.check(v).is_ok() {
                v
            } else {
                p.default * 1.5
            }
        }
        ParameterKind::Integer { min, .. } => (min + 2) as f64,
        ParameterKind::Choice(c) => f64::from(
            c.iter()
                .find(|c| f64::from(c.code) != p.default)
                .expect("two choices")
                .code,
        ),
        ParameterKind::Flag => 1.0 - p.default,
    }
}

fn get(s: *const MrisphSolver, code: i32) -> f64 {
    let mut v = f64::NAN;
    // SAFETY: live handle, valid out-pointer.
    assert_eq!(
        unsafe { mrisph_solver_get_parameter(s, code, &mut v) },
        MRISPH_OK,
        "{}",
        last_error()
    );
    v
}

#[test]
fn every_parameter_round_trips_through_set_get_save_and_load() {
    let (s, _) = c_taylor_green(0.1, 0.05, 1);
    for p in &PARAMETERS {
        assert_eq!(
            get(s, p.code).to_bits(),
            p.default.to_bits(),
            "{} default",
            p.name
        );
    }
    let mut expected = Vec::new();
    for p in &PARAMETERS {
        let v = other_value(p);
        if p.name == "GRAVITY_Z" {
            // A 2-D solver has no z axis: the value is refused and the setting stays 0.
            // SAFETY: live handle.
            let status = unsafe { mrisph_solver_set_parameter(s, p.code, v) };
            assert_eq!(
                status, MRISPH_ERROR_INVALID_ARGUMENT,
                "GRAVITY_Z on a 2-D solver"
            );
            assert!(last_error().contains("2-D solver"), "{}", last_error());
            assert_eq!(get(s, p.code), 0.0);
            expected.push((p.code, 0.0));
            continue;
        }
        // SAFETY: live handle.
        unsafe {
            if p.is_integral() {
                let mut back = -1;
                assert_eq!(
                    mrisph_solver_set_int_parameter(s, p.code, v as i32),
                    MRISPH_OK,
                    "{}: {}",
                    p.name,
                    last_error()
                );
                assert_eq!(
                    mrisph_solver_get_int_parameter(s, p.code, &mut back),
                    MRISPH_OK
                );
                assert_eq!(f64::from(back), v, "{} as int", p.name);
            }
            assert_eq!(
                mrisph_solver_set_parameter(s, p.code, v),
                MRISPH_OK,
                "{}: {}",
                p.name,
                last_error()
            );
        }
        assert_eq!(get(s, p.code).to_bits(), v.to_bits(), "{} set/get", p.name);
        expected.push((p.code, v));
    }
    let dir = std::env::temp_dir().join(format!("mrisph-parameters-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = CString::new(dir.join("all.ckpt").to_str().unwrap()).unwrap();
    let mut loaded = std::ptr::null_mut();
    // SAFETY: live handle, valid strings and out-pointer.
    unsafe {
        assert_eq!(
            mrisph_solver_save(s, path.as_ptr()),
            MRISPH_OK,
            "{}",
            last_error()
        );
        assert_eq!(
            mrisph_solver_load(path.as_ptr(), &mut loaded),
            MRISPH_OK,
            "{}",
            last_error()
        );
    }
    for (code, v) in expected {
        assert_eq!(
            get(loaded, code).to_bits(),
            v.to_bits(),
            "parameter {code} after load"
        );
    }
    // SAFETY: live handles.
    unsafe {
        mrisph_solver_destroy(s);
        mrisph_solver_destroy(loaded);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
