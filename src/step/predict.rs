//! Prediction (docs/method.md, "One time step", step 1): u* = u^n + dt (nu lap u^n + g) and
//! the positions of the PPE r* = r^n + theta dt u* (theta = 1 in the study; deviation 11).
//!
//! Reads the particles at r^n and the velocity u^n; writes u*, v* and the positions r* of the
//! in-flight state. The viscous Laplacians are used once per step, so they are fitted list-free
//! on a cell grid at r^n (no stencil is stored), on the viscous rule of the MR mode; next to a
//! wall the fit takes the wall's surface points with the wall's velocity (no-slip,
//! `crate::walls::ViscousPairs`). Wall particles move with their prescribed velocity u_w; their
//! u* is u_w + dt (g - a_w), the velocity the fluid's u* continues into the wall when the fluid
//! does not penetrate it, so that the PPE source sees no jump the wall pressure's Neumann
//! condition already accounts for (docs/method.md, "Walls and free surfaces").

use rayon::prelude::*;

use super::{grid_pairs, InFlight, StepInput};
use crate::error::Result;
use crate::mr::SmoothingRule;
use crate::neighbours::CellGrid;
use crate::operators::{fused_derivatives, FallbackReport, OperatorOrder};
use crate::walls::ViscousPairs;

/// The prediction's buffers.
#[derive(Debug, Default)]
pub(crate) struct PredictWork {
    fused_rows: Vec<(OperatorOrder, f64)>,
    /// (lap u, lap v) of every particle, interleaved.
    lap_uv: Vec<f64>,
}

/// What the viscous fit used and how many of its particles fell back to a lower order.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ViscousReport {
    /// The rule of the grid the fit ran on (None without viscosity).
    pub rule: Option<SmoothingRule>,
    /// Fallbacks of the fit.
    pub fallbacks: FallbackReport,
}

/// Computes u* and r* into `flight`.
pub(crate) fn predict(
    input: &StepInput<'_>,
    [u, v]: [&[f64]; 2],
    work: &mut PredictWork,
    grid: &mut CellGrid,
    flight: &mut InFlight,
) -> Result<ViscousReport> {
    let particles = input.particles;
    let n = particles.len();
    let s = input.settings;
    let dt = input.dt;
    work.lap_uv.resize(2 * n, 0.0);
    let mut report = ViscousReport::default();
    if s.viscosity > 0.0 {
        let rule = input.rules.viscous;
        let pairs = grid_pairs(rule, grid, particles, input.smoothing)?;
        report.rule = pairs.grid.rule();
        let laplacians =
            |d: [crate::operators::Coefficients; 2]| [d[0][2] + d[0][4], d[1][2] + d[1][4]];
        report.fallbacks = if input.fluid.is_empty() {
            fused_derivatives(
                particles,
                input.smoothing,
                rule,
                &s.operators,
                &pairs,
                [u, v],
                laplacians,
                &mut work.lap_uv,
                &mut work.fused_rows,
                &[],
            )
        } else {
            let viscous = ViscousPairs {
                pairs: &pairs,
                particles,
                walls: input.walls,
            };
            fused_derivatives(
                particles,
                input.smoothing,
                rule,
                &s.operators,
                &viscous,
                [u, v],
                laplacians,
                &mut work.lap_uv,
                &mut work.fused_rows,
                input.fluid,
            )
        };
    } else {
        work.lap_uv.fill(0.0);
    }
    let (nu, [gx, gy]) = (s.viscosity, s.gravity);
    flight.u_star.resize(n, 0.0);
    flight.v_star.resize(n, 0.0);
    let lap = &work.lap_uv;
    flight
        .u_star
        .par_iter_mut()
        .zip(flight.v_star.par_iter_mut())
        .enumerate()
        .for_each(|(i, (us, vs))| {
            if input.is_fluid(i) {
                *us = u[i] + dt * (nu * lap[2 * i] + gx);
                *vs = v[i] + dt * (nu * lap[2 * i + 1] + gy);
            } else {
                let a = input.wall_acceleration[i];
                *us = u[i] + dt * (gx - a[0]);
                *vs = v[i] + dt * (gy - a[1]);
            }
        });
    if flight.star.len() != n {
        flight.star = particles.clone();
    }
    let (x, y) = flight.star.positions_mut();
    let (x0, y0) = (particles.x(), particles.y());
    // The positions of the PPE: r^n + theta dt u* (theta = 1: the predicted positions r*).
    let dt = input.ppe_position_fraction * dt;
    if input.fluid.is_empty() {
        for i in 0..n {
            x[i] = x0[i] + dt * flight.u_star[i];
            y[i] = y0[i] + dt * flight.v_star[i];
        }
    } else {
        // Wall particles move with their prescribed velocity.
        for i in 0..n {
            let (du, dv) = if input.fluid[i] {
                (flight.u_star[i], flight.v_star[i])
            } else {
                (u[i], v[i])
            };
            x[i] = x0[i] + dt * du;
            y[i] = y0[i] + dt * dv;
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mr::Smoothing;
    use crate::particles::ParticleSet;
    use crate::step::{Rules, SolverSettings};

    /// The Taylor fit is exact for quadratics, on a lattice's edges too: with u = x^2 + y^2
    /// (lap u = 4) and v = 2xy (lap v = 0), u* = u + dt (4 nu + g_x) and v* = v + dt g_y at
    /// every particle, and r* = r + dt u*.
    #[test]
    fn predicted_velocity_and_positions_are_exact_for_quadratics() {
        let d = 0.05;
        let (mut pos, mut spacing) = (Vec::new(), Vec::new());
        for j in 0..16 {
            for i in 0..16 {
                pos.extend([(i as f64 + 0.5) * d, (j as f64 + 0.5) * d]);
                spacing.push(d);
            }
        }
        let mut particles = ParticleSet::new();
        particles.add(&pos, &spacing).unwrap();
        let n = particles.len();
        let (x, y) = (particles.x().to_vec(), particles.y().to_vec());
        let u: Vec<f64> = (0..n).map(|i| x[i] * x[i] + y[i] * y[i]).collect();
        let v: Vec<f64> = (0..n).map(|i| 2.0 * x[i] * y[i]).collect();
        let settings = SolverSettings {
            viscosity: 0.01,
            gravity: [0.5, -9.81],
            ..SolverSettings::default()
        };
        let smoothing = Smoothing::new(particles.spacing(), 1.3).unwrap();
        let dt = 1e-3;
        let rules = Rules {
            derivative: SmoothingRule::PairMean,
            viscous: SmoothingRule::PairMean,
            source: SmoothingRule::Large,
            shifting: SmoothingRule::Large,
        };
        let input = StepInput::without_walls(&particles, &smoothing, &settings, rules, dt);
        let mut work = PredictWork::default();
        let mut flight = InFlight::default();
        let report = predict(
            &input,
            [&u, &v],
            &mut work,
            &mut CellGrid::new(),
            &mut flight,
        )
        .unwrap();
        assert_eq!(report.rule, Some(SmoothingRule::PairMean));
        assert_eq!(report.fallbacks.total(), 0);
        for i in 0..n {
            let us = u[i] + dt * (0.01 * 4.0 + 0.5);
            let vs = v[i] + dt * -9.81;
            assert!((flight.u_star[i] - us).abs() < 1e-12, "u* at {i}");
            assert!((flight.v_star[i] - vs).abs() < 1e-12, "v* at {i}");
            assert_eq!(flight.star.x()[i], x[i] + dt * flight.u_star[i]);
            assert_eq!(flight.star.y()[i], y[i] + dt * flight.v_star[i]);
        }
    }
}
