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
    let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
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
/// operations, in every mode and with the overrides. What the rule does is checked against a
/// brute-force computation over all pairs: after a step from rest (r* = r^n) the density read
/// back is the kernel sum on the mode's density rule and not on the other rule, and the PPE
/// matrix has exactly one off-diagonal entry per pair within the cut-off of the mode's
/// Laplacian rule (the hybrid mode: the density of the fixed mode, the PPE of the variable one).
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
        let mut at_rest = tg_solver(mode);
        let n = at_rest.len();
        at_rest.set_velocity(&vec![0.0; 2 * n]).unwrap();
        at_rest.step(3.75e-3).unwrap();
        let density = at_rest.density().to_vec();
        let nonzeros = at_rest.stats().last_ppe_nonzeros;
        for rule in [Large, PairMean] {
            let (expected, pairs) = brute_force_density_and_pairs(&at_rest, rule);
            let deviation = density
                .iter()
                .zip(&expected)
                .map(|(a, b)| ((a - b) / b).abs())
                .fold(0.0, f64::max);
            if rule == mode.rule(Operation::Density) {
                // Measured 9.5e-16 (summation order); bound 1e-13.
                assert!(
                    deviation <= 1e-13,
                    "{mode:?} density off {rule:?}: {deviation:e}"
                );
            } else {
                // Measured 8.1e-2 (fixed, hybrid) and 8.9e-2 (variable) at the interface.
                assert!(
                    deviation >= 5e-2,
                    "{mode:?} density on {rule:?}: {deviation:e}"
                );
            }
            // 69,880 pairs on h_large, 20,440 on the pair mean.
            let on_rule = rule == mode.rule(Operation::PpeLaplacian);
            assert_eq!(
                nonzeros == pairs,
                on_rule,
                "{mode:?} {rule:?}: {nonzeros} vs {pairs}"
            );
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
/// "One time step": 0.15 against 0.022 after three steps).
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
    // Measured 2.18e-2 (high order) and 1.49e-1 (kernel gradient), 6.8 times as large: the
    // docs' 0.022 and 0.15.
    assert!(errors[0] <= 3e-2, "high order {:e}", errors[0]);
    assert!(
        errors[1] >= 5.0 * errors[0],
        "kernel gradient {:e}",
        errors[1]
    );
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
    // Measured 9.2e-11 of the pressure's scale (both solves to a relative residual of 1e-10);
    // bound 3e-10.
    assert!(
        diff / scale <= 3e-10,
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
        with(|b| b.gravity = [f64::INFINITY, 0.0, 0.0]),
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
    let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
    let d = s.particles().spacing();
    let sum: f64 = (0..u.len())
        .map(|i| d[i] * d[i] * (u[i] * u[i] + v[i] * v[i]))
        .sum();
    0.5 * s.settings().density * sum
}

/// The Taylor-Green solver of `tg_solver` with shifting switched off (all three of its terms), so
/// that the velocity its step ends with is the projection's (and the filter's).
fn without_shifting(mode: MrMode) -> Solver {
    let mut s = tg_solver(mode);
    let mut settings = *s.settings();
    settings.shifting.coefficient = 0.0;
    settings.shifting.own_scale_coefficient = 0.0;
    settings.shifting.separation_coefficient = 0.0;
    s.set_settings(settings).unwrap();
    s
}

/// The projection's part of the first Taylor-Green step against its first-order loss
/// (docs/method.md, deviation 11): with the PPE at r^n + theta dt u*, u^{n+1} = u* - dt g with
/// g = grad p / rho0 changes |u|^2 by -2 dt u* . g + dt^2 |g|^2, whose particle sum is
/// -(2 theta - 1) dt^2 sum |g|^2 to leading order (the pressure gradient is taken theta dt
/// along the path, where the sum of u . g no longer vanishes). For this vortex
/// <|g|^2> = pi^2 U^4 and <|u|^2> = U^2 / 2, so the part is -(2 theta - 1) 2 pi^2 U^2 dt^2 E_0:
/// with the default theta = 1 (every mode here) the loss rate is 2 pi^2 U^2 dt of the energy.
/// Measured at this coarse size (d = 0.05 / 0.025, dt = 3.75e-3 s): 0.944 (fixed), 0.912
/// (variable), 0.936 (hybrid) of the prediction; with theta = 0.75, where the prediction is half,
/// 1.047 (fixed) and 1.020 (hybrid). Bound: within 15 % of the prediction (the worst measured
/// deviation is 8.8 %). The prediction (nu = 1e-6) is 0.2 % of the projection's part.
#[test]
fn energy_budget_projection_matches_the_first_order_loss() {
    let dt = 3.75e-3;
    let speed = TaylorGreen::RE_1E6.speed;
    let code = mrisph::step::PARAMETERS
        .iter()
        .find(|q| q.name == "PPE_POSITION_FRACTION")
        .unwrap()
        .code;
    for (mode, theta) in [
        (MrMode::Fixed, 1.0),
        (MrMode::Variable, 1.0),
        (MrMode::Hybrid, 1.0),
        (MrMode::Fixed, 0.75),
        (MrMode::Hybrid, 0.75),
    ] {
        let mut s = tg_solver(mode);
        s.set_parameter(code, theta).unwrap();
        let e0 = kinetic_energy(&s);
        s.step(dt).unwrap();
        let b = s.stats().energy;
        let predicted = -(2.0 * theta - 1.0)
            * 2.0
            * std::f64::consts::PI.powi(2)
            * speed
            * speed
            * dt
            * dt
            * e0;
        let ratio = b.projection / predicted;
        println!("{mode:?}, theta {theta}: projection / prediction {ratio:.4}");
        assert!(
            (ratio - 1.0).abs() <= 0.15,
            "{mode:?}, theta {theta}: projection {:e} against {predicted:e}",
            b.projection
        );
        // Measured 2.2e-3 of the projection's part (viscous decay at nu = 1e-6); bound 1e-2.
        assert!(
            b.prediction < 0.0 && b.prediction.abs() <= 1e-2 * b.projection.abs(),
            "{mode:?}: {b:?}"
        );
    }
}

/// The velocity filter's part is its own definition, E_k(filtered) - E_k(unfiltered): with
/// shifting off (all three of its terms) the velocity a step ends with is the filtered
/// projection, and the same step with the filter off ends with the unfiltered one (the filter
/// acts after the projection, which it does not change), both read back and summed here. Both
/// energies are summed in the solver's order, so the part is bitwise the difference (measured:
/// equal, -7.98e-2 J variable, -2.66e-2 J hybrid); the shifting part is then exactly zero and the
/// projection's part the same in both runs.
#[test]
fn energy_budget_filter_is_the_filtered_energy_difference() {
    let dt = 3.75e-3;
    for mode in [MrMode::Variable, MrMode::Hybrid] {
        let mut filtered = without_shifting(mode);
        let mut unfiltered = without_shifting(mode);
        let mut settings = *unfiltered.settings();
        settings.hyperviscosity = 0.0;
        settings.hyperviscosity_variable = 0.0;
        unfiltered.set_settings(settings).unwrap();
        filtered.step(dt).unwrap();
        unfiltered.step(dt).unwrap();
        let (bf, bu) = (filtered.stats().energy, unfiltered.stats().energy);
        let difference = kinetic_energy(&filtered) - kinetic_energy(&unfiltered);
        assert!(
            difference < 0.0,
            "{mode:?}: the filter damps ({difference:e})"
        );
        assert_eq!(bf.filter, difference, "{mode:?}");
        assert_eq!(bu.filter, 0.0, "{mode:?}");
        assert_eq!((bf.shifting, bu.shifting), (0.0, 0.0), "{mode:?}");
        assert_eq!(bf.projection, bu.projection, "{mode:?}");
    }
}

/// Over three steps in every mode (shifting and the filter on) the budget's total is the change
/// of the kinetic energy computed here from the velocity read back, the filter's part is zero
/// where the filter does not run, and a uniform stream under gravity gains exactly
/// rho0 sum V (u . g dt + |g dt|^2 / 2) in the prediction and nothing in the projection or the
/// shifting (its divergence and gradient are zero).
#[test]
fn energy_budget_total_is_the_kinetic_energy_change() {
    let dt = 3.75e-3;
    for mode in MrMode::ALL {
        let mut s = tg_solver(mode);
        let e0 = kinetic_energy(&s);
        for _ in 0..3 {
            s.step(dt).unwrap();
        }
        let budget = s.stats().energy;
        let change = kinetic_energy(&s) - e0;
        // Measured equal (a difference of 0); the bound is the rounding of the twelve parts'
        // differences of energies of order E_0 (12 x 2.2e-16 E_0 < 1e-14 E_0).
        assert!(
            (budget.total() - change).abs() <= 1e-14 * e0,
            "{mode:?}: parts {budget:?} sum {:e}, change {change:e}",
            budget.total()
        );
        // Every part acts (the prediction through nu = 1e-6): measured -2.5e-1 to -5.7e-1 J in
        // all, of E_0 = 250 J.
        assert!(
            budget.prediction < 0.0 && budget.projection < 0.0 && budget.shifting < 0.0,
            "{mode:?}: {budget:?}"
        );
        if mode == MrMode::Fixed {
            assert_eq!(budget.filter, 0.0, "the fixed mode runs no filter");
        } else {
            assert!(budget.filter < 0.0, "{mode:?}: {budget:?}");
        }
    }
    let (g, u0) = ([2.0, -1.0], [1.0, 0.5]);
    let mut s = tg_solver(MrMode::Fixed);
    let mut with_gravity = *s.settings();
    with_gravity.gravity = [g[0], g[1], 0.0];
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
    // Measured 5.7e-13 relative (the rounding of sums over 1,000 particles); bound 1e-11.
    assert!(
        (b.prediction - expected).abs() <= 1e-11 * expected.abs(),
        "prediction {:e}, expected {expected:e}",
        b.prediction
    );
    // Measured exactly zero: the uniform stream's divergence, pressure and gradients vanish.
    for (part, value) in [("projection", b.projection), ("shifting", b.shifting)] {
        assert_eq!(value, 0.0, "{part} {value:e} of E {e0:e}");
    }
}

/// The Wendland C2 kernel written out here (docs/method.md, section 1), independent of the
/// library's: W(r, h) = 7 / (4 pi h^2) (1 - q/2)^4 (2q + 1) for q = r / h < 2.
fn wendland_c2(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 2.0 {
        return 0.0;
    }
    7.0 / (4.0 * std::f64::consts::PI * h * h) * (1.0 - 0.5 * q).powi(4) * (2.0 * q + 1.0)
}

/// Brute force over all pairs (minimum image): the kernel-sum density
/// rho_i = rho0 (d_i^2 W(0, h_ii) + sum_j d_j^2 W(r_ij, h_ij)) and the directed pairs within the
/// cut-off, for one smoothing rule.
fn brute_force_density_and_pairs(s: &Solver, rule: SmoothingRule) -> (Vec<f64>, usize) {
    let p = s.particles();
    let smoothing =
        mrisph::Smoothing::new(p.spacing(), s.settings().operators.smoothing_ratio).unwrap();
    let d = p.spacing();
    let mut pairs = 0;
    let density = (0..p.len())
        .map(|i| {
            let mut sum = d[i] * d[i] * wendland_c2(0.0, smoothing.pair(rule, i, i));
            for j in (0..p.len()).filter(|&j| j != i) {
                let [dx, dy] = p.separation(i, j);
                let r = (dx * dx + dy * dy).sqrt();
                if r < smoothing.cutoff(rule, i, j) {
                    pairs += 1;
                    sum += d[j] * d[j] * wendland_c2(r, smoothing.pair(rule, i, j));
                }
            }
            s.settings().density * sum
        })
        .collect();
    (density, pairs)
}

/// The PPE's extrapolated warm start (`PPE_WARM_START_ORDER`, default 2) on the band layout in
/// the hybrid mode, against the last pressure alone (0): the first three steps from rest are
/// bitwise alike (the extrapolations through the initial zero pressure start further from the
/// solution and are refused for the last pressure), after them the solves take fewer
/// iterations, and the fields agree to the PPE tolerance's footprint. Measured over 12 steps:
/// 149 iterations from the last pressure, 122 extrapolated (steps 5 to 12: 12 to 13 against 8
/// to 10 per solve); the largest difference over the field's largest value after them:
/// pressure 1.1e-8, velocity 1.8e-10. Bounds: 5 % more iterations than measured, a saving of
/// at least 20, three times each difference.
#[test]
fn the_extrapolated_warm_start_takes_fewer_iterations_to_the_same_answer() {
    let order = mrisph::step::PARAMETERS
        .iter()
        .find(|p| p.name == "PPE_WARM_START_ORDER")
        .unwrap();
    assert_eq!(order.default, 2.0);
    let dt = 3.75e-3;
    let (mut plain, mut extrapolated) = (tg_solver(MrMode::Hybrid), tg_solver(MrMode::Hybrid));
    plain.set_parameter(order.code, 0.0).unwrap();
    for step in 0..12 {
        plain.step(dt).unwrap();
        extrapolated.step(dt).unwrap();
        if step < 3 {
            assert_eq!(snapshot(&plain), snapshot(&extrapolated), "step {step}");
        }
    }
    let (a, b) = (
        plain.stats().total_ppe_iterations,
        extrapolated.stats().total_ppe_iterations,
    );
    let gap = |x: &[f64], y: &[f64]| {
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
            / scale
    };
    let pressure = gap(plain.pressure(), extrapolated.pressure());
    let velocity = gap(&plain.velocity()[0], &extrapolated.velocity()[0]);
    assert!(
        b <= 128 && a >= b + 20,
        "iterations {a} plain, {b} extrapolated"
    );
    assert!(pressure <= 3.4e-8, "pressure {pressure:e}");
    assert!(velocity <= 5.4e-10, "velocity {velocity:e}");
}
