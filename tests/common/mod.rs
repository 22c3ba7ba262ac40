//! Shared helpers of the integration tests: the benchmark function of docs/method.md
//! ("Benchmark 1") and error norms, one random generator, the C ABI's last-error reader and
//! the Taylor-Green case set up through the C ABI.
#![allow(dead_code)]

use std::ffi::CStr;
use std::ptr::null_mut;

use mrisph::ffi::*;
use mrisph::{
    MrMode, OperatorOrder, OperatorSettings, ParticleSet, Smoothing, SmoothingRule, Solver,
    Stencils,
};

/// G(x, y) = -(x^3 + y^3) + exp(-((x-b)/a)^2 - ((y-b)/a)^2) and its derivatives.
pub struct TestFunction {
    pub a: f64,
    pub b: f64,
}

impl TestFunction {
    pub const DEFAULT: TestFunction = TestFunction { a: 0.1, b: 0.5 };
    fn e(&self, x: f64, y: f64) -> f64 {
        (-((x - self.b) / self.a).powi(2) - ((y - self.b) / self.a).powi(2)).exp()
    }
    pub fn value(&self, x: f64, y: f64) -> f64 {
        -(x.powi(3) + y.powi(3)) + self.e(x, y)
    }
    pub fn dx(&self, x: f64, y: f64) -> f64 {
        -3.0 * x * x - 2.0 * (x - self.b) / (self.a * self.a) * self.e(x, y)
    }
    pub fn laplacian(&self, x: f64, y: f64) -> f64 {
        let a2 = self.a * self.a;
        let r2 = (x - self.b).powi(2) + (y - self.b).powi(2);
        -6.0 * (x + y) + (4.0 * r2 / (a2 * a2) - 4.0 / a2) * self.e(x, y)
    }
}

/// Relative L2 error sqrt(sum V e^2 / sum V exact^2) and relative max error over the particles
/// for which `select` holds.
pub fn relative_errors(
    particles: &ParticleSet,
    numerical: &[f64],
    exact: &[f64],
    select: impl Fn(f64, f64) -> bool,
) -> (f64, f64) {
    let (mut num, mut den, mut emax, mut xmax) = (0.0, 0.0, 0.0f64, 0.0f64);
    for i in 0..particles.len() {
        let (x, y) = (particles.x()[i], particles.y()[i]);
        if !select(x, y) {
            continue;
        }
        let v = particles.spacing()[i].powi(2);
        let e = numerical[i] - exact[i];
        num += v * e * e;
        den += v * exact[i] * exact[i];
        emax = emax.max(e.abs());
        xmax = xmax.max(exact[i].abs());
    }
    ((num / den).sqrt(), emax / xmax)
}

/// True inside the unit square.
pub fn in_square(x: f64, y: f64) -> bool {
    (0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y)
}

/// The band layout of docs/method.md, "Benchmark 1" as a particle set (padded by 3 h_large).
pub fn band_particles(d_large: f64, d_small: f64) -> ParticleSet {
    let (pos, spacing) = mrisph::layout::band_layout(d_large, d_small, 3.0 * 1.3 * d_large);
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    p
}

/// Numerical and exact dG/dx and lap G on every particle for one mode, order and settings.
pub struct BenchmarkFields {
    pub dx: Vec<f64>,
    pub exact_dx: Vec<f64>,
    pub lap: Vec<f64>,
    pub exact_lap: Vec<f64>,
}

pub fn benchmark_fields(
    particles: &ParticleSet,
    f: &TestFunction,
    mode: MrMode,
    order: OperatorOrder,
    settings: &OperatorSettings,
) -> BenchmarkFields {
    let n = particles.len();
    let (xs, ys) = (particles.x(), particles.y());
    let phi: Vec<f64> = (0..n).map(|i| f.value(xs[i], ys[i])).collect();
    let stencils = stencils_on(particles, mode.derivative_rule(), order, settings);
    let mut grad = vec![0.0; 2 * n];
    stencils.gradient(&phi, &mut grad);
    let mut lap = vec![0.0; n];
    stencils.laplacian(&phi, &mut lap);
    BenchmarkFields {
        dx: grad.chunks(2).map(|g| g[0]).collect(),
        exact_dx: (0..n).map(|i| f.dx(xs[i], ys[i])).collect(),
        lap,
        exact_lap: (0..n).map(|i| f.laplacian(xs[i], ys[i])).collect(),
    }
}

/// dG/dx and lap G relative L2 errors over the square for one mode and order.
pub fn benchmark_errors(
    particles: &ParticleSet,
    f: &TestFunction,
    mode: MrMode,
    order: OperatorOrder,
    settings: &OperatorSettings,
) -> (f64, f64) {
    let b = benchmark_fields(particles, f, mode, order, settings);
    let eg = relative_errors(particles, &b.dx, &b.exact_dx, in_square).0;
    let el = relative_errors(particles, &b.lap, &b.exact_lap, in_square).0;
    (eg, el)
}

/// The tests' one deterministic random generator (64-bit LCG, top bits), so they need no
/// dependency.
pub struct Lcg(pub u64);
impl Lcg {
    /// 53 random bits.
    pub fn bits(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 11
    }

    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.bits() as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        (self.bits() % n.max(1) as u64) as usize
    }
}

/// The calling thread's last C ABI error message.
pub fn last_error() -> String {
    // SAFETY: the library returns a valid NUL-terminated string.
    unsafe { CStr::from_ptr(mrisph_last_error_message()) }
        .to_string_lossy()
        .into_owned()
}

/// Asserts a status and that the last error message mentions `needle`.
pub fn expect_status(status: i32, expected: i32, needle: &str) {
    let msg = last_error();
    assert_eq!(status, expected, "{msg}");
    assert!(msg.contains(needle), "{msg:?} should mention {needle:?}");
}

/// The Taylor-Green vortex at Re = 1e6 through the C ABI: the periodic band layout
/// (`d_large`, `d_small`) with the exact initial velocity, `threads` worker threads. Returns the
/// solver and its particle count.
pub fn c_taylor_green(d_large: f64, d_small: f64, threads: usize) -> (*mut MrisphSolver, usize) {
    let (pos, spacing) = mrisph::layout::band_layout(d_large, d_small, 0.0);
    let n = spacing.len();
    let tg = mrisph::taylor_green::TaylorGreen::RE_1E6;
    let vel: Vec<f64> = pos
        .chunks(2)
        .flat_map(|q| tg.velocity(q[0], q[1], 0.0))
        .collect();
    let (mut p, mut s) = (null_mut(), null_mut());
    // SAFETY: buffers sized as passed; the solver is destroyed by the caller.
    unsafe {
        assert_eq!(mrisph_particles_create(&mut p), MRISPH_OK);
        assert_eq!(
            mrisph_particles_add(p, n, pos.as_ptr(), spacing.as_ptr()),
            MRISPH_OK
        );
        assert_eq!(
            mrisph_particles_set_periodic(p, 0.0, 0.0, 1.0, 1.0),
            MRISPH_OK
        );
        assert_eq!(mrisph_particles_set_threads(p, threads), MRISPH_OK);
        assert_eq!(mrisph_solver_create(p, &mut s), MRISPH_OK);
        mrisph_particles_destroy(p);
        assert_eq!(
            mrisph_solver_set_field(s, MRISPH_FIELD_VELOCITY, vel.as_ptr(), 2 * n),
            MRISPH_OK
        );
    }
    (s, n)
}

/// Every field of a solver through the C ABI: positions, velocity, pressure, density, spacing,
/// smoothing length (one vector each, interleaved where a field has several values).
pub fn c_fields(s: *const MrisphSolver, n: usize) -> Vec<Vec<f64>> {
    [
        (MRISPH_FIELD_POSITION, 2),
        (MRISPH_FIELD_VELOCITY, 2),
        (MRISPH_FIELD_PRESSURE, 1),
        (MRISPH_FIELD_DENSITY, 1),
        (MRISPH_FIELD_SPACING, 1),
        (MRISPH_FIELD_SMOOTHING_LENGTH, 1),
    ]
    .into_iter()
    .map(|(field, width)| {
        let mut buf = vec![0.0; width * n];
        // SAFETY: a buffer of the length passed.
        assert_eq!(
            unsafe { mrisph_solver_get_field(s, field, buf.as_mut_ptr(), buf.len()) },
            MRISPH_OK
        );
        buf
    })
    .collect()
}

/// Every field of a solver ([`c_fields`]) and its time, as bits.
pub fn c_state(s: *const MrisphSolver, n: usize) -> Vec<u64> {
    let mut out: Vec<u64> = c_fields(s, n)
        .iter()
        .flat_map(|f| f.iter().map(|v| v.to_bits()))
        .collect();
    let mut t = 0.0;
    // SAFETY: a valid out-pointer.
    assert_eq!(unsafe { mrisph_solver_time(s, &mut t) }, MRISPH_OK);
    out.push(t.to_bits());
    out
}

/// `k` steps of `dt` through the C ABI, each required to succeed.
pub fn c_steps(s: *mut MrisphSolver, k: usize, dt: f64) {
    for _ in 0..k {
        // SAFETY: a live handle.
        let status = unsafe { mrisph_solver_step(s, dt) };
        assert_eq!(status, MRISPH_OK, "{}", last_error());
    }
}

/// The committed C header.
pub fn header() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/mrisph.h"))
        .expect("include/mrisph.h")
}

/// Each function of the header with the statuses its doc comment's "Errors:" paragraph lists
/// (None for a function without such a paragraph).
pub fn documented_errors() -> std::collections::BTreeMap<String, Option<Vec<String>>> {
    let header = header();
    let lines: Vec<&str> = header.lines().collect();
    let mut out = std::collections::BTreeMap::new();
    for (k, line) in lines.iter().enumerate() {
        let Some(start) = line.find("mrisph_") else {
            continue;
        };
        let is_declaration = ["int ", "void ", "const char *"]
            .iter()
            .any(|p| line.starts_with(p))
            && line.contains('(');
        if !is_declaration {
            continue;
        }
        let name: String = line[start..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // The doc block above the declaration.
        let mut top = k;
        while top > 0 && !lines[top - 1].starts_with("/**") {
            top -= 1;
        }
        let block = &lines[top..k];
        let mut errors: Option<Vec<String>> = None;
        let mut inside = false;
        for l in block {
            let text = l.trim_start_matches(['/', ' ', '*']);
            if text.starts_with("Errors:") {
                inside = true;
                errors = Some(Vec::new());
            } else if text.is_empty() {
                inside = false;
            }
            if inside {
                let list = errors.as_mut().expect("inside an Errors paragraph");
                for (i, _) in text.match_indices("MRISPH_ERROR_") {
                    let token: String = text[i..]
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    list.push(token);
                }
            }
        }
        out.insert(name, errors);
    }
    out
}

/// The value of an `MRISPH_*` status macro of the header.
pub fn status_value(name: &str) -> i32 {
    let header = header();
    header
        .lines()
        .find_map(|l| {
            let rest = l.strip_prefix("#define ")?;
            let (n, v) = rest.split_once(' ')?;
            (n == name).then(|| v.trim().parse().ok()).flatten()
        })
        .unwrap_or_else(|| panic!("no macro {name}"))
}

/// The bits of a solver's state (positions, velocity, pressure, time), for bitwise comparisons.
pub fn state_bits(s: &Solver) -> Vec<u64> {
    let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
    let p = s.particles();
    [p.x(), p.y(), u, v, s.pressure(), &[s.time()]]
        .iter()
        .flat_map(|f| f.iter().map(|x| x.to_bits()))
        .collect()
}

/// Runs `solver` with steps of `dt` up to time `t` (the last step shortened to land on it).
pub fn run_to<S: mrisph::Space>(solver: &mut mrisph::Solver<S>, t: f64, dt: f64) {
    while solver.time() < t - 1e-12 {
        let step = dt.min(t - solver.time());
        solver
            .step(step)
            .unwrap_or_else(|e| panic!("t = {}: {e}", solver.time()));
    }
}

/// The code of the parameter named `name` (an MRISPH_PARAM_* name without the prefix).
pub fn parameter_code(name: &str) -> i32 {
    mrisph::step::PARAMETERS
        .iter()
        .find(|q| q.name == name)
        .unwrap_or_else(|| panic!("no parameter {name}"))
        .code
}

/// The stencils of `particles` on `rule` at `order` (the smoothing ratio of `settings`).
pub fn stencils_on(
    particles: &ParticleSet,
    rule: SmoothingRule,
    order: OperatorOrder,
    settings: &OperatorSettings,
) -> Stencils {
    let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio).unwrap();
    let mut stencils = Stencils::new();
    stencils
        .build(particles, &smoothing, rule, order, settings)
        .unwrap();
    stencils
}
