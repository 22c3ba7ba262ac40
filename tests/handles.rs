//! Handles that stay dead: a destroyed handle is refused by every function whatever is created
//! after it (handle values are serials that are never reused, so no later object can take a
//! dead handle's value, as a new allocation at a freed address could).

mod common;

use std::collections::HashSet;
use std::ffi::CString;
use std::ptr::null_mut;

use common::last_error;
use mrisph::ffi::*;

/// A particle set holding a 10 x 10 lattice of spacing 0.1 (enough for a solver).
fn lattice() -> *mut MrisphParticles {
    let mut p = null_mut();
    // SAFETY: valid out-pointer.
    assert_eq!(unsafe { mrisph_particles_create(&mut p) }, MRISPH_OK);
    let pos: Vec<f64> = (0..100)
        .flat_map(|k| [(k % 10) as f64 * 0.1, (k / 10) as f64 * 0.1])
        .collect();
    let spacing = vec![0.1; 100];
    // SAFETY: buffers of 200 and 100 doubles.
    let status = unsafe { mrisph_particles_add(p, 100, pos.as_ptr(), spacing.as_ptr()) };
    assert_eq!(status, MRISPH_OK, "{}", last_error());
    p
}

/// Asserts that a call refused a stale handle with MRISPH_ERROR_INVALID_HANDLE and says so.
fn expect_refused(status: i32, function: &str, kind: &str) {
    assert_eq!(
        status,
        MRISPH_ERROR_INVALID_HANDLE,
        "{function}: {}",
        last_error()
    );
    let message = last_error();
    assert!(
        message.starts_with(function)
            && message.contains(kind)
            && message.contains("it was destroyed"),
        "unclear message: {message}"
    );
}

/// Creates and destroys 10,000 handles of each kind, interleaved (each destroy is followed by
/// creations of every kind, so the allocator hands the freed memory out again), and checks
/// that every stale handle is refused with MRISPH_ERROR_INVALID_HANDLE and a message that says
/// it was destroyed, that no handle value is ever given out twice, that destroying a stale
/// handle again is a no-op, and that the live handles keep working throughout.
#[test]
fn destroyed_handles_stay_refused_whatever_is_created_later() {
    const ROUNDS: usize = 10_000;
    let dir = std::env::temp_dir().join(format!("mrisph-handles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pvd = CString::new(dir.join("series.pvd").to_str().unwrap()).unwrap();
    let base = lattice();
    let mut seen: HashSet<usize> = HashSet::from([base as usize]);
    let mut stale_particles: Vec<*mut MrisphParticles> = Vec::with_capacity(ROUNDS);
    let mut stale_solvers: Vec<*mut MrisphSolver> = Vec::with_capacity(ROUNDS);
    let mut stale_series: Vec<*mut MrisphVtkSeries> = Vec::with_capacity(ROUNDS);
    let mut p: *mut MrisphParticles = null_mut();
    let mut s: *mut MrisphSolver = null_mut();
    let mut v: *mut MrisphVtkSeries = null_mut();
    // SAFETY: valid out-pointers and live handles; stale handles are only passed to functions
    // that must refuse them.
    unsafe {
        for round in 0..ROUNDS {
            // Destroy one kind, create the others, in an order that rotates with the round.
            for step in 0..3 {
                match (round + step) % 3 {
                    0 => {
                        if !p.is_null() {
                            mrisph_particles_destroy(p);
                            stale_particles.push(p);
                        }
                        assert_eq!(mrisph_particles_create(&mut p), MRISPH_OK);
                        assert!(
                            seen.insert(p as usize),
                            "handle value {p:p} given out twice"
                        );
                    }
                    1 => {
                        if !s.is_null() {
                            mrisph_solver_destroy(s);
                            stale_solvers.push(s);
                        }
                        let status = mrisph_solver_create(base, &mut s);
                        assert_eq!(status, MRISPH_OK, "{}", last_error());
                        assert!(
                            seen.insert(s as usize),
                            "handle value {s:p} given out twice"
                        );
                    }
                    _ => {
                        if !v.is_null() {
                            mrisph_vtk_series_destroy(v);
                            stale_series.push(v);
                        }
                        let status = mrisph_vtk_series_create(pvd.as_ptr(), &mut v);
                        assert_eq!(status, MRISPH_OK, "{}", last_error());
                        assert!(
                            seen.insert(v as usize),
                            "handle value {v:p} given out twice"
                        );
                    }
                }
            }
        }
        assert_eq!(stale_particles.len(), ROUNDS - 1);
        assert_eq!(stale_solvers.len(), ROUNDS - 1);
        assert_eq!(stale_series.len(), ROUNDS - 1);
        // Every stale handle is refused, by a reading and by a modifying function.
        let (mut n, mut t) = (0usize, 0.0f64);
        for &h in &stale_particles {
            let status = mrisph_particles_len(h, &mut n);
            expect_refused(status, "mrisph_particles_len", "particle set handle");
            let status = mrisph_particles_set_smoothing_ratio(h, 1.3);
            expect_refused(
                status,
                "mrisph_particles_set_smoothing_ratio",
                "particle set handle",
            );
            // A stale particle set does not make a solver either.
            let mut out = null_mut();
            let status = mrisph_solver_create(h, &mut out);
            expect_refused(status, "mrisph_solver_create", "particle set handle");
            assert!(out.is_null());
        }
        for &h in &stale_solvers {
            expect_refused(
                mrisph_solver_time(h, &mut t),
                "mrisph_solver_time",
                "solver handle",
            );
            let status = mrisph_solver_step(h, 1e-3);
            expect_refused(status, "mrisph_solver_step", "solver handle");
        }
        for &h in &stale_series {
            let status = mrisph_vtk_series_len(h, &mut n);
            expect_refused(status, "mrisph_vtk_series_len", "series handle");
            let status = mrisph_vtk_series_write(h, s);
            expect_refused(status, "mrisph_vtk_series_write", "series handle");
        }
        // Destroying a stale handle again is a no-op: the live ones still work, the stale ones
        // stay refused.
        for k in 0..ROUNDS - 1 {
            mrisph_particles_destroy(stale_particles[k]);
            mrisph_solver_destroy(stale_solvers[k]);
            mrisph_vtk_series_destroy(stale_series[k]);
        }
        assert_eq!(mrisph_particles_len(p, &mut n), MRISPH_OK);
        assert_eq!(n, 0);
        assert_eq!(mrisph_solver_time(s, &mut t), MRISPH_OK);
        assert_eq!(t, 0.0);
        assert_eq!(mrisph_vtk_series_len(v, &mut n), MRISPH_OK);
        assert_eq!(n, 0);
        expect_refused(
            mrisph_particles_len(stale_particles[0], &mut n),
            "mrisph_particles_len",
            "particle set handle",
        );
        // A live handle of one kind is not one of another.
        let status = mrisph_solver_time(p as *mut MrisphSolver, &mut t);
        assert_eq!(status, MRISPH_ERROR_INVALID_HANDLE);
        assert!(
            last_error().contains("it is a live particle set handle"),
            "{}",
            last_error()
        );
        // Values never given out are refused as such.
        let garbage = [0u64; 4];
        let status = mrisph_particles_len(garbage.as_ptr() as *const MrisphParticles, &mut n);
        assert_eq!(status, MRISPH_ERROR_INVALID_HANDLE);
        assert!(
            last_error().contains("it was never created"),
            "{}",
            last_error()
        );
        mrisph_particles_destroy(p);
        mrisph_solver_destroy(s);
        mrisph_vtk_series_destroy(v);
        mrisph_particles_destroy(base);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
