//! The benchmark cases, one module each: particle layouts, initial states and exact solutions
//! or reference data. In 2-D the Taylor-Green vortex ([`taylor_green`]) and the wall-bounded
//! cases of docs/method.md ("Benchmarks 3 to 6": [`poiseuille`], [`tank`], [`wave`],
//! [`dam_break`]); in 3-D the extruded vortex ([`taylor_green_3d`]), the ABC flow ([`abc`]),
//! the still tank ([`still_tank_3d`]), the square duct ([`duct`]) and the SPHERIC dam break
//! with an obstacle ([`spheric_dam`]). The integration tests, `mrisph-bench` and the examples
//! build their runs from here; the C driver `c_examples/wall_cases.c` builds the 2-D
//! wall-bounded layouts through the C ABI.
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
use crate::space::{Space, D2};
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
/// where there is gravity, the first PPE warm start), in S's dimension.
#[derive(Debug, Clone)]
pub struct Case<S: Space = D2> {
    /// Fluid and wall particles.
    pub particles: ParticleSet<S>,
    /// Density, viscosity and body force of the case (other settings at their defaults).
    pub settings: SolverSettings,
    /// Initial pressure per particle.
    pub pressure: Vec<f64>,
    /// The finest spacing of the layout.
    pub d_fine: f64,
    /// The coarsest spacing of the layout.
    pub d_coarse: f64,
}

impl<S: Space> Case<S> {
    /// A solver on the case in `mode` with `threads` worker threads.
    pub fn solver(&self, mode: MrMode, threads: usize) -> Result<Solver<S>> {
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

pub mod abc;
pub mod dam_break;
pub mod duct;
pub mod poiseuille;
pub mod spheric_dam;
pub mod still_tank_3d;
pub mod tank;
pub mod taylor_green;
pub mod taylor_green_3d;
pub mod wave;

/// Sets a 3-D solver's velocity and pressure to an exact state given as functions of the
/// position (the pressure serves as the first PPE warm start).
fn set_exact_state(
    solver: &mut Solver<crate::space::D3>,
    velocity: impl Fn(f64, f64, f64) -> [f64; 3],
    pressure: impl Fn(f64, f64, f64) -> f64,
) -> Result<()> {
    let particles = solver.particles();
    let n = particles.len();
    let (x, y, z) = (particles.coord(0), particles.coord(1), particles.coord(2));
    let vel: Vec<f64> = (0..n).flat_map(|i| velocity(x[i], y[i], z[i])).collect();
    let p: Vec<f64> = (0..n).map(|i| pressure(x[i], y[i], z[i])).collect();
    solver.set_velocity(&vel)?;
    solver.set_pressure(&p)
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
