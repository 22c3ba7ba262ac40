//! Zeroth-order (standard SPH) stencils, docs/method.md, "Zeroth-order operators".
//!
//! ```text
//! gradient:  <grad phi>_i = sum_j V_j phi_ij W'_ij (r_i - r_j) / r
//! Laplacian: <lap phi>_i  = 2 sum_j V_j (phi_i - phi_j) W'_ij / r  (Morris)
//! ```
//! with phi_ij = phi_j - phi_i. The Laplacian weight is stored split evenly on the D diagonal
//! second derivatives (zero on the mixed ones) so that their sum is the Morris coefficient.

use super::StencilInput;
use crate::kernel::dw_dr_over_r;
use crate::neighbours::Neighbour;
use crate::space::Space;

/// Fills particle i's coefficient row with the kernel-gradient and Morris weights.
pub(super) fn build_row<S: Space>(
    input: &StencilInput<'_, S>,
    i: usize,
    neighbours: &[Neighbour<S>],
    row: &mut [S::Coeffs],
) {
    let spacing = input.particles.spacing();
    // The Morris weight split evenly on the D diagonal entries.
    let share = 1.0 / S::D as f64;
    for (nb, c) in neighbours.iter().zip(row.iter_mut()) {
        let h = input.smoothing.pair(input.rule, i, nb.j);
        let volume = S::volume(spacing[nb.j]);
        // dW/dr / r stays finite at r = 0, where the separation (and so the gradient term) vanishes.
        let f = volume * dw_dr_over_r::<S>(nb.r, h);
        let lap = -2.0 * f;
        *c = S::Coeffs::default();
        for d in 0..S::D {
            c[d] = -f * nb.dx[d];
        }
        for &k in S::LAPLACIAN {
            c[k] = share * lap;
        }
    }
}
