//! A property test of the whole C ABI from Rust: random sequences of calls to every function
//! with hostile arguments (NULL, destroyed, garbage and wrong-kind handles; bad lengths; NaN,
//! infinite, negative and denormal numbers; unknown codes; bad paths and files). Every call
//! must return MRISPH_OK or a status its header documentation lists (never
//! MRISPH_ERROR_INTERNAL), and a call that fails must leave every particle count unchanged.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::ffi::{c_char, c_int, c_void, CString};
use std::ptr::{null, null_mut};

use common::{documented_errors, status_value, Lcg};
use mrisph::ffi::*;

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
const INTS: [i32; 12] = [-1, 0, 1, 2, 3, 5, 7, 16, 17, 24, 100, i32::MIN];
const LENGTHS: [usize; 9] = [0, 1, 99, 100, 101, 200, 300, usize::MAX, usize::MAX / 2];

unsafe extern "C" fn ignore(_level: c_int, _message: *const c_char, _user: *mut c_void) {}

/// The handles and files a sequence works with.
struct World {
    rng: Lcg,
    buf: Vec<f64>,
    lattice: Vec<f64>,
    spacing: Vec<f64>,
    lattice3: Vec<f64>,
    spacing3: Vec<f64>,
    garbage: [u64; 8],
    particles: Vec<*mut MrisphParticles>,
    solvers: Vec<*mut MrisphSolver>,
    series: Vec<*mut MrisphVtkSeries>,
    destroyed_p: Vec<*mut MrisphParticles>,
    destroyed_s: Vec<*mut MrisphSolver>,
    destroyed_series: Vec<*mut MrisphVtkSeries>,
    paths: Vec<Option<CString>>,
}

impl World {
    fn new(dir: &std::path::Path) -> Self {
        let lattice: Vec<f64> = (0..200)
            .map(|k| 0.05 + 0.1 * ((if k % 2 == 0 { k / 2 % 10 } else { k / 20 }) as f64))
            .collect();
        let file = |name: &str| Some(CString::new(dir.join(name).to_str().unwrap()).unwrap());
        std::fs::write(dir.join("garbage.ckpt"), b"not a checkpoint").unwrap();
        World {
            rng: Lcg(2024),
            buf: vec![0.5; 3000],
            lattice,
            spacing: vec![0.1; 100],
            // A 5 x 5 x 5 lattice of spacing 0.2 for 3-D sets.
            lattice3: (0..375)
                .map(|k| {
                    let (i, axis) = (k / 3, k % 3);
                    0.1 + 0.2 * ([i % 5, i / 5 % 5, i / 25][axis] as f64)
                })
                .collect(),
            spacing3: vec![0.2; 125],
            garbage: [0; 8],
            particles: Vec::new(),
            solvers: Vec::new(),
            series: Vec::new(),
            destroyed_p: Vec::new(),
            destroyed_s: Vec::new(),
            destroyed_series: Vec::new(),
            paths: vec![
                None,
                Some(CString::new("").unwrap()),
                Some(CString::new("/nonexistent-mrisph-dir/file.out").unwrap()),
                file("state.vtp"),
                file("series.pvd"),
                file("map.png"),
                file("run.ckpt"),
                file("garbage.ckpt"),
                file("missing.ckpt"),
            ],
        }
    }

    fn double(&mut self) -> f64 {
        DOUBLES[self.rng.below(DOUBLES.len())]
    }
    fn int(&mut self) -> i32 {
        INTS[self.rng.below(INTS.len())]
    }
    fn len(&mut self) -> usize {
        let len = LENGTHS[self.rng.below(LENGTHS.len())];
        if len > 1000 && len < usize::MAX / 8 {
            1000
        } else {
            len
        }
    }
    fn path(&mut self) -> *const c_char {
        let k = self.rng.below(self.paths.len());
        self.paths[k].as_ref().map_or(null(), |p| p.as_ptr())
    }
    fn particles_handle(&mut self) -> *mut MrisphParticles {
        match self.rng.below(5) {
            0 => null_mut(),
            1 => self.destroyed_p.last().copied().unwrap_or(null_mut()),
            2 => self.garbage.as_ptr() as *mut MrisphParticles,
            _ => {
                let k = self.rng.below(self.particles.len().max(1));
                self.particles.get(k).copied().unwrap_or(null_mut())
            }
        }
    }
    fn solver_handle(&mut self) -> *mut MrisphSolver {
        match self.rng.below(5) {
            0 => null_mut(),
            1 => self.destroyed_s.last().copied().unwrap_or(null_mut()),
            2 => self.particles_handle() as *mut MrisphSolver,
            _ => {
                let k = self.rng.below(self.solvers.len().max(1));
                self.solvers.get(k).copied().unwrap_or(null_mut())
            }
        }
    }
    fn series_handle(&mut self) -> *mut MrisphVtkSeries {
        match self.rng.below(4) {
            0 => null_mut(),
            1 => self.destroyed_series.last().copied().unwrap_or(null_mut()),
            2 => self.solver_handle() as *mut MrisphVtkSeries,
            _ => {
                let k = self.rng.below(self.series.len().max(1));
                self.series.get(k).copied().unwrap_or(null_mut())
            }
        }
    }

    /// One random call: the function's name and its status.
    ///
    /// Safety: every buffer is at least as long as any length the library can accept here; the
    /// handles are live, NULL, destroyed, garbage or of another kind, all of which the ABI must
    /// refuse or handle.
    unsafe fn call(&mut self) -> (&'static str, i32) {
        let which = self.rng.below(54);
        let (d, i, len) = (self.double(), self.int(), self.len());
        let p = self.particles_handle();
        let s = self.solver_handle();
        let buf = self.buf.as_mut_ptr();
        let mut out_n = 0usize;
        let mut out_d = 0.0f64;
        let mut out_i = 0i32;
        // SAFETY: see the function's contract.
        unsafe {
            match which {
                0 => {
                    let mut h = null_mut();
                    let st = mrisph_particles_create(&mut h);
                    if st == MRISPH_OK {
                        mrisph_particles_add(h, 100, self.lattice.as_ptr(), self.spacing.as_ptr());
                        if self.rng.below(2) == 0 {
                            mrisph_particles_set_periodic(h, 0.0, 0.0, 1.0, 1.0);
                        }
                        self.particles.push(h);
                    }
                    ("mrisph_particles_create", st)
                }
                1 => {
                    if let Some(h) = self.particles.pop() {
                        mrisph_particles_destroy(h);
                        self.destroyed_p.push(h);
                    }
                    ("mrisph_particles_destroy", MRISPH_OK)
                }
                2 => (
                    "mrisph_particles_add",
                    mrisph_particles_add(p, len.min(1000), buf, buf),
                ),
                3 => {
                    let x_max = self.double();
                    (
                        "mrisph_particles_set_periodic",
                        mrisph_particles_set_periodic(p, d, 0.0, x_max, 1.0),
                    )
                }
                4 => (
                    "mrisph_particles_len",
                    mrisph_particles_len(p, if i < 0 { null_mut() } else { &mut out_n }),
                ),
                5 => (
                    "mrisph_particles_get_positions",
                    mrisph_particles_get_positions(p, buf, len),
                ),
                6 => (
                    "mrisph_particles_get_spacing",
                    mrisph_particles_get_spacing(p, buf, len),
                ),
                7 => (
                    "mrisph_particles_set_smoothing_ratio",
                    mrisph_particles_set_smoothing_ratio(p, d),
                ),
                8 => (
                    "mrisph_particles_set_taylor_weight",
                    mrisph_particles_set_taylor_weight(p, i),
                ),
                9 => (
                    "mrisph_particles_set_max_condition",
                    mrisph_particles_set_max_condition(p, d),
                ),
                10 => (
                    "mrisph_particles_set_threads",
                    mrisph_particles_set_threads(p, [0, 1, 2, 1000][self.rng.below(4)]),
                ),
                11 => {
                    let order = self.int();
                    (
                        "mrisph_gradient",
                        mrisph_gradient(p, i, order, buf, len, buf.add(1000), len),
                    )
                }
                12 => {
                    let order = self.int();
                    (
                        "mrisph_laplacian",
                        mrisph_laplacian(p, i, order, buf, len, buf.add(1000), len),
                    )
                }
                13 => {
                    let order = self.int();
                    (
                        "mrisph_hessian",
                        mrisph_hessian(p, i, order, buf, len, buf.add(1000), len),
                    )
                }
                14 => (
                    "mrisph_stencil_fallbacks",
                    mrisph_stencil_fallbacks(p, i, &mut out_n, null_mut()),
                ),
                15 => {
                    let mut h = null_mut();
                    let st = mrisph_solver_create(p, &mut h);
                    if st == MRISPH_OK {
                        self.solvers.push(h);
                    }
                    ("mrisph_solver_create", st)
                }
                16 => {
                    if let Some(h) = self.solvers.pop() {
                        mrisph_solver_destroy(h);
                        self.destroyed_s.push(h);
                    }
                    ("mrisph_solver_destroy", MRISPH_OK)
                }
                17 => ("mrisph_solver_set_mr_mode", mrisph_solver_set_mr_mode(s, i)),
                18 => (
                    "mrisph_solver_set_threads",
                    mrisph_solver_set_threads(s, [0, 1, 3, 1000][self.rng.below(4)]),
                ),
                19 => (
                    "mrisph_solver_set_parameter",
                    mrisph_solver_set_parameter(s, i, d),
                ),
                20 => (
                    "mrisph_solver_get_parameter",
                    mrisph_solver_get_parameter(
                        s,
                        i,
                        if d > 0.0 { &mut out_d } else { null_mut() },
                    ),
                ),
                21 => {
                    let v = self.int();
                    (
                        "mrisph_solver_set_int_parameter",
                        mrisph_solver_set_int_parameter(s, i, v),
                    )
                }
                22 => (
                    "mrisph_solver_get_int_parameter",
                    mrisph_solver_get_int_parameter(
                        s,
                        i,
                        if d > 0.0 { &mut out_i } else { null_mut() },
                    ),
                ),
                23 => (
                    "mrisph_solver_field_len",
                    mrisph_solver_field_len(s, i, &mut out_n),
                ),
                24 => (
                    "mrisph_solver_get_field",
                    mrisph_solver_get_field(s, i, buf, len),
                ),
                25 => (
                    "mrisph_solver_set_field",
                    mrisph_solver_set_field(s, i.rem_euclid(9), buf, len),
                ),
                26 => {
                    let dt = if self.rng.below(2) == 0 { 1e-3 } else { d };
                    ("mrisph_solver_step", mrisph_solver_step(s, dt))
                }
                27 => {
                    let callback: MrisphLogCallback = if d > 0.0 { Some(ignore) } else { None };
                    (
                        "mrisph_solver_set_log_callback",
                        mrisph_solver_set_log_callback(s, callback, null_mut(), i),
                    )
                }
                28 => (
                    "mrisph_solver_time",
                    mrisph_solver_time(s, if d > 0.0 { &mut out_d } else { null_mut() }),
                ),
                29 => {
                    let mut stats = MrisphStats::default();
                    if i < 0 {
                        // A layout the library does not know.
                        stats.size = 8;
                    }
                    let out = if d > 0.0 {
                        &mut stats as *mut _
                    } else {
                        null_mut()
                    };
                    ("mrisph_solver_get_stats", mrisph_solver_get_stats(s, out))
                }
                30 => {
                    let path = self.path();
                    ("mrisph_solver_write_vtk", mrisph_solver_write_vtk(s, path))
                }
                31 => {
                    let path = self.path();
                    let mut h = null_mut();
                    let st = mrisph_vtk_series_create(path, &mut h);
                    if st == MRISPH_OK {
                        self.series.push(h);
                    }
                    ("mrisph_vtk_series_create", st)
                }
                32 => {
                    let h = self.series_handle();
                    ("mrisph_vtk_series_write", mrisph_vtk_series_write(h, s))
                }
                33 => {
                    let h = self.series_handle();
                    (
                        "mrisph_vtk_series_len",
                        mrisph_vtk_series_len(h, &mut out_n),
                    )
                }
                34 => {
                    if let Some(h) = self.series.pop() {
                        mrisph_vtk_series_destroy(h);
                        self.destroyed_series.push(h);
                    }
                    ("mrisph_vtk_series_destroy", MRISPH_OK)
                }
                35 => {
                    let path = self.path();
                    let panel = MrisphPanel {
                        title: c"hostile".as_ptr(),
                        n: len.min(1000),
                        positions: self.lattice.as_ptr(),
                        spacing: self.spacing.as_ptr(),
                        values: self.buf.as_ptr(),
                    };
                    let n_panels = if len == 0 { 0 } else { 1 };
                    let panels = if d > 0.0 { &panel as *const _ } else { null() };
                    let (lo, hi) = (self.double(), self.double());
                    let px = [0u32, 64, 100, 5000][self.rng.below(4)];
                    (
                        "mrisph_write_png",
                        mrisph_write_png(path, n_panels, panels, i, lo, hi, null(), px),
                    )
                }
                36 => {
                    let path = self.path();
                    ("mrisph_solver_save", mrisph_solver_save(s, path))
                }
                37 => (
                    "mrisph_particles_add_kind",
                    mrisph_particles_add_kind(p, i.rem_euclid(4) - 1, len.min(1000), buf, buf),
                ),
                38 => {
                    let (x_max, h) = (self.double(), self.double());
                    (
                        "mrisph_particles_add_block",
                        mrisph_particles_add_block(p, i.rem_euclid(3), d, 0.0, x_max, 0.2, h),
                    )
                }
                39 => {
                    let (x_max, h) = (self.double(), self.double());
                    (
                        "mrisph_particles_add_tank_walls",
                        mrisph_particles_add_tank_walls(p, d, 0.0, x_max, 0.2, h, len % 5),
                    )
                }
                40 => {
                    let x_max = self.double();
                    (
                        "mrisph_particles_set_periodic_axes",
                        mrisph_particles_set_periodic_axes(
                            p,
                            i.rem_euclid(3),
                            self.int().rem_euclid(3),
                            d,
                            0.0,
                            x_max,
                            1.0,
                        ),
                    )
                }
                41 => (
                    "mrisph_solver_suggest_dt",
                    mrisph_solver_suggest_dt(
                        s,
                        self.double(),
                        if d > 0.0 { &mut out_d } else { null_mut() },
                    ),
                ),
                42 => ("mrisph_check_abi", mrisph_check_abi(i)),
                43 => {
                    let mut options: MrisphAdvanceOptions = std::mem::zeroed();
                    options.size = match self.rng.below(4) {
                        0 => len,
                        _ => std::mem::size_of::<MrisphAdvanceOptions>(),
                    };
                    let out = if d > 0.0 {
                        &mut options as *mut _
                    } else {
                        null_mut()
                    };
                    (
                        "mrisph_advance_options_default",
                        mrisph_advance_options_default(out),
                    )
                }
                44 => {
                    // Hostile options, bounded to a few steps (an end time of 1e308 with the
                    // defaults would step for hours).
                    let mut options: MrisphAdvanceOptions = std::mem::zeroed();
                    options.size = std::mem::size_of::<MrisphAdvanceOptions>();
                    mrisph_advance_options_default(&mut options);
                    if self.rng.below(4) == 0 {
                        options.size = len;
                    }
                    options.cfl = if self.rng.below(2) == 0 {
                        0.2
                    } else {
                        self.double()
                    };
                    options.fixed_dt = if self.rng.below(2) == 0 {
                        0.0
                    } else {
                        self.double()
                    };
                    options.max_retries = self.int();
                    options.retry_factor = if self.rng.below(2) == 0 {
                        0.5
                    } else {
                        self.double()
                    };
                    options.blow_up_fraction = self.double().abs().min(0.5);
                    options.reference_dt = if self.rng.below(2) == 0 {
                        0.0
                    } else {
                        self.double()
                    };
                    options.max_steps = 1 + self.rng.below(2) as u64;
                    let mut report: MrisphAdvanceReport = std::mem::zeroed();
                    report.size = if self.rng.below(4) == 0 {
                        len
                    } else {
                        std::mem::size_of::<MrisphAdvanceReport>()
                    };
                    let out = if self.rng.below(4) == 0 {
                        null_mut()
                    } else {
                        &mut report as *mut _
                    };
                    (
                        "mrisph_solver_advance",
                        mrisph_solver_advance(s, self.double(), &options, out),
                    )
                }
                45 => {
                    // 2 or 3 mostly, else a dimension that does not exist.
                    let dim = [2, 3, 2, 3, 0, 1, 4, -1, i32::MIN][self.rng.below(9)];
                    let mut h = null_mut();
                    let st = mrisph_particles_create_dim(dim, &mut h);
                    if st == MRISPH_OK {
                        let mut got = 0;
                        assert_eq!(mrisph_particles_dim(h, &mut got), MRISPH_OK);
                        assert_eq!(got, dim);
                        if dim == 3 {
                            let (pos, sp) = (self.lattice3.as_ptr(), self.spacing3.as_ptr());
                            mrisph_particles_add(h, 125, pos, sp);
                        } else {
                            let (pos, sp) = (self.lattice.as_ptr(), self.spacing.as_ptr());
                            mrisph_particles_add(h, 100, pos, sp);
                        }
                        self.particles.push(h);
                    } else {
                        assert!(h.is_null());
                    }
                    ("mrisph_particles_create_dim", st)
                }
                46 => (
                    "mrisph_particles_dim",
                    mrisph_particles_dim(p, if i < 0 { null_mut() } else { &mut out_i }),
                ),
                47 => (
                    "mrisph_solver_dim",
                    mrisph_solver_dim(s, if i < 0 { null_mut() } else { &mut out_i }),
                ),
                48 => {
                    let (x_max, h) = (self.double(), self.double());
                    (
                        "mrisph_particles_add_block_3d",
                        mrisph_particles_add_block_3d(
                            p,
                            i.rem_euclid(3),
                            d,
                            0.0,
                            0.0,
                            x_max,
                            0.2,
                            0.4,
                            h,
                        ),
                    )
                }
                49 => {
                    let (x_max, h) = (self.double(), self.double());
                    (
                        "mrisph_particles_add_tank_walls_3d",
                        mrisph_particles_add_tank_walls_3d(
                            p,
                            d,
                            0.0,
                            0.0,
                            x_max,
                            0.2,
                            0.2,
                            h,
                            len % 4,
                        ),
                    )
                }
                50 => {
                    let x_max = self.double();
                    let (fy, fz) = (self.int().rem_euclid(3), self.int().rem_euclid(3));
                    (
                        "mrisph_particles_set_periodic_axes_3d",
                        mrisph_particles_set_periodic_axes_3d(
                            p,
                            i.rem_euclid(3),
                            fy,
                            fz,
                            d,
                            0.0,
                            0.0,
                            x_max,
                            1.0,
                            1.0,
                        ),
                    )
                }
                51 => {
                    let x_max = self.double();
                    (
                        "mrisph_particles_set_periodic_3d",
                        mrisph_particles_set_periodic_3d(p, d, 0.0, 0.0, x_max, 1.0, 1.0),
                    )
                }
                52 => {
                    let path = self.path();
                    let dim = [2, 3, 0, 4][self.rng.below(4)];
                    let mut h = null_mut();
                    let st = mrisph_solver_load_dim(path, dim, &mut h);
                    if st == MRISPH_OK {
                        let mut got = 0;
                        assert_eq!(mrisph_solver_dim(h, &mut got), MRISPH_OK);
                        assert_eq!(got, dim);
                        self.solvers.push(h);
                    }
                    ("mrisph_solver_load_dim", st)
                }
                _ => {
                    let path = self.path();
                    let mut h = null_mut();
                    let st = mrisph_solver_load(path, &mut h);
                    if st == MRISPH_OK {
                        self.solvers.push(h);
                    }
                    ("mrisph_solver_load", st)
                }
            }
        }
    }

    fn counts(&self) -> Vec<usize> {
        self.particles
            .iter()
            .map(|&p| {
                let mut n = 0;
                // SAFETY: live handles.
                unsafe { mrisph_particles_len(p, &mut n) };
                n
            })
            .collect()
    }
}

#[test]
fn random_call_sequences_give_only_documented_statuses() {
    let dir = std::env::temp_dir().join(format!("mrisph-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let documented = documented_errors();
    let mut world = World::new(&dir);
    let mut observed: BTreeMap<&'static str, BTreeSet<i32>> = BTreeMap::new();
    let calls = 6000;
    for _ in 0..calls {
        let before = world.counts();
        // SAFETY: see `World::call`.
        let (name, status) = unsafe { world.call() };
        assert_ne!(status, MRISPH_ERROR_INTERNAL, "{name}: internal error");
        observed.entry(name).or_default().insert(status);
        if status != MRISPH_OK {
            let after = world.counts();
            assert_eq!(
                &after[..before.len().min(after.len())],
                &before[..before.len().min(after.len())],
                "{name} failed and changed a particle set"
            );
        }
        // Keep the shared buffer sane for the next calls most of the time.
        if world.rng.below(10) == 0 {
            world
                .buf
                .iter_mut()
                .enumerate()
                .for_each(|(k, v)| *v = 0.0125 + 0.025 * (k % 40) as f64);
        }
    }
    for p in world.particles.drain(..) {
        // SAFETY: live handles.
        unsafe { mrisph_particles_destroy(p) };
    }
    for s in world.solvers.drain(..) {
        // SAFETY: live handles.
        unsafe { mrisph_solver_destroy(s) };
    }
    for h in world.series.drain(..) {
        // SAFETY: live handles.
        unsafe { mrisph_vtk_series_destroy(h) };
    }
    let _ = std::fs::remove_dir_all(&dir);
    // Every status-returning function was called, and returned only what it documents.
    let mut undocumented = Vec::new();
    for (name, errors) in &documented {
        let Some(errors) = errors else { continue };
        let seen = observed
            .get(name.as_str())
            .unwrap_or_else(|| panic!("{name} was never called"));
        let allowed: BTreeSet<i32> = errors.iter().map(|e| status_value(e)).collect();
        for &status in seen {
            if status != MRISPH_OK && !allowed.contains(&status) {
                undocumented.push(format!("{name} returned {status}"));
            }
        }
    }
    println!("{calls} calls; statuses per function: {observed:?}");
    assert!(
        undocumented.is_empty(),
        "undocumented statuses: {undocumented:?}"
    );
    let all: BTreeSet<i32> = observed.values().flatten().copied().collect();
    assert!(all.contains(&MRISPH_OK) && all.contains(&MRISPH_ERROR_INVALID_HANDLE));
    assert!(all.contains(&MRISPH_ERROR_IO) && all.contains(&MRISPH_ERROR_CHECKPOINT));
}
