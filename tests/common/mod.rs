//! Shared helpers of the integration tests: the benchmark function of method.md §5 and error norms.
#![allow(dead_code)]

use mrisph::{MrMode, OperatorOrder, OperatorSettings, ParticleSet, Smoothing, Stencils};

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

/// The band layout of method.md §5 as a particle set (padded by 3 h_large).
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
    let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio).unwrap();
    let mut stencils = Stencils::new();
    stencils
        .build(
            particles,
            &smoothing,
            mode.derivative_rule(),
            order,
            settings,
        )
        .unwrap();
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

/// A small deterministic generator (64-bit LCG), so the tests need no dependency.
pub struct Lcg(pub u64);
impl Lcg {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
