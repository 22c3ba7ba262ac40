//! The differential operators against analytic solutions (docs/method.md, "Differential
//! operators" and "Benchmark 1").

mod common;

use common::*;
use mrisph::{
    evaluate, Derivative, MrMode, OperatorOrder, OperatorSettings, ParticleSet, Smoothing,
    Stencils, TaylorWeight,
};

/// A quadratic polynomial c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2 with its derivatives.
struct Quadratic([f64; 6]);
impl Quadratic {
    fn value(&self, x: f64, y: f64) -> f64 {
        let c = &self.0;
        c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y
    }
    fn gradient(&self, x: f64, y: f64) -> [f64; 2] {
        let c = &self.0;
        [
            c[1] + 2.0 * c[3] * x + c[4] * y,
            c[2] + c[4] * x + 2.0 * c[5] * y,
        ]
    }
    fn hessian(&self) -> [f64; 3] {
        let c = &self.0;
        [2.0 * c[3], c[4], 2.0 * c[5]]
    }
}

fn max_relative_error(numerical: &[f64], exact: &[f64]) -> f64 {
    let e = numerical
        .iter()
        .zip(exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let s = exact.iter().map(|v| v.abs()).fold(0.0, f64::max);
    e / s
}

/// The band layout of docs/method.md, "Benchmark 1" at a coarse resolution, optionally jittered by up to
/// +-`jitter` d in each direction.
fn jittered_band(jitter: f64, seed: u64) -> ParticleSet {
    let (mut pos, spacing) = mrisph::layout::band_layout(0.04, 0.02, 3.0 * 1.3 * 0.04);
    let mut rng = Lcg(seed);
    for (p, d) in pos.chunks_mut(2).zip(&spacing) {
        p[0] += (2.0 * rng.next() - 1.0) * jitter * d;
        p[1] += (2.0 * rng.next() - 1.0) * jitter * d;
    }
    let mut set = ParticleSet::new();
    set.add(&pos, &spacing).unwrap();
    set
}

/// Every quadratic polynomial is reproduced to round-off by the high-order gradient, Hessian and
/// Laplacian, on the band layout and on jittered particles, in every MR mode and both weights.
#[test]
fn patch_test_quadratics_are_exact() {
    let mut rng = Lcg(42);
    let mut worst = 0.0f64;
    for jitter in [0.0, 0.2] {
        let particles = jittered_band(jitter, 7);
        let n = particles.len();
        let (xs, ys) = (particles.x(), particles.y());
        for weight in [TaylorWeight::Paper, TaylorWeight::OverR] {
            let mut settings = OperatorSettings::default();
            settings.weight = weight;
            for mode in MrMode::ALL {
                let smoothing = Smoothing::new(particles.spacing(), 1.3).unwrap();
                let mut st = Stencils::new();
                st.build(
                    &particles,
                    &smoothing,
                    mode.derivative_rule(),
                    OperatorOrder::Second,
                    &settings,
                )
                .unwrap();
                assert_eq!(st.fallbacks().total(), 0, "no particle should fall back");
                for _ in 0..3 {
                    let q = Quadratic(std::array::from_fn(|_| 2.0 * rng.next() - 1.0));
                    let phi: Vec<f64> = (0..n).map(|i| q.value(xs[i], ys[i])).collect();
                    let mut grad = vec![0.0; 2 * n];
                    let mut hess = vec![0.0; 3 * n];
                    let mut lap = vec![0.0; n];
                    st.gradient(&phi, &mut grad);
                    st.hessian(&phi, &mut hess);
                    st.laplacian(&phi, &mut lap);
                    let exact_grad: Vec<f64> =
                        (0..n).flat_map(|i| q.gradient(xs[i], ys[i])).collect();
                    let exact_hess: Vec<f64> = (0..n).flat_map(|_| q.hessian()).collect();
                    let h = q.hessian();
                    let exact_lap = vec![h[0] + h[2]; n];
                    let label = format!("jitter {jitter}, {weight:?}, {mode:?}");
                    let eg = max_relative_error(&grad, &exact_grad);
                    let eh = max_relative_error(&hess, &exact_hess);
                    // The exact Laplacian h_xx + h_yy may nearly cancel for random coefficients;
                    // its error is measured against the size of the terms it sums.
                    let el = max_relative_error(&lap, &exact_lap) * (h[0] + h[2]).abs()
                        / (h[0].abs() + h[2].abs());
                    worst = worst.max(eg).max(eh).max(el);
                    assert!(eg <= 1e-10, "gradient {eg:e} ({label})");
                    assert!(eh <= 1e-10, "Hessian {eh:e} ({label})");
                    assert!(el <= 1e-10, "Laplacian {el:e} ({label})");
                }
            }
        }
    }
    println!("patch test: worst relative error {worst:.2e}");
}

/// The errors of benchmark 1 (docs/method.md, "Benchmark 1") agree with an independent numpy
/// implementation of the same formulas. The reference values are given to two significant
/// digits: each of mrisph's figures rounds to its reference (within half a unit of the second
/// digit) and lies within 2 % of it (measured: at most 1.9 %, 2.257e-3 against 2.3e-3).
#[test]
fn benchmark_errors_match_independent_reference() {
    let particles = band_particles(0.01, 0.005);
    let f = TestFunction::DEFAULT;
    let settings = OperatorSettings::default();
    let reference = [
        (MrMode::Fixed, OperatorOrder::Second, 9.1e-3, 1.2e-2),
        (MrMode::Variable, OperatorOrder::Second, 2.3e-3, 3.2e-3),
        (MrMode::Fixed, OperatorOrder::Zeroth, 1.5e-2, 3.2e-2),
        (MrMode::Variable, OperatorOrder::Zeroth, 2.8e-2, 1.6e-1),
    ];
    // Half a unit of the reference's second digit.
    let rounding = |reference: f64| 0.5 * 10f64.powi(reference.log10().floor() as i32 - 1);
    for (mode, order, ref_grad, ref_lap) in reference {
        let (eg, el) = benchmark_errors(&particles, &f, mode, order, &settings);
        for (what, value, reference) in [("dG/dx", eg, ref_grad), ("lap G", el, ref_lap)] {
            assert!(
                (value - reference).abs() <= rounding(reference)
                    && (value / reference - 1.0).abs() <= 0.02,
                "{mode:?} {order:?} {what}: {value:e} vs {reference:e}"
            );
        }
    }
}

/// Observed order of convergence >= 1.95 for dG/dx and lap G (high order, band layout) as both
/// spacings halve, in the fixed and variable modes (measured 1.98 to 2.00, as the README
/// reports).
#[test]
fn high_order_operators_converge_at_second_order() {
    let f = TestFunction::DEFAULT;
    let settings = OperatorSettings::default();
    let coarse = band_particles(0.01, 0.005);
    let fine = band_particles(0.005, 0.0025);
    for mode in [MrMode::Fixed, MrMode::Variable] {
        let (g1, l1) = benchmark_errors(&coarse, &f, mode, OperatorOrder::Second, &settings);
        let (g2, l2) = benchmark_errors(&fine, &f, mode, OperatorOrder::Second, &settings);
        let order_g = (g1 / g2).log2();
        let order_l = (l1 / l2).log2();
        println!("{mode:?}: dG/dx {g1:.3e} -> {g2:.3e} (order {order_g:.2}); lap G {l1:.3e} -> {l2:.3e} (order {order_l:.2})");
        assert!(order_g >= 1.95, "{mode:?} gradient order {order_g}");
        assert!(order_l >= 1.95, "{mode:?} Laplacian order {order_l}");
    }
}

/// The zeroth-order baseline shows its known failure: the variable-mode Morris Laplacian errs by
/// 286 % (relative L2) in the interface bands, where the high-order one stays at 0.70 %.
#[test]
fn zeroth_order_fails_at_the_interface() {
    let particles = band_particles(0.01, 0.005);
    let f = TestFunction::DEFAULT;
    let band = |_x: f64, y: f64| {
        let w = 2.0 * 1.3 * 0.01;
        in_square(_x, y) && ((y - 0.25).abs() < w || (y - 0.75).abs() < w)
    };
    let settings = OperatorSettings::default();
    let zeroth = benchmark_fields(
        &particles,
        &f,
        MrMode::Variable,
        OperatorOrder::Zeroth,
        &settings,
    );
    let high = benchmark_fields(
        &particles,
        &f,
        MrMode::Variable,
        OperatorOrder::Second,
        &settings,
    );
    let (ez, _) = relative_errors(&particles, &zeroth.lap, &zeroth.exact_lap, band);
    let (eh, _) = relative_errors(&particles, &high.lap, &high.exact_lap, band);
    // The README's table (and c_examples/discretization.c): band L2 2.858 (zeroth) and
    // 6.957e-3 (high order), measured the same here; bounds 5 % either side of the zeroth
    // order's and 5 % above the high order's.
    assert!(
        (ez / 2.858 - 1.0).abs() <= 0.05,
        "zeroth-order interface Laplacian error {ez}"
    );
    assert!(
        eh <= 1.05 * 6.957e-3,
        "high-order interface Laplacian error {eh}"
    );
}

/// The weight V_j |W'| / r is more accurate than the paper's weight (docs/method.md): the
/// relative L2 errors over the square drop by 16.5 % (fixed) and 14.8 % (variable) for dG/dx,
/// 9.8 % and 13.3 % for lap G; each within 2 percentage points of that.
#[test]
fn over_r_weight_is_more_accurate() {
    let particles = band_particles(0.01, 0.005);
    let f = TestFunction::DEFAULT;
    let paper = OperatorSettings::default();
    let mut over_r = paper;
    over_r.weight = TaylorWeight::OverR;
    for (mode, gain_g, gain_l) in [
        (MrMode::Fixed, 0.165, 0.098),
        (MrMode::Variable, 0.148, 0.133),
    ] {
        let (gp, lp) = benchmark_errors(&particles, &f, mode, OperatorOrder::Second, &paper);
        let (go, lo) = benchmark_errors(&particles, &f, mode, OperatorOrder::Second, &over_r);
        println!("{mode:?}: paper {gp:.3e}/{lp:.3e}, over r {go:.3e}/{lo:.3e}");
        assert!(
            (1.0 - go / gp - gain_g).abs() <= 0.02 && (1.0 - lo / lp - gain_l).abs() <= 0.02,
            "{mode:?}: over-r {go}/{lo} vs paper {gp}/{lp}"
        );
    }
}

/// Results are bitwise identical whatever the number of threads.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let particles = jittered_band(0.2, 3);
    let f = TestFunction::DEFAULT;
    let n = particles.len();
    let phi: Vec<f64> = (0..n)
        .map(|i| f.value(particles.x()[i], particles.y()[i]))
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut out = vec![0.0; 3 * n];
            evaluate(
                &particles,
                &OperatorSettings::default(),
                MrMode::Hybrid,
                OperatorOrder::Second,
                Derivative::Hessian,
                &phi,
                &mut out,
            )
            .unwrap();
            out
        })
    };
    let one = run(1);
    for threads in [2, 3, 4] {
        let other = run(threads);
        assert!(
            one.iter()
                .zip(&other)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{threads} threads differ from 1"
        );
    }
}

/// Particles with too few neighbours fall back to a lower order, are counted, and give finite
/// values; the well-supported particles stay second order.
#[test]
fn deficient_stencils_fall_back_and_are_counted() {
    let mut pos = Vec::new();
    let mut spacing = Vec::new();
    // A 12 x 12 lattice ...
    for j in 0..12 {
        for i in 0..12 {
            pos.extend([i as f64 * 0.1, j as f64 * 0.1]);
            spacing.push(0.1);
        }
    }
    // ... and, far away, three particles on a line (rank-deficient quadratic fit: first order)
    // and an isolated one (no neighbour: zeroth order, zero derivatives).
    for k in 0..3 {
        pos.extend([10.0 + 0.1 * k as f64, 10.0]);
        spacing.push(0.1);
    }
    pos.extend([-20.0, -20.0]);
    spacing.push(0.1);
    let mut particles = ParticleSet::new();
    particles.add(&pos, &spacing).unwrap();
    let n = particles.len();
    let smoothing = Smoothing::new(particles.spacing(), 1.3).unwrap();
    let mut st = Stencils::new();
    st.build(
        &particles,
        &smoothing,
        MrMode::Variable.derivative_rule(),
        OperatorOrder::Second,
        &OperatorSettings::default(),
    )
    .unwrap();
    let levels = st.levels();
    assert!(levels[..144].iter().all(|&l| l == OperatorOrder::Second));
    assert_eq!(levels[n - 1], OperatorOrder::Zeroth);
    // The three collinear particles cannot fit x-y curvature: their moment matrices in x-y are
    // rank one, so the first-order fit runs along their line.
    for &l in &levels[144..147] {
        assert_eq!(l, OperatorOrder::First);
    }
    let report = st.fallbacks();
    assert_eq!((report.first_order, report.zeroth_order), (3, 1));
    // phi = 2x + 3y: the collinear particles (on a line along x) get the exact d/dx = 2 and no
    // y-derivative (there is no information across their line); the lattice the exact
    // gradient; the isolated particle zero.
    let phi: Vec<f64> = (0..n)
        .map(|i| 2.0 * particles.x()[i] + 3.0 * particles.y()[i])
        .collect();
    let mut grad = vec![0.0; 2 * n];
    st.gradient(&phi, &mut grad);
    assert_eq!(&grad[2 * (n - 1)..], &[0.0, 0.0]);
    for i in 144..147 {
        assert!(
            (grad[2 * i] - 2.0).abs() < 1e-12 && grad[2 * i + 1].abs() < 1e-12,
            "collinear particle {i}: {:?}",
            &grad[2 * i..2 * i + 2]
        );
    }
    for i in 0..144 {
        assert!((grad[2 * i] - 2.0).abs() < 1e-10 && (grad[2 * i + 1] - 3.0).abs() < 1e-10);
    }
    // The same particles requested at first order: the lattice is then first order too, and
    // the linear field still exact.
    st.build(
        &particles,
        &smoothing,
        MrMode::Variable.derivative_rule(),
        OperatorOrder::First,
        &OperatorSettings::default(),
    )
    .unwrap();
    assert!(st.levels()[..147]
        .iter()
        .all(|&l| l == OperatorOrder::First));
    assert_eq!(st.fallbacks().total(), 1);
    st.gradient(&phi, &mut grad);
    for i in 0..144 {
        assert!((grad[2 * i] - 2.0).abs() < 1e-10 && (grad[2 * i + 1] - 3.0).abs() < 1e-10);
    }
}

/// The gradients and Laplacians of several fields in one pass (`Stencils::gradients`,
/// `Stencils::laplacians`) are, bit for bit, each field's `gradient` and `laplacian`, for two
/// and three fields on the jittered band layout.
#[test]
fn several_fields_in_one_pass_are_each_field_alone() {
    let particles = jittered_band(0.2, 5);
    let n = particles.len();
    let smoothing = Smoothing::new(particles.spacing(), 1.3).unwrap();
    let mut st = Stencils::new();
    let rule = MrMode::Hybrid.derivative_rule();
    st.build(
        &particles,
        &smoothing,
        rule,
        OperatorOrder::Second,
        &OperatorSettings::default(),
    )
    .unwrap();
    let fields: Vec<Vec<f64>> = (0..3)
        .map(|f| {
            (0..n)
                .map(|i| (0.7 * particles.x()[i] + 0.3 * f as f64).sin() * particles.y()[i])
                .collect()
        })
        .collect();
    let alone: Vec<(Vec<f64>, Vec<f64>)> = fields
        .iter()
        .map(|phi| {
            let (mut g, mut l) = (vec![0.0; 2 * n], vec![0.0; n]);
            st.gradient(phi, &mut g);
            st.laplacian(phi, &mut l);
            (g, l)
        })
        .collect();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let check = |k: usize, g: &[f64], l: &[f64]| {
        for (f, (ga, la)) in alone.iter().take(k).enumerate() {
            let g_f: Vec<f64> = (0..n)
                .flat_map(|i| [g[2 * (k * i + f)], g[2 * (k * i + f) + 1]])
                .collect();
            let l_f: Vec<f64> = (0..n).map(|i| l[k * i + f]).collect();
            assert_eq!(bits(&g_f), bits(ga), "{k} fields: gradient of field {f}");
            assert_eq!(bits(&l_f), bits(la), "{k} fields: Laplacian of field {f}");
        }
    };
    let (mut g, mut l) = (vec![0.0; 4 * n], vec![0.0; 2 * n]);
    st.gradients([&fields[0], &fields[1]], &mut g);
    st.laplacians([&fields[0], &fields[1]], &mut l);
    check(2, &g, &l);
    let (mut g, mut l) = (vec![0.0; 6 * n], vec![0.0; 3 * n]);
    st.gradients([&fields[0], &fields[1], &fields[2]], &mut g);
    st.laplacians([&fields[0], &fields[1], &fields[2]], &mut l);
    check(3, &g, &l);
}
