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

use super::{grid_pairs, InFlight, StepInput};
use crate::error::Result;
use crate::mr::SmoothingRule;
use crate::neighbours::CellGrid;
use crate::neighbours::PairVisitor;
use crate::operators::{fused_derivatives, FallbackReport, OperatorOrder};
use crate::parallel::update_vectors;
use crate::space::{laplacian_of, Space};
use crate::walls::ViscousPairs;

/// The prediction's buffers.
#[derive(Debug, Default)]
pub(crate) struct PredictWork {
    fused_rows: Vec<(OperatorOrder, f64)>,
    /// The Laplacians of the D velocity components of every particle, interleaved.
    lap_u: Vec<f64>,
    /// The D Laplacians and the divergence of every particle, interleaved (the fused fit).
    lap_div: Vec<f64>,
}

/// What the viscous fit used and how many of its particles fell back to a lower order.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ViscousReport {
    /// The rule of the grid the fit ran on (None without viscosity).
    pub rule: Option<SmoothingRule>,
    /// Fallbacks of the fit.
    pub fallbacks: FallbackReport,
}

/// The list-free viscous Laplacians of the F = D velocity components `u` into `out` (D values
/// per particle), on the pairs `pairs` visits (only the `active` particles: all when empty).
#[allow(clippy::too_many_arguments)]
fn velocity_laplacians<S: Space, const F: usize, V: PairVisitor<S>>(
    input: &StepInput<'_, S>,
    rule: SmoothingRule,
    pairs: &V,
    u: [&[f64]; F],
    out: &mut [f64],
    rows: &mut Vec<(OperatorOrder, f64)>,
    active: &[bool],
) -> FallbackReport {
    fused_derivatives(
        input.particles,
        input.smoothing,
        rule,
        &input.settings.operators,
        pairs,
        u,
        |d: [S::Coeffs; F]| -> [f64; F] { std::array::from_fn(|f| laplacian_of::<S>(&d[f])) },
        out,
        rows,
        active,
    )
}

/// [`velocity_laplacians`] with the D columns of `u` as an array of the dimension's size.
fn fit_velocity<S: Space, V: PairVisitor<S>>(
    input: &StepInput<'_, S>,
    rule: SmoothingRule,
    pairs: &V,
    u: &[Vec<f64>],
    work: &mut PredictWork,
    active: &[bool],
) -> FallbackReport {
    let (out, rows) = (&mut work.lap_u, &mut work.fused_rows);
    if S::D == 2 {
        velocity_laplacians(input, rule, pairs, [&u[0], &u[1]], out, rows, active)
    } else {
        velocity_laplacians(input, rule, pairs, [&u[0], &u[1], &u[2]], out, rows, active)
    }
}

/// The viscous fit that also gives the divergence of u^n (the carried divergence of
/// deviation 11) where both use the same rule and the same pairs (no walls): into
/// `work.lap_u` and `carried`.
fn fit_velocity_and_divergence<S: Space, V: PairVisitor<S>>(
    input: &StepInput<'_, S>,
    pairs: &V,
    u: &[Vec<f64>],
    work: &mut PredictWork,
    carried: &mut Vec<f64>,
) -> FallbackReport {
    let n = input.particles.len();
    let rule = input.rules.viscous;
    let (out, rows) = (&mut work.lap_div, &mut work.fused_rows);
    out.resize((S::D + 1) * n, 0.0);
    let (particles, smoothing, operators) =
        (input.particles, input.smoothing, &input.settings.operators);
    // The same call in both dimensions, with D fields and D + 1 outputs.
    macro_rules! fit {
        ($u:expr, $combine:expr) => {
            fused_derivatives(
                particles,
                smoothing,
                rule,
                operators,
                pairs,
                $u,
                $combine,
                out,
                rows,
                &[],
            )
        };
    }
    let report = if S::D == 2 {
        let combine = |d: [S::Coeffs; 2]| -> [f64; 3] {
            let div = d[0][0] + d[1][1];
            [laplacian_of::<S>(&d[0]), laplacian_of::<S>(&d[1]), div]
        };
        fit!([&u[0][..], &u[1][..]], combine)
    } else {
        let combine = |d: [S::Coeffs; 3]| -> [f64; 4] {
            let div = d[0][0] + d[1][1] + d[2][2];
            let lap = |f: usize| laplacian_of::<S>(&d[f]);
            [lap(0), lap(1), lap(2), div]
        };
        fit!([&u[0][..], &u[1][..], &u[2][..]], combine)
    };
    carried.resize(n, 0.0);
    for (i, values) in out.chunks_exact(S::D + 1).enumerate() {
        work.lap_u[S::D * i..S::D * (i + 1)].copy_from_slice(&values[..S::D]);
        carried[i] = values[S::D];
    }
    report
}

/// Computes u* and r* into `flight`; `u` holds u^n, one column per axis.
pub(crate) fn predict<S: Space>(
    input: &StepInput<'_, S>,
    u: &[Vec<f64>],
    work: &mut PredictWork,
    grid: &mut CellGrid<S>,
    flight: &mut InFlight<S>,
) -> Result<ViscousReport> {
    let particles = input.particles;
    let n = particles.len();
    let s = input.settings;
    let dt = input.dt;
    work.lap_u.resize(S::D * n, 0.0);
    let mut report = ViscousReport::default();
    if s.viscosity > 0.0 {
        let rule = input.rules.viscous;
        let pairs = grid_pairs(rule, grid, particles, input.smoothing)?;
        report.rule = pairs.grid.rule();
        flight.carried_fitted = input.removes_carried_divergence()
            && input.fluid.is_empty()
            && input.rules.source == rule;
        report.fallbacks = if flight.carried_fitted {
            fit_velocity_and_divergence(input, &pairs, u, work, &mut flight.carried)
        } else if input.fluid.is_empty() {
            fit_velocity(input, rule, &pairs, u, work, &[])
        } else {
            let viscous = ViscousPairs {
                pairs: &pairs,
                particles,
                walls: input.walls,
            };
            fit_velocity(input, rule, &viscous, u, work, input.fluid)
        };
    } else {
        flight.carried_fitted = false;
        work.lap_u.fill(0.0);
    }
    let (nu, g) = (s.viscosity, s.gravity_in::<S>());
    let u_star = flight.u_star.as_mut();
    for column in u_star.iter_mut() {
        column.resize(n, 0.0);
    }
    let lap = &work.lap_u;
    update_vectors::<S, (), _>(u_star, &mut [], |i, us, _| {
        if input.is_fluid(i) {
            for a in 0..S::D {
                us[a] = u[a][i] + dt * (nu * lap[S::D * i + a] + g[a]);
            }
        } else {
            let acc = input.wall_acceleration[i];
            for a in 0..S::D {
                us[a] = u[a][i] + dt * (g[a] - acc[a]);
            }
        }
        0
    });
    if flight.star.len() != n {
        flight.star = particles.clone();
    }
    let u_star = flight.u_star.as_ref();
    let x0 = particles.coords();
    let x = flight.star.coords_mut();
    // The positions of the PPE: r^n + theta dt u* (theta = 1: the predicted positions r*).
    let dt = input.ppe_position_fraction * dt;
    for a in 0..S::D {
        let (x, x0, us, u) = (&mut x[a], &x0[a], &u_star[a], &u[a]);
        if input.fluid.is_empty() {
            for i in 0..n {
                x[i] = x0[i] + dt * us[i];
            }
        } else {
            // Wall particles move with their prescribed velocity.
            for i in 0..n {
                let du = if input.fluid[i] { us[i] } else { u[i] };
                x[i] = x0[i] + dt * du;
            }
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
            gravity: [0.5, -9.81, 0.0],
            ..SolverSettings::default()
        };
        let smoothing = Smoothing::new(particles.spacing(), 1.3).unwrap();
        let dt = 1e-3;
        let rules = Rules::HYBRID;
        let input = StepInput::without_walls(&particles, &smoothing, &settings, rules, dt);
        let mut work = PredictWork::default();
        let mut flight = InFlight::default();
        let report = predict(
            &input,
            &[u.clone(), v.clone()],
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
            let [u_star, v_star] = &flight.u_star;
            assert!((u_star[i] - us).abs() < 1e-12, "u* at {i}");
            assert!((v_star[i] - vs).abs() < 1e-12, "v* at {i}");
            assert_eq!(flight.star.x()[i], x[i] + dt * u_star[i]);
            assert_eq!(flight.star.y()[i], y[i] + dt * v_star[i]);
        }
    }
}
