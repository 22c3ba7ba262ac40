//! The pressure Poisson equation (docs/method.md, "The pressure Poisson equation"): assembly from
//! the high-order Laplacian stencils and its solution.
//!
//! Row i of a fluid particle is its Laplacian stencil: A_ij = c_ij, A_ii = -sum_j c_ij. A wall
//! particle's row is its pressure extrapolation (`crate::walls::WallRows`),
//! -s (p_w - sum_f alpha_wf p_f) = -s beta_w, and a free-surface particle's row is -s p_i = 0
//! (its column is left out of the other rows: p_i is known); s, the mean |A_ii| of the fluid
//! rows, scales those rows like the others, with the Laplacian rows' signs. The stencil annihilates constants, so without a
//! free-surface row A is singular (periodic or closed domains). The solver then works on the
//! augmented operator A + s u w^T (w the normalised fluid volumes, u the indicator of the fluid
//! rows), which is regular and whose solution satisfies A p = b - gamma u with the one constant
//! gamma that makes the right-hand side consistent: the discrete counterpart of removing the
//! right-hand side's mean. The pressure level is then fixed to a zero volume-weighted mean over
//! the fluid. With a free surface A is regular and solved as it is.
//!
//! Solvers: BiCGSTAB (the crate's own, deterministic whatever the thread count) preconditioned
//! by smoothed-aggregation algebraic multigrid (default) or by Jacobi, and sparse LU of the
//! bordered matrix [A 1; w^T 0] (faer). All faer calls of the crate live in this module.

mod amg;
mod krylov;
mod warm_start;

pub(crate) use warm_start::PressureHistory;

use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut};
use rayon::prelude::*;

use amg::{Amg, AmgSettings};
use krylov::{
    add_partials, bicgstab, chunk_dots, dots_of, BicgstabWork, DotWith, Operator, Outcome,
    Preconditioner, CHUNK,
};

use crate::operators::{Stencils, BLOCK};
use crate::parallel::sparse_dot;
use crate::space::Space;
use crate::walls::WallRows;

/// The boundary rows of the PPE: free-surface (Dirichlet) particles and wall particles.
#[derive(Debug, Clone, Copy, Default)]
pub struct Boundaries<'a> {
    /// Particles whose pressure is 0 (the free surface); empty for none.
    pub dirichlet: &'a [bool],
    /// Whether each particle is a wall particle (empty for none).
    pub wall: &'a [bool],
    /// The wall particles' extrapolation rows (needed when `wall` flags any).
    pub wall_rows: Option<&'a WallRows>,
}

impl Boundaries<'_> {
    #[inline]
    fn is_dirichlet(&self, i: usize) -> bool {
        !self.dirichlet.is_empty() && self.dirichlet[i]
    }

    #[inline]
    fn is_wall(&self, i: usize) -> bool {
        !self.wall.is_empty() && self.wall[i]
    }
}

/// The linear solver of the PPE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PpeSolverKind {
    /// BiCGSTAB with a Jacobi preconditioner, warm-started from the previous pressure.
    BiCgStabJacobi,
    /// Sparse LU (faer) of the bordered system; direct, exact to round-off, more memory.
    SparseLu,
    /// BiCGSTAB preconditioned by one smoothed-aggregation AMG V-cycle, warm-started from the
    /// previous pressure (default).
    BiCgStabAmg,
}

impl PpeSolverKind {
    /// Every solver.
    pub fn all() -> [PpeSolverKind; 3] {
        [
            PpeSolverKind::BiCgStabAmg,
            PpeSolverKind::BiCgStabJacobi,
            PpeSolverKind::SparseLu,
        ]
    }

    /// A short lower-case name ("amg", "jacobi", "lu").
    pub fn name(self) -> &'static str {
        match self {
            PpeSolverKind::BiCgStabAmg => "amg",
            PpeSolverKind::BiCgStabJacobi => "jacobi",
            PpeSolverKind::SparseLu => "lu",
        }
    }
}

/// Outcome of one PPE solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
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

/// Buffers of a PPE solve, kept between steps (vectors, the multigrid hierarchy's storage).
#[derive(Debug, Default)]
pub struct PpeWork {
    residual: Vec<f64>,
    krylov: BicgstabWork,
    /// The kept multigrid hierarchy (or one being built in its place).
    amg: Amg,
    /// The hierarchy of a solve that failed on the kept one, for that solve.
    spare: Amg,
    /// What the kept hierarchy was built for and how many kept solves it served (None: no
    /// hierarchy, or it is stale or being rebuilt).
    kept: Option<MultigridUse>,
    /// What the last solve did to the hierarchy, kept by [`PpeWork::commit`] (or by the next
    /// solve) and dropped by [`PpeWork::discard`].
    pending: Option<Pending>,
    /// Whether the last AMG solve built a hierarchy.
    last_built: bool,
    /// The warm start of a solve on a reused hierarchy (restored if that solve fails).
    warm_start: Vec<f64>,
    /// The other candidate of [`PpeMatrix::choose_initial_guess`] with its level removed.
    candidate: Vec<f64>,
}

/// The matrix a multigrid hierarchy was built from, as far as reusing it is concerned, and how
/// many solves it has served.
#[derive(Debug, Clone, Default)]
struct MultigridUse {
    /// The augmentation's direction (1 on fluid rows, 0 on boundary rows): which rows are
    /// boundary rows, and the matrix size.
    ones: Vec<f64>,
    shift: f64,
    dimension: usize,
    solves: usize,
}

impl MultigridUse {
    /// Makes this the use of a hierarchy just built for `a` (reusing the buffer).
    fn set_built_for(&mut self, a: &PpeMatrix) {
        self.ones.clear();
        self.ones.extend_from_slice(&a.ones);
        self.shift = a.shift;
        self.dimension = a.dimension;
        self.solves = 1;
    }

    /// Whether a hierarchy built for this matrix may serve `a` after `reuse` solves at most.
    fn serves(&self, a: &PpeMatrix, reuse: usize) -> bool {
        // The shift and the row scale follow the matrix's entries: only whether the matrix is
        // augmented counts.
        self.solves < reuse
            && (self.shift == 0.0) == (a.shift == 0.0)
            && self.dimension == a.dimension
            && self.ones == a.ones
    }
}

/// The effect of a solve on the kept hierarchy, applied when the solve is kept.
#[derive(Debug)]
enum Pending {
    /// The kept hierarchy served one more solve.
    Reused,
    /// A hierarchy was built in the kept one's place.
    Built(MultigridUse),
    /// The solve failed on the kept hierarchy and succeeded or failed on the spare one.
    BuiltSpare(MultigridUse),
}

impl PpeWork {
    /// Drops the multigrid hierarchy's reuse: the next AMG solve builds a new one.
    pub fn invalidate_multigrid(&mut self) {
        self.kept = None;
        self.pending = None;
    }

    /// Keeps what the last solve did to the multigrid hierarchy (a solver calls it when the
    /// step commits; a new solve does it for the one before unless [`PpeWork::discard`] came
    /// in between).
    pub fn commit(&mut self) {
        match self.pending.take() {
            None => {}
            Some(Pending::Reused) => {
                if let Some(kept) = self.kept.as_mut() {
                    kept.solves += 1;
                }
            }
            Some(Pending::Built(use_)) => self.kept = Some(use_),
            Some(Pending::BuiltSpare(use_)) => {
                std::mem::swap(&mut self.amg, &mut self.spare);
                self.kept = Some(use_);
            }
        }
    }

    /// Forgets what the last solve did to the multigrid hierarchy (a failed step): the next
    /// solve sees the hierarchy as it was kept before it, or builds one where the failed solve
    /// rebuilt it in place.
    pub fn discard(&mut self) {
        self.pending = None;
    }

    /// Whether the last AMG solve built its hierarchy (false when it reused one).
    pub fn multigrid_was_built(&self) -> bool {
        self.last_built
    }

    /// Unknowns per level of the last multigrid hierarchy (empty before the first AMG solve).
    pub fn multigrid_sizes(&self) -> Vec<usize> {
        self.last_amg().sizes()
    }

    /// Operator complexity of the last multigrid hierarchy (entries of all levels over the
    /// finest level's).
    pub fn multigrid_complexity(&self) -> f64 {
        self.last_amg().complexity()
    }

    /// Whether the last hierarchy's coarsest level was factorised (false where coarsening
    /// stalled with too many unknowns left, and that level was smoothed instead).
    pub fn multigrid_coarsest_is_dense(&self) -> bool {
        self.last_amg().coarsest_is_dense()
    }

    /// The hierarchy the last AMG solve ended on.
    fn last_amg(&self) -> &Amg {
        match self.pending {
            Some(Pending::BuiltSpare(_)) => &self.spare,
            _ => &self.amg,
        }
    }
}

/// One block of consecutive rows of the PPE matrix (the blocks of the stencils it comes from).
#[derive(Debug, Default)]
struct RowBlock {
    /// Row offsets within the block.
    offsets: Vec<usize>,
    columns: Vec<u32>,
    values: Vec<f64>,
    /// The buffers the boundary rows are written into (then swapped with the rows above).
    spare: (Vec<usize>, Vec<u32>, Vec<f64>),
}

/// The PPE matrix: off-diagonal rows in blocks of consecutive particles, the diagonal, and the
/// constraint weights.
#[derive(Debug, Default)]
pub struct PpeMatrix {
    blocks: Vec<RowBlock>,
    diagonal: Vec<f64>,
    weights: Vec<f64>,
    /// The augmentation's direction u: 1 on fluid rows, 0 on boundary rows.
    ones: Vec<f64>,
    /// s of the augmentation (0 when the matrix is regular: a free surface is present).
    shift: f64,
    /// s of the boundary rows' scaling.
    row_scale: f64,
    inverse_diagonal: Vec<f64>,
    /// The space dimension of the stencils the matrix was assembled from (it selects the
    /// multigrid settings).
    dimension: usize,
}

impl PpeMatrix {
    /// An empty matrix; call [`PpeMatrix::assemble`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Assembles A from the Laplacian rows of `stencils`, with `volumes` as constraint weights
    /// (every particle a fluid particle, no free surface).
    pub fn assemble<S: Space>(&mut self, stencils: &Stencils<S>, volumes: &[f64]) {
        let mut no_rhs = [];
        self.assemble_with(stencils, volumes, &Boundaries::default(), &mut no_rhs);
    }

    /// Assembles A with its boundary rows, and sets the right-hand side of those rows in `rhs`
    /// (0 on the free surface, s beta_w at walls; `rhs` may be empty without boundaries).
    ///
    /// Panics when `boundaries` flags a row and `rhs` has fewer entries than the stencils have
    /// particles.
    pub fn assemble_with<S: Space>(
        &mut self,
        stencils: &Stencils<S>,
        volumes: &[f64],
        boundaries: &Boundaries<'_>,
        rhs: &mut [f64],
    ) {
        let n = stencils.len();
        self.dimension = S::D;
        self.diagonal.clear();
        self.diagonal.resize(n, 0.0);
        self.blocks
            .resize_with(stencils.block_count(), RowBlock::default);
        let bd = boundaries;
        self.blocks
            .par_iter_mut()
            .zip(self.diagonal.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (block, diagonal))| {
                let (offsets, columns, coefficients) = stencils.block(b);
                block.offsets.clear();
                block.columns.clear();
                block.values.clear();
                if bd.dirichlet.is_empty() && bd.wall.is_empty() {
                    // Every row a Laplacian row: the stencils' blocks as they are.
                    block.offsets.extend_from_slice(offsets);
                    block.columns.extend_from_slice(columns);
                    block.values.extend(coefficients.iter().map(|c| c[S::D]));
                    for (k, d) in diagonal.iter_mut().enumerate() {
                        *d = -block.values[offsets[k]..offsets[k + 1]].iter().sum::<f64>();
                    }
                    return;
                }
                block.offsets.push(0);
                for (k, d) in diagonal.iter_mut().enumerate() {
                    let i = b * BLOCK + k;
                    if bd.is_wall(i) || bd.is_dirichlet(i) {
                        // Filled below, once the scale is known.
                        *d = 0.0;
                    } else {
                        let (lo, hi) = (offsets[k], offsets[k + 1]);
                        let mut sum = 0.0;
                        for (&j, c) in columns[lo..hi].iter().zip(&coefficients[lo..hi]) {
                            let v = c[S::D];
                            sum += v;
                            if !bd.is_dirichlet(j as usize) {
                                block.columns.push(j);
                                block.values.push(v);
                            }
                        }
                        *d = -sum;
                    }
                    block.offsets.push(block.columns.len());
                }
            });
        let boundary = |i: usize| bd.is_wall(i) || bd.is_dirichlet(i);
        let fluid_rows = (0..n).filter(|&i| !boundary(i)).count().max(1);
        self.row_scale = (0..n)
            .filter(|&i| !boundary(i))
            .map(|i| self.diagonal[i].abs())
            .sum::<f64>()
            / fluid_rows as f64;
        if !bd.dirichlet.is_empty() || !bd.wall.is_empty() {
            assert!(
                rhs.len() >= n,
                "the right-hand side has {} entries for {n} rows with boundaries",
                rhs.len()
            );
            self.boundary_rows(bd, rhs);
        }
        let fluid_volume: f64 = (0..n).filter(|&i| !boundary(i)).map(|i| volumes[i]).sum();
        self.weights.clear();
        self.weights.extend((0..n).map(|i| {
            if boundary(i) {
                0.0
            } else {
                volumes[i] / fluid_volume
            }
        }));
        self.ones.clear();
        self.ones
            .extend((0..n).map(|i| if boundary(i) { 0.0 } else { 1.0 }));
        let regular = bd.dirichlet.iter().any(|&d| d);
        self.shift = if regular { 0.0 } else { self.row_scale };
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

    /// The wall and free-surface rows (scaled by s) and their right-hand sides.
    fn boundary_rows(&mut self, bd: &Boundaries<'_>, rhs: &mut [f64]) {
        // The Laplacian rows have a negative diagonal and (mostly) positive off-diagonal
        // entries; the boundary rows take the same signs (-s on the diagonal), or the
        // multigrid's aggregates would mix rows of opposite signs into indefinite coarse
        // levels.
        let s = -self.row_scale;
        // In parallel over blocks: each block's rows, diagonal and right-hand side are its own.
        self.blocks
            .par_iter_mut()
            .zip(self.diagonal.par_chunks_mut(BLOCK))
            .zip(rhs.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, ((block, diagonal), rhs))| {
                let first = b * BLOCK;
                let last = first + diagonal.len();
                if !(first..last).any(|i| bd.is_wall(i) || bd.is_dirichlet(i)) {
                    return;
                }
                let (offsets, columns, values) = &mut block.spare;
                offsets.clear();
                offsets.push(0);
                columns.clear();
                values.clear();
                for k in 0..last - first {
                    // i indexes the boundary flags and the wall rows; k the block's entries.
                    let i = first + k;
                    if bd.is_dirichlet(i) {
                        diagonal[k] = s;
                        rhs[k] = 0.0;
                    } else if bd.is_wall(i) {
                        diagonal[k] = s;
                        let rows = bd.wall_rows.expect("wall rows with wall particles");
                        let (cols, weights) = rows.row(i);
                        for (&j, &a) in cols.iter().zip(weights) {
                            if !bd.is_dirichlet(j as usize) {
                                columns.push(j);
                                values.push(-s * a);
                            }
                        }
                        rhs[k] = s * rows.beta[i];
                    } else {
                        let (lo, hi) = (block.offsets[k], block.offsets[k + 1]);
                        columns.extend_from_slice(&block.columns[lo..hi]);
                        values.extend_from_slice(&block.values[lo..hi]);
                    }
                    offsets.push(columns.len());
                }
                std::mem::swap(&mut block.offsets, offsets);
                std::mem::swap(&mut block.columns, columns);
                std::mem::swap(&mut block.values, values);
            });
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
                    let row = block.offsets[k]..block.offsets[k + 1];
                    let off_diagonal =
                        sparse_dot(&block.values[row.clone()], &block.columns[row], x, |j| {
                            j as usize
                        });
                    *yk = self.diagonal[i] * x[i] + off_diagonal;
                }
            });
    }

    /// BiCGSTAB with the multigrid preconditioner, on the hierarchy of earlier solves where it
    /// may serve this matrix (`reuse` solves per hierarchy), else on a new one built in its
    /// place. A solve on a reused hierarchy that does not converge is repeated from the same
    /// warm start on a new one (the spare), so reuse never makes a solve fail that a fresh
    /// hierarchy would pass. What the solve did to the hierarchy is pending until kept.
    #[allow(clippy::too_many_arguments)]
    fn solve_amg(
        &self,
        op: &Augmented<'_>,
        b: &[f64],
        p: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
        reuse: usize,
        buffers: &mut PpeWork,
    ) -> (Outcome, usize) {
        buffers.commit();
        let reused = buffers
            .kept
            .as_ref()
            .is_some_and(|kept| kept.serves(self, reuse));
        if !reused {
            // The kept hierarchy is overwritten: until this solve is kept there is none.
            let mut use_ = buffers.kept.take().unwrap_or_default();
            use_.set_built_for(self);
            self.setup_amg(&mut buffers.amg);
            buffers.pending = Some(Pending::Built(use_));
            buffers.last_built = true;
            return bicgstab(
                op,
                &buffers.amg,
                b,
                p,
                tolerance,
                max_iterations,
                &mut buffers.krylov,
            );
        }
        buffers.warm_start.clear();
        buffers.warm_start.extend_from_slice(p);
        let (outcome, iterations) = bicgstab(
            op,
            &buffers.amg,
            b,
            p,
            tolerance,
            max_iterations,
            &mut buffers.krylov,
        );
        buffers.last_built = false;
        if outcome == Outcome::Converged {
            buffers.pending = Some(Pending::Reused);
            return (outcome, iterations);
        }
        // The report gives the repeated solve's iterations, so that the iteration limit reads
        // as the limit of one solve.
        p.copy_from_slice(&buffers.warm_start);
        self.setup_amg(&mut buffers.spare);
        let mut use_ = MultigridUse::default();
        use_.set_built_for(self);
        buffers.pending = Some(Pending::BuiltSpare(use_));
        buffers.last_built = true;
        bicgstab(
            op,
            &buffers.spare,
            b,
            p,
            tolerance,
            max_iterations,
            &mut buffers.krylov,
        )
    }

    /// Sets up the multigrid preconditioner of the augmented operator.
    fn setup_amg(&self, amg: &mut Amg) {
        amg.setup(
            self.len(),
            |i| {
                let block = &self.blocks[i / BLOCK];
                let (lo, hi) = (block.offsets[i % BLOCK], block.offsets[i % BLOCK + 1]);
                (
                    self.diagonal[i],
                    &block.columns[lo..hi],
                    &block.values[lo..hi],
                )
            },
            &self.ones,
            &self.weights,
            self.shift,
            &AmgSettings::for_dimension(self.dimension),
        );
    }

    /// w . x, summed in a fixed order.
    fn weighted_sum(&self, x: &[f64]) -> f64 {
        self.weights.iter().zip(x).map(|(w, x)| w * x).sum()
    }

    /// y = (A + s u w^T) x.
    fn multiply_augmented(&self, x: &[f64], y: &mut [f64]) {
        if self.shift == 0.0 {
            self.multiply(x, y);
            return;
        }
        let c = self.shift * self.multiply_and_weigh(x, y);
        y.par_iter_mut()
            .zip(&self.ones)
            .for_each(|(v, u)| *v += c * u);
    }

    /// y = A x, and returns w . x: the serial sum runs on one thread while the others start
    /// the product's rows.
    fn multiply_and_weigh(&self, x: &[f64], y: &mut [f64]) -> f64 {
        rayon::join(|| self.weighted_sum(x), || self.multiply(x, y)).0
    }

    /// Removes the level of `x` where the augmented operator is solved (its solution has
    /// w . p = gamma / s, close to zero) and returns |b - (A + s u w^T) x| (the plain A with a
    /// free surface), summed serially so that it does not depend on the threads.
    fn starting_residual(&self, b: &[f64], x: &mut [f64], work: &mut Vec<f64>) -> f64 {
        self.remove_level(x);
        work.clear();
        work.resize(self.len(), 0.0);
        self.multiply_augmented(x, work);
        b.iter()
            .zip(work.iter())
            .map(|(b, a)| (b - a) * (b - a))
            .sum::<f64>()
            .sqrt()
    }

    /// Removes the volume-weighted mean of `x` where the augmented operator is solved.
    fn remove_level(&self, x: &mut [f64]) {
        if self.is_augmented() {
            let mean = self.weighted_sum(x);
            x.iter_mut().for_each(|v| *v -= mean);
        }
    }

    /// Of two initial guesses for [`PpeMatrix::solve`], leaves in `p` the one with the smaller
    /// starting residual: `p` itself (ties included) or `other`; returns that residual (pass it
    /// to [`PpeMatrix::solve_from`], which then does not compute it again). The extrapolated
    /// warm start goes through it with the last pressure as `other`,
    /// so that no solve starts further from its solution than the last pressure would (the
    /// first steps from rest, where the earliest pressure is no solution, or an impact).
    pub fn choose_initial_guess(
        &self,
        b: &[f64],
        p: &mut [f64],
        other: &[f64],
        buffers: &mut PpeWork,
    ) -> f64 {
        let PpeWork {
            residual,
            candidate,
            ..
        } = buffers;
        // `p`'s level is removed here in place (the solve then removes what round-off left);
        // `other` is measured on a copy.
        let kept = self.starting_residual(b, p, residual);
        candidate.clear();
        candidate.extend_from_slice(other);
        let offered = self.starting_residual(b, candidate, residual);
        // A NaN residual is never taken over a finite one.
        let take = offered < kept || kept.is_nan() && !offered.is_nan();
        if take {
            // As given, so that the solve removes its level once, as from a plain warm start.
            p.copy_from_slice(other);
            offered
        } else {
            kept
        }
    }

    /// Whether the matrix is solved through the augmented operator (no free-surface row).
    pub fn is_augmented(&self) -> bool {
        self.shift != 0.0
    }

    /// Solves for p given the right-hand side b; `p` holds the warm start on entry. With the
    /// AMG solver, `multigrid_reuse` solves share one hierarchy (1: a new one for every solve;
    /// `buffers` keeps it between solves). Returns the report; the pressure is left with zero
    /// volume-weighted mean.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &self,
        kind: PpeSolverKind,
        b: &[f64],
        p: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
        multigrid_reuse: usize,
        buffers: &mut PpeWork,
    ) -> PpeReport {
        let args = (tolerance, max_iterations, multigrid_reuse);
        self.solve_from(kind, b, p, None, args, buffers)
    }

    /// [`PpeMatrix::solve`] with `p`'s starting residual given where it is known (from
    /// [`PpeMatrix::choose_initial_guess`] for this `b` and `p`); `limits` are the tolerance,
    /// the iteration limit and the solves per multigrid hierarchy.
    pub fn solve_from(
        &self,
        kind: PpeSolverKind,
        b: &[f64],
        p: &mut [f64],
        starting_residual: Option<f64>,
        limits: (f64, usize, usize),
        buffers: &mut PpeWork,
    ) -> PpeReport {
        let (tolerance, max_iterations, multigrid_reuse) = limits;
        let n = self.len();
        let mut report = PpeReport {
            nonzeros: self.nonzeros(),
            ..PpeReport::default()
        };
        // The starting residual of the augmented system, to recognise a diverging solve.
        let initial = match starting_residual {
            Some(known) => {
                self.remove_level(p);
                known
            }
            None => self.starting_residual(b, p, &mut buffers.residual),
        };
        // A Krylov breakdown (rho or omega vanishing: no progress is possible) counts as
        // divergence unless the residual happens to meet the tolerance.
        let mut breakdown = false;
        let gamma = match kind {
            PpeSolverKind::BiCgStabJacobi | PpeSolverKind::BiCgStabAmg => {
                let op = Augmented(self);
                let (outcome, iterations) = if kind == PpeSolverKind::BiCgStabAmg {
                    self.solve_amg(
                        &op,
                        b,
                        p,
                        tolerance,
                        max_iterations,
                        multigrid_reuse,
                        buffers,
                    )
                } else {
                    bicgstab(
                        &op,
                        &Jacobi(self),
                        b,
                        p,
                        tolerance,
                        max_iterations,
                        &mut buffers.krylov,
                    )
                };
                report.iterations = iterations;
                breakdown = outcome == Outcome::Breakdown;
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
        let work = &mut buffers.residual;
        work.clear();
        work.resize(n, 0.0);
        self.multiply(p, work);
        let (mut r2, mut b2, mut worst) = (0.0, 0.0, (0, 0.0f64));
        for i in 0..n {
            let r = b[i] - gamma * self.ones[i] - work[i];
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
                || breakdown
                || !r2.is_finite()
                || r2.sqrt() > 10.0 * initial.max(f64::MIN_POSITIVE));
        // Fix the pressure level: zero volume-weighted mean (a free surface fixes it itself).
        if self.is_augmented() {
            let mean = self.weighted_sum(p);
            p.iter_mut().for_each(|v| *v -= mean);
        }
        report
    }

    /// Direct solve of the bordered system [A s u; s n w^T 0] [p; gamma / s] = [b; 0] (the border
    /// scaled like the matrix), or of A p = b itself when A is regular; returns gamma.
    fn solve_lu(&self, b: &[f64], p: &mut [f64]) -> Result<f64, String> {
        let n = self.len();
        let s = self.shift;
        let border = usize::from(self.is_augmented());
        let size = n + border;
        let row_scale = s * n as f64;
        let mut triplets = Vec::with_capacity(self.nonzeros() + 3 * n);
        for i in 0..n {
            let block = &self.blocks[i / BLOCK];
            let k = i % BLOCK;
            triplets.push(Triplet::new(i, i, self.diagonal[i]));
            for m in block.offsets[k]..block.offsets[k + 1] {
                triplets.push(Triplet::new(i, block.columns[m] as usize, block.values[m]));
            }
            if border == 1 {
                triplets.push(Triplet::new(i, n, s * self.ones[i]));
                triplets.push(Triplet::new(n, i, row_scale * self.weights[i]));
            }
        }
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(size, size, &triplets)
            .map_err(|e| format!("{e:?}"))?;
        let lu = a.sp_lu().map_err(|e| format!("{e:?}"))?;
        let mut x = vec![0.0; size];
        x[..n].copy_from_slice(b);
        use faer::linalg::solvers::SolveCore;
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut x, size, 1),
        );
        // One step of iterative refinement against the (bordered) system.
        let gamma_of = |x: &[f64]| if border == 1 { s * x[n] } else { 0.0 };
        let mut r = vec![0.0; size];
        self.multiply(&x[..n], &mut r[..n]);
        let g = gamma_of(&x);
        for i in 0..n {
            r[i] = b[i] - r[i] - g * self.ones[i];
        }
        if border == 1 {
            r[n] = -row_scale * self.weighted_sum(&x[..n]);
        }
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut r, size, 1),
        );
        for (xi, ri) in x.iter_mut().zip(&r) {
            *xi += ri;
        }
        p.copy_from_slice(&x[..n]);
        Ok(gamma_of(&x))
    }
}

/// The augmented operator A + s u w^T.
#[derive(Debug)]
struct Augmented<'a>(&'a PpeMatrix);

/// Jacobi preconditioner of the augmented operator.
#[derive(Debug)]
struct Jacobi<'a>(&'a PpeMatrix);

impl Operator for Augmented<'_> {
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.0.multiply_augmented(x, y);
    }

    /// The rank-one term's pass over y takes the dot products too.
    fn apply_dots<const K: usize>(
        &self,
        x: &[f64],
        y: &mut [f64],
        with: [DotWith<'_>; K],
        partials: &mut Vec<[f64; K]>,
    ) -> [f64; K] {
        let m = self.0;
        if m.shift == 0.0 {
            m.multiply(x, y);
            return dots_of(y, with, partials);
        }
        let c = m.shift * m.multiply_and_weigh(x, y);
        y.par_chunks_mut(CHUNK)
            .zip(m.ones.par_chunks(CHUNK))
            .enumerate()
            .map(|(chunk, (y, u))| {
                for (v, u) in y.iter_mut().zip(u) {
                    *v += c * u;
                }
                chunk_dots(chunk, y, &with)
            })
            .collect_into_vec(partials);
        add_partials(partials)
    }
}

impl Preconditioner for Jacobi<'_> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.par_iter_mut()
            .zip(r)
            .zip(&self.0.inverse_diagonal)
            .for_each(|((z, r), d)| *z = r * d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::band_layout;
    use crate::mr::{Smoothing, SmoothingRule};
    use crate::operators::{OperatorOrder, OperatorSettings};
    use crate::particles::{ParticleSet, PeriodicBox};

    /// On the real, non-symmetric PPE matrix (high-order Laplacian rows of the jittered band
    /// layout at resolution 0.4, both smoothing rules) one V-cycle of the preconditioner
    /// reduces the error of a rough vector: e <- e - M A e at least halves it.
    #[test]
    fn v_cycle_reduces_the_error_on_the_ppe_matrix() {
        let (mut pos, spacing) = band_layout(0.025, 0.0125, 0.0);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for (k, c) in pos.iter_mut().enumerate() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            *c += 0.2 * spacing[k / 2] * r;
        }
        let mut p = ParticleSet::new();
        p.add(&pos, &spacing).unwrap();
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
        let n = p.len();
        let smoothing = Smoothing::new(p.spacing(), 1.3).unwrap();
        let volumes: Vec<f64> = spacing.iter().map(|d| d * d).collect();
        for rule in [SmoothingRule::PairMean, SmoothingRule::Large] {
            let mut st = Stencils::new();
            st.build(
                &p,
                &smoothing,
                rule,
                OperatorOrder::Second,
                &OperatorSettings::default(),
            )
            .unwrap();
            let mut a = PpeMatrix::new();
            a.assemble(&st, &volumes);
            // Non-symmetric indeed.
            let mut dense_check = 0.0f64;
            for i in 0..50 {
                let (cols, c) = st.row(i);
                for (&j, ci) in cols.iter().zip(c) {
                    let (cols_j, c_j) = st.row(j as usize);
                    if let Some(k) = cols_j.iter().position(|&x| x as usize == i) {
                        dense_check = dense_check.max((ci[2] - c_j[k][2]).abs());
                    }
                }
            }
            assert!(
                dense_check > 1e-3 * a.diagonal()[0].abs(),
                "matrix looks symmetric"
            );
            let mut amg = Amg::default();
            a.setup_amg(&mut amg);
            let e: Vec<f64> = (0..n)
                .map(|i| if (i * 7919) % 13 < 6 { 1.0 } else { -1.0 })
                .collect();
            let mut ae = vec![0.0; n];
            a.multiply_augmented(&e, &mut ae);
            let mut z = vec![0.0; n];
            amg.apply(&ae, &mut z);
            let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let after: Vec<f64> = e.iter().zip(&z).map(|(e, z)| e - z).collect();
            let reduction = norm(&after) / norm(&e);
            println!(
                "{rule:?}: levels {:?}, error reduction {reduction:.3}",
                amg.sizes()
            );
            assert!(amg.sizes().len() >= 2);
            // Measured 0.41 (pair mean) and 0.24 (h_large); bound 0.5.
            assert!(reduction < 0.5, "{rule:?}: reduction only {reduction}");
        }
    }

    /// Boundary rows with a right-hand side shorter than the matrix are refused with the
    /// sizes (not a matrix with rows left unset); with n entries they are set (0 on a
    /// free-surface row, -s on its diagonal).
    #[test]
    fn boundary_rows_need_a_right_hand_side_of_every_row() {
        let d = 0.1;
        let pos: Vec<f64> = (0..100)
            .flat_map(|k| [((k % 10) as f64 + 0.5) * d, ((k / 10) as f64 + 0.5) * d])
            .collect();
        let mut p = ParticleSet::new();
        p.add(&pos, &[d; 100]).unwrap();
        let smoothing = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut st = Stencils::new();
        let (rule, order) = (SmoothingRule::PairMean, OperatorOrder::Second);
        st.build(&p, &smoothing, rule, order, &OperatorSettings::default())
            .unwrap();
        let volumes = vec![d * d; 100];
        let mut dirichlet = vec![false; 100];
        dirichlet[99] = true;
        let bd = Boundaries {
            dirichlet: &dirichlet,
            ..Boundaries::default()
        };
        let message = std::panic::catch_unwind(|| {
            let mut short = vec![1.0; 99];
            PpeMatrix::new().assemble_with(&st, &volumes, &bd, &mut short);
        })
        .expect_err("a short right-hand side must be refused");
        let message = message
            .downcast_ref::<String>()
            .expect("a formatted message");
        assert!(message.contains("99 entries for 100 rows"), "{message}");
        let mut rhs = vec![1.0; 100];
        let mut a = PpeMatrix::new();
        a.assemble_with(&st, &volumes, &bd, &mut rhs);
        assert_eq!((rhs[98], rhs[99]), (1.0, 0.0));
        // The boundary rows take the Laplacian rows' sign: -s on the diagonal.
        assert_eq!(a.diagonal()[99], -a.row_scale);
    }
}
