//! Projection (docs/method.md, "One time step", steps 2 to 4): the derivative stencils at r*,
//! the PPE source, the matrix, the solve, the pressure gradient, the velocity correction, the
//! scale-selective velocity filter and the position update.
//!
//! Reads r* and u* of the in-flight state (and p^n as the warm start); writes the free-surface
//! flags at r*, p^{n+1}, u^{n+1} and the positions r^{n+1} = r^n + dt u^{n+1} of the fluid
//! particles (wall particles keep their prescribed velocity and move on with it). The derivative stencils it builds
//! at r* (rows for the fluid particles, every particle a neighbour) stay available to the
//! shifting phase ([`ProjectWork::derivative`]). With walls the PPE has a row per wall particle
//! (the pressure extrapolation) and, with a free surface, p = 0 rows (`crate::ppe::Boundaries`).

use rayon::prelude::*;

use super::{kinetic_energy, InFlight, SourceForm, StepInput};
use crate::error::Result;
use crate::free_surface::{flag_surface, position_divergence};
use crate::mr::SmoothingRule;
use crate::neighbours::{grid_pairs, marked_grid_pairs, CellGrid, OnlyPairs, PairVisitor};
use crate::operators::{fused_derivatives, FallbackReport, OperatorOrder, Stencils};
use crate::particles::ParticleSet;
use crate::ppe::{Boundaries, PpeMatrix, PpeReport, PpeSolverKind, PpeWork};
use crate::space::Space;
use crate::walls::{extend_slip, stop_approach, WallRows};

/// The projection's buffers.
#[derive(Debug, Default)]
pub(crate) struct ProjectWork<S: Space> {
    /// High-order stencils of the derivative rule at r* (PPE Laplacian, pressure gradient).
    derivative: Stencils<S>,
    /// Zeroth-order source stencils (the kernel-gradient source option only).
    source: Stencils<S>,
    fused_rows: Vec<(OperatorOrder, f64)>,
    divergence: Vec<f64>,
    rhs: Vec<f64>,
    volumes: Vec<f64>,
    ppe: PpeMatrix,
    ppe_work: PpeWork,
    /// The pressure gradient, then the velocity filter's Laplacians (D per particle).
    grad_p: Vec<f64>,
    /// The velocity filter's filtered velocity (D per particle).
    filtered: Vec<f64>,
    position_divergence: Vec<f64>,
    /// The free-surface detection's first-pass flags.
    surface_candidates: Vec<bool>,
    wall_rows: WallRows,
    /// The fluid particles near a free surface, on first-order derivative stencils.
    near_surface: Vec<bool>,
    wall_mask: Vec<bool>,
    dirichlet: Vec<bool>,
}

impl<S: Space> ProjectWork<S> {
    /// Makes the next PPE solve build a new multigrid hierarchy.
    pub(crate) fn invalidate_multigrid(&mut self) {
        self.ppe_work.invalidate_multigrid();
    }

    /// Keeps what the step's PPE solve did to the multigrid hierarchy (the step commits).
    pub(crate) fn commit_multigrid(&mut self) {
        self.ppe_work.commit();
    }

    /// Forgets what the step's PPE solve did to the multigrid hierarchy (the step failed).
    pub(crate) fn discard_multigrid(&mut self) {
        self.ppe_work.discard();
    }

    /// The derivative stencils built at r* by the last [`build`].
    pub(crate) fn derivative(&self) -> &Stencils<S> {
        &self.derivative
    }
}

/// What [`build`] used and how many particles fell back.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Built {
    /// Fallbacks of the derivative stencils.
    pub derivative: FallbackReport,
    /// Fallbacks of the source's own fit (none when it shares the derivative stencils).
    pub source: FallbackReport,
    /// The rule of the derivative stencils.
    pub derivative_rule: Option<SmoothingRule>,
    /// The rule of the structure the source was computed on.
    pub source_rule: Option<SmoothingRule>,
}

/// The walls' pressure extrapolation at r* and which wall particles are wet: when the fluid
/// has a free surface (flagged particles at r*), a wall particle with no fluid particle in its
/// extrapolation support higher than `dry_wall_height` d_w below it lies above the fluid, in
/// the air; it is dry (p = 0), and the fluid's operators leave it out (docs/method.md, "Walls
/// and free surfaces"). Then, with slip walls, the walls' entries of u* take the fluid's
/// tangential velocity.
fn wet_walls<S: Space>(
    input: &StepInput<'_, S>,
    flight: &mut InFlight<S>,
    work: &mut ProjectWork<S>,
    grid: &mut CellGrid<S>,
) -> Result<()> {
    let s = input.settings;
    let star = &flight.star;
    let rule = input.rules.derivative;
    let pairs = grid_pairs(rule, grid, star, input.smoothing)?;
    work.wall_rows.build(
        star,
        input.smoothing,
        rule,
        &pairs,
        s.density,
        s.gravity_in::<S>(),
        input.wall_acceleration,
    );
    let gravity = s.gravity_in::<S>();
    let g = S::length(&gravity);
    // Walls can be dry only where the fluid has a free surface (a closed channel is all wet).
    let dryness = g > 0.0 && flight.surface.iter().any(|&f| f);
    let up = if g > 0.0 {
        S::vector(|a| -gravity[a] / g)
    } else {
        S::Vector::default()
    };
    let rows = &work.wall_rows;
    flight.usable.clear();
    flight.usable.extend((0..star.len()).map(|i| {
        if input.fluid[i] || !dryness {
            return true;
        }
        // Wet: some fluid particle in the wall particle's extrapolation support lies at most
        // dry_wall_height d_w below it (against gravity).
        let (cols, _) = rows.row(i);
        let x = star.coords();
        let reach = -s.dry_wall_height * star.spacing()[i];
        cols.iter().any(|&f| {
            let f = f as usize;
            S::dot(&S::vector(|a| x[a][f] - x[a][i]), &up) >= reach
        })
    }));
    flight.dry.clear();
    flight.dry.extend(flight.usable.iter().map(|u| !u));
    if s.slip_walls {
        extend_slip(&work.wall_rows, input.walls, flight.u_star.as_mut());
    }
    Ok(())
}

/// Flags the fluid particles whose derivative stencils are capped at first order: those within
/// `surface_first_order_radius` h_i of a flagged free-surface particle (the flagged ones
/// included), where the kernel support is cut by the surface and a quadratic fit's Laplacian
/// takes weights of both signs (docs/method.md, deviations). Empty when nothing is capped.
fn near_surface<S: Space>(
    input: &StepInput<'_, S>,
    flight: &InFlight<S>,
    work: &mut ProjectWork<S>,
    grid: &mut CellGrid<S>,
) -> Result<()> {
    work.near_surface.clear();
    let radius = input.settings.surface_first_order_radius;
    if radius <= 0.0 || !flight.surface.iter().any(|&f| f) {
        return Ok(());
    }
    let star = &flight.star;
    let (surface, h) = (&flight.surface, input.smoothing.h());
    // Only the flagged neighbours count: their pairs alone are tested.
    let rule = SmoothingRule::Large;
    let pairs = marked_grid_pairs(rule, grid, star, input.smoothing, surface)?;
    work.near_surface.resize(star.len(), false);
    work.near_surface
        .par_iter_mut()
        .enumerate()
        .for_each(|(i, near)| {
            *near = input.is_fluid(i) && {
                let mut found = surface[i];
                pairs.visit(i, |nb| found |= nb.r < radius * h[i]);
                found
            };
        });
    Ok(())
}

/// Builds the derivative stencils at r* and the PPE right-hand side
/// lap p = (rho0 / (theta dt)) div u* (theta = 1: Drho/Dt = -rho0 div u*), less
/// (rho0 / dt) (1/theta - 1) div u^n at r^n below theta = 1 with the carried divergence removed
/// (`u` holds u^n), after the walls' extrapolation and the free-surface flags.
pub(crate) fn build<S: Space>(
    input: &StepInput<'_, S>,
    u: &[Vec<f64>],
    flight: &mut InFlight<S>,
    work: &mut ProjectWork<S>,
    grid: &mut CellGrid<S>,
) -> Result<Built> {
    let s = input.settings;
    let rules = input.rules;
    let n = flight.star.len();
    flight.usable.clear();
    flight.dry.clear();
    flight.surface.clear();
    if input.free_surface {
        let star = &flight.star;
        let pairs = grid_pairs(SmoothingRule::Large, grid, star, input.smoothing)?;
        // Every wall particle, dry or wet, closes the fluid's support for the detection: a
        // wall is never open space.
        work.position_divergence.resize(n, 0.0);
        position_divergence(star, input.smoothing, &pairs, &mut work.position_divergence);
        flag_surface(
            star,
            input.smoothing,
            &pairs,
            &work.position_divergence,
            s.free_surface_threshold,
            &mut work.surface_candidates,
            &mut flight.surface,
        );
    }
    if !input.fluid.is_empty() {
        wet_walls(input, flight, work, grid)?;
    }
    let star = &flight.star;
    let usable = &flight.usable;
    near_surface(input, flight, work, grid)?;
    work.derivative.build_for(
        star,
        input.smoothing,
        rules.derivative,
        OperatorOrder::Second,
        &s.operators,
        input.fluid,
        usable,
        (&work.near_surface, s.surface_negativity),
        s.shifting.velocity_correction_order >= 2,
    )?;
    let mut built = Built {
        derivative: work.derivative.fallbacks(),
        derivative_rule: work.derivative.rule(),
        ..Built::default()
    };
    work.divergence.resize(n, 0.0);
    // Where every smoothing length is the same the two rules' pairs and kernels are the same,
    // bit for bit: the derivative stencils' divergence is the source fit's (the same
    // least-squares fit, applied as stencil rows), unless some fluid particle is flagged near
    // a free surface, where the stencils' rows may be capped at first order and the source
    // keeps its own second-order fit. The source's rule is reported as set (the two coincide).
    let same_pairs = rules.source == rules.derivative
        || (input.smoothing.is_uniform() && !work.near_surface.iter().any(|&f| f));
    if same_pairs && s.source_form == SourceForm::HighOrder {
        let u: Vec<&[f64]> = flight.u_star.as_ref().iter().map(|c| &c[..]).collect();
        work.derivative.divergence(&u, &mut work.divergence);
        built.source_rule = Some(rules.source);
    } else if s.source_form == SourceForm::HighOrder {
        // The source's divergence is used once: fitted list-free on a grid at r*.
        let u = flight.u_star.as_ref();
        let (out, rows) = (&mut work.divergence, &mut work.fused_rows);
        built.source = source_divergence(input, star, u, usable, out, rows, grid)?;
        built.source_rule = grid.rule();
    } else {
        work.source.build_for(
            star,
            input.smoothing,
            rules.source,
            OperatorOrder::Zeroth,
            &s.operators,
            input.fluid,
            usable,
            (&[], 0.0),
            false,
        )?;
        let u: Vec<&[f64]> = flight.u_star.as_ref().iter().map(|c| &c[..]).collect();
        work.source.divergence(&u, &mut work.divergence);
        built.source_rule = work.source.rule();
    }
    // At r^n + theta dt u* the carried field's divergence has grown over theta dt only: the
    // pressure that makes u^{n+1} divergence-free at the end of the step is 1/theta times the
    // one that would make it so here (docs/method.md, deviations).
    let theta = input.ppe_position_fraction;
    let scale = s.density / (theta * input.dt);
    work.rhs.clear();
    work.rhs.extend(work.divergence.iter().map(|d| scale * d));
    if input.removes_carried_divergence() {
        // The divergence u^n already had at r^n is not the step's growth: 1/theta times it
        // would be removed 1/theta times over (a carried divergence multiplied by
        // 1 - 1/theta per step); the part above one removal is taken back.
        if !flight.carried_fitted {
            let (particles, out) = (input.particles, &mut flight.carried);
            let rows = &mut work.fused_rows;
            let report = source_divergence(input, particles, u, usable, out, rows, grid)?;
            if report.total() > built.source.total() {
                built.source = report;
            }
        }
        let back = s.density * (1.0 / theta - 1.0) / input.dt;
        for (i, (rhs, d)) in work.rhs.iter_mut().zip(&flight.carried).enumerate() {
            if input.is_fluid(i) {
                *rhs -= back * d;
            }
        }
    }
    Ok(built)
}

/// Assembles the PPE matrix from the derivative stencils' Laplacian rows, with the wall and
/// free-surface rows where there are any.
pub(crate) fn assemble<S: Space>(
    input: &StepInput<'_, S>,
    flight: &InFlight<S>,
    work: &mut ProjectWork<S>,
) {
    work.volumes.clear();
    work.volumes
        .extend(flight.star.spacing().iter().map(|&d| S::volume(d)));
    if input.fluid.is_empty() && flight.surface.is_empty() {
        work.ppe.assemble(&work.derivative, &work.volumes);
        return;
    }
    // Wet walls are extrapolation rows; dry walls (in the air) have p = 0 like the free surface.
    work.wall_mask.clear();
    work.dirichlet.clear();
    for i in 0..flight.star.len() {
        let wall = !input.is_fluid(i);
        let dry = flight.dry.get(i).copied().unwrap_or(false);
        let surface = flight.surface.get(i).copied().unwrap_or(false);
        work.wall_mask.push(wall && !dry);
        work.dirichlet.push(surface || dry);
    }
    let boundaries = Boundaries {
        dirichlet: &work.dirichlet,
        wall: &work.wall_mask,
        wall_rows: (!input.fluid.is_empty()).then_some(&work.wall_rows),
    };
    work.ppe
        .assemble_with(&work.derivative, &work.volumes, &boundaries, &mut work.rhs);
}

/// Solves the PPE for `flight.pressure`, which holds the warm start on entry; where that is
/// an extrapolation, `last` is the last pressure, taken instead when it leaves the smaller
/// starting residual.
pub(crate) fn solve<S: Space>(
    input: &StepInput<'_, S>,
    flight: &mut InFlight<S>,
    work: &mut ProjectWork<S>,
    last: Option<&[f64]>,
) -> PpeReport {
    let s = input.settings;
    // A direct solve does not start anywhere: no guess to choose.
    let starting = last
        .filter(|_| s.ppe_solver != PpeSolverKind::SparseLu)
        .map(|last| {
            let (b, p) = (&work.rhs, &mut flight.pressure);
            work.ppe
                .choose_initial_guess(b, p, last, &mut work.ppe_work)
        });
    let limits = (s.ppe_tolerance, s.ppe_max_iterations, s.ppe_multigrid_reuse);
    work.ppe.solve_from(
        s.ppe_solver,
        &work.rhs,
        &mut flight.pressure,
        starting,
        limits,
        &mut work.ppe_work,
    )
}

/// What [`correct`] reports.
pub(crate) struct Corrected {
    /// The smoothing rule of the pressure gradient's stencils.
    pub rule: Option<SmoothingRule>,
    /// The fluid's kinetic energy after the pressure gradient, before the velocity filter.
    pub energy_before_filter: f64,
}

/// The correction u^{n+1} = u* - dt/rho0 grad p^{n+1} (with the velocity filter of the mode,
/// `StepInput::filter_epsilon`) and r^{n+1} = r^n + dt u^{n+1} of the fluid particles; wall particles
/// keep their prescribed velocity `[u, v]` and end at r^n + dt u_w.
pub(crate) fn correct<S: Space>(
    input: &StepInput<'_, S>,
    u: &[Vec<f64>],
    flight: &mut InFlight<S>,
    work: &mut ProjectWork<S>,
    grid: &mut CellGrid<S>,
) -> Result<Corrected> {
    let s = input.settings;
    let n = flight.star.len();
    let dt = input.dt;
    work.grad_p.resize(S::D * n, 0.0);
    work.derivative.gradient(&flight.pressure, &mut work.grad_p);
    let c = dt / s.density;
    if s.clamp_negative_pressure && flight.surface.iter().any(|&f| f) {
        // The pressure level is set by p = 0 on the surface: the fluid sustains no tension
        // below the ambient pressure (docs/method.md, deviations).
        for (i, p) in flight.pressure.iter_mut().enumerate() {
            if input.is_fluid(i) {
                *p = p.max(0.0);
            }
        }
        if !input.fluid.is_empty() {
            // The walls' pressures follow the clamped fluid through their extrapolation rows
            // (dry walls stay at 0), so that no wall sucks the fluid in.
            let rows = &work.wall_rows;
            for i in (0..n).filter(|&i| !input.is_fluid(i)) {
                let (cols, weights) = rows.row(i);
                flight.pressure[i] = if flight.dry[i] || cols.is_empty() {
                    0.0
                } else {
                    cols.iter()
                        .zip(weights)
                        .map(|(&f, a)| a * flight.pressure[f as usize])
                        .sum::<f64>()
                        + rows.beta[i]
                };
            }
        }
        work.derivative.gradient(&flight.pressure, &mut work.grad_p);
    }
    let (u_new, u_star) = (flight.u_new.as_mut(), flight.u_star.as_ref());
    for a in 0..S::D {
        let (u_new, u_star, u) = (&mut u_new[a], &u_star[a], &u[a]);
        u_new.resize(n, 0.0);
        for i in 0..n {
            u_new[i] = if input.is_fluid(i) {
                u_star[i] - c * work.grad_p[S::D * i + a]
            } else {
                u[i]
            };
        }
    }
    if !input.fluid.is_empty() {
        if s.wall_gap > 0.0 {
            // Only the surface-layer wall particles among the neighbours act: the others'
            // candidates are not tested (the same pairs in the same order).
            let surface = input.walls.surface_flags();
            let rule = input.rules.derivative;
            let pairs = marked_grid_pairs(rule, grid, &flight.star, input.smoothing, surface)?;
            stop_approach(
                &flight.star,
                input.particles.coords(),
                input.walls,
                &pairs,
                s.wall_gap,
                dt,
                u,
                flight.u_new.as_mut(),
            );
        }
        // The walls' entries serve the filter and the shifting correction; the step restores
        // the prescribed velocities before it commits.
        if s.slip_walls {
            extend_slip(&work.wall_rows, input.walls, flight.u_new.as_mut());
        }
    }
    let energy_before_filter = kinetic_energy(input, flight.u_new.as_ref());
    if input.filter_epsilon > 0.0 {
        // The pressure gradient's buffer is free again: it takes the Laplacians.
        velocity_filter(
            &work.derivative,
            work.ppe.diagonal(),
            input.filter_epsilon,
            flight.u_new.as_mut(),
            [&mut work.grad_p, &mut work.filtered],
            input.fluid,
        );
    }
    let x = flight.star.coords_mut();
    let (u_new, u_star) = (flight.u_new.as_ref(), flight.u_star.as_ref());
    let theta = input.ppe_position_fraction;
    for a in 0..S::D {
        let (x, u_new, u_star, u) = (&mut x[a], &u_new[a], &u_star[a], &u[a]);
        if theta == 1.0 {
            // r^{n+1} = r* + dt (u^{n+1} - u*) = r^n + dt u^{n+1}, summed in this order so that
            // runs at theta = 1 (the default) keep their bits; the other branch gives the same
            // up to rounding.
            for i in (0..n).filter(|&i| input.is_fluid(i)) {
                x[i] += dt * (u_new[i] - u_star[i]);
            }
        } else {
            // From r^n + theta dt u*: fluid to r^n + dt u^{n+1}, walls to r^n + dt u_w (as
            // with theta = 1), both straight from r^n.
            let x0 = input.particles.coord(a);
            for i in 0..n {
                let du = if input.is_fluid(i) { u_new[i] } else { u[i] };
                x[i] = x0[i] + dt * du;
            }
        }
    }
    Ok(Corrected {
        rule: work.derivative.rule(),
        energy_before_filter,
    })
}

/// The list-free high-order divergence of the velocity `u` at the positions of `particles`
/// on the source rule into `out`, with the `usable` particles (all when empty) as neighbours
/// (the PPE source's divergence of u* at r*, the carried divergence of u^n at r^n).
fn source_divergence<S: Space>(
    input: &StepInput<'_, S>,
    particles: &ParticleSet<S>,
    u: &[Vec<f64>],
    usable: &[bool],
    out: &mut Vec<f64>,
    rows: &mut Vec<(OperatorOrder, f64)>,
    grid: &mut CellGrid<S>,
) -> Result<FallbackReport> {
    let pairs = grid_pairs(input.rules.source, grid, particles, input.smoothing)?;
    let pairs = OnlyPairs {
        pairs: &pairs,
        keep: usable,
    };
    out.resize(particles.len(), 0.0);
    Ok(if S::D == 2 {
        fit_divergence(input, particles, &pairs, [&u[0], &u[1]], out, rows)
    } else {
        fit_divergence(input, particles, &pairs, [&u[0], &u[1], &u[2]], out, rows)
    })
}

/// The list-free high-order divergence of the F = D velocity columns `u` into `out`.
fn fit_divergence<S: Space, const F: usize, V: PairVisitor<S>>(
    input: &StepInput<'_, S>,
    star: &crate::particles::ParticleSet<S>,
    pairs: &V,
    u: [&[f64]; F],
    out: &mut [f64],
    rows: &mut Vec<(OperatorOrder, f64)>,
) -> FallbackReport {
    fused_derivatives(
        star,
        input.smoothing,
        input.rules.source,
        &input.settings.operators,
        pairs,
        u,
        |d: [S::Coeffs; F]| {
            let mut div = d[0][0];
            for (a, row) in d.iter().enumerate().skip(1) {
                div += row[a];
            }
            [div]
        },
        out,
        rows,
        input.fluid,
    )
}

/// The scale-selective velocity filter u <- u - eps L(L u) / A_ii^2 (docs/method.md,
/// deviations) of each velocity column, with L the stencils' Laplacian and A_ii its diagonal
/// (the PPE matrix's). A mode with L u = lambda u loses the fraction eps (lambda / A_ii)^2:
/// about eps for particle-scale modes, eps (k h)^4 times less for smooth ones. Each filtered
/// value is clipped to the velocity's range over the particle's stencil (a damping filter makes
/// no new extremum; where the clip acts the loss is not that fraction). Only the particles
/// `active` flags are filtered (every particle when it is empty).
///
/// Two passes over the stencils for all columns at once (they bound the cost: the 3-D stencils
/// are tens of megabytes): L u of every column into `laplacians`, then L(L u), the range and
/// the filtered value into `filtered` (one value per column per particle each); each value is
/// summed as one column at a time would sum it, so the columns' results do not depend on their
/// number. Panics unless there are 1 to 3 columns.
pub(crate) fn velocity_filter<S: Space>(
    stencils: &Stencils<S>,
    diagonal: &[f64],
    eps: f64,
    velocity: &mut [Vec<f64>],
    [laplacians, filtered]: [&mut Vec<f64>; 2],
    active: &[bool],
) {
    match velocity.len() {
        1 => filter_columns::<S, 1>(
            stencils, diagonal, eps, velocity, laplacians, filtered, active,
        ),
        2 => filter_columns::<S, 2>(
            stencils, diagonal, eps, velocity, laplacians, filtered, active,
        ),
        3 => filter_columns::<S, 3>(
            stencils, diagonal, eps, velocity, laplacians, filtered, active,
        ),
        k => panic!("the velocity filter takes 1 to 3 columns, not {k}"),
    }
}

/// [`velocity_filter`] of `K` columns.
fn filter_columns<S: Space, const K: usize>(
    stencils: &Stencils<S>,
    diagonal: &[f64],
    eps: f64,
    velocity: &mut [Vec<f64>],
    laplacians: &mut Vec<f64>,
    filtered: &mut Vec<f64>,
    active: &[bool],
) {
    let n = stencils.len();
    laplacians.resize(K * n, 0.0);
    filtered.resize(K * n, 0.0);
    {
        let columns: [&[f64]; K] = std::array::from_fn(|a| &velocity[a][..]);
        stencils.laplacians(columns, laplacians);
        let lap = &laplacians[..];
        stencils.for_each_row(filtered, K, |i, cols, c, _, out| {
            let at_i: [f64; K] = std::array::from_fn(|a| columns[a][i]);
            if diagonal[i] == 0.0 || !(active.is_empty() || active[i]) {
                out.copy_from_slice(&at_i);
                return;
            }
            let lap_i: [f64; K] = std::array::from_fn(|a| lap[K * i + a]);
            let (mut lap_lap, mut lo, mut hi) = ([0.0; K], at_i, at_i);
            for (&j, c) in cols.iter().zip(c) {
                let j = j as usize;
                for a in 0..K {
                    lap_lap[a] += c[S::D] * (lap[K * j + a] - lap_i[a]);
                    lo[a] = lo[a].min(columns[a][j]);
                    hi[a] = hi[a].max(columns[a][j]);
                }
            }
            let d = diagonal[i];
            for a in 0..K {
                // A damping filter creates no new extremum: where the stencil is degenerate
                // (a sparse splash, the corner at a wall's top) L(L u) can be far larger than
                // A_ii^2 u, and the unclipped update would throw the particle out faster than
                // any of its neighbours move (docs/method.md, deviation 3).
                let value = at_i[a] - eps * lap_lap[a] / (d * d);
                // A NaN bound would make clamp panic: such a value is left for the finiteness
                // guard to refuse.
                out[a] = if lo[a] <= hi[a] {
                    value.clamp(lo[a], hi[a])
                } else {
                    value
                };
            }
        });
    }
    let filtered = &filtered[..];
    for (a, column) in velocity.iter_mut().enumerate() {
        column
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, v)| *v = filtered[K * i + a]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::band_layout;
    use crate::mr::Smoothing;
    use crate::operators::OperatorSettings;
    use crate::particles::{ParticleSet, PeriodicBox};
    use std::f64::consts::PI;

    fn band(scale: f64) -> ParticleSet {
        let (pos, spacing) = band_layout(0.01 / scale, 0.005 / scale, 0.0);
        let mut p = ParticleSet::new();
        p.add(&pos, &spacing).unwrap();
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
        p
    }

    fn stencils_and_diagonal(p: &ParticleSet) -> (Stencils, Vec<f64>) {
        let smoothing = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut st = Stencils::new();
        st.build(
            p,
            &smoothing,
            SmoothingRule::PairMean,
            OperatorOrder::Second,
            &OperatorSettings::default(),
        )
        .unwrap();
        let volumes: Vec<f64> = p.spacing().iter().map(|d| d * d).collect();
        let mut ppe = PpeMatrix::new();
        ppe.assemble(&st, &volumes);
        (st, ppe.diagonal().to_vec())
    }

    /// The filter of one velocity column on every particle.
    fn filter_column(st: &Stencils, diag: &[f64], eps: f64, u: &mut Vec<f64>) {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        velocity_filter(
            st,
            diag,
            eps,
            std::slice::from_mut(u),
            [&mut a, &mut b],
            &[],
        );
    }

    fn norm(v: &[f64]) -> f64 {
        v.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    /// The filter of two and of three columns at once is, bit for bit, each column filtered by
    /// the formula with the stencils' one-field Laplacian and range (L u, L(L u), the clipped
    /// update, the clip acting in every column), on the particles `active` flags only.
    #[test]
    fn filter_of_several_columns_is_the_formula_on_each() {
        let p = band(0.4);
        let (st, diag) = stencils_and_diagonal(&p);
        let n = p.len();
        let eps = 0.5;
        let active: Vec<bool> = (0..n).map(|i| i % 7 != 3).collect();
        // A smooth field with a spike of 1 at one active particle of each column (whose update
        // makes new extrema around it: the clip acts).
        let field = |c: usize| -> Vec<f64> {
            let a = 0.37 + 0.11 * c as f64;
            let at = |i: usize| (p.y()[i] - 0.1).abs() + (p.x()[i] - 0.3 - 0.2 * c as f64).abs();
            let spike = (0..n)
                .filter(|&i| active[i])
                .min_by(|&i, &j| at(i).total_cmp(&at(j)))
                .unwrap();
            (0..n)
                .map(|i| {
                    0.01 * (2.0 * PI * p.x()[i] + a).cos() + if i == spike { 1.0 } else { 0.0 }
                })
                .collect()
        };
        // The formula, and how many values its clip changed.
        let reference = |u: &[f64]| -> (Vec<f64>, usize) {
            let (mut lap, mut lap_lap, mut range) = (vec![0.0; n], vec![0.0; n], vec![0.0; 2 * n]);
            st.laplacian(u, &mut lap);
            st.laplacian(&lap, &mut lap_lap);
            st.range(u, &mut range);
            let mut clipped = 0;
            let out = (0..n)
                .map(|i| {
                    if diag[i] == 0.0 || !active[i] {
                        return u[i];
                    }
                    let v = u[i] - eps * lap_lap[i] / (diag[i] * diag[i]);
                    let c = v.clamp(range[2 * i], range[2 * i + 1]);
                    clipped += usize::from(c != v);
                    c
                })
                .collect();
            (out, clipped)
        };
        for k in [2, 3] {
            let mut columns: Vec<Vec<f64>> = (0..k).map(field).collect();
            let original = columns.clone();
            let want: Vec<Vec<f64>> = columns
                .iter()
                .map(|u| {
                    let (out, clipped) = reference(u);
                    // The clip acts in every column (its bounds are compared too).
                    assert!(clipped > 0, "no value clipped");
                    out
                })
                .collect();
            let (mut a, mut b) = (Vec::new(), Vec::new());
            velocity_filter(&st, &diag, eps, &mut columns, [&mut a, &mut b], &active);
            for (c, (got, want)) in columns.iter().zip(&want).enumerate() {
                let differ = (0..n)
                    .filter(|&i| got[i].to_bits() != want[i].to_bits())
                    .count();
                assert_eq!(
                    differ, 0,
                    "{k} columns: column {c} differs at {differ} particles"
                );
                // The filter acted (the comparison is not of unchanged columns).
                assert!(got.iter().zip(&original[c]).any(|(g, u)| g != u));
            }
        }
    }

    /// The hybrid's source (rule Large) on a uniform layout is the derivative stencils' (pair
    /// mean) divergence bit for bit, and that equals the source's own list-free fit up to the
    /// rounding of the two evaluation orders. The source keeps its own fit bit for bit on the
    /// two-resolution band layout, where the two rules are different operators, and on a
    /// uniform block with a free surface, where particles near it are flagged for first-order
    /// rows; with that flagging off (radius 0) the block shares the stencils again.
    #[test]
    fn uniform_layouts_take_the_source_from_the_derivative_stencils() {
        use crate::step::{Rules, SolverSettings};
        let m = 24;
        let d = 1.0 / m as f64;
        let (mut pos, mut spacing) = (Vec::new(), Vec::new());
        for j in 0..m {
            for i in 0..m {
                // A slightly perturbed lattice, so that the moment matrices are not all alike.
                let wobble = 0.05 * d * ((7 * i + 3 * j) as f64).sin();
                pos.extend([(i as f64 + 0.5) * d + wobble, (j as f64 + 0.5) * d - wobble]);
                spacing.push(d);
            }
        }
        let mut block = ParticleSet::new();
        block.add(&pos, &spacing).unwrap();
        let mut lattice = block.clone();
        lattice.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
        let flagging = SolverSettings::default();
        assert!(flagging.surface_first_order_radius > 0.0);
        let unflagged = SolverSettings {
            surface_first_order_radius: 0.0,
            ..SolverSettings::default()
        };
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut differences = Vec::new();
        // (particles, free surface, settings, whether the source shares the stencils)
        let cases = [
            (lattice, false, &flagging, true),
            (band(0.4), false, &flagging, false),
            (block.clone(), true, &flagging, false),
            (block, true, &unflagged, true),
        ];
        for (c, (p, free_surface, settings, shares)) in cases.into_iter().enumerate() {
            let n = p.len();
            let smoothing = Smoothing::new(p.spacing(), 1.3).unwrap();
            assert_eq!(smoothing.is_uniform(), c != 1);
            let mut input = StepInput::without_walls(&p, &smoothing, settings, Rules::HYBRID, 1e-3);
            input.free_surface = free_surface;
            let (x, y) = (p.x(), p.y());
            let u: Vec<f64> = (0..n)
                .map(|i| (2.0 * PI * x[i]).sin() * (2.0 * PI * y[i]).cos())
                .collect();
            let v: Vec<f64> = (0..n).map(|i| 0.5 * (2.0 * PI * y[i]).sin()).collect();
            let mut flight = InFlight {
                star: p.clone(),
                u_star: [u.clone(), v.clone()],
                ..InFlight::default()
            };
            let (mut work, mut grid) = (ProjectWork::default(), CellGrid::new());
            let built = build(
                &input,
                &[u.clone(), v.clone()],
                &mut flight,
                &mut work,
                &mut grid,
            )
            .unwrap();
            // The flagging acts where it should: the free surface is found, and particles near
            // it are flagged only with the radius.
            assert_eq!(flight.surface.iter().any(|&f| f), free_surface, "case {c}");
            let flagged = work.near_surface.iter().any(|&f| f);
            assert_eq!(
                flagged,
                free_surface && settings.surface_first_order_radius > 0.0
            );
            assert_eq!(built.source_rule, Some(SmoothingRule::Large), "case {c}");
            let mut stencils = vec![0.0; n];
            work.derivative.divergence(&[&u, &v], &mut stencils);
            let (mut own, mut rows) = (Vec::new(), Vec::new());
            let columns = [u.clone(), v.clone()];
            source_divergence(&input, &p, &columns, &[], &mut own, &mut rows, &mut grid).unwrap();
            let scale = own.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let difference =
                (0..n).fold(0.0f64, |a, i| a.max((own[i] - stencils[i]).abs())) / scale;
            differences.push(difference);
            let expected = if shares { &stencils } else { &own };
            assert_eq!(bits(&work.divergence), bits(expected), "case {c}");
        }
        // Of the largest divergence, measured: 3.9e-16 on the lattice and 1.5e-15 on the block
        // without flagging (rounding; the block's edge rows are less well conditioned), 8.8e-3
        // on the band layout (the two rules' truncation errors), 7.3e-2 on the flagged block
        // (the stencils' first-order rows near the surface, which the source does not take).
        assert!(differences[0] < 4e-15, "{differences:?}");
        assert!(differences[1] > 1e-3, "{differences:?}");
        assert!(differences[2] > 1e-2, "{differences:?}");
        assert!(differences[3] < 1.5e-14, "{differences:?}");
    }

    /// eps = 0 leaves the velocity bitwise unchanged.
    #[test]
    fn filter_with_zero_epsilon_is_the_identity() {
        let p = band(0.4);
        let (st, diag) = stencils_and_diagonal(&p);
        let u0: Vec<f64> = (0..p.len()).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut u = u0.clone();
        filter_column(&st, &diag, 0.0, &mut u);
        assert_eq!(
            u.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            u0.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }

    /// A particle-scale checkerboard on each lattice of the band layout loses the fraction
    /// eps (lambda / A_ii)^2 per application, lambda its eigenvalue under the lattice stencil,
    /// computed here independently from the stencil coefficients of a particle far from the
    /// interfaces; the Taylor-Green mode (lap u = -8 pi^2 u) loses at most
    /// eps (8 pi^2 / min |A_ii|)^2.
    #[test]
    fn filter_damps_particle_scale_modes_and_spares_the_flow() {
        let p = band(0.4);
        let (st, diag) = stencils_and_diagonal(&p);
        let n = p.len();
        let eps = 0.01;
        let sign = |i: usize| {
            let d = p.spacing()[i];
            let (a, b) = ((p.x()[i] / d).floor() as i64, (p.y()[i] / d).floor() as i64);
            if (a + b) % 2 == 0 {
                1.0
            } else {
                -1.0
            }
        };
        let checker: Vec<f64> = (0..n).map(sign).collect();
        let mut u = checker.clone();
        filter_column(&st, &diag, eps, &mut u);
        // Independent eigenvalue of a coarse particle in the middle of its region (y = 0.1)
        // and of a fine one (y = 0.5): lambda = sum_j c_ij (s_j - s_i) / s_i.
        for target_y in [0.1, 0.5] {
            let i = (0..n)
                .min_by(|&a, &b| {
                    let da = (p.y()[a] - target_y).abs() + (p.x()[a] - 0.5).abs();
                    let db = (p.y()[b] - target_y).abs() + (p.x()[b] - 0.5).abs();
                    da.total_cmp(&db)
                })
                .unwrap();
            let (cols, coefficients) = st.row(i);
            let lambda: f64 = cols
                .iter()
                .zip(coefficients)
                .map(|(&j, c)| c[2] * (checker[j as usize] - checker[i]) / checker[i])
                .sum();
            let expected = 1.0 - eps * (lambda / diag[i]).powi(2);
            let factor = u[i] / checker[i];
            println!(
                "y = {target_y}: lambda/A_ii = {:.4}, factor {factor:.6}",
                lambda / diag[i]
            );
            assert!(
                (factor - expected).abs() < 1e-9,
                "factor {factor} expected {expected}"
            );
            assert!(
                factor < 1.0 - 0.5 * eps,
                "particle-scale mode barely damped"
            );
        }
        // The Taylor-Green mode.
        let tg: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * p.x()[i]).cos() * (2.0 * PI * p.y()[i]).sin())
            .collect();
        let mut u = tg.clone();
        filter_column(&st, &diag, eps, &mut u);
        let change: Vec<f64> = u.iter().zip(&tg).map(|(a, b)| a - b).collect();
        let min_diag = diag.iter().map(|d| d.abs()).fold(f64::INFINITY, f64::min);
        let bound = eps * (8.0 * PI * PI / min_diag).powi(2);
        let relative = norm(&change) / norm(&tg);
        println!("Taylor-Green mode: relative change {relative:.3e}, bound {bound:.3e}");
        // Measured 3.0e-6 against the bound's 7.5e-6.
        assert!(relative <= bound, "{relative} > {bound}");
    }

    /// The filter creates no new extremum: a single-particle spike filtered with the largest
    /// epsilon would, unclipped, undershoot below zero at particles two stencils out (the
    /// bi-Laplacian's negative lobe, computed here from the stencils); clipped, every value
    /// stays within its stencil's range, and the rest of the update is the unclipped one.
    #[test]
    fn filter_clips_to_the_stencil_range() {
        let p = band(0.4);
        let (st, diag) = stencils_and_diagonal(&p);
        let n = p.len();
        let eps = 0.5;
        let spike = (0..n)
            .min_by(|&a, &b| {
                let da = (p.y()[a] - 0.1).abs() + (p.x()[a] - 0.5).abs();
                let db = (p.y()[b] - 0.1).abs() + (p.x()[b] - 0.5).abs();
                da.total_cmp(&db)
            })
            .unwrap();
        let mut u0 = vec![0.0; n];
        u0[spike] = 1.0;
        let (mut lap, mut lap_lap) = (vec![0.0; n], vec![0.0; n]);
        st.laplacian(&u0, &mut lap);
        st.laplacian(&lap, &mut lap_lap);
        let unclipped: Vec<f64> = (0..n)
            .map(|i| u0[i] - eps * lap_lap[i] / (diag[i] * diag[i]))
            .collect();
        let mut range = vec![0.0; 2 * n];
        st.range(&u0, &mut range);
        let undershoots = (0..n).filter(|&i| unclipped[i] < range[2 * i]).count();
        assert!(undershoots > 0, "the spike's update makes no new minimum");
        let mut u = u0.clone();
        filter_column(&st, &diag, eps, &mut u);
        for i in 0..n {
            let expected = unclipped[i].clamp(range[2 * i], range[2 * i + 1]);
            assert!((u[i] - expected).abs() < 1e-14, "{i}: {} {expected}", u[i]);
            assert!((0.0..=1.0).contains(&u[i]), "{i}: {}", u[i]);
        }
        assert!(u[spike] < 1.0, "the spike is not damped");
    }
}
