//! Cell-list neighbour search for particles of mixed sizes, periodic or not.
//!
//! A pair (i, j), i != j, is listed when r_ij < 2 h_ij, h_ij given by a [`SmoothingRule`]. The cell
//! size is the smallest cut-off of the rule; each particle scans as many cells around its own as
//! its largest possible cut-off needs, so fine particles in a mixed set do not scan the coarse
//! particles' wide neighbourhood. Each particle's list is in a fixed order (cells scanned in
//! order, particles in a cell by index), independent of the thread count.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mr::{Smoothing, SmoothingRule};
use crate::parallel::{counts_to_offsets, for_each_row_mut};
use crate::particles::ParticleSet;

/// One neighbour j of a particle i, with the separation x_ij = r_j - r_i (minimum image).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Neighbour {
    /// Index of the neighbour.
    pub j: usize,
    /// x component of r_j - r_i.
    pub dx: f64,
    /// y component of r_j - r_i.
    pub dy: f64,
    /// Distance |r_j - r_i|.
    pub r: f64,
}

/// Neighbour lists of every particle in compressed-row form, with the buffers to rebuild them.
#[derive(Debug, Clone, Default)]
pub struct NeighbourList {
    rule: Option<SmoothingRule>,
    offsets: Vec<usize>,
    entries: Vec<Neighbour>,
    counts: Vec<usize>,
    grid: CellGrid,
}

impl NeighbourList {
    /// An empty list; call [`NeighbourList::build`] to fill it.
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds (or rebuilds, reusing the buffers) the lists of every particle under `rule`.
    ///
    /// Fails when a periodic box is too small for the largest cut-off (the minimum image would
    /// not be unique).
    pub fn build(
        &mut self,
        particles: &ParticleSet,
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
        self.counts.par_iter_mut().enumerate().for_each(|(i, c)| {
            let mut count = 0;
            grid.visit(particles, smoothing, rule, i, |_| count += 1);
            *c = count;
        });
        counts_to_offsets(&self.counts, &mut self.offsets);
        self.entries.resize(self.offsets[n], Neighbour::default());
        let mut unit = vec![(); n];
        for_each_row_mut(&self.offsets, &mut self.entries, &mut unit, &|i, row, _| {
            let mut k = 0;
            grid.visit(particles, smoothing, rule, i, |nb| {
                row[k] = nb;
                k += 1;
            });
        });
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
    pub fn of(&self, i: usize) -> &[Neighbour] {
        &self.entries[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Row offsets: the neighbours of i are entries `offsets[i]..offsets[i+1]`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Every entry, row after row.
    pub fn entries(&self) -> &[Neighbour] {
        &self.entries
    }

    /// Total number of (ordered) pairs.
    pub fn pair_count(&self) -> usize {
        self.entries.len()
    }
}

/// A uniform grid of cells holding particle indices (counting sort, rebuilt each time).
#[derive(Debug, Clone, Default)]
struct CellGrid {
    origin: [f64; 2],
    cell_size: [f64; 2],
    cells: [usize; 2],
    periodic: bool,
    cell_start: Vec<usize>,
    cell_particles: Vec<usize>,
    particle_cell: Vec<[usize; 2]>,
    fill: Vec<usize>,
}

/// Upper bound on cells per particle before the cells are made larger (sparse sets).
const MAX_CELLS_PER_PARTICLE: usize = 4;

impl CellGrid {
    fn rebuild(
        &mut self,
        particles: &ParticleSet,
        smoothing: &Smoothing,
        rule: SmoothingRule,
    ) -> Result<()> {
        let n = particles.len();
        let min_cut = smoothing.min_cutoff(rule);
        // Under either rule no pair reaches further than 2 h_large.
        let max_cut = 2.0 * smoothing.h_large();
        let (origin, extent) = match particles.periodic() {
            Some(b) => {
                let l = b.lengths();
                for (d, &len) in l.iter().enumerate() {
                    if max_cut > 0.5 * len {
                        return Err(Error::InvalidArgument(format!(
                            "periodic box length {len} in direction {d} is less than twice the \
                             largest interaction radius {max_cut}: the minimum image is ambiguous"
                        )));
                    }
                }
                (b.min, l)
            }
            None => {
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for (&x, &y) in particles.x().iter().zip(particles.y()) {
                    lo = [lo[0].min(x), lo[1].min(y)];
                    hi = [hi[0].max(x), hi[1].max(y)];
                }
                (lo, [hi[0] - lo[0], hi[1] - lo[1]])
            }
        };
        self.periodic = particles.periodic().is_some();
        self.origin = origin;
        let max_cells = (MAX_CELLS_PER_PARTICLE * n).max(64);
        let mut size = min_cut;
        loop {
            let cells = [0, 1].map(|d| {
                let c = (extent[d] / size).floor();
                if self.periodic {
                    (c as usize).max(1)
                } else {
                    c as usize + 1
                }
            });
            if cells[0].saturating_mul(cells[1]) <= max_cells {
                self.cells = cells;
                self.cell_size = if self.periodic {
                    [extent[0] / cells[0] as f64, extent[1] / cells[1] as f64]
                } else {
                    [size, size]
                };
                break;
            }
            size *= 2.0;
        }
        let ncell = self.cells[0] * self.cells[1];
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        self.particle_cell.clear();
        let periodic = particles.periodic().copied();
        for i in 0..n {
            let (mut x, mut y) = (particles.x()[i], particles.y()[i]);
            if let Some(b) = &periodic {
                x = b.wrap(x, 0);
                y = b.wrap(y, 1);
            }
            let c = [
                (((x - origin[0]) / self.cell_size[0]).floor().max(0.0) as usize)
                    .min(self.cells[0] - 1),
                (((y - origin[1]) / self.cell_size[1]).floor().max(0.0) as usize)
                    .min(self.cells[1] - 1),
            ];
            self.particle_cell.push(c);
            self.cell_start[c[1] * self.cells[0] + c[0] + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_particles.clear();
        self.cell_particles.resize(n, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start[..ncell]);
        for (i, c) in self.particle_cell.iter().enumerate() {
            let cell = c[1] * self.cells[0] + c[0];
            self.cell_particles[self.fill[cell]] = i;
            self.fill[cell] += 1;
        }
        Ok(())
    }

    /// The cell indices to scan along one direction around cell `c` with `reach` cells each side.
    #[inline]
    fn scan_range(&self, c: usize, reach: usize, d: usize) -> (isize, isize) {
        let n = self.cells[d] as isize;
        let (c, reach) = (c as isize, reach as isize);
        if self.periodic {
            if 2 * reach + 1 >= n {
                (0, n - 1)
            } else {
                (c - reach, c + reach)
            }
        } else {
            ((c - reach).max(0), (c + reach).min(n - 1))
        }
    }

    /// Calls `visit` for every neighbour of particle i, in a fixed order.
    #[inline]
    fn visit<F: FnMut(Neighbour)>(
        &self,
        particles: &ParticleSet,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        i: usize,
        mut visit: F,
    ) {
        let reach_len = smoothing.max_cutoff_of(rule, i);
        let ci = self.particle_cell[i];
        let reach = [0, 1].map(|d| (reach_len / self.cell_size[d]).ceil() as usize);
        let (x0, x1) = self.scan_range(ci[0], reach[0], 0);
        let (y0, y1) = self.scan_range(ci[1], reach[1], 1);
        let (nx, ny) = (self.cells[0] as isize, self.cells[1] as isize);
        let (xs, ys) = (particles.x(), particles.y());
        let (xi, yi) = (xs[i], ys[i]);
        let periodic = particles.periodic();
        for cy in y0..=y1 {
            let cy = cy.rem_euclid(ny) as usize;
            for cx in x0..=x1 {
                let cx = cx.rem_euclid(nx) as usize;
                let cell = cy * self.cells[0] + cx;
                for &j in &self.cell_particles[self.cell_start[cell]..self.cell_start[cell + 1]] {
                    if j == i {
                        continue;
                    }
                    let (mut dx, mut dy) = (xs[j] - xi, ys[j] - yi);
                    if let Some(b) = periodic {
                        dx = b.minimum_image(dx, 0);
                        dy = b.minimum_image(dy, 1);
                    }
                    let r = (dx * dx + dy * dy).sqrt();
                    if r < smoothing.cutoff(rule, i, j) {
                        visit(Neighbour { j, dx, dy, r });
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::PeriodicBox;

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
