//! Channel flow between walls at y = 0 and y = H, periodic in x, driven from rest by a body
//! force g_x (Morris, Fox and Zhu 1997). H = 1 m, nu = 0.1 m^2/s, U_max = 1 m/s: Re = 10.

use super::*;

/// Channel height H (m).
pub const HEIGHT: f64 = 1.0;
/// Kinematic viscosity (m^2/s).
pub const VISCOSITY: f64 = 0.1;
/// Centre-line speed at steady state (m/s).
pub const U_MAX: f64 = 1.0;
/// The body force g_x = 8 nu U_max / H^2.
pub const BODY_FORCE: f64 = 8.0 * VISCOSITY * U_MAX / (HEIGHT * HEIGHT);

/// The channel with `n` fine spacings across H (multiple of 8): uniform, or fine within H/4
/// of each wall and twice as coarse in the middle. The period in x is H.
pub fn case(n: usize, layout: Layout) -> Result<Case> {
    let h = HEIGHT;
    let d = h / n as f64;
    let lx = h;
    let mut p = ParticleSet::new();
    let d_coarse = match layout {
        Layout::Uniform => {
            add_bands(&mut p, [0.0, lx], &[(0.0, h, d)])?;
            d
        }
        Layout::MultiResolution => {
            let bands = [
                (0.0, 0.25 * h, d),
                (0.25 * h, 0.75 * h, 2.0 * d),
                (0.75 * h, h, d),
            ];
            add_bands(&mut p, [0.0, lx], &bands)?;
            2.0 * d
        }
    };
    let t = wall_layers(d_coarse, d) as f64 * d;
    for (y0, y1) in [(-t, 0.0), (h, h + t)] {
        let (q, s) = block([0.0, y0], [lx, y1], d)?;
        p.add_kind(ParticleKind::Wall, &q, &s)?;
    }
    p.set_periodic(Some(PeriodicBox::with_axes(
        [true, false],
        [0.0, 0.0],
        [lx, h],
    )?));
    let pressure = vec![0.0; p.len()];
    Ok(Case {
        particles: p,
        settings: settings(VISCOSITY, [BODY_FORCE, 0.0]),
        pressure,
        d_fine: d,
        d_coarse,
    })
}

/// The series solution u(y, t) from rest (200 terms: converged to round-off for
/// t >= 1e-4 H^2 / nu).
pub fn velocity(y: f64, t: f64) -> f64 {
    let (h, nu, g) = (HEIGHT, VISCOSITY, BODY_FORCE);
    let mut u = g / (2.0 * nu) * y * (h - y);
    for k in 0..200 {
        let m = (2 * k + 1) as f64;
        u -= 4.0 * g * h * h / (nu * PI.powi(3) * m.powi(3))
            * (PI * y * m / h).sin()
            * (-m * m * PI * PI * nu * t / (h * h)).exp();
    }
    u
}

/// The steady profile g_x y (H - y) / (2 nu).
pub fn steady(y: f64) -> f64 {
    BODY_FORCE * y * (HEIGHT - y) / (2.0 * VISCOSITY)
}

/// (velocity rel L2 against `reference(y)`, RMS wall-normal velocity / U_max) over the
/// fluid, volume weighted.
pub fn errors(solver: &Solver, reference: impl Fn(f64) -> f64) -> (f64, f64) {
    let p = solver.particles();
    let (u, v) = (&solver.velocity()[0], &solver.velocity()[1]);
    let (mut e2, mut r2, mut v2, mut vol) = (0.0, 0.0, 0.0, 0.0);
    for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
        let w = p.spacing()[i].powi(2);
        let r = reference(p.y()[i]);
        e2 += w * (u[i] - r).powi(2);
        r2 += w * r * r;
        v2 += w * v[i] * v[i];
        vol += w;
    }
    ((e2 / r2).sqrt(), (v2 / vol).sqrt() / U_MAX)
}
