//! The differential operators in 3-D against analytic solutions (docs/operators_3d.md): the
//! quadratic patch test, the convergence of the high-order operators on the two-resolution
//! band set, the zeroth-order Laplacian's failure at the interface, and the fallback of a
//! one-layer sheet of particles.

mod common;

use common::Lcg;
use mrisph::{
    evaluate, Derivative, MrMode, OperatorOrder, OperatorSettings, ParticleSet, PeriodicBox,
    Smoothing, Stencils, TaylorWeight, D3,
};

/// The smoothing ratio k = h / d of the default settings.
const K: f64 = 1.3;

/// G(x, y, z) = -(x^3 + y^3 + z^3) + exp(-|r - b|^2 / a^2), a = 0.1, b = (0.5, 0.5, 0.5), with
/// its derivatives written out by hand.
struct G3;
impl G3 {
    const A: f64 = 0.1;
    const B: f64 = 0.5;
    fn r2(p: [f64; 3]) -> f64 {
        p.iter().map(|c| (c - Self::B) * (c - Self::B)).sum()
    }
    fn e(p: [f64; 3]) -> f64 {
        (-Self::r2(p) / (Self::A * Self::A)).exp()
    }
    fn value(p: [f64; 3]) -> f64 {
        -(p[0].powi(3) + p[1].powi(3) + p[2].powi(3)) + Self::e(p)
    }
    fn dx(p: [f64; 3]) -> f64 {
        -3.0 * p[0] * p[0] - 2.0 * (p[0] - Self::B) / (Self::A * Self::A) * Self::e(p)
    }
    fn laplacian(p: [f64; 3]) -> f64 {
        let a2 = Self::A * Self::A;
        -6.0 * (p[0] + p[1] + p[2]) + (4.0 * Self::r2(p) / (a2 * a2) - 6.0 / a2) * Self::e(p)
    }
}

/// A quadratic c0 + c . x + the six second-order terms (xx, yy, zz, xy, xz, yz) with its
/// derivatives.
struct Quadratic([f64; 10]);
impl Quadratic {
    fn value(&self, p: [f64; 3]) -> f64 {
        let c = &self.0;
        let [x, y, z] = p;
        c[0] + c[1] * x
            + c[2] * y
            + c[3] * z
            + c[4] * x * x
            + c[5] * y * y
            + c[6] * z * z
            + c[7] * x * y
            + c[8] * x * z
            + c[9] * y * z
    }
    fn gradient(&self, p: [f64; 3]) -> [f64; 3] {
        let c = &self.0;
        let [x, y, z] = p;
        [
            c[1] + 2.0 * c[4] * x + c[7] * y + c[8] * z,
            c[2] + 2.0 * c[5] * y + c[7] * x + c[9] * z,
            c[3] + 2.0 * c[6] * z + c[8] * x + c[9] * y,
        ]
    }
    /// xx, yy, zz, xy, xz, yz (the order of `Space::HESSIAN`).
    fn hessian(&self) -> [f64; 6] {
        let c = &self.0;
        [2.0 * c[4], 2.0 * c[5], 2.0 * c[6], c[7], c[8], c[9]]
    }
}

/// The centres (i + 1/2) d of the lattice cells of side d that lie in [lo, hi].
fn centres(d: f64, lo: f64, hi: f64) -> Vec<f64> {
    let first = ((lo / d) - 0.5 - 1e-9).ceil() as i64;
    let last = ((hi / d) - 0.5 - 1e-9).ceil() as i64 - 1;
    (first..=last).map(|i| (i as f64 + 0.5) * d).collect()
}

/// The 3-D band layout: coarse particles (1/n) where z < 0.25 or z >= 0.75, fine ones (1/(2n))
/// between, each on its own lattice's cell centres, over [lo, hi]^2 x [0, 1] padded by `pad`.
fn band(n: usize, (lo, hi): (f64, f64), pad: f64) -> (Vec<f64>, Vec<f64>) {
    let d_large = 1.0 / n as f64;
    let (mut pos, mut spacing) = (Vec::new(), Vec::new());
    for (d, want_fine) in [(d_large, false), (0.5 * d_large, true)] {
        let xy = centres(d, lo - pad, hi + pad);
        for &z in &centres(d, -pad, 1.0 + pad) {
            if (0.25..0.75).contains(&z) != want_fine {
                continue;
            }
            for &y in &xy {
                for &x in &xy {
                    pos.extend([x, y, z]);
                    spacing.push(d);
                }
            }
        }
    }
    (pos, spacing)
}

fn set(pos: &[f64], spacing: &[f64]) -> ParticleSet<D3> {
    let mut p = ParticleSet::<D3>::empty();
    p.add(pos, spacing).unwrap();
    p
}

fn point(p: &ParticleSet<D3>, i: usize) -> [f64; 3] {
    let c = p.position(i);
    [c[0], c[1], c[2]]
}

fn max_relative_error(numerical: &[f64], exact: &[f64]) -> f64 {
    let e = numerical
        .iter()
        .zip(exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    e / exact.iter().map(|v| v.abs()).fold(0.0, f64::max)
}

/// Relative L2 (volume-weighted) and max errors over the particles `select` flags.
fn relative_errors(
    p: &ParticleSet<D3>,
    numerical: &[f64],
    exact: &[f64],
    select: &[bool],
) -> (f64, f64) {
    let (mut e2, mut x2, mut emax, mut xmax) = (0.0, 0.0, 0.0f64, 0.0f64);
    for i in (0..p.len()).filter(|&i| select[i]) {
        let v = p.spacing()[i].powi(3);
        let e = numerical[i] - exact[i];
        e2 += v * e * e;
        x2 += v * exact[i] * exact[i];
        emax = emax.max(e.abs());
        xmax = xmax.max(exact[i].abs());
    }
    ((e2 / x2).sqrt(), emax / xmax)
}

fn build(
    p: &ParticleSet<D3>,
    mode: MrMode,
    order: OperatorOrder,
    s: &OperatorSettings,
) -> Stencils<D3> {
    let smoothing = Smoothing::new(p.spacing(), s.smoothing_ratio).unwrap();
    let mut st = Stencils::<D3>::empty();
    st.build(p, &smoothing, mode.derivative_rule(), order, s)
        .unwrap();
    st
}

/// Every quadratic is reproduced to round-off (relative 1e-10; measured at most 1.5e-12) by the
/// high-order gradient, Hessian and Laplacian on a jittered two-resolution band set (spacings
/// 1/8 and 1/16, +-0.2 d), in every MR mode and with both weights: on a padded set through
/// the stencils' application, and on the periodic unit cube through the stencil rows and the
/// minimum-image separations (so that the pairs across the box's faces are checked too).
#[test]
fn patch_test_quadratics_are_exact() {
    let mut rng = Lcg(17);
    let mut worst = 0.0f64;
    let jitter = |pos: &mut [f64], spacing: &[f64], rng: &mut Lcg| {
        for (p, d) in pos.chunks_mut(3).zip(spacing) {
            for c in p {
                *c += (2.0 * rng.next() - 1.0) * 0.2 * d;
            }
        }
    };
    // The padded set (every particle checked, those on its faces with one-sided supports).
    let (mut pos, spacing) = band(8, (0.0, 1.0), 2.0 * K / 8.0);
    jitter(&mut pos, &spacing, &mut rng);
    let open = set(&pos, &spacing);
    // The periodic unit cube.
    let (mut pos, spacing) = band(8, (0.0, 1.0), 0.0);
    jitter(&mut pos, &spacing, &mut rng);
    for c in pos.iter_mut() {
        *c = c.rem_euclid(1.0);
    }
    let mut periodic = set(&pos, &spacing);
    periodic.set_periodic(Some(PeriodicBox::<D3>::new([0.0; 3], [1.0; 3]).unwrap()));
    for (name, particles) in [("open", &open), ("periodic", &periodic)] {
        let n = particles.len();
        for weight in [TaylorWeight::Paper, TaylorWeight::OverR] {
            let mut settings = OperatorSettings::default();
            settings.weight = weight;
            for mode in MrMode::ALL {
                let st = build(particles, mode, OperatorOrder::Second, &settings);
                assert_eq!(st.fallbacks().total(), 0, "no fallback ({name}, {mode:?})");
                for _ in 0..2 {
                    let q = Quadratic(std::array::from_fn(|_| 2.0 * rng.next() - 1.0));
                    let (mut grad, mut hess, mut lap) =
                        (vec![0.0; 3 * n], vec![0.0; 6 * n], vec![0.0; n]);
                    if particles.periodic().is_none() {
                        let phi: Vec<f64> = (0..n).map(|i| q.value(point(particles, i))).collect();
                        st.gradient(&phi, &mut grad);
                        st.hessian(&phi, &mut hess);
                        st.laplacian(&phi, &mut lap);
                    } else {
                        // sum_j c_ij (q(r_i + x_ij) - q(r_i)) with x_ij the minimum image.
                        for i in 0..n {
                            let r = point(particles, i);
                            let (cols, coeffs) = st.row(i);
                            let hessians = st.hessian_row(i);
                            for ((&j, c), hc) in cols.iter().zip(coeffs).zip(hessians) {
                                let dx = particles.separation(i, j as usize);
                                let d = q.value([r[0] + dx[0], r[1] + dx[1], r[2] + dx[2]])
                                    - q.value(r);
                                for a in 0..3 {
                                    grad[3 * i + a] += c[a] * d;
                                }
                                for a in 0..6 {
                                    hess[6 * i + a] += hc[a] * d;
                                }
                                lap[i] += c[3] * d;
                            }
                        }
                    }
                    let exact_grad: Vec<f64> = (0..n)
                        .flat_map(|i| q.gradient(point(particles, i)))
                        .collect();
                    let h = q.hessian();
                    let exact_hess: Vec<f64> = (0..n).flat_map(|_| h).collect();
                    let exact_lap = vec![h[0] + h[1] + h[2]; n];
                    let eg = max_relative_error(&grad, &exact_grad);
                    let eh = max_relative_error(&hess, &exact_hess);
                    // Measured against the size of the terms the Laplacian sums (they may
                    // nearly cancel for random coefficients).
                    let el = max_relative_error(&lap, &exact_lap) * (h[0] + h[1] + h[2]).abs()
                        / (h[0].abs() + h[1].abs() + h[2].abs());
                    let label = format!("{name}, {weight:?}, {mode:?}");
                    worst = worst.max(eg).max(eh).max(el);
                    assert!(eg <= 1e-10, "gradient {eg:e} ({label})");
                    assert!(eh <= 1e-10, "Hessian {eh:e} ({label})");
                    assert!(el <= 1e-10, "Laplacian {el:e} ({label})");
                }
            }
        }
    }
    println!("3-D patch test: worst relative error {worst:.2e}");
}

/// The sub-box band set of the convergence and interface tests at coarse resolution n: the
/// column |x - 0.5|, |y - 0.5| <= HALF through the Gaussian's centre and both interfaces,
/// padded by 2 h_large; returns the particles and the flags of those inside the column and of
/// those in the interface bands |z - 0.25|, |z - 0.75| < 2 h_large.
fn column(n: usize, half: f64) -> (ParticleSet<D3>, Vec<bool>, Vec<bool>) {
    let h_large = K / n as f64;
    let (pos, spacing) = band(n, (0.5 - half, 0.5 + half), 2.0 * h_large);
    let p = set(&pos, &spacing);
    let inside: Vec<bool> = (0..p.len())
        .map(|i| {
            let r = point(&p, i);
            (r[0] - 0.5).abs() <= half && (r[1] - 0.5).abs() <= half && (0.0..=1.0).contains(&r[2])
        })
        .collect();
    let band: Vec<bool> = (0..p.len())
        .map(|i| {
            let z = point(&p, i)[2];
            inside[i] && ((z - 0.25).abs() < 2.0 * h_large || (z - 0.75).abs() < 2.0 * h_large)
        })
        .collect();
    (p, inside, band)
}

/// Half the side of the column of the convergence tests.
const HALF: f64 = 0.03;

/// Relative L2 errors of dG/dx and lap G over the column and over its interface bands, with
/// the stencils built for the column's particles only.
fn column_errors(n: usize, half: f64, mode: MrMode, order: OperatorOrder) -> [f64; 4] {
    let (p, inside, band) = column(n, half);
    let np = p.len();
    let settings = OperatorSettings::default();
    let smoothing = Smoothing::new(p.spacing(), K).unwrap();
    let mut st = Stencils::<D3>::empty();
    st.build_for(
        &p,
        &smoothing,
        mode.derivative_rule(),
        order,
        &settings,
        &inside,
        &[],
        (&[], 0.0),
        false,
    )
    .unwrap();
    assert_eq!(st.fallbacks().total(), 0);
    let phi: Vec<f64> = (0..np).map(|i| G3::value(point(&p, i))).collect();
    let mut grad = vec![0.0; 3 * np];
    let mut lap = vec![0.0; np];
    st.gradient(&phi, &mut grad);
    st.laplacian(&phi, &mut lap);
    let dx: Vec<f64> = grad.chunks(3).map(|g| g[0]).collect();
    let exact_dx: Vec<f64> = (0..np).map(|i| G3::dx(point(&p, i))).collect();
    let exact_lap: Vec<f64> = (0..np).map(|i| G3::laplacian(point(&p, i))).collect();
    [
        relative_errors(&p, &dx, &exact_dx, &inside).0,
        relative_errors(&p, &dx, &exact_dx, &band).0,
        relative_errors(&p, &lap, &exact_lap, &inside).0,
        relative_errors(&p, &lap, &exact_lap, &band).0,
    ]
}

/// Coarse resolutions of the convergence test.
const N1: usize = 48;
const N2: usize = 64;

/// The high-order gradient and Laplacian converge at order >= 1.9 (relative L2 over the
/// column) from n = 48 to n = 64 (14,208 and 24,536 particles), in the fixed and variable modes
/// (the hybrid mode's derivatives are the variable mode's, bitwise: next test). Measured:
/// fixed dG/dx 2.05, lap G 1.94; variable 2.12 and 1.98 (in the interface bands, not asserted:
/// 3.03 / 1.84 fixed, 2.24 / 1.78 variable).
#[test]
fn high_order_operators_converge_at_second_order() {
    for mode in [MrMode::Fixed, MrMode::Variable] {
        let e1 = column_errors(N1, HALF, mode, OperatorOrder::Second);
        let e2 = column_errors(N2, HALF, mode, OperatorOrder::Second);
        let order = |k: usize| (e1[k] / e2[k]).ln() / (N2 as f64 / N1 as f64).ln();
        println!(
            "{mode:?}: dG/dx {:.3e} -> {:.3e} (order {:.2}, band {:.2}); lap G {:.3e} -> {:.3e} (order {:.2}, band {:.2})",
            e1[0], e2[0], order(0), order(1), e1[2], e2[2], order(2), order(3)
        );
        assert!(order(0) >= 1.9, "{mode:?} gradient order {}", order(0));
        assert!(order(2) >= 1.9, "{mode:?} Laplacian order {}", order(2));
    }
}

/// The zeroth-order baseline fails at the interface, as in 2-D: in the interface bands of the
/// column its Laplacian errs by 175 % (variable mode, relative L2 at n = 64; 40.0 % in the fixed
/// mode) and the error grows under refinement (158.5 % and 33.0 % at n = 48; over the whole
/// cube it grows in proportion to n, docs/operators_3d.md), while the high-order Laplacian's
/// stays at 2.1 %. Bounds: 5 % either side of the zeroth order's measured figures,
/// 5 % above the high order's.
#[test]
fn zeroth_order_fails_at_the_interface() {
    for (mode, zeroth_1, zeroth_2, high_2) in [
        (MrMode::Fixed, 0.3303, 0.3999, 2.056e-2),
        (MrMode::Variable, 1.585, 1.750, 2.147e-2),
    ] {
        let z1 = column_errors(N1, HALF, mode, OperatorOrder::Zeroth)[3];
        let z2 = column_errors(N2, HALF, mode, OperatorOrder::Zeroth)[3];
        let h2 = column_errors(N2, HALF, mode, OperatorOrder::Second)[3];
        println!("{mode:?}: zeroth-order lap G band L2 {z1:.4e} (n = {N1}) -> {z2:.4e} (n = {N2}); high order {h2:.4e}");
        assert!(
            (z1 / zeroth_1 - 1.0).abs() <= 0.05,
            "{mode:?} zeroth n = {N1}: {z1}"
        );
        assert!(
            (z2 / zeroth_2 - 1.0).abs() <= 0.05,
            "{mode:?} zeroth n = {N2}: {z2}"
        );
        assert!(
            z2 > z1,
            "{mode:?}: the zeroth-order band error grows under refinement"
        );
        assert!(h2 <= 1.05 * high_2, "{mode:?} high order: {h2}");
    }
}

/// The hybrid mode's derivatives are the variable mode's (both on the pair-mean rule), bitwise.
#[test]
fn hybrid_derivatives_are_the_variable_modes() {
    let (p, _, _) = column(16, HALF);
    let phi: Vec<f64> = (0..p.len()).map(|i| G3::value(point(&p, i))).collect();
    let run = |mode| {
        let mut out = vec![0.0; 6 * p.len()];
        evaluate(
            &p,
            &OperatorSettings::default(),
            mode,
            OperatorOrder::Second,
            Derivative::Hessian,
            &phi,
            &mut out,
        )
        .unwrap();
        out
    };
    let (v, h) = (run(MrMode::Variable), run(MrMode::Hybrid));
    assert!(v.iter().zip(&h).all(|(a, b)| a.to_bits() == b.to_bits()));
}

/// A one-layer sheet of particles (a 12 x 12 lattice on the plane z = 0): every 9 x 9 moment
/// matrix is singular (the z monomials vanish) and so is every 3 x 3 first-order one, so each
/// particle falls back to the first-order fit along its principal direction t, is counted in
/// the [`mrisph::FallbackReport`] (144 first order, worst condition infinite) and gets finite
/// values in every mode and derivative. The fallback gradient of a linear field is its
/// projection t (t . grad phi): no z component and g . grad phi = |g|^2 (measured to 4.7e-16
/// of |grad phi|^2, bound 1e-10).
#[test]
fn one_layer_sheet_falls_back_finitely() {
    let mut pos = Vec::new();
    for j in 0..12 {
        for i in 0..12 {
            pos.extend([i as f64 * 0.1, j as f64 * 0.1, 0.0]);
        }
    }
    let n = pos.len() / 3;
    let p = set(&pos, &vec![0.1; n]);
    let grad_phi = [2.0, 3.0, 5.0];
    let phi: Vec<f64> = (0..n)
        .map(|i| {
            let r = point(&p, i);
            (0..3).map(|a| grad_phi[a] * r[a]).sum()
        })
        .collect();
    let mut worst = 0.0f64;
    for mode in MrMode::ALL {
        let st = build(
            &p,
            mode,
            OperatorOrder::Second,
            &OperatorSettings::default(),
        );
        assert!(st.levels().iter().all(|&l| l == OperatorOrder::First));
        assert!(st.conditions().iter().all(|c| c.is_infinite()));
        for derivative in [
            Derivative::Gradient,
            Derivative::Laplacian,
            Derivative::Hessian,
        ] {
            let mut out = vec![f64::NAN; derivative.width(3) * n];
            let report = evaluate(
                &p,
                &OperatorSettings::default(),
                mode,
                OperatorOrder::Second,
                derivative,
                &phi,
                &mut out,
            )
            .unwrap();
            assert_eq!(
                (report.first_order, report.zeroth_order),
                (n, 0),
                "{mode:?}"
            );
            assert!(report.worst.is_some_and(|(_, c)| c.is_infinite()));
            assert!(out.iter().all(|v| v.is_finite()), "{mode:?} {derivative:?}");
            if derivative == Derivative::Gradient {
                for g in out.chunks(3) {
                    let g2: f64 = g.iter().map(|v| v * v).sum();
                    let gp: f64 = (0..3).map(|a| g[a] * grad_phi[a]).sum();
                    assert!(g2 > 0.0);
                    worst = worst.max((gp - g2).abs() / 38.0).max(g[2].abs());
                }
            }
        }
    }
    println!("one-layer sheet: projection error {worst:.1e}");
    assert!(worst <= 1e-10, "{worst:e}");
}

/// The gradients and Laplacians of the three velocity-like fields in one pass
/// (`Stencils::gradients`, `Stencils::laplacians`) are, bit for bit, each field's `gradient`
/// and `laplacian` on a jittered 3-D band set.
#[test]
fn several_fields_in_one_pass_are_each_field_alone() {
    let (mut pos, spacing) = band(8, (0.0, 1.0), 0.0);
    let mut rng = Lcg(9);
    for (p, d) in pos.chunks_mut(3).zip(&spacing) {
        for c in p.iter_mut() {
            *c += (2.0 * rng.next() - 1.0) * 0.2 * d;
        }
    }
    let p = set(&pos, &spacing);
    let n = p.len();
    let st = build(
        &p,
        MrMode::Hybrid,
        OperatorOrder::Second,
        &OperatorSettings::default(),
    );
    let fields: Vec<Vec<f64>> = (0..3)
        .map(|f| {
            (0..n)
                .map(|i| {
                    let [x, y, z] = point(&p, i);
                    (x + 0.4 * f as f64).cos() * y + z * z
                })
                .collect()
        })
        .collect();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let (mut g, mut l) = (vec![0.0; 9 * n], vec![0.0; 3 * n]);
    st.gradients([&fields[0], &fields[1], &fields[2]], &mut g);
    st.laplacians([&fields[0], &fields[1], &fields[2]], &mut l);
    for (f, phi) in fields.iter().enumerate() {
        let (mut ga, mut la) = (vec![0.0; 3 * n], vec![0.0; n]);
        st.gradient(phi, &mut ga);
        st.laplacian(phi, &mut la);
        let g_f: Vec<f64> = (0..n)
            .flat_map(|i| (0..3).map(move |a| (i, a)))
            .map(|(i, a)| g[3 * (3 * i + f) + a])
            .collect();
        let l_f: Vec<f64> = (0..n).map(|i| l[3 * i + f]).collect();
        assert_eq!(bits(&g_f), bits(&ga), "gradient of field {f}");
        assert_eq!(bits(&l_f), bits(&la), "Laplacian of field {f}");
    }
}
