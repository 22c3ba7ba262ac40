//! Still water of depth H in a 3-D tank of H x H footprint, walls on five sides (a floor and
//! four side walls meeting in edges and in corners where three walls meet), gravity -g along z,
//! free surface on top: the 3-D instance of [`super::tank`].

use super::*;
use crate::layout::{block_in, tank_walls_in};
use crate::space::D3;

/// Water depth H (m); the footprint is H x H and the tank's walls reach 1.5 H.
pub const DEPTH: f64 = 1.0;

/// The tank with `n` coarse spacings over the depth (and over each side of the footprint):
/// uniform (spacing H/n), or the bottom half at half the spacing (MR). Walls of the fine
/// spacing, deep enough for the coarse one ([`wall_layers`]); the pressure hydrostatic.
pub fn case(n: usize, layout: Layout) -> Result<Case<D3>> {
    let h = DEPTH;
    let d = h / n as f64;
    let mut p = ParticleSet::<D3>::empty();
    let bands: Vec<(f64, f64, f64)> = match layout {
        Layout::Uniform => vec![(0.0, h, d)],
        Layout::MultiResolution => vec![(0.0, 0.5 * h, 0.5 * d), (0.5 * h, h, d)],
    };
    for &(z0, z1, di) in &bands {
        let (q, s) = block_in::<D3>([0.0, 0.0, z0], [h, h, z1], di)?;
        p.add(&q, &s)?;
    }
    let d_fine = bands[0].2;
    let layers = wall_layers(d, d_fine);
    let (q, s) = tank_walls_in::<D3>([0.0; 3], [h, h, 1.5 * h], d_fine, layers)?;
    p.add_kind(ParticleKind::Wall, &q, &s)?;
    let pressure = (0..p.len())
        .map(|i| {
            if p.is_fluid(i) {
                RHO * G * (h - p.coord(2)[i])
            } else {
                0.0
            }
        })
        .collect();
    Ok(Case {
        particles: p,
        settings: SolverSettings {
            density: RHO,
            viscosity: 1e-6,
            gravity: [0.0, 0.0, -G],
            ..SolverSettings::for_space::<D3>()
        },
        pressure,
        d_fine,
        d_coarse: d,
    })
}

/// Where a fluid particle of the tank sits with respect to the walls: how many side walls lie
/// within one spacing of it (0 in the middle, 1 along a side wall, 2 in a vertical edge
/// column), and whether it is in the start's top layer, the bottom layer or between.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Place {
    /// Side walls within one spacing (0, 1 or 2).
    pub sides: usize,
    /// 0: bottom layer (on the floor), 1: between, 2: top layer (the free surface).
    pub level: usize,
}

/// The place of fluid particle i of `start` (the case's particles at t = 0).
pub fn place(start: &ParticleSet<D3>, i: usize) -> Place {
    let h = DEPTH;
    let d = start.spacing()[i];
    let sides = (0..2)
        .filter(|&a| {
            let x = start.coord(a)[i];
            x < d || x > h - d
        })
        .count();
    let z = start.coord(2)[i];
    let level = if h - z < d {
        2
    } else if z < d {
        0
    } else {
        1
    };
    Place { sides, level }
}

/// Figures of the 3-D still tank at a solver's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figures {
    /// Mean height of the flagged fluid particles (m).
    pub surface_height: f64,
    /// Pressure rel L2 over the fluid against rho g (h_s - z), h_s the surface height.
    pub pressure_error: f64,
    /// Largest fluid speed over sqrt(g H).
    pub max_speed: f64,
    /// Fluid particles flagged below the top two layers of the start (should be 0).
    pub interior_flagged: usize,
    /// Fluid particles of the top layer of the start not flagged (should be 0).
    pub top_missed: usize,
    /// Of those, the ones in an edge column (next to two side walls, where three walls meet
    /// the surface's corner).
    pub corner_missed: usize,
    /// Fluid particles inside or beyond a wall (should be 0).
    pub outside: usize,
}

/// The figures of `solver` against `start` (the case's particles at t = 0, same order).
pub fn figures(solver: &Solver<D3>, start: &ParticleSet<D3>) -> Figures {
    let h = DEPTH;
    let p = solver.particles();
    let surf = solver.free_surface();
    let u = solver.velocity();
    let fluid: Vec<usize> = (0..p.len()).filter(|&i| p.is_fluid(i)).collect();
    let flagged: Vec<usize> = fluid.iter().copied().filter(|&i| surf[i]).collect();
    let surface_height =
        flagged.iter().map(|&i| p.coord(2)[i]).sum::<f64>() / flagged.len().max(1) as f64;
    let (mut e2, mut r2, mut max_speed) = (0.0, 0.0, 0.0f64);
    let (mut interior_flagged, mut top_missed, mut corner_missed, mut outside) = (0, 0, 0, 0);
    for &i in &fluid {
        let w = p.spacing()[i].powi(3);
        let z = p.coord(2)[i];
        let exact = RHO * G * (surface_height - z);
        e2 += w * (solver.pressure()[i] - exact).powi(2);
        r2 += w * exact * exact;
        let speed = (0..3).map(|a| u[a][i] * u[a][i]).sum::<f64>().sqrt();
        max_speed = max_speed.max(speed);
        let d = start.spacing()[i];
        let depth0 = h - start.coord(2)[i];
        if surf[i] && depth0 > 2.0 * d {
            interior_flagged += 1;
        }
        if !surf[i] && depth0 < d {
            top_missed += 1;
            if place(start, i).sides == 2 {
                corner_missed += 1;
            }
        }
        let inside = (0..2).all(|a| (0.0..=h).contains(&p.coord(a)[i])) && z >= 0.0;
        if !inside {
            outside += 1;
        }
    }
    Figures {
        surface_height,
        pressure_error: (e2 / r2).sqrt(),
        max_speed: max_speed / (G * h).sqrt(),
        interior_flagged,
        top_missed,
        corner_missed,
        outside,
    }
}
