//! The Taylor-Green vortex extruded along a periodic z (docs/periodic_3d.md): the 2-D vortex of
//! [`crate::taylor_green`] in every plane z = const, w = 0, an exact solution of the 3-D
//! Navier-Stokes equations on the periodic box [0, 1)^2 x [0, depth).
//!
//! The layout is a 2-D layout (the band layout of [`crate::layout::band_layout`]: fine particles
//! in the middle band of y) extruded along z, each particle repeated on the z lattice of its own
//! spacing; the figures of merit are the 2-D case's over the particles' volumes d^3, plus the
//! largest |w|.

use crate::error::{Error, Result};
use crate::layout::band_layout;
use crate::particles::{ParticleSet, PeriodicBox};
use crate::space::D3;
use crate::step::Solver;
use crate::taylor_green::{FiguresOfMerit, TaylorGreen};

/// A 2-D layout (interleaved x, y and spacings) extruded along z over [0, depth): every
/// particle of spacing d repeated at z = (k + 1/2) d, k = 0 .. depth / d - 1, the layers of
/// one z after another. `depth` must be a whole multiple of every spacing (to 1e-9).
pub fn extrude(positions: &[f64], spacing: &[f64], depth: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    if positions.len() != 2 * spacing.len() {
        return Err(Error::InvalidArgument(format!(
            "extrude: {} coordinates for {} spacings",
            positions.len(),
            spacing.len()
        )));
    }
    let mut layers = Vec::with_capacity(spacing.len());
    for &d in spacing {
        let n = (depth / d).round();
        if !(d.is_finite() && d > 0.0 && depth.is_finite() && n >= 1.0)
            || (depth / d - n).abs() > 1e-9 * n
        {
            return Err(Error::InvalidArgument(format!(
                "extrude: depth {depth} is not a whole positive number of spacings {d}"
            )));
        }
        layers.push(n as usize);
    }
    let total: usize = layers.iter().sum();
    let (mut out, mut s) = (Vec::with_capacity(3 * total), Vec::with_capacity(total));
    let most = layers.iter().copied().max().unwrap_or(0);
    for k in 0..most {
        for (i, &d) in spacing.iter().enumerate() {
            if k < layers[i] {
                out.extend([positions[2 * i], positions[2 * i + 1], (k as f64 + 0.5) * d]);
                s.push(d);
            }
        }
    }
    Ok((out, s))
}

/// The band layout (coarse `d_large` where y < 0.25 or y >= 0.75, fine `d_small` between)
/// extruded over [0, depth) as a 3-D particle set.
pub fn band_layout_3d(d_large: f64, d_small: f64, depth: f64) -> Result<ParticleSet<D3>> {
    let (p, s) = band_layout(d_large, d_small, 0.0);
    let (p, s) = extrude(&p, &s, depth)?;
    let mut set = ParticleSet::<D3>::empty();
    set.add(&p, &s)?;
    Ok(set)
}

/// The extruded vortex: the 2-D vortex's parameters and the period along z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtrudedVortex {
    /// The vortex in each plane.
    pub vortex: TaylorGreen,
    /// The box's length along z (m).
    pub depth: f64,
}

/// The figures of merit of the extruded vortex.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExtrudedFigures {
    /// The 2-D case's figures over the particles' volumes.
    pub plane: FiguresOfMerit,
    /// The largest |w| over the particles over the velocity scale U.
    pub max_w: f64,
}

impl ExtrudedVortex {
    /// Exact velocity at (x, y, z, t): the 2-D vortex's, w = 0.
    pub fn velocity(&self, x: f64, y: f64, _z: f64, t: f64) -> [f64; 3] {
        let [u, v] = self.vortex.velocity(x, y, t);
        [u, v, 0.0]
    }

    /// Exact pressure at (x, y, z, t) (zero mean over the box): the 2-D vortex's.
    pub fn pressure(&self, x: f64, y: f64, _z: f64, t: f64) -> f64 {
        self.vortex.pressure(x, y, t)
    }

    /// A solver on `particles` (made periodic on [0, 1)^2 x [0, depth)) holding the exact
    /// state at t = 0: velocity, and the exact pressure as the first PPE warm start.
    pub fn solver(&self, particles: &ParticleSet<D3>) -> Result<Solver<D3>> {
        let mut particles = particles.clone();
        particles.set_periodic(Some(PeriodicBox::<D3>::new(
            [0.0; 3],
            [1.0, 1.0, self.depth],
        )?));
        let mut solver = Solver::new(&particles)?;
        let mut settings = *solver.settings();
        settings.density = self.vortex.density;
        settings.viscosity = self.vortex.viscosity;
        solver.set_settings(settings)?;
        super::set_exact_state(
            &mut solver,
            |x, y, z| self.velocity(x, y, z, 0.0),
            |x, y, z| self.pressure(x, y, z, 0.0),
        )?;
        Ok(solver)
    }

    /// The figures of merit of a solver's state against the exact solution at its time.
    pub fn figures(&self, solver: &Solver<D3>, band_half_width: f64) -> ExtrudedFigures {
        let max_w = solver.velocity()[2]
            .iter()
            .fold(0.0f64, |m, w| m.max(w.abs()))
            / self.vortex.speed;
        ExtrudedFigures {
            plane: self.vortex.figures(solver, band_half_width),
            max_w,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The band layout at d = 0.05 / 0.025 over a depth of 0.2: 200 coarse particles per
    /// plane on 4 layers, 800 fine on 8; a depth off either lattice refused.
    #[test]
    fn extruded_band_counts() {
        let set = band_layout_3d(0.05, 0.025, 0.2).unwrap();
        assert_eq!(set.len(), 200 * 4 + 800 * 8);
        let coarse = set.spacing().iter().filter(|&&d| d == 0.05).count();
        assert_eq!(coarse, 800);
        assert!(set.coord(2).iter().all(|&z| z > 0.0 && z < 0.2));
        assert!(band_layout_3d(0.05, 0.025, 0.21).is_err());
        assert!(extrude(&[0.5, 0.5], &[0.1, 0.1], 0.2).is_err());
    }
}
