//! The PPE solvers against a known solution: with b = A p_e for a field p_e, the solution is
//! p_e up to the constant the solver fixes (zero volume-weighted mean). Checked for every solver
//! on the Taylor-Green band layout with jittered particles, in both smoothing rules.

mod common;

use common::{stencils_on, Lcg};
use mrisph::layout::band_layout;
use mrisph::ppe::{PpeMatrix, PpeSolverKind, PpeWork};
use mrisph::{MrMode, OperatorOrder, OperatorSettings, ParticleSet, PeriodicBox};

/// The band layout at resolution 0.4 (4,000 particles), periodic, each particle moved by up to
/// 0.1 of its spacing (a fixed pseudo-random pattern).
fn jittered_band() -> ParticleSet {
    let (mut pos, spacing) = band_layout(0.025, 0.0125, 0.0);
    let mut rng = Lcg(0x2545_f491_4f6c_dd1d);
    for (k, c) in pos.iter_mut().enumerate() {
        *c += 0.2 * spacing[k / 2] * (rng.next() - 0.5);
    }
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
    p
}

/// The PPE matrix of `mode` on `particles` (default operators, volumes d^2) and the right-hand
/// side b = A p_e for the field `exact`.
fn known_pressure_problem(
    particles: &ParticleSet,
    mode: MrMode,
    exact: &[f64],
) -> (PpeMatrix, Vec<f64>) {
    let settings = OperatorSettings::default();
    let volumes: Vec<f64> = particles.spacing().iter().map(|d| d * d).collect();
    let stencils = stencils_on(
        particles,
        mode.derivative_rule(),
        OperatorOrder::Second,
        &settings,
    );
    let mut matrix = PpeMatrix::new();
    matrix.assemble(&stencils, &volumes);
    let mut b = vec![0.0; particles.len()];
    matrix.multiply(exact, &mut b);
    (matrix, b)
}

#[test]
fn every_solver_recovers_a_known_pressure() {
    let particles = jittered_band();
    let n = particles.len();
    let volumes: Vec<f64> = particles.spacing().iter().map(|d| d * d).collect();
    let total: f64 = volumes.iter().sum();
    // A smooth field with both Taylor-Green wave numbers and a non-zero mean.
    let (x, y) = (particles.x(), particles.y());
    let exact: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (
                2.0 * std::f64::consts::PI * x[i],
                2.0 * std::f64::consts::PI * y[i],
            );
            3.0 + (2.0 * a).cos() + (2.0 * b).cos() + 0.3 * (a + b).sin()
        })
        .collect();
    let mean: f64 = exact.iter().zip(&volumes).map(|(p, v)| p * v).sum::<f64>() / total;
    for mode in [MrMode::Hybrid, MrMode::Fixed] {
        let (matrix, b) = known_pressure_problem(&particles, mode, &exact);
        let mut iterations = Vec::new();
        for kind in PpeSolverKind::all() {
            let mut p = vec![0.0; n];
            let mut work = PpeWork::default();
            let report = matrix.solve(kind, &b, &mut p, 1e-10, 2000, 1, &mut work);
            assert!(
                report.converged && !report.diverged,
                "{mode:?} {kind:?}: {report:?}"
            );
            assert!(report.relative_residual <= 1e-10, "{mode:?} {kind:?}");
            // The error of p for a 1e-10 residual: measured 3.3e-13 (sparse LU) to 7.4e-10
            // (fixed mode, Jacobi) of a field of size 5; bound 2e-9.
            let worst = p
                .iter()
                .zip(&exact)
                .map(|(p, e)| (p - (e - mean)).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 2e-9, "{mode:?} {kind:?}: largest error {worst:e}");
            iterations.push((kind, report.iterations));
        }
        let of = |k: PpeSolverKind| iterations.iter().find(|(q, _)| *q == k).unwrap().1;
        let (amg, jacobi) = (
            of(PpeSolverKind::BiCgStabAmg),
            of(PpeSolverKind::BiCgStabJacobi),
        );
        println!("{mode:?}: iterations AMG {amg}, Jacobi {jacobi}");
        // From a zero guess at 1e-10 on these 4,000 jittered particles: AMG measured 16
        // iterations in both modes (bound 20), Jacobi 90 (hybrid, 5.6 times as many; bound 5)
        // and 56 (fixed, 3.5 times; bound 3). Jacobi's grow with the resolution (about 1/h),
        // AMG's do not: docs/performance.md's 7.6x and 4.7x are at 25,000 particles and 1e-8.
        assert!(amg <= 20, "{mode:?}: AMG needed {amg} iterations");
        let ratio = if mode == MrMode::Hybrid { 5 } else { 3 };
        assert!(
            ratio * amg <= jacobi,
            "{mode:?}: AMG {amg}, Jacobi {jacobi}"
        );
    }
}

/// A multigrid hierarchy serves later solves of other matrices of the same rows
/// (`PPE_MULTIGRID_REUSE`): each still reaches the tolerance on its own matrix, it is rebuilt
/// after `reuse` solves, and a solve that fails on it is repeated on a new one (here: the
/// hybrid matrix's hierarchy offered to the fixed mode's matrix, with the iteration limit a
/// fresh hierarchy needs).
#[test]
fn a_reused_multigrid_hierarchy_preconditions_other_matrices() {
    let particles = jittered_band();
    let n = particles.len();
    let (x, y) = (particles.x(), particles.y());
    let exact: Vec<f64> = (0..n)
        .map(|i| (2.0 * std::f64::consts::PI * (x[i] + 2.0 * y[i])).sin())
        .collect();
    // The same particles moved by up to 0.05 of a spacing: the next step's matrix.
    let mut moved = particles.clone();
    let mut rng = Lcg(0x9e37_79b9_7f4a_7c15);
    for axis in moved.coords_mut().iter_mut() {
        for (k, c) in axis.iter_mut().enumerate() {
            *c += 0.1 * particles.spacing()[k] * (rng.next() - 0.5);
        }
    }
    let (first, b1) = known_pressure_problem(&particles, MrMode::Hybrid, &exact);
    let (second, b2) = known_pressure_problem(&moved, MrMode::Hybrid, &exact);
    let amg = PpeSolverKind::BiCgStabAmg;
    let solve = |m: &PpeMatrix, b: &[f64], limit: usize, reuse: usize, work: &mut PpeWork| {
        let mut p = vec![0.0; n];
        let report = m.solve(amg, b, &mut p, 1e-10, limit, reuse, work);
        (report, work.multigrid_was_built())
    };
    let mut work = PpeWork::default();
    let (fresh, built) = solve(&second, &b2, 2000, 4, &mut PpeWork::default());
    assert!(fresh.converged && built);
    let (r1, built1) = solve(&first, &b1, 2000, 4, &mut work);
    assert!(r1.converged && built1);
    // Solves 2 to 4 reuse the first matrix's hierarchy; the fifth builds a new one.
    for solve_index in 2..=5 {
        let (r, built) = solve(&second, &b2, 2000, 4, &mut work);
        assert!(r.converged && r.relative_residual <= 1e-10, "{r:?}");
        println!("solve {solve_index}: {} iterations", r.iterations);
        assert_eq!(built, solve_index == 5, "solve {solve_index}");
        // Measured: 17 iterations on the reused hierarchy, as on a fresh one; bound 2 more.
        assert!(
            r.iterations <= fresh.iterations + 2,
            "{} against {}",
            r.iterations,
            fresh.iterations
        );
    }
    // A different operator on the same rows: the hierarchy is offered, the solve fails on it
    // within the limit a fresh hierarchy needs (16), and is repeated on a new one (the report
    // gives the repeated solve's 16).
    let (wide, b_wide) = known_pressure_problem(&particles, MrMode::Fixed, &exact);
    let (wide_fresh, _) = solve(&wide, &b_wide, 2000, 4, &mut PpeWork::default());
    let mut work = PpeWork::default();
    solve(&first, &b1, 2000, 4, &mut work);
    let (r, built) = solve(&wide, &b_wide, wide_fresh.iterations, 4, &mut work);
    println!(
        "fresh {} (moved hybrid), {} (fixed); fallback reported {}",
        fresh.iterations, wide_fresh.iterations, r.iterations
    );
    assert!(r.converged && built, "{r:?}");
    assert_eq!(r.iterations, wide_fresh.iterations);
}
