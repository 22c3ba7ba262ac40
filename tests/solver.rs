//! Solver contracts: atomic failing steps, the MR policy as observed, the velocity filter's
//! switch, settings validation.

use mrisph::layout::band_layout;
use mrisph::step::{SolverSettings, SourceForm};
use mrisph::taylor_green::TaylorGreen;
use mrisph::{MrMode, Operation, ParticleSet, SmoothingRule, Solver};

fn tg_solver(mode: MrMode) -> Solver {
    let (pos, spacing) = band_layout(0.05, 0.025, 0.0);
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    let mut s = TaylorGreen::RE_1E6.solver(&p).unwrap();
    s.set_mode(mode);
    s
}

fn snapshot(s: &Solver) -> Vec<u64> {
    let (u, v) = s.velocity();
    let p = s.particles();
    [p.x(), p.y(), u, v, s.pressure(), s.density(), &[s.time()]]
        .iter()
        .flat_map(|f| f.iter().map(|x| x.to_bits()))
        .collect()
}

/// An iteration limit of 1 makes the step fail with a solver error and leaves the state bitwise
/// unchanged; the same step then succeeds once the limit is restored.
#[test]
fn failed_step_leaves_state_unchanged_and_can_be_retried() {
    let mut s = tg_solver(MrMode::Hybrid);
    s.step(3.75e-3).unwrap();
    let before = snapshot(&s);
    let good = *s.settings();
    let mut one_iteration = good;
    one_iteration.ppe_max_iterations = 1;
    s.set_settings(one_iteration).unwrap();
    let err = s.step(3.75e-3).unwrap_err();
    assert!(
        matches!(err, mrisph::Error::PpeNotConverged { iterations: 1, .. }),
        "{err}"
    );
    assert_eq!(snapshot(&s), before, "a failed step changed the state");
    assert_eq!(s.stats().steps, 1);
    assert_eq!(s.stats().failed_steps, 1);
    s.set_settings(good).unwrap();
    s.step(3.75e-3).unwrap();
    assert_eq!(s.stats().steps, 2);
    // The retried step equals a step taken without the failure in between.
    let mut reference = tg_solver(MrMode::Hybrid);
    reference.step(3.75e-3).unwrap();
    reference.step(3.75e-3).unwrap();
    assert_eq!(snapshot(&s), snapshot(&reference));
}

/// Each operation ran on the smoothing rule the table of docs/method.md gives, observed from
/// the structure (stencils or cell grid) the step and the density actually built, for all six
/// operations, in every mode and with the overrides.
#[test]
fn mr_policy_is_the_table() {
    use SmoothingRule::{Large, PairMean};
    for mode in MrMode::ALL {
        let mut s = tg_solver(mode);
        s.step(3.75e-3).unwrap();
        // The density is computed when read: its rule is observed from that computation.
        assert_eq!(s.stats().last_rules[Operation::Density.index()], None);
        let _ = s.density();
        let used = s.stats().last_rules;
        for op in Operation::ALL {
            assert_eq!(used[op.index()], Some(mode.rule(op)), "{mode:?} {op:?}");
        }
    }
    let hybrid_expected = [Large, Large, Large, PairMean, PairMean, PairMean];
    let mut s = tg_solver(MrMode::Hybrid);
    s.step(3.75e-3).unwrap();
    let _ = s.density();
    assert_eq!(s.stats().last_rules, hybrid_expected.map(Some));
    // Overrides of the shifting and source rules.
    let mut st = *s.settings();
    st.shifting.rule = Some(PairMean);
    st.source_rule = Some(PairMean);
    s.set_settings(st).unwrap();
    s.step(3.75e-3).unwrap();
    let _ = s.density();
    let used = s.stats().last_rules;
    assert_eq!(used[Operation::Shifting.index()], Some(PairMean));
    assert_eq!(used[Operation::PpeSource.index()], Some(PairMean));
    assert_eq!(used[Operation::Density.index()], Some(Large));
    st.source_form = SourceForm::KernelGradient;
    st.source_rule = None;
    s.set_settings(st).unwrap();
    s.step(3.75e-3).unwrap();
    assert_eq!(
        s.stats().last_rules[Operation::PpeSource.index()],
        Some(Large)
    );
}

/// Each mode's velocity filter is its own parameter (docs/method.md, deviation 3): the fixed
/// mode (default 0) is bitwise unfiltered whatever the hybrid and variable modes' coefficients
/// and filtered when its own is set; the variable and hybrid modes change with their own
/// coefficient and not with the others'. (That eps = 0 leaves the velocity bitwise unchanged is
/// the unit test `filter_with_zero_epsilon_is_the_identity`.)
#[test]
fn velocity_filter_switch() {
    let defaults = SolverSettings::default();
    assert_eq!(
        [
            defaults.hyperviscosity_fixed,
            defaults.hyperviscosity_variable,
            defaults.hyperviscosity
        ],
        [0.0, 0.03, 0.01]
    );
    let run = |mode: MrMode, eps: [f64; 3]| {
        let mut s = tg_solver(mode);
        let mut st = *s.settings();
        st.hyperviscosity_fixed = eps[0];
        st.hyperviscosity_variable = eps[1];
        st.hyperviscosity = eps[2];
        s.set_settings(st).unwrap();
        for _ in 0..3 {
            s.step(3.75e-3).unwrap();
        }
        snapshot(&s)
    };
    let fixed = run(MrMode::Fixed, [0.0, 0.03, 0.01]);
    assert_eq!(run(MrMode::Fixed, [0.0, 0.2, 0.2]), fixed);
    assert_eq!(run(MrMode::Fixed, [0.0, 0.0, 0.0]), fixed);
    assert_ne!(run(MrMode::Fixed, [0.05, 0.03, 0.01]), fixed);
    let variable = run(MrMode::Variable, [0.0, 0.03, 0.01]);
    assert_eq!(run(MrMode::Variable, [0.2, 0.03, 0.2]), variable);
    assert_ne!(run(MrMode::Variable, [0.0, 0.01, 0.01]), variable);
    let hybrid = run(MrMode::Hybrid, [0.0, 0.03, 0.01]);
    assert_eq!(run(MrMode::Hybrid, [0.2, 0.2, 0.01]), hybrid);
    assert_ne!(run(MrMode::Hybrid, [0.0, 0.03, 0.0]), hybrid);
}

/// The kernel-gradient source is far less accurate than the high-order one (docs/method.md,
/// deviations and choices).
#[test]
fn kernel_gradient_source_is_the_inaccurate_baseline() {
    let (pos, spacing) = band_layout(0.025, 0.0125, 0.0);
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    let tg = TaylorGreen::RE_1E6;
    let mut errors = Vec::new();
    for form in [SourceForm::HighOrder, SourceForm::KernelGradient] {
        let mut s = tg.solver(&p).unwrap();
        s.set_mode(MrMode::Variable);
        let mut st = *s.settings();
        st.source_form = form;
        s.set_settings(st).unwrap();
        for _ in 0..3 {
            s.step(1.875e-3).unwrap();
        }
        errors.push(tg.figures(&s, 0.065).pressure_error);
    }
    println!(
        "pressure error after 3 steps: high order {:.3e}, kernel gradient {:.3e}",
        errors[0], errors[1]
    );
    assert!(errors[0] < 3e-2);
    assert!(errors[1] > 3.0 * errors[0]);
}

/// Sparse LU and BiCGSTAB give the same pressure to the solver tolerance.
#[test]
fn direct_and_iterative_ppe_agree() {
    let mut results = Vec::new();
    for solver in [
        mrisph::ppe::PpeSolverKind::BiCgStabJacobi,
        mrisph::ppe::PpeSolverKind::SparseLu,
    ] {
        let mut s = tg_solver(MrMode::Hybrid);
        let mut st = *s.settings();
        st.ppe_solver = solver;
        st.ppe_tolerance = 1e-10;
        s.set_settings(st).unwrap();
        s.step(3.75e-3).unwrap();
        assert!(s.stats().last_ppe_residual < 1e-10);
        results.push(s.pressure().to_vec());
    }
    let scale = results[0].iter().map(|v| v.abs()).fold(0.0, f64::max);
    let diff = results[0]
        .iter()
        .zip(&results[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        diff / scale < 1e-7,
        "LU and BiCGSTAB differ by {}",
        diff / scale
    );
}

#[test]
fn settings_and_time_step_are_validated() {
    let mut s = tg_solver(MrMode::Fixed);
    let good = *s.settings();
    let with = |change: fn(&mut SolverSettings)| {
        let mut bad = good;
        change(&mut bad);
        bad
    };
    for bad in [
        with(|b| b.density = 0.0),
        with(|b| b.viscosity = -1.0),
        with(|b| b.ppe_tolerance = 0.0),
        with(|b| b.ppe_tolerance = f64::NAN),
        with(|b| b.ppe_max_iterations = 0),
        with(|b| b.gravity = [f64::INFINITY, 0.0]),
    ] {
        assert!(s.set_settings(bad).is_err());
        assert_eq!(*s.settings(), good);
    }
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(s.step(dt).is_err());
    }
    assert_eq!(s.stats().steps, 0);
}

/// The fluid's kinetic energy sum_i rho0 d_i^2 |u_i|^2 / 2, computed here independently.
fn kinetic_energy(s: &Solver) -> f64 {
    let (u, v) = s.velocity();
    let d = s.particles().spacing();
    let sum: f64 = (0..u.len())
        .map(|i| d[i] * d[i] * (u[i] * u[i] + v[i] * v[i]))
        .sum();
    0.5 * s.settings().density * sum
}

/// The energy budget's parts add up to the change of kinetic energy in every mode, the filter's
/// part is zero where the filter does not run, and a uniform stream under gravity gains exactly
/// rho0 sum V (u . g dt + |g dt|^2 / 2) in the prediction and nothing in the projection or the
/// shifting (its divergence and gradient are zero).
#[test]
fn energy_budget_adds_up_and_matches_a_uniform_stream() {
    let dt = 3.75e-3;
    for mode in MrMode::ALL {
        let mut s = tg_solver(mode);
        let e0 = kinetic_energy(&s);
        for _ in 0..3 {
            s.step(dt).unwrap();
        }
        let budget = s.stats().energy;
        let change = kinetic_energy(&s) - e0;
        assert!(
            (budget.total() - change).abs() <= 1e-10 * e0,
            "{mode:?}: parts {budget:?} sum {:e}, change {change:e}",
            budget.total()
        );
        assert!(
            budget.projection != 0.0 && budget.shifting != 0.0,
            "{budget:?}"
        );
        if mode == MrMode::Fixed {
            assert_eq!(budget.filter, 0.0, "the fixed mode runs no filter");
        } else {
            assert!(budget.filter != 0.0, "{mode:?}: {budget:?}");
        }
    }
    let (g, u0) = ([2.0, -1.0], [1.0, 0.5]);
    let mut s = tg_solver(MrMode::Fixed);
    let mut with_gravity = *s.settings();
    with_gravity.gravity = g;
    s.set_settings(with_gravity).unwrap();
    let n = s.len();
    s.set_velocity(&[u0; 1].repeat(n).concat()).unwrap();
    let e0 = kinetic_energy(&s);
    s.step(dt).unwrap();
    let volume: f64 = s.particles().spacing().iter().map(|d| d * d).sum();
    let (du, dv) = (g[0] * dt, g[1] * dt);
    let expected =
        s.settings().density * volume * (u0[0] * du + u0[1] * dv + 0.5 * (du * du + dv * dv));
    let b = s.stats().energy;
    assert!(
        (b.prediction - expected).abs() <= 1e-9 * expected.abs(),
        "prediction {:e}, expected {expected:e}",
        b.prediction
    );
    for (part, value) in [("projection", b.projection), ("shifting", b.shifting)] {
        assert!(value.abs() <= 1e-9 * e0, "{part} {value:e} of E {e0:e}");
    }
}
