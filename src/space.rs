//! The space dimension: the ground floor of the generic core.
//!
//! Every particle container, neighbour search, operator and solver is generic over a [`Space`],
//! implemented by [`D2`] (the plane) and [`D3`] (space). The trait carries the fixed-size types
//! of a dimension as associated types (a point, a set of axis flags, a row of Taylor
//! coefficients) and the few formulas that differ between dimensions (the kernel's
//! normalisation, a particle's volume d^D, the Taylor monomials and their moment matrix). Code
//! is monomorphised for each dimension: no pair loop branches on the dimension, and the 2-D
//! instance performs exactly the arithmetic of a dedicated 2-D code.
//!
//! **Taylor coefficients.** A coefficient row ([`Space::Coeffs`]) holds the weights of the first
//! and second derivatives in the order of the monomials of the least-squares fit:
//! 2-D: (d/dx, d/dy, d2/dx2, d2/dxdy, d2/dy2); 3-D: (d/dx, d/dy, d/dz, d2/dx2, d2/dy2, d2/dz2,
//! d2/dxdy, d2/dxdz, d2/dydz). [`Space::LAPLACIAN`] names the second-derivative entries whose
//! sum is the Laplacian and [`Space::HESSIAN`] the entries in the order the C ABI writes a
//! Hessian (2-D: xx, xy, yy; 3-D: xx, yy, zz, xy, xz, yz).

use std::fmt::Debug;
use std::hash::Hash;
use std::ops::{Index, IndexMut};

use nalgebra::{SMatrix, SVector};

/// A fixed-size array type of a dimension (a point, a set of axis flags, a coefficient row).
pub trait Array<T>:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + Index<usize, Output = T>
    + IndexMut<usize>
    + AsRef<[T]>
    + AsMut<[T]>
    + 'static
{
}

impl<T, A> Array<T> for A where
    A: Copy
        + Debug
        + Default
        + PartialEq
        + Send
        + Sync
        + Index<usize, Output = T>
        + IndexMut<usize>
        + AsRef<[T]>
        + AsMut<[T]>
        + 'static
{
}

/// One column of values per axis (structure of arrays: x, y and, in 3-D, z).
pub trait Columns:
    Clone + Debug + Default + PartialEq + Send + Sync + AsRef<[Vec<f64>]> + AsMut<[Vec<f64>]> + 'static
{
}

impl<C> Columns for C where
    C: Clone
        + Debug
        + Default
        + PartialEq
        + Send
        + Sync
        + AsRef<[Vec<f64>]>
        + AsMut<[Vec<f64>]>
        + 'static
{
}

/// A space dimension (2 or 3): its fixed-size types and the formulas that depend on it.
pub trait Space:
    Copy + Clone + Debug + Default + PartialEq + Eq + Hash + Send + Sync + 'static
{
    /// The dimension D.
    const D: usize;
    /// Number of Taylor coefficients per pair: D first and D (D + 1) / 2 second derivatives.
    const NCOEF: usize;
    /// Indices of d2/dx2, d2/dy2 (and d2/dz2) in a coefficient row.
    const LAPLACIAN: &'static [usize];
    /// Indices of the Hessian's components in a coefficient row, in the order of the C ABI.
    const HESSIAN: &'static [usize];
    /// A short name ("2-D", "3-D") for messages.
    const NAME: &'static str;
    /// The free-surface detector's sparse limit: below this div r a fluid particle is on a
    /// surface without the umbrella test (half of div r = D in a full support).
    const SPARSE_DIVERGENCE: f64;
    /// The default free-surface threshold on div r (D - 0.25: 1.75 in 2-D, 2.75 in 3-D).
    const SURFACE_THRESHOLD: f64;
    /// The reach, in units of its spacing, of a surface-layer wall particle's footprint on the
    /// wall around its normal line: half the spacing in 2-D (the strips of neighbouring particles
    /// tile the wall), half the cell diagonal (1/sqrt 2) in 3-D (the round columns cover the
    /// square cells).
    const FOOTPRINT: f64;
    /// The most wall surfaces one particle faces at a time (a corner meets two faces in 2-D,
    /// three in 3-D, each possibly from several wall particles whose footprints overlap there).
    const MAX_FACED: usize;

    /// A point or vector: `[f64; D]`.
    type Vector: Array<f64>;
    /// One flag per axis: `[bool; D]`.
    type Flags: Array<bool>;
    /// One count per axis: `[usize; D]`.
    type Counts: Array<usize>;
    /// A coefficient row: `[f64; NCOEF]`.
    type Coeffs: Array<f64>;
    /// The part of a coefficient row most operators need, as stored by the stencils: the D
    /// gradient weights, then the Laplacian weight (`[f64; D + 1]`).
    type GradLap: Array<f64>;
    /// The Hessian weights of a coefficient row in the order of [`Space::HESSIAN`]
    /// (`[f64; D (D + 1) / 2]`).
    type HessianRow: Array<f64>;
    /// One value column per axis: `[Vec<f64>; D]`.
    type Columns: Columns;
    /// The lower triangle of the symmetric NCOEF x NCOEF moment matrix.
    type Moments: Copy + Send + Sync;
    /// The inverse of a moment matrix.
    type MomentInverse: Copy + Send + Sync;
    /// The D x D matrix of the first-order fit.
    type Linear: Copy + Send + Sync;

    /// A vector from its components.
    fn vector(f: impl FnMut(usize) -> f64) -> Self::Vector;
    /// Axis flags from a function of the axis.
    fn flags(f: impl FnMut(usize) -> bool) -> Self::Flags;
    /// Counts from a function of the axis.
    fn counts(f: impl FnMut(usize) -> usize) -> Self::Counts;
    /// The dot product a . b.
    fn dot(a: &Self::Vector, b: &Self::Vector) -> f64;
    /// |a|^2.
    #[inline]
    fn norm2(a: &Self::Vector) -> f64 {
        Self::dot(a, a)
    }
    /// |a| by `hypot` (no overflow or underflow in the squares).
    fn length(a: &Self::Vector) -> f64;
    /// The distance of point a from the line through the origin along the unit vector n.
    fn off_axis(a: &Self::Vector, n: &Self::Vector) -> f64;
    /// The quadratic form dr . H . dr / 2 of a Hessian given in the C ABI's order
    /// ([`Space::HESSIAN`]).
    fn hessian_form(h: &[f64], dr: &Self::Vector) -> f64;
    /// The product of the counts (cells of a grid).
    fn product(c: &Self::Counts) -> usize;

    /// A particle's volume d^D.
    fn volume(d: f64) -> f64;
    /// The Wendland C2 normalisation alpha / h^D (7/(4 pi h^2) or 21/(16 pi h^3)).
    fn kernel_factor(h: f64) -> f64;
    /// The factor of dW/dr = -factor q (1 - q/2)^3: 35/(4 pi h^3) or 105/(16 pi h^4).
    fn gradient_factor(h: f64) -> f64;
    /// The factor of dW/dr / r = -factor (1 - q/2)^3: 35/(4 pi h^4) or 105/(16 pi h^5).
    fn gradient_over_r_factor(h: f64) -> f64;
    /// The factor of dW/dr in terms of 1/h (the stencil weights): 35/(4 pi) h^-3 or
    /// 105/(16 pi) h^-4.
    fn gradient_factor_inv(inv_h: f64) -> f64;

    /// The scaled Taylor monomials of a separation x: x/s, x^2/(2 s^2), xy/s^2, ... in the order
    /// of a coefficient row.
    fn monomials(x: &Self::Vector, inv_s: f64) -> Self::Coeffs;
    /// The scales S^-1 of the coefficients (1/s for first, 1/s^2 for second derivatives).
    fn coefficient_scales(inv_s: f64) -> Self::Coeffs;
    /// An empty moment matrix.
    fn moments_zero() -> Self::Moments;
    /// m += w p p^T.
    fn moments_add(m: &mut Self::Moments, w: f64, p: &Self::Coeffs);
    /// A moment matrix from its entries: `entry(a, b)` for b <= a (the lower triangle, row by
    /// row).
    fn moments_from(entry: impl FnMut(usize, usize) -> f64) -> Self::Moments;
    /// A coefficient row from its entries.
    fn coeffs(f: impl FnMut(usize) -> f64) -> Self::Coeffs;
    /// The inverse of a moment matrix by Cholesky with its 1-norm condition number; None when
    /// the matrix is not positive definite.
    fn moments_inverse(m: &Self::Moments) -> Option<(Self::MomentInverse, f64)>;
    /// M^-1 p, times w.
    fn moments_apply(inv: &Self::MomentInverse, p: &Self::Coeffs, w: f64) -> Self::Coeffs;
    /// M^-1 b (the fit of one field from its moments b).
    fn moments_solve(inv: &Self::MomentInverse, b: &Self::Coeffs) -> Self::Coeffs;

    /// An empty first-order matrix.
    fn linear_zero() -> Self::Linear;
    /// m += w p p^T for the first-order fit.
    fn linear_add(m: &mut Self::Linear, w: f64, p: &Self::Vector);
    /// The first-order fit's inverse and its condition number, or, where the matrix is singular
    /// or worse conditioned than `max_condition`, the pseudo-inverse t t^T / lambda_max along its
    /// principal direction (condition infinite); None when it has no positive eigenvalue.
    fn linear_inverse(m: &Self::Linear, max_condition: f64) -> Option<(Self::Linear, f64)>;
    /// M^-1 p, times w.
    fn linear_apply(inv: &Self::Linear, p: &Self::Vector, w: f64) -> Self::Vector;
}

/// The plane: x and y.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct D2;

/// Space: x, y and z.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct D3;

/// 1-norm condition number of a symmetric matrix given its inverse.
#[inline]
fn condition_1<const N: usize>(m: &SMatrix<f64, N, N>, inv: &SMatrix<f64, N, N>) -> f64 {
    let norm1 = |a: &SMatrix<f64, N, N>| {
        (0..N)
            .map(|c| a.column(c).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    norm1(m) * norm1(inv)
}

/// The inverse of a symmetric positive definite matrix by its Cholesky factor L (A = L L^T,
/// A^-1 = L^-T L^-1), written out for the fixed sizes of the moment matrices (5 x 5, 9 x 9):
/// one square root and one division per row. None when a pivot is not positive (the matrix is
/// not positive definite, or not finite).
#[inline]
#[allow(clippy::needless_range_loop)]
fn cholesky_inverse<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let mut l = [[0.0; N]; N];
    let mut inv_diag = [0.0; N];
    for j in 0..N {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        // Not positive, or NaN.
        if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let ljj = d.sqrt();
        l[j][j] = ljj;
        inv_diag[j] = 1.0 / ljj;
        for i in j + 1..N {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s * inv_diag[j];
        }
    }
    // Z = L^-1, lower triangular, column by column by forward substitution.
    let mut z = [[0.0; N]; N];
    for c in 0..N {
        z[c][c] = inv_diag[c];
        for i in c + 1..N {
            let mut s = 0.0;
            for k in c..i {
                s -= l[i][k] * z[k][c];
            }
            z[i][c] = s * inv_diag[i];
        }
    }
    // A^-1 = Z^T Z: entry (r, c) sums z[k][r] z[k][c] over k >= max(r, c).
    let mut inv = SMatrix::<f64, N, N>::zeros();
    for r in 0..N {
        for c in 0..=r {
            let mut s = 0.0;
            for k in r..N {
                s += z[k][r] * z[k][c];
            }
            inv[(r, c)] = s;
            inv[(c, r)] = s;
        }
    }
    Some(inv)
}

/// The moment-matrix and first-order-fit parts of a [`Space`] impl, shared by both dimensions
/// through nalgebra's fixed-size types (N coefficients, D axes, T = N (N + 1) / 2 moments).
macro_rules! least_squares {
    ($n:literal, $d:literal, $t:literal) => {
        type Moments = [f64; $t];
        type MomentInverse = SMatrix<f64, $n, $n>;
        type Linear = SMatrix<f64, $d, $d>;

        #[inline]
        fn moments_zero() -> Self::Moments {
            [0.0; $t]
        }

        #[inline]
        fn moments_add(m: &mut Self::Moments, w: f64, p: &Self::Coeffs) {
            let mut k = 0;
            for a in 0..$n {
                let wp = w * p[a];
                for b in 0..=a {
                    m[k] += wp * p[b];
                    k += 1;
                }
            }
        }

        #[inline]
        fn moments_from(mut entry: impl FnMut(usize, usize) -> f64) -> Self::Moments {
            let mut m = [0.0; $t];
            let mut k = 0;
            for a in 0..$n {
                for b in 0..=a {
                    m[k] = entry(a, b);
                    k += 1;
                }
            }
            m
        }

        #[inline]
        fn coeffs(f: impl FnMut(usize) -> f64) -> Self::Coeffs {
            std::array::from_fn(f)
        }

        #[inline]
        fn moments_inverse(m: &Self::Moments) -> Option<(Self::MomentInverse, f64)> {
            let mut full = SMatrix::<f64, $n, $n>::zeros();
            let mut k = 0;
            for a in 0..$n {
                for b in 0..=a {
                    full[(a, b)] = m[k];
                    full[(b, a)] = m[k];
                    k += 1;
                }
            }
            let inv = cholesky_inverse(&full)?;
            let condition = condition_1(&full, &inv);
            Some((inv, condition))
        }

        #[inline]
        fn moments_apply(inv: &Self::MomentInverse, p: &Self::Coeffs, w: f64) -> Self::Coeffs {
            let a = inv * SVector::<f64, $n>::from(*p) * w;
            a.into()
        }

        #[inline]
        fn moments_solve(inv: &Self::MomentInverse, b: &Self::Coeffs) -> Self::Coeffs {
            let x = inv * SVector::<f64, $n>::from(*b);
            x.into()
        }

        #[inline]
        fn linear_zero() -> Self::Linear {
            SMatrix::<f64, $d, $d>::zeros()
        }

        #[inline]
        fn linear_add(m: &mut Self::Linear, w: f64, p: &Self::Vector) {
            let p = SVector::<f64, $d>::from(*p);
            m.syger(w, &p, &p, 1.0);
        }

        fn linear_inverse(m: &Self::Linear, max_condition: f64) -> Option<(Self::Linear, f64)> {
            let mut m = *m;
            m.fill_upper_triangle_with_lower_triangle();
            if let Some(chol) = m.cholesky() {
                let inv = chol.inverse();
                let cond = condition_1(&m, &inv);
                if cond.is_finite() && cond <= max_condition {
                    return Some((inv, cond));
                }
            }
            let eigen = m.symmetric_eigen();
            // The first of the largest eigenvalues.
            let mut k = 0;
            for c in 1..$d {
                if eigen.eigenvalues[c] > eigen.eigenvalues[k] {
                    k = c;
                }
            }
            let lambda = eigen.eigenvalues[k];
            if !(lambda.is_finite() && lambda > 0.0) {
                return None;
            }
            let t = eigen.eigenvectors.column(k).into_owned();
            Some((t * t.transpose() / lambda, f64::INFINITY))
        }

        #[inline]
        fn linear_apply(inv: &Self::Linear, p: &Self::Vector, w: f64) -> Self::Vector {
            let a = inv * SVector::<f64, $d>::from(*p) * w;
            a.into()
        }
    };
}

impl Space for D2 {
    const D: usize = 2;
    const NCOEF: usize = 5;
    const LAPLACIAN: &'static [usize] = &[2, 4];
    const HESSIAN: &'static [usize] = &[2, 3, 4];
    const NAME: &'static str = "2-D";
    const SPARSE_DIVERGENCE: f64 = 1.0;
    const SURFACE_THRESHOLD: f64 = 1.75;
    const FOOTPRINT: f64 = 0.5;
    const MAX_FACED: usize = 8;

    type Vector = [f64; 2];
    type Flags = [bool; 2];
    type Counts = [usize; 2];
    type Coeffs = [f64; 5];
    type GradLap = [f64; 3];
    type HessianRow = [f64; 3];
    type Columns = [Vec<f64>; 2];

    #[inline]
    fn vector(f: impl FnMut(usize) -> f64) -> Self::Vector {
        std::array::from_fn(f)
    }
    #[inline]
    fn flags(f: impl FnMut(usize) -> bool) -> Self::Flags {
        std::array::from_fn(f)
    }
    #[inline]
    fn counts(f: impl FnMut(usize) -> usize) -> Self::Counts {
        std::array::from_fn(f)
    }
    #[inline]
    fn dot(a: &Self::Vector, b: &Self::Vector) -> f64 {
        a[0] * b[0] + a[1] * b[1]
    }
    #[inline]
    fn length(a: &Self::Vector) -> f64 {
        a[0].hypot(a[1])
    }
    #[inline]
    fn off_axis(a: &Self::Vector, n: &Self::Vector) -> f64 {
        (a[0] * n[1] - a[1] * n[0]).abs()
    }
    #[inline]
    fn hessian_form(h: &[f64], dr: &Self::Vector) -> f64 {
        let (dx, dy) = (dr[0], dr[1]);
        0.5 * (h[0] * dx * dx + 2.0 * h[1] * dx * dy + h[2] * dy * dy)
    }
    #[inline]
    fn product(c: &Self::Counts) -> usize {
        c[0] * c[1]
    }
    #[inline]
    fn volume(d: f64) -> f64 {
        d * d
    }
    #[inline]
    fn kernel_factor(h: f64) -> f64 {
        7.0 / (4.0 * std::f64::consts::PI * h * h)
    }
    #[inline]
    fn gradient_factor(h: f64) -> f64 {
        35.0 / (4.0 * std::f64::consts::PI * h * h * h)
    }
    #[inline]
    fn gradient_over_r_factor(h: f64) -> f64 {
        let h2 = h * h;
        35.0 / (4.0 * std::f64::consts::PI * h2 * h2)
    }
    #[inline]
    fn gradient_factor_inv(inv_h: f64) -> f64 {
        const SCALE: f64 = 35.0 / (4.0 * std::f64::consts::PI);
        SCALE * inv_h * inv_h * inv_h
    }
    #[inline]
    fn monomials(x: &Self::Vector, inv_s: f64) -> Self::Coeffs {
        let (x, y) = (x[0] * inv_s, x[1] * inv_s);
        [x, y, 0.5 * x * x, x * y, 0.5 * y * y]
    }
    #[inline]
    fn coefficient_scales(inv_s: f64) -> Self::Coeffs {
        let s2 = inv_s * inv_s;
        [inv_s, inv_s, s2, s2, s2]
    }

    least_squares!(5, 2, 15);
}

impl Space for D3 {
    const D: usize = 3;
    const NCOEF: usize = 9;
    const LAPLACIAN: &'static [usize] = &[3, 4, 5];
    const HESSIAN: &'static [usize] = &[3, 4, 5, 6, 7, 8];
    const NAME: &'static str = "3-D";
    const SPARSE_DIVERGENCE: f64 = 1.5;
    const SURFACE_THRESHOLD: f64 = 2.75;
    const FOOTPRINT: f64 = std::f64::consts::FRAC_1_SQRT_2;
    /// 48, twice the most measured: on the MR still tank (`mrisph-bench walls-3d --what
    /// constants --n 8`, docs/walls_3d.md) the fine particle 1.5 spacings from a corner's three
    /// walls faces 22 surface-layer wall particles (the corner's diagonal normals converge on
    /// it); the most anywhere else is 10 (12 uniform).
    const MAX_FACED: usize = 48;

    type Vector = [f64; 3];
    type Flags = [bool; 3];
    type Counts = [usize; 3];
    type Coeffs = [f64; 9];
    type GradLap = [f64; 4];
    type HessianRow = [f64; 6];
    type Columns = [Vec<f64>; 3];

    #[inline]
    fn vector(f: impl FnMut(usize) -> f64) -> Self::Vector {
        std::array::from_fn(f)
    }
    #[inline]
    fn flags(f: impl FnMut(usize) -> bool) -> Self::Flags {
        std::array::from_fn(f)
    }
    #[inline]
    fn counts(f: impl FnMut(usize) -> usize) -> Self::Counts {
        std::array::from_fn(f)
    }
    #[inline]
    fn dot(a: &Self::Vector, b: &Self::Vector) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    #[inline]
    fn length(a: &Self::Vector) -> f64 {
        a[0].hypot(a[1]).hypot(a[2])
    }
    #[inline]
    fn off_axis(a: &Self::Vector, n: &Self::Vector) -> f64 {
        let c = [
            a[1] * n[2] - a[2] * n[1],
            a[2] * n[0] - a[0] * n[2],
            a[0] * n[1] - a[1] * n[0],
        ];
        Self::length(&c)
    }
    #[inline]
    fn hessian_form(h: &[f64], dr: &Self::Vector) -> f64 {
        let (dx, dy, dz) = (dr[0], dr[1], dr[2]);
        0.5 * (h[0] * dx * dx
            + h[1] * dy * dy
            + h[2] * dz * dz
            + 2.0 * (h[3] * dx * dy + h[4] * dx * dz + h[5] * dy * dz))
    }
    #[inline]
    fn product(c: &Self::Counts) -> usize {
        c[0] * c[1] * c[2]
    }
    #[inline]
    fn volume(d: f64) -> f64 {
        d * d * d
    }
    #[inline]
    fn kernel_factor(h: f64) -> f64 {
        21.0 / (16.0 * std::f64::consts::PI * h * h * h)
    }
    #[inline]
    fn gradient_factor(h: f64) -> f64 {
        let h2 = h * h;
        105.0 / (16.0 * std::f64::consts::PI * h2 * h2)
    }
    #[inline]
    fn gradient_over_r_factor(h: f64) -> f64 {
        let h2 = h * h;
        105.0 / (16.0 * std::f64::consts::PI * h2 * h2 * h)
    }
    #[inline]
    fn gradient_factor_inv(inv_h: f64) -> f64 {
        const SCALE: f64 = 105.0 / (16.0 * std::f64::consts::PI);
        let inv_h2 = inv_h * inv_h;
        SCALE * inv_h2 * inv_h2
    }
    #[inline]
    fn monomials(x: &Self::Vector, inv_s: f64) -> Self::Coeffs {
        let (x, y, z) = (x[0] * inv_s, x[1] * inv_s, x[2] * inv_s);
        [
            x,
            y,
            z,
            0.5 * x * x,
            0.5 * y * y,
            0.5 * z * z,
            x * y,
            x * z,
            y * z,
        ]
    }
    #[inline]
    fn coefficient_scales(inv_s: f64) -> Self::Coeffs {
        let s2 = inv_s * inv_s;
        [inv_s, inv_s, inv_s, s2, s2, s2, s2, s2, s2]
    }

    least_squares!(9, 3, 45);
}

/// The Laplacian weight of a coefficient row: the sum of its d2/dx_k^2 entries.
#[inline]
pub fn laplacian_of<S: Space>(c: &S::Coeffs) -> f64 {
    let mut l = c[S::LAPLACIAN[0]];
    for &k in &S::LAPLACIAN[1..] {
        l += c[k];
    }
    l
}

/// The stored part of a coefficient row: its gradient weights, then its Laplacian weight.
#[inline]
pub fn grad_lap_of<S: Space>(c: &S::Coeffs) -> S::GradLap {
    let mut g = S::GradLap::default();
    for d in 0..S::D {
        g[d] = c[d];
    }
    g[S::D] = laplacian_of::<S>(c);
    g
}

/// The Hessian weights of a coefficient row, in the C ABI's order.
#[inline]
pub fn hessian_of<S: Space>(c: &S::Coeffs) -> S::HessianRow {
    let mut h = S::HessianRow::default();
    for (k, &index) in S::HESSIAN.iter().enumerate() {
        h[k] = c[index];
    }
    h
}

/// The gradient part of a coefficient row.
#[inline]
pub fn gradient_of<S: Space>(c: &S::Coeffs) -> S::Vector {
    S::vector(|d| c[d])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The written-out Cholesky inverse against nalgebra's LU inverse (an independent
    /// factorisation) on moment-like SPD matrices of both sizes, and None on an indefinite and
    /// a NaN matrix. Measured: 1.5e-15 relative to the inverse's largest entry; bound 5e-15.
    #[test]
    fn the_cholesky_inverse_is_the_inverse() {
        fn check<const N: usize>() {
            for seed in 0..20 {
                // B B^T + N I with B from a deterministic sequence.
                let b = SMatrix::<f64, N, N>::from_fn(|r, c| {
                    ((seed * 31 + r * 7 + c * 13) as f64 * 0.618).sin()
                });
                let a = b * b.transpose() + SMatrix::<f64, N, N>::identity() * N as f64 * 0.1;
                let inv = cholesky_inverse(&a).expect("positive definite");
                let dynamic = nalgebra::DMatrix::from_fn(N, N, |r, c| a[(r, c)]);
                let reference = dynamic.lu().try_inverse().unwrap();
                let scale = reference.amax();
                let error = (0..N)
                    .flat_map(|r| (0..N).map(move |c| (r, c)))
                    .map(|(r, c)| (inv[(r, c)] - reference[(r, c)]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    error <= 5e-15 * scale,
                    "N {N} seed {seed}: {error:e} of {scale:e}"
                );
            }
            let mut indefinite = SMatrix::<f64, N, N>::identity();
            indefinite[(N - 1, N - 1)] = -1.0;
            assert!(cholesky_inverse(&indefinite).is_none());
            let mut nan = SMatrix::<f64, N, N>::identity();
            nan[(0, 0)] = f64::NAN;
            assert!(cholesky_inverse(&nan).is_none());
        }
        check::<5>();
        check::<9>();
    }

    /// The moment machinery reproduces a quadratic exactly in both dimensions (the fit of
    /// monomials from their own moments returns the identity).
    fn fit_identity<S: Space>(points: &[S::Vector]) {
        let mut m = S::moments_zero();
        for p in points {
            S::moments_add(&mut m, 1.0, &S::monomials(p, 1.0));
        }
        let (inv, cond) = S::moments_inverse(&m).expect("regular moments");
        assert!(cond.is_finite() && cond >= 1.0);
        // b = sum p p_k for each unit monomial k: the fit must give e_k.
        for k in 0..S::NCOEF {
            let mut b = S::Coeffs::default();
            for p in points {
                let mono = S::monomials(p, 1.0);
                for a in 0..S::NCOEF {
                    b[a] += mono[a] * mono[k];
                }
            }
            let x = S::moments_solve(&inv, &b);
            for a in 0..S::NCOEF {
                let expect = if a == k { 1.0 } else { 0.0 };
                assert!(
                    (x[a] - expect).abs() < 1e-10,
                    "{} {k} {a}: {}",
                    S::NAME,
                    x[a]
                );
            }
        }
    }

    #[test]
    fn moments_fit_their_own_monomials() {
        let mut p2 = Vec::new();
        let mut p3 = Vec::new();
        for i in -2..=2 {
            for j in -2..=2 {
                if (i, j) != (0, 0) {
                    p2.push([i as f64 * 0.5, j as f64 * 0.5 + 0.01 * i as f64]);
                }
                for k in -1..=1 {
                    if (i, j, k) != (0, 0, 0) {
                        p3.push([i as f64 * 0.5, j as f64 * 0.5, k as f64 * 0.7]);
                    }
                }
            }
        }
        fit_identity::<D2>(&p2);
        fit_identity::<D3>(&p3);
    }

    #[test]
    fn kernel_factors_scale_as_the_dimension() {
        let h = 0.7;
        assert!(
            (D3::gradient_factor(h) * h - 105.0 / (16.0 * std::f64::consts::PI * h.powi(3))).abs()
                < 1e-12
        );
        assert!((D3::gradient_factor_inv(1.0 / h) - D3::gradient_factor(h)).abs() < 1e-12);
        assert!((D2::gradient_factor_inv(1.0 / h) - D2::gradient_factor(h)).abs() < 1e-12);
        assert_eq!(
            laplacian_of::<D3>(&[0., 0., 0., 1., 2., 3., 9., 9., 9.]),
            6.0
        );
        assert_eq!(laplacian_of::<D2>(&[0., 0., 1., 9., 2.]), 3.0);
    }

    /// dr . H . dr / 2 in the ABI's Hessian order against the full symmetric matrix.
    #[test]
    fn hessian_form_is_the_quadratic_form() {
        let h3 = [1.0, 2.0, 3.0, 0.5, -0.25, 0.75];
        let m = [[1.0, 0.5, -0.25], [0.5, 2.0, 0.75], [-0.25, 0.75, 3.0]];
        let dr = [0.3, -0.2, 0.7];
        let mut expect = 0.0;
        for a in 0..3 {
            for b in 0..3 {
                expect += 0.5 * dr[a] * m[a][b] * dr[b];
            }
        }
        assert!((D3::hessian_form(&h3, &dr) - expect).abs() < 1e-15);
        let (h2, dr2) = ([1.0, 0.5, 2.0], [0.3, -0.2]);
        let expect2 = 0.5 * (0.09 + 2.0 * 0.5 * 0.3 * -0.2 + 2.0 * 0.04);
        assert!((D2::hessian_form(&h2, &dr2) - expect2).abs() < 1e-15);
    }

    #[test]
    fn linear_fit_along_a_line() {
        let mut m = D3::linear_zero();
        for t in [-1.0, 1.0, 2.0] {
            D3::linear_add(&mut m, 1.0, &[t, 0.0, 0.0]);
        }
        let (inv, cond) = D3::linear_inverse(&m, 1e6).unwrap();
        assert!(cond.is_infinite());
        let g = D3::linear_apply(&inv, &[1.0, 0.0, 0.0], 1.0);
        assert!((g[0] - 1.0 / 6.0).abs() < 1e-14 && g[1] == 0.0 && g[2] == 0.0);
    }
}
