//! Still water of depth H in a tank 2H wide, walls on three sides, free surface on top.

use super::*;

/// Water depth H (m).
pub const DEPTH: f64 = 1.0;

/// The tank with `n` coarse spacings over the depth: uniform, or the bottom half at half
/// the spacing.
pub fn case(n: usize, layout: Layout) -> Result<Case> {
    let h = DEPTH;
    water_in_tank(
        [2.0 * h, h],
        0.5 * h,
        [2.0 * h, 1.5 * h],
        h / n as f64,
        layout,
    )
}

/// Figures of the still tank at a solver's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figures {
    /// Mean height of the flagged fluid particles (m).
    pub surface_height: f64,
    /// Pressure rel L2 over the fluid against rho g (h_s - y), h_s the surface height.
    pub pressure_error: f64,
    /// Pressure rel L2 against rho g (H - y), H the nominal depth.
    pub pressure_error_nominal: f64,
    /// Largest fluid speed over sqrt(g H).
    pub max_speed: f64,
    /// Fluid particles flagged below the top two layers of the start (should be 0).
    pub interior_flagged: usize,
    /// Fluid particles of the top layer of the start not flagged (should be 0).
    pub top_missed: usize,
    /// Fluid particles inside or beyond a wall (should be 0).
    pub outside: usize,
}

/// The figures of `solver` against `start` (the case's particles at t = 0, same order).
pub fn figures(solver: &Solver, start: &ParticleSet) -> Figures {
    let h = DEPTH;
    let p = solver.particles();
    let surf = solver.free_surface();
    let (u, v) = (&solver.velocity()[0], &solver.velocity()[1]);
    let fluid: Vec<usize> = (0..p.len()).filter(|&i| p.is_fluid(i)).collect();
    let flagged: Vec<usize> = fluid.iter().copied().filter(|&i| surf[i]).collect();
    let surface_height =
        flagged.iter().map(|&i| p.y()[i]).sum::<f64>() / flagged.len().max(1) as f64;
    let (mut e2, mut e2n, mut r2) = (0.0, 0.0, 0.0);
    let mut max_speed = 0.0f64;
    let (mut interior_flagged, mut top_missed, mut outside) = (0, 0, 0);
    for &i in &fluid {
        let w = p.spacing()[i].powi(2);
        let pr = solver.pressure()[i];
        let nominal = RHO * G * (h - p.y()[i]);
        e2 += w * (pr - RHO * G * (surface_height - p.y()[i])).powi(2);
        e2n += w * (pr - nominal).powi(2);
        r2 += w * nominal * nominal;
        max_speed = max_speed.max(u[i].hypot(v[i]));
        let d = start.spacing()[i];
        let depth0 = h - start.y()[i];
        if surf[i] && depth0 > 2.0 * d {
            interior_flagged += 1;
        }
        if !surf[i] && depth0 < d {
            top_missed += 1;
        }
        let (x, y) = (p.x()[i], p.y()[i]);
        if !(0.0..=2.0 * h).contains(&x) || y < 0.0 {
            outside += 1;
        }
    }
    Figures {
        surface_height,
        pressure_error: (e2 / r2).sqrt(),
        pressure_error_nominal: (e2n / r2).sqrt(),
        max_speed: max_speed / (G * h).sqrt(),
        interior_flagged,
        top_missed,
        outside,
    }
}
