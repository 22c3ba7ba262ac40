//! The Taylor-Green vortex (docs/method.md, "Benchmark 2"): exact solution, initial state and figures of merit.
//!
//! Periodic \[0,1\]^2, b = -8 pi^2 nu:
//! u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y),
//! p = -(rho0 U^2 / 4) e^{2bt} (cos(4 pi x) + cos(4 pi y)).

use std::f64::consts::PI;

use crate::error::Result;
use crate::particles::{ParticleSet, PeriodicBox};
use crate::space::Space;
use crate::step::Solver;

/// Parameters of the vortex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaylorGreen {
    /// Velocity scale U (m/s).
    pub speed: f64,
    /// Kinematic viscosity nu (m^2/s).
    pub viscosity: f64,
    /// Density rho0 (kg/m^3).
    pub density: f64,
}

impl TaylorGreen {
    /// The Re = 1e6 case of docs/method.md, "Benchmark 2" (U = 1, L = 1, nu = 1e-6, rho0 = 1000).
    pub const RE_1E6: TaylorGreen = TaylorGreen {
        speed: 1.0,
        viscosity: 1e-6,
        density: 1000.0,
    };

    /// The decay rate b = -8 pi^2 nu.
    pub fn decay_rate(&self) -> f64 {
        -8.0 * PI * PI * self.viscosity
    }

    /// Exact velocity at (x, y, t).
    pub fn velocity(&self, x: f64, y: f64, t: f64) -> [f64; 2] {
        let e = self.speed * (self.decay_rate() * t).exp();
        let (sx, cx) = (2.0 * PI * x).sin_cos();
        let (sy, cy) = (2.0 * PI * y).sin_cos();
        [-e * cx * sy, e * sx * cy]
    }

    /// Exact pressure at (x, y, t) (zero mean over the box).
    pub fn pressure(&self, x: f64, y: f64, t: f64) -> f64 {
        -0.25
            * self.density
            * self.speed
            * self.speed
            * (2.0 * self.decay_rate() * t).exp()
            * ((4.0 * PI * x).cos() + (4.0 * PI * y).cos())
    }

    /// A solver on `particles` (made periodic on the unit square) holding the exact state at
    /// t = 0: velocity, and the exact pressure as the first PPE warm start.
    pub fn solver(&self, particles: &ParticleSet) -> Result<Solver> {
        let mut particles = particles.clone();
        particles.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0])?));
        let mut solver = Solver::new(&particles)?;
        let mut settings = *solver.settings();
        settings.density = self.density;
        settings.viscosity = self.viscosity;
        solver.set_settings(settings)?;
        let (x, y) = (particles.x(), particles.y());
        let vel: Vec<f64> = (0..particles.len())
            .flat_map(|i| self.velocity(x[i], y[i], 0.0))
            .collect();
        solver.set_velocity(&vel)?;
        let p: Vec<f64> = (0..particles.len())
            .map(|i| self.pressure(x[i], y[i], 0.0))
            .collect();
        solver.set_pressure(&p)?;
        Ok(solver)
    }

    /// The figures of merit of a solver's state against the exact solution at its time (in
    /// 3-D, of the in-plane velocity of a vortex extruded along z).
    pub fn figures<S: Space>(&self, solver: &Solver<S>, band_half_width: f64) -> FiguresOfMerit {
        let p = solver.particles();
        let (u, v) = (&solver.velocity()[0], &solver.velocity()[1]);
        figures_of_merit(
            self,
            p,
            u,
            v,
            solver.pressure(),
            solver.time(),
            band_half_width,
        )
    }
}

/// Volume-weighted error measures of a Taylor-Green state (docs/method.md, "Benchmark 2").
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct FiguresOfMerit {
    /// Kinetic energy over its exact value at the same positions.
    pub energy_ratio: f64,
    /// Relative L2 error of the velocity.
    pub velocity_error: f64,
    /// Relative L2 error of the pressure, both with their volume-weighted means removed.
    pub pressure_error: f64,
    /// Largest |p - p_exact| in the interface bands over the largest |p_exact|.
    pub band_pressure_error: f64,
}

/// Computes the figures of merit from raw fields (positions wrapped into the unit box; in 3-D
/// the particles' volumes d^3 weigh the same in-plane fields).
pub fn figures_of_merit<S: Space>(
    tg: &TaylorGreen,
    particles: &ParticleSet<S>,
    u: &[f64],
    v: &[f64],
    pressure: &[f64],
    t: f64,
    band_half_width: f64,
) -> FiguresOfMerit {
    let n = particles.len();
    let (xs, ys, d) = (particles.coord(0), particles.coord(1), particles.spacing());
    let wrap = |c: f64| c.rem_euclid(1.0);
    let (mut ek, mut ek_exact, mut du2, mut pe_sum, mut p_sum, mut vol) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut exact_p = Vec::with_capacity(n);
    for i in 0..n {
        let (x, y) = (wrap(xs[i]), wrap(ys[i]));
        let vi = S::volume(d[i]);
        let [ue, ve] = tg.velocity(x, y, t);
        ek += 0.5 * vi * (u[i] * u[i] + v[i] * v[i]);
        ek_exact += 0.5 * vi * (ue * ue + ve * ve);
        du2 += vi * ((u[i] - ue).powi(2) + (v[i] - ve).powi(2));
        let pe = tg.pressure(x, y, t);
        exact_p.push(pe);
        pe_sum += vi * pe;
        p_sum += vi * pressure[i];
        vol += vi;
    }
    let (pe_mean, p_mean) = (pe_sum / vol, p_sum / vol);
    let (mut e2, mut x2, mut band_max, mut exact_max) = (0.0, 0.0, 0.0f64, 0.0f64);
    for i in 0..n {
        let vi = S::volume(d[i]);
        let pe = exact_p[i] - pe_mean;
        let e = (pressure[i] - p_mean) - pe;
        e2 += vi * e * e;
        x2 += vi * pe * pe;
        exact_max = exact_max.max(pe.abs());
        let y = wrap(ys[i]);
        if (y - 0.25).abs() < band_half_width || (y - 0.75).abs() < band_half_width {
            band_max = band_max.max(e.abs());
        }
    }
    FiguresOfMerit {
        energy_ratio: ek / ek_exact,
        velocity_error: (du2 / (2.0 * ek_exact)).sqrt(),
        pressure_error: (e2 / x2).sqrt(),
        band_pressure_error: band_max / exact_max,
    }
}
