//! Particle sets: positions in D dimensions, one spacing and one kind (fluid or wall) per
//! particle, with an optional periodic box (periodic along some of its axes).
//!
//! The set is a structure of arrays. A particle's spacing d_i is its initial lattice spacing; its
//! volume is V_i = d_i^D and its smoothing length h_i = k d_i (see [`crate::mr::Smoothing`]).
//! Particles keep the order in which they were added.

use crate::error::{Error, Result};
use crate::space::{Space, D2};

/// The kind of a particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum ParticleKind {
    /// A fluid particle: moves with the flow.
    #[default]
    Fluid = 0,
    /// A wall particle: part of a solid wall; moves only with its prescribed velocity.
    Wall = 1,
}

impl ParticleKind {
    /// The kind of a code (`MRISPH_KIND_*`: 0 fluid, 1 wall).
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(ParticleKind::Fluid),
            1 => Some(ParticleKind::Wall),
            _ => None,
        }
    }

    /// The kind's code.
    pub fn code(self) -> i32 {
        self as i32
    }
}

/// An axis-aligned box [x_min, x_max) x [y_min, y_max) (x [z_min, z_max) in 3-D), periodic
/// along some of its axes.
///
/// Along a periodic axis distances are taken by the minimum-image convention and positions
/// outside the box are treated as their periodic images (no ghost particles are made); along an
/// axis that is not periodic the bounds are ignored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox<S: Space = D2> {
    /// Lower corner (x_min, y_min[, z_min]).
    pub min: S::Vector,
    /// Upper corner (x_max, y_max[, z_max]).
    pub max: S::Vector,
    /// Whether each axis (x, y[, z]) is periodic.
    pub axes: S::Flags,
}

impl<S: Space> PeriodicBox<S> {
    /// A box periodic along every axis; the extent must be finite and positive along each.
    pub fn new(min: S::Vector, max: S::Vector) -> Result<Self> {
        Self::with_axes(S::flags(|_| true), min, max)
    }

    /// A box periodic along the axes flagged in `axes` (at least one); the extent must be finite
    /// and positive along each periodic axis, the other axes' bounds are ignored.
    pub fn with_axes(axes: S::Flags, min: S::Vector, max: S::Vector) -> Result<Self> {
        if !axes.as_ref().iter().any(|&a| a) {
            return Err(Error::InvalidArgument(
                "a periodic box must be periodic along at least one axis".into(),
            ));
        }
        let (mut min, mut max) = (min, max);
        for d in 0..S::D {
            if !axes[d] {
                (min[d], max[d]) = (0.0, 1.0);
                continue;
            }
            if !(min[d].is_finite() && max[d].is_finite()) {
                return Err(Error::InvalidArgument(
                    "periodic box corners must be finite".into(),
                ));
            }
            if max[d] - min[d] <= 0.0 || !(max[d] - min[d]).is_finite() {
                return Err(Error::InvalidArgument(format!(
                    "periodic box must have max > min along each periodic axis (got {} .. {} in direction {})",
                    min[d], max[d], d
                )));
            }
        }
        Ok(Self { min, max, axes })
    }

    /// Whether axis `dim` is periodic.
    #[inline]
    pub fn is_periodic(&self, dim: usize) -> bool {
        self.axes[dim]
    }

    /// Side lengths (L_x, L_y[, L_z]) (meaningless along an axis that is not periodic).
    pub fn lengths(&self) -> S::Vector {
        S::vector(|d| self.max[d] - self.min[d])
    }

    /// The minimum image of a separation vector component along direction `dim` (the component
    /// itself along an axis that is not periodic).
    #[inline]
    pub fn minimum_image(&self, delta: f64, dim: usize) -> f64 {
        if !self.axes[dim] {
            return delta;
        }
        let l = self.max[dim] - self.min[dim];
        // Most pairs do not cross the box: skip the rounding (a library call on baseline x86-64)
        // for them. Below half a box length `round` gives 0 anyway.
        if delta.abs() < 0.5 * l {
            delta
        } else {
            delta - l * (delta / l).round()
        }
    }

    /// A coordinate wrapped into [min, max) along direction `dim` (unchanged along an axis that
    /// is not periodic).
    #[inline]
    pub fn wrap(&self, x: f64, dim: usize) -> f64 {
        if !self.axes[dim] {
            return x;
        }
        let l = self.max[dim] - self.min[dim];
        let w = self.min[dim] + (x - self.min[dim]).rem_euclid(l);
        // rem_euclid can round up to exactly l for tiny negative offsets.
        if w >= self.max[dim] {
            self.min[dim]
        } else {
            w
        }
    }
}

/// Largest accepted magnitude of a coordinate (kernel and distance arithmetic stay far from
/// overflow).
pub const MAX_COORDINATE: f64 = 1e15;

/// Accepted range of particle spacings (so that h^4 and 1/h^4 stay normal numbers).
pub const SPACING_RANGE: (f64, f64) = (1e-12, 1e12);

/// A set of particles: positions, spacings and kinds, in insertion order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParticleSet<S: Space = D2> {
    coords: S::Columns,
    spacing: Vec<f64>,
    kind: Vec<ParticleKind>,
    walls: usize,
    periodic: Option<PeriodicBox<S>>,
}

impl ParticleSet<D2> {
    /// An empty, non-periodic 2-D set (`ParticleSet::<D3>::empty()` makes a 3-D one).
    pub fn new() -> Self {
        Self::default()
    }

    /// Mutable positions (x, y), for the time stepper; spacings never change.
    pub fn positions_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        let [x, y] = &mut self.coords;
        (x, y)
    }
}

impl<S: Space> ParticleSet<S> {
    /// An empty, non-periodic set in S's dimension.
    pub fn empty() -> Self {
        Self::default()
    }

    /// Appends fluid particles from interleaved positions (D per particle: `[x0, y0, x1, y1,
    /// ...]` in 2-D, `[x0, y0, z0, ...]` in 3-D) and spacings.
    ///
    /// Every coordinate must be finite and every spacing finite and positive; on error nothing is
    /// added.
    pub fn add(&mut self, positions: &[f64], spacing: &[f64]) -> Result<()> {
        self.add_kind(ParticleKind::Fluid, positions, spacing)
    }

    /// Appends particles of one kind from interleaved positions and spacings (as
    /// [`ParticleSet::add`]).
    pub fn add_kind(
        &mut self,
        kind: ParticleKind,
        positions: &[f64],
        spacing: &[f64],
    ) -> Result<()> {
        if positions.len() != S::D * spacing.len() {
            return Err(Error::LengthMismatch {
                what: if S::D == 2 {
                    "positions (2 per particle)"
                } else {
                    "positions (3 per particle)"
                },
                expected: S::D * spacing.len(),
                actual: positions.len(),
            });
        }
        let base = self.len();
        for (k, (p, &d)) in positions.chunks_exact(S::D).zip(spacing).enumerate() {
            if !p.iter().all(|c| c.abs() <= MAX_COORDINATE) {
                let shown: Vec<String> = p.iter().map(|c| c.to_string()).collect();
                return Err(Error::InvalidParticle {
                    index: base + k,
                    reason: format!(
                        "position ({}) is not finite or beyond +-{MAX_COORDINATE:e}",
                        shown.join(", ")
                    ),
                });
            }
            if !(SPACING_RANGE.0..=SPACING_RANGE.1).contains(&d) {
                return Err(Error::InvalidParticle {
                    index: base + k,
                    reason: format!(
                        "spacing {d} is not a number in [{:e}, {:e}]",
                        SPACING_RANGE.0, SPACING_RANGE.1
                    ),
                });
            }
        }
        for (axis, column) in self.coords.as_mut().iter_mut().enumerate() {
            column.reserve(spacing.len());
            column.extend(positions.chunks_exact(S::D).map(|p| p[axis]));
        }
        self.spacing.extend_from_slice(spacing);
        self.kind.resize(self.spacing.len(), kind);
        if kind == ParticleKind::Wall {
            self.walls += spacing.len();
        }
        Ok(())
    }

    /// Each particle's kind.
    pub fn kinds(&self) -> &[ParticleKind] {
        &self.kind
    }

    /// Particle i's kind.
    #[inline]
    pub fn kind(&self, i: usize) -> ParticleKind {
        self.kind[i]
    }

    /// True when particle i is a fluid particle.
    #[inline]
    pub fn is_fluid(&self, i: usize) -> bool {
        self.kind[i] == ParticleKind::Fluid
    }

    /// Number of wall particles.
    pub fn wall_count(&self) -> usize {
        self.walls
    }

    /// Number of fluid particles.
    pub fn fluid_count(&self) -> usize {
        self.len() - self.walls
    }

    /// Makes the set periodic along the box's axes (or non-periodic with `None`).
    pub fn set_periodic(&mut self, periodic: Option<PeriodicBox<S>>) {
        self.periodic = periodic;
    }

    /// The periodic box, if any.
    pub fn periodic(&self) -> Option<&PeriodicBox<S>> {
        self.periodic.as_ref()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.spacing.len()
    }

    /// True when the set holds no particle.
    pub fn is_empty(&self) -> bool {
        self.spacing.is_empty()
    }

    /// The coordinates along axis `axis` (0 x, 1 y, 2 z).
    #[inline]
    pub fn coord(&self, axis: usize) -> &[f64] {
        &self.coords.as_ref()[axis]
    }

    /// Every axis's coordinates (x, y[, z]).
    #[inline]
    pub fn coords(&self) -> &[Vec<f64>] {
        self.coords.as_ref()
    }

    /// x coordinates.
    pub fn x(&self) -> &[f64] {
        self.coord(0)
    }

    /// y coordinates.
    pub fn y(&self) -> &[f64] {
        self.coord(1)
    }

    /// Spacings d_i.
    pub fn spacing(&self) -> &[f64] {
        &self.spacing
    }

    /// Mutable coordinates (one column per axis), for the time stepper; spacings never change.
    pub fn coords_mut(&mut self) -> &mut [Vec<f64>] {
        self.coords.as_mut()
    }

    /// Particle i's position as stored (unwrapped).
    #[inline]
    pub fn position(&self, i: usize) -> S::Vector {
        let c = self.coords.as_ref();
        S::vector(|d| c[d][i])
    }

    /// Particle i's position, wrapped into the box in a periodic set (as read back through the
    /// C ABI and written to output files; the solver itself keeps unwrapped positions).
    #[inline]
    pub fn wrapped(&self, i: usize) -> S::Vector {
        let c = self.coords.as_ref();
        match &self.periodic {
            Some(b) => S::vector(|d| b.wrap(c[d][i], d)),
            None => S::vector(|d| c[d][i]),
        }
    }

    /// The separation x_ij = r_j - r_i, by minimum image in a periodic set.
    #[inline]
    pub fn separation(&self, i: usize, j: usize) -> S::Vector {
        let c = self.coords.as_ref();
        match &self.periodic {
            Some(b) => S::vector(|d| b.minimum_image(c[d][j] - c[d][i], d)),
            None => S::vector(|d| c[d][j] - c[d][i]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn add_validates_and_leaves_set_untouched_on_error() {
        let mut p = ParticleSet::new();
        p.add(&[0.0, 0.0, 1.0, 1.0], &[0.1, 0.1]).unwrap();
        assert_eq!(p.len(), 2);
        let err = p.add(&[0.0, f64::NAN], &[0.1]).unwrap_err();
        assert!(matches!(err, Error::InvalidParticle { index: 2, .. }));
        let err = p.add(&[0.0, 0.0, 2.0, 2.0], &[0.1, -1.0]).unwrap_err();
        assert!(matches!(err, Error::InvalidParticle { index: 3, .. }));
        assert!(p.add(&[0.0], &[0.1]).is_err());
        assert_eq!(p.len(), 2);
    }

    #[test]
    fn minimum_image_and_wrap() {
        let b = PeriodicBox::<D2>::new([0.0, -1.0], [1.0, 1.0]).unwrap();
        assert!((b.minimum_image(0.9, 0) + 0.1).abs() < 1e-15);
        assert!((b.minimum_image(-0.6, 0) - 0.4).abs() < 1e-15);
        assert!((b.minimum_image(1.5, 1) + 0.5).abs() < 1e-15);
        assert!((b.wrap(-0.25, 0) - 0.75).abs() < 1e-15);
        assert!((b.wrap(3.25, 0) - 0.25).abs() < 1e-15);
        assert!(b.wrap(-1e-300, 0) < 1.0);
        assert!(PeriodicBox::<D2>::new([0.0, 0.0], [0.0, 1.0]).is_err());
        assert!(PeriodicBox::<D2>::new([0.0, 0.0], [f64::INFINITY, 1.0]).is_err());
    }
}
