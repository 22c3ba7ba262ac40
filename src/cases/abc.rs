//! The decaying Arnold-Beltrami-Childress (ABC) flow in a periodic cube of side 2 pi / k
//! (docs/periodic_3d.md), an exact Navier-Stokes solution at any Reynolds number:
//!
//! u = (A sin kz + C cos ky, B sin kx + A cos kz, C sin ky + B cos kx) e^{-nu k^2 t},
//! p = -rho |u|^2 / 2 + c(t), c(t) = rho (A^2 + B^2 + C^2) / 2 e^{-2 nu k^2 t} (zero mean).
//!
//! The velocity is a Beltrami field (curl u = k u), so the nonlinear term is the gradient
//! grad |u|^2 / 2 that the pressure balances; the mean kinetic energy per unit mass is
//! (A^2 + B^2 + C^2) / 2 e^{-2 nu k^2 t}.

use std::f64::consts::PI;

use super::Layout;
use crate::error::{Error, Result};
use crate::layout::block_in;
use crate::particles::{ParticleSet, PeriodicBox};
use crate::space::{Space, D3};
use crate::step::Solver;

/// Parameters of the ABC flow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Abc {
    /// Amplitudes A, B, C (m/s).
    pub amplitude: [f64; 3],
    /// Wavenumber k (1/m); the cube's side is 2 pi / k.
    pub wavenumber: f64,
    /// Kinematic viscosity nu (m^2/s).
    pub viscosity: f64,
    /// Density rho (kg/m^3).
    pub density: f64,
}

/// Volume-weighted error measures of an ABC state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct AbcFigures {
    /// Kinetic energy over its exact value at the same positions.
    pub energy_ratio: f64,
    /// Kinetic energy over the exact mean over the cube, rho (A^2 + B^2 + C^2) / 2
    /// e^{-2 nu k^2 t} times the particles' volume.
    pub energy_ratio_mean: f64,
    /// Relative L2 error of the velocity.
    pub velocity_error: f64,
    /// Relative L2 error of the pressure, both with their volume-weighted means removed.
    pub pressure_error: f64,
}

impl Abc {
    /// A = B = C = 1 m/s, k = 2 pi (the unit cube), rho = 1000 and nu = 1 / (k Re): the
    /// Reynolds number Re = A / (nu k) on the velocity scale and the wavelength over 2 pi.
    pub fn unit_cube(reynolds: f64) -> Self {
        let k = 2.0 * PI;
        Abc {
            amplitude: [1.0; 3],
            wavenumber: k,
            viscosity: 1.0 / (k * reynolds),
            density: 1000.0,
        }
    }

    /// The cube's side 2 pi / k.
    pub fn side(&self) -> f64 {
        2.0 * PI / self.wavenumber
    }

    /// The velocity's e-folding time 1 / (nu k^2).
    pub fn e_folding_time(&self) -> f64 {
        1.0 / (self.viscosity * self.wavenumber * self.wavenumber)
    }

    /// |A| + |B| + |C|, a bound on the speed at t = 0.
    pub fn speed_bound(&self) -> f64 {
        self.amplitude.iter().map(|a| a.abs()).sum()
    }

    /// Exact velocity at (x, y, z, t).
    pub fn velocity(&self, x: f64, y: f64, z: f64, t: f64) -> [f64; 3] {
        let [a, b, c] = self.amplitude;
        let k = self.wavenumber;
        let e = (-self.viscosity * k * k * t).exp();
        let (sx, cx) = (k * x).sin_cos();
        let (sy, cy) = (k * y).sin_cos();
        let (sz, cz) = (k * z).sin_cos();
        [
            e * (a * sz + c * cy),
            e * (b * sx + a * cz),
            e * (c * sy + b * cx),
        ]
    }

    /// Exact pressure at (x, y, z, t), zero mean over the cube.
    pub fn pressure(&self, x: f64, y: f64, z: f64, t: f64) -> f64 {
        let u = self.velocity(x, y, z, t);
        0.5 * self.density * (self.mean_square_speed(t) - D3::norm2(&u))
    }

    /// The exact mean of |u|^2 over the cube, (A^2 + B^2 + C^2) e^{-2 nu k^2 t}.
    pub fn mean_square_speed(&self, t: f64) -> f64 {
        let k = self.wavenumber;
        self.amplitude.iter().map(|a| a * a).sum::<f64>()
            * (-2.0 * self.viscosity * k * k * t).exp()
    }

    /// The particles filling the cube [0, side)^3: `Uniform` at spacing `d`, or
    /// `MultiResolution` with a fine slab of spacing d / 2 where |z - side / 2| < slab side / 2
    /// (`slab` a fraction of the side) and spacing d elsewhere. The slab's edges must lie on
    /// the lattice of d.
    pub fn particles(&self, d: f64, layout: Layout, slab: f64) -> Result<ParticleSet<D3>> {
        let l = self.side();
        let mut set = ParticleSet::<D3>::empty();
        match layout {
            Layout::Uniform => {
                let (p, s) = block_in::<D3>([0.0; 3], [l; 3], d)?;
                set.add(&p, &s)?;
            }
            Layout::MultiResolution => {
                if !(slab > 0.0 && slab < 1.0) {
                    return Err(Error::InvalidArgument(format!(
                        "the fine slab's width {slab} must be a fraction of the side in (0, 1)"
                    )));
                }
                let (z0, z1) = (0.5 * l * (1.0 - slab), 0.5 * l * (1.0 + slab));
                for (lo, hi, dk) in [(0.0, z0, d), (z0, z1, 0.5 * d), (z1, l, d)] {
                    let (p, s) = block_in::<D3>([0.0, 0.0, lo], [l, l, hi], dk)?;
                    set.add(&p, &s)?;
                }
            }
        }
        Ok(set)
    }

    /// A solver on `particles` (made periodic on the cube) holding the exact state at t = 0:
    /// velocity, and the exact pressure as the first PPE warm start.
    pub fn solver(&self, particles: &ParticleSet<D3>) -> Result<Solver<D3>> {
        let mut particles = particles.clone();
        let l = self.side();
        particles.set_periodic(Some(PeriodicBox::<D3>::new([0.0; 3], [l; 3])?));
        let mut solver = Solver::new(&particles)?;
        let mut settings = *solver.settings();
        settings.density = self.density;
        settings.viscosity = self.viscosity;
        solver.set_settings(settings)?;
        super::set_exact_state(
            &mut solver,
            |x, y, z| self.velocity(x, y, z, 0.0),
            |x, y, z| self.pressure(x, y, z, 0.0),
        )?;
        Ok(solver)
    }

    /// The figures of merit of a solver's state against the exact solution at its time.
    pub fn figures(&self, solver: &Solver<D3>) -> AbcFigures {
        let particles = solver.particles();
        let t = solver.time();
        let u = solver.velocity();
        let d = particles.spacing();
        let l = self.side();
        let n = particles.len();
        let (mut ek, mut ek_exact, mut du2, mut vol, mut p_sum, mut pe_sum) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut exact_p = Vec::with_capacity(n);
        for i in 0..n {
            let r = particles.position(i);
            let [x, y, z] = std::array::from_fn(|a| r[a].rem_euclid(l));
            let vi = D3::volume(d[i]);
            let ue = self.velocity(x, y, z, t);
            let ui = [u[0][i], u[1][i], u[2][i]];
            ek += 0.5 * vi * D3::norm2(&ui);
            ek_exact += 0.5 * vi * D3::norm2(&ue);
            du2 += vi * (0..3).map(|a| (ui[a] - ue[a]).powi(2)).sum::<f64>();
            let pe = self.pressure(x, y, z, t);
            exact_p.push(pe);
            pe_sum += vi * pe;
            p_sum += vi * solver.pressure()[i];
            vol += vi;
        }
        let (pe_mean, p_mean) = (pe_sum / vol, p_sum / vol);
        let (mut e2, mut x2) = (0.0, 0.0);
        for (i, pe) in exact_p.iter().enumerate() {
            let vi = D3::volume(d[i]);
            let pe = pe - pe_mean;
            e2 += vi * ((solver.pressure()[i] - p_mean) - pe).powi(2);
            x2 += vi * pe * pe;
        }
        AbcFigures {
            energy_ratio: ek / ek_exact,
            energy_ratio_mean: ek / (0.5 * vol * self.mean_square_speed(t)),
            velocity_error: (du2 / (2.0 * ek_exact)).sqrt(),
            pressure_error: (e2 / x2).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact field is divergence-free and its mean energy and pressure are as stated
    /// (central differences and a lattice average at 32 points per side).
    #[test]
    fn exact_field_checks() {
        let abc = Abc::unit_cube(2.0);
        let h = 1e-5;
        let (x, y, z, t) = (0.13, 0.71, 0.42, 0.1);
        let div = (abc.velocity(x + h, y, z, t)[0] - abc.velocity(x - h, y, z, t)[0]
            + abc.velocity(x, y + h, z, t)[1]
            - abc.velocity(x, y - h, z, t)[1]
            + abc.velocity(x, y, z + h, t)[2]
            - abc.velocity(x, y, z - h, t)[2])
            / (2.0 * h);
        assert!(div.abs() < 1e-8, "{div}");
        let set = abc.particles(1.0 / 32.0, Layout::Uniform, 0.0).unwrap();
        assert_eq!(set.len(), 32 * 32 * 32);
        let (mut u2, mut p) = (0.0, 0.0);
        for i in 0..set.len() {
            let r = set.position(i);
            u2 += D3::norm2(&abc.velocity(r[0], r[1], r[2], t));
            p += abc.pressure(r[0], r[1], r[2], t);
        }
        let n = set.len() as f64;
        assert!((u2 / n / abc.mean_square_speed(t) - 1.0).abs() < 1e-12);
        assert!((p / n).abs() < 1e-9 * abc.density);
        let mr = abc
            .particles(1.0 / 8.0, Layout::MultiResolution, 0.5)
            .unwrap();
        assert_eq!(mr.len(), 8 * 8 * 4 + 16 * 16 * 8);
        assert!(abc.particles(0.1, Layout::MultiResolution, 0.3).is_err());
    }
}
