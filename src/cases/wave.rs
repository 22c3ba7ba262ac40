//! A standing wave in a tank of width L = 1 m and depth h = L/2, surface
//! h + A cos(pi x / L) at rest at t = 0.

use super::*;

/// Tank width L (m).
pub const LENGTH: f64 = 1.0;
/// Still-water depth (m).
pub const DEPTH: f64 = 0.5;

/// Linear-theory period 2 pi / omega, omega^2 = g k tanh(k h), k = pi / L.
pub fn linear_period() -> f64 {
    2.0 * PI / linear_frequency(1)
}

/// Linear-theory angular frequency of the tank's sloshing mode `mode` (k = mode pi / L).
pub fn linear_frequency(mode: u32) -> f64 {
    let k = f64::from(mode) * PI / LENGTH;
    (G * k * (k * DEPTH).tanh()).sqrt()
}

/// The first mode's oscillation fitted to an elevation record ([`fit_elevation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElevationFit {
    /// Period 2 pi / omega of the first mode (s).
    pub period: f64,
    /// The first mode's amplitude at t = 0 (m).
    pub amplitude: f64,
    /// Decay rate gamma of the first mode's amplitude (1/s).
    pub decay_rate: f64,
    /// Amplitude of the free second mode (m).
    pub second_mode: f64,
    /// Amplitude of the first mode's bound harmonic at 2 omega (m).
    pub harmonic: f64,
    /// Root mean square of the record's departure from the fit (m).
    pub residual_rms: f64,
}

/// The columns of the model at time t for the first mode's frequency `omega` and decay
/// rate `gamma`: a constant, the damped first mode, its harmonic at 2 omega and the free
/// second mode at `ratio` omega.
fn model_columns(t: f64, omega: f64, gamma: f64, ratio: f64) -> [f64; 7] {
    let (s1, c1) = (omega * t).sin_cos();
    let (s2, c2) = (ratio * omega * t).sin_cos();
    let envelope = (-gamma * t).exp();
    [
        1.0,
        envelope * c1,
        envelope * s1,
        c1 * c1 - s1 * s1,
        2.0 * s1 * c1,
        c2,
        s2,
    ]
}

/// Linear least squares of the model's columns at (omega, gamma): the coefficients and
/// the sum of squared residuals (None when the normal equations are not positive definite
/// or the residual is not a number).
fn least_squares(
    series: &[(f64, f64)],
    omega: f64,
    gamma: f64,
    ratio: f64,
) -> Option<([f64; 7], f64)> {
    let mut normal = nalgebra::SMatrix::<f64, 7, 7>::zeros();
    let mut rhs = nalgebra::SVector::<f64, 7>::zeros();
    let mut sum_eta2 = 0.0;
    for &(t, eta) in series {
        let c = nalgebra::SVector::<f64, 7>::from(model_columns(t, omega, gamma, ratio));
        normal += c * c.transpose();
        rhs += c * eta;
        sum_eta2 += eta * eta;
    }
    let coefficients = normal.cholesky()?.solve(&rhs);
    // |eta - A c|^2 = |eta|^2 - c . (A^T eta) at the least-squares solution (round-off
    // can take it a little below 0).
    let residual = sum_eta2 - coefficients.dot(&rhs);
    if residual.is_nan() {
        return None;
    }
    Some((coefficients.into(), residual.max(0.0)))
}

/// Golden-section minimum of `f` on [lo, hi] after `iterations` steps: (x, f(x)).
fn golden_minimum(
    mut f: impl FnMut(f64) -> f64,
    lo: f64,
    hi: f64,
    iterations: usize,
) -> (f64, f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..iterations {
        if f1 <= f2 {
            (b, x2, f2) = (x2, x1, f1);
            x1 = b - r * (b - a);
            f1 = f(x1);
        } else {
            (a, x1, f1) = (x1, x2, f2);
            x2 = a + r * (b - a);
            f2 = f(x2);
        }
    }
    if f1 <= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// Fits an elevation record (t, eta) at a side wall with
///
/// ```text
/// eta = c0 + e^(-gamma t) (c1 cos omega t + c2 sin omega t) + c3 cos 2 omega t
///       + c4 sin 2 omega t + c5 cos omega_2 t + c6 sin omega_2 t
/// ```
///
/// with omega_2 = r omega, r = omega_2 / omega_1 of linear theory (1.474 here): the first
/// mode, slowly damped, the harmonic it binds at second order (not damped in the model:
/// letting it decay changes the period by about 5e-6 of itself), and the free second mode
/// that a start from rest with a cosine surface excites at second order (docs/walls.md,
/// "Standing wave"). omega is searched within 10 % of linear theory (a grid of 201, then
/// golden section) and gamma in [0, 1] 1/s (a growing record gets gamma = 0) by least
/// squares. None when the record's finite samples are fewer than 20, span less than 1.5
/// linear periods (in one period the first and the second mode cannot be told apart: their
/// beat lasts 2.1) or leave a gap longer than an eighth of one, or when the best omega lies
/// at an end of the search range (no first mode within 10 % of linear theory). A record that is no standing wave
/// still gets a fit; its `residual_rms` is then of the order of the amplitude.
pub fn fit_elevation(series: &[(f64, f64)]) -> Option<ElevationFit> {
    let valid: Vec<(f64, f64)> = series.iter().copied().filter(|s| s.1.is_finite()).collect();
    let span = valid.last()?.0 - valid.first()?.0;
    let gap = valid
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .fold(0.0, f64::max);
    let period = linear_period();
    if valid.len() < 20 || span.is_nan() || span < 1.5 * period || gap > period / 8.0 {
        return None;
    }
    let ratio = linear_frequency(2) / linear_frequency(1);
    // The best gamma for a given omega, and its sum of squared residuals.
    let residual = |omega: f64, gamma: f64| {
        least_squares(&valid, omega, gamma, ratio).map_or(f64::INFINITY, |(_, r)| r)
    };
    let best_gamma = |omega: f64| golden_minimum(|g| residual(omega, g), 0.0, 1.0, 30);
    let omega_lin = linear_frequency(1);
    let (lo, hi) = (0.9 * omega_lin, 1.1 * omega_lin);
    let grid = 200;
    let step = (hi - lo) / grid as f64;
    let (start, best) = (0..=grid)
        .map(|k| lo + k as f64 * step)
        .map(|omega| (omega, best_gamma(omega).1))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    if !best.is_finite() {
        return None;
    }
    let (omega, _) = golden_minimum(
        |w| best_gamma(w).1,
        (start - step).max(lo),
        (start + step).min(hi),
        40,
    );
    if omega - lo < step || hi - omega < step {
        return None;
    }
    let (gamma, sum) = best_gamma(omega);
    let (c, _) = least_squares(&valid, omega, gamma, ratio)?;
    Some(ElevationFit {
        period: 2.0 * PI / omega,
        amplitude: c[1].hypot(c[2]),
        decay_rate: gamma,
        second_mode: c[5].hypot(c[6]),
        harmonic: c[3].hypot(c[4]),
        residual_rms: (sum / valid.len() as f64).sqrt(),
    })
}

/// The wave of amplitude `a` (m) with `n` coarse spacings over L: uniform, or a fine band
/// (half the spacing) within L/8 of the surface. The columns are stretched to the initial
/// surface; the pressure starts hydrostatic under it.
pub fn case(n: usize, layout: Layout, a: f64) -> Result<Case> {
    let (l, h) = (LENGTH, DEPTH);
    let d = l / n as f64;
    let mut p = ParticleSet::new();
    let bands = match layout {
        Layout::Uniform => vec![(0.0, h, d)],
        Layout::MultiResolution => vec![(0.0, h - l / 8.0, d), (h - l / 8.0, h, 0.5 * d)],
    };
    let d_fine = bands.last().map_or(d, |b| b.2);
    let eta = |x: f64| a * (PI * x / l).cos();
    let mut positions = Vec::new();
    let mut spacing = Vec::new();
    for &(y0, y1, dd) in &bands {
        let (q, s) = block([0.0, y0], [l, y1], dd)?;
        positions.extend(q);
        spacing.extend(s);
    }
    for q in positions.chunks_exact_mut(2) {
        q[1] *= (h + eta(q[0])) / h;
    }
    p.add(&positions, &spacing)?;
    in_tank(p, [l, h + 0.3 * l], [d_fine, d], |x| h + eta(x))
}

/// The surface elevation at the left wall: the mean height of the flagged fluid particles
/// within 1.5 d_fine of it, minus the still depth (NaN when none is flagged there).
pub fn elevation_at_wall(solver: &Solver, d_fine: f64) -> f64 {
    let p = solver.particles();
    let surf = solver.free_surface();
    let (mut sum, mut n) = (0.0, 0usize);
    for i in (0..p.len()).filter(|&i| surf[i] && p.x()[i] < 1.5 * d_fine) {
        sum += p.y()[i];
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64 - DEPTH
    }
}

/// Periods (between successive down-crossings of the mean) and half peak-to-peak amplitudes
/// within each of them, from an elevation series (t, eta).
pub fn periods_and_amplitudes(series: &[(f64, f64)]) -> (Vec<f64>, Vec<f64>) {
    let valid: Vec<(f64, f64)> = series.iter().copied().filter(|s| s.1.is_finite()).collect();
    if valid.len() < 3 {
        return (Vec::new(), Vec::new());
    }
    let mean = valid.iter().map(|s| s.1).sum::<f64>() / valid.len() as f64;
    let mut crossings = Vec::new();
    for w in valid.windows(2) {
        let (a, b) = (w[0].1 - mean, w[1].1 - mean);
        if a > 0.0 && b <= 0.0 {
            crossings.push(w[0].0 + (w[1].0 - w[0].0) * a / (a - b));
        }
    }
    let periods = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    let amplitudes = crossings
        .windows(2)
        .map(|w| {
            let (lo, hi) = valid
                .iter()
                .filter(|s| s.0 >= w[0] && s.0 < w[1])
                .fold((f64::MAX, f64::MIN), |(lo, hi), s| {
                    (lo.min(s.1), hi.max(s.1))
                });
            0.5 * (hi - lo)
        })
        .collect();
    (periods, amplitudes)
}
