//! The wall-bounded benchmark cases (docs/method.md, "Benchmarks 3 to 6"): particle layouts,
//! initial states and reference solutions of the channel flow, the still tank, the standing
//! wave and the dam break. The integration tests, `mrisph-bench` and the examples build their
//! runs from here; the C driver `c_examples/wall_cases.c` builds the same layouts through the C
//! ABI.
//!
//! Every case has a uniform layout and a multi-resolution one (fine particles where the flow
//! needs them, spacing ratio 2). Walls are wall particles of the finest spacing next to them,
//! deep enough for the widest kernel support in use ([`wall_layers`]); the dam break also comes
//! with walls of two spacings ([`dam_break::case_with_graded_walls`]).

use std::f64::consts::PI;

use crate::error::Result;
use crate::layout::{block, graded_tank_walls, tank_walls};
use crate::mr::MrMode;
use crate::particles::{ParticleKind, ParticleSet, PeriodicBox};
use crate::step::{Solver, SolverSettings};

/// Density of water used by every case (kg/m^3).
pub const RHO: f64 = 1000.0;
/// Gravity used by the free-surface cases (m/s^2).
pub const G: f64 = 9.81;

/// Uniform particles, or the case's multi-resolution layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// One spacing everywhere (the case's fine spacing unless said otherwise).
    Uniform,
    /// Fine particles where the case needs them, coarse (twice the spacing) elsewhere.
    MultiResolution,
}

/// A case ready to run: its particles, settings and initial pressure (the hydrostatic field
/// where there is gravity, the first PPE warm start).
#[derive(Debug, Clone)]
pub struct Case {
    /// Fluid and wall particles.
    pub particles: ParticleSet,
    /// Density, viscosity and body force of the case (other settings at their defaults).
    pub settings: SolverSettings,
    /// Initial pressure per particle.
    pub pressure: Vec<f64>,
    /// The finest spacing of the layout.
    pub d_fine: f64,
    /// The coarsest spacing of the layout.
    pub d_coarse: f64,
}

impl Case {
    /// A solver on the case in `mode` with `threads` worker threads.
    pub fn solver(&self, mode: MrMode, threads: usize) -> Result<Solver> {
        let mut solver = Solver::new(&self.particles)?;
        solver.set_mode(mode);
        solver.set_threads(threads)?;
        solver.set_settings(self.settings)?;
        solver.set_pressure(&self.pressure)?;
        Ok(solver)
    }
}

/// Wall layers of spacing `d_wall` that give a full support of radius 2 k d_coarse (k = 1.3)
/// to the first fluid particle, which sits d_wall / 2 from the wall.
pub fn wall_layers(d_coarse: f64, d_wall: f64) -> usize {
    (wall_depth(d_coarse, d_wall) / d_wall - 1e-9).ceil() as usize
}

/// The depth 2 k d_coarse - d_wall / 2 (k = 1.3) that a wall whose surface layer has spacing
/// `d_wall` needs behind its surface.
pub fn wall_depth(d_coarse: f64, d_wall: f64) -> f64 {
    2.0 * 1.3 * d_coarse - 0.5 * d_wall
}

fn settings(viscosity: f64, gravity: [f64; 2]) -> SolverSettings {
    SolverSettings {
        density: RHO,
        viscosity,
        gravity: [gravity[0], gravity[1], 0.0],
        ..SolverSettings::default()
    }
}

fn hydrostatic(particles: &ParticleSet, surface: impl Fn(f64) -> f64) -> Vec<f64> {
    (0..particles.len())
        .map(|i| {
            if particles.is_fluid(i) {
                RHO * G * (surface(particles.x()[i]) - particles.y()[i]).max(0.0)
            } else {
                0.0
            }
        })
        .collect()
}

/// Adds horizontal bands [y0, y1) of fluid of the given spacings over [x0, x1).
fn add_bands(particles: &mut ParticleSet, x: [f64; 2], bands: &[(f64, f64, f64)]) -> Result<()> {
    for &(y0, y1, d) in bands {
        let (q, s) = block([x[0], y0], [x[1], y1], d)?;
        particles.add(&q, &s)?;
    }
    Ok(())
}

/// Water at rest filling [0, size[0]) x [0, size[1]) at the left of an open tank whose inside is
/// [0, tank[0]) x [0, tank[1]), with spacing `d` (uniform) or `d / 2` below `fine_below` (MR);
/// walls of the fine spacing, the pressure hydrostatic.
fn water_in_tank(
    size: [f64; 2],
    fine_below: f64,
    tank: [f64; 2],
    d: f64,
    layout: Layout,
) -> Result<Case> {
    let mut p = ParticleSet::new();
    let d_fine = match layout {
        Layout::Uniform => {
            add_bands(&mut p, [0.0, size[0]], &[(0.0, size[1], d)])?;
            d
        }
        Layout::MultiResolution => {
            let bands = [(0.0, fine_below, 0.5 * d), (fine_below, size[1], d)];
            add_bands(&mut p, [0.0, size[0]], &bands)?;
            0.5 * d
        }
    };
    in_tank(p, tank, [d_fine, d], |_| size[1])
}

/// Adds the walls of an open tank with inside [0, tank[0]) x [0, tank[1]) to the fluid `p`
/// (spacing d_fine, deep enough for d_coarse) and starts the pressure hydrostatic below
/// `surface(x)`; water viscosity, gravity -g.
fn in_tank(
    mut p: ParticleSet,
    tank: [f64; 2],
    [d_fine, d_coarse]: [f64; 2],
    surface: impl Fn(f64) -> f64,
) -> Result<Case> {
    let (q, s) = tank_walls([0.0, 0.0], tank, d_fine, wall_layers(d_coarse, d_fine))?;
    p.add_kind(ParticleKind::Wall, &q, &s)?;
    let pressure = hydrostatic(&p, surface);
    Ok(Case {
        particles: p,
        settings: settings(1e-6, [0.0, -G]),
        pressure,
        d_fine,
        d_coarse,
    })
}

/// Channel flow between walls at y = 0 and y = H, periodic in x, driven from rest by a body
/// force g_x (Morris, Fox and Zhu 1997). H = 1 m, nu = 0.1 m^2/s, U_max = 1 m/s: Re = 10.
pub mod poiseuille {
    use super::*;

    /// Channel height H (m).
    pub const HEIGHT: f64 = 1.0;
    /// Kinematic viscosity (m^2/s).
    pub const VISCOSITY: f64 = 0.1;
    /// Centre-line speed at steady state (m/s).
    pub const U_MAX: f64 = 1.0;
    /// The body force g_x = 8 nu U_max / H^2.
    pub const BODY_FORCE: f64 = 8.0 * VISCOSITY * U_MAX / (HEIGHT * HEIGHT);

    /// The channel with `n` fine spacings across H (multiple of 8): uniform, or fine within H/4
    /// of each wall and twice as coarse in the middle. The period in x is H.
    pub fn case(n: usize, layout: Layout) -> Result<Case> {
        let h = HEIGHT;
        let d = h / n as f64;
        let lx = h;
        let mut p = ParticleSet::new();
        let d_coarse = match layout {
            Layout::Uniform => {
                add_bands(&mut p, [0.0, lx], &[(0.0, h, d)])?;
                d
            }
            Layout::MultiResolution => {
                let bands = [
                    (0.0, 0.25 * h, d),
                    (0.25 * h, 0.75 * h, 2.0 * d),
                    (0.75 * h, h, d),
                ];
                add_bands(&mut p, [0.0, lx], &bands)?;
                2.0 * d
            }
        };
        let t = wall_layers(d_coarse, d) as f64 * d;
        for (y0, y1) in [(-t, 0.0), (h, h + t)] {
            let (q, s) = block([0.0, y0], [lx, y1], d)?;
            p.add_kind(ParticleKind::Wall, &q, &s)?;
        }
        p.set_periodic(Some(PeriodicBox::with_axes(
            [true, false],
            [0.0, 0.0],
            [lx, h],
        )?));
        let pressure = vec![0.0; p.len()];
        Ok(Case {
            particles: p,
            settings: settings(VISCOSITY, [BODY_FORCE, 0.0]),
            pressure,
            d_fine: d,
            d_coarse,
        })
    }

    /// The series solution u(y, t) from rest (200 terms: converged to round-off for
    /// t >= 1e-4 H^2 / nu).
    pub fn velocity(y: f64, t: f64) -> f64 {
        let (h, nu, g) = (HEIGHT, VISCOSITY, BODY_FORCE);
        let mut u = g / (2.0 * nu) * y * (h - y);
        for k in 0..200 {
            let m = (2 * k + 1) as f64;
            u -= 4.0 * g * h * h / (nu * PI.powi(3) * m.powi(3))
                * (PI * y * m / h).sin()
                * (-m * m * PI * PI * nu * t / (h * h)).exp();
        }
        u
    }

    /// The steady profile g_x y (H - y) / (2 nu).
    pub fn steady(y: f64) -> f64 {
        BODY_FORCE * y * (HEIGHT - y) / (2.0 * VISCOSITY)
    }

    /// (velocity rel L2 against `reference(y)`, RMS wall-normal velocity / U_max) over the
    /// fluid, volume weighted.
    pub fn errors(solver: &Solver, reference: impl Fn(f64) -> f64) -> (f64, f64) {
        let p = solver.particles();
        let (u, v) = (&solver.velocity()[0], &solver.velocity()[1]);
        let (mut e2, mut r2, mut v2, mut vol) = (0.0, 0.0, 0.0, 0.0);
        for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
            let w = p.spacing()[i].powi(2);
            let r = reference(p.y()[i]);
            e2 += w * (u[i] - r).powi(2);
            r2 += w * r * r;
            v2 += w * v[i] * v[i];
            vol += w;
        }
        ((e2 / r2).sqrt(), (v2 / vol).sqrt() / U_MAX)
    }
}

/// Still water of depth H in a tank 2H wide, walls on three sides, free surface on top.
pub mod tank {
    use super::*;

    /// Water depth H (m).
    pub const DEPTH: f64 = 1.0;

    /// The tank with `n` coarse spacings over the depth: uniform, or the bottom half at half
    /// the spacing.
    pub fn case(n: usize, layout: Layout) -> Result<Case> {
        let h = DEPTH;
        water_in_tank(
            [2.0 * h, h],
            0.5 * h,
            [2.0 * h, 1.5 * h],
            h / n as f64,
            layout,
        )
    }

    /// Figures of the still tank at a solver's state.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Figures {
        /// Mean height of the flagged fluid particles (m).
        pub surface_height: f64,
        /// Pressure rel L2 over the fluid against rho g (h_s - y), h_s the surface height.
        pub pressure_error: f64,
        /// Pressure rel L2 against rho g (H - y), H the nominal depth.
        pub pressure_error_nominal: f64,
        /// Largest fluid speed over sqrt(g H).
        pub max_speed: f64,
        /// Fluid particles flagged below the top two layers of the start (should be 0).
        pub interior_flagged: usize,
        /// Fluid particles of the top layer of the start not flagged (should be 0).
        pub top_missed: usize,
        /// Fluid particles inside or beyond a wall (should be 0).
        pub outside: usize,
    }

    /// The figures of `solver` against `start` (the case's particles at t = 0, same order).
    pub fn figures(solver: &Solver, start: &ParticleSet) -> Figures {
        let h = DEPTH;
        let p = solver.particles();
        let surf = solver.free_surface();
        let (u, v) = (&solver.velocity()[0], &solver.velocity()[1]);
        let fluid: Vec<usize> = (0..p.len()).filter(|&i| p.is_fluid(i)).collect();
        let flagged: Vec<usize> = fluid.iter().copied().filter(|&i| surf[i]).collect();
        let surface_height =
            flagged.iter().map(|&i| p.y()[i]).sum::<f64>() / flagged.len().max(1) as f64;
        let (mut e2, mut e2n, mut r2) = (0.0, 0.0, 0.0);
        let mut max_speed = 0.0f64;
        let (mut interior_flagged, mut top_missed, mut outside) = (0, 0, 0);
        for &i in &fluid {
            let w = p.spacing()[i].powi(2);
            let pr = solver.pressure()[i];
            let nominal = RHO * G * (h - p.y()[i]);
            e2 += w * (pr - RHO * G * (surface_height - p.y()[i])).powi(2);
            e2n += w * (pr - nominal).powi(2);
            r2 += w * nominal * nominal;
            max_speed = max_speed.max(u[i].hypot(v[i]));
            let d = start.spacing()[i];
            let depth0 = h - start.y()[i];
            if surf[i] && depth0 > 2.0 * d {
                interior_flagged += 1;
            }
            if !surf[i] && depth0 < d {
                top_missed += 1;
            }
            let (x, y) = (p.x()[i], p.y()[i]);
            if !(0.0..=2.0 * h).contains(&x) || y < 0.0 {
                outside += 1;
            }
        }
        Figures {
            surface_height,
            pressure_error: (e2 / r2).sqrt(),
            pressure_error_nominal: (e2n / r2).sqrt(),
            max_speed: max_speed / (G * h).sqrt(),
            interior_flagged,
            top_missed,
            outside,
        }
    }
}

/// A standing wave in a tank of width L = 1 m and depth h = L/2, surface
/// h + A cos(pi x / L) at rest at t = 0.
pub mod wave {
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
}

/// The dam break: a water column of width a = 1 m and height 2a at the left wall of a tank 4a
/// wide (Martin and Moyce 1952; Koshizuka and Oka 1996).
pub mod dam_break {
    use super::*;

    /// Column width a (m).
    pub const WIDTH: f64 = 1.0;

    /// Martin and Moyce (1952), a = 2.25 in, n^2 = 2: (T = t sqrt(2 g / a), Z / a).
    pub const MARTIN_MOYCE: [(f64, f64); 5] = [
        (0.832, 1.217),
        (1.219, 1.474),
        (1.997, 2.292),
        (2.547, 2.995),
        (3.345, 4.134),
    ];
    /// Koshizuka and Oka (1996): (T, Z / a).
    pub const KOSHIZUKA_OKA: [(f64, f64); 9] = [
        (0.0, 1.000),
        (0.381, 1.111),
        (0.769, 1.252),
        (1.153, 1.505),
        (1.537, 1.892),
        (1.935, 2.241),
        (2.323, 2.615),
        (2.719, 3.003),
        (3.096, 3.624),
    ];

    /// The time unit sqrt(a / (2 g)) of T.
    pub fn time_unit() -> f64 {
        (WIDTH / (2.0 * G)).sqrt()
    }

    /// The column with `n` coarse spacings over a: uniform, or its lower quarter (height a/2) at
    /// half the spacing. The tank is 4a wide and 3a high, open: the run-up jet on the right
    /// wall rises above it, so fluid may go two box sizes beyond the walls before a step is
    /// refused (`domain_margin` 2).
    pub fn case(n: usize, layout: Layout) -> Result<Case> {
        let a = WIDTH;
        let mut case = water_in_tank(
            [a, 2.0 * a],
            0.5 * a,
            [4.0 * a, 3.0 * a],
            a / n as f64,
            layout,
        )?;
        case.settings.domain_margin = 2.0;
        Ok(case)
    }

    /// The MR layout of [`case`] with walls of two spacings in place of fine walls throughout
    /// ([`crate::layout::graded_tank_walls`]: two layers of the fine spacing, then coarse
    /// layers to the depth the coarse fluid's support needs; 1,224 wall particles instead of
    /// 2,050 at n = 20). The fluid, the pressure and the settings are those of [`case`].
    pub fn case_with_graded_walls(n: usize) -> Result<Case> {
        let mr = case(n, Layout::MultiResolution)?;
        let q = &mr.particles;
        let fluid: Vec<usize> = (0..q.len()).filter(|&i| q.is_fluid(i)).collect();
        let positions: Vec<f64> = fluid.iter().flat_map(|&i| [q.x()[i], q.y()[i]]).collect();
        let spacing: Vec<f64> = fluid.iter().map(|&i| q.spacing()[i]).collect();
        let mut p = ParticleSet::new();
        p.add(&positions, &spacing)?;
        let (d_fine, d_coarse) = (mr.d_fine, mr.d_coarse);
        let a = WIDTH;
        let (w, s) = graded_tank_walls(
            [0.0, 0.0],
            [4.0 * a, 3.0 * a],
            [d_fine, d_coarse],
            2,
            wall_depth(d_coarse, d_fine),
        )?;
        p.add_kind(ParticleKind::Wall, &w, &s)?;
        let pressure = hydrostatic(&p, |_| 2.0 * a);
        Ok(Case {
            particles: p,
            pressure,
            ..mr
        })
    }

    /// The surge front Z: the right edge (x + d/2) of the fluid connected to the column along
    /// the floor. Fluid particles within 2 d_i of the floor are taken in x order from the
    /// column; the front stops at the first gap wider than twice the larger spacing (drops
    /// thrown ahead do not count).
    pub fn front(solver: &Solver) -> f64 {
        let p = solver.particles();
        let mut floor: Vec<usize> = (0..p.len())
            .filter(|&i| p.is_fluid(i) && p.y()[i] < 2.0 * p.spacing()[i])
            .collect();
        floor.sort_by(|&a, &b| p.x()[a].total_cmp(&p.x()[b]));
        let mut front = floor
            .first()
            .map_or(f64::NAN, |&i| p.x()[i] + 0.5 * p.spacing()[i]);
        for w in floor.windows(2) {
            let (i, j) = (w[0], w[1]);
            if p.x()[j] - p.x()[i] > 2.0 * p.spacing()[i].max(p.spacing()[j]) {
                break;
            }
            front = p.x()[j] + 0.5 * p.spacing()[j];
        }
        front
    }

    /// Linear interpolation of a digitised series at T (None outside its range).
    pub fn interpolate(data: &[(f64, f64)], t: f64) -> Option<f64> {
        data.windows(2)
            .find(|w| w[0].0 <= t && t <= w[1].0)
            .map(|w| w[0].1 + (w[1].1 - w[0].1) * (t - w[0].0) / (w[1].0 - w[0].0))
    }

    /// The pressure at a probe point: the mean over fluid particles within 1.5 d of it (0 when
    /// none is there: the point is dry).
    pub fn probe_pressure(solver: &Solver, point: [f64; 2]) -> f64 {
        let p = solver.particles();
        let (mut sum, mut n) = (0.0, 0usize);
        for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
            let r = (p.x()[i] - point[0]).hypot(p.y()[i] - point[1]);
            if r < 1.5 * p.spacing()[i] {
                sum += solver.pressure()[i];
                n += 1;
            }
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fit recovers the first mode's period, amplitude and decay and the second mode's
    /// amplitude from a synthetic record built with the model's own terms plus a
    /// deterministic noise of 1e-4 m (the size of a particle record's scatter), where the
    /// down-crossing intervals of the same record spread by more than 0.3 % around the period.
    #[test]
    fn the_elevation_fit_recovers_a_synthetic_wave() {
        let omega = 2.0 * PI / (1.015 * wave::linear_period());
        let omega_2 = omega * wave::linear_frequency(2) / wave::linear_frequency(1);
        let mut state = 12345u64;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-4 * 3f64.sqrt()
        };
        let series: Vec<(f64, f64)> = (0..2400)
            .map(|k| {
                let t = k as f64 * 2e-3;
                let eta = -6e-3
                    + 0.02 * (-0.03 * t).exp() * (omega * t).cos()
                    + 4e-4 * (2.0 * omega * t + 0.3).cos()
                    + 6.5e-4 * (omega_2 * t + 2.0).cos();
                (t, eta + noise())
            })
            .collect();
        let fit = wave::fit_elevation(&series).unwrap();
        let period = 2.0 * PI / omega;
        // Measured deviations from the record's own terms: period 1.2e-6 relative, amplitude
        // 6.5e-6 m, decay 5.9e-5 /s, second mode 3.0e-6 m, harmonic 2.7e-6 m, residual 6.6e-7 m
        // from the noise's 1e-4 m; bounds about three times those.
        assert!((fit.period / period - 1.0).abs() < 4e-6, "{fit:?}");
        assert!((fit.amplitude - 0.02).abs() < 2e-5, "{fit:?}");
        assert!((fit.decay_rate - 0.03).abs() < 2e-4, "{fit:?}");
        assert!((fit.second_mode - 6.5e-4).abs() < 1e-5, "{fit:?}");
        assert!((fit.harmonic - 4e-4).abs() < 1e-5, "{fit:?}");
        assert!((fit.residual_rms - 1e-4).abs() < 2e-6, "{fit:?}");
        let (intervals, _) = wave::periods_and_amplitudes(&series);
        let spread = intervals
            .iter()
            .map(|p| (p / period - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(spread > 3e-3, "{intervals:?}");
        // Less than 1.5 periods, a record with a gap of more than an eighth of a period, or a
        // wave 20 % slower than linear theory: no fit.
        assert!(wave::fit_elevation(&series[..850]).is_none());
        assert!(wave::fit_elevation(&series[..950]).is_some());
        let gapped: Vec<(f64, f64)> = series
            .iter()
            .copied()
            .filter(|s| !(1.0..1.2).contains(&s.0))
            .collect();
        assert!(wave::fit_elevation(&gapped).is_none());
        let slow: Vec<(f64, f64)> = series
            .iter()
            .map(|&(t, _)| (t, 0.02 * (0.8 * omega * t).cos()))
            .collect();
        assert!(wave::fit_elevation(&slow).is_none());
    }
}
