//! High-order (Taylor-series consistent) stencils, docs/method.md ("High-order operators").
//!
//! For particle i with length scale s = h_i and neighbour separations x_ij the scaled monomials
//! are p_ij = [x/s, y/s, x^2/(2 s^2), x y/s^2, y^2/(2 s^2)] in 2-D and
//! [x/s, y/s, z/s, x^2/(2 s^2), y^2/(2 s^2), z^2/(2 s^2), xy/s^2, xz/s^2, yz/s^2] in 3-D
//! ([`Space::monomials`]); M_i = sum_j omega_ij p_ij p_ij^T and c_ij = omega_ij S^-1 M_i^-1 p_ij
//! with S = diag(s, ..., s^2, ...). The stencil reproduces every quadratic polynomial exactly
//! where M_i is invertible.

use super::{zeroth, OperatorOrder, StencilInput, TaylorWeight};
use crate::kernel::SUPPORT_RADIUS;
use crate::neighbours::{Neighbour, PairVisitor};
use crate::space::Space;

/// The weight omega_ij of one pair (dW/dr written with one division).
#[inline]
fn weight<S: Space>(input: &StencilInput<'_, S>, i: usize, nb: &Neighbour<S>) -> f64 {
    let h = input.smoothing.pair(input.rule, i, nb.j);
    let volume = S::volume(input.particles.spacing()[nb.j]);
    let inv_h = 1.0 / h;
    let q = nb.r * inv_h;
    if q >= SUPPORT_RADIUS {
        return 0.0;
    }
    let t = 1.0 - 0.5 * q;
    let dw = S::gradient_factor_inv(inv_h) * t * t * t;
    match input.settings.weight {
        // |dW/dr| = alpha' / h^(D+1) q t^3; |dW/dr| / r = alpha' / h^(D+2) t^3.
        TaylorWeight::Paper => volume * dw * q,
        TaylorWeight::OverR => volume * dw * inv_h,
    }
}

/// Builds particle i's coefficient row at `order` (first or second); returns the order reached
/// (lower on fallback) and the condition number of its moment matrix (the NCOEF x NCOEF one when
/// the second order was requested; infinite when singular).
pub(super) fn build_row<S: Space>(
    input: &StencilInput<'_, S>,
    i: usize,
    neighbours: &[Neighbour<S>],
    row: &mut [S::Coeffs],
    order: OperatorOrder,
) -> (OperatorOrder, f64) {
    let s = input.smoothing.h()[i];
    let inv_s = 1.0 / s;
    let max_condition = input.settings.max_condition;
    let mut condition = f64::INFINITY;
    if order == OperatorOrder::Second {
        // The weights are kept in the row (first coefficient) until the coefficients replace
        // them.
        let mut moments = S::moments_zero();
        for (nb, c) in neighbours.iter().zip(row.iter_mut()) {
            let w = weight(input, i, nb);
            c[0] = w;
            S::moments_add(&mut moments, w, &S::monomials(&nb.dx, inv_s));
        }
        if let Some((inv, cond)) = S::moments_inverse(&moments) {
            if cond.is_finite() {
                condition = cond;
            }
            if cond.is_finite() && cond <= max_condition {
                let scale = S::coefficient_scales(inv_s);
                for (nb, c) in neighbours.iter().zip(row.iter_mut()) {
                    let a = S::moments_apply(&inv, &S::monomials(&nb.dx, inv_s), c[0]);
                    for k in 0..S::NCOEF {
                        c[k] = a[k] * scale[k];
                    }
                }
                return (OperatorOrder::Second, condition);
            }
        }
    }
    // Fallback 1 (or the order requested): a linear fit for the gradient, the Morris form for
    // second derivatives.
    if let Some(cond) = first_order_row(input, i, neighbours, row, inv_s) {
        if order == OperatorOrder::First {
            condition = cond;
        }
        return (OperatorOrder::First, condition);
    }
    // Fallback 2: plain SPH (with no neighbours at all, every coefficient is zero).
    zeroth::build_row(input, i, neighbours, row);
    (OperatorOrder::Zeroth, condition)
}

/// The first-order row: Morris second derivatives and the linear fit's gradient
/// c_ij = omega_ij M1^-1 p_ij / s with M1 = sum_j omega_ij p_ij p_ij^T (p_ij = x_ij / s). Where
/// M1 is singular (collinear or, in 3-D, coplanar neighbours) or too ill-conditioned, the fit is
/// made along its principal direction t (M1^-1 replaced by t t^T / lambda_max): exact along the
/// line, zero across it. Returns the condition number of M1 (infinite on the rank-one fit), or
/// None when there is no direction to fit (no neighbour).
#[cold]
#[inline(never)]
fn first_order_row<S: Space>(
    input: &StencilInput<'_, S>,
    i: usize,
    neighbours: &[Neighbour<S>],
    row: &mut [S::Coeffs],
    inv_s: f64,
) -> Option<f64> {
    let max_condition = input.settings.max_condition;
    let mut m1 = S::linear_zero();
    for nb in neighbours {
        let p = S::vector(|d| nb.dx[d] * inv_s);
        S::linear_add(&mut m1, weight(input, i, nb), &p);
    }
    let (inv, cond) = S::linear_inverse(&m1, max_condition)?;
    zeroth::build_row(input, i, neighbours, row);
    for (nb, c) in neighbours.iter().zip(row.iter_mut()) {
        let p = S::vector(|d| nb.dx[d] * inv_s);
        let a = S::linear_apply(&inv, &p, weight(input, i, nb));
        for d in 0..S::D {
            c[d] = a[d] * inv_s;
        }
    }
    Some(cond)
}

/// A particle's Taylor fit of several fields at once, without storing a stencil: the moment
/// matrix M_i and the moments b_f = sum_j omega_ij p_ij (phi_f,j - phi_f,i) are summed while the
/// neighbours are visited, and the derivatives of each field are S^-1 M_i^-1 b_f. This is the
/// stored stencil applied to the fields (the same sums in another order). Where M_i is
/// deficient the neighbours are visited again into `scratch` and the stored-stencil fallback of
/// [`build_row`] decides, so both paths agree on every level.
///
/// `pairs` visits the neighbours of i. Returns, per field, the derivatives in the order of a
/// coefficient row, with the level and condition number.
#[allow(clippy::type_complexity)]
pub(super) fn fit_fields<S: Space, const F: usize, V: PairVisitor<S>>(
    input: &StencilInput<'_, S>,
    i: usize,
    fields: [&[f64]; F],
    pairs: &V,
    scratch: &mut (Vec<Neighbour<S>>, Vec<S::Coeffs>),
) -> ([S::Coeffs; F], OperatorOrder, f64) {
    let s = input.smoothing.h()[i];
    let inv_s = 1.0 / s;
    let mut moments = S::moments_zero();
    let mut b = [S::Coeffs::default(); F];
    let at_i = fields.map(|f| f[i]);
    pairs.visit(i, |nb: Neighbour<S>| {
        let p = S::monomials(&nb.dx, inv_s);
        let w = weight(input, i, &nb);
        S::moments_add(&mut moments, w, &p);
        for f in 0..F {
            let wd = w * (fields[f][nb.j] - at_i[f]);
            for k in 0..S::NCOEF {
                b[f][k] += wd * p[k];
            }
        }
    });
    if let Some((inv, cond)) = S::moments_inverse(&moments) {
        if cond.is_finite() && cond <= input.settings.max_condition {
            let scale = S::coefficient_scales(inv_s);
            let out = b.map(|bf| {
                let mut x = S::moments_solve(&inv, &bf);
                for k in 0..S::NCOEF {
                    x[k] *= scale[k];
                }
                x
            });
            return (out, OperatorOrder::Second, cond);
        }
    }
    deficient_fit(input, i, fields, at_i, pairs, scratch)
}

/// The deficient case of [`fit_fields`]: the stored-stencil path (with its fallbacks) on the
/// collected neighbours. Rare, so kept out of the hot path.
#[cold]
#[inline(never)]
#[allow(clippy::type_complexity)]
fn deficient_fit<S: Space, const F: usize, V: PairVisitor<S>>(
    input: &StencilInput<'_, S>,
    i: usize,
    fields: [&[f64]; F],
    at_i: [f64; F],
    pairs: &V,
    (neighbours, row): &mut (Vec<Neighbour<S>>, Vec<S::Coeffs>),
) -> ([S::Coeffs; F], OperatorOrder, f64) {
    neighbours.clear();
    pairs.visit(i, |nb: Neighbour<S>| neighbours.push(nb));
    row.clear();
    row.resize(neighbours.len(), S::Coeffs::default());
    let (level, condition) = build_row(input, i, neighbours, row, OperatorOrder::Second);
    let out = std::array::from_fn(|f| {
        let mut acc = S::Coeffs::default();
        for (nb, c) in neighbours.iter().zip(row.iter()) {
            let d = fields[f][nb.j] - at_i[f];
            for k in 0..S::NCOEF {
                acc[k] += c[k] * d;
            }
        }
        acc
    });
    (out, level, condition)
}
