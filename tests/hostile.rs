//! A property test of the C ABI from Rust: random sequences of calls with hostile arguments
//! (NULL, destroyed, garbage and wrong-kind handles; bad lengths; NaN, infinite, negative and
//! denormal numbers; unknown codes). Every call must return a documented status other than
//! MRISPH_ERROR_INTERNAL, and a call that fails must leave the particle count unchanged.

use std::ptr::null_mut;

use mrisph::ffi::*;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 11
    }
    fn pick(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const DOUBLES: [f64; 14] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    1.3,
    1e-310,
    f64::MIN_POSITIVE,
    1e308,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e-3,
    1e15,
];
const INTS: [i32; 10] = [-1, 0, 1, 2, 3, 7, 16, 17, 100, i32::MIN];

#[test]
fn random_call_sequences_never_fail_badly() {
    let mut rng = Rng(2024);
    let mut buf = vec![0.5f64; 3000];
    let lattice: Vec<f64> = (0..200)
        .map(|k| 0.05 + 0.1 * ((k / 2) % 10) as f64)
        .collect();
    let spacing = vec![0.1; 100];
    let garbage = [0u64; 8];
    let mut particles: Vec<*mut MrisphParticles> = Vec::new();
    let mut solvers: Vec<*mut MrisphSolver> = Vec::new();
    let mut destroyed_p: Vec<*mut MrisphParticles> = Vec::new();
    let mut destroyed_s: Vec<*mut MrisphSolver> = Vec::new();
    let mut statuses = [0usize; 13];
    let calls = 4000;
    for _ in 0..calls {
        let d = DOUBLES[rng.pick(DOUBLES.len())];
        let i = INTS[rng.pick(INTS.len())];
        let len = [
            0usize,
            1,
            99,
            100,
            101,
            200,
            300,
            usize::MAX,
            usize::MAX / 2,
        ][rng.pick(9)];
        let len = if len > 1000 && len < usize::MAX / 8 {
            1000
        } else {
            len
        };
        let ptr_p: *mut MrisphParticles = match rng.pick(5) {
            0 => null_mut(),
            1 => destroyed_p.last().copied().unwrap_or(null_mut()),
            2 => garbage.as_ptr() as *mut MrisphParticles,
            _ => particles
                .get(rng.pick(particles.len().max(1)))
                .copied()
                .unwrap_or(null_mut()),
        };
        let ptr_s: *mut MrisphSolver = match rng.pick(5) {
            0 => null_mut(),
            1 => destroyed_s.last().copied().unwrap_or(null_mut()),
            2 => ptr_p as *mut MrisphSolver,
            _ => solvers
                .get(rng.pick(solvers.len().max(1)))
                .copied()
                .unwrap_or(null_mut()),
        };
        let before = particles.iter().map(|&p| {
            let mut n = 0;
            // SAFETY: live handles.
            unsafe { mrisph_particles_len(p, &mut n) };
            n
        });
        let before: Vec<usize> = before.collect();
        // SAFETY: every buffer is at least as long as any length the library can accept here;
        // the handles are live, NULL, destroyed, garbage or of another kind, all of which the
        // ABI must refuse or handle.
        let status = unsafe {
            match rng.pick(12) {
                0 => {
                    let mut p = null_mut();
                    let s = mrisph_particles_create(&mut p);
                    if s == MRISPH_OK {
                        mrisph_particles_add(p, 100, lattice.as_ptr(), spacing.as_ptr());
                        particles.push(p);
                    }
                    s
                }
                1 => {
                    if let Some(p) = particles.pop() {
                        mrisph_particles_destroy(p);
                        destroyed_p.push(p);
                    }
                    MRISPH_OK
                }
                2 => mrisph_particles_add(ptr_p, len.min(1000), buf.as_ptr(), buf.as_ptr()),
                3 => mrisph_particles_set_periodic(
                    ptr_p,
                    d,
                    0.0,
                    DOUBLES[rng.pick(DOUBLES.len())],
                    1.0,
                ),
                4 => mrisph_gradient(
                    ptr_p,
                    i,
                    INTS[rng.pick(INTS.len())],
                    buf.as_ptr(),
                    len,
                    buf.as_mut_ptr(),
                    len,
                ),
                5 => {
                    let mut s = null_mut();
                    let st = mrisph_solver_create(ptr_p, &mut s);
                    if st == MRISPH_OK {
                        solvers.push(s);
                    }
                    st
                }
                6 => {
                    if let Some(s) = solvers.pop() {
                        mrisph_solver_destroy(s);
                        destroyed_s.push(s);
                    }
                    MRISPH_OK
                }
                7 => mrisph_solver_set_parameter(ptr_s, i, d),
                8 => mrisph_solver_set_field(ptr_s, i.rem_euclid(7), buf.as_ptr(), len),
                9 => mrisph_solver_get_field(ptr_s, i, buf.as_mut_ptr(), len),
                10 => mrisph_solver_step(ptr_s, if rng.pick(2) == 0 { 1e-3 } else { d }),
                _ => mrisph_particles_set_smoothing_ratio(ptr_p, d),
            }
        };
        assert!(
            (0..=MRISPH_ERROR_CHECKPOINT).contains(&status),
            "undocumented status {status}"
        );
        assert_ne!(status, MRISPH_ERROR_INTERNAL, "internal error");
        statuses[status as usize] += 1;
        if status != MRISPH_OK {
            for (k, &p) in particles.iter().enumerate() {
                let mut n = 0;
                // SAFETY: live handle.
                unsafe { mrisph_particles_len(p, &mut n) };
                if k < before.len() {
                    assert_eq!(n, before[k], "a failed call changed a particle set");
                }
            }
        }
        // Keep the shared buffer sane for the next calls most of the time.
        if rng.pick(10) == 0 {
            buf.iter_mut()
                .enumerate()
                .for_each(|(k, v)| *v = 0.0125 + 0.025 * (k % 40) as f64);
        }
    }
    for p in particles {
        // SAFETY: live handles.
        unsafe { mrisph_particles_destroy(p) };
    }
    for s in solvers {
        // SAFETY: live handles.
        unsafe { mrisph_solver_destroy(s) };
    }
    println!("{calls} calls; statuses by code: {statuses:?}");
    assert!(statuses[0] > 0 && statuses[MRISPH_ERROR_INVALID_HANDLE as usize] > 0);
}
