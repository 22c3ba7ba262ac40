//! Differential operators on particles: zeroth-order SPH and high-order Taylor-series-consistent
//! least squares (docs/method.md, "Differential operators"), both in stencil form.
//!
//! Every operator is a stencil: L phi_i = sum_j c_ij (phi_j - phi_i). A [`Stencils`] holds, for one
//! smoothing rule, each particle's neighbour indices and one coefficient row per pair with the
//! first and second derivatives (2-D: d/dx, d/dy, d2/dx2, d2/dxdy, d2/dy2; 3-D: the nine of
//! [`Space::Coeffs`]), in blocks of consecutive particles. The Laplacian's coefficient is
//! c_xx + c_yy (+ c_zz). Stencils are built once and applied to any number
//! of fields; [`fused_derivatives`] fits fields directly, without storing a stencil, for
//! operators used once per set of positions.

mod taylor;
mod zeroth;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mr::{MrMode, Smoothing, SmoothingRule};
use crate::neighbours::{CellGrid, PairVisitor};
use crate::particles::ParticleSet;
use taylor::FitScratch;

use crate::space::{grad_lap_of, hessian_of, laplacian_of, Space, D2};

/// The order of a differential operator: the order requested of a stencil, and the order a
/// particle's stencil actually reached (lower where its moment matrix is deficient).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum OperatorOrder {
    /// Standard SPH: kernel-gradient gradient and Morris Laplacian (docs/method.md,
    /// "Zeroth-order operators").
    Zeroth,
    /// A linear Taylor fit for the gradient (along the line where the neighbours are
    /// collinear), the Morris form for second derivatives: the first fallback.
    First,
    /// The second-order Taylor-series least-squares fit, exact for quadratics (docs/method.md,
    /// "High-order operators"; the C ABI's `MRISPH_OPERATOR_HIGH_ORDER`).
    #[default]
    Second,
}

/// The weight omega_ij of the least-squares fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaylorWeight {
    /// omega_ij = V_j |dW/dr|, the source paper's weight (default).
    Paper,
    /// omega_ij = V_j |dW/dr| / r, which reduces to the Bonet-Lok correction at first order.
    OverR,
}

/// Settings of the operators, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct OperatorSettings {
    /// Ratio k = h / d (default 1.3).
    pub smoothing_ratio: f64,
    /// Weight of the least-squares fit (default [`TaylorWeight::Paper`]).
    pub weight: TaylorWeight,
    /// Largest accepted 1-norm condition number of a particle's scaled moment matrix M_i before
    /// its stencil falls back to a lower order (default 1e6; a regular lattice gives about 10).
    pub max_condition: f64,
}

impl Default for OperatorSettings {
    fn default() -> Self {
        Self {
            smoothing_ratio: crate::kernel::DEFAULT_SMOOTHING_RATIO,
            weight: TaylorWeight::Paper,
            max_condition: 1e6,
        }
    }
}

impl OperatorSettings {
    /// Checks every setting against its documented range.
    pub fn validate(&self) -> Result<()> {
        crate::mr::validate_smoothing_ratio(self.smoothing_ratio)?;
        if !(self.max_condition.is_finite() && self.max_condition >= 1.0) {
            return Err(Error::InvalidArgument(format!(
                "maximum condition number {} must be finite and at least 1",
                self.max_condition
            )));
        }
        Ok(())
    }
}

/// How many particles' stencils fell back to a lower order than requested.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct FallbackReport {
    /// Particles on the first-order fallback (second order requested).
    pub first_order: usize,
    /// Particles on the zeroth-order fallback (first or second order requested).
    pub zeroth_order: usize,
    /// The fallback particle with the worst moment matrix and its condition number (infinite
    /// when singular); None without fallbacks.
    pub worst: Option<(usize, f64)>,
}

impl FallbackReport {
    /// Total number of particles that fell back.
    pub fn total(&self) -> usize {
        self.first_order + self.zeroth_order
    }

    /// The report of stencils requested at `order` given each particle's reached order and
    /// condition number.
    fn from_rows(rows: &[(OperatorOrder, f64)], order: OperatorOrder) -> Self {
        let mut report = FallbackReport::default();
        for (i, &(level, condition)) in rows.iter().enumerate() {
            if level >= order {
                continue;
            }
            match level {
                OperatorOrder::First => report.first_order += 1,
                _ => report.zeroth_order += 1,
            }
            if report.worst.is_none_or(|(_, c)| condition > c) {
                report.worst = Some((i, condition));
            }
        }
        report
    }
}

/// A second-order row near a free surface: rebuilt at first order when its Laplacian's
/// negativity exceeds `negativity` (requested, not a fallback: the report keeps Second).
#[cold]
#[inline(never)]
fn near_surface_row<S: Space>(
    input: &StencilInput<'_, S>,
    i: usize,
    scratch: &mut FitScratch<S>,
    negativity: f64,
    info: (OperatorOrder, f64),
) -> (OperatorOrder, f64) {
    if laplacian_negativity::<S>(&scratch.row) <= negativity {
        return info;
    }
    let first = taylor::build_row(input, i, scratch, OperatorOrder::First);
    (OperatorOrder::Second, first.1)
}

/// The negativity of a second-order row's Laplacian weights c_ij = d2/dx2 + d2/dy2
/// coefficients: sum of the negative weights' magnitudes over the net weight sum (infinite when
/// the negative ones dominate). 0 for a row of an M-matrix.
fn laplacian_negativity<S: Space>(row: &[S::Coeffs]) -> f64 {
    let (mut positive, mut negative) = (0.0, 0.0);
    for c in row {
        let l = laplacian_of::<S>(c);
        if l > 0.0 {
            positive += l;
        } else {
            negative -= l;
        }
    }
    if positive > negative {
        negative / (positive - negative)
    } else {
        f64::INFINITY
    }
}

/// Particles per parallel task of the list-free operators.
const FUSED_BLOCK: usize = 256;

/// List-free second-order derivatives of `F` fields at once: for every particle the Taylor fit
/// of docs/method.md ("High-order operators") over the pairs `pairs` visits (at the particles' current positions), without
/// storing a stencil. `combine` maps the fields' derivatives (d/dx, d/dy, d2/dx2, d2/dxdy,
/// d2/dy2 each) to the `K` values written per particle into `out`. `rows` (a reused buffer)
/// receives each particle's level and condition number. Equal to building [`Stencils`] and
/// applying them, up to round-off, at a fraction of the memory traffic: for operators used once
/// per set of positions. Where `active` is not empty, only the particles it flags are fitted
/// (the others get zeros and count as no fallback).
#[allow(clippy::too_many_arguments)]
pub fn fused_derivatives<S: Space, const F: usize, const K: usize, V, C>(
    particles: &ParticleSet<S>,
    smoothing: &Smoothing,
    rule: SmoothingRule,
    settings: &OperatorSettings,
    pairs: &V,
    fields: [&[f64]; F],
    combine: C,
    out: &mut [f64],
    rows: &mut Vec<(OperatorOrder, f64)>,
    active: &[bool],
) -> FallbackReport
where
    V: PairVisitor<S>,
    C: Fn([S::Coeffs; F]) -> [f64; K] + Sync,
{
    let n = particles.len();
    assert_eq!(out.len(), K * n, "output length must match the particles");
    assert!(
        fields.iter().all(|f| f.len() == n),
        "field length must match the particles"
    );
    rows.clear();
    rows.resize(n, (OperatorOrder::Second, 1.0));
    let input = StencilInput {
        particles,
        smoothing,
        rule,
        settings,
    };
    out.par_chunks_mut(K * FUSED_BLOCK)
        .zip(rows.par_chunks_mut(FUSED_BLOCK))
        .enumerate()
        // One scratch per rayon task, reused over its blocks (its contents never reach a
        // result: every entry read is written first).
        .for_each_init(FitScratch::default, |scratch, (b, (out, rows))| {
            for (k, row) in rows.iter_mut().enumerate() {
                let i = b * FUSED_BLOCK + k;
                if !active.is_empty() && !active[i] {
                    out[K * k..K * (k + 1)].fill(0.0);
                    *row = (OperatorOrder::Second, f64::NAN);
                    continue;
                }
                let (d, level, condition) = taylor::fit_fields(&input, i, fields, pairs, scratch);
                out[K * k..K * (k + 1)].copy_from_slice(&combine(d));
                *row = (level, condition);
            }
        });
    FallbackReport::from_rows(rows, OperatorOrder::Second)
}

/// One stencil coefficient row: weights of (phi_j - phi_i) for the first and second derivatives
/// in the order of [`Space::Coeffs`] (2-D: d/dx, d/dy, d2/dx2, d2/dxdy, d2/dy2).
pub type Coefficients<S = D2> = <S as Space>::Coeffs;

/// Particles per block: stencils are built, stored and applied block by block.
pub(crate) const BLOCK: usize = 256;

/// The stencils of one block of consecutive particles.
#[derive(Debug, Clone, Default)]
struct Block<S: Space> {
    /// Row offsets within the block (one more than its particles).
    offsets: Vec<usize>,
    /// The neighbour of each coefficient row.
    columns: Vec<u32>,
    /// Gradient and Laplacian weights of each pair.
    coefficients: Vec<S::GradLap>,
    /// Hessian weights of each pair (empty unless the Hessian was asked for).
    hessians: Vec<S::HessianRow>,
    rows: Vec<(OperatorOrder, f64)>,
    /// A particle's neighbours and full coefficient rows while its row is computed.
    scratch: FitScratch<S>,
}

/// Stencils of every particle for one smoothing rule and operator order.
///
/// Built in one pass over a cell grid: each particle's neighbours are collected in a small
/// scratch buffer, its row is computed from it, and only neighbour indices and coefficients are
/// kept, in blocks of consecutive particles (the unit of parallel work).
#[derive(Debug, Clone, Default)]
pub struct Stencils<S: Space = D2> {
    order: Option<OperatorOrder>,
    /// Whether the Hessian weights are kept.
    hessian: bool,
    rule: Option<SmoothingRule>,
    len: usize,
    blocks: Vec<Block<S>>,
    grid: CellGrid<S>,
    rows: Vec<(OperatorOrder, f64)>,
    levels: Vec<OperatorOrder>,
    conditions: Vec<f64>,
    report: FallbackReport,
}

/// Everything a per-particle stencil builder reads.
pub(crate) struct StencilInput<'a, S: Space = D2> {
    pub particles: &'a ParticleSet<S>,
    pub smoothing: &'a Smoothing,
    pub rule: SmoothingRule,
    pub settings: &'a OperatorSettings,
}

impl Stencils<D2> {
    /// Empty 2-D stencils; call [`Stencils::build`].
    pub fn new() -> Self {
        Self::default()
    }
}

impl<S: Space> Stencils<S> {
    /// Empty stencils in S's dimension.
    pub fn empty() -> Self {
        Self::default()
    }

    /// Builds the stencils of every particle (reusing the buffers of an earlier build), with
    /// every derivative: gradient, Laplacian and Hessian.
    ///
    /// Fails on invalid settings, when a periodic box is too small for the largest cut-off, or
    /// with more particles than 32-bit neighbour indices address.
    pub fn build(
        &mut self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        order: OperatorOrder,
        settings: &OperatorSettings,
    ) -> Result<()> {
        self.build_for(
            particles,
            smoothing,
            rule,
            order,
            settings,
            &[],
            &[],
            (&[], 0.0),
            true,
        )
    }

    /// As [`Stencils::build`], with rows only for the particles `active` flags (every particle
    /// when it is empty; the others get empty rows, which count as no fallback), with only
    /// the particles `neighbours` flags as neighbours (every particle when it is empty), and,
    /// for the particles `near_surface` flags, a first-order row where the second-order
    /// Laplacian's negative weights exceed `negativity` times its net weight (docs/method.md,
    /// deviations; such a row keeps its level, Second, in the report: it is no fallback). The
    /// Hessian weights are kept only with `keep_hessian` (the gradient and the Laplacian, what
    /// the step needs, take D + 1 values per pair instead of D (D + 3) / 2).
    #[allow(clippy::too_many_arguments)]
    pub fn build_for(
        &mut self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        order: OperatorOrder,
        settings: &OperatorSettings,
        active: &[bool],
        neighbours: &[bool],
        (near_surface, negativity): (&[bool], f64),
        keep_hessian: bool,
    ) -> Result<()> {
        settings.validate()?;
        let n = particles.len();
        if u32::try_from(n).is_err() {
            return Err(Error::InvalidArgument(format!(
                "{n} particles exceed the 2^32 that stencils index"
            )));
        }
        self.grid.rebuild(particles, smoothing, rule)?;
        let input = StencilInput {
            particles,
            smoothing,
            rule,
            settings,
        };
        let grid = &self.grid;
        self.blocks.resize_with(n.div_ceil(BLOCK), Block::default);
        self.blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(b, block)| {
                let first = b * BLOCK;
                let last = (first + BLOCK).min(n);
                block.offsets.clear();
                block.offsets.push(0);
                block.columns.clear();
                block.coefficients.clear();
                block.hessians.clear();
                block.rows.clear();
                for i in first..last {
                    if !active.is_empty() && !active[i] {
                        block.rows.push((order, f64::NAN));
                        block.offsets.push(block.columns.len());
                        continue;
                    }
                    let scratch = &mut block.scratch;
                    scratch.neighbours.clear();
                    if neighbours.is_empty() {
                        grid.visit(particles, smoothing, rule, i, |nb| {
                            scratch.neighbours.push(nb)
                        });
                    } else {
                        grid.visit(particles, smoothing, rule, i, |nb| {
                            if neighbours[nb.j] {
                                scratch.neighbours.push(nb)
                            }
                        });
                    }
                    let near = near_surface.get(i).copied().unwrap_or(false);
                    let info = match order {
                        OperatorOrder::Zeroth => {
                            scratch.row.clear();
                            scratch
                                .row
                                .resize(scratch.neighbours.len(), S::Coeffs::default());
                            zeroth::build_row(&input, i, &scratch.neighbours, &mut scratch.row);
                            (OperatorOrder::Zeroth, f64::NAN)
                        }
                        _ => {
                            let info = taylor::build_row(&input, i, scratch, order);
                            if near && info.0 == OperatorOrder::Second {
                                near_surface_row(&input, i, scratch, negativity, info)
                            } else {
                                info
                            }
                        }
                    };
                    block.rows.push(info);
                    block
                        .coefficients
                        .extend(scratch.row.iter().map(|c| grad_lap_of::<S>(c)));
                    if keep_hessian {
                        block
                            .hessians
                            .extend(scratch.row.iter().map(|c| hessian_of::<S>(c)));
                    }
                    block
                        .columns
                        .extend(scratch.neighbours.iter().map(|nb| nb.j as u32));
                    block.offsets.push(block.columns.len());
                }
            });
        self.order = Some(order);
        self.hessian = keep_hessian;
        self.rule = Some(rule);
        self.len = n;
        self.rows.clear();
        for block in &self.blocks {
            self.rows.extend_from_slice(&block.rows);
        }
        self.levels.clear();
        self.levels.extend(self.rows.iter().map(|r| r.0));
        self.conditions.clear();
        self.conditions.extend(self.rows.iter().map(|r| r.1));
        self.report = FallbackReport::from_rows(&self.rows, order);
        Ok(())
    }

    /// The operator order the stencils were built for.
    pub fn order(&self) -> Option<OperatorOrder> {
        self.order
    }

    /// The smoothing rule the stencils were built for.
    pub fn rule(&self) -> Option<SmoothingRule> {
        self.rule
    }

    /// Number of particles covered.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no particle is covered.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Total number of (ordered) pairs.
    pub fn pair_count(&self) -> usize {
        self.blocks.iter().map(|b| b.columns.len()).sum()
    }

    /// The number of blocks of [`BLOCK`] consecutive particles.
    pub(crate) fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// Block b's row offsets (local), neighbour indices and gradient-Laplacian rows.
    pub(crate) fn block(&self, b: usize) -> (&[usize], &[u32], &[S::GradLap]) {
        let block = &self.blocks[b];
        (&block.offsets, &block.columns, &block.coefficients)
    }

    /// Particle i's neighbour indices and their gradient-Laplacian rows (the D gradient
    /// weights, then the Laplacian weight).
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[S::GradLap]) {
        let block = &self.blocks[i / BLOCK];
        let k = i % BLOCK;
        let (lo, hi) = (block.offsets[k], block.offsets[k + 1]);
        (&block.columns[lo..hi], &block.coefficients[lo..hi])
    }

    /// Particle i's Hessian rows, one per neighbour of [`Stencils::row`] in the order of
    /// [`Space::HESSIAN`] (empty when the stencils were built without the Hessian).
    #[inline]
    pub fn hessian_row(&self, i: usize) -> &[S::HessianRow] {
        let block = &self.blocks[i / BLOCK];
        let k = i % BLOCK;
        let (lo, hi) = (block.offsets[k], block.offsets[k + 1]);
        block.hessians.get(lo..hi).unwrap_or(&[])
    }

    /// The order each particle's stencil reached.
    pub fn levels(&self) -> &[OperatorOrder] {
        &self.levels
    }

    /// Each particle's moment-matrix condition number (1-norm of the scaled 5 x 5 matrix in
    /// 2-D, 9 x 9 in 3-D, of the D x D one for first-order stencils; infinite when singular, NaN for zeroth-order
    /// stencils).
    pub fn conditions(&self) -> &[f64] {
        &self.conditions
    }

    /// How many particles fell back to a lower order.
    pub fn fallbacks(&self) -> FallbackReport {
        self.report
    }

    /// The cell grid of the last build (for the particles' positions and the stencils' rule).
    pub fn grid(&self) -> &CellGrid<S> {
        &self.grid
    }

    /// Calls `f(i, columns, coefficients, hessians, out_i)` for every particle in parallel,
    /// block by block, with `out` split into `width` values per particle.
    #[inline]
    pub(crate) fn for_each_row<F>(&self, out: &mut [f64], width: usize, f: F)
    where
        F: Fn(usize, &[u32], &[S::GradLap], &[S::HessianRow], &mut [f64]) + Sync,
    {
        out.par_chunks_mut(width * BLOCK)
            .zip(self.blocks.par_iter())
            .enumerate()
            .for_each(|(b, (out, block))| {
                for (k, o) in out.chunks_mut(width).enumerate() {
                    let (lo, hi) = (block.offsets[k], block.offsets[k + 1]);
                    let hessians = block.hessians.get(lo..hi).unwrap_or(&[]);
                    f(
                        b * BLOCK + k,
                        &block.columns[lo..hi],
                        &block.coefficients[lo..hi],
                        hessians,
                        o,
                    );
                }
            });
    }

    /// Gradient of phi into `out` = [dx0, dy0, (dz0,) dx1, ...] (D values per particle).
    pub fn gradient(&self, phi: &[f64], out: &mut [f64]) {
        self.check(phi, out, S::D);
        self.for_each_row(out, S::D, |i, cols, c, _, g| {
            // The D sums in a fixed-size local (registers), each summed in the neighbours'
            // order as by `apply`: the same bits.
            let phi_i = phi[i];
            let mut acc = [0.0; 3];
            for (&j, c) in cols.iter().zip(c) {
                let d = phi[j as usize] - phi_i;
                for a in 0..S::D {
                    acc[a] += c[a] * d;
                }
            }
            g.copy_from_slice(&acc[..S::D]);
        });
    }

    /// Laplacian of phi into `out` (one value per particle).
    pub fn laplacian(&self, phi: &[f64], out: &mut [f64]) {
        self.check(phi, out, 1);
        self.for_each_row(out, 1, |i, cols, c, _, l| {
            let phi_i = phi[i];
            let mut sum = 0.0;
            for (&j, c) in cols.iter().zip(c) {
                sum += c[S::D] * (phi[j as usize] - phi_i);
            }
            l[0] = sum;
        });
    }

    /// The gradients of the `K` fields into `out`, K D values per particle (particle i's
    /// gradient of field f at K D i + D f .. + D), in one pass over the stencils: each as
    /// [`Stencils::gradient`] sums it (the same bits).
    ///
    /// Panics when K is 0 or a length does not match the stencils.
    pub fn gradients<const K: usize>(&self, fields: [&[f64]; K], out: &mut [f64]) {
        assert!(K > 0, "at least one field");
        let width = K * S::D;
        for phi in fields {
            self.check(phi, out, width);
        }
        self.for_each_row(out, width, |i, cols, c, _, g| {
            let at_i: [f64; K] = std::array::from_fn(|f| fields[f][i]);
            let mut acc = [[0.0; 3]; K];
            for (&j, c) in cols.iter().zip(c) {
                let j = j as usize;
                for f in 0..K {
                    let d = fields[f][j] - at_i[f];
                    for a in 0..S::D {
                        acc[f][a] += c[a] * d;
                    }
                }
            }
            for (f, acc) in acc.iter().enumerate() {
                g[S::D * f..S::D * (f + 1)].copy_from_slice(&acc[..S::D]);
            }
        });
    }

    /// The Laplacians of the `K` fields into `out`, K values per particle (particle i's at
    /// K i .. K i + K), in one pass over the stencils: each as [`Stencils::laplacian`] sums it
    /// (the same bits).
    ///
    /// Panics when K is 0 or a length does not match the stencils.
    pub fn laplacians<const K: usize>(&self, fields: [&[f64]; K], out: &mut [f64]) {
        assert!(K > 0, "at least one field");
        for phi in fields {
            self.check(phi, out, K);
        }
        self.for_each_row(out, K, |i, cols, c, _, l| {
            let at_i: [f64; K] = std::array::from_fn(|a| fields[a][i]);
            let mut sums = [0.0; K];
            for (&j, c) in cols.iter().zip(c) {
                let j = j as usize;
                for a in 0..K {
                    sums[a] += c[S::D] * (fields[a][j] - at_i[a]);
                }
            }
            l.copy_from_slice(&sums);
        });
    }

    /// The smallest and largest value of phi over each particle's stencil (itself and its
    /// neighbours) into `out` = [min0, max0, min1, max1, ...].
    pub fn range(&self, phi: &[f64], out: &mut [f64]) {
        self.check(phi, out, 2);
        self.for_each_row(out, 2, |i, cols, _, _, r| {
            let (mut lo, mut hi) = (phi[i], phi[i]);
            for &j in cols {
                lo = lo.min(phi[j as usize]);
                hi = hi.max(phi[j as usize]);
            }
            r.copy_from_slice(&[lo, hi]);
        });
    }

    /// Hessian of phi into `out`, D (D + 1) / 2 values per particle in the order of
    /// [`Space::HESSIAN`] (2-D: xx, xy, yy; 3-D: xx, yy, zz, xy, xz, yz). Meaningful for
    /// second-order stencils; a particle on a fallback gets the Morris Laplacian split evenly
    /// on the diagonal. Needs stencils built with the Hessian ([`Stencils::build`], or
    /// [`Stencils::build_for`] with `keep_hessian`; panics otherwise).
    pub fn hessian(&self, phi: &[f64], out: &mut [f64]) {
        assert!(self.hessian, "stencils built without the Hessian");
        let width = S::HESSIAN.len();
        self.check(phi, out, width);
        let all: S::HessianRow = S::HessianRow::default();
        let rows: Vec<usize> = (0..all.as_ref().len()).collect();
        self.for_each_row(out, width, |i, cols, _, h, hs| {
            apply(phi, i, cols, h, &rows, hs);
        });
    }

    /// Whether the Hessian weights were kept.
    pub fn has_hessian(&self) -> bool {
        self.hessian
    }

    /// Divergence of the vector field (one column per axis: u, v[, w]) into `out`.
    pub fn divergence(&self, u: &[&[f64]], out: &mut [f64]) {
        assert_eq!(u.len(), S::D, "one velocity column per axis");
        for column in u {
            self.check(column, out, 1);
        }
        self.for_each_row(out, 1, |i, cols, c, _, d| {
            let ui: S::Vector = S::vector(|a| u[a][i]);
            let mut sum = 0.0;
            for (&j, c) in cols.iter().zip(c) {
                let j = j as usize;
                let mut t = c[0] * (u[0][j] - ui[0]);
                for a in 1..S::D {
                    t += c[a] * (u[a][j] - ui[a]);
                }
                sum += t;
            }
            d[0] = sum;
        });
    }

    fn check(&self, phi: &[f64], out: &[f64], width: usize) {
        assert_eq!(
            phi.len(),
            self.len(),
            "field length must match the stencils"
        );
        assert_eq!(
            out.len(),
            width * self.len(),
            "output length must match the stencils"
        );
    }
}

/// sum_j c_ij[r] (phi_j - phi_i) for the entries r of the coefficient rows, into `acc`.
#[inline]
fn apply<R: AsRef<[f64]>>(
    phi: &[f64],
    i: usize,
    cols: &[u32],
    coefficients: &[R],
    rows: &[usize],
    acc: &mut [f64],
) {
    let phi_i = phi[i];
    acc.fill(0.0);
    for (&j, c) in cols.iter().zip(coefficients) {
        let d = phi[j as usize] - phi_i;
        let c = c.as_ref();
        for (a, &r) in acc.iter_mut().zip(rows) {
            *a += c[r] * d;
        }
    }
}

/// The derivative a one-shot evaluation computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivative {
    /// (d/dx, d/dy[, d/dz]): D values per particle.
    Gradient,
    /// d2/dx2 + d2/dy2 [+ d2/dz2]: one value per particle.
    Laplacian,
    /// The Hessian: 3 values per particle in 2-D (xx, xy, yy), 6 in 3-D (xx, yy, zz, xy, xz,
    /// yz); second order only.
    Hessian,
}

impl Derivative {
    /// Values per particle in the output, in `dim` dimensions (2 or 3).
    pub fn width(self, dim: usize) -> usize {
        match self {
            Derivative::Gradient => dim,
            Derivative::Laplacian => 1,
            Derivative::Hessian => dim * (dim + 1) / 2,
        }
    }
}

/// Builds the stencils of `mode`'s derivative rule and evaluates one derivative of `phi` into
/// `out` (values in particle order). Validates every input first; on error `out` is untouched.
pub fn evaluate<S: Space>(
    particles: &ParticleSet<S>,
    settings: &OperatorSettings,
    mode: MrMode,
    order: OperatorOrder,
    derivative: Derivative,
    phi: &[f64],
    out: &mut [f64],
) -> Result<FallbackReport> {
    let n = particles.len();
    if n == 0 {
        return Err(Error::InvalidArgument("the particle set is empty".into()));
    }
    if phi.len() != n {
        return Err(Error::LengthMismatch {
            what: "field values (1 per particle)",
            expected: n,
            actual: phi.len(),
        });
    }
    if out.len() != derivative.width(S::D) * n {
        return Err(Error::LengthMismatch {
            what: "output buffer",
            expected: derivative.width(S::D) * n,
            actual: out.len(),
        });
    }
    if derivative == Derivative::Hessian && order != OperatorOrder::Second {
        return Err(Error::InvalidArgument(
            "the Hessian is only available with second-order (high-order) operators".into(),
        ));
    }
    if let Some(index) = phi.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidParticle {
            index,
            reason: format!("field value {} is not finite", phi[index]),
        });
    }
    settings.validate()?;
    let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio)?;
    let mut stencils = Stencils::<S>::empty();
    stencils.build(
        particles,
        &smoothing,
        mode.derivative_rule(),
        order,
        settings,
    )?;
    match derivative {
        Derivative::Gradient => stencils.gradient(phi, out),
        Derivative::Laplacian => stencils.laplacian(phi, out),
        Derivative::Hessian => stencils.hessian(phi, out),
    }
    Ok(stencils.fallbacks())
}
