//! Cell-list neighbour search for particles of mixed sizes, periodic or not.
//!
//! A pair (i, j), i != j, is a neighbour pair when r_ij < 2 h_ij, h_ij given by a
//! [`SmoothingRule`]. A [`CellGrid`] sorts copies of the particles into cells of half the rule's
//! smallest cut-off; each particle scans only the cell rows and columns its own largest cut-off
//! circle touches, so fine particles in a mixed set do not scan the coarse particles' wide
//! neighbourhood. Each particle's neighbours come in a fixed order (cell rows bottom to top,
//! cells left to right, particles in a cell by index), independent of the thread count.
//! [`NeighbourList`] stores them (one pass, per-block buffers); [`PairVisitor`]s give them to
//! kernel sums and list-free operators without storing anything.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mr::{Smoothing, SmoothingRule};
use crate::parallel::{counts_to_offsets, for_each_row_mut};
use crate::particles::{ParticleSet, PeriodicBox};
use crate::space::{Space, D2};

/// One neighbour j of a particle i, with the separation x_ij = r_j - r_i (minimum image).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Neighbour<S: Space = D2> {
    /// Index of the neighbour.
    pub j: usize,
    /// The separation r_j - r_i (x, y[, z]).
    pub dx: S::Vector,
    /// Distance |r_j - r_i|.
    pub r: f64,
}

/// Neighbour lists of every particle in compressed-row form, with the buffers to rebuild them.
#[derive(Debug, Clone, Default)]
pub struct NeighbourList<S: Space = D2> {
    rule: Option<SmoothingRule>,
    offsets: Vec<usize>,
    entries: Vec<Neighbour<S>>,
    counts: Vec<usize>,
    grid: CellGrid<S>,
    /// One buffer per block of [`BLOCK`] particles, filled in a single parallel pass.
    blocks: Vec<Vec<Neighbour<S>>>,
    block_offsets: Vec<usize>,
}

/// Particles per block of the single-pass build.
const BLOCK: usize = 512;

impl NeighbourList<D2> {
    /// An empty 2-D list; call [`NeighbourList::build`] to fill it.
    pub fn new() -> Self {
        Self::default()
    }
}

impl<S: Space> NeighbourList<S> {
    /// An empty list in S's dimension.
    pub fn empty() -> Self {
        Self::default()
    }

    /// Builds (or rebuilds, reusing the buffers) the lists of every particle under `rule`.
    ///
    /// Fails when a periodic box is too small for the largest cut-off (the minimum image would
    /// not be unique).
    pub fn build(
        &mut self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
    ) -> Result<()> {
        let n = particles.len();
        assert_eq!(
            smoothing.h().len(),
            n,
            "smoothing lengths must match the particles"
        );
        self.rule = Some(rule);
        self.counts.clear();
        self.counts.resize(n, 0);
        self.entries.clear();
        if n == 0 {
            counts_to_offsets(&self.counts, &mut self.offsets);
            return Ok(());
        }
        self.grid.rebuild(particles, smoothing, rule)?;
        let grid = &self.grid;
        // One pass: each block of particles appends its lists to its own buffer (kept between
        // builds), then the buffers are copied into place.
        let blocks = n.div_ceil(BLOCK);
        self.blocks.resize_with(blocks, Vec::new);
        self.blocks
            .par_iter_mut()
            .zip(self.counts.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (buffer, counts))| {
                buffer.clear();
                for (k, count) in counts.iter_mut().enumerate() {
                    let before = buffer.len();
                    grid.visit(particles, smoothing, rule, b * BLOCK + k, |nb| {
                        buffer.push(nb)
                    });
                    *count = buffer.len() - before;
                }
            });
        counts_to_offsets(&self.counts, &mut self.offsets);
        self.block_offsets.clear();
        self.block_offsets
            .extend((0..=blocks).map(|b| self.offsets[(b * BLOCK).min(n)]));
        self.entries.resize(self.offsets[n], Neighbour::default());
        for_each_row_mut(
            &self.block_offsets,
            &mut self.entries,
            &mut self.blocks[..blocks],
            &|_, row, buffer| row.copy_from_slice(buffer),
        );
        Ok(())
    }

    /// The rule the lists were built for (None before the first build).
    pub fn rule(&self) -> Option<SmoothingRule> {
        self.rule
    }

    /// Number of particles covered.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when no particle is covered.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The neighbours of particle i.
    #[inline]
    pub fn of(&self, i: usize) -> &[Neighbour<S>] {
        &self.entries[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Row offsets: the neighbours of i are entries `offsets[i]..offsets[i+1]`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Every entry, row after row.
    pub fn entries(&self) -> &[Neighbour<S>] {
        &self.entries
    }

    /// Total number of (ordered) pairs.
    pub fn pair_count(&self) -> usize {
        self.entries.len()
    }
}

/// The pairs for `rule` at the current positions of `particles`, from `grid` rebuilt for them
/// (for kernel sums and list-free fits: a grid scan costs less than re-reading stored lists with
/// recomputed separations). Every phase of a step gets its pairs here.
pub fn grid_pairs<'a, S: Space>(
    rule: SmoothingRule,
    grid: &'a mut CellGrid<S>,
    particles: &'a ParticleSet<S>,
    smoothing: &'a Smoothing,
) -> Result<GridPairs<'a, S>> {
    grid.rebuild(particles, smoothing, rule)?;
    Ok(GridPairs {
        grid,
        particles,
        smoothing,
        rule,
    })
}

/// [`grid_pairs`] restricted to the neighbours `marked` flags (one flag per particle):
/// [`MarkedPairs`] of the grid rebuilt and marked at the particles' positions.
pub fn marked_grid_pairs<'a, S: Space>(
    rule: SmoothingRule,
    grid: &'a mut CellGrid<S>,
    particles: &'a ParticleSet<S>,
    smoothing: &'a Smoothing,
    marked: &[bool],
) -> Result<MarkedPairs<'a, S>> {
    grid.rebuild(particles, smoothing, rule)?;
    grid.mark(marked);
    Ok(MarkedPairs {
        pairs: GridPairs {
            grid,
            particles,
            smoothing,
            rule,
        },
    })
}

/// Visits the neighbours of a particle at the particles' current positions (for kernel sums and
/// list-free operators).
pub trait PairVisitor<S: Space = D2>: Sync {
    /// Calls `f` for each neighbour of particle i, in a fixed order.
    fn visit<G: FnMut(Neighbour<S>)>(&self, i: usize, f: G);
}

/// The pairs of a [`NeighbourList`] built at nearby positions, with the separations recomputed
/// at the current ones (pairs that moved apart stay listed; kernels vanish beyond their support).
#[derive(Debug, Clone, Copy)]
pub struct ListPairs<'a, S: Space = D2> {
    /// The lists.
    pub list: &'a NeighbourList<S>,
    /// The particles at their current positions.
    pub particles: &'a ParticleSet<S>,
}

impl<S: Space> PairVisitor<S> for ListPairs<'_, S> {
    #[inline]
    fn visit<G: FnMut(Neighbour<S>)>(&self, i: usize, mut f: G) {
        for nb in self.list.of(i) {
            let dx = self.particles.separation(i, nb.j);
            let r = S::norm2(&dx).sqrt();
            f(Neighbour { j: nb.j, dx, r });
        }
    }
}

/// The exact pairs of a [`CellGrid`] built at the current positions.
#[derive(Debug, Clone, Copy)]
pub struct GridPairs<'a, S: Space = D2> {
    /// The grid (built for `rule` at the particles' current positions).
    pub grid: &'a CellGrid<S>,
    /// The particles.
    pub particles: &'a ParticleSet<S>,
    /// Their smoothing lengths.
    pub smoothing: &'a Smoothing,
    /// The smoothing rule of the pairs.
    pub rule: SmoothingRule,
}

impl<S: Space> PairVisitor<S> for GridPairs<'_, S> {
    #[inline]
    fn visit<G: FnMut(Neighbour<S>)>(&self, i: usize, f: G) {
        self.grid
            .visit(self.particles, self.smoothing, self.rule, i, f);
    }
}

/// The pairs of a [`CellGrid`] built at the current positions and marked
/// ([`CellGrid::mark`]): [`GridPairs`] restricted to the marked neighbours, in the same order,
/// without testing the unmarked candidates.
#[derive(Debug, Clone, Copy)]
pub struct MarkedPairs<'a, S: Space = D2> {
    /// The pairs of the marked grid.
    pub pairs: GridPairs<'a, S>,
}

impl<S: Space> PairVisitor<S> for MarkedPairs<'_, S> {
    #[inline]
    fn visit<G: FnMut(Neighbour<S>)>(&self, i: usize, f: G) {
        let p = &self.pairs;
        p.grid.visit_marked(p.particles, p.smoothing, p.rule, i, f);
    }
}

/// The pairs of another visitor restricted to the neighbours `keep` flags (all of them when it
/// is empty).
#[derive(Debug, Clone, Copy)]
pub struct OnlyPairs<'a, V> {
    /// The pairs.
    pub pairs: &'a V,
    /// Which particles may be neighbours.
    pub keep: &'a [bool],
}

impl<S: Space, V: PairVisitor<S>> PairVisitor<S> for OnlyPairs<'_, V> {
    #[inline]
    fn visit<G: FnMut(Neighbour<S>)>(&self, i: usize, mut f: G) {
        if self.keep.is_empty() {
            self.pairs.visit(i, f);
        } else {
            self.pairs.visit(i, |nb| {
                if self.keep[nb.j] {
                    f(nb)
                }
            });
        }
    }
}

/// A uniform grid of cells holding copies of the particles in cell order (counting sort,
/// rebuilt for each set of positions), for neighbour lists and for list-free passes. The copies
/// are columns (raw coordinates, smoothing length, index), so that the candidates of a run of
/// cells are tested a block at a time by vector instructions.
#[derive(Debug, Clone, Default)]
pub struct CellGrid<S: Space = D2> {
    rule: Option<SmoothingRule>,
    origin: S::Vector,
    cell_size: S::Vector,
    /// 1 / cell_size, per axis.
    inverse_cell_size: S::Vector,
    cells: S::Counts,
    periodic: Option<PeriodicBox<S>>,
    periodic_axes: S::Flags,
    cell_start: Vec<usize>,
    /// The particles' raw coordinates in cell order, one column per axis.
    at: S::Columns,
    /// Their smoothing lengths in cell order.
    h: Vec<f64>,
    /// Their indices in cell order.
    index: Vec<usize>,
    /// Each particle's position relative to the origin (wrapped into the box when periodic).
    local: Vec<S::Vector>,
    /// Each particle's cell (from the last rebuild; the reach of a visit reads it).
    particle_cell: Vec<usize>,
    fill: Vec<usize>,
    /// One bit per cell-order slot: the particles [`CellGrid::mark`] flagged (bit k of word w:
    /// slot 64 w + k), padded by a word; empty until marked after each rebuild.
    marks: Vec<u64>,
    /// Under the pair mean on a layout of several smoothing lengths: per cell, the largest h of
    /// the particles in the cells any neighbour of a particle in it can lie in (empty
    /// otherwise: every reach is then h_i + h_large).
    reach_h: Vec<f64>,
    /// The maximum filter's output for one axis of `reach_h`.
    reach_scratch: Vec<f64>,
    /// The absolute padding of a reach from `reach_h`: 16 ulps of the largest coordinate the
    /// grid handles (the cell indices and the rows' gaps are rounded at that scale).
    reach_pad: f64,
}

/// One axis of a grid's cells laid out in a flat array (x fastest): `stride` cells between
/// neighbours along it, `n` cells along it; the window of a maximum filter along it reaches
/// `radius` cells either side, wrapped where the axis is periodic.
#[derive(Debug, Clone, Copy)]
struct Axis {
    stride: usize,
    n: usize,
    radius: usize,
    periodic: bool,
}

/// `out[c]` = the largest `values` in the window of cell c along `axis` (the cells at most
/// `radius` steps away along it, wrapped where it is periodic, the whole line where the window
/// covers it; cut at the ends otherwise); `out` starts at zero. The window is taken as whole
/// shifted slices (contiguous runs of the array), so that the maxima vectorise.
fn window_maximum(values: &[f64], out: &mut [f64], axis: Axis) {
    let Axis {
        stride,
        n,
        radius,
        periodic,
    } = axis;
    // The shifts of the window along the axis, once each (a periodic window that covers the
    // line takes every shift once).
    let (low, high) = if periodic && 2 * radius + 1 >= n {
        (0, n as isize - 1)
    } else {
        (-(radius as isize), radius as isize)
    };
    let max_into = |out: &mut [f64], from: &[f64]| {
        for (o, &v) in out.iter_mut().zip(from) {
            *o = o.max(v);
        }
    };
    let span = stride * n;
    for (line_out, line_in) in out.chunks_mut(span).zip(values.chunks(span)) {
        for shift in low..=high {
            if stride == 1 {
                // Along the contiguous axis: out[x] takes values[x + shift], wrapped or cut.
                if periodic {
                    let s = shift.rem_euclid(n as isize) as usize;
                    max_into(&mut line_out[..n - s], &line_in[s..]);
                    max_into(&mut line_out[n - s..], &line_in[..s]);
                } else {
                    let s = shift.unsigned_abs().min(n);
                    if shift >= 0 {
                        max_into(&mut line_out[..n - s], &line_in[s..]);
                    } else {
                        max_into(&mut line_out[s..], &line_in[..n - s]);
                    }
                }
            } else {
                // Along another axis: row y (stride cells) takes row y + shift.
                for y in 0..n {
                    let from = y as isize + shift;
                    let from = if periodic {
                        from.rem_euclid(n as isize) as usize
                    } else if (0..n as isize).contains(&from) {
                        from as usize
                    } else {
                        continue;
                    };
                    max_into(
                        &mut line_out[y * stride..(y + 1) * stride],
                        &line_in[from * stride..(from + 1) * stride],
                    );
                }
            }
        }
    }
}

/// One block of a cell run's candidates tested side by side: separations, distances and,
/// under the pair mean, the pairs' cut-offs ([`CellGrid::test_block`]).
struct BlockTest {
    dx: [[f64; VISIT_BATCH]; 3],
    r: [f64; VISIT_BATCH],
    cut: [f64; VISIT_BATCH],
}

/// `x.floor() as isize` without the rounding call (a library function on baseline x86-64,
/// called twice per scanned row): truncation, one less where it rounded a negative number up.
#[inline]
fn floor_index(x: f64) -> isize {
    let t = x as isize;
    if x < t as f64 {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// The linear index of cell `c` of a grid of `cells` (x fastest, then y, then z).
#[inline]
fn linear_index<S: Space>(cells: &S::Counts, c: &S::Counts) -> usize {
    let mut index = 0;
    for d in (0..S::D).rev() {
        index = index * cells[d] + c[d];
    }
    index
}

/// `k.rem_euclid(n)` for the k a scan takes along a periodic axis (-n <= k < 2 n: a span
/// reaches less than a box length beyond it) without the integer division.
#[inline]
fn wrap_index(k: isize, n: isize) -> usize {
    debug_assert!(-n <= k && k < 2 * n, "{k} outside [-{n}, {})", 2 * n);
    (if k < 0 {
        k + n
    } else if k >= n {
        k - n
    } else {
        k
    }) as usize
}

/// The factor on the squared cut-off of the visit's first test (r^2 < cut^2 CUT_MARGIN), so
/// that the exact test r < cut decides.
const CUT_MARGIN: f64 = 1.0 + 1e-12;

/// Particles per task of a grid rebuild's parallel passes.
const REBUILD_TASK: usize = 4096;

/// Upper bound on cells per particle before the cells are made larger (sparse sets).
const MAX_CELLS_PER_PARTICLE: usize = 4;

/// The candidates of a cell run [`CellGrid::visit`] tests side by side (one bit each of the
/// block's mask; the grid's columns are padded by as many entries).
const VISIT_BATCH: usize = 16;

/// Cells per smallest cut-off: finer cells let the scan follow the circle of each particle.
const CELLS_PER_CUTOFF: f64 = 2.0;

impl CellGrid<D2> {
    /// An empty 2-D grid; call [`CellGrid::rebuild`].
    pub fn new() -> Self {
        Self::default()
    }
}

impl<S: Space> CellGrid<S> {
    /// An empty grid in S's dimension.
    pub fn empty() -> Self {
        Self::default()
    }

    /// Sorts the particles into cells for pairs under `rule` (reusing the buffers).
    ///
    /// Fails when a periodic box is too small for the largest cut-off.
    pub fn rebuild(
        &mut self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
    ) -> Result<()> {
        let n = particles.len();
        let min_cut = smoothing.min_cutoff(rule);
        // Under either rule no pair reaches further than 2 h_large.
        let max_cut = 2.0 * smoothing.h_large();
        let pbox = particles.periodic().copied();
        let periodic = S::flags(|d| pbox.is_some_and(|b| b.is_periodic(d)));
        // Along an axis that is not periodic the grid spans the particles' bounding box.
        let (mut lo, mut hi) = (
            S::vector(|_| f64::INFINITY),
            S::vector(|_| f64::NEG_INFINITY),
        );
        for d in 0..S::D {
            if !periodic[d] {
                for &x in particles.coord(d) {
                    lo[d] = lo[d].min(x);
                    hi[d] = hi[d].max(x);
                }
            }
        }
        let (mut origin, mut extent) = (S::Vector::default(), S::Vector::default());
        for d in 0..S::D {
            match pbox {
                Some(b) if periodic[d] => {
                    let len = b.lengths()[d];
                    if max_cut > 0.5 * len {
                        return Err(Error::InvalidArgument(format!(
                            "periodic box length {len} in direction {d} is less than twice the \
                             largest interaction radius {max_cut}: the minimum image is ambiguous"
                        )));
                    }
                    (origin[d], extent[d]) = (b.min[d], len);
                }
                _ => (origin[d], extent[d]) = (lo[d], hi[d] - lo[d]),
            }
        }
        self.rule = Some(rule);
        self.periodic = pbox;
        self.periodic_axes = periodic;
        self.origin = origin;
        let max_cells = (MAX_CELLS_PER_PARTICLE * n).max(64);
        let mut size = min_cut / CELLS_PER_CUTOFF;
        loop {
            let cells = S::counts(|d| {
                let c = (extent[d] / size).floor();
                if periodic[d] {
                    (c as usize).max(1)
                } else {
                    c as usize + 1
                }
            });
            let total = cells
                .as_ref()
                .iter()
                .try_fold(1usize, |acc, &c| acc.checked_mul(c));
            if total.is_some_and(|t| t <= max_cells) {
                self.cells = cells;
                self.cell_size = S::vector(|d| {
                    if periodic[d] {
                        extent[d] / cells[d] as f64
                    } else {
                        size
                    }
                });
                self.inverse_cell_size = S::vector(|d| 1.0 / self.cell_size[d]);
                break;
            }
            size *= 2.0;
        }
        let ncell = S::product(&self.cells);
        self.marks.clear();
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        // Each particle's local coordinates and cell, in parallel (the costly part: the
        // wrapping and the cell indices); the counting sort itself is serial.
        self.local.clear();
        self.local.resize(n, S::Vector::default());
        self.particle_cell.clear();
        self.particle_cell.resize(n, 0);
        let (cells, cell_size, periodic) = (self.cells, self.cell_size, self.periodic.is_some());
        self.local
            .par_iter_mut()
            .zip(self.particle_cell.par_iter_mut())
            .enumerate()
            .with_min_len(REBUILD_TASK)
            .for_each(|(i, (local, cell))| {
                let at = if periodic {
                    particles.wrapped(i)
                } else {
                    particles.position(i)
                };
                let l = S::vector(|d| at[d] - origin[d]);
                let c = S::counts(|d| {
                    ((l[d] / cell_size[d]).floor().max(0.0) as usize).min(cells[d] - 1)
                });
                *local = l;
                *cell = linear_index::<S>(&cells, &c);
            });
        for &cell in &self.particle_cell {
            self.cell_start[cell + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // The particle in each slot of cell order.
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start[..ncell]);
        self.index.clear();
        self.index.resize(n, 0);
        for (i, &cell) in self.particle_cell.iter().enumerate() {
            self.index[self.fill[cell]] = i;
            self.fill[cell] += 1;
        }
        // The copies gathered slot by slot, in parallel; the columns are padded by a block: a
        // run's last block is read whole.
        let index = &self.index;
        let gather = |column: &mut Vec<f64>, values: &[f64]| {
            column.clear();
            column.resize(n + VISIT_BATCH, 0.0);
            column[..n]
                .par_iter_mut()
                .zip(index.par_iter())
                .with_min_len(REBUILD_TASK)
                .for_each(|(out, &i)| *out = values[i]);
        };
        for (column, coords) in self.at.as_mut().iter_mut().zip(particles.coords()) {
            gather(column, coords);
        }
        gather(&mut self.h, smoothing.h());
        self.reach_h.clear();
        // A periodic axis along which a scan can take a full turn of the box is scanned in
        // another order of cells when the reach is shorter (from cell 0 instead of from the
        // wrapped cells): there every reach stays h_i + h_large, so that the order, and with it
        // every sum over the neighbours, is the same whatever the reach. A span of reach at
        // most max_cut covers at most floor(2 max_cut / size) + 2 cells, one more for the
        // rounding of its ends.
        let may_turn = (0..S::D).any(|d| {
            self.periodic_axes[d]
                && (2.0 * max_cut * self.inverse_cell_size[d]).floor() as usize + 3 >= self.cells[d]
        });
        if rule == SmoothingRule::PairMean && !smoothing.is_uniform() && !may_turn {
            self.neighbourhood_reach(max_cut);
            let largest = particles
                .coords()
                .iter()
                .flat_map(|c| c.iter())
                .fold(0.0, |a: f64, &x| a.max(x.abs()));
            let frame = (0..S::D)
                .map(|d| self.origin[d].abs() + self.cell_size[d] * self.cells[d] as f64)
                .fold(largest, f64::max);
            self.reach_pad = 16.0 * f64::EPSILON * frame;
        }
        Ok(())
    }

    /// Fills `reach_h`: the largest h per cell, then, along each axis in turn, the largest of
    /// the cells within the reach of a pair (the cells closer than `max_cut` to some point of
    /// the cell, `floor(max_cut / size) + 1` on either side, and one more for the rounding of
    /// the particles' cell indices; wrapped along a periodic axis).
    /// A neighbour j of a particle i in cell c has h_j <= reach_h[c], so that i's neighbours
    /// all lie within h_i + reach_h[c], which in a fine region away from coarse particles is
    /// well inside h_i + h_large.
    fn neighbourhood_reach(&mut self, max_cut: f64) {
        let ncell = S::product(&self.cells);
        self.reach_h.clear();
        self.reach_h.extend((0..ncell).map(|c| {
            let members = &self.h[self.cell_start[c]..self.cell_start[c + 1]];
            members.iter().fold(0.0, |a: f64, &b| a.max(b))
        }));
        let mut stride = 1;
        for d in 0..S::D {
            let n = self.cells[d];
            let radius = (max_cut * self.inverse_cell_size[d]).floor() as usize + 2;
            self.reach_scratch.clear();
            self.reach_scratch.resize(ncell, 0.0);
            window_maximum(
                &self.reach_h,
                &mut self.reach_scratch,
                Axis {
                    stride,
                    n,
                    radius,
                    periodic: self.periodic_axes[d],
                },
            );
            std::mem::swap(&mut self.reach_h, &mut self.reach_scratch);
            stride *= n;
        }
    }

    /// The farthest particle i's neighbours can lie under `rule`: h_i + the largest h of the
    /// particles around it (`reach_h`), or the smoothing's bound.
    #[inline]
    fn reach_of(&self, smoothing: &Smoothing, rule: SmoothingRule, i: usize) -> f64 {
        let bound = smoothing.max_cutoff_of(rule, i);
        match rule {
            SmoothingRule::PairMean if !self.reach_h.is_empty() => {
                // A neighbour j with h_j = reach_h sits at the reach itself, where the rounding
                // of the cell indices and of the rows' gaps could leave it outside the scan:
                // the reach is padded by more than that rounding (never past the bound).
                let tight = smoothing.h()[i] + self.reach_h[self.particle_cell[i]];
                bound.min(tight * (1.0 + 1e-12) + self.reach_pad)
            }
            _ => bound,
        }
    }

    /// The rule the grid was built for.
    pub fn rule(&self) -> Option<SmoothingRule> {
        self.rule
    }

    /// The range of cell indices along direction `d` whose cells come closer than `reach` to
    /// local coordinate `at` (unwrapped; a full turn of a periodic row is returned as 0..n-1).
    #[inline]
    fn span(&self, at: f64, reach: f64, d: usize) -> (isize, isize) {
        let n = self.cells[d] as isize;
        let inv = self.inverse_cell_size[d];
        let lo = floor_index((at - reach) * inv);
        let hi = floor_index((at + reach) * inv);
        if self.periodic_axes[d] {
            if hi - lo + 1 >= n {
                (0, n - 1)
            } else {
                (lo, hi)
            }
        } else {
            (lo.max(0), hi.min(n - 1))
        }
    }

    /// Calls `visit` for every neighbour of particle i (r_ij < 2 h_ij under the grid's rule),
    /// in a fixed order: cell layers bottom to top (3-D), rows bottom to top, cells left to
    /// right, particles in a cell by index. Only the cells the sphere (circle) of i's largest
    /// cut-off touches are scanned (under the pair mean, h_i plus the largest h around i).
    #[inline]
    pub fn visit<F: FnMut(Neighbour<S>)>(
        &self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        i: usize,
        visit: F,
    ) {
        self.visit_with(particles, smoothing, rule, i, None, visit);
    }

    /// Flags particles for [`CellGrid::visit_marked`] (`marked[i]`, one per particle), until
    /// the next rebuild.
    pub fn mark(&mut self, marked: &[bool]) {
        let n = self.index.len();
        assert_eq!(marked.len(), n, "one flag per particle of the grid");
        self.marks.clear();
        self.marks.resize(n / 64 + 2, 0);
        for (slot, &i) in self.index.iter().enumerate() {
            self.marks[slot / 64] |= u64::from(marked[i]) << (slot % 64);
        }
    }

    /// [`CellGrid::visit`] restricted to the neighbours [`CellGrid::mark`] flagged: the same
    /// neighbours with the same separations in the same order, less the unflagged ones, whose
    /// candidates are not tested (a block of candidates with none flagged is skipped whole).
    ///
    /// Panics when the grid was rebuilt since it was last marked.
    #[inline]
    pub fn visit_marked<F: FnMut(Neighbour<S>)>(
        &self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        i: usize,
        visit: F,
    ) {
        assert!(
            !self.marks.is_empty() || self.index.is_empty(),
            "the grid was rebuilt since it was marked"
        );
        self.visit_with(particles, smoothing, rule, i, Some(&self.marks), visit);
    }

    /// The flags of the [`VISIT_BATCH`] slots from `start` (bit k: slot start + k).
    #[inline]
    fn marked_slots(marks: &[u64], start: usize) -> u32 {
        let (word, shift) = (start / 64, start % 64);
        let mut bits = marks[word] >> shift;
        if shift + VISIT_BATCH > 64 {
            bits |= marks[word + 1] << (64 - shift);
        }
        (bits as u32) & (u32::MAX >> (32 - VISIT_BATCH))
    }

    /// Whether any of the slots first..last is flagged.
    #[inline]
    fn any_marked(marks: &[u64], first: usize, last: usize) -> bool {
        if first >= last {
            return false;
        }
        let (w0, w1) = (first / 64, (last - 1) / 64);
        // The bits from `first` in the first word, those below `last` in the last one.
        let low = u64::MAX << (first % 64);
        let high = u64::MAX >> (63 - (last - 1) % 64);
        if w0 == w1 {
            return marks[w0] & low & high != 0;
        }
        marks[w0] & low != 0 || marks[w0 + 1..w1].iter().any(|&w| w != 0) || marks[w1] & high != 0
    }

    /// The body of [`CellGrid::visit`] and [`CellGrid::visit_marked`] (`marks`: only the
    /// flagged slots).
    #[inline(always)]
    fn visit_with<F: FnMut(Neighbour<S>)>(
        &self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        i: usize,
        marks: Option<&[u64]>,
        mut visit: F,
    ) {
        debug_assert_eq!(self.rule, Some(rule), "grid built for another rule");
        let reach = self.reach_of(smoothing, rule, i);
        let local = self.local[i];
        let at_i = particles.position(i);
        let hi = smoothing.h()[i];
        let large_cut = 2.0 * smoothing.h_large();
        let mut test = BlockTest {
            dx: [[0.0; VISIT_BATCH]; 3],
            r: [0.0; VISIT_BATCH],
            cut: [0.0; VISIT_BATCH],
        };
        let cut_of = match rule {
            SmoothingRule::Large => CutOff::Uniform(large_cut),
            SmoothingRule::PairMean => CutOff::PairMean(hi),
        };
        let avx2 = avx2_available();
        let nx = self.cells[0] as isize;
        let ny = self.cells[1] as isize;
        // The gap between i and a slab of cells [bottom, bottom + size) along one axis.
        let gap = |at: f64, bottom: f64, size: f64| {
            if at < bottom {
                bottom - at
            } else if at > bottom + size {
                at - bottom - size
            } else {
                0.0
            }
        };
        // The gap to slab `k` of axis `axis` scanned over `span`: where the span is a full turn
        // of a periodic axis (slabs 0..n-1: the box is barely wider than the reach), the
        // slab's nearest periodic image decides; otherwise the slabs are unwrapped and the
        // plain gap is the distance.
        let slab_gap = |axis: usize, (lo, hi): (isize, isize), k: isize| {
            let size = self.cell_size[axis];
            let bottom = k as f64 * size;
            let g = gap(local[axis], bottom, size);
            let n = self.cells[axis] as isize;
            if self.periodic_axes[axis] && hi - lo + 1 >= n {
                let l = n as f64 * size;
                g.min(gap(local[axis], bottom - l, size))
                    .min(gap(local[axis], bottom + l, size))
            } else {
                g
            }
        };
        // Along z (3-D only) the layers the sphere touches, each with the radius of its cut.
        let layers = if S::D == 3 {
            self.span(local[2], reach, 2)
        } else {
            (0, 0)
        };
        for layer in layers.0..=layers.1 {
            let (layer_reach, layer_base) = if S::D == 3 {
                let g = slab_gap(2, layers, layer);
                if g >= reach {
                    continue;
                }
                let nz = self.cells[2] as isize;
                (
                    (reach * reach - g * g).sqrt(),
                    wrap_index(layer, nz) * self.cells[1],
                )
            } else {
                (reach, 0)
            };
            let rows = self.span(local[1], layer_reach, 1);
            for row in rows.0..=rows.1 {
                // The vertical gap between i and the row's cells bounds the row's reach.
                let g = slab_gap(1, rows, row);
                if g >= layer_reach {
                    continue;
                }
                let half = (layer_reach * layer_reach - g * g).sqrt();
                let (x0, x1) = self.span(local[0], half, 0);
                let base = (layer_base + wrap_index(row, ny)) * self.cells[0];
                // The scanned cells as up to two contiguous runs of the row (a periodic row
                // wraps), in the order of the unwrapped cell index.
                let runs = if x0 < 0 {
                    [(x0 + nx, nx - 1), (0, x1)]
                } else if x1 >= nx {
                    [(x0, nx - 1), (0, x1 - nx)]
                } else {
                    [(x0, x1), (1, 0)]
                };
                for (a, b) in runs {
                    if a > b {
                        continue;
                    }
                    let (from, to) = (base + a as usize, base + b as usize);
                    let (first, last) = (self.cell_start[from], self.cell_start[to + 1]);
                    if marks.is_some_and(|m| !Self::any_marked(m, first, last)) {
                        continue;
                    }
                    // The candidates are tested a block at a time without a branch, side by
                    // side in vector registers, into a mask of those inside the squared
                    // cut-off; only the mask's set bits are visited, in scan order (about half
                    // of the entries scanned fall outside, in no order a branch predictor
                    // follows: one branch per candidate would be mispredicted often).
                    let mut start = first;
                    while start < last {
                        let len = VISIT_BATCH.min(last - start);
                        let valid = u32::MAX >> (32 - len);
                        let wanted = marks.map_or(valid, |m| Self::marked_slots(m, start) & valid);
                        if wanted == 0 {
                            start += len;
                            continue;
                        }
                        let mut inside =
                            self.test_block(start, valid, &at_i, cut_of, avx2, &mut test) & wanted;
                        while inside != 0 {
                            let k = inside.trailing_zeros() as usize;
                            inside &= inside - 1;
                            let j = self.index[start + k];
                            let r = test.r[k];
                            let cut = match cut_of {
                                CutOff::Uniform(c) => c,
                                CutOff::PairMean(_) => test.cut[k],
                            };
                            if r < cut && j != i {
                                visit(Neighbour {
                                    j,
                                    dx: S::vector(|d| test.dx[d][k]),
                                    r,
                                });
                            }
                        }
                        start += len;
                    }
                }
            }
        }
    }

    /// Tests the [`VISIT_BATCH`] candidates in cell-order slots from `start` against particle
    /// i at `at_i` into `test` (separations by minimum image, distances, under the pair mean
    /// the pairs' cut-offs) and returns the mask of those with r^2 < cut^2 [`CUT_MARGIN`]
    /// (bit k: slot start + k). The slots past the run's end (bits outside `valid`) are the
    /// columns' padding or another run's: the minimum image leaves them the plain
    /// difference, the caller masks them. On x86-64 CPUs with AVX2 it runs as AVX2 instructions (`avx2`, chosen by the
    /// caller): the same operations in the same order (no fused multiply-add), so the same
    /// bits.
    #[inline(always)]
    fn test_block(
        &self,
        start: usize,
        valid: u32,
        at_i: &S::Vector,
        cut_of: CutOff,
        avx2: bool,
        test: &mut BlockTest,
    ) -> u32 {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: `avx2` is true only where the CPU supports AVX2 (avx2_available).
            #[allow(unsafe_code)]
            return unsafe { self.test_block_avx2(start, valid, at_i, cut_of, test) };
        }
        let _ = avx2;
        self.test_block_portable(start, valid, at_i, cut_of, test)
    }

    /// [`CellGrid::test_block`] in AVX2 instructions (to be called only where the CPU has it):
    /// the portable body's operations in its order, four lanes per instruction, the masks
    /// taken with one move-mask per four lanes (the portable body's per-lane shifts compile to
    /// shuffles and spills), nothing kept on the stack between calls. The minimum image is
    /// taken four lanes at a time too, kept in the far lanes only: taken lane by lane through
    /// memory it would store single lanes that the next pass loads as vectors (a
    /// store-forwarding stall per group in periodic sets whose box is a few cut-offs wide).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    fn test_block_avx2(
        &self,
        start: usize,
        valid: u32,
        at_i: &S::Vector,
        cut_of: CutOff,
        test: &mut BlockTest,
    ) -> u32 {
        use std::arch::x86_64::*;
        const LANES: usize = 4;
        let block = start..start + VISIT_BATCH;
        let columns = self.at.as_ref();
        let sign = _mm256_set1_pd(-0.0);
        // Lane k's bit of a group's mask, to turn the bits back into a lane mask.
        let lane_bits = _mm256_set_epi64x(8, 4, 2, 1);
        for d in 0..S::D {
            let xs: &[f64; VISIT_BATCH] = columns[d][block.clone()].try_into().expect("padded");
            let a = _mm256_set1_pd(at_i[d]);
            let periodic = self.periodic.as_ref().filter(|_| self.periodic_axes[d]);
            let length = periodic.map_or(0.0, |b| b.max[d] - b.min[d]);
            let (half, l) = (_mm256_set1_pd(0.5 * length), _mm256_set1_pd(length));
            for q in 0..VISIT_BATCH / LANES {
                // SAFETY: lanes q*4..q*4+4 of the 16-entry arrays (in bounds).
                let x = unsafe { _mm256_loadu_pd(xs.as_ptr().add(q * LANES)) };
                let mut v = _mm256_sub_pd(x, a);
                if periodic.is_some() {
                    // The minimum image of the run's own candidates with !(|v| < half) (true
                    // for NaN, as in the portable body): v - l round(v / l), four at a time,
                    // kept only in those lanes (the others are as they were).
                    let abs = _mm256_andnot_pd(sign, v);
                    let far = _mm256_cmp_pd::<_CMP_NLT_UQ>(abs, half);
                    let bits = (_mm256_movemask_pd(far) as u32) & (valid >> (q * LANES)) & 0xf;
                    if bits != 0 {
                        let far = _mm256_set1_epi64x(i64::from(bits));
                        let far = _mm256_cmpeq_epi64(_mm256_and_si256(far, lane_bits), lane_bits);
                        let far = _mm256_castsi256_pd(far);
                        let n = round_avx2(_mm256_div_pd(v, l));
                        let image = _mm256_sub_pd(v, _mm256_mul_pd(l, n));
                        v = _mm256_blendv_pd(v, image, far);
                    }
                }
                // SAFETY: lanes q*4..q*4+4 of the 16-entry array (in bounds).
                unsafe { _mm256_storeu_pd(test.dx[d].as_mut_ptr().add(q * LANES), v) };
            }
        }
        let mut inside = 0u32;
        for q in 0..VISIT_BATCH / LANES {
            let o = q * LANES;
            // SAFETY: lanes o..o+4 of the 16-entry arrays (in bounds).
            let load = |row: &[f64; VISIT_BATCH]| unsafe { _mm256_loadu_pd(row.as_ptr().add(o)) };
            let x = load(&test.dx[0]);
            let mut r2 = _mm256_mul_pd(x, x);
            for row in test.dx.iter().take(S::D).skip(1) {
                let y = load(row);
                r2 = _mm256_add_pd(r2, _mm256_mul_pd(y, y));
            }
            let bound = match cut_of {
                CutOff::Uniform(c) => _mm256_set1_pd(c * c * CUT_MARGIN),
                CutOff::PairMean(hi) => {
                    let hs: &[f64; VISIT_BATCH] = self.h[block.clone()].try_into().expect("padded");
                    let c = _mm256_add_pd(_mm256_set1_pd(hi), load(hs));
                    unsafe { _mm256_storeu_pd(test.cut.as_mut_ptr().add(o), c) };
                    _mm256_mul_pd(_mm256_mul_pd(c, c), _mm256_set1_pd(CUT_MARGIN))
                }
            };
            let mask = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, bound));
            inside |= (mask as u32) << o;
            unsafe { _mm256_storeu_pd(test.r.as_mut_ptr().add(o), _mm256_sqrt_pd(r2)) };
        }
        inside
    }

    /// The body of [`CellGrid::test_block`], inlined into each compiled version.
    #[inline(always)]
    fn test_block_portable(
        &self,
        start: usize,
        valid: u32,
        at_i: &S::Vector,
        cut_of: CutOff,
        test: &mut BlockTest,
    ) -> u32 {
        let block = start..start + VISIT_BATCH;
        let columns = self.at.as_ref();
        // Locals, so that the separations stay in registers between the passes below.
        let mut dx = [[0.0; VISIT_BATCH]; 3];
        for d in 0..S::D {
            let xs: &[f64; VISIT_BATCH] = columns[d][block.clone()].try_into().expect("padded");
            for k in 0..VISIT_BATCH {
                dx[d][k] = xs[k] - at_i[d];
            }
            if let Some(b) = self.periodic.as_ref().filter(|_| self.periodic_axes[d]) {
                // The minimum image changes only separations of half a box length or more
                // (pairs across the box's faces, or particles carried whole turns): only the
                // blocks holding one take its rounding.
                let half = 0.5 * (b.max[d] - b.min[d]);
                let mut far = 0u32;
                // Negated, so that a NaN separation takes the minimum image's path, as it
                // does one candidate at a time.
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                for (k, v) in dx[d].iter().enumerate() {
                    far |= u32::from(!(v.abs() < half)) << k;
                }
                // Only the run's own candidates, and of those only the far ones (the others
                // the minimum image leaves as they are).
                far &= valid;
                while far != 0 {
                    let k = far.trailing_zeros() as usize;
                    far &= far - 1;
                    dx[d][k] = b.minimum_image(dx[d][k], d);
                }
            }
        }
        let mut r2 = [0.0; VISIT_BATCH];
        for k in 0..VISIT_BATCH {
            let mut sum = dx[0][k] * dx[0][k];
            for row in dx.iter().take(S::D).skip(1) {
                sum += row[k] * row[k];
            }
            r2[k] = sum;
        }
        let mut inside = 0u32;
        match cut_of {
            CutOff::Uniform(c) => {
                let bound = c * c * CUT_MARGIN;
                for (k, &r2) in r2.iter().enumerate() {
                    inside |= u32::from(r2 < bound) << k;
                }
            }
            CutOff::PairMean(hi) => {
                let hs: &[f64; VISIT_BATCH] = self.h[block].try_into().expect("padded");
                for k in 0..VISIT_BATCH {
                    let c = hi + hs[k];
                    test.cut[k] = c;
                    inside |= u32::from(r2[k] < c * c * CUT_MARGIN) << k;
                }
            }
        }
        test.dx[..S::D].copy_from_slice(&dx[..S::D]);
        // The distances of the whole block (vector square roots: four per instruction under
        // AVX2, most of the block kept).
        for (r, &r2) in test.r.iter_mut().zip(&r2) {
            *r = r2.sqrt();
        }
        inside
    }
}

/// `f64::round` of four lanes (half away from zero) in AVX2: trunc(q + copysign(0.5 - 2^-54,
/// q)), exact for every q: the sum reaches the next integer only from a half or more (at a
/// half it rounds up to it), and from 2^52 on, where every double is an integer, it adds
/// nothing that survives. The same bits as `round` (unit test `round_avx2_is_round`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn round_avx2(q: std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let sign = _mm256_and_pd(_mm256_set1_pd(-0.0), q);
    let nudge = _mm256_or_pd(sign, _mm256_set1_pd(0.5 - f64::EPSILON / 4.0));
    _mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(_mm256_add_pd(q, nudge))
}

/// The cut-off of a visit's pairs: one for every pair (the large rule) or 2 h_ij = h_i + h_j
/// (the pair mean) with h_i given.
#[derive(Debug, Clone, Copy)]
enum CutOff {
    Uniform(f64),
    PairMean(f64),
}

/// Whether the CPU has AVX2 (always false off x86-64).
#[inline]
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::PeriodicBox;
    use crate::space::D3;

    #[test]
    fn floor_index_is_floor() {
        let mut values = vec![0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999999999, -2.000000001];
        values.extend([1e300, -1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
        values.extend((0..2000).map(|k| (k as f64 - 1000.0) * 0.0173));
        for x in values {
            assert_eq!(floor_index(x), x.floor() as isize, "{x}");
        }
    }

    #[test]
    fn two_particles_at_the_cut_off() {
        let h = 1.3 * 0.1;
        let cut = 2.0 * h;
        for (factor, expect) in [(0.9999, true), (1.0, false), (1.0001, false)] {
            let mut p = ParticleSet::new();
            p.add(&[0.0, 0.0, factor * cut, 0.0], &[0.1, 0.1]).unwrap();
            let s = Smoothing::new(p.spacing(), 1.3).unwrap();
            let mut nl = NeighbourList::new();
            nl.build(&p, &s, SmoothingRule::PairMean).unwrap();
            assert_eq!(nl.of(0).len() == 1, expect, "factor {factor}");
            assert_eq!(nl.of(1).len() == 1, expect, "factor {factor}");
        }
    }

    /// The pairs of a set against a brute-force search by minimum image.
    fn assert_pairs_are_exact<S: Space>(p: &ParticleSet<S>, rule: SmoothingRule) {
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut nl = NeighbourList::<S>::empty();
        nl.build(p, &s, rule).unwrap();
        for i in 0..p.len() {
            let mut expected: Vec<usize> = (0..p.len())
                .filter(|&j| j != i && S::norm2(&p.separation(i, j)).sqrt() < s.cutoff(rule, i, j))
                .collect();
            let mut found: Vec<usize> = nl.of(i).iter().map(|nb| nb.j).collect();
            expected.sort_unstable();
            found.sort_unstable();
            assert_eq!(found, expected, "neighbours of {i}");
            // Each separation is the minimum image of the raw coordinates, bit for bit, and
            // the distance its norm.
            for nb in nl.of(i) {
                let dx = p.separation(i, nb.j);
                for d in 0..S::D {
                    assert_eq!(
                        nb.dx[d].to_bits(),
                        dx[d].to_bits(),
                        "x_{i}{} axis {d}",
                        nb.j
                    );
                }
                assert_eq!(nb.r.to_bits(), S::norm2(&dx).sqrt().to_bits());
            }
        }
    }

    /// A mixed-spacing set, periodic along every axis, with every third particle carried one or
    /// two whole turns along some axes (the solver keeps unwrapped positions): the blocks of
    /// candidates holding such a particle take the minimum image, the others do not.
    fn carried_set<S: Space>(per_axis: usize) -> ParticleSet<S> {
        let d = 1.0 / per_axis as f64;
        let (mut pos, mut sp) = (Vec::new(), Vec::new());
        let count = per_axis.pow(S::D as u32);
        for k in 0..count {
            let mut c = [0usize; 3];
            let mut rest = k;
            for a in c.iter_mut().take(S::D) {
                *a = rest % per_axis;
                rest /= per_axis;
            }
            let fine = c[0] >= per_axis / 2;
            for (a, &ca) in c.iter().enumerate().take(S::D) {
                let jitter = 0.2 * d * (0.37 * k as f64 + a as f64).sin();
                let turns = if k % 3 == 0 { [1.0, -2.0, 1.0][a] } else { 0.0 };
                pos.push((ca as f64 + 0.5) * d + jitter + turns);
            }
            sp.push(if fine { 0.5 * d } else { d });
        }
        let mut p = ParticleSet::<S>::empty();
        p.add(&pos, &sp).unwrap();
        p.set_periodic(Some(
            PeriodicBox::new(S::vector(|_| 0.0), S::vector(|_| 1.0)).unwrap(),
        ));
        p
    }

    #[test]
    fn particles_carried_whole_turns_keep_their_pairs_and_separations() {
        for rule in [SmoothingRule::Large, SmoothingRule::PairMean] {
            assert_pairs_are_exact(&carried_set::<D2>(24), rule);
            assert_pairs_are_exact(&carried_set::<D3>(10), rule);
        }
    }

    /// The minimum image's rounding in AVX2 is `f64::round` bit for bit, at and next to the
    /// halves, from tiny to beyond 2^52, of both signs, at zero and at NaN.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn round_avx2_is_round() {
        if !avx2_available() {
            return;
        }
        let half_below = 0.5 - f64::EPSILON / 4.0;
        let mut values = vec![
            0.0,
            -0.0,
            1e-300,
            half_below,
            0.5,
            1.5,
            2.5,
            1e300,
            f64::NAN,
        ];
        for k in [
            1.0,
            2.0,
            3.0,
            1023.0,
            2f64.powi(51),
            2f64.powi(52),
            2f64.powi(53),
        ] {
            for v in [k - 0.5, k + 0.5, k - half_below, k + half_below, k] {
                values.push(v);
                values.push(f64::from_bits(v.to_bits() + 1));
                values.push(f64::from_bits(v.to_bits() - 1));
            }
        }
        let values: Vec<f64> = values.iter().flat_map(|&v| [v, -v]).collect();
        for chunk in values.chunks(4) {
            use std::arch::x86_64::*;
            let mut lanes = [0.0; 4];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let mut out = [0.0; 4];
            // SAFETY: the CPU supports AVX2 (checked above); the arrays hold four lanes.
            #[allow(unsafe_code)]
            unsafe {
                _mm256_storeu_pd(
                    out.as_mut_ptr(),
                    round_avx2(_mm256_loadu_pd(lanes.as_ptr())),
                );
            }
            for (v, r) in lanes.iter().zip(out) {
                assert_eq!(r.to_bits(), v.round().to_bits(), "round({v:e})");
            }
        }
    }

    /// The AVX2 build of the block test gives the portable build's mask, separations,
    /// distances and cut-offs, bit for bit, on blocks with and without carried particles (on
    /// a CPU without AVX2 only the portable build runs and the test checks nothing more).
    #[test]
    fn the_avx2_block_test_is_the_portable_one() {
        fn check<S: Space>(p: &ParticleSet<S>) {
            let s = Smoothing::new(p.spacing(), 1.3).unwrap();
            for rule in [SmoothingRule::Large, SmoothingRule::PairMean] {
                let mut grid = CellGrid::<S>::empty();
                grid.rebuild(p, &s, rule).unwrap();
                let new_test = || BlockTest {
                    dx: [[0.0; VISIT_BATCH]; 3],
                    r: [0.0; VISIT_BATCH],
                    cut: [0.0; VISIT_BATCH],
                };
                let (mut a, mut b) = (new_test(), new_test());
                let mut masks = 0;
                for i in (0..p.len()).step_by(7) {
                    let at_i = p.position(i);
                    let cut_of = match rule {
                        SmoothingRule::Large => CutOff::Uniform(2.0 * s.h_large()),
                        SmoothingRule::PairMean => CutOff::PairMean(s.h()[i]),
                    };
                    for start in (0..p.len()).step_by(5) {
                        let valid = u32::MAX >> (32 - VISIT_BATCH.min(p.len() - start));
                        let portable =
                            grid.test_block_portable(start, valid, &at_i, cut_of, &mut a);
                        masks += usize::from(portable != 0);
                        if !avx2_available() {
                            continue;
                        }
                        #[cfg(target_arch = "x86_64")]
                        {
                            // SAFETY: the CPU supports AVX2 (checked just above).
                            #[allow(unsafe_code)]
                            let wide = unsafe {
                                grid.test_block_avx2(start, valid, &at_i, cut_of, &mut b)
                            };
                            assert_eq!(portable, wide, "mask of {i} at {start}");
                            for k in 0..VISIT_BATCH {
                                assert_eq!(a.r[k].to_bits(), b.r[k].to_bits());
                                for d in 0..S::D {
                                    assert_eq!(a.dx[d][k].to_bits(), b.dx[d][k].to_bits());
                                }
                                if let CutOff::PairMean(_) = cut_of {
                                    assert_eq!(a.cut[k].to_bits(), b.cut[k].to_bits());
                                }
                            }
                        }
                    }
                }
                // Some blocks hold neighbours (the comparison is not of empty masks only).
                assert!(masks > 0);
            }
        }
        check(&carried_set::<D2>(24));
        check(&carried_set::<D3>(10));
    }

    /// `any_marked` and `marked_slots` against the flags slot by slot, over ranges within one
    /// word, across one boundary and across several words.
    #[test]
    fn marked_ranges_are_the_flags() {
        let n = 300;
        for every in [1usize, 5, 71, 0] {
            let flags: Vec<bool> = (0..n)
                .map(|k| every > 0 && (k * 13 + 4) % every == 0)
                .collect();
            let mut marks = vec![0u64; n / 64 + 2];
            for (k, &f) in flags.iter().enumerate() {
                marks[k / 64] |= u64::from(f) << (k % 64);
            }
            for first in 0..n {
                for last in first..=n.min(first + 200) {
                    let expected = flags[first..last].iter().any(|&f| f);
                    assert_eq!(
                        CellGrid::<D2>::any_marked(&marks, first, last),
                        expected,
                        "{first}..{last}, every {every}"
                    );
                }
                let bits = CellGrid::<D2>::marked_slots(&marks, first);
                for k in 0..VISIT_BATCH {
                    let flag = flags.get(first + k).copied().unwrap_or(false);
                    assert_eq!(bits >> k & 1 == 1, flag, "slot {first} + {k}");
                }
            }
        }
    }

    /// The marked visit is the full visit with the unmarked neighbours left out: the same
    /// neighbours, separations and distances bit for bit, in the same order, for sparse and
    /// dense marks (blocks with none, one or many marked), both rules, 2-D and 3-D, periodic
    /// sets with particles carried whole turns and a set without a box; a grid rebuilt after
    /// its marks refuses the marked visit.
    #[test]
    fn the_marked_visit_is_the_visit_restricted_to_the_marked() {
        fn check<S: Space>(p: &ParticleSet<S>) {
            let s = Smoothing::new(p.spacing(), 1.3).unwrap();
            let n = p.len();
            for rule in [SmoothingRule::Large, SmoothingRule::PairMean] {
                let mut grid = CellGrid::<S>::empty();
                grid.rebuild(p, &s, rule).unwrap();
                // Every particle, every third, every 97th, none.
                for every in [1usize, 3, 97, 0] {
                    let marked: Vec<bool> = (0..n)
                        .map(|j| every > 0 && (j * 7 + 2) % every == 0)
                        .collect();
                    grid.mark(&marked);
                    let mut kept = 0;
                    for i in 0..n {
                        let key = |nb: Neighbour<S>| {
                            let mut k = vec![nb.j as u64, nb.r.to_bits()];
                            k.extend((0..S::D).map(|d| nb.dx[d].to_bits()));
                            k
                        };
                        let mut expected = Vec::new();
                        grid.visit(p, &s, rule, i, |nb| {
                            if marked[nb.j] {
                                expected.push(key(nb));
                            }
                        });
                        let mut found = Vec::new();
                        grid.visit_marked(p, &s, rule, i, |nb| found.push(key(nb)));
                        assert_eq!(found, expected, "neighbours of {i}, every {every}");
                        kept += found.len();
                    }
                    // Marks of every third particle or more keep pairs; none are kept only when
                    // nothing is marked.
                    assert_eq!(kept == 0, every == 0, "every {every}: {kept} pairs");
                }
                grid.rebuild(p, &s, rule).unwrap();
                let stale = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    grid.visit_marked(p, &s, rule, 0, |_| {})
                }));
                assert!(stale.is_err(), "a rebuilt grid's marks are gone");
            }
        }
        check(&carried_set::<D2>(24));
        check(&carried_set::<D3>(10));
        let mut open = carried_set::<D2>(20);
        open.set_periodic(None);
        check(&open);
    }

    /// A periodic axis barely wider than the reach (the scan covers every slab of it) keeps
    /// the pairs across the boundary: 3-D boxes 6 and 7 spacings deep along z, and a 2-D box
    /// 6 spacings tall along y, on mixed spacings.
    #[test]
    fn full_turn_of_a_periodic_axis_keeps_every_pair() {
        let d = 0.1;
        for layers in [6usize, 7] {
            let mut p = ParticleSet::<D3>::empty();
            let (mut pos, mut sp) = (Vec::new(), Vec::new());
            for k in 0..layers {
                for j in 0..8 {
                    for i in 0..8 {
                        pos.extend([i as f64 * d, j as f64 * d, (k as f64 + 0.3) * d]);
                        sp.push(if i < 4 { d } else { 0.5 * d });
                    }
                }
            }
            p.add(&pos, &sp).unwrap();
            let l = layers as f64 * d;
            p.set_periodic(Some(
                PeriodicBox::with_axes([false, false, true], [0.0; 3], [1.0, 1.0, l]).unwrap(),
            ));
            assert_pairs_are_exact(&p, SmoothingRule::Large);
            assert_pairs_are_exact(&p, SmoothingRule::PairMean);
        }
        let mut p = ParticleSet::new();
        let (mut pos, mut sp) = (Vec::new(), Vec::new());
        for j in 0..6 {
            for i in 0..10 {
                pos.extend([i as f64 * d, (j as f64 + 0.3) * d]);
                sp.push(d);
            }
        }
        p.add(&pos, &sp).unwrap();
        p.set_periodic(Some(
            PeriodicBox::with_axes([false, true], [0.0; 2], [1.0, 6.0 * d]).unwrap(),
        ));
        assert_pairs_are_exact(&p, SmoothingRule::Large);
    }

    /// Two spacings in the unit square or cube, lightly jittered: fine (`ratio` d) where x <
    /// `fine_below`, coarse (d) elsewhere; periodic along every axis or not.
    fn two_region_set<S: Space>(
        per_axis: usize,
        ratio: f64,
        fine_below: f64,
        periodic: bool,
    ) -> ParticleSet<S> {
        let (mut pos, mut sp) = (Vec::new(), Vec::new());
        let coarse = 1.0 / per_axis as f64;
        for (spacing, fine) in [(coarse, false), (ratio * coarse, true)] {
            let along = (1.0 / spacing).round() as usize;
            for k in 0..along.pow(S::D as u32) {
                let mut c = [0usize; 3];
                let mut rest = k;
                for a in c.iter_mut().take(S::D) {
                    *a = rest % along;
                    rest /= along;
                }
                let x = (c[0] as f64 + 0.5) * spacing;
                if (x < fine_below) != fine {
                    continue;
                }
                for (a, &ca) in c.iter().enumerate().take(S::D) {
                    let jitter = 0.1 * spacing * (0.73 * k as f64 + 1.7 * a as f64).sin();
                    pos.push((ca as f64 + 0.5) * spacing + jitter);
                }
                sp.push(spacing);
            }
        }
        let mut p = ParticleSet::<S>::empty();
        p.add(&pos, &sp).unwrap();
        if periodic {
            p.set_periodic(Some(
                PeriodicBox::new(S::vector(|_| 0.0), S::vector(|_| 1.0)).unwrap(),
            ));
        }
        p
    }

    /// Under the pair mean on a set of two spacings, every neighbour of a particle lies within
    /// its reach h_i + reach_h (the largest h around it), which is 2 h_i for fine particles
    /// away from the coarse ones (less than h_i + h_large: the lever), and the visit yields the
    /// neighbours, separations and distances of the visit with the reach h_i + h_large in the
    /// same order, bit for bit (2-D and 3-D, periodic or not).
    #[test]
    fn the_pair_mean_reach_covers_every_neighbour_and_keeps_the_visit() {
        fn check<S: Space>(p: &ParticleSet<S>) {
            let rule = SmoothingRule::PairMean;
            let s = Smoothing::new(p.spacing(), 1.3).unwrap();
            let mut grid = CellGrid::<S>::empty();
            grid.rebuild(p, &s, rule).unwrap();
            assert!(!grid.reach_h.is_empty(), "the reach per cell is built");
            let mut wide = grid.clone();
            wide.reach_h.clear();
            let max_cut = 2.0 * s.h_large();
            // A fine particle farther than this from every coarse one along some axis has only
            // fine particles in the cells its window of reach_h spans (floor(max_cut / size) +
            // 2 cells on either side of its own).
            let cell = (0..S::D).map(|d| grid.cell_size[d]).fold(0.0, f64::max);
            let clear = ((max_cut / cell).floor() + 3.0) * cell;
            let h_fine = s.h_min();
            let mut tight = 0;
            for i in 0..p.len() {
                let reach = grid.reach_of(&s, rule, i);
                assert!(reach <= s.max_cutoff_of(rule, i), "reach of {i}");
                let mut nearest_coarse = f64::INFINITY;
                for j in (0..p.len()).filter(|&j| j != i) {
                    let dx = p.separation(i, j);
                    let r = S::norm2(&dx).sqrt();
                    if r < s.cutoff(rule, i, j) {
                        assert!(
                            r < reach,
                            "neighbour {j} of {i} at {r} beyond the reach {reach}"
                        );
                    }
                    if s.h()[j] > h_fine {
                        let along = (0..S::D).map(|d| dx[d].abs()).fold(0.0, f64::max);
                        nearest_coarse = nearest_coarse.min(along);
                    }
                }
                if s.h()[i] == h_fine && nearest_coarse > clear {
                    // 2 h_i and the padding against rounding.
                    let short = reach >= 2.0 * h_fine && reach <= 2.0 * h_fine * (1.0 + 1e-11);
                    assert!(
                        short,
                        "fine particle {i} away from coarse ones: reach {reach}"
                    );
                    tight += 1;
                }
                let record = |g: &CellGrid<S>| {
                    let mut seen = Vec::new();
                    g.visit(p, &s, rule, i, |nb| {
                        seen.push(nb.j as u64);
                        seen.extend((0..S::D).map(|d| nb.dx[d].to_bits()));
                        seen.push(nb.r.to_bits());
                    });
                    seen
                };
                assert_eq!(record(&grid), record(&wide), "the visit of {i}");
            }
            assert!(tight > 0, "some fine particles have the short reach");
        }
        for periodic in [false, true] {
            check(&two_region_set::<D2>(24, 0.5, 0.6, periodic));
            check(&two_region_set::<D3>(10, 0.5, 0.85, periodic));
            // Lengths a tenth apart: every pair is near the largest cut-off, where a window
            // one cell short would leave neighbours out.
            check(&two_region_set::<D2>(24, 0.9, 0.6, periodic));
        }
    }

    /// Along a periodic axis that a scan can turn fully (a box a few cut-offs long) the grid
    /// keeps the reach h_i + h_large: forced onto such a grid, the reach from `reach_h` takes
    /// that axis' cells in another order and so visits the same neighbours of some particles
    /// in another order.
    #[test]
    fn a_box_a_scan_turns_keeps_the_bound_reach() {
        let (mut pos, mut sp) = (Vec::new(), Vec::new());
        let mut k = 0.0f64;
        for a in 0..10 {
            for b in 0..10 {
                k += 1.0;
                pos.extend([
                    a as f64 + 0.1 * k.sin(),
                    b as f64 * 1.04 + 0.1 * (1.7 * k).sin(),
                ]);
                sp.push(1.0);
            }
        }
        pos.extend([150.0, 1.0]);
        sp.push(2.0);
        let mut p = ParticleSet::<D2>::empty();
        p.add(&pos, &sp).unwrap();
        p.set_periodic(Some(
            PeriodicBox::with_axes([false, true], [0.0; 2], [1.0, 10.4]).unwrap(),
        ));
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let rule = SmoothingRule::PairMean;
        let mut grid = CellGrid::<D2>::empty();
        grid.rebuild(&p, &s, rule).unwrap();
        assert!(
            grid.reach_h.is_empty(),
            "the bound reach on a box a scan turns"
        );
        let mut forced = grid.clone();
        forced.neighbourhood_reach(2.0 * s.h_large());
        let mut reordered = 0;
        for i in 0..p.len() {
            let order = |g: &CellGrid<D2>| {
                let mut v = Vec::new();
                g.visit(&p, &s, rule, i, |nb| v.push(nb.j));
                v
            };
            let (a, b) = (order(&grid), order(&forced));
            if a != b {
                let (mut a, mut b) = (a, b);
                a.sort_unstable();
                b.sort_unstable();
                assert_eq!(a, b, "the same neighbours of {i}");
                reordered += 1;
            }
        }
        assert!(reordered > 0, "the forced reach reorders some visits");
    }

    /// A fine pair at its cut-off across a cell boundary (found by a sweep of ulp-close
    /// placements): the reach from `reach_h` is the pair's cut-off itself there, and without
    /// the reach's padding the scan from i skipped j's row (j's cell index and the row's gap
    /// are rounded differently), while j found i. With the padding both find each other.
    #[test]
    fn a_pair_at_the_tight_reach_is_found_from_both_sides() {
        let d = 0.01;
        let (mut pos, mut sp) = (
            vec![0.03, 0.09811111111111111, 0.03, 0.1111111111111111],
            vec![0.5 * d; 2],
        );
        for a in 0..100 {
            for b in 0..100 {
                pos.extend([0.3 + 0.6 * a as f64 / 100.0, b as f64 / 100.0]);
                sp.push(0.5 * d);
            }
        }
        pos.extend([0.6, 0.5, 0.0, 0.0]);
        sp.extend([d, 0.5 * d]);
        let mut p = ParticleSet::<D2>::empty();
        p.add(&pos, &sp).unwrap();
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let rule = SmoothingRule::PairMean;
        let r = D2::norm2(&p.separation(0, 1)).sqrt();
        assert!(r < s.cutoff(rule, 0, 1), "the pair is inside its cut-off");
        let mut grid = CellGrid::<D2>::empty();
        grid.rebuild(&p, &s, rule).unwrap();
        assert!(!grid.reach_h.is_empty());
        // The reach is the pair's cut-off to rounding: the case the padding is for.
        let tight = s.h()[0] + grid.reach_h[grid.particle_cell[0]];
        assert!((tight - s.cutoff(rule, 0, 1)).abs() <= 4.0 * f64::EPSILON * tight);
        for (i, j) in [(0, 1), (1, 0)] {
            let mut found = false;
            grid.visit(&p, &s, rule, i, |nb| found |= nb.j == j);
            assert!(found, "{i} finds {j}");
        }
    }

    /// The window maximum along an axis of a flat array of cells is the largest value within
    /// `radius` cells along that axis, wrapped where it is periodic and cut at the ends
    /// otherwise, for every radius up to beyond the axis' length, along the contiguous axis
    /// and along a strided one of a two-slab array.
    #[test]
    fn the_window_maximum_is_the_largest_value_in_the_window() {
        let n = 13;
        for stride in [1, 3] {
            let slabs = 2;
            let values: Vec<f64> = (0..slabs * stride * n)
                .map(|k| 1.0 + (1.37 * k as f64).sin().abs())
                .collect();
            for periodic in [false, true] {
                for radius in 0..=n {
                    let mut out = vec![0.0; values.len()];
                    let axis = Axis {
                        stride,
                        n,
                        radius,
                        periodic,
                    };
                    window_maximum(&values, &mut out, axis);
                    for (c, &got) in out.iter().enumerate() {
                        let (slab, y, lane) = (c / (stride * n), (c / stride) % n, c % stride);
                        let at = |y: usize| values[slab * stride * n + y * stride + lane];
                        let window = (y as isize - radius as isize)..=(y + radius) as isize;
                        let expected = window
                            .filter_map(|k| {
                                if periodic {
                                    Some(k.rem_euclid(n as isize) as usize)
                                } else {
                                    usize::try_from(k).ok().filter(|&k| k < n)
                                }
                            })
                            .map(at)
                            .fold(0.0, f64::max);
                        assert_eq!(got, expected, "stride {stride}, cell {c}, radius {radius}");
                    }
                }
            }
        }
    }

    #[test]
    fn periodic_box_too_small_is_an_error() {
        let mut p = ParticleSet::new();
        p.add(&[0.1, 0.1], &[0.1]).unwrap();
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [0.4, 1.0]).unwrap()));
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let err = NeighbourList::new()
            .build(&p, &s, SmoothingRule::Large)
            .unwrap_err();
        assert!(matches!(err, Error::InvalidArgument(_)));
    }
}
