//! Flow in a square duct, walls at y = 0, L and z = 0, L (no slip), periodic in x, driven from
//! rest by a body force F along x: the 3-D instance of [`super::poiseuille`]. L = 1 m,
//! nu = 0.1 m^2/s, F set for a steady centre-line speed of 1 m/s: Re = 10.
//!
//! The reference is the steady single series (Shah and London's form) minus the decaying part
//! of the double sine series, u(y, z, t) = u_inf(y, z) - sum over odd m, n of
//! 16 F / (pi^2 m n nu lambda) e^(-nu lambda t) sin(m pi y / L) sin(n pi z / L),
//! lambda = pi^2 (m^2 + n^2) / L^2, which equals the full double series from rest
//! (/work/refdata/duct.md: 0.0736713533 F L^2 / nu at the centre, steady).

use super::*;
use crate::layout::block_in;
use crate::space::D3;

/// Side L of the square cross-section (m).
pub const SIDE: f64 = 1.0;
/// Kinematic viscosity (m^2/s).
pub const VISCOSITY: f64 = 0.1;
/// Steady centre-line speed over F L^2 / nu (the single series at y = z = L/2).
pub const CENTRE_COEFFICIENT: f64 = 0.073_671_353_3;
/// Steady centre-line speed (m/s).
pub const U_CENTRE: f64 = 1.0;
/// The body force F = nu U_c / (0.0736713533 L^2) (m/s^2).
pub const BODY_FORCE: f64 = VISCOSITY * U_CENTRE / (CENTRE_COEFFICIENT * SIDE * SIDE);

/// The duct with `n` fine spacings across L (a multiple of 8), period L along x: uniform, or
/// fine within L/4 of every wall and twice as coarse in the middle square. Walls of the fine
/// spacing, deep enough for the coarse one ([`wall_layers`]), spanning the period along x.
pub fn case(n: usize, layout: Layout) -> Result<Case<D3>> {
    case_with_period(n, layout, SIDE)
}

/// [`case`] with the period `length` along x (a whole number of coarse spacings, at least
/// 5.2 of them: the periodic box must hold twice the widest cut-off).
pub fn case_with_period(n: usize, layout: Layout, length: f64) -> Result<Case<D3>> {
    let l = SIDE;
    let d = l / n as f64;
    let mut p = ParticleSet::<D3>::empty();
    let d_coarse = match layout {
        Layout::Uniform => {
            let (q, s) = block_in::<D3>([0.0; 3], [length, l, l], d)?;
            p.add(&q, &s)?;
            d
        }
        Layout::MultiResolution => {
            let (a, b) = (0.25 * l, 0.75 * l);
            // The fine frame: two slabs along y (full z) and two along z (between them in y).
            for (lo, hi) in [
                ([0.0, 0.0, 0.0], [length, a, l]),
                ([0.0, b, 0.0], [length, l, l]),
                ([0.0, a, 0.0], [length, b, a]),
                ([0.0, a, b], [length, b, l]),
            ] {
                let (q, s) = block_in::<D3>(lo, hi, d)?;
                p.add(&q, &s)?;
            }
            let (q, s) = block_in::<D3>([0.0, a, a], [length, b, b], 2.0 * d)?;
            p.add(&q, &s)?;
            2.0 * d
        }
    };
    let t = wall_layers(d_coarse, d) as f64 * d;
    // Walls across y span the walls across z (the edges), those across z the inside in y.
    for (lo, hi) in [
        ([0.0, -t, -t], [length, 0.0, l + t]),
        ([0.0, l, -t], [length, l + t, l + t]),
        ([0.0, 0.0, -t], [length, l, 0.0]),
        ([0.0, 0.0, l], [length, l, l + t]),
    ] {
        let (q, s) = block_in::<D3>(lo, hi, d)?;
        p.add_kind(ParticleKind::Wall, &q, &s)?;
    }
    p.set_periodic(Some(PeriodicBox::<D3>::with_axes(
        [true, false, false],
        [0.0; 3],
        [length, l, l],
    )?));
    let pressure = vec![0.0; p.len()];
    Ok(Case {
        particles: p,
        settings: SolverSettings {
            density: RHO,
            viscosity: VISCOSITY,
            gravity: [BODY_FORCE, 0.0, 0.0],
            ..SolverSettings::for_space::<D3>()
        },
        pressure,
        d_fine: d,
        d_coarse,
    })
}

/// The steady profile u_inf(y, z) by the single series F y (L - y) / (2 nu) - sum over odd n
/// of 4 F L^2 / (nu pi^3 n^3) cosh(n pi (z - L/2) / L) / cosh(n pi / 2) sin(n pi y / L)
/// (200 terms: round-off for z at least L/1000 from a wall).
pub fn steady(y: f64, z: f64) -> f64 {
    let (l, nu, f) = (SIDE, VISCOSITY, BODY_FORCE);
    let mut u = f / (2.0 * nu) * y * (l - y);
    let s = ((z - 0.5 * l) / l).abs();
    for k in 0..200 {
        let n = (2 * k + 1) as f64;
        // cosh(n pi s) / cosh(n pi / 2) without overflow.
        let ratio = (n * PI * (s - 0.5)).exp() * (1.0 + (-2.0 * n * PI * s).exp())
            / (1.0 + (-n * PI).exp());
        u -= 4.0 * f * l * l / (nu * PI.powi(3) * n.powi(3)) * ratio * (n * PI * y / l).sin();
    }
    u
}

/// The series solution from rest u(y, z, t): [`steady`] minus the decaying double series over
/// odd m, n up to 119 (terms below 1e-17 of their start skipped; 1e-9 relative at the centre
/// for t >= 0.005 L^2 / nu, /work/refdata/duct.md).
pub fn velocity(y: f64, z: f64, t: f64) -> f64 {
    let (l, nu, f) = (SIDE, VISCOSITY, BODY_FORCE);
    let mut decay = 0.0;
    for i in 0..60 {
        let m = (2 * i + 1) as f64;
        let sy = (m * PI * y / l).sin();
        for j in 0..60 {
            let n = (2 * j + 1) as f64;
            let lambda = PI * PI * (m * m + n * n) / (l * l);
            let e = (-nu * lambda * t).exp();
            if e < 1e-17 {
                break;
            }
            decay += 16.0 * f / (PI * PI * m * n * nu * lambda) * e * sy * (n * PI * z / l).sin();
        }
    }
    steady(y, z) - decay
}

/// (velocity rel L2 against `reference(y, z)`, RMS cross-flow speed / U_c) over the fluid,
/// volume weighted.
pub fn errors(solver: &Solver<D3>, reference: impl Fn(f64, f64) -> f64) -> (f64, f64) {
    let p = solver.particles();
    let u = solver.velocity();
    let (mut e2, mut r2, mut c2, mut vol) = (0.0, 0.0, 0.0, 0.0);
    for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
        let w = p.spacing()[i].powi(3);
        let r = reference(p.coord(1)[i], p.coord(2)[i]);
        e2 += w * (u[0][i] - r).powi(2);
        r2 += w * r * r;
        c2 += w * (u[1][i] * u[1][i] + u[2][i] * u[2][i]);
        vol += w;
    }
    ((e2 / r2).sqrt(), (c2 / vol).sqrt() / U_CENTRE)
}
