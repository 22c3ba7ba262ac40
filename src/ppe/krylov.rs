//! Right-preconditioned BiCGSTAB (van der Vorst 1992) over caller-provided operators, with
//! buffers kept between solves and reductions summed in a fixed order: the result is bitwise
//! the same whatever the number of threads.

use rayon::prelude::*;

/// Entries per partial sum of a reduction (fixed, so that the summation order is too).
pub(crate) const CHUNK: usize = 4096;

/// A dot product taken in the pass that computes y ([`Operator::apply_dots`]).
#[derive(Debug, Clone, Copy)]
pub(crate) enum DotWith<'a> {
    /// y . y.
    Itself,
    /// y . v for the vector v.
    Vector(&'a [f64]),
}

/// A linear operator y = A x.
pub(crate) trait Operator: Sync {
    /// y = A x.
    fn apply(&self, x: &[f64], y: &mut [f64]);

    /// y = A x and the dot products of y with each of `with`, each the same sum as [`dot`]
    /// (partial sums over [`CHUNK`] entries added in order), in the operator's last pass over
    /// y where it has one.
    fn apply_dots<const K: usize>(
        &self,
        x: &[f64],
        y: &mut [f64],
        with: [DotWith<'_>; K],
        partials: &mut Vec<[f64; K]>,
    ) -> [f64; K] {
        self.apply(x, y);
        dots_of(y, with, partials)
    }
}

/// The sum over one chunk of `y` (chunk number `chunk`) of its products with `with`, in the
/// order of [`dot`].
#[inline]
pub(crate) fn chunk_dots<const K: usize>(
    chunk: usize,
    y: &[f64],
    with: &[DotWith<'_>; K],
) -> [f64; K] {
    std::array::from_fn(|k| match with[k] {
        DotWith::Itself => y.iter().map(|v| v * v).sum::<f64>(),
        DotWith::Vector(v) => {
            let v = &v[chunk * CHUNK..chunk * CHUNK + y.len()];
            v.iter().zip(y).map(|(a, b)| a * b).sum::<f64>()
        }
    })
}

/// The partial sums added in order, per product.
#[inline]
pub(crate) fn add_partials<const K: usize>(partials: &[[f64; K]]) -> [f64; K] {
    std::array::from_fn(|k| partials.iter().map(|p| p[k]).sum())
}

/// The dot products of `y` with each of `with` ([`chunk_dots`] over the chunks, in parallel).
pub(crate) fn dots_of<const K: usize>(
    y: &[f64],
    with: [DotWith<'_>; K],
    partials: &mut Vec<[f64; K]>,
) -> [f64; K] {
    y.par_chunks(CHUNK)
        .enumerate()
        .map(|(c, y)| chunk_dots(c, y, &with))
        .collect_into_vec(partials);
    add_partials(partials)
}

/// A preconditioner z = M r, M approximating A^-1 (a fixed linear map).
pub(crate) trait Preconditioner: Sync {
    /// z = M r.
    fn apply(&self, r: &[f64], z: &mut [f64]);
}

/// Why an iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// |r| <= tolerance |b|.
    Converged,
    /// The iteration limit was reached.
    LimitReached,
    /// A breakdown (rho or omega zero) or a non-finite value.
    Breakdown,
}

/// The vectors of a BiCGSTAB solve, kept between solves.
#[derive(Debug, Default)]
pub(crate) struct BicgstabWork {
    r: Vec<f64>,
    r_hat: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    p_hat: Vec<f64>,
    s_hat: Vec<f64>,
    t: Vec<f64>,
    partials: Vec<f64>,
    partials1: Vec<[f64; 1]>,
    partials2: Vec<[f64; 2]>,
}

/// sum_i a_i b_i in a fixed order.
fn dot(a: &[f64], b: &[f64], partials: &mut Vec<f64>) -> f64 {
    a.par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>())
        .collect_into_vec(partials);
    partials.iter().sum()
}

/// Solves A x = b from the initial guess in `x` until |b - A x| <= tolerance |b| (the true
/// residual is recomputed at the end and the iteration restarted from it if the recurrence
/// drifted). Returns the outcome and the iterations used.
pub(crate) fn bicgstab<A: Operator, M: Preconditioner>(
    a: &A,
    m: &M,
    b: &[f64],
    x: &mut [f64],
    tolerance: f64,
    max_iterations: usize,
    work: &mut BicgstabWork,
) -> (Outcome, usize) {
    let n = b.len();
    let w = work;
    for v in [
        &mut w.r,
        &mut w.r_hat,
        &mut w.p,
        &mut w.v,
        &mut w.p_hat,
        &mut w.s_hat,
        &mut w.t,
    ] {
        v.clear();
        v.resize(n, 0.0);
    }
    let b_norm = dot(b, b, &mut w.partials).sqrt();
    let target = tolerance * b_norm;
    let mut iterations = 0;
    // A few restarts from the true residual guard against a drifting recurrence.
    for _restart in 0..4 {
        a.apply(x, &mut w.r);
        w.r.par_iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
        let mut r_norm = dot(&w.r, &w.r, &mut w.partials).sqrt();
        if !r_norm.is_finite() {
            return (Outcome::Breakdown, iterations);
        }
        if r_norm <= target {
            return (Outcome::Converged, iterations);
        }
        if iterations >= max_iterations {
            return (Outcome::LimitReached, iterations);
        }
        w.r_hat.copy_from_slice(&w.r);
        w.p.fill(0.0);
        w.v.fill(0.0);
        let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
        // r_hat . r of the next iteration, computed in the pass that updates r.
        let mut next_rho = dot(&w.r_hat, &w.r, &mut w.partials);
        while iterations < max_iterations {
            iterations += 1;
            let rho_new = next_rho;
            if rho_new == 0.0 || !rho_new.is_finite() {
                return (Outcome::Breakdown, iterations);
            }
            let beta = (rho_new / rho) * (alpha / omega);
            rho = rho_new;
            w.p.par_iter_mut()
                .zip(&w.r)
                .zip(&w.v)
                .for_each(|((p, r), v)| *p = r + beta * (*p - omega * v));
            m.apply(&w.p, &mut w.p_hat);
            let [rv] = a.apply_dots(
                &w.p_hat,
                &mut w.v,
                [DotWith::Vector(&w.r_hat)],
                &mut w.partials1,
            );
            if rv == 0.0 || !rv.is_finite() {
                return (Outcome::Breakdown, iterations);
            }
            alpha = rho / rv;
            // s = r - alpha v, kept in r, and s . s in the same pass.
            w.r.par_chunks_mut(CHUNK)
                .zip(w.v.par_chunks(CHUNK))
                .map(|(r, v)| {
                    for (r, v) in r.iter_mut().zip(v) {
                        *r -= alpha * v;
                    }
                    r.iter().map(|x| x * x).sum::<f64>()
                })
                .collect_into_vec(&mut w.partials);
            let s_norm = w.partials.iter().sum::<f64>().sqrt();
            if s_norm <= target {
                x.par_iter_mut()
                    .zip(&w.p_hat)
                    .for_each(|(x, p)| *x += alpha * p);
                r_norm = s_norm;
                break;
            }
            m.apply(&w.r, &mut w.s_hat);
            let [tt, ts] = a.apply_dots(
                &w.s_hat,
                &mut w.t,
                [DotWith::Itself, DotWith::Vector(&w.r)],
                &mut w.partials2,
            );
            if tt == 0.0 || !tt.is_finite() {
                return (Outcome::Breakdown, iterations);
            }
            omega = ts / tt;
            // x and r updated, r . r and r_hat . r (the next rho) in one pass.
            let (r_hat, p_hat, s_hat, t) = (&w.r_hat, &w.p_hat, &w.s_hat, &w.t);
            x.par_chunks_mut(CHUNK)
                .zip(w.r.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, (x, r))| {
                    let span = c * CHUNK..c * CHUNK + x.len();
                    let (p, s, t) = (&p_hat[span.clone()], &s_hat[span.clone()], &t[span]);
                    for ((x, p), s) in x.iter_mut().zip(p).zip(s) {
                        *x += alpha * p + omega * s;
                    }
                    for (r, t) in r.iter_mut().zip(t) {
                        *r -= omega * t;
                    }
                    chunk_dots(c, r, &[DotWith::Itself, DotWith::Vector(r_hat)])
                })
                .collect_into_vec(&mut w.partials2);
            let [rr, rho_next] = add_partials(&w.partials2);
            next_rho = rho_next;
            r_norm = rr.sqrt();
            if !r_norm.is_finite() {
                return (Outcome::Breakdown, iterations);
            }
            if r_norm <= target {
                break;
            }
            if omega == 0.0 {
                return (Outcome::Breakdown, iterations);
            }
        }
        let _ = r_norm;
    }
    (Outcome::LimitReached, iterations)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-D Laplacian with a shift (regular, non-symmetric through an advection term).
    struct Tridiagonal(usize);

    impl Operator for Tridiagonal {
        fn apply(&self, x: &[f64], y: &mut [f64]) {
            let n = self.0;
            for i in 0..n {
                let left = if i > 0 { x[i - 1] } else { 0.0 };
                let right = if i + 1 < n { x[i + 1] } else { 0.0 };
                y[i] = 2.5 * x[i] - 1.2 * left - 0.8 * right;
            }
        }
    }

    struct Identity;

    impl Preconditioner for Identity {
        fn apply(&self, r: &[f64], z: &mut [f64]) {
            z.copy_from_slice(r);
        }
    }

    #[test]
    fn solves_a_nonsymmetric_system_to_the_tolerance() {
        let n = 500;
        let a = Tridiagonal(n);
        let exact: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
        let mut b = vec![0.0; n];
        a.apply(&exact, &mut b);
        let mut x = vec![0.0; n];
        let mut work = BicgstabWork::default();
        let (outcome, its) = bicgstab(&a, &Identity, &b, &mut x, 1e-10, 1000, &mut work);
        assert_eq!(outcome, Outcome::Converged);
        // Measured 25 iterations; bound 30.
        assert!(its > 1 && its <= 30, "{its} iterations");
        let mut ax = vec![0.0; n];
        a.apply(&x, &mut ax);
        let r: f64 = ax
            .iter()
            .zip(&b)
            .map(|(p, q)| (p - q).powi(2))
            .sum::<f64>()
            .sqrt();
        let bn: f64 = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(r <= 1e-10 * bn, "true residual {}", r / bn);
        // One iteration is not enough: the limit is reported.
        let mut x = vec![0.0; n];
        let (outcome, its) = bicgstab(&a, &Identity, &b, &mut x, 1e-10, 1, &mut work);
        assert_eq!((outcome, its), (Outcome::LimitReached, 1));
    }
}
