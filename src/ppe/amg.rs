//! Smoothed-aggregation algebraic multigrid (Vaněk, Mandel & Brezina 1996) as a preconditioner
//! of the PPE, written in the crate (no system library).
//!
//! Setup, per level: strong connections |a_ij| >= theta sqrt(|a_ii a_jj|); greedy aggregation
//! (a root and its strong neighbours, then stragglers join a neighbouring aggregate); the
//! piecewise-constant tentative prolongator smoothed by one damped Jacobi step,
//! P = (I - omega D^-1 A) P_tent; the Galerkin coarse matrix A_c = P^T A P. The coarsest level
//! (a few hundred unknowns) is solved densely with the rank-one term s (P^T 1)(P^T w)^T of the
//! augmented operator carried down, which makes it regular; the finer levels work on A, whose
//! only null vector (the constant) the coarse levels represent exactly. Where coarsening stalls
//! with more unknowns than [`AmgSettings::max_dense`] left (a matrix without strong
//! connections), no dense matrix is built: the coarsest level is smoothed instead
//! ([`AmgSettings::coarse_sweeps`] damped-Jacobi sweeps on the augmented operator).
//!
//! Application: one V-cycle with one damped-Jacobi pre- and post-smoothing step per level, a
//! fixed linear map (what BiCGSTAB needs). Everything is computed in a fixed order, so the
//! preconditioner is bitwise independent of the thread count.

use std::sync::Mutex;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::krylov::Preconditioner;
use crate::parallel::sparse_dot;

/// A square or rectangular sparse matrix in compressed rows (diagonal included).
#[derive(Debug, Default, Clone)]
pub(crate) struct Csr {
    rows: usize,
    cols: usize,
    offsets: Vec<usize>,
    /// 32-bit column indices (a quarter of a level's bytes less than `usize` ones: the
    /// V-cycle's products are bound by memory).
    columns: Vec<u32>,
    values: Vec<f64>,
}

impl Csr {
    /// Starts an empty matrix of `rows` x `cols`, reusing the buffers.
    pub(crate) fn reset(&mut self, rows: usize, cols: usize) {
        self.rows = rows;
        self.cols = cols;
        self.offsets.clear();
        self.offsets.push(0);
        self.columns.clear();
        self.values.clear();
    }

    /// Appends an entry to the current row.
    #[inline]
    pub(crate) fn push(&mut self, column: usize, value: f64) {
        debug_assert!(u32::try_from(column).is_ok());
        self.columns.push(column as u32);
        self.values.push(value);
    }

    /// Ends the current row.
    #[inline]
    pub(crate) fn end_row(&mut self) {
        self.offsets.push(self.columns.len());
    }

    #[inline]
    fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (lo, hi) = (self.offsets[i], self.offsets[i + 1]);
        (&self.columns[lo..hi], &self.values[lo..hi])
    }

    /// Appends the rows computed chunk by chunk, in chunk order (the row offsets serially, the
    /// entries copied in parallel).
    fn append_chunks(&mut self, chunks: &[ProductChunk]) {
        for chunk in chunks {
            for &len in &chunk.lengths {
                let last = *self.offsets.last().expect("starts with 0");
                self.offsets.push(last + len);
            }
        }
        let start = self.columns.len();
        let added: usize = chunks.iter().map(|c| c.columns.len()).sum();
        self.columns.resize(start + added, 0);
        self.values.resize(start + added, 0.0);
        copy_chunks(
            chunks,
            &mut self.columns[start..],
            &mut self.values[start..],
        );
    }

    /// Stored entries.
    pub(crate) fn nonzeros(&self) -> usize {
        self.values.len()
    }

    /// y = A x (in parallel over rows).
    fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, y)| {
                let (c, v) = self.row(i);
                *y = sparse_dot(v, c, x, |j| j as usize);
            });
    }

    /// y += A x.
    fn multiply_add(&self, x: &[f64], y: &mut [f64]) {
        y.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, y)| {
                let (c, v) = self.row(i);
                *y += sparse_dot(v, c, x, |j| j as usize);
            });
    }

    /// The transpose, into `out` (entries of each row in increasing column order).
    fn transpose_into(&self, out: &mut Csr, fill: &mut Vec<usize>) {
        out.rows = self.cols;
        out.cols = self.rows;
        out.offsets.clear();
        out.offsets.resize(self.cols + 1, 0);
        for &j in &self.columns {
            out.offsets[j as usize + 1] += 1;
        }
        for k in 0..self.cols {
            out.offsets[k + 1] += out.offsets[k];
        }
        out.columns.clear();
        out.columns.resize(self.nonzeros(), 0);
        out.values.clear();
        out.values.resize(self.nonzeros(), 0.0);
        fill.clear();
        fill.extend_from_slice(&out.offsets[..self.cols]);
        for i in 0..self.rows {
            let (c, v) = self.row(i);
            for (&j, &a) in c.iter().zip(v) {
                let j = j as usize;
                out.columns[fill[j]] = i as u32;
                out.values[fill[j]] = a;
                fill[j] += 1;
            }
        }
    }
}

/// Copies the entries of `chunks`, in order, into `columns` and `values` (exactly as long as
/// they are), splitting the chunks in halves copied in parallel.
fn copy_chunks(chunks: &[ProductChunk], columns: &mut [u32], values: &mut [f64]) {
    if chunks.len() <= 2 {
        let mut at = 0;
        for chunk in chunks {
            let len = chunk.columns.len();
            columns[at..at + len].copy_from_slice(&chunk.columns);
            values[at..at + len].copy_from_slice(&chunk.values);
            at += len;
        }
        return;
    }
    let (left, right) = chunks.split_at(chunks.len() / 2);
    let split: usize = left.iter().map(|c| c.columns.len()).sum();
    let (columns_left, columns_right) = columns.split_at_mut(split);
    let (values_left, values_right) = values.split_at_mut(split);
    rayon::join(
        || copy_chunks(left, columns_left, values_left),
        || copy_chunks(right, columns_right, values_right),
    );
}

/// Entries per parallel task of the V-cycle's vector updates: the coarse levels' few hundred
/// to few thousand entries are updated on one thread (splitting them costs more than it
/// saves).
const VECTOR_TASK: usize = 2048;

/// Rows per parallel task of a sparse product.
const PRODUCT_ROWS: usize = 512;

/// The partial result of a sparse product over one chunk of rows, kept between setups.
#[derive(Debug, Default)]
struct ProductChunk {
    marker: Vec<usize>,
    lengths: Vec<usize>,
    columns: Vec<u32>,
    values: Vec<f64>,
}

/// Builds `out` (`rows` x `cols`) in parallel over chunks of [`PRODUCT_ROWS`] rows, in row
/// order: `row(i, chunk)` appends row i's entries to `chunk.columns` and `chunk.values`, after
/// `prepare(chunk)` has readied the chunk's own scratch (`chunks`: buffers kept between uses).
fn rows_in_chunks<P, F>(
    (rows, cols): (usize, usize),
    out: &mut Csr,
    chunks: &mut Vec<ProductChunk>,
    prepare: P,
    row: F,
) where
    P: Fn(&mut ProductChunk) + Sync,
    F: Fn(usize, &mut ProductChunk) + Sync,
{
    let count = rows.div_ceil(PRODUCT_ROWS);
    chunks.resize_with(count.max(chunks.len()), ProductChunk::default);
    chunks[..count]
        .par_iter_mut()
        .enumerate()
        .for_each(|(k, chunk)| {
            prepare(chunk);
            chunk.lengths.clear();
            chunk.columns.clear();
            chunk.values.clear();
            for i in k * PRODUCT_ROWS..((k + 1) * PRODUCT_ROWS).min(rows) {
                let start = chunk.columns.len();
                row(i, chunk);
                chunk.lengths.push(chunk.columns.len() - start);
            }
        });
    out.reset(rows, cols);
    out.append_chunks(&chunks[..count]);
}

/// C = A B, in parallel over chunks of rows (each row's entries in the order its columns are
/// first reached, so the result does not depend on the thread count).
fn product_into(a: &Csr, b: &Csr, c: &mut Csr, chunks: &mut Vec<ProductChunk>) {
    let prepare = |chunk: &mut ProductChunk| {
        chunk.marker.clear();
        chunk.marker.resize(b.cols, usize::MAX);
    };
    rows_in_chunks((a.rows, b.cols), c, chunks, prepare, |i, chunk| {
        let start = chunk.columns.len();
        let (ac, av) = a.row(i);
        for (&m, &aim) in ac.iter().zip(av) {
            let (bc, bv) = b.row(m as usize);
            for (&j, &bmj) in bc.iter().zip(bv) {
                let at = chunk.marker[j as usize];
                if at != usize::MAX && at >= start {
                    chunk.values[at] += aim * bmj;
                } else {
                    chunk.marker[j as usize] = chunk.columns.len();
                    chunk.columns.push(j);
                    chunk.values.push(aim * bmj);
                }
            }
        }
    });
}

/// One level of the hierarchy: its matrix, the smoother, and the transfer to the next level.
#[derive(Debug, Default)]
struct Level {
    a: Csr,
    /// omega / a_ii of the damped Jacobi smoother.
    smoother: Vec<f64>,
    /// Prolongation from the next level (rows: this level).
    p: Csr,
    /// Restriction P^T to the next level.
    r: Csr,
}

/// Buffers of one level during a V-cycle.
#[derive(Debug, Default)]
struct Scratch {
    b: Vec<f64>,
    x: Vec<f64>,
    residual: Vec<f64>,
    /// The coarsest level's right-hand side and solution.
    coarse: DVector<f64>,
}

/// The settings of the hierarchy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AmgSettings {
    /// Strength threshold theta: a connection is strong when |a_ij| >= theta max_k |a_ik|
    /// (halved on each coarser level).
    pub strength: f64,
    /// Entries of a fine-level row below `filter` times the row's largest are dropped (added to
    /// the diagonal) before the setup, for rows of up to `dense_row` entries; `dense_filter`
    /// applies to denser rows (wide h_large stencils, whose small entries matter more).
    pub filter: f64,
    /// See `filter`.
    pub dense_filter: f64,
    /// See `filter`.
    pub dense_row: usize,
    /// Unknowns below which a level is solved densely.
    pub coarse_size: usize,
    /// Largest number of levels.
    pub max_levels: usize,
    /// Largest coarsest level solved densely: when coarsening stalls above it, the coarsest
    /// level is smoothed instead of factorised (a dense LU of n unknowns takes 8 n^2 bytes).
    pub max_dense: usize,
    /// Damped-Jacobi sweeps on a coarsest level too large to factorise.
    pub coarse_sweeps: usize,
}

impl Default for AmgSettings {
    fn default() -> Self {
        Self {
            strength: 0.25,
            filter: 0.25,
            dense_filter: 0.1,
            dense_row: 32,
            coarse_size: 400,
            max_levels: 12,
            max_dense: 2000,
            coarse_sweeps: 10,
        }
    }
}

impl AmgSettings {
    /// The settings for a PPE in `dimension` dimensions: the defaults in 2-D; in 3-D a
    /// dense-row limit that keeps the pair-mean rows (about 80 entries at k = 1.3) on the fine
    /// filter, and the 2-D strength threshold 0.25. Measured on the extruded Taylor-Green vortex
    /// (docs/periodic_3d.md, "AMG strength in 3-D"; 14,400 particles, 3 steps after one, 2
    /// threads): 0.25 takes 13.0 BiCGStab iterations per step in hybrid mode and 13.0 in fixed
    /// mode against 14.3 and 13.3 at 0.5 (hypre's suggestion for 3-D Laplacians), and the solve
    /// took less time in hybrid mode (38 against 81 us per particle-step on a loaded machine).
    pub(crate) fn for_dimension(dimension: usize) -> Self {
        let mut s = Self::default();
        if dimension == 3 {
            s.dense_row = 150;
        }
        s
    }
}

/// How the coarsest level is solved in a V-cycle.
#[derive(Debug, Default)]
enum CoarseSolve {
    /// Not set up yet.
    #[default]
    None,
    /// LU of the coarsest level's augmented matrix.
    Dense(nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>),
    /// Damped-Jacobi sweeps on the augmented coarsest operator A + s u v^T, u = P^T 1 and
    /// v = P^T w restricted to that level.
    Sweeps {
        sweeps: usize,
        shift: f64,
        ones: Vec<f64>,
        weights: Vec<f64>,
    },
}

/// A smoothed-aggregation hierarchy.
#[derive(Debug, Default)]
pub(crate) struct Amg {
    levels: Vec<Level>,
    coarse: CoarseSolve,
    scratch: Mutex<Vec<Scratch>>,
    buffers: SetupBuffers,
}

/// Buffers of the setup, kept between setups.
#[derive(Debug, Default)]
struct SetupBuffers {
    aggregate: Vec<usize>,
    first_pass: Vec<usize>,
    largest: Vec<f64>,
    fill: Vec<usize>,
    ones: Vec<f64>,
    weights: Vec<f64>,
    restricted: Vec<f64>,
    chunks: Vec<ProductChunk>,
    ap: Csr,
    tentative: Csr,
}

impl Amg {
    /// Rebuilds the hierarchy for the fine matrix given by `row`, the augmented term
    /// `shift` u w^T (u and w given; a shift of 0 for a regular matrix), reusing the buffers of an earlier setup (only the coarsest level's
    /// small dense matrix and its LU are allocated anew).
    ///
    /// `row(i)` gives row i of the fine matrix: its diagonal entry, and its off-diagonal columns
    /// and values. The finest level keeps only the strong entries of each row (the weak ones are
    /// added to the diagonal, so that constants stay in the null space): a cheaper operator for
    /// the smoother and the Galerkin products, and as good a preconditioner.
    pub(crate) fn setup<'a, R>(
        &mut self,
        n: usize,
        row: R,
        u: &[f64],
        w: &[f64],
        shift: f64,
        settings: &AmgSettings,
    ) where
        R: Fn(usize) -> (f64, &'a [u32], &'a [f64]) + Sync,
    {
        let b = &mut self.buffers;
        b.ones.clear();
        b.ones.extend_from_slice(u);
        b.weights.clear();
        b.weights.extend_from_slice(w);
        if self.levels.is_empty() {
            self.levels.push(Level::default());
        }
        // Measured on the Taylor-Green case: 0.25 suits pair-mean rows (about 20 entries), whose
        // iterations it leaves about unchanged (0.4 is cheaper on a lattice but needs a quarter
        // more iterations on a disordered set); wide rows (about 70) need 0.1 (0.25 and 0.4
        // double their iterations).
        let entries: usize = (0..n).map(|i| row(i).1.len()).sum();
        let filter = if entries <= settings.dense_row * n {
            settings.filter
        } else {
            settings.dense_filter
        };
        filter_into(n, &row, filter, &mut self.levels[0].a, &mut b.chunks);
        let mut theta = settings.strength;
        let mut used = 1;
        loop {
            let level = &mut self.levels[used - 1];
            let n = level.a.rows;
            smoother_into(&level.a, &mut level.smoother);
            if n <= settings.coarse_size || used >= settings.max_levels {
                break;
            }
            let count = aggregate(&level.a, theta, b);
            if count == 0 || count as f64 > 0.9 * n as f64 {
                break; // coarsening stalled
            }
            // Tentative prolongator: one 1 per row, in the row's aggregate.
            b.tentative.reset(n, count);
            for &g in &b.aggregate {
                if g != NO_AGGREGATE {
                    b.tentative.push(g, 1.0);
                }
                b.tentative.end_row();
            }
            if self.levels.len() == used {
                self.levels.push(Level::default());
            }
            let (upper, lower) = self.levels.split_at_mut(used);
            let (level, next) = (&mut upper[used - 1], &mut lower[0]);
            // P = P_tent - D^-1 omega A P_tent (the smoother's weights).
            product_into(&level.a, &b.tentative, &mut b.ap, &mut b.chunks);
            smoothed_prolongator(
                &b.ap,
                &level.smoother,
                &b.aggregate,
                count,
                &mut level.p,
                &mut b.chunks,
            );
            level.p.transpose_into(&mut level.r, &mut b.fill);
            product_into(&level.a, &level.p, &mut b.ap, &mut b.chunks);
            product_into(&level.r, &b.ap, &mut next.a, &mut b.chunks);
            // Carry the rank-one term down: s (P^T 1)(P^T w)^T.
            for v in [&mut b.ones, &mut b.weights] {
                b.restricted.clear();
                b.restricted.resize(count, 0.0);
                level.r.multiply(v, &mut b.restricted);
                std::mem::swap(v, &mut b.restricted);
            }
            used += 1;
            theta *= 0.5;
        }
        self.levels.truncate(used);
        self.setup_coarsest(shift, settings);
        let n = self
            .levels
            .last()
            .expect("at least the finest level")
            .a
            .rows;
        let mut scratch = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        scratch.resize_with(self.levels.len(), Scratch::default);
        for (s, level) in scratch.iter_mut().zip(&self.levels) {
            for v in [&mut s.b, &mut s.x, &mut s.residual] {
                v.clear();
                v.resize(level.a.rows, 0.0);
            }
        }
        if let (Some(s), CoarseSolve::Dense(_)) = (scratch.last_mut(), &self.coarse) {
            if s.coarse.len() != n {
                s.coarse = DVector::zeros(n);
            }
        }
    }

    /// The coarsest level's solve: densely with the rank-one term that makes it regular, or by
    /// sweeps where coarsening stalled above the dense limit. `self.buffers.ones` and
    /// `weights` hold P^T 1 and P^T w restricted to that level.
    fn setup_coarsest(&mut self, shift: f64, settings: &AmgSettings) {
        let b = &self.buffers;
        let last = self.levels.last().expect("at least the finest level");
        let n = last.a.rows;
        if n <= settings.max_dense {
            let mut dense = DMatrix::<f64>::zeros(n, n);
            for i in 0..n {
                let (c, v) = last.a.row(i);
                for (j, &x) in c.iter().map(|&j| j as usize).zip(v) {
                    dense[(i, j)] += x;
                }
                for j in 0..n {
                    dense[(i, j)] += shift * b.ones[i] * b.weights[j];
                }
            }
            self.coarse = CoarseSolve::Dense(dense.lu());
        } else {
            let (mut ones, mut weights) = match std::mem::take(&mut self.coarse) {
                CoarseSolve::Sweeps { ones, weights, .. } => (ones, weights),
                _ => (Vec::new(), Vec::new()),
            };
            ones.clone_from(&b.ones);
            weights.clone_from(&b.weights);
            self.coarse = CoarseSolve::Sweeps {
                sweeps: settings.coarse_sweeps,
                shift,
                ones,
                weights,
            };
        }
    }

    /// Whether the coarsest level is factorised (false where coarsening stalled above
    /// [`AmgSettings::max_dense`] and the level is smoothed instead).
    pub(crate) fn coarsest_is_dense(&self) -> bool {
        matches!(self.coarse, CoarseSolve::Dense(_))
    }

    /// Unknowns per level.
    pub(crate) fn sizes(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.a.rows).collect()
    }

    /// Operator complexity: stored entries of all levels over those of the finest.
    pub(crate) fn complexity(&self) -> f64 {
        let total: usize = self.levels.iter().map(|l| l.a.nonzeros()).sum();
        total as f64 / self.levels.first().map_or(1, |l| l.a.nonzeros()).max(1) as f64
    }

    /// One V-cycle on level l: scratch[0] belongs to level l and holds its right-hand side.
    fn cycle(&self, l: usize, scratch: &mut [Scratch]) {
        let level = &self.levels[l];
        let (s, below) = scratch.split_first_mut().expect("one scratch per level");
        if l + 1 == self.levels.len() {
            match &self.coarse {
                CoarseSolve::Dense(lu) => {
                    s.coarse.copy_from_slice(&s.b);
                    if lu.solve_mut(&mut s.coarse) {
                        s.x.copy_from_slice(s.coarse.as_slice());
                    } else {
                        s.x.fill(0.0);
                    }
                }
                CoarseSolve::Sweeps {
                    sweeps,
                    shift,
                    ones,
                    weights,
                } => {
                    // x <- x + D^-1 omega (b - (A + s u v^T) x), from x = 0.
                    s.x.fill(0.0);
                    for _ in 0..*sweeps {
                        level.a.multiply(&s.x, &mut s.residual);
                        let vx: f64 = weights.iter().zip(&s.x).map(|(w, x)| w * x).sum();
                        let c = shift * vx;
                        s.x.par_iter_mut()
                            .zip(s.residual.par_iter().zip(&s.b))
                            .zip(level.smoother.par_iter().zip(ones))
                            .with_min_len(VECTOR_TASK)
                            .for_each(|((x, (r, b)), (d, u))| *x += d * (b - r - c * u));
                    }
                }
                CoarseSolve::None => s.x.fill(0.0),
            }
            return;
        }
        // Pre-smoothing from zero: x = omega D^-1 b.
        s.x.par_iter_mut()
            .zip(&s.b)
            .zip(&level.smoother)
            .with_min_len(VECTOR_TASK)
            .for_each(|((x, b), d)| *x = d * b);
        level.a.multiply(&s.x, &mut s.residual);
        s.residual
            .par_iter_mut()
            .zip(&s.b)
            .with_min_len(VECTOR_TASK)
            .for_each(|(r, b)| *r = b - *r);
        level.r.multiply(&s.residual, &mut below[0].b);
        self.cycle(l + 1, below);
        level.p.multiply_add(&below[0].x, &mut s.x);
        // Post-smoothing: x += omega D^-1 (b - A x).
        level.a.multiply(&s.x, &mut s.residual);
        s.x.par_iter_mut()
            .zip(&s.b)
            .zip(s.residual.par_iter().zip(&level.smoother))
            .with_min_len(VECTOR_TASK)
            .for_each(|((x, b), (r, d))| *x += d * (b - r));
    }
}

impl Preconditioner for Amg {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        let mut scratch = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        scratch[0].b.copy_from_slice(r);
        self.cycle(0, &mut scratch);
        z.copy_from_slice(&scratch[0].x);
    }
}

/// The matrix of `row` with, in each row, only the entries |a_ij| >= theta max_k |a_ik| kept and
/// the others added to the diagonal (built in parallel over chunks of rows).
fn filter_into<'a, R>(n: usize, row: &R, theta: f64, out: &mut Csr, chunks: &mut Vec<ProductChunk>)
where
    R: Fn(usize) -> (f64, &'a [u32], &'a [f64]) + Sync,
{
    rows_in_chunks(
        (n, n),
        out,
        chunks,
        |_| {},
        |i, chunk| {
            let (diagonal, c, v) = row(i);
            let largest = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let start = chunk.columns.len();
            chunk.columns.push(i as u32);
            chunk.values.push(diagonal);
            let mut dropped = 0.0;
            for (&j, &x) in c.iter().zip(v) {
                if x.abs() >= theta * largest {
                    chunk.columns.push(j);
                    chunk.values.push(x);
                } else {
                    dropped += x;
                }
            }
            chunk.values[start] += dropped;
        },
    );
}

/// The smoothed prolongator P = P_tent - omega D^-1 A P_tent into `p`, from `ap` = A P_tent,
/// the smoother's omega / a_ii and each row's aggregate (P_tent has one 1 per row, there).
/// Built in parallel over chunks of rows (`chunks`: reused buffers).
fn smoothed_prolongator(
    ap: &Csr,
    smoother: &[f64],
    aggregate: &[usize],
    count: usize,
    p: &mut Csr,
    chunks: &mut Vec<ProductChunk>,
) {
    rows_in_chunks(
        (ap.rows, count),
        p,
        chunks,
        |_| {},
        |i, chunk| {
            let (c, v) = ap.row(i);
            let own = aggregate[i];
            // A row outside every aggregate (isolated) has an empty prolongator row.
            let mut seen_own = own == NO_AGGREGATE;
            for (&j, &x) in c.iter().zip(v) {
                let mut value = -smoother[i] * x;
                if j as usize == own {
                    value += 1.0;
                    seen_own = true;
                }
                chunk.columns.push(j);
                chunk.values.push(value);
            }
            if !seen_own {
                debug_assert!(u32::try_from(own).is_ok());
                chunk.columns.push(own as u32);
                chunk.values.push(1.0);
            }
        },
    );
}

/// omega / a_ii into `out`, with omega = (4/3) / rho, rho the Gershgorin bound on D^-1 A.
/// In parallel over rows (the largest ratio does not depend on the order it is taken in).
fn smoother_into(a: &Csr, out: &mut Vec<f64>) {
    out.clear();
    out.resize(a.rows, 0.0);
    let rho = out
        .par_iter_mut()
        .enumerate()
        .with_min_len(PRODUCT_ROWS)
        .map(|(i, d)| {
            let (c, v) = a.row(i);
            let mut sum = 0.0;
            for (j, &x) in c.iter().map(|&j| j as usize).zip(v) {
                if j == i {
                    *d = x;
                }
                sum += x.abs();
            }
            if *d != 0.0 {
                sum / d.abs()
            } else {
                0.0
            }
        })
        .reduce(|| 0.0, f64::max);
    let omega = if rho > 0.0 { 4.0 / (3.0 * rho) } else { 0.0 };
    out.par_iter_mut()
        .with_min_len(VECTOR_TASK)
        .for_each(|d| *d = if *d != 0.0 { omega / *d } else { 0.0 });
}

/// Greedy aggregation on the strong connections; fills `buffers.aggregate` (one per row) and
/// returns the number of aggregates.
/// The aggregate of a row that belongs to none (an isolated row).
const NO_AGGREGATE: usize = usize::MAX;

fn aggregate(a: &Csr, theta: f64, buffers: &mut SetupBuffers) -> usize {
    const NONE: usize = NO_AGGREGATE;
    let n = a.rows;
    // Strength relative to the row's largest off-diagonal magnitude: high-order Laplacian rows
    // mix many small entries of both signs, which a diagonal-based measure calls all weak.
    let SetupBuffers {
        aggregate,
        first_pass,
        largest,
        ..
    } = buffers;
    largest.clear();
    largest.resize(n, 0.0);
    largest
        .par_iter_mut()
        .enumerate()
        .with_min_len(PRODUCT_ROWS)
        .for_each(|(i, m)| {
            let (c, v) = a.row(i);
            for (j, &x) in c.iter().map(|&j| j as usize).zip(v) {
                if j != i {
                    *m = m.max(x.abs());
                }
            }
        });
    let strong = |i: usize, j: usize, x: f64| j != i && x.abs() >= theta * largest[i];
    aggregate.clear();
    aggregate.resize(n, NONE);
    let mut count = 0;
    // Pass 1: roots whose strong neighbourhood is still free.
    for i in 0..n {
        if aggregate[i] != NONE {
            continue;
        }
        let (c, v) = a.row(i);
        let free = c
            .iter()
            .map(|&j| j as usize)
            .zip(v)
            .all(|(j, &x)| !strong(i, j, x) || aggregate[j] == NONE);
        // An isolated row (no off-diagonal entry) roots no aggregate (pass 3).
        if !free || largest[i] == 0.0 {
            continue;
        }
        aggregate[i] = count;
        for (j, &x) in c.iter().map(|&j| j as usize).zip(v) {
            if strong(i, j, x) {
                aggregate[j] = count;
            }
        }
        count += 1;
    }
    // Pass 2: stragglers join the aggregate of their strongest aggregated neighbour.
    first_pass.clear();
    first_pass.extend_from_slice(aggregate);
    for (i, g) in aggregate.iter_mut().enumerate() {
        if *g != NONE {
            continue;
        }
        let (c, v) = a.row(i);
        let mut best = (NONE, 0.0);
        for (j, &x) in c.iter().map(|&j| j as usize).zip(v) {
            if strong(i, j, x) && first_pass[j] != NONE && x.abs() > best.1 {
                best = (first_pass[j], x.abs());
            }
        }
        *g = best.0;
    }
    // Pass 3: what is left (no strong aggregated neighbour) forms aggregates of its own, except
    // rows without off-diagonal entries (Dirichlet rows: dry walls, free-surface particles out
    // of every stencil), which the smoother solves exactly: they stay out of the coarse levels
    // (no aggregate, an empty prolongator row) instead of stalling the coarsening as singletons.
    for (i, g) in aggregate.iter_mut().enumerate() {
        if *g != NONE {
            continue;
        }
        if largest[i] > 0.0 {
            *g = count;
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sparse matrix from a dense one (zeros left out).
    fn sparse(dense: &[Vec<f64>]) -> Csr {
        let mut a = Csr::default();
        a.reset(dense.len(), dense[0].len());
        for row in dense {
            for (j, &x) in row.iter().enumerate() {
                if x != 0.0 {
                    a.push(j, x);
                }
            }
            a.end_row();
        }
        a
    }

    fn dense(a: &Csr) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; a.cols]; a.rows];
        for (i, row) in d.iter_mut().enumerate() {
            let (c, v) = a.row(i);
            for (j, &x) in c.iter().map(|&j| j as usize).zip(v) {
                row[j] += x;
            }
        }
        d
    }

    /// Products and transposes against dense arithmetic, on matrices taller than one chunk.
    #[test]
    fn sparse_products_match_dense_ones() {
        let (n, m) = (1300, 7);
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| match (i as i64 - j as i64).abs() {
                        0 => 4.0,
                        1 => -1.0 - 0.001 * i as f64,
                        37 => 0.25,
                        _ => 0.0,
                    })
                    .collect()
            })
            .collect();
        let p: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..m)
                    .map(|k| {
                        if (i * 7 / n) == k {
                            1.0 + k as f64
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let (sa, sp) = (sparse(&a), sparse(&p));
        let mut chunks = Vec::new();
        let mut ap = Csr::default();
        product_into(&sa, &sp, &mut ap, &mut chunks);
        let mut pt = Csr::default();
        sp.transpose_into(&mut pt, &mut Vec::new());
        let mut ptap = Csr::default();
        product_into(&pt, &ap, &mut ptap, &mut chunks);
        let got = dense(&ptap);
        for r in 0..m {
            for c in 0..m {
                let mut exact = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        exact += p[i][r] * a[i][j] * p[j][c];
                    }
                }
                assert!(
                    (got[r][c] - exact).abs() <= 1e-12 * exact.abs().max(1.0),
                    "({r}, {c}): {} vs {exact}",
                    got[r][c]
                );
            }
        }
    }

    /// A matrix without connections (diagonal) cannot be coarsened: every unknown is an
    /// aggregate of its own, so the setup stops at one level of 5,000 unknowns, builds
    /// no dense matrix (a 5,000 x 5,000 LU would take 200 MB), and the sweeps still make the
    /// preconditioner nearly exact on it.
    #[test]
    fn stalled_coarsening_is_capped_and_smoothed() {
        let n = 5000;
        let rows: Vec<(f64, Vec<u32>, Vec<f64>)> = (0..n)
            .map(|i| (-(2.0 + (i % 7) as f64), Vec::new(), Vec::new()))
            .collect();
        let w = vec![1.0 / n as f64; n];
        let mut amg = Amg::default();
        let settings = AmgSettings::default();
        amg.setup(
            n,
            |i| (rows[i].0, &rows[i].1[..], &rows[i].2[..]),
            &vec![1.0; n],
            &w,
            1e-3,
            &settings,
        );
        assert_eq!(amg.sizes(), vec![n]);
        assert!(!amg.coarsest_is_dense(), "a dense coarsest level of {n}");
        // M r for r = A e: the sweeps recover e to the accuracy of 10 damped-Jacobi sweeps on a
        // diagonal operator (omega = 4/3 / rho with rho ~ 1: error factor (1/3)^10).
        let e: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let ae: Vec<f64> = (0..n).map(|i| rows[i].0 * e[i]).collect();
        let mut z = vec![0.0; n];
        amg.apply(&ae, &mut z);
        let err = e
            .iter()
            .zip(&z)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-3, "coarsest sweeps left an error of {err}");
        // A small matrix is still factorised.
        let small = 300;
        amg.setup(
            small,
            |i| (rows[i].0, &rows[i].1[..], &rows[i].2[..]),
            &vec![1.0; small],
            &w[..small],
            1e-3,
            &settings,
        );
        assert!(amg.coarsest_is_dense());
    }

    /// On a 2-D Laplacian the hierarchy coarsens and one V-cycle reduces the error of a rough
    /// vector.
    #[test]
    fn v_cycle_reduces_the_error_of_a_laplacian() {
        let side = 60;
        let n = side * side;
        let mut rows: Vec<(f64, Vec<u32>, Vec<f64>)> = Vec::with_capacity(n);
        for y in 0..side {
            for x in 0..side {
                let mut cols = Vec::new();
                for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (xx, yy) = (
                        (x as i64 + dx).rem_euclid(side as i64),
                        (y as i64 + dy).rem_euclid(side as i64),
                    );
                    cols.push((yy as usize * side + xx as usize) as u32);
                }
                rows.push((-4.0, cols, vec![1.0; 4]));
            }
        }
        let w = vec![1.0 / n as f64; n];
        let mut amg = Amg::default();
        amg.setup(
            n,
            |i| (rows[i].0, &rows[i].1[..], &rows[i].2[..]),
            &vec![1.0; n],
            &w,
            4.0,
            &AmgSettings::default(),
        );
        let sizes = amg.sizes();
        assert!(sizes.len() >= 2 && sizes[1] < n / 3, "levels {sizes:?}");
        // Error propagation of the preconditioned Richardson step: e <- e - M A e on a
        // zero-mean rough vector.
        let e: Vec<f64> = (0..n)
            .map(|i| if (i * 7919) % 13 < 6 { 1.0 } else { -1.0 })
            .collect();
        let mean = e.iter().sum::<f64>() / n as f64;
        let e: Vec<f64> = e.iter().map(|v| v - mean).collect();
        let mut ae = vec![0.0; n];
        for (i, (d, c, v)) in rows.iter().enumerate() {
            ae[i] = d * e[i]
                + c.iter()
                    .zip(v)
                    .map(|(&j, x)| x * e[j as usize])
                    .sum::<f64>();
        }
        let mut z = vec![0.0; n];
        amg.apply(&ae, &mut z);
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let after: Vec<f64> = e.iter().zip(&z).map(|(e, z)| e - z).collect();
        let reduction = norm(&after) / norm(&e);
        // Measured 0.32 (levels 3,600, 600, 63); bound 0.5.
        assert!(
            reduction < 0.5,
            "one V-cycle reduced the error only to {reduction}"
        );
    }
}
