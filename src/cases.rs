//! The wall-bounded benchmark cases (docs/method.md, "Benchmarks 3 to 6"): particle layouts,
//! initial states and reference solutions of the channel flow, the still tank, the standing
//! wave and the dam break. The integration tests, `mrisph-bench` and the examples build their
//! runs from here; the C driver `c_examples/wall_cases.c` builds the same layouts through the C
//! ABI.
//!
//! Every case has a uniform layout and a multi-resolution one (fine particles where the flow
//! needs them, spacing ratio 2). Walls are wall particles of the finest spacing next to them,
//! deep enough for the widest kernel support in use ([`wall_layers`]); the dam break also comes
//! with walls of two spacings ([`dam_break::case_with_graded_walls`]).

use std::f64::consts::PI;

use crate::error::Result;
use crate::layout::{block, graded_tank_walls, tank_walls};
use crate::mr::MrMode;
use crate::particles::{ParticleKind, ParticleSet, PeriodicBox};
use crate::step::{Solver, SolverSettings};

/// Density of water used by every case (kg/m^3).
pub const RHO: f64 = 1000.0;
/// Gravity used by the free-surface cases (m/s^2).
pub const G: f64 = 9.81;

/// Uniform particles, or the case's multi-resolution layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// One spacing everywhere (the case's fine spacing unless said otherwise).
    Uniform,
    /// Fine particles where the case needs them, coarse (twice the spacing) elsewhere.
    MultiResolution,
}

/// A case ready to run: its particles, settings and initial pressure (the hydrostatic field
/// where there is gravity, the first PPE warm start).
#[derive(Debug, Clone)]
pub struct Case {
    /// Fluid and wall particles.
    pub particles: ParticleSet,
    /// Density, viscosity and body force of the case (other settings at their defaults).
    pub settings: SolverSettings,
    /// Initial pressure per particle.
    pub pressure: Vec<f64>,
    /// The finest spacing of the layout.
    pub d_fine: f64,
    /// The coarsest spacing of the layout.
    pub d_coarse: f64,
}

impl Case {
    /// A solver on the case in `mode` with `threads` worker threads.
    pub fn solver(&self, mode: MrMode, threads: usize) -> Result<Solver> {
        let mut solver = Solver::new(&self.particles)?;
        solver.set_mode(mode);
        solver.set_threads(threads)?;
        solver.set_settings(self.settings)?;
        solver.set_pressure(&self.pressure)?;
        Ok(solver)
    }
}

/// Wall layers of spacing `d_wall` that give a full support of radius 2 k d_coarse (k = 1.3)
/// to the first fluid particle, which sits d_wall / 2 from the wall.
pub fn wall_layers(d_coarse: f64, d_wall: f64) -> usize {
    (wall_depth(d_coarse, d_wall) / d_wall - 1e-9).ceil() as usize
}

/// The depth 2 k d_coarse - d_wall / 2 (k = 1.3) that a wall whose surface layer has spacing
/// `d_wall` needs behind its surface.
pub fn wall_depth(d_coarse: f64, d_wall: f64) -> f64 {
    2.0 * 1.3 * d_coarse - 0.5 * d_wall
}

fn settings(viscosity: f64, gravity: [f64; 2]) -> SolverSettings {
    SolverSettings {
        density: RHO,
        viscosity,
        gravity,
        ..SolverSettings::default()
    }
}

fn hydrostatic(particles: &ParticleSet, surface: impl Fn(f64) -> f64) -> Vec<f64> {
    (0..particles.len())
        .map(|i| {
            if particles.is_fluid(i) {
                RHO * G * (surface(particles.x()[i]) - particles.y()[i]).max(0.0)
            } else {
                0.0
            }
        })
        .collect()
}

/// Adds horizontal bands [y0, y1) of fluid of the given spacings over [x0, x1).
fn add_bands(particles: &mut ParticleSet, x: [f64; 2], bands: &[(f64, f64, f64)]) -> Result<()> {
    for &(y0, y1, d) in bands {
        let (q, s) = block([x[0], y0], [x[1], y1], d)?;
        particles.add(&q, &s)?;
    }
    Ok(())
}

/// Water at rest filling [0, size[0]) x [0, size[1]) at the left of an open tank whose inside is
/// [0, tank[0]) x [0, tank[1]), with spacing `d` (uniform) or `d / 2` below `fine_below` (MR);
/// walls of the fine spacing, the pressure hydrostatic.
fn water_in_tank(
    size: [f64; 2],
    fine_below: f64,
    tank: [f64; 2],
    d: f64,
    layout: Layout,
) -> Result<Case> {
    let mut p = ParticleSet::new();
    let d_fine = match layout {
        Layout::Uniform => {
            add_bands(&mut p, [0.0, size[0]], &[(0.0, size[1], d)])?;
            d
        }
        Layout::MultiResolution => {
            let bands = [(0.0, fine_below, 0.5 * d), (fine_below, size[1], d)];
            add_bands(&mut p, [0.0, size[0]], &bands)?;
            0.5 * d
        }
    };
    in_tank(p, tank, [d_fine, d], |_| size[1])
}

/// Adds the walls of an open tank with inside [0, tank[0]) x [0, tank[1]) to the fluid `p`
/// (spacing d_fine, deep enough for d_coarse) and starts the pressure hydrostatic below
/// `surface(x)`; water viscosity, gravity -g.
fn in_tank(
    mut p: ParticleSet,
    tank: [f64; 2],
    [d_fine, d_coarse]: [f64; 2],
    surface: impl Fn(f64) -> f64,
) -> Result<Case> {
    let (q, s) = tank_walls([0.0, 0.0], tank, d_fine, wall_layers(d_coarse, d_fine))?;
    p.add_kind(ParticleKind::Wall, &q, &s)?;
    let pressure = hydrostatic(&p, surface);
    Ok(Case {
        particles: p,
        settings: settings(1e-6, [0.0, -G]),
        pressure,
        d_fine,
        d_coarse,
    })
}

/// Channel flow between walls at y = 0 and y = H, periodic in x, driven from rest by a body
/// force g_x (Morris, Fox and Zhu 1997). H = 1 m, nu = 0.1 m^2/s, U_max = 1 m/s: Re = 10.
pub mod poiseuille {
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
        let (u, v) = solver.velocity();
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
}

/// Still water of depth H in a tank 2H wide, walls on three sides, free surface on top.
pub mod tank {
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
        let (u, v) = solver.velocity();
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
}

/// A standing wave in a tank of width L = 1 m and depth h = L/2, surface
/// h + A cos(pi x / L) at rest at t = 0.
pub mod wave {
    use super::*;

    /// Tank width L (m).
    pub const LENGTH: f64 = 1.0;
    /// Still-water depth (m).
    pub const DEPTH: f64 = 0.5;

    /// Linear-theory period 2 pi / omega, omega^2 = g k tanh(k h), k = pi / L.
    pub fn linear_period() -> f64 {
        let k = PI / LENGTH;
        2.0 * PI / (G * k * (k * DEPTH).tanh()).sqrt()
    }

    /// The wave of amplitude `a` (m) with `n` coarse spacings over L: uniform, or a fine band
    /// (half the spacing) within L/8 of the surface. The columns are stretched to the initial
    /// surface; the pressure starts hydrostatic under it.
    pub fn case(n: usize, layout: Layout, a: f64) -> Result<Case> {
        let (l, h) = (LENGTH, DEPTH);
        let d = l / n as f64;
        let mut p = ParticleSet::new();
        let bands = match layout {
            Layout::Uniform => vec![(0.0, h, d)],
            Layout::MultiResolution => vec![(0.0, h - l / 8.0, d), (h - l / 8.0, h, 0.5 * d)],
        };
        let d_fine = bands.last().map_or(d, |b| b.2);
        let eta = |x: f64| a * (PI * x / l).cos();
        let mut positions = Vec::new();
        let mut spacing = Vec::new();
        for &(y0, y1, dd) in &bands {
            let (q, s) = block([0.0, y0], [l, y1], dd)?;
            positions.extend(q);
            spacing.extend(s);
        }
        for q in positions.chunks_exact_mut(2) {
            q[1] *= (h + eta(q[0])) / h;
        }
        p.add(&positions, &spacing)?;
        in_tank(p, [l, h + 0.3 * l], [d_fine, d], |x| h + eta(x))
    }

    /// The surface elevation at the left wall: the mean height of the flagged fluid particles
    /// within 1.5 d_fine of it, minus the still depth (NaN when none is flagged there).
    pub fn elevation_at_wall(solver: &Solver, d_fine: f64) -> f64 {
        let p = solver.particles();
        let surf = solver.free_surface();
        let (mut sum, mut n) = (0.0, 0usize);
        for i in (0..p.len()).filter(|&i| surf[i] && p.x()[i] < 1.5 * d_fine) {
            sum += p.y()[i];
            n += 1;
        }
        if n == 0 {
            f64::NAN
        } else {
            sum / n as f64 - DEPTH
        }
    }

    /// Periods (between successive down-crossings of the mean) and half peak-to-peak amplitudes
    /// within each of them, from an elevation series (t, eta).
    pub fn periods_and_amplitudes(series: &[(f64, f64)]) -> (Vec<f64>, Vec<f64>) {
        let valid: Vec<(f64, f64)> = series.iter().copied().filter(|s| s.1.is_finite()).collect();
        if valid.len() < 3 {
            return (Vec::new(), Vec::new());
        }
        let mean = valid.iter().map(|s| s.1).sum::<f64>() / valid.len() as f64;
        let mut crossings = Vec::new();
        for w in valid.windows(2) {
            let (a, b) = (w[0].1 - mean, w[1].1 - mean);
            if a > 0.0 && b <= 0.0 {
                crossings.push(w[0].0 + (w[1].0 - w[0].0) * a / (a - b));
            }
        }
        let periods = crossings.windows(2).map(|w| w[1] - w[0]).collect();
        let amplitudes = crossings
            .windows(2)
            .map(|w| {
                let (lo, hi) = valid
                    .iter()
                    .filter(|s| s.0 >= w[0] && s.0 < w[1])
                    .fold((f64::MAX, f64::MIN), |(lo, hi), s| {
                        (lo.min(s.1), hi.max(s.1))
                    });
                0.5 * (hi - lo)
            })
            .collect();
        (periods, amplitudes)
    }
}

/// The dam break: a water column of width a = 1 m and height 2a at the left wall of a tank 4a
/// wide (Martin and Moyce 1952; Koshizuka and Oka 1996).
pub mod dam_break {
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
}
