//! High-order (Taylor-series consistent) stencils, docs/method.md ("High-order operators").
//!
//! For particle i with length scale s = h_i and neighbour separations x_ij the scaled monomials
//! are p_ij = [x/s, y/s, x^2/(2 s^2), x y/s^2, y^2/(2 s^2)] in 2-D and
//! [x/s, y/s, z/s, x^2/(2 s^2), y^2/(2 s^2), z^2/(2 s^2), xy/s^2, xz/s^2, yz/s^2] in 3-D
//! ([`Space::monomials`]); M_i = sum_j omega_ij p_ij p_ij^T and c_ij = omega_ij S^-1 M_i^-1 p_ij
//! with S = diag(s, ..., s^2, ...). The stencil reproduces every quadratic polynomial exactly
//! where M_i is invertible.
//!
//! The second-order fit works on a particle's neighbours laid out in columns, a chunk at a time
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

/// Neighbours per chunk of the batched sums (a multiple of [`LANES`]): one chunk's columns stay
/// in the first-level cache even for the 9 monomials of a wide 3-D row.
const CHUNK: usize = 64;

/// The sums of one particle's second-order fit, chunk by chunk over its neighbours laid out in
/// columns (the weights, each monomial, each weighted monomial, each field difference as one
/// array of a chunk, padded with zeros to a multiple of [`LANES`]); reused from particle to
/// particle (no allocation once grown).
#[derive(Debug, Clone, Default)]
pub(crate) struct FitScratch<S: Space> {
    /// The neighbours of the particle being fitted.
    pub neighbours: Vec<Neighbour<S>>,
    /// Full coefficient rows (the fallbacks, the stored stencils).
    pub row: Vec<S::Coeffs>,
    /// omega_ij of every neighbour.
    w: Vec<f64>,
    /// The distances r_ij of every neighbour (the weights' input column).
    r: Vec<f64>,
    /// The volumes V_j of every neighbour (the weights' input column).
    volume: Vec<f64>,
    /// The pair lengths h_ij of every neighbour under the pair-mean rule.
    pair_h: Vec<f64>,
    /// The chunk's separations x_ij, D columns of [`CHUNK`].
    x: Vec<f64>,
    /// The chunk's scaled monomials p_ij, NCOEF columns of [`CHUNK`].
    p: Vec<f64>,
    /// The chunk's omega_ij p_ij, NCOEF columns of [`CHUNK`].
    wp: Vec<f64>,
    /// The chunk's field differences phi_j - phi_i, one column of [`CHUNK`] per field.
    d: Vec<f64>,
    /// The lanes of the moment sums (the packed lower triangle of M_i).
    moment_lanes: Vec<[f64; LANES]>,
    /// The lanes of the field moments b_f (NCOEF per field).
    field_lanes: Vec<[f64; LANES]>,
}

/// Sums side by side in [`add_lanes_group`]: with the x column, six 4-lane accumulators and a
/// loaded column fit in the 16 vector registers of x86-64 (AVX2) and of AArch64's lower half.
const GROUP: usize = 6;

/// acc[g][l] += x[k] ys[g][k] over the k of lane l, for the first G of GROUP sums at once
/// (each sum's additions in the order of k: lane l adds k = l, l + LANES, ...).
#[inline(always)]
fn add_lanes_group<const G: usize>(
    acc: &mut [[f64; LANES]; GROUP],
    x: &[f64],
    ys: &[&[f64]; GROUP],
) {
    let n = x.len();
    debug_assert_eq!(n % LANES, 0);
    let ys: [&[f64]; G] = std::array::from_fn(|g| &ys[g][..n]);
    let mut local: [[f64; LANES]; G] = std::array::from_fn(|g| acc[g]);
    for k in (0..n).step_by(LANES) {
        let xv = &x[k..k + LANES];
        for g in 0..G {
            let yv = &ys[g][k..k + LANES];
            for l in 0..LANES {
                local[g][l] += xv[l] * yv[l];
            }
        }
    }
    acc[..G].copy_from_slice(&local);
}

/// The lanes of a sum added in a fixed order.
#[inline(always)]
fn reduce(acc: &[f64; LANES]) -> f64 {
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

impl<S: Space> FitScratch<S> {
    /// The weights of `self.neighbours` (particle i) into `self.w`: the distances, volumes and
    /// (pair-mean rule) pair lengths gathered into columns first, the weights then computed
    /// over the columns by [`weight_columns`].
    fn load_weights(&mut self, input: &StencilInput<'_, S>, i: usize) {
        let n = self.neighbours.len();
        for column in [&mut self.w, &mut self.r, &mut self.volume, &mut self.pair_h] {
            grow(column, n);
        }
        let spacing = input.particles.spacing();
        let (r, volume) = (&mut self.r[..n], &mut self.volume[..n]);
        for ((r, volume), nb) in r.iter_mut().zip(volume.iter_mut()).zip(&self.neighbours) {
            *r = nb.r;
            *volume = S::volume(spacing[nb.j]);
        }
        let length = match input.rule {
            SmoothingRule::Large => PairLength::Large(input.smoothing.h_large()),
            SmoothingRule::PairMean => {
                let pair_h = &mut self.pair_h[..n];
                for (h, nb) in pair_h.iter_mut().zip(&self.neighbours) {
                    *h = input.smoothing.pair(SmoothingRule::PairMean, i, nb.j);
                }
                PairLength::Columns(&self.pair_h[..n])
            }
        };
        let paper = input.settings.weight == TaylorWeight::Paper;
        weight_columns::<S>(
            paper,
            length,
            &self.r[..n],
            &self.volume[..n],
            &mut self.w[..n],
        );
    }

    /// The moment matrix M_i and, for the `F` fields, the moments b_f of `self.neighbours`
    /// (weights loaded), summed chunk by chunk with [`LANES`] partial sums each.
    ///
    /// On x86-64 CPUs with AVX2 the same code is compiled a second time for it and chosen at
    /// run time: the four lanes are one 256-bit register instead of two 128-bit ones, with the
    /// same operations in the same order (no fused multiply-add), so the result has the same
    /// bits on every x86-64 CPU.
    fn sums<const F: usize>(
        &mut self,
        inv_s: f64,
        fields: [&[f64]; F],
        at_i: [f64; F],
    ) -> (S::Moments, [S::Coeffs; F]) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above), all `sums_avx2` requires.
            #[allow(unsafe_code)]
            return unsafe { self.sums_avx2(inv_s, fields, at_i) };
        }
        self.sums_portable(inv_s, fields, at_i)
    }

    /// [`FitScratch::sums`] compiled for AVX2 (to be called only where the CPU has it).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn sums_avx2<const F: usize>(
        &mut self,
        inv_s: f64,
        fields: [&[f64]; F],
        at_i: [f64; F],
    ) -> (S::Moments, [S::Coeffs; F]) {
        self.sums_portable(inv_s, fields, at_i)
    }

    /// The body of [`FitScratch::sums`], inlined into each compiled version.
    #[inline(always)]
    fn sums_portable<const F: usize>(
        &mut self,
        inv_s: f64,
        fields: [&[f64]; F],
        at_i: [f64; F],
    ) -> (S::Moments, [S::Coeffs; F]) {
        let n = self.neighbours.len();
        let triangle = S::NCOEF * (S::NCOEF + 1) / 2;
        self.moment_lanes.clear();
        self.moment_lanes.resize(triangle, [0.0; LANES]);
        self.field_lanes.clear();
        self.field_lanes.resize(F * S::NCOEF, [0.0; LANES]);
        grow(&mut self.x, S::D * CHUNK);
        grow(&mut self.p, S::NCOEF * CHUNK);
        grow(&mut self.wp, S::NCOEF * CHUNK);
        grow(&mut self.d, F * CHUNK);
        for start in (0..n).step_by(CHUNK) {
            let len = CHUNK.min(n - start);
            let padded = len.next_multiple_of(LANES);
            let chunk = &self.neighbours[start..start + len];
            // The separations first as D contiguous columns, from which the monomials are
            // computed (rather than from the neighbour records).
            for (k, nb) in chunk.iter().enumerate() {
                for d in 0..S::D {
                    self.x[d * CHUNK + k] = nb.dx[d];
                }
            }
            monomial_columns::<S>(
                &self.x,
                &self.w[start..start + len],
                inv_s,
                &mut self.p,
                &mut self.wp,
            );
            for f in 0..F {
                let column = &mut self.d[f * CHUNK..f * CHUNK + len];
                for (out, nb) in column.iter_mut().zip(chunk) {
                    *out = fields[f][nb.j] - at_i[f];
                }
            }
            for a in 0..S::NCOEF {
                self.p[a * CHUNK + len..a * CHUNK + padded].fill(0.0);
                self.wp[a * CHUNK + len..a * CHUNK + padded].fill(0.0);
            }
            for f in 0..F {
                self.d[f * CHUNK + len..f * CHUNK + padded].fill(0.0);
            }
            // Every product of a chunk multiplies a weighted monomial column wp_a: moment
            // (a, b <= a) with p_b, field moment (f, a) with d_f. They are summed a column of
            // wp_a at a time, up to GROUP sums side by side in registers, each sum's additions
            // in the same order as one sum at a time (so the same bits), but independent of
            // each other, so that the additions overlap instead of waiting for one another.
            let (wp, p, d) = (&self.wp, &self.p, &self.d);
            let (moment_lanes, field_lanes) = (&mut self.moment_lanes, &mut self.field_lanes);
            for a in 0..S::NCOEF {
                let x = &wp[a * CHUNK..a * CHUNK + padded];
                let first = a * (a + 1) / 2;
                let total = a + 1 + F;
                let mut q0 = 0;
                while q0 < total {
                    let g = (total - q0).min(GROUP);
                    let column = |q: usize| -> &[f64] {
                        let c = if q <= a {
                            &p[q * CHUNK..]
                        } else {
                            &d[(q - a - 1) * CHUNK..]
                        };
                        &c[..padded]
                    };
                    let mut acc = [[0.0; LANES]; GROUP];
                    let mut cols: [&[f64]; GROUP] = [x; GROUP];
                    for k in 0..g {
                        let q = q0 + k;
                        cols[k] = column(q);
                        acc[k] = if q <= a {
                            moment_lanes[first + q]
                        } else {
                            field_lanes[(q - a - 1) * S::NCOEF + a]
                        };
                    }
                    match g {
                        1 => add_lanes_group::<1>(&mut acc, x, &cols),
                        2 => add_lanes_group::<2>(&mut acc, x, &cols),
                        3 => add_lanes_group::<3>(&mut acc, x, &cols),
                        4 => add_lanes_group::<4>(&mut acc, x, &cols),
                        5 => add_lanes_group::<5>(&mut acc, x, &cols),
                        _ => add_lanes_group::<GROUP>(&mut acc, x, &cols),
                    }
                    for (k, sums) in acc.iter().take(g).enumerate() {
                        let q = q0 + k;
                        if q <= a {
                            moment_lanes[first + q] = *sums;
                        } else {
                            field_lanes[(q - a - 1) * S::NCOEF + a] = *sums;
                        }
                    }
                    q0 += g;
                }
            }
        }
        let mut t = 0;
        let moments = S::moments_from(|_, _| {
            t += 1;
            reduce(&self.moment_lanes[t - 1])
        });
        let b = std::array::from_fn(|f| S::coeffs(|a| reduce(&self.field_lanes[f * S::NCOEF + a])));
        (moments, b)
    }
}

/// The monomial columns p_a and the weighted ones omega p_a of a chunk's `w.len()` neighbours
/// from its separation columns `x` (D columns of [`CHUNK`]).
#[inline(always)]
fn monomial_columns<S: Space>(x: &[f64], w: &[f64], inv_s: f64, p: &mut [f64], wp: &mut [f64]) {
    let len = w.len();
    let columns: [&[f64]; 3] = std::array::from_fn(|d| {
        let d = d.min(S::D - 1);
        &x[d * CHUNK..d * CHUNK + len]
    });
    let (p, wp) = (&mut p[..S::NCOEF * CHUNK], &mut wp[..S::NCOEF * CHUNK]);
    for k in 0..len {
        let m = S::monomials(&S::vector(|d| columns[d][k]), inv_s);
        for a in 0..S::NCOEF {
            p[a * CHUNK + k] = m[a];
            wp[a * CHUNK + k] = w[k] * m[a];
        }
    }
}

/// Makes `v` at least `len` long (new entries zero; old ones are left as they are).
#[inline]
fn grow(v: &mut Vec<f64>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// The smoothing length of the weights' kernel: one for every pair (the large rule) or one per
/// pair (a column).
#[derive(Clone, Copy)]
enum PairLength<'a> {
    Large(f64),
    Columns(&'a [f64]),
}

/// omega_ij of one pair from its distance r, the neighbour's volume and the kernel's 1/h and
/// gradient factor (`S::gradient_factor_inv(inv_h)`), with the paper's weight V_j |dW/dr| or
/// V_j |dW/dr| / r: |dW/dr| = alpha' / h^(D+1) q t^3, |dW/dr| / r = alpha' / h^(D+2) t^3 with
/// q = r / h, t = 1 - q / 2. Outside the support the value is selected to 0, without a branch.
#[inline(always)]
fn pair_weight<const PAPER: bool>(r: f64, volume: f64, inv_h: f64, factor: f64) -> f64 {
    let q = r * inv_h;
    let t = 1.0 - 0.5 * q;
    let dw = factor * t * t * t;
    let w = if PAPER {
        volume * dw * q
    } else {
        volume * dw * inv_h
    };
    if q >= SUPPORT_RADIUS {
        0.0
    } else {
        w
    }
}

/// The weights omega_ij of a particle's neighbours into `out` from their distances `r`,
/// volumes and kernel lengths, a column at a time and without branches (one division per
/// pair under the pair-mean rule, none under the large rule), which the compiler vectorises:
/// on x86-64 CPUs with AVX2 the same code is compiled a second time for it and chosen at run
/// time (four pairs per instruction, no fused multiply-add), so every weight has the bits of
/// the one-pair formula [`pair_weight`] on every x86-64 CPU.
fn weight_columns<S: Space>(
    paper: bool,
    length: PairLength<'_>,
    r: &[f64],
    volume: &[f64],
    out: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), all `weight_columns_avx2`
        // requires.
        #[allow(unsafe_code)]
        return unsafe { weight_columns_avx2::<S>(paper, length, r, volume, out) };
    }
    weight_columns_portable::<S>(paper, length, r, volume, out)
}

/// [`weight_columns`] compiled for AVX2 (to be called only where the CPU has it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn weight_columns_avx2<S: Space>(
    paper: bool,
    length: PairLength<'_>,
    r: &[f64],
    volume: &[f64],
    out: &mut [f64],
) {
    weight_columns_portable::<S>(paper, length, r, volume, out)
}

/// The body of [`weight_columns`], inlined into each compiled version; the weight's choice is
/// made once, outside the loops (a loop with a choice inside is not vectorised).
#[inline(always)]
fn weight_columns_portable<S: Space>(
    paper: bool,
    length: PairLength<'_>,
    r: &[f64],
    volume: &[f64],
    out: &mut [f64],
) {
    #[inline(always)]
    fn columns<S: Space, const PAPER: bool>(
        length: PairLength<'_>,
        r: &[f64],
        volume: &[f64],
        out: &mut [f64],
    ) {
        let n = out.len();
        let (r, volume) = (&r[..n], &volume[..n]);
        match length {
            PairLength::Large(h) => {
                let inv_h = 1.0 / h;
                let factor = S::gradient_factor_inv(inv_h);
                for ((w, &r), &v) in out.iter_mut().zip(r).zip(volume) {
                    *w = pair_weight::<PAPER>(r, v, inv_h, factor);
                }
            }
            PairLength::Columns(pair_h) => {
                for (((w, &r), &v), &h) in out.iter_mut().zip(r).zip(volume).zip(&pair_h[..n]) {
                    let inv_h = 1.0 / h;
                    *w = pair_weight::<PAPER>(r, v, inv_h, S::gradient_factor_inv(inv_h));
                }
            }
        }
    }
    if paper {
        columns::<S, true>(length, r, volume, out);
    } else {
        columns::<S, false>(length, r, volume, out);
    }
}

/// The weight omega_ij of one pair (the fallbacks' one-pair form of [`weight_columns`]).
#[inline]
fn weight<S: Space>(input: &StencilInput<'_, S>, i: usize, nb: &Neighbour<S>) -> f64 {
    let inv_h = 1.0 / input.smoothing.pair(input.rule, i, nb.j);
    let volume = S::volume(input.particles.spacing()[nb.j]);
    let factor = S::gradient_factor_inv(inv_h);
    if input.settings.weight == TaylorWeight::Paper {
        pair_weight::<true>(nb.r, volume, inv_h, factor)
    } else {
        pair_weight::<false>(nb.r, volume, inv_h, factor)
    }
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
        scratch.load_weights(input, i);
        let (moments, _) = scratch.sums(inv_s, [], []);
        if let Some((inv, cond)) = S::moments_inverse(&moments) {
            if cond.is_finite() {
                condition = cond;
            }
            if cond.is_finite() && cond <= max_condition {
                // c_ij = S omega_ij M^-1 p_ij, pair by pair (a row of NCOEF values each: the
                // columns would take NCOEF passes over NCOEF columns, more than L1 holds for
                // the wide 3-D rows).
                let scale = S::coefficient_scales(inv_s);
                let FitScratch {
                    neighbours, w, row, ..
                } = scratch;
                for ((nb, c), &w) in neighbours.iter().zip(row.iter_mut()).zip(w.iter()) {
                    let a = S::moments_apply(&inv, &S::monomials(&nb.dx, inv_s), w);
                    for k in 0..S::NCOEF {
                        c[k] = a[k] * scale[k];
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
    scratch.load_weights(input, i);
    let (moments, b) = scratch.sums(inv_s, fields, at_i);
    if let Some((inv, cond)) = S::moments_inverse(&moments) {
        if cond.is_finite() && cond <= input.settings.max_condition {
            let scale = S::coefficient_scales(inv_s);
            let out = std::array::from_fn(|f| {
                let mut x = S::moments_solve(&inv, &b[f]);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{D2, D3};

    /// The AVX2 build of the fit's sums gives the portable build's bits, in 2-D and 3-D, over
    /// a neighbour count that leaves a partial chunk and a partial group of lanes, with two
    /// fields (on a CPU without AVX2 only the portable build runs, against itself; in a build
    /// for a CPU with AVX2, `-C target-cpu=native`, both are AVX2 and only the dispatch is
    /// checked). It fails if the AVX2 build fused or reordered the operations.
    #[test]
    fn the_avx2_sums_are_the_portable_sums() {
        fn check<S: Space>()
        where
            S::Moments: AsRef<[f64]>,
            S::Coeffs: AsRef<[f64]>,
        {
            let n = 2 * CHUNK + 23;
            let field = |a: f64| -> Vec<f64> { (0..n).map(|k| (a * k as f64).sin()).collect() };
            let (u, v) = (field(0.31), field(0.17));
            let mut scratch = FitScratch::<S> {
                neighbours: (0..n)
                    .map(|k| {
                        let dx = S::vector(|d| (0.7 * k as f64 + 1.3 * d as f64).cos() * 0.02);
                        Neighbour {
                            j: (7 * k) % n,
                            dx,
                            r: S::norm2(&dx).sqrt(),
                        }
                    })
                    .collect(),
                w: (0..n).map(|k| 1.0 + (0.11 * k as f64).sin()).collect(),
                ..FitScratch::default()
            };
            let bits = |(m, b): (S::Moments, [S::Coeffs; 2])| -> Vec<u64> {
                let mut all: Vec<u64> = m.as_ref().iter().map(|x| x.to_bits()).collect();
                for f in &b {
                    all.extend(f.as_ref().iter().map(|x| x.to_bits()));
                }
                all
            };
            let (inv_s, at_i) = (1.0 / 0.013, [u[3], v[3]]);
            let portable = bits(scratch.sums_portable(inv_s, [&u, &v], at_i));
            assert!(portable.iter().any(|&b| b != 0));
            let dispatched = bits(scratch.sums(inv_s, [&u, &v], at_i));
            assert_eq!(portable, dispatched);
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                #[allow(unsafe_code)]
                // SAFETY: the CPU supports AVX2 (checked just above).
                let wide = bits(unsafe { scratch.sums_avx2(inv_s, [&u, &v], at_i) });
                assert_eq!(portable, wide);
            }
        }
        check::<D2>();
        check::<D3>();
    }

    /// The column weights (dispatched, portable and AVX2 builds) have the bits of the one-pair
    /// formula written with a branch (the form the weights had before they were computed on
    /// columns), for both weights, both rules, 2-D and 3-D, with pairs inside and outside the
    /// support and a count that leaves a partial vector; and they are V_j |dW/dr| (times 1/r
    /// for the other weight) of the kernel module to round-off (measured 5.4e-16 of the largest
    /// weight at most; bound 1e-15). Fails if a build fused or reordered an operation, or if a
    /// pair outside the support got a weight.
    #[test]
    fn the_column_weights_are_the_one_pair_weights() {
        fn check<S: Space>() {
            let n = 37;
            let r: Vec<f64> = (0..n)
                .map(|k| 0.031 * k as f64 * (1.0 + 0.1 * (k as f64).sin()))
                .collect();
            let volume: Vec<f64> = (0..n)
                .map(|k| S::volume(0.01 + 0.004 * (0.7 * k as f64).cos()))
                .collect();
            let pair_h: Vec<f64> = (0..n)
                .map(|k| 0.25 + 0.2 * (0.3 * k as f64).sin())
                .collect();
            let h_large = 0.4;
            let branchy = |r: f64, volume: f64, h: f64, paper: bool| -> f64 {
                let inv_h = 1.0 / h;
                let factor = S::gradient_factor_inv(inv_h);
                let q = r * inv_h;
                if q >= SUPPORT_RADIUS {
                    return 0.0;
                }
                let t = 1.0 - 0.5 * q;
                let dw = factor * t * t * t;
                if paper {
                    volume * dw * q
                } else {
                    volume * dw * inv_h
                }
            };
            for paper in [true, false] {
                for large in [true, false] {
                    let length = if large {
                        PairLength::Large(h_large)
                    } else {
                        PairLength::Columns(&pair_h)
                    };
                    let h = |k: usize| if large { h_large } else { pair_h[k] };
                    let reference: Vec<u64> = (0..n)
                        .map(|k| branchy(r[k], volume[k], h(k), paper).to_bits())
                        .collect();
                    let inside = (0..n).filter(|&k| r[k] < SUPPORT_RADIUS * h(k)).count();
                    assert!(
                        inside > 4 && inside < n,
                        "pairs on both sides of the support"
                    );
                    let mut out = vec![f64::NAN; n];
                    weight_columns::<S>(paper, length, &r, &volume, &mut out);
                    let bits: Vec<u64> = out.iter().map(|w| w.to_bits()).collect();
                    assert_eq!(bits, reference);
                    let mut out = vec![f64::NAN; n];
                    weight_columns_portable::<S>(paper, length, &r, &volume, &mut out);
                    let bits: Vec<u64> = out.iter().map(|w| w.to_bits()).collect();
                    assert_eq!(bits, reference);
                    #[cfg(target_arch = "x86_64")]
                    if std::is_x86_feature_detected!("avx2") {
                        let mut out = vec![f64::NAN; n];
                        #[allow(unsafe_code)]
                        // SAFETY: the CPU supports AVX2 (checked just above).
                        unsafe {
                            weight_columns_avx2::<S>(paper, length, &r, &volume, &mut out)
                        };
                        let bits: Vec<u64> = out.iter().map(|w| w.to_bits()).collect();
                        assert_eq!(bits, reference);
                    }
                    // Round-off relative to the largest weight: near the support's edge
                    // t = 1 - q/2 cancels, and two roundings of q differ there in t's last
                    // digits relative to t itself.
                    let expected: Vec<f64> = (0..n)
                        .map(|k| {
                            let dw = crate::kernel::dw_dr::<S>(r[k], h(k)).abs();
                            if paper {
                                volume[k] * dw
                            } else if r[k] > 0.0 {
                                volume[k] * dw / r[k]
                            } else {
                                volume[k] * crate::kernel::dw_dr_over_r::<S>(0.0, h(k)).abs()
                            }
                        })
                        .collect();
                    let scale = expected.iter().fold(0.0_f64, |m, &e| m.max(e));
                    let mut worst: f64 = 0.0;
                    for k in 0..n {
                        let w = f64::from_bits(reference[k]);
                        if expected[k] == 0.0 {
                            assert_eq!(w, 0.0);
                        }
                        worst = worst.max((w - expected[k]).abs() / scale);
                    }
                    eprintln!(
                        "WEIGHTS D={} paper={paper} large={large} worst {worst:.2e}",
                        S::D
                    );
                    assert!(worst < 1e-15, "{worst:e}");
                }
            }
        }
        check::<D2>();
        check::<D3>();
    }
}
