//! Kernel sums over neighbours: the kernel-sum density (docs/method.md, "Particles and kernel").

use rayon::prelude::*;

use crate::kernel::w;
use crate::mr::{Smoothing, SmoothingRule};
use crate::neighbours::PairVisitor;
use crate::particles::ParticleSet;
use crate::space::Space;

/// Density by kernel summation rho_i = sum_j m_j W_ij + m_i W(0, h_ii), m = rho0 d^D, at the
/// particles' current positions over the pairs of `pairs`.
pub fn kernel_density<S: Space>(
    particles: &ParticleSet<S>,
    smoothing: &Smoothing,
    rule: SmoothingRule,
    pairs: &impl PairVisitor<S>,
    rho0: f64,
    out: &mut [f64],
) {
    let spacing = particles.spacing();
    out.par_iter_mut().enumerate().for_each(|(i, rho)| {
        let mut sum = S::volume(spacing[i]) * w::<S>(0.0, smoothing.pair(rule, i, i));
        pairs.visit(i, |nb| {
            sum += S::volume(spacing[nb.j]) * w::<S>(nb.r, smoothing.pair(rule, i, nb.j));
        });
        *rho = rho0 * sum;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::{ListPairs, NeighbourList};
    use crate::particles::PeriodicBox;

    /// On a periodic lattice the kernel-sum density is the kernel summed over the infinite
    /// lattice (an independent sum), 1.05 % above rho0 for Wendland C2 at k = 1.3.
    #[test]
    fn lattice_density_is_the_lattice_sum() {
        let (n, d) = (20, 0.05);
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
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut nl = NeighbourList::new();
        nl.build(&p, &s, SmoothingRule::PairMean).unwrap();
        let mut rho = vec![0.0; n * n];
        let pairs = ListPairs {
            list: &nl,
            particles: &p,
        };
        kernel_density(&p, &s, SmoothingRule::PairMean, &pairs, 1000.0, &mut rho);
        let h = 1.3 * d;
        let mut lattice_sum = 0.0;
        for a in -10i32..=10 {
            for b in -10i32..=10 {
                lattice_sum +=
                    d * d * w::<crate::space::D2>(d * f64::from(a * a + b * b).sqrt(), h);
            }
        }
        let expected = 1000.0 * lattice_sum;
        // Measured 1.047 % above rho0 (bound: 1.0 to 1.1 %), and the kernel sum equal to the
        // lattice sum within 1.6e-15 (bound 1e-13).
        assert!(
            (0.010..=0.011).contains(&(expected / 1000.0 - 1.0)),
            "lattice sum {expected}"
        );
        assert!(
            rho.iter().all(|r| (r - expected).abs() <= 1e-13 * expected),
            "density {} vs {expected}",
            rho[0]
        );
    }
}
