//! Zeroth-order (standard SPH) stencils, docs/method.md, "Zeroth-order operators".
//!
//! ```text
//! gradient:  <grad phi>_i = sum_j V_j phi_ij W'_ij (r_i - r_j) / r
//! Laplacian: <lap phi>_i  = 2 sum_j V_j (phi_i - phi_j) W'_ij / r  (Morris)
//! ```
//! with phi_ij = phi_j - phi_i. The Laplacian weight is stored split evenly on d2/dx2 and d2/dy2
//! (zero on d2/dxdy) so that c_xx + c_yy is the Morris coefficient.

use super::{Coefficients, StencilInput};
use crate::kernel::dw_dr_over_r;
use crate::neighbours::Neighbour;

/// Fills particle i's coefficient row with the kernel-gradient and Morris weights.
pub(super) fn build_row(
    input: &StencilInput<'_>,
    i: usize,
    neighbours: &[Neighbour],
    row: &mut [Coefficients],
) {
    let spacing = input.particles.spacing();
    for (nb, c) in neighbours.iter().zip(row.iter_mut()) {
        let h = input.smoothing.pair(input.rule, i, nb.j);
        let volume = spacing[nb.j] * spacing[nb.j];
        // dW/dr / r stays finite at r = 0, where the separation (and so the gradient term) vanishes.
        let f = volume * dw_dr_over_r(nb.r, h);
        let lap = -2.0 * f;
        *c = [-f * nb.dx, -f * nb.dy, 0.5 * lap, 0.0, 0.5 * lap];
    }
}
