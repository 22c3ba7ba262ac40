//! High-order (Taylor-series consistent) stencils, docs/method.md ("High-order operators").
//!
//! For particle i with length scale s = h_i and neighbour separations x_ij the scaled monomials
//! are p_ij = [x/s, y/s, x^2/(2 s^2), x y/s^2, y^2/(2 s^2)] in 2-D and
//! [x/s, y/s, z/s, x^2/(2 s^2), y^2/(2 s^2), z^2/(2 s^2), xy/s^2, xz/s^2, yz/s^2] in 3-D
//! ([`Space::monomials`]); M_i = sum_j omega_ij p_ij p_ij^T and c_ij = omega_ij S^-1 M_i^-1 p_ij
//! with S = diag(s, ..., s^2, ...). The stencil reproduces every quadratic polynomial exactly
//! where M_i is invertible.
//!
//! The second-order fit works on a particle's neighbours laid out in columns
//! ([`FitScratch`]): the weights, each monomial and each field difference as one contiguous
//! array, so that every sum over the pairs is a dot product of two columns. The dot products
//! keep [`LANES`] partial sums, added in a fixed order at the end: the compiler vectorises them
//! at any vector width, and the result does not depend on the width or on the threads.

use super::{zeroth, OperatorOrder, StencilInput, TaylorWeight};
use crate::kernel::SUPPORT_RADIUS;
use crate::mr::SmoothingRule;
use crate::neighbours::{Neighbour, PairVisitor};
use crate::space::Space;

/// Partial sums per dot product of the batched fit.
pub(super) const LANES: usize = 4;

/// The dot product of two columns whose length is a multiple of [`LANES`], with [`LANES`]
/// partial sums added pairwise at the end (a fixed order).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    debug_assert_eq!(a.len() % LANES, 0);
    let mut acc = [0.0; LANES];
    for (x, y) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// One particle's neighbours in columns for the second-order fit, padded with zero weights to
/// a multiple of [`LANES`]; reused from particle to particle (no allocation once grown).
#[derive(Debug, Clone, Default)]
pub(crate) struct FitScratch<S: Space> {
    /// The neighbours of the particle being fitted.
    pub neighbours: Vec<Neighbour<S>>,
    /// Full coefficient rows (the fallbacks, the stored stencils).
    pub row: Vec<S::Coeffs>,
    /// Column length: the neighbour count rounded up to a multiple of [`LANES`].
    stride: usize,
    /// omega_ij.
    w: Vec<f64>,
    /// The scaled monomials p_ij, NCOEF columns.
    p: Vec<f64>,
    /// omega_ij p_ij, NCOEF columns.
    wp: Vec<f64>,
    /// Field differences phi_j - phi_i (one column per field), or coefficient columns.
    extra: Vec<f64>,
}

impl<S: Space> FitScratch<S> {
    /// Monomial column `a`.
    #[inline]
    fn p(&self, a: usize) -> &[f64] {
        &self.p[a * self.stride..(a + 1) * self.stride]
    }

    /// Weighted monomial column `a`.
    #[inline]
    fn wp(&self, a: usize) -> &[f64] {
        &self.wp[a * self.stride..(a + 1) * self.stride]
    }

    /// Extra column `f`.
    #[inline]
    fn extra(&self, f: usize) -> &[f64] {
        &self.extra[f * self.stride..(f + 1) * self.stride]
    }

    /// Fills the weight and monomial columns from `self.neighbours` (particle i, scale 1/s) and
    /// sizes `extra` for `extra_columns` columns (zeroed).
    fn load(&mut self, input: &StencilInput<'_, S>, i: usize, inv_s: f64, extra_columns: usize) {
        let n = self.neighbours.len();
        let stride = n.next_multiple_of(LANES);
        self.stride = stride;
        // Every entry below n is written; only the padding is zeroed (the buffers only grow).
        grow(&mut self.w, stride);
        weights(input, i, &self.neighbours, &mut self.w[..n]);
        self.w[n..stride].fill(0.0);
        grow(&mut self.p, S::NCOEF * stride);
        grow(&mut self.wp, S::NCOEF * stride);
        for (k, nb) in self.neighbours.iter().enumerate() {
            let m = S::monomials(&nb.dx, inv_s);
            let w = self.w[k];
            for a in 0..S::NCOEF {
                self.p[a * stride + k] = m[a];
                self.wp[a * stride + k] = w * m[a];
            }
        }
        for a in 0..S::NCOEF {
            self.p[a * stride + n..(a + 1) * stride].fill(0.0);
            self.wp[a * stride + n..(a + 1) * stride].fill(0.0);
        }
        grow(&mut self.extra, extra_columns * stride);
        for f in 0..extra_columns {
            self.extra[f * stride + n..(f + 1) * stride].fill(0.0);
        }
    }

    /// The moment matrix M_i of the loaded columns.
    #[inline]
    fn moments(&self) -> S::Moments {
        S::moments_from(|a, b| dot(self.wp(a), self.p(b)))
    }
}

/// Makes `v` at least `len` long (new entries zero; old ones are left as they are).
#[inline]
fn grow(v: &mut Vec<f64>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// The weights omega_ij of particle i's neighbours (dW/dr written with one division per pair,
/// none for the one length of the large rule).
fn weights<S: Space>(
    input: &StencilInput<'_, S>,
    i: usize,
    neighbours: &[Neighbour<S>],
    out: &mut [f64],
) {
    let spacing = input.particles.spacing();
    let paper = input.settings.weight == TaylorWeight::Paper;
    let one = |nb: &Neighbour<S>, inv_h: f64, factor: f64| {
        let volume = S::volume(spacing[nb.j]);
        let q = nb.r * inv_h;
        if q >= SUPPORT_RADIUS {
            return 0.0;
        }
        let t = 1.0 - 0.5 * q;
        let dw = factor * t * t * t;
        // |dW/dr| = alpha' / h^(D+1) q t^3; |dW/dr| / r = alpha' / h^(D+2) t^3.
        if paper {
            volume * dw * q
        } else {
            volume * dw * inv_h
        }
    };
    match input.rule {
        SmoothingRule::Large => {
            let inv_h = 1.0 / input.smoothing.h_large();
            let factor = S::gradient_factor_inv(inv_h);
            for (nb, w) in neighbours.iter().zip(out.iter_mut()) {
                *w = one(nb, inv_h, factor);
            }
        }
        SmoothingRule::PairMean => {
            for (nb, w) in neighbours.iter().zip(out.iter_mut()) {
                let inv_h = 1.0 / input.smoothing.pair(SmoothingRule::PairMean, i, nb.j);
                *w = one(nb, inv_h, S::gradient_factor_inv(inv_h));
            }
        }
    }
}

/// The weight omega_ij of one pair (the fallbacks' scalar form of [`weights`]).
#[inline]
fn weight<S: Space>(input: &StencilInput<'_, S>, i: usize, nb: &Neighbour<S>) -> f64 {
    let mut w = [0.0];
    weights(input, i, std::slice::from_ref(nb), &mut w);
    w[0]
}

/// Builds particle i's coefficient row for `scratch.neighbours` into `scratch.row` at `order`
/// (first or second); returns the order reached (lower on fallback) and the condition number of
/// its moment matrix (the NCOEF x NCOEF one when the second order was requested; infinite when
/// singular).
pub(super) fn build_row<S: Space>(
    input: &StencilInput<'_, S>,
    i: usize,
    scratch: &mut FitScratch<S>,
    order: OperatorOrder,
) -> (OperatorOrder, f64) {
    let s = input.smoothing.h()[i];
    let inv_s = 1.0 / s;
    let max_condition = input.settings.max_condition;
    let mut condition = f64::INFINITY;
    let n = scratch.neighbours.len();
    scratch.row.clear();
    scratch.row.resize(n, S::Coeffs::default());
    if order == OperatorOrder::Second {
        scratch.load(input, i, inv_s, S::NCOEF);
        if let Some((inv, cond)) = S::moments_inverse(&scratch.moments()) {
            if cond.is_finite() {
                condition = cond;
            }
            if cond.is_finite() && cond <= max_condition {
                // Coefficient column k: c_jk = S_k omega_ij (M^-1 p_ij)_k.
                let scale = S::coefficient_scales(inv_s);
                let stride = scratch.stride;
                let FitScratch {
                    p, w, extra, row, ..
                } = scratch;
                for k in 0..S::NCOEF {
                    let inv_k = S::inverse_row(&inv, k);
                    let column = &mut extra[k * stride..(k + 1) * stride];
                    for (j, c) in column.iter_mut().enumerate() {
                        let mut acc = inv_k[0] * p[j];
                        for a in 1..S::NCOEF {
                            acc += inv_k[a] * p[a * stride + j];
                        }
                        *c = acc * w[j] * scale[k];
                    }
                }
                for (j, c) in row.iter_mut().enumerate() {
                    for k in 0..S::NCOEF {
                        c[k] = extra[k * stride + j];
                    }
                }
                return (OperatorOrder::Second, condition);
            }
        }
    }
    let (neighbours, row) = (&scratch.neighbours, &mut scratch.row);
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
/// matrix M_i and the moments b_f = sum_j omega_ij p_ij (phi_f,j - phi_f,i) are summed over the
/// neighbours `pairs` visits, and the derivatives of each field are S^-1 M_i^-1 b_f. This is the
/// stored stencil applied to the fields (the same sums in another order). Where M_i is
/// deficient the stored-stencil fallback of [`build_row`] decides, so both paths agree on every
/// level.
///
/// Returns, per field, the derivatives in the order of a coefficient row, with the level and
/// condition number.
#[allow(clippy::type_complexity)]
pub(super) fn fit_fields<S: Space, const F: usize, V: PairVisitor<S>>(
    input: &StencilInput<'_, S>,
    i: usize,
    fields: [&[f64]; F],
    pairs: &V,
    scratch: &mut FitScratch<S>,
) -> ([S::Coeffs; F], OperatorOrder, f64) {
    let s = input.smoothing.h()[i];
    let inv_s = 1.0 / s;
    let at_i = fields.map(|f| f[i]);
    scratch.neighbours.clear();
    pairs.visit(i, |nb: Neighbour<S>| scratch.neighbours.push(nb));
    scratch.load(input, i, inv_s, F);
    let stride = scratch.stride;
    for f in 0..F {
        let column = &mut scratch.extra[f * stride..(f + 1) * stride];
        for (d, nb) in column.iter_mut().zip(&scratch.neighbours) {
            *d = fields[f][nb.j] - at_i[f];
        }
    }
    let moments = scratch.moments();
    if let Some((inv, cond)) = S::moments_inverse(&moments) {
        if cond.is_finite() && cond <= input.settings.max_condition {
            let scale = S::coefficient_scales(inv_s);
            let out = std::array::from_fn(|f| {
                let b = S::coeffs(|a| dot(scratch.wp(a), scratch.extra(f)));
                let mut x = S::moments_solve(&inv, &b);
                for k in 0..S::NCOEF {
                    x[k] *= scale[k];
                }
                x
            });
            return (out, OperatorOrder::Second, cond);
        }
    }
    deficient_fit(input, i, fields, at_i, scratch)
}

/// The deficient case of [`fit_fields`]: the stored-stencil path (with its fallbacks) on the
/// collected neighbours. Rare, so kept out of the hot path.
#[cold]
#[inline(never)]
#[allow(clippy::type_complexity)]
fn deficient_fit<S: Space, const F: usize>(
    input: &StencilInput<'_, S>,
    i: usize,
    fields: [&[f64]; F],
    at_i: [f64; F],
    scratch: &mut FitScratch<S>,
) -> ([S::Coeffs; F], OperatorOrder, f64) {
    let (level, condition) = build_row(input, i, scratch, OperatorOrder::Second);
    let out = std::array::from_fn(|f| {
        let mut acc = S::Coeffs::default();
        for (nb, c) in scratch.neighbours.iter().zip(scratch.row.iter()) {
            let d = fields[f][nb.j] - at_i[f];
            for k in 0..S::NCOEF {
                acc[k] += c[k] * d;
            }
        }
        acc
    });
    (out, level, condition)
}
