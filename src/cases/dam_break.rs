//! The dam break: a water column of width a = 1 m and height 2a at the left wall of a tank 4a
//! wide (Martin and Moyce 1952; Koshizuka and Oka 1996).

use super::*;

/// Column width a (m).
pub const WIDTH: f64 = 1.0;

/// Martin and Moyce (1952), a = 2.25 in, n^2 = 2: (T = t sqrt(2 g / a), Z / a).
pub const MARTIN_MOYCE: [(f64, f64); 5] = [
    (0.832, 1.217),
    (1.219, 1.474),
    (1.997, 2.292),
    (2.547, 2.995),
    (3.345, 4.134),
];
/// Koshizuka and Oka (1996): (T, Z / a).
pub const KOSHIZUKA_OKA: [(f64, f64); 9] = [
    (0.0, 1.000),
    (0.381, 1.111),
    (0.769, 1.252),
    (1.153, 1.505),
    (1.537, 1.892),
    (1.935, 2.241),
    (2.323, 2.615),
    (2.719, 3.003),
    (3.096, 3.624),
];

/// The time unit sqrt(a / (2 g)) of T.
pub fn time_unit() -> f64 {
    (WIDTH / (2.0 * G)).sqrt()
}

/// The column with `n` coarse spacings over a: uniform, or its lower quarter (height a/2) at
/// half the spacing. The tank is 4a wide and 3a high, open: the run-up jet on the right
/// wall rises above it, so fluid may go two box sizes beyond the walls before a step is
/// refused (`domain_margin` 2).
pub fn case(n: usize, layout: Layout) -> Result<Case> {
    let a = WIDTH;
    let mut case = water_in_tank(
        [a, 2.0 * a],
        0.5 * a,
        [4.0 * a, 3.0 * a],
        a / n as f64,
        layout,
    )?;
    case.settings.domain_margin = 2.0;
    Ok(case)
}

/// The MR layout of [`case`] with walls of two spacings in place of fine walls throughout
/// ([`crate::layout::graded_tank_walls`]: two layers of the fine spacing, then coarse
/// layers to the depth the coarse fluid's support needs; 1,224 wall particles instead of
/// 2,050 at n = 20). The fluid, the pressure and the settings are those of [`case`].
pub fn case_with_graded_walls(n: usize) -> Result<Case> {
    let mr = case(n, Layout::MultiResolution)?;
    let q = &mr.particles;
    let fluid: Vec<usize> = (0..q.len()).filter(|&i| q.is_fluid(i)).collect();
    let positions: Vec<f64> = fluid.iter().flat_map(|&i| [q.x()[i], q.y()[i]]).collect();
    let spacing: Vec<f64> = fluid.iter().map(|&i| q.spacing()[i]).collect();
    let mut p = ParticleSet::new();
    p.add(&positions, &spacing)?;
    let (d_fine, d_coarse) = (mr.d_fine, mr.d_coarse);
    let a = WIDTH;
    let (w, s) = graded_tank_walls(
        [0.0, 0.0],
        [4.0 * a, 3.0 * a],
        [d_fine, d_coarse],
        2,
        wall_depth(d_coarse, d_fine),
    )?;
    p.add_kind(ParticleKind::Wall, &w, &s)?;
    let pressure = hydrostatic(&p, |_| 2.0 * a);
    Ok(Case {
        particles: p,
        pressure,
        ..mr
    })
}

/// The surge front Z: the right edge (x + d/2) of the fluid connected to the column along
/// the floor. Fluid particles within 2 d_i of the floor are taken in x order from the
/// column; the front stops at the first gap wider than twice the larger spacing (drops
/// thrown ahead do not count).
pub fn front(solver: &Solver) -> f64 {
    let p = solver.particles();
    let mut floor: Vec<usize> = (0..p.len())
        .filter(|&i| p.is_fluid(i) && p.y()[i] < 2.0 * p.spacing()[i])
        .collect();
    floor.sort_by(|&a, &b| p.x()[a].total_cmp(&p.x()[b]));
    let mut front = floor
        .first()
        .map_or(f64::NAN, |&i| p.x()[i] + 0.5 * p.spacing()[i]);
    for w in floor.windows(2) {
        let (i, j) = (w[0], w[1]);
        if p.x()[j] - p.x()[i] > 2.0 * p.spacing()[i].max(p.spacing()[j]) {
            break;
        }
        front = p.x()[j] + 0.5 * p.spacing()[j];
    }
    front
}

/// Linear interpolation of a digitised series at T (None outside its range).
pub fn interpolate(data: &[(f64, f64)], t: f64) -> Option<f64> {
    data.windows(2)
        .find(|w| w[0].0 <= t && t <= w[1].0)
        .map(|w| w[0].1 + (w[1].1 - w[0].1) * (t - w[0].0) / (w[1].0 - w[0].0))
}

/// The pressure at a probe point: the mean over fluid particles within 1.5 d of it (0 when
/// none is there: the point is dry).
pub fn probe_pressure(solver: &Solver, point: [f64; 2]) -> f64 {
    let p = solver.particles();
    let (mut sum, mut n) = (0.0, 0usize);
    for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
        let r = (p.x()[i] - point[0]).hypot(p.y()[i] - point[1]);
        if r < 1.5 * p.spacing()[i] {
            sum += solver.pressure()[i];
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}
