//! High-order (Taylor-series consistent) stencils, method.md §3.2.
//!
//! For particle i with length scale s = h_i and neighbour separations x_ij:
//! p_ij = [x/s, y/s, x^2/(2 s^2), x y/s^2, y^2/(2 s^2)], M_i = sum_j omega_ij p_ij p_ij^T and
//! c_ij = omega_ij S^-1 M_i^-1 p_ij with S = diag(s, s, s^2, s^2, s^2). The stencil reproduces
//! every quadratic polynomial exactly where M_i is invertible.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

use super::{zeroth, Coefficients, StencilInput, StencilLevel, TaylorWeight};
use crate::kernel::{dw_dr, dw_dr_over_r};
use crate::neighbours::Neighbour;

type Matrix5 = SMatrix<f64, 5, 5>;
type Vector5 = SVector<f64, 5>;

/// The weight omega_ij of one pair.
#[inline]
fn weight(input: &StencilInput<'_>, i: usize, nb: &Neighbour) -> f64 {
    let h = input.smoothing.pair(input.rule, i, nb.j);
    let d = input.particles.spacing()[nb.j];
    let volume = d * d;
    match input.settings.weight {
        TaylorWeight::Paper => volume * dw_dr(nb.r, h).abs(),
        TaylorWeight::OverR => volume * dw_dr_over_r(nb.r, h).abs(),
    }
}

#[inline]
fn monomials(nb: &Neighbour, inv_s: f64) -> Vector5 {
    let (x, y) = (nb.dx * inv_s, nb.dy * inv_s);
    Vector5::new(x, y, 0.5 * x * x, x * y, 0.5 * y * y)
}

/// 1-norm condition number of a symmetric matrix given its inverse.
#[inline]
fn condition_1<const D: usize>(m: &SMatrix<f64, D, D>, inv: &SMatrix<f64, D, D>) -> f64 {
    let norm1 = |a: &SMatrix<f64, D, D>| {
        (0..D)
            .map(|c| a.column(c).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    norm1(m) * norm1(inv)
}

/// Builds particle i's coefficient row; returns the level reached (lower on fallback) and the
/// condition number of its 5 x 5 moment matrix (infinite when singular).
pub(super) fn build_row(
    input: &StencilInput<'_>,
    i: usize,
    neighbours: &[Neighbour],
    row: &mut [Coefficients],
) -> (StencilLevel, f64) {
    let s = input.smoothing.h()[i];
    let inv_s = 1.0 / s;
    let max_condition = input.settings.max_condition;

    let mut m = Matrix5::zeros();
    for nb in neighbours {
        let p = monomials(nb, inv_s);
        m.syger(weight(input, i, nb), &p, &p, 1.0);
    }
    // syger updates the lower triangle only.
    m.fill_upper_triangle_with_lower_triangle();
    let mut condition = f64::INFINITY;
    if let Some(chol) = m.cholesky() {
        let inv = chol.inverse();
        let cond = condition_1(&m, &inv);
        if cond.is_finite() {
            condition = cond;
        }
        if cond.is_finite() && cond <= max_condition {
            let scale = [inv_s, inv_s, inv_s * inv_s, inv_s * inv_s, inv_s * inv_s];
            for (nb, c) in neighbours.iter().zip(row.iter_mut()) {
                let a = inv * monomials(nb, inv_s) * weight(input, i, nb);
                for k in 0..5 {
                    c[k] = a[k] * scale[k];
                }
            }
            return (StencilLevel::Second, condition);
        }
    }

    // Fallback 1: a linear fit for the gradient, the Morris form for second derivatives.
    let mut m2 = Matrix2::zeros();
    for nb in neighbours {
        let p = Vector2::new(nb.dx * inv_s, nb.dy * inv_s);
        m2.syger(weight(input, i, nb), &p, &p, 1.0);
    }
    m2.fill_upper_triangle_with_lower_triangle();
    if let Some(chol) = m2.cholesky() {
        let inv = chol.inverse();
        let cond = condition_1(&m2, &inv);
        if cond.is_finite() && cond <= max_condition {
            zeroth::build_row(input, i, neighbours, row);
            for (nb, c) in neighbours.iter().zip(row.iter_mut()) {
                let p = Vector2::new(nb.dx * inv_s, nb.dy * inv_s);
                let a = inv * p * weight(input, i, nb);
                c[0] = a[0] * inv_s;
                c[1] = a[1] * inv_s;
            }
            return (StencilLevel::First, condition);
        }
    }

    // Fallback 2: plain SPH (with no neighbours at all, every coefficient is zero).
    zeroth::build_row(input, i, neighbours, row);
    (StencilLevel::Zeroth, condition)
}
