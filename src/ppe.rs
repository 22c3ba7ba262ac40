//! The pressure Poisson equation (method.md §4, step 3): assembly from the high-order Laplacian
//! stencils and solution with faer.
//!
//! Row i of the matrix is particle i's Laplacian stencil: A_ij = c_ij, A_ii = -sum_j c_ij. The
//! stencil annihilates constants, so A is singular (with no Dirichlet boundary, periodic or not).
//! The solver works on the augmented operator A + s 1 w^T (w the normalised particle volumes,
//! s the mean |A_ii|), which is regular and whose solution satisfies A p = b - gamma 1 with the
//! one constant gamma that makes the right-hand side consistent: the discrete counterpart of
//! removing the right-hand side's mean. The pressure level is then fixed to a zero
//! volume-weighted mean.
//!
//! Solvers: BiCGSTAB with a Jacobi preconditioner (faer's matrix-free BiCGSTAB over our own
//! parallel, deterministic product) and sparse LU of the bordered matrix [A 1; w^T 0] (faer).
//! All faer calls of the crate live in this module.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::matrix_free::bicgstab::{bicgstab, bicgstab_scratch, BicgParams};
use faer::matrix_free::{IdentityPrecond, InitialGuessStatus, LinOp, Precond};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, MatRef, Par};
use rayon::prelude::*;

use crate::operators::{Stencils, BLOCK};

/// The linear solver of the PPE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PpeSolverKind {
    /// BiCGSTAB with a Jacobi preconditioner, warm-started from the previous pressure (default).
    BiCgStabJacobi,
    /// Sparse LU (faer) of the bordered system; direct, exact to round-off, more memory.
    SparseLu,
}

impl PpeSolverKind {
    /// Every solver.
    pub fn all() -> [PpeSolverKind; 2] {
        [PpeSolverKind::BiCgStabJacobi, PpeSolverKind::SparseLu]
    }

    /// A short lower-case name ("jacobi", "lu").
    pub fn name(self) -> &'static str {
        match self {
            PpeSolverKind::BiCgStabJacobi => "jacobi",
            PpeSolverKind::SparseLu => "lu",
        }
    }
}

/// Outcome of one PPE solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PpeReport {
    /// Krylov iterations (0 for the direct solver).
    pub iterations: usize,
    /// Final relative residual |b - gamma 1 - A p| / |b| computed afresh after the solve.
    pub relative_residual: f64,
    /// Number of stored off-diagonal non-zeros of A.
    pub nonzeros: usize,
    /// Whether the tolerance was reached within the iteration limit.
    pub converged: bool,
    /// Whether the solve diverged: breakdown, a non-finite or a growing residual.
    pub diverged: bool,
    /// The particle with the largest final residual.
    pub worst: usize,
}

/// Buffers of a PPE solve, kept between steps so that a warm solver allocates nothing.
#[derive(Default)]
pub struct PpeWork {
    residual: Vec<f64>,
    krylov: Option<(usize, MemBuffer)>,
}

impl std::fmt::Debug for PpeWork {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PpeWork")
            .field("residual", &self.residual.len())
            .field("krylov_rows", &self.krylov.as_ref().map(|k| k.0))
            .finish()
    }
}

/// One block of consecutive rows of the PPE matrix (the blocks of the stencils it comes from).
#[derive(Debug, Default)]
struct RowBlock {
    /// Row offsets within the block.
    offsets: Vec<usize>,
    columns: Vec<u32>,
    values: Vec<f64>,
}

/// The PPE matrix: off-diagonal rows in blocks of consecutive particles, the diagonal, and the
/// constraint weights.
#[derive(Debug, Default)]
pub struct PpeMatrix {
    blocks: Vec<RowBlock>,
    diagonal: Vec<f64>,
    weights: Vec<f64>,
    shift: f64,
    inverse_diagonal: Vec<f64>,
}

impl PpeMatrix {
    /// An empty matrix; call [`PpeMatrix::assemble`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Assembles A from the Laplacian rows of `stencils`, with `volumes` as constraint weights.
    pub fn assemble(&mut self, stencils: &Stencils, volumes: &[f64]) {
        let n = stencils.len();
        self.diagonal.clear();
        self.diagonal.resize(n, 0.0);
        self.blocks
            .resize_with(stencils.block_count(), RowBlock::default);
        self.blocks
            .par_iter_mut()
            .zip(self.diagonal.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (block, diagonal))| {
                let (offsets, columns, coefficients) = stencils.block(b);
                block.offsets.clear();
                block.offsets.extend_from_slice(offsets);
                block.columns.clear();
                block.columns.extend_from_slice(columns);
                block.values.clear();
                block
                    .values
                    .extend(coefficients.iter().map(|c| c[2] + c[4]));
                for (k, d) in diagonal.iter_mut().enumerate() {
                    *d = -block.values[offsets[k]..offsets[k + 1]]
                        .iter()
                        .sum::<f64>();
                }
            });
        let total: f64 = volumes.iter().sum();
        self.weights.clear();
        self.weights.extend(volumes.iter().map(|v| v / total));
        self.shift = self.diagonal.iter().map(|d| d.abs()).sum::<f64>() / n.max(1) as f64;
        self.inverse_diagonal.clear();
        let (w, s) = (&self.weights, self.shift);
        self.inverse_diagonal
            .extend(self.diagonal.iter().zip(w).map(|(&d, &wi)| {
                let a = d + s * wi;
                if a != 0.0 {
                    1.0 / a
                } else {
                    1.0
                }
            }));
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.diagonal.len()
    }

    /// True for a matrix with no row.
    pub fn is_empty(&self) -> bool {
        self.diagonal.is_empty()
    }

    /// The diagonal A_ii = -sum_j c_ij.
    pub fn diagonal(&self) -> &[f64] {
        &self.diagonal
    }

    /// Stored off-diagonal non-zeros.
    pub fn nonzeros(&self) -> usize {
        self.blocks.iter().map(|b| b.values.len()).sum()
    }

    /// y = A x (the singular operator itself).
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(BLOCK)
            .zip(self.blocks.par_iter())
            .enumerate()
            .for_each(|(b, (y, block))| {
                let first = b * BLOCK;
                for (k, yk) in y.iter_mut().enumerate() {
                    let i = first + k;
                    let mut s = self.diagonal[i] * x[i];
                    for m in block.offsets[k]..block.offsets[k + 1] {
                        s += block.values[m] * x[block.columns[m] as usize];
                    }
                    *yk = s;
                }
            });
    }

    /// w . x, summed in a fixed order.
    fn weighted_sum(&self, x: &[f64]) -> f64 {
        self.weights.iter().zip(x).map(|(w, x)| w * x).sum()
    }

    /// y = (A + s 1 w^T) x.
    fn multiply_augmented(&self, x: &[f64], y: &mut [f64]) {
        self.multiply(x, y);
        let c = self.shift * self.weighted_sum(x);
        y.par_iter_mut().for_each(|v| *v += c);
    }

    /// Solves for p given the right-hand side b; `p` holds the warm start on entry.
    /// Returns the report; the pressure is left with zero volume-weighted mean.
    pub fn solve(
        &self,
        kind: PpeSolverKind,
        b: &[f64],
        p: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
        buffers: &mut PpeWork,
    ) -> PpeReport {
        let work = &mut buffers.residual;
        let n = self.len();
        let mut report = PpeReport {
            nonzeros: self.nonzeros(),
            ..PpeReport::default()
        };
        // Start from the warm start with its level removed: the augmented operator's solution
        // has w . p = gamma / s, close to zero.
        let mean = self.weighted_sum(p);
        p.iter_mut().for_each(|v| *v -= mean);
        // The starting residual of the augmented system, to recognise a diverging solve.
        work.clear();
        work.resize(n, 0.0);
        self.multiply_augmented(p, work);
        let initial: f64 = b
            .iter()
            .zip(work.iter())
            .map(|(b, a)| (b - a) * (b - a))
            .sum::<f64>()
            .sqrt();
        let gamma = match kind {
            PpeSolverKind::BiCgStabJacobi => {
                let params = BicgParams {
                    initial_guess: InitialGuessStatus::MaybeNonZero,
                    abs_tolerance: 0.0,
                    rel_tolerance: tolerance,
                    max_iters: max_iterations,
                    ..BicgParams::default()
                };
                let op = Augmented(self);
                let pre = Jacobi(self);
                // The scratch size depends only on n: reallocate when n changes.
                if buffers.krylov.as_ref().map(|k| k.0) != Some(n) {
                    let req = bicgstab_scratch(&pre, &pre, &op, 1, Par::Seq);
                    buffers.krylov = Some((n, MemBuffer::new(req)));
                }
                let (_, buffer) = buffers.krylov.as_mut().expect("allocated above");
                let stack = MemStack::new(buffer);
                let result = bicgstab(
                    MatMut::from_column_major_slice_mut(p, n, 1),
                    IdentityPrecond { dim: n },
                    &pre,
                    &op,
                    MatRef::from_column_major_slice(b, n, 1),
                    params,
                    |_| {},
                    Par::Seq,
                    stack,
                );
                // faer reports every failure as NoConvergence (a breakdown leaves NaN, which the
                // residual below catches).
                report.iterations = match result {
                    Ok(info) => info.iter_count,
                    Err(_) => max_iterations,
                };
                // The augmented equation's constant: A p = b - s (w . p) 1.
                self.shift * self.weighted_sum(p)
            }
            PpeSolverKind::SparseLu => {
                // A failed factorisation leaves NaN, which the residual check reports.
                self.solve_lu(b, p).unwrap_or_else(|_| {
                    p.iter_mut().for_each(|v| *v = f64::NAN);
                    f64::NAN
                })
            }
        };
        // The true residual of A p = b - gamma 1.
        work.clear();
        work.resize(n, 0.0);
        self.multiply(p, work);
        let (mut r2, mut b2, mut worst) = (0.0, 0.0, (0, 0.0f64));
        for i in 0..n {
            let r = b[i] - gamma - work[i];
            r2 += r * r;
            b2 += b[i] * b[i];
            // A NaN residual counts as the worst.
            let size = if r.is_nan() { f64::INFINITY } else { r.abs() };
            if size > worst.1 {
                worst = (i, size);
            }
        }
        report.worst = worst.0;
        report.relative_residual = if b2 > 0.0 {
            (r2 / b2).sqrt()
        } else {
            r2.sqrt()
        };
        report.converged = report.relative_residual.is_finite()
            && (report.relative_residual <= tolerance * 1.000_001 || b2 == 0.0 && r2 == 0.0);
        // A direct solve that misses the tolerance cannot be helped by more iterations: the
        // matrix is (numerically) singular, which counts as divergence.
        report.diverged = !report.converged
            && (kind == PpeSolverKind::SparseLu
                || !r2.is_finite()
                || r2.sqrt() > 10.0 * initial.max(f64::MIN_POSITIVE));
        // Fix the pressure level: zero volume-weighted mean.
        let mean = self.weighted_sum(p);
        p.iter_mut().for_each(|v| *v -= mean);
        report
    }

    /// Direct solve of the bordered system [A s1; s n w^T 0] [p; gamma / s] = [b; 0] (the border
    /// scaled like the matrix); returns gamma.
    fn solve_lu(&self, b: &[f64], p: &mut [f64]) -> Result<f64, String> {
        let n = self.len();
        let s = self.shift;
        let row_scale = s * n as f64;
        let mut triplets = Vec::with_capacity(self.nonzeros() + 3 * n);
        for i in 0..n {
            let block = &self.blocks[i / BLOCK];
            let k = i % BLOCK;
            triplets.push(Triplet::new(i, i, self.diagonal[i]));
            for m in block.offsets[k]..block.offsets[k + 1] {
                triplets.push(Triplet::new(i, block.columns[m] as usize, block.values[m]));
            }
            triplets.push(Triplet::new(i, n, s));
            triplets.push(Triplet::new(n, i, row_scale * self.weights[i]));
        }
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n + 1, n + 1, &triplets)
            .map_err(|e| format!("{e:?}"))?;
        let lu = a.sp_lu().map_err(|e| format!("{e:?}"))?;
        let mut x = vec![0.0; n + 1];
        x[..n].copy_from_slice(b);
        use faer::linalg::solvers::SolveCore;
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut x, n + 1, 1),
        );
        // One step of iterative refinement against the bordered system.
        let mut r = vec![0.0; n + 1];
        self.multiply(&x[..n], &mut r[..n]);
        for i in 0..n {
            r[i] = b[i] - r[i] - s * x[n];
        }
        r[n] = -row_scale * self.weighted_sum(&x[..n]);
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut r, n + 1, 1),
        );
        for (xi, ri) in x.iter_mut().zip(&r) {
            *xi += ri;
        }
        p.copy_from_slice(&x[..n]);
        Ok(s * x[n])
    }
}

/// The augmented operator A + s 1 w^T as a faer linear operator.
#[derive(Debug)]
struct Augmented<'a>(&'a PpeMatrix);

/// Jacobi preconditioner of the augmented operator.
#[derive(Debug)]
struct Jacobi<'a>(&'a PpeMatrix);

fn column<'a>(m: MatRef<'a, f64>) -> &'a [f64] {
    m.col(0)
        .try_as_col_major()
        .expect("contiguous column")
        .as_slice()
}

fn column_mut<'a>(m: MatMut<'a, f64>) -> &'a mut [f64] {
    m.col_mut(0)
        .try_as_col_major_mut()
        .expect("contiguous column")
        .as_slice_mut()
}

impl LinOp<f64> for Augmented<'_> {
    fn apply_scratch(&self, _: usize, _: Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.0.len()
    }
    fn ncols(&self) -> usize {
        self.0.len()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _: Par, _: &mut MemStack) {
        assert_eq!(rhs.ncols(), 1);
        self.0.multiply_augmented(column(rhs), column_mut(out));
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s);
    }
}

impl LinOp<f64> for Jacobi<'_> {
    fn apply_scratch(&self, _: usize, _: Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.0.len()
    }
    fn ncols(&self) -> usize {
        self.0.len()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _: Par, _: &mut MemStack) {
        let (x, y) = (column(rhs), column_mut(out));
        for ((y, x), d) in y.iter_mut().zip(x).zip(&self.0.inverse_diagonal) {
            *y = x * d;
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s);
    }
}

impl Precond<f64> for Jacobi<'_> {
    fn apply_in_place_scratch(&self, _: usize, _: Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn apply_in_place(&self, rhs: MatMut<'_, f64>, _: Par, _: &mut MemStack) {
        for (x, d) in column_mut(rhs).iter_mut().zip(&self.0.inverse_diagonal) {
            *x *= d;
        }
    }
    fn conj_apply_in_place(&self, rhs: MatMut<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply_in_place(rhs, par, s);
    }
}
