//! Reliability: checkpoints that restart bitwise, determinism across runs and thread counts,
//! concurrent handles, and physical faults surfacing as distinct errors with the state intact.

mod common;

use std::ffi::CString;
use std::ptr::null_mut;

use common::{c_state as state, c_taylor_green as tg_solver, last_error, Lcg};
use mrisph::ffi::*;

fn steps(s: *mut MrisphSolver, k: usize) {
    common::c_steps(s, k, 3.75e-3);
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mrisph-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// N steps, save, M steps equal N steps, save, load, M steps, bitwise (writing a checkpoint
/// makes the next step build a new multigrid hierarchy and start from the last pressure alone,
/// as the restarted run must); N + M steps
/// without a checkpoint agree with them to the PPE tolerance; damaged files give clear errors.
#[test]
fn checkpoint_restart_is_bitwise_and_damage_is_detected() {
    let dir = temp_dir("checkpoint");
    let path = dir.join("run.ckpt");
    let c_path = CString::new(path.to_str().unwrap()).unwrap();
    let reference_path = CString::new(dir.join("reference.ckpt").to_str().unwrap()).unwrap();
    let (reference, n) = tg_solver(0.05, 0.025, 2);
    steps(reference, 5);
    // SAFETY: a live handle, a valid string.
    unsafe {
        assert_eq!(
            mrisph_solver_save(reference, reference_path.as_ptr()),
            MRISPH_OK
        );
    }
    steps(reference, 3);
    let (unsaved, _) = tg_solver(0.05, 0.025, 2);
    steps(unsaved, 8);
    let fields = |s| common::c_fields(s, n);
    let (saved_run, plain_run) = (fields(reference), fields(unsaved));
    // Their PPE solves are preconditioned by hierarchies built at different steps and start
    // from different guesses (the saved run's step after the checkpoint from the last pressure
    // alone, the other's from the extrapolation), each solve to the tolerance 1e-8. Measured
    // (largest difference over the field's largest value): positions 6.0e-13, velocity
    // 2.0e-10, pressure 1.57e-8, density 1.1e-11, spacing and smoothing length 0; bounds three
    // times those.
    let bounds = [1.8e-12, 6e-10, 4.7e-8, 3.2e-11, 0.0, 0.0];
    for (k, ((a, b), bound)) in saved_run.iter().zip(&plain_run).zip(bounds).enumerate() {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let gap = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(gap <= bound * scale, "field {k}: {gap:e} of {scale:e}");
    }
    let (first, _) = tg_solver(0.05, 0.025, 2);
    // SAFETY: live handles, valid strings.
    unsafe {
        assert_eq!(
            mrisph_solver_set_mr_mode(first, MRISPH_MR_HYBRID),
            MRISPH_OK
        );
        steps(first, 5);
        assert_eq!(
            mrisph_solver_save(first, c_path.as_ptr()),
            MRISPH_OK,
            "{}",
            last_error()
        );
        mrisph_solver_destroy(first);
        let mut resumed = null_mut();
        assert_eq!(
            mrisph_solver_load(c_path.as_ptr(), &mut resumed),
            MRISPH_OK,
            "{}",
            last_error()
        );
        let mut st = MrisphStats::default();
        assert_eq!(mrisph_solver_get_stats(resumed, &mut st), MRISPH_OK);
        assert_eq!(st.steps, 5, "statistics continue");
        steps(resumed, 3);
        assert_eq!(
            state(resumed, n),
            state(reference, n),
            "restarted run differs"
        );
        // Saving again over the same file leaves no temporary file behind.
        assert_eq!(mrisph_solver_save(resumed, c_path.as_ptr()), MRISPH_OK);
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(leftovers.len(), 2, "{leftovers:?}");
        mrisph_solver_destroy(resumed);
        mrisph_solver_destroy(reference);
        mrisph_solver_destroy(unsaved);
    }
    let good = std::fs::read(&path).unwrap();
    let damaged = |bytes: &[u8], name: &str| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        CString::new(p.to_str().unwrap()).unwrap()
    };
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x40;
    let mut wrong_version = good.clone();
    wrong_version[8] = 99;
    let mut version_1 = good.clone();
    version_1[8] = 1;
    let cases: [(Vec<u8>, &str, i32, &str); 6] = [
        (
            version_1,
            "version1.ckpt",
            MRISPH_ERROR_CHECKPOINT,
            "format version 1; this build reads versions 2 to 5 (an older mrisph wrote it",
        ),
        (
            good[..good.len() - 17].to_vec(),
            "truncated.ckpt",
            MRISPH_ERROR_CHECKPOINT,
            "truncated",
        ),
        (flipped, "corrupt.ckpt", MRISPH_ERROR_CHECKPOINT, "checksum"),
        (
            wrong_version,
            "version.ckpt",
            MRISPH_ERROR_CHECKPOINT,
            "format version 99",
        ),
        (
            b"hello, world".to_vec(),
            "text.ckpt",
            MRISPH_ERROR_CHECKPOINT,
            "not an mrisph checkpoint",
        ),
        (
            good[..10].to_vec(),
            "short.ckpt",
            MRISPH_ERROR_CHECKPOINT,
            "truncated",
        ),
    ];
    for (bytes, name, status, needle) in cases {
        let p = damaged(&bytes, name);
        let mut s = std::ptr::dangling_mut::<MrisphSolver>();
        // SAFETY: valid strings and out-pointer.
        let got = unsafe { mrisph_solver_load(p.as_ptr(), &mut s) };
        assert_eq!(got, status, "{name}: {}", last_error());
        assert!(last_error().contains(needle), "{name}: {}", last_error());
        assert!(s.is_null());
    }
    let missing = CString::new(dir.join("missing.ckpt").to_str().unwrap()).unwrap();
    let mut s = null_mut();
    // SAFETY: valid strings and out-pointer.
    assert_eq!(
        unsafe { mrisph_solver_load(missing.as_ptr(), &mut s) },
        MRISPH_ERROR_IO
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Two runs with the same inputs give the same bits, with 1, 2 or 3 threads alike: the
/// Taylor-Green band layout at scale 1 (25,000 particles, so that the Krylov solver's
/// reductions span seven of their 4,096-row chunks and every parallel loop splits), two steps
/// each, every field compared bitwise.
#[test]
fn results_repeat_across_runs_and_thread_counts() {
    let mut results = Vec::new();
    for threads in [1, 2, 2, 3] {
        let (s, n) = tg_solver(0.01, 0.005, threads);
        assert!(n >= 5 * 4096, "{n} particles");
        steps(s, 2);
        results.push(state(s, n));
        // SAFETY: live handle.
        unsafe { mrisph_solver_destroy(s) };
    }
    for (k, r) in results.iter().enumerate().skip(1) {
        assert!(r == &results[0], "run {k} differs from run 0");
    }
}

/// Four solvers stepped concurrently from four host threads give the results of sequential
/// runs (distinct handles are independent).
#[test]
fn concurrent_handles_match_sequential_runs() {
    let sizes = [(0.05, 0.025), (0.1, 0.05), (0.05, 0.025), (0.1, 0.05)];
    let sequential: Vec<Vec<u64>> = sizes
        .iter()
        .map(|&(a, b)| {
            let (s, n) = tg_solver(a, b, 1);
            steps(s, 4);
            let r = state(s, n);
            // SAFETY: live handle.
            unsafe { mrisph_solver_destroy(s) };
            r
        })
        .collect();
    let handles: Vec<_> = sizes
        .iter()
        .map(|&(a, b)| {
            std::thread::spawn(move || {
                let (s, n) = tg_solver(a, b, 1);
                steps(s, 4);
                let r = state(s, n);
                // SAFETY: live handle, used by this thread only.
                unsafe { mrisph_solver_destroy(s) };
                r
            })
        })
        .collect();
    for (k, h) in handles.into_iter().enumerate() {
        assert!(h.join().unwrap() == sequential[k], "thread {k} differs");
    }
}

/// Physical faults: a time step far above the CFL limit, particles too sparse for their
/// stencils, and a PPE that cannot converge each give a distinct status naming the cause and a
/// particle, and leave the state untouched.
#[test]
fn physical_faults_are_distinct_errors() {
    let (s, n) = tg_solver(0.05, 0.025, 1);
    steps(s, 1);
    let before = state(s, n);
    // SAFETY: live handle.
    unsafe {
        assert_eq!(mrisph_solver_step(s, 1.0), MRISPH_ERROR_TIME_STEP);
        assert!(
            last_error().contains("particle") && last_error().contains("CFL"),
            "{}",
            last_error()
        );
        assert_eq!(state(s, n), before);
        assert_eq!(
            mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_MAX_ITERATIONS, 2.0),
            MRISPH_OK
        );
        assert_eq!(mrisph_solver_step(s, 3.75e-3), MRISPH_ERROR_SOLVER);
        assert!(
            last_error().contains("largest residual at particle"),
            "{}",
            last_error()
        );
        assert_eq!(state(s, n), before);
        mrisph_solver_destroy(s);
    }
    // 300 particles scattered over a box much larger than their spacing: most have fewer
    // neighbours than the quadratic fit needs.
    let mut rng = Lcg(12345);
    let pos: Vec<f64> = (0..600).map(|_| rng.next()).collect();
    let vel: Vec<f64> = (0..600).map(|_| rng.next() - 0.5).collect();
    let d = vec![0.02; 300];
    let (mut p, mut s) = (null_mut(), null_mut());
    // SAFETY: buffers sized as passed.
    unsafe {
        assert_eq!(mrisph_particles_create(&mut p), MRISPH_OK);
        assert_eq!(
            mrisph_particles_add(p, 300, pos.as_ptr(), d.as_ptr()),
            MRISPH_OK
        );
        assert_eq!(
            mrisph_particles_set_periodic(p, 0.0, 0.0, 1.0, 1.0),
            MRISPH_OK
        );
        assert_eq!(mrisph_solver_create(p, &mut s), MRISPH_OK);
        mrisph_particles_destroy(p);
        assert_eq!(
            mrisph_solver_set_field(s, MRISPH_FIELD_VELOCITY, vel.as_ptr(), 600),
            MRISPH_OK
        );
        let before = state(s, 300);
        assert_eq!(
            mrisph_solver_step(s, 1e-3),
            MRISPH_ERROR_DEFICIENT_STENCILS,
            "{}",
            last_error()
        );
        let msg = last_error();
        assert!(
            msg.contains("deficient stencils") && msg.contains("worst is particle"),
            "{msg}"
        );
        assert_eq!(state(s, 300), before);
        mrisph_solver_destroy(s);
    }
    // Two separate 10 x 10 clusters, free-surface detection off: each has its own undetermined
    // pressure level, so the PPE is singular beyond the one constant the solver fixes; every
    // solver reports divergence.
    let mut pos = Vec::new();
    for c in [0.0, 5.0] {
        for j in 0..10 {
            for i in 0..10 {
                pos.extend([c + f64::from(i) * 0.1, f64::from(j) * 0.1]);
            }
        }
    }
    let vel: Vec<f64> = (0..400).map(|i| (f64::from(i) * 0.37).sin()).collect();
    for solver in [
        MRISPH_PPE_BICGSTAB_AMG,
        MRISPH_PPE_BICGSTAB_JACOBI,
        MRISPH_PPE_SPARSE_LU,
    ] {
        let (mut p, mut s) = (null_mut(), null_mut());
        // SAFETY: buffers sized as passed.
        unsafe {
            assert_eq!(mrisph_particles_create(&mut p), MRISPH_OK);
            assert_eq!(
                mrisph_particles_add(p, 200, pos.as_ptr(), vec![0.1; 200].as_ptr()),
                MRISPH_OK
            );
            assert_eq!(mrisph_solver_create(p, &mut s), MRISPH_OK);
            mrisph_particles_destroy(p);
            assert_eq!(
                mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_SOLVER, f64::from(solver)),
                MRISPH_OK
            );
            // Without free-surface detection nothing fixes either cluster's pressure level
            // (with it, p = 0 on their surfaces makes the problem well posed).
            assert_eq!(
                mrisph_solver_set_int_parameter(
                    s,
                    MRISPH_PARAM_FREE_SURFACE,
                    MRISPH_FREE_SURFACE_OFF
                ),
                MRISPH_OK
            );
            assert_eq!(
                mrisph_solver_set_field(s, MRISPH_FIELD_VELOCITY, vel.as_ptr(), 400),
                MRISPH_OK
            );
            let before = state(s, 200);
            assert_eq!(
                mrisph_solver_step(s, 1e-3),
                MRISPH_ERROR_PPE_DIVERGED,
                "{}",
                last_error()
            );
            assert!(last_error().contains("diverged") && last_error().contains("particle"));
            assert_eq!(state(s, 200), before);
            mrisph_solver_destroy(s);
        }
    }
}
