//! Fickian particle shifting (Lind et al. 2012; method.md §4 step 5) and kernel-sum density.
//!
//! grad C_i = sum_j V_j [1 + R (W_ij / W(d_i, h_ij))^n] grad_i W_ij, R = 0.2, n = 4, and the shift
//! dr_i = -D_i grad C_i with D_i = A h_i |u_i| dt, limited to |dr_i| <= 0.1 h_i. An optional
//! second, light term on the pairs' own scale (h_ij = (h_i + h_j)/2) keeps fine particles
//! regular where the main term runs on the wide h_large kernel (see `ShiftingSettings`).

use rayon::prelude::*;

use crate::kernel::{dw_dr_over_r, w};
use crate::mr::{Smoothing, SmoothingRule};
use crate::neighbours::PairVisitor;
use crate::particles::ParticleSet;

/// Settings of particle shifting, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShiftingSettings {
    /// A in D_i = A h_i |u_i| dt (default 2, Skillen et al. 2013); 0 disables shifting.
    pub coefficient: f64,
    /// Smoothing rule of the main term; `None` takes the MR mode's table (method.md §2).
    pub rule: Option<SmoothingRule>,
    /// A_own of a Fickian own-scale term -A_own h_i |u_i| dt grad C_i evaluated with the pair
    /// mean (h_i + h_j)/2, added where the main term runs on h_large while the derivatives use
    /// the pair mean (the hybrid mode). Default 0: it stops fine-particle clumping but, the pair
    /// mean breaking the partition of unity at a resolution interface, it also pushes interface
    /// particles by up to 12 % of their spacing per step on the initial lattice.
    pub own_scale_coefficient: f64,
    /// Largest shift as a fraction of h_i (default 0.1).
    pub max_fraction: f64,
    /// Anti-clumping weight R (default 0.2).
    pub anti_clumping_weight: f64,
    /// Anti-clumping exponent n (default 4).
    pub anti_clumping_exponent: i32,
    /// gamma of the close-pair separation on the particles' own scale: a pair closer than
    /// beta (d_i + d_j)/2 is pushed apart by gamma times the shortfall, shared in proportion to
    /// the partner's volume. Zero on any regular layout (interfaces included), it acts only on
    /// clumping. Used where the main term runs on h_large while the derivatives use the pair mean
    /// (the hybrid mode). Default 0.5.
    pub separation_coefficient: f64,
    /// beta of the close-pair separation (default 0.9).
    pub separation_threshold: f64,
    /// Whether the carried velocity is corrected by its Taylor expansion, u' = u + grad u . dr
    /// (default true, method.md §4 step 5).
    pub correct_velocity: bool,
    /// The speed in D_i = A h_i |u| dt: the particle's own speed (false, Skillen et al. 2013)
    /// or the largest speed of the set (true), which keeps shifting active at stagnation points.
    pub global_speed: bool,
}

impl Default for ShiftingSettings {
    fn default() -> Self {
        Self {
            coefficient: 2.0,
            rule: None,
            own_scale_coefficient: 0.0,
            max_fraction: 0.1,
            anti_clumping_weight: 0.2,
            anti_clumping_exponent: 4,
            separation_coefficient: 0.5,
            separation_threshold: 0.9,
            global_speed: false,
            correct_velocity: true,
        }
    }
}

/// Which terms of the shift [`shifting_terms`] computes besides the concentration gradient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ShiftingTerms {
    /// The own-scale concentration gradient on the pair mean (h_i + h_j)/2.
    pub own_scale: bool,
    /// The close-pair separation displacement.
    pub separation: bool,
}

/// Values per particle written by [`shifting_terms`].
pub const SHIFTING_TERMS_WIDTH: usize = 6;

/// The shifting terms of every particle at the particles' current positions, in one pass over
/// the pairs `pairs` visits for `rule` (pairs out of range contribute zero through the kernel's
/// support). For particle i, `out[6i..6i+6]` receives:
/// - (0, 1) the concentration gradient grad C_i on `rule`;
/// - (2, 3) with `terms.own_scale`, the same on the pair mean (else 0);
/// - (4, 5) with `terms.separation`, the close-pair separation (else 0): for r_ij < beta s_ij,
///   s_ij = (d_i + d_j)/2, particle i moves by -gamma (beta s_ij - r_ij) V_j / (V_i + V_j) along
///   x_ij / r_ij.
///
/// The pair-mean and separation pairs lie within any rule's pairs (h_i + h_j <= 2 h_large, and
/// beta s_ij < h_i + h_j for k >= 1), so one pass serves all three.
pub fn shifting_terms(
    particles: &ParticleSet,
    smoothing: &Smoothing,
    rule: SmoothingRule,
    pairs: &impl PairVisitor,
    settings: &ShiftingSettings,
    terms: ShiftingTerms,
    out: &mut [f64],
) {
    let spacing = particles.spacing();
    let (r_ac, n_ac) = (
        settings.anti_clumping_weight,
        settings.anti_clumping_exponent,
    );
    let (gamma, beta) = (
        settings.separation_coefficient,
        settings.separation_threshold,
    );
    // One gradient term: V_j [1 + R (W_ij / W(d_i, h))^n] grad_i W_ij / x_ij for length h.
    let term = |i: usize, j: usize, r: f64, h: f64, reference: &mut (f64, f64)| -> f64 {
        let wij = w(r, h);
        if wij == 0.0 {
            return 0.0;
        }
        // The reference kernel value depends on the pair only through h.
        if reference.0 != h {
            *reference = (h, w(spacing[i], h));
        }
        let ratio = wij / reference.1;
        let power = if n_ac == 4 {
            let r2 = ratio * ratio;
            r2 * r2
        } else {
            ratio.powi(n_ac)
        };
        // grad_i W_ij = dW/dr (r_i - r_j) / r = -(dW/dr / r) x_ij.
        -spacing[j] * spacing[j] * (1.0 + r_ac * power) * dw_dr_over_r(r, h)
    };
    out.par_chunks_mut(SHIFTING_TERMS_WIDTH)
        .enumerate()
        .for_each(|(i, o)| {
            let mut acc = [0.0; SHIFTING_TERMS_WIDTH];
            let (mut reference, mut own_reference) = ((f64::NAN, 0.0), (f64::NAN, 0.0));
            let vi = spacing[i] * spacing[i];
            pairs.visit(i, |nb| {
                let j = nb.j;
                let f = term(i, j, nb.r, smoothing.pair(rule, i, j), &mut reference);
                acc[0] += f * nb.dx;
                acc[1] += f * nb.dy;
                if terms.own_scale {
                    let h = smoothing.pair(SmoothingRule::PairMean, i, j);
                    let f = term(i, j, nb.r, h, &mut own_reference);
                    acc[2] += f * nb.dx;
                    acc[3] += f * nb.dy;
                }
                if terms.separation {
                    let target = beta * 0.5 * (spacing[i] + spacing[j]);
                    if nb.r < target && nb.r != 0.0 {
                        let vj = spacing[j] * spacing[j];
                        let push = gamma * (target - nb.r) * vj / (vi + vj) / nb.r;
                        acc[4] -= push * nb.dx;
                        acc[5] -= push * nb.dy;
                    }
                }
            });
            o.copy_from_slice(&acc);
        });
}

/// Density by kernel summation rho_i = sum_j m_j W_ij + m_i W(0, h_ii), m = rho0 d^2, at the
/// particles' current positions over the pairs of `pairs`.
pub fn kernel_density(
    particles: &ParticleSet,
    smoothing: &Smoothing,
    rule: SmoothingRule,
    pairs: &impl PairVisitor,
    rho0: f64,
    out: &mut [f64],
) {
    let spacing = particles.spacing();
    out.par_iter_mut().enumerate().for_each(|(i, rho)| {
        let mut sum = spacing[i] * spacing[i] * w(0.0, smoothing.pair(rule, i, i));
        pairs.visit(i, |nb| {
            sum += spacing[nb.j] * spacing[nb.j] * w(nb.r, smoothing.pair(rule, i, nb.j));
        });
        *rho = rho0 * sum;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::{ListPairs, NeighbourList};
    use crate::particles::PeriodicBox;

    fn lattice(n: usize, d: f64) -> ParticleSet {
        let mut pos = Vec::new();
        for j in 0..n {
            for i in 0..n {
                pos.extend([(i as f64 + 0.5) * d, (j as f64 + 0.5) * d]);
            }
        }
        let mut p = ParticleSet::new();
        p.add(&pos, &vec![d; n * n]).unwrap();
        let l = n as f64 * d;
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [l, l]).unwrap()));
        p
    }

    /// On a periodic lattice the concentration gradient vanishes and the kernel-sum density is
    /// rho0 within the kernel's quadrature error; a displaced particle is pushed back.
    #[test]
    fn lattice_is_a_fixed_point_and_displacement_is_restored() {
        let mut p = lattice(20, 0.05);
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut nl = NeighbourList::new();
        nl.build(&p, &s, SmoothingRule::PairMean).unwrap();
        let settings = ShiftingSettings::default();
        let mut g = vec![0.0; 6 * 400];
        let all = ShiftingTerms {
            own_scale: true,
            separation: true,
        };
        let pairs = ListPairs {
            list: &nl,
            particles: &p,
        };
        shifting_terms(
            &p,
            &s,
            SmoothingRule::PairMean,
            &pairs,
            &settings,
            all,
            &mut g,
        );
        assert!(
            g.iter().all(|v| v.abs() < 1e-9),
            "lattice gradient and separation not zero"
        );
        let mut rho = vec![0.0; 400];
        kernel_density(
            &p,
            &s,
            SmoothingRule::PairMean,
            &ListPairs {
                list: &nl,
                particles: &p,
            },
            1000.0,
            &mut rho,
        );
        // Independent reference: the kernel summed over the infinite lattice (about 1 % above
        // rho0 for Wendland C2 at k = 1.3).
        let (d, h) = (0.05, 1.3 * 0.05);
        let mut lattice_sum = 0.0;
        for a in -10i32..=10 {
            for b in -10i32..=10 {
                lattice_sum += d * d * w(d * f64::from(a * a + b * b).sqrt(), h);
            }
        }
        let expected = 1000.0 * lattice_sum;
        assert!((expected / 1000.0 - 1.0).abs() < 0.02);
        assert!(
            rho.iter().all(|r| (r - expected).abs() < 1e-9 * expected),
            "density {} vs {expected}",
            rho[0]
        );
        // Move particle 210 towards +x: its gradient points to +x (denser there), so the shift
        // -D grad C moves it back.
        p.positions_mut().0[210] += 0.01;
        let pairs = ListPairs {
            list: &nl,
            particles: &p,
        };
        shifting_terms(
            &p,
            &s,
            SmoothingRule::PairMean,
            &pairs,
            &settings,
            all,
            &mut g,
        );
        let gi = &g[6 * 210..6 * 211];
        assert!(gi[0] > 0.0 && gi[1].abs() < 1e-9);
        // On the pair mean (the rule of these pairs) the own-scale term is the main one.
        assert_eq!((gi[0], gi[1]), (gi[2], gi[3]));
        // 0.01 towards a neighbour at 0.05 leaves 0.04 < 0.9 * 0.05: particle 211 pushes back
        // by gamma (0.045 - 0.04) / 2 = 1.25e-3 (equal volumes).
        assert!(
            (gi[4] + 0.5 * 0.005 / 2.0).abs() < 1e-12,
            "separation {}",
            gi[4]
        );
        assert!(gi[5].abs() < 1e-12);
    }
}
