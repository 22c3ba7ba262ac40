//! Solid walls (docs/method.md, "Walls and free surfaces"): the geometry of the wall particles
//! (which of them lie on a wall surface, and the surface's outward normal there), the checks a
//! set with walls must pass before a solver accepts it, the pressure extrapolation that imposes
//! the Neumann condition on the pressure, and the no-slip points of the viscous term.
//!
//! Wall particles fill the kernel support beyond the wall surface, several layers deep, so that
//! the fluid's high-order moment matrices stay full and well conditioned. Their pressure is
//! extrapolated from the fluid with the body force (Adami, Hu and Adams 2012),
//! p_w = sum_f W_wf [p_f + rho0 (g - a_w) . (r_w - r_f)] / sum_f W_wf, which is exact for a
//! hydrostatic pressure; the PPE carries it as one row per wall particle. The viscous term sees
//! the wall through the points where the wall surface lies (half a spacing out from the surface
//! layer's particles) with the wall's velocity there: a one-sided fit, exact for quadratic
//! velocities that satisfy no-slip.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::kernel::{dw_dr_over_r, w};
use crate::mr::{Smoothing, SmoothingRule};
use crate::neighbours::{CellGrid, GridPairs, Neighbour, PairVisitor};
use crate::parallel::update_vectors;
use crate::particles::{ParticleKind, ParticleSet};
use crate::space::{Space, D2};

/// The geometry of a set's wall particles, computed once (walls translate rigidly, so it does
/// not change).
#[derive(Debug, Clone, Default)]
pub struct WallGeometry<S: Space = D2> {
    /// Unit normal of the wall surface, pointing out of the wall, at each surface-layer wall
    /// particle (zero elsewhere).
    normal: Vec<S::Vector>,
    /// Whether each particle is a wall particle on a wall surface: the place one spacing out
    /// along its normal holds no wall particle (none of its spacing or finer within half its
    /// spacing, none coarser within half that one's cell diagonal).
    surface: Vec<bool>,
    /// The normal of the nearest surface-layer particle, at every wall particle.
    facing: Vec<S::Vector>,
}

/// The cell grid of the largest smoothing length over `particles`.
fn large_grid<S: Space>(particles: &ParticleSet<S>, smoothing: &Smoothing) -> Result<CellGrid<S>> {
    let mut grid = CellGrid::empty();
    grid.rebuild(particles, smoothing, SmoothingRule::Large)?;
    Ok(grid)
}

/// The pairs within 2 h_large on `grid`.
fn large_pairs<'a, S: Space>(
    grid: &'a CellGrid<S>,
    particles: &'a ParticleSet<S>,
    smoothing: &'a Smoothing,
) -> GridPairs<'a, S> {
    GridPairs {
        grid,
        particles,
        smoothing,
        rule: SmoothingRule::Large,
    }
}

impl WallGeometry<D2> {
    /// The geometry of a set without walls (the phases' unit tests).
    #[cfg(test)]
    pub(crate) const NONE: WallGeometry = WallGeometry {
        normal: Vec::new(),
        surface: Vec::new(),
        facing: Vec::new(),
    };
}

impl<S: Space> WallGeometry<S> {
    /// The geometry of `particles`' walls (empty when there is none).
    pub fn new(particles: &ParticleSet<S>, smoothing: &Smoothing) -> Result<Self> {
        let n = particles.len();
        let zero = S::Vector::default();
        if particles.wall_count() == 0 {
            return Ok(Self {
                normal: vec![zero; n],
                surface: vec![false; n],
                facing: vec![zero; n],
            });
        }
        let grid = large_grid(particles, smoothing)?;
        let pairs = large_pairs(&grid, particles, smoothing);
        let spacing = particles.spacing();
        let h = smoothing.h();
        let mut normal = vec![zero; n];
        let mut surface = vec![false; n];
        normal
            .par_iter_mut()
            .zip(surface.par_iter_mut())
            .enumerate()
            .for_each(|(i, (normal, surface))| {
                if particles.is_fluid(i) {
                    return;
                }
                // Minus the wall's own concentration gradient: it points out of the wall.
                let mut g = S::Vector::default();
                pairs.visit(i, |nb| {
                    if !particles.is_fluid(nb.j) {
                        let f = S::volume(spacing[nb.j]) * dw_dr_over_r::<S>(nb.r, h[i]);
                        for a in 0..S::D {
                            g[a] += f * nb.dx[a];
                        }
                    }
                });
                let len = S::length(&g);
                if len.is_nan() || len <= 1e-9 / h[i] {
                    return;
                }
                let nrm = S::vector(|a| g[a] / len);
                // On the surface when the place one spacing out along the normal is free of wall:
                // not near a wall particle of this spacing or finer (2-D: within half a
                // spacing; 3-D: within the particle's cell, CELL_COVER), nor within the cell of
                // a coarser one (half its diagonal). Inside a wall whose layers change spacing,
                // or beside a wall on another lattice (a box on a floor), the concentration
                // gradient does not vanish, so the normal there points anywhere, and the place
                // it gives lies in a coarse cell or between the particles of its own lattice.
                let q = S::vector(|a| nrm[a] * spacing[i]);
                let mut covered = false;
                pairs.visit(i, |nb| {
                    if particles.is_fluid(nb.j) {
                        return;
                    }
                    let offset = S::vector(|a| nb.dx[a] - q[a]);
                    covered |= if spacing[nb.j] > spacing[i] {
                        S::length(&offset) < HALF_DIAGONAL[S::D - 2] * spacing[nb.j]
                    } else if CELL_COVER[S::D - 2] {
                        (0..S::D).all(|a| offset[a].abs() <= 0.5 * spacing[i])
                    } else {
                        S::length(&offset) < 0.5 * spacing[i]
                    };
                });
                if !covered {
                    *normal = nrm;
                    *surface = true;
                }
            });
        // Deeper layers take the normal of the nearest surface-layer particle (the direction in
        // which the wall faces the fluid there).
        let facing: Vec<S::Vector> = (0..n)
            .into_par_iter()
            .map(|i| {
                if particles.is_fluid(i) || surface[i] {
                    return normal[i];
                }
                let mut best = (f64::INFINITY, zero);
                pairs.visit(i, |nb| {
                    if surface[nb.j] && nb.r < best.0 {
                        best = (nb.r, normal[nb.j]);
                    }
                });
                best.1
            })
            .collect();
        Ok(Self {
            normal,
            surface,
            facing,
        })
    }

    /// The unit normal of the wall surface nearest to wall particle i, pointing out of the wall
    /// (zero for fluid particles and for wall particles with no surface in reach).
    #[inline]
    pub fn facing(&self, i: usize) -> S::Vector {
        self.facing[i]
    }

    /// Whether particle i is a wall particle on a wall surface.
    #[inline]
    pub fn on_surface(&self, i: usize) -> bool {
        self.surface[i]
    }

    /// Whether each particle is a surface-layer wall particle: one flag per particle of the set
    /// the geometry was made for (all false without walls).
    pub fn surface_flags(&self) -> &[bool] {
        &self.surface
    }

    /// The outward unit normal at a surface-layer wall particle (zero elsewhere).
    #[inline]
    pub fn normal(&self, i: usize) -> S::Vector {
        self.normal[i]
    }

    /// Checks a set with walls before a solver accepts it: at least one fluid particle; no
    /// fluid particle closer than half the mean spacing to a wall particle; every wall deep
    /// enough for the widest kernel support in use (2 h_large); no wall facing along a periodic
    /// axis. Each failure names the particles or the place.
    pub fn validate(&self, particles: &ParticleSet<S>, smoothing: &Smoothing) -> Result<()> {
        if particles.fluid_count() == 0 {
            return Err(Error::InvalidArgument(format!(
                "the set has {} wall particles and no fluid particle: a solver needs fluid",
                particles.wall_count()
            )));
        }
        if particles.wall_count() == 0 {
            return Ok(());
        }
        let grid = large_grid(particles, smoothing)?;
        let pairs = large_pairs(&grid, particles, smoothing);
        self.check_overlap(particles, &pairs)?;
        self.check_periodic_axes(particles)?;
        self.check_thickness(particles, smoothing, &pairs)?;
        if S::D == 3 {
            self.check_closed(particles, &pairs)?;
        }
        Ok(())
    }

    /// In 3-D, walls must close where they meet: no fluid particle may lie beside the end face
    /// of a wall (within half that wall particle's spacing of the face's plane, its normal
    /// across the line to the particle) while it is in front of another wall surface that
    /// faces the opposite way (normals more than 120 degrees apart) within its support. That
    /// is a wall stopping short of the wall it should meet: an edge strip missing where two
    /// side walls meet, or the corner column where three walls meet, through which the fluid
    /// sees outside the walls. In a closed tank every surface within a fluid particle's
    /// support faces it (the inside) or lies a whole wall depth behind it (the outside).
    fn check_closed(&self, particles: &ParticleSet<S>, pairs: &GridPairs<'_, S>) -> Result<()> {
        let d = particles.spacing();
        let open = (0..particles.len())
            .into_par_iter()
            .filter(|&i| particles.is_fluid(i))
            .find_map_first(|i| {
                // Offsets r_i - r_w and normals of the surface-layer wall particles in reach.
                let mut faces: Vec<(usize, S::Vector, f64)> = Vec::new();
                pairs.visit(i, |nb| {
                    if self.surface[nb.j] {
                        let n = self.normal[nb.j];
                        let along = -S::dot(&nb.dx, &n);
                        faces.push((nb.j, n, along));
                    }
                });
                let end = faces
                    .iter()
                    .find(|&&(w, n, along)| {
                        along.abs() <= 0.5 * d[w]
                            && faces
                                .iter()
                                .any(|&(_, m, ahead)| ahead > 0.0 && S::dot(&n, &m) < -0.5)
                    })
                    .copied();
                end.map(|(w, n, _)| (i, w, n))
            });
        if let Some((i, w, n)) = open {
            let (at_i, at_w, n) = (
                point(&particles.wrapped(i)),
                point(&particles.wrapped(w)),
                point(&n),
            );
            return Err(Error::InvalidArgument(format!(
                "the walls leave an opening at {at_w}: fluid particle {i} at {at_i} lies beside \
                 the end of a wall there (wall particle {w}, facing {n}) while another wall \
                 faces it the opposite way, so the walls stop short of each other (an open \
                 edge or corner): fill the wall particles where they meet"
            )));
        }
        Ok(())
    }

    fn check_overlap(&self, particles: &ParticleSet<S>, pairs: &GridPairs<'_, S>) -> Result<()> {
        let d = particles.spacing();
        for i in (0..particles.len()).filter(|&i| particles.is_fluid(i)) {
            let mut hit = None;
            pairs.visit(i, |nb| {
                let limit = 0.25 * (d[i] + d[nb.j]);
                if hit.is_none() && !particles.is_fluid(nb.j) && nb.r < limit {
                    hit = Some((nb.j, nb.r, limit));
                }
            });
            if let Some((j, r, limit)) = hit {
                let (at_i, at_j) = (point(&particles.wrapped(i)), point(&particles.wrapped(j)));
                return Err(Error::InvalidArgument(format!(
                    "fluid particle {i} at {at_i} and wall particle {j} at {at_j} \
                     are {r:.3e} apart, closer than half their mean spacing ({limit:.3e}): \
                     remove the fluid particles inside the wall"
                )));
            }
        }
        Ok(())
    }

    fn check_periodic_axes(&self, particles: &ParticleSet<S>) -> Result<()> {
        let Some(b) = particles.periodic() else {
            return Ok(());
        };
        for d in (0..S::D).filter(|&d| b.is_periodic(d)) {
            if let Some(i) =
                (0..particles.len()).find(|&i| self.surface[i] && self.normal[i][d].abs() > 0.5)
            {
                let at = point(&particles.wrapped(i));
                return Err(Error::InvalidArgument(format!(
                    "the set is periodic along {}, but a wall closes that axis: wall particle \
                     {i} at {at} faces along it (make the axis non-periodic or remove \
                     the wall)",
                    ["x", "y", "z"][d]
                )));
            }
        }
        Ok(())
    }

    /// Every surface-layer wall particle must have wall behind it, along its normal, to a depth
    /// of at least 2 h_large - d/2: the support of the first fluid particle out from it.
    fn check_thickness(
        &self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        pairs: &GridPairs<'_, S>,
    ) -> Result<()> {
        let d = particles.spacing();
        let needed_for = |i: usize| 2.0 * smoothing.h_large() - 0.5 * d[i];
        let depths: Vec<(usize, f64)> = (0..particles.len())
            .into_par_iter()
            .filter(|&i| self.surface[i])
            .map(|i| {
                let nrm = self.normal[i];
                // Depth of the wall below the surface point r_i + d_i/2 n, along -n, through
                // the wall particles within LINE_REACH spacings of that line (half a spacing in
                // 2-D; half a cube's diagonal in 3-D, where a line tilted across the lattice, as
                // at a corner's or an edge's diagonal normal, passes few centres nearer).
                let reach = LINE_REACH[S::D - 2];
                let mut depth = d[i];
                pairs.visit(i, |nb| {
                    if particles.is_fluid(nb.j) {
                        return;
                    }
                    let along = -S::dot(&nb.dx, &nrm);
                    let across = S::off_axis(&nb.dx, &nrm);
                    if along > 0.0 && across < reach * d[i].max(d[nb.j]) {
                        depth = depth.max(0.5 * d[i] + along + 0.5 * d[nb.j]);
                    }
                });
                (i, depth)
            })
            .collect();
        if let Some(&(i, depth)) = depths
            .iter()
            .find(|&&(i, depth)| depth < needed_for(i) * (1.0 - 1e-9))
        {
            let at = point(&particles.wrapped(i));
            let layers = (needed_for(i) / d[i]).ceil();
            return Err(Error::InvalidArgument(format!(
                "the wall at {at} (wall particle {i}) is {depth:.4} deep where the widest \
                 kernel support needs {:.4} (2 h_large - d/2 with h_large = {:.4}): use at least \
                 {layers} layers of spacing {}",
                needed_for(i),
                smoothing.h_large(),
                d[i]
            )));
        }
        Ok(())
    }

    /// The place where the wall surface lies next to a surface-layer wall particle: half its
    /// spacing out along its normal.
    #[inline]
    pub fn surface_point(&self, particles: &ParticleSet<S>, i: usize) -> S::Vector {
        let (n, h) = (self.normal[i], 0.5 * particles.spacing()[i]);
        S::vector(|a| particles.coord(a)[i] + h * n[a])
    }
}

/// How far from the normal's line (in spacings) a wall particle counts towards the wall's depth
/// there, per dimension (2-D, 3-D): half a spacing in 2-D; in 3-D half a cell's diagonal,
/// since a line off the lattice's axes and diagonals passes few centres within half a spacing:
/// the floor's particles next to a tank's vertical edge have the normal (0.26, 0.26, 0.93), and
/// within 0.5 d of it the wall below them measures 0.0772 m at d = 0.04 m (4 layers), short of
/// the 0.0840 m the check needs; within 0.866 d, 0.135 m.
const LINE_REACH: [f64; 2] = [0.5, 0.866_025_403_784_438_6];

/// Whether the point one spacing out along a wall particle's normal counts as inside the wall
/// when it lies in the cell (the cube of side d_i, along the axes) of a wall particle of the
/// same or a finer spacing, rather than within half a spacing of it, per dimension (2-D, 3-D).
/// Inside a lattice that point is at most 0.52 spacings from a lattice site in 2-D (the
/// direction (1, sqrt 3) / 2) but 0.77 in 3-D (the direction (1, 1, sqrt 2) / 2), while the
/// concave edge's surface particle puts it 0.77 spacings from its nearest wall particle too:
/// no radius separates the two in 3-D, a cell does (the cells of a lattice fill the wall; a
/// flat surface of any orientation leaves the point at least d / sqrt 3 from every wall
/// particle along some axis). With the half-spacing radius, the SPHERIC tank's floor
/// particles of the middle layer beside the box, whose concentration gradient the box's
/// lattice tilts, were taken for surface particles facing down into the floor, and a run's
/// checkpoint was then refused as an open corner. 2-D keeps the radius.
const CELL_COVER: [bool; 2] = [false, true];

/// Half the diagonal of a particle's cell in units of its spacing: 1/sqrt 2 in 2-D, sqrt 3 / 2
/// in 3-D (indexed by D - 2).
const HALF_DIAGONAL: [f64; 2] = [std::f64::consts::FRAC_1_SQRT_2, 0.866_025_403_784_438_6];

/// A point as "(x, y[, z])" for messages.
fn point(p: &impl AsRef<[f64]>) -> String {
    let parts: Vec<String> = p.as_ref().iter().map(|c| c.to_string()).collect();
    format!("({})", parts.join(", "))
}

/// The pairs of the viscous fit: fluid neighbours as they are, surface-layer wall neighbours
/// moved to their surface points (where the wall's velocity is the no-slip value), other wall
/// particles left out.
pub struct ViscousPairs<'a, V, S: Space = D2> {
    /// The pairs of the viscous rule at the current positions.
    pub pairs: &'a V,
    /// The particles.
    pub particles: &'a ParticleSet<S>,
    /// The wall geometry.
    pub walls: &'a WallGeometry<S>,
}

impl<S: Space, V: PairVisitor<S>> PairVisitor<S> for ViscousPairs<'_, V, S> {
    #[inline]
    fn visit<G: FnMut(Neighbour<S>)>(&self, i: usize, mut f: G) {
        let p = self.particles;
        self.pairs.visit(i, |nb| {
            if p.is_fluid(nb.j) {
                f(nb);
            } else if self.walls.on_surface(nb.j) {
                let n = self.walls.normal(nb.j);
                let half = 0.5 * p.spacing()[nb.j];
                let dx = S::vector(|a| nb.dx[a] + half * n[a]);
                f(Neighbour {
                    j: nb.j,
                    dx,
                    r: S::length(&dx),
                });
            }
        });
    }
}

/// Extends the fluid's velocity into the walls for the operators that differentiate it (the PPE
/// source, the velocity filter, the shifting correction): each wall particle keeps the normal
/// component of its own entry (the wall's motion, which the fluid must not cross) and takes the
/// tangential component of the fluid's velocity, averaged with the extrapolation weights of
/// `rows`. A no-slip value there would put the tangential jump of a thin boundary layer into
/// every derivative near the wall; the viscous term sees no-slip through [`ViscousPairs`].
/// Wall particles with no fluid in reach keep their entries. `u` holds one column per axis.
pub fn extend_slip<S: Space>(rows: &WallRows, walls: &WallGeometry<S>, u: &mut [Vec<f64>]) {
    for i in 0..u[0].len() {
        let (cols, weights) = rows.row(i);
        if cols.is_empty() {
            continue;
        }
        let n = walls.facing(i);
        let mut fluid_u = S::Vector::default();
        for (&j, a) in cols.iter().zip(weights) {
            for d in 0..S::D {
                fluid_u[d] += a * u[d][j as usize];
            }
        }
        let own_u = S::vector(|d| u[d][i]);
        let own = S::dot(&own_u, &n);
        let fluid = S::dot(&fluid_u, &n);
        for d in 0..S::D {
            u[d][i] = fluid_u[d] + (own - fluid) * n[d];
        }
    }
}

/// How deep inside a wall surface, in units of the larger of the two spacings, a fluid
/// particle still counts as facing it: one step moves a particle about one spacing at most (the
/// CFL guard's default, with a shift of at most 0.1 h). Derived from those bounds, not
/// measured (docs/method.md, "Fixed constants").
const FACING_DEPTH: f64 = 1.25;

/// Capacity of the list of faced wall surfaces: the largest [`Space::MAX_FACED`] (two or three
/// faces in a 2-D corner, each possibly from two wall particles whose strips meet at the
/// particle: 8; three faces in a 3-D corner, where the diagonal normals of the corner's wall
/// particles converge: 22 measured, room for twice that: 48); more are ignored.
const MAX_FACED: usize = 48;

/// A wall surface that a fluid particle faces.
#[derive(Debug, Clone, Copy, Default)]
struct Faced<S: Space> {
    /// The surface-layer wall particle.
    w: usize,
    /// Its outward normal.
    n: S::Vector,
    /// The particle's distance along n to the surface, half a wall spacing out from w
    /// (negative inside the wall).
    distance: f64,
}

/// Whether a fluid particle of spacing `d_i` at `offset` = r_i - r_w from surface-layer wall
/// particle w faces w's surface: within w's half-spacing strip along the wall, and in front of
/// the surface or less than [`FACING_DEPTH`] spacings behind it. The surface lies half a wall
/// spacing out from w along its normal (at a corner, where the kernel-smoothed normal is
/// diagonal, that point lies inside both walls' cells). The offset is taken by minimum image in a periodic set
/// (the solver keeps unwrapped positions: a channel's fluid drifts many periods away from its
/// walls' coordinates).
#[inline]
fn facing_surface<S: Space>(
    walls: &WallGeometry<S>,
    particles: &ParticleSet<S>,
    w: usize,
    d_i: f64,
    offset: S::Vector,
) -> Option<Faced<S>> {
    if !walls.on_surface(w) {
        return None;
    }
    let offset = match particles.periodic() {
        Some(b) => S::vector(|a| b.minimum_image(offset[a], a)),
        None => offset,
    };
    let d = particles.spacing();
    let n = walls.normal(w);
    if S::off_axis(&offset, &n) > S::FOOTPRINT * d[w] {
        return None;
    }
    let distance = S::dot(&offset, &n) - 0.5 * d[w];
    (distance > -FACING_DEPTH * d_i.max(d[w])).then_some(Faced { w, n, distance })
}

/// Whether `face` is the far face of a thin wall that the particle is inside: it is behind
/// `face` (negative distance) and another of `faced` opposes it with a larger distance. Two
/// opposite faces the particle is in front of (a narrow slot between two walls) both count.
fn is_far_face<S: Space>(face: &Faced<S>, faced: &[Faced<S>]) -> bool {
    face.distance < 0.0
        && faced
            .iter()
            .any(|f| S::dot(&f.n, &face.n) < -0.5 && f.distance > face.distance)
}

/// The wall surfaces fluid particle i faces among its neighbours in `pairs`, with `offset(w)`
/// = r_i - r_w, into `out`; returns how many. The far face of a thin wall that i is inside
/// ([`is_far_face`]) is left out: it would pull i through the wall.
fn faced_surfaces<S: Space>(
    walls: &WallGeometry<S>,
    particles: &ParticleSet<S>,
    pairs: &impl PairVisitor<S>,
    i: usize,
    offset: impl Fn(usize) -> S::Vector,
    out: &mut [Faced<S>; MAX_FACED],
) -> usize {
    let d_i = particles.spacing()[i];
    let mut count = 0;
    pairs.visit(i, |nb| {
        if count < S::MAX_FACED {
            if let Some(f) = facing_surface(walls, particles, nb.j, d_i, offset(nb.j)) {
                out[count] = f;
                count += 1;
            }
        }
    });
    let mut keep = [true; MAX_FACED];
    for a in 0..count {
        keep[a] = !is_far_face(&out[a], &out[..count]);
    }
    let mut kept = 0;
    for a in 0..count {
        if keep[a] {
            out[kept] = out[a];
            kept += 1;
        }
    }
    kept
}

/// No penetration, kinematically: over the step from the start positions `[x0, y0]` (r^n) to
/// r^n + dt u^{n+1}, a fluid particle may not come closer to a wall surface than `gap` times its
/// spacing. For each surface-layer wall particle w among its neighbours in `pairs` that it faces
/// at the start (within w's half-spacing strip along the wall, in front of the surface or at
/// most 1.25 spacings behind it, and of two opposite faces of a thin wall only the nearer; two
/// in a corner), with n_w
/// out of the wall and s the particle's distance to the wall surface at the start, the approach speed
/// (u - u_w) . n_w is raised to at least min(0, (gap d_i - s) / dt): a particle beyond the gap
/// keeps the part of its approach that stops at the gap, one within it loses its approach (it is
/// never pushed away: the projection does that). The projection keeps fluid particles off the
/// walls where the pressure is well resolved; this catches the thin layers near a free surface
/// and the impacts where it is not (docs/method.md, deviations). `[uw, vw]` holds the walls'
/// velocities; `pairs` may be built at other positions of the step (only the candidates count).
#[allow(clippy::too_many_arguments)]
pub fn stop_approach<S: Space>(
    particles: &ParticleSet<S>,
    start: &[Vec<f64>],
    walls: &WallGeometry<S>,
    pairs: &impl PairVisitor<S>,
    gap: f64,
    dt: f64,
    wall_velocity: &[Vec<f64>],
    u: &mut [Vec<f64>],
) {
    let d = particles.spacing();
    update_vectors::<S, (), _>(u, &mut [], |i, u, _| {
        if !particles.is_fluid(i) {
            return 0;
        }
        // Every wall surface i faces at the start (two of them in a 2-D corner, three in 3-D),
        // dry or wet.
        let mut faced = [Faced::default(); MAX_FACED];
        let offset = |w: usize| S::vector(|a| start[a][i] - start[a][w]);
        let count = faced_surfaces(walls, particles, pairs, i, offset, &mut faced);
        for f in &faced[..count] {
            let (n, w) = (f.n, f.w);
            let slowest = ((gap * d[i] - f.distance) / dt).min(0.0);
            let relative = S::vector(|a| u[a] - wall_velocity[a][w]);
            let un = S::dot(&relative, &n);
            if un < slowest {
                for a in 0..S::D {
                    u[a] += (slowest - un) * n[a];
                }
            }
        }
        0
    });
}

/// How many times [`keep_clear`] visits a particle's wall surfaces at most (a corner needs two).
const CLEARANCE_PASSES: usize = 4;

/// Keeps fluid particles clear of the walls at the end of a step, in position: a fluid particle
/// of `particles` nearer a wall surface than `gap` times its spacing, or inside the wall up to
/// 1.25 spacings deep (deeper ones are left where they are; the velocity
/// guard [`stop_approach`] bounds the approach of the correction; the velocity filter and
/// shifting can still carry a particle on), is moved out along the normal of each
/// surface-layer wall particle w it faces (as in [`stop_approach`]; two in a corner) to that
/// distance, and loses its approach speed (u - u_w) . n_w < 0. The displacements go to
/// `moved` (zero for particles left alone, one per particle) for the caller to add to the
/// positions; returns how many particles moved. `[uw, vw]` holds the walls' velocities; `pairs`
/// must be built at `particles`' positions or near them (only the candidates count).
pub fn keep_clear<S: Space>(
    particles: &ParticleSet<S>,
    walls: &WallGeometry<S>,
    pairs: &impl PairVisitor<S>,
    gap: f64,
    wall_velocity: &[Vec<f64>],
    u: &mut [Vec<f64>],
    moved: &mut Vec<S::Vector>,
) -> usize {
    let (d, x) = (particles.spacing(), particles.coords());
    moved.clear();
    moved.resize(particles.len(), S::Vector::default());
    update_vectors::<S, S::Vector, _>(u, moved, |i, u, moved| {
        let moved = moved.expect("one displacement per particle");
        if !particles.is_fluid(i) {
            return 0;
        }
        // The pushes accumulate, each from the position the previous one left; in a corner a
        // push can bring the particle into the strip of a surface already visited, so the
        // surfaces are visited again (at most CLEARANCE_PASSES times) until none pushes.
        let mut to = particles.position(i);
        let mut faced = [Faced::default(); MAX_FACED];
        for _ in 0..CLEARANCE_PASSES {
            // Each push starts from where the previous one left the particle, facing tested
            // again there. Only a particle behind a face can be inside a thin wall: for it the
            // faces of this pass's start are listed (once, when first needed), so that the
            // wall's far face is known (`faced_surfaces` leaves it out).
            let from = to;
            let mut listed: Option<usize> = None;
            let mut pushed = false;
            pairs.visit(i, |nb| {
                let w = nb.j;
                let offset = S::vector(|a| to[a] - x[a][w]);
                let Some(f) = facing_surface(walls, particles, w, d[i], offset) else {
                    return;
                };
                if f.distance < 0.0 {
                    let count = *listed.get_or_insert_with(|| {
                        let offset = |w: usize| S::vector(|a| from[a] - x[a][w]);
                        faced_surfaces(walls, particles, pairs, i, offset, &mut faced)
                    });
                    if is_far_face(&f, &faced[..count]) {
                        return;
                    }
                }
                let short = gap * d[i] - f.distance;
                if short <= 1e-12 * d[i] {
                    return;
                }
                pushed = true;
                for a in 0..S::D {
                    to[a] += short * f.n[a];
                }
                let relative = S::vector(|a| u[a] - wall_velocity[a][w]);
                let un = S::dot(&relative, &f.n);
                if un < 0.0 {
                    for a in 0..S::D {
                        u[a] -= un * f.n[a];
                    }
                }
            });
            if !pushed {
                break;
            }
        }
        *moved = S::vector(|a| to[a] - x[a][i]);
        usize::from(*moved != S::Vector::default())
    })
}

/// The wall rows of the PPE: each wall particle's pressure as a linear function of the fluid
/// pressures, p_w = sum_f alpha_wf p_f + beta_w, in blocks of consecutive particles (built in
/// parallel, one block per task; read with [`WallRows::row`]).
#[derive(Debug, Clone, Default)]
pub struct WallRows {
    /// The rows of particles k WALL_BLOCK .. (k + 1) WALL_BLOCK in block k.
    blocks: Vec<WallBlock>,
    /// Blocks in use (the buffers of more are kept from larger sets).
    used: usize,
    /// beta_w (zero for fluid particles).
    pub beta: Vec<f64>,
}

/// The rows of one block of [`WallRows`].
#[derive(Debug, Clone, Default)]
struct WallBlock {
    /// Row offsets within the block (one more than its particles; fluid particles have empty
    /// rows).
    offsets: Vec<usize>,
    /// The fluid particle of each weight.
    columns: Vec<u32>,
    /// alpha_wf.
    weights: Vec<f64>,
}

/// Particles per block of [`WallRows`].
const WALL_BLOCK: usize = 512;

impl WallRows {
    /// The Adami extrapolation of every wall particle over the fluid pairs `pairs` visits (the
    /// derivative rule at the current positions), with kernel W(r, h_wf) under `rule`:
    /// alpha_wf = W_wf / sum_f W_wf and beta_w = sum_f alpha_wf rho0 (g - a_w) . (r_w - r_f).
    /// A wall particle with no fluid in reach gets an empty row and beta 0. Each row is
    /// computed by one task from its particle's pairs alone: the rows do not depend on the
    /// thread count.
    #[allow(clippy::too_many_arguments)]
    pub fn build<S: Space>(
        &mut self,
        particles: &ParticleSet<S>,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        pairs: &impl PairVisitor<S>,
        rho0: f64,
        gravity: S::Vector,
        wall_acceleration: &[S::Vector],
    ) {
        let n = particles.len();
        self.beta.clear();
        self.beta.resize(n, 0.0);
        self.used = n.div_ceil(WALL_BLOCK);
        if self.blocks.len() < self.used {
            self.blocks.resize_with(self.used, WallBlock::default);
        }
        self.beta
            .par_chunks_mut(WALL_BLOCK)
            .zip(self.blocks[..self.used].par_iter_mut())
            .enumerate()
            .for_each(|(b, (beta, block))| {
                block.offsets.clear();
                block.offsets.push(0);
                block.columns.clear();
                block.weights.clear();
                for (k, beta) in beta.iter_mut().enumerate() {
                    let i = b * WALL_BLOCK + k;
                    if particles.kind(i) == ParticleKind::Wall {
                        let start = block.weights.len();
                        let a = wall_acceleration.get(i).copied().unwrap_or_default();
                        let g = S::vector(|d| gravity[d] - a[d]);
                        let (mut sum, mut lift) = (0.0, 0.0);
                        pairs.visit(i, |nb| {
                            if particles.is_fluid(nb.j) {
                                let wij = w::<S>(nb.r, smoothing.pair(rule, i, nb.j));
                                if wij > 0.0 {
                                    block.columns.push(nb.j as u32);
                                    block.weights.push(wij);
                                    // r_w - r_f = -x_wf.
                                    lift -= wij * S::dot(&g, &nb.dx);
                                    sum += wij;
                                }
                            }
                        });
                        if sum > 0.0 {
                            block.weights[start..].iter_mut().for_each(|v| *v /= sum);
                            *beta = rho0 * lift / sum;
                        }
                    }
                    block.offsets.push(block.weights.len());
                }
            });
    }

    /// Particle i's row: fluid columns and weights (empty for a fluid particle).
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let block = &self.blocks[..self.used][i / WALL_BLOCK];
        let k = i % WALL_BLOCK;
        let (lo, hi) = (block.offsets[k], block.offsets[k + 1]);
        (&block.columns[lo..hi], &block.weights[lo..hi])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{block, graded_tank_walls, tank_walls};
    use crate::particles::PeriodicBox;

    /// Adds a block [min, max) of particles of `kind` and spacing `d` to `p`.
    fn add_block(p: &mut ParticleSet, kind: ParticleKind, min: [f64; 2], max: [f64; 2], d: f64) {
        let (pos, sp) = block(min, max, d).unwrap();
        p.add_kind(kind, &pos, &sp).unwrap();
    }

    /// The message with which `p`'s walls are refused.
    fn validation_error(p: &ParticleSet) -> String {
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        WallGeometry::new(p, &s)
            .unwrap()
            .validate(p, &s)
            .unwrap_err()
            .to_string()
    }

    /// The cell grid of the pair-mean rule at `p`'s positions.
    fn pair_mean_grid(p: &ParticleSet, s: &Smoothing) -> CellGrid {
        let mut grid = CellGrid::new();
        grid.rebuild(p, s, SmoothingRule::PairMean).unwrap();
        grid
    }

    /// The pair-mean pairs of `grid`.
    fn pair_mean<'a>(grid: &'a CellGrid, p: &'a ParticleSet, s: &'a Smoothing) -> GridPairs<'a> {
        GridPairs {
            grid,
            particles: p,
            smoothing: s,
            rule: SmoothingRule::PairMean,
        }
    }

    /// `keep_clear` with the gap 0.25 and walls at rest: how many moved, and the displacements.
    fn clear_still(
        p: &ParticleSet,
        g: &WallGeometry,
        pairs: &impl PairVisitor,
        [u, v]: [&mut Vec<f64>; 2],
    ) -> (usize, Vec<[f64; 2]>) {
        let zero = [vec![0.0; p.len()], vec![0.0; p.len()]];
        let mut moved = Vec::new();
        let count = with_columns([u, v], |uv| {
            keep_clear(p, g, pairs, 0.25, &zero, uv, &mut moved)
        });
        (count, moved)
    }

    /// `stop_approach` from the current positions with the gap 0.25, dt = 0.01 and walls at rest.
    fn approach_still(
        p: &ParticleSet,
        g: &WallGeometry,
        pairs: &impl PairVisitor,
        [u, v]: [&mut Vec<f64>; 2],
    ) {
        let zero = [vec![0.0; p.len()], vec![0.0; p.len()]];
        with_columns([u, v], |uv| {
            stop_approach(p, p.coords(), g, pairs, 0.25, 0.01, &zero, uv)
        });
    }

    /// Runs `f` on (u, v) as one column per axis, then hands the columns back.
    fn with_columns<R>([u, v]: [&mut Vec<f64>; 2], f: impl FnOnce(&mut [Vec<f64>]) -> R) -> R {
        let mut uv = [std::mem::take(u), std::mem::take(v)];
        let r = f(&mut uv);
        [*u, *v] = uv;
        r
    }

    /// The fluid particle at (x, y).
    fn fluid_at(p: &ParticleSet, x: f64, y: f64) -> usize {
        (0..p.len())
            .find(|&i| p.is_fluid(i) && (p.x()[i] - x).abs() < 1e-9 && (p.y()[i] - y).abs() < 1e-9)
            .unwrap()
    }

    /// The walls of an open tank around a 1 x 0.5 block of fluid (spacing 0.05, 3 layers).
    fn tank(layers: usize) -> ParticleSet {
        let d = 0.05;
        let mut p = ParticleSet::new();
        let (pos, sp) = block([0.0, 0.0], [1.0, 0.5], d).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = tank_walls([0.0, 0.0], [1.0, 0.6], d, layers).unwrap();
        p.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        p
    }

    #[test]
    fn surface_layer_and_normals_of_a_tank() {
        let p = tank(3);
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        g.validate(&p, &s).unwrap();
        let d = 0.05;
        for i in 0..p.len() {
            let (x, y) = (p.x()[i], p.y()[i]);
            if p.is_fluid(i) {
                assert!(!g.on_surface(i));
                continue;
            }
            let inner_bottom = y > -d && x > 0.0 && x < 1.0;
            let inner_left = x > -d && x < 0.0 && y > 0.0 && y < 0.6 - d;
            let inner_right = x < 1.0 + d && x > 1.0 && y > 0.0 && y < 0.6 - d;
            let corner = (x > -d && x < 0.0 || x > 1.0 && x < 1.0 + d) && y > -d && y < 0.0;
            let n = g.normal(i);
            // Away from the inner corners and the walls' top ends the normals are exact (measured
            // to the last bit; bound 1e-12); within two spacings of a corner or an end the wall's
            // shape tilts them (by up to 16 degrees here: 1 - n . n_face measured 0.0385, bound
            // 0.05).
            let near_corner =
                (x < 2.0 * d || x > 1.0 - 2.0 * d) && y < 2.0 * d || y > 0.6 - 2.0 * d;
            let tolerance = if near_corner { 0.05 } else { 1e-12 };
            if inner_bottom {
                assert!(g.on_surface(i), "bottom ({x}, {y})");
                assert!(n[1] > 1.0 - tolerance, "bottom normal {n:?} at ({x}, {y})");
            } else if inner_left {
                assert!(g.on_surface(i), "left ({x}, {y})");
                assert!(n[0] > 1.0 - tolerance, "left normal {n:?} at ({x}, {y})");
            } else if inner_right {
                assert!(g.on_surface(i), "right ({x}, {y})");
                assert!(n[0] < -1.0 + tolerance, "right normal {n:?} at ({x}, {y})");
            } else if !corner && x > -2.0 * d && x < 1.0 + 2.0 * d && y > -2.0 * d && y < 0.6 - d {
                // The second layer is not on a surface (the outer faces and the walls' top ends
                // are, but no fluid reaches the outer faces).
                assert!(!g.on_surface(i), "inner layer ({x}, {y}) flagged");
            }
        }
    }

    /// A wall whose layers change spacing through its depth (two layers of the fluid's fine
    /// spacing d, then coarse layers of 2d behind them, as for fluid of both spacings): only
    /// the inner face of the fine skin is a surface, and the wall is deep enough. Where the
    /// layers meet, the wall's concentration gradient does not vanish (without the coarse cells
    /// the fine particles of the skin's outer corner get a diagonal normal and are refused as a
    /// 1.5 d deep surface).
    #[test]
    fn a_wall_of_two_spacings_has_its_surface_on_the_fluid_side_only() {
        let (d, dc) = (0.05, 0.1);
        let mut p = ParticleSet::new();
        add_block(&mut p, ParticleKind::Fluid, [0.0, 0.0], [1.0, 0.4], d);
        add_block(&mut p, ParticleKind::Fluid, [0.0, 0.4], [1.0, 0.6], dc);
        // Two fine layers (0.1), then coarse ones to 0.3.
        let (pos, sp) = graded_tank_walls([0.0, 0.0], [1.0, 0.8], [d, dc], 2, 0.25).unwrap();
        p.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        // 2 h_large - d/2 = 0.235 from the fine skin's face; the wall is 0.3 deep.
        g.validate(&p, &s).unwrap();
        for i in (0..p.len()).filter(|&i| !p.is_fluid(i)) {
            let (x, y) = (p.x()[i], p.y()[i]);
            // The skin's layer on the inner faces; the inner corners' particles, the walls' top
            // ends and the outer faces (surfaces too, facing no fluid) are left out.
            if !(-0.2..=1.2).contains(&x) || y < -0.2 {
                continue;
            }
            let inner_bottom = y > -d && x > 0.0 && x < 1.0;
            let inner_side = (x > -d && x < 0.0 || x > 1.0 && x < 1.0 + d) && y > 0.0;
            let corner = (x > -d && x < 0.0 || x > 1.0 && x < 1.0 + d) && y > -d && y < 0.0;
            if !(corner || y > 0.8 - dc) {
                let face = inner_bottom || inner_side;
                assert_eq!(g.on_surface(i), face, "wall particle at ({x}, {y})");
            }
        }
    }

    /// A floor of two spacings side by side, tops level (fine under the left half of the
    /// fluid, twice as coarse under the right): both top rows are the surface, and nothing
    /// below them or at the joint is.
    #[test]
    fn a_floor_of_two_spacings_side_by_side_has_its_top_rows_for_surface() {
        let (d, dc) = (0.05, 0.1);
        let mut p = ParticleSet::new();
        add_block(&mut p, ParticleKind::Fluid, [0.0, 0.0], [1.0, 0.4], d);
        add_block(&mut p, ParticleKind::Fluid, [1.0, 0.0], [2.0, 0.4], dc);
        add_block(&mut p, ParticleKind::Wall, [-0.4, -0.4], [1.0, 0.0], d);
        add_block(&mut p, ParticleKind::Wall, [1.0, -0.4], [2.4, 0.0], dc);
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        for i in (0..p.len()).filter(|&i| !p.is_fluid(i)) {
            let (x, y) = (p.x()[i], p.y()[i]);
            // The floor's ends and its underside are surfaces too (facing no fluid).
            if !(-0.2..=2.2).contains(&x) || y < -0.2 {
                continue;
            }
            let top = y > -p.spacing()[i];
            assert_eq!(g.on_surface(i), top, "wall particle at ({x}, {y})");
            if top && (0.2..=1.8).contains(&x) {
                let n = g.normal(i);
                // Measured 0.9979 at the joint at least; bound 0.995.
                assert!(n[1] > 0.995, "normal {n:?} at ({x}, {y})");
            }
        }
    }

    /// The SPHERIC tank at d = 0.04 (a box on the floor, its lattice offset from the floor's
    /// by 0.0045 m along x and 0.02 m along y): the floor's middle layer has no surface
    /// particle, its top layer (beyond the box) is all surface, facing up; so is the box's
    /// top. With the half-spacing radius of 2-D, 4 middle-layer particles at the box's corners
    /// (x = 0.66 and 0.86, |y| = 0.20 and 0.24) were taken for surface, facing into the floor.
    #[test]
    fn a_box_on_a_floor_of_another_lattice_leaves_the_floor_inside_solid() {
        use crate::cases::{spheric_dam, Layout};
        let case = spheric_dam::case_with_wall_top(0.04, Layout::Uniform, 0.6).unwrap();
        let p = &case.particles;
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let g = WallGeometry::new(p, &s).unwrap();
        let (bmin, bmax) = case.obstacle;
        let (mut middle, mut top, mut box_top) = (0, 0, 0);
        let mut wrong = Vec::new();
        for i in (0..p.len()).filter(|&i| !p.is_fluid(i)) {
            let r = p.position(i);
            // Away from the tank's side walls and ends.
            if !(0.2..=3.0).contains(&r[0]) || r[1].abs() > 0.3 {
                continue;
            }
            if (r[2] + 0.06).abs() < 1e-9 {
                middle += 1;
                if g.on_surface(i) {
                    wrong.push(r);
                }
            }
            let under_box = (0..2).all(|a| r[a] > bmin[a] - 0.02 && r[a] < bmax[a] + 0.02);
            if (r[2] + 0.02).abs() < 1e-9 && !under_box {
                top += 1;
                assert!(g.on_surface(i), "top floor layer at {r:?}");
                assert!(g.normal(i)[2] > 0.9, "normal {:?} at {r:?}", g.normal(i));
            }
            if (r[2] - (bmax[2] - 0.02)).abs() < 1e-9 && r[0] > bmin[0] && r[0] < bmax[0] {
                box_top += 1;
                assert!(g.on_surface(i), "box top at {r:?}");
            }
        }
        assert!(
            wrong.is_empty(),
            "{} middle-layer surface particles: {wrong:?}",
            wrong.len()
        );
        assert_eq!((middle, top, box_top), (1050, 995, 40));
    }

    /// The 3-D depth check counts wall particles within 0.866 d of the normal's line
    /// (`LINE_REACH`), the neighbouring columns' ones lie d from it: a 3-D tank (three layers,
    /// 2.1 d needed) passes, and the same tank with the bottom particle of one floor column
    /// under the water removed (two layers there, 2 d deep) is refused at that column.
    #[test]
    fn a_3d_floor_with_one_column_thinned_is_refused_there() {
        use crate::layout::{block_in, tank_walls_in};
        use crate::space::D3;
        let d = 0.1;
        let build = |thin: bool| {
            let mut p = ParticleSet::<D3>::empty();
            let (q, sp) = block_in::<D3>([0.0; 3], [1.0, 1.0, 0.5], d).unwrap();
            p.add(&q, &sp).unwrap();
            let (q, _) = tank_walls_in::<D3>([0.0; 3], [1.0, 1.0, 0.8], d, 3).unwrap();
            let kept: Vec<f64> = q
                .chunks(3)
                .filter(|r| {
                    let hole = (r[0] - 0.55).abs() < 1e-9
                        && (r[1] - 0.45).abs() < 1e-9
                        && (r[2] + 0.25).abs() < 1e-9;
                    !(thin && hole)
                })
                .flatten()
                .copied()
                .collect();
            let n = kept.len() / 3;
            p.add_kind(ParticleKind::Wall, &kept, &vec![d; n]).unwrap();
            let s = Smoothing::new(p.spacing(), 1.3).unwrap();
            WallGeometry::new(&p, &s).unwrap().validate(&p, &s)
        };
        build(false).unwrap();
        let err = build(true).unwrap_err().to_string();
        assert!(err.contains("deep"), "{err}");
        // The place named: the thinned column (its top or middle particle).
        let at: Vec<f64> = err
            .split("the wall at (")
            .nth(1)
            .and_then(|rest| rest.split(')').next())
            .map(|xyz| xyz.split(", ").filter_map(|c| c.parse().ok()).collect())
            .unwrap_or_default();
        assert!(
            at.len() == 3 && (at[0] - 0.55).abs() < 1e-9 && (at[1] - 0.45).abs() < 1e-9,
            "{err}"
        );
    }

    #[test]
    fn bad_wall_sets_are_refused_with_the_place() {
        let d = 0.05;
        // Walls only.
        let mut walls = ParticleSet::new();
        let (pos, sp) = tank_walls([0.0, 0.0], [1.0, 0.6], d, 3).unwrap();
        walls.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        let s = Smoothing::new(walls.spacing(), 1.3).unwrap();
        let err = WallGeometry::new(&walls, &s)
            .unwrap()
            .validate(&walls, &s)
            .unwrap_err();
        assert!(err.to_string().contains("no fluid"), "{err}");
        // Two layers are too thin for 2 h - d/2 = 2.1 d.
        let p = tank(2);
        let err = validation_error(&p);
        assert!(
            err.contains("deep") && err.contains("at least 3 layers"),
            "{err}"
        );
        // A fluid particle inside the bottom wall.
        let mut p = tank(3);
        p.add(&[0.525, -0.03], &[d]).unwrap();
        let err = validation_error(&p);
        assert!(err.contains("closer than half"), "{err}");
        // Periodic along x, which the side walls close.
        let mut p = tank(3);
        p.set_periodic(Some(
            PeriodicBox::with_axes([true, false], [-0.15, 0.0], [1.15, 1.0]).unwrap(),
        ));
        let err = validation_error(&p);
        assert!(err.contains("periodic along x"), "{err}");
    }

    /// The Adami extrapolation is exact for a hydrostatic pressure: p = rho g (H - y) at the
    /// fluid gives the same law at every wall particle that has fluid in reach.
    #[test]
    fn wall_pressure_extrapolation_is_exact_for_hydrostatic_pressure() {
        let p = tank(3);
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let grid = pair_mean_grid(&p, &s);
        let pairs = pair_mean(&grid, &p, &s);
        let (rho, g, h) = (1000.0, 9.81, 0.5);
        let mut rows = WallRows::default();
        rows.build(&p, &s, SmoothingRule::PairMean, &pairs, rho, [0.0, -g], &[]);
        let exact = |y: f64| rho * g * (h - y);
        let mut checked = 0;
        for i in 0..p.len() {
            let (cols, weights) = rows.row(i);
            if p.is_fluid(i) || cols.is_empty() {
                continue;
            }
            let pw: f64 = cols
                .iter()
                .zip(weights)
                .map(|(&f, a)| a * exact(p.y()[f as usize]))
                .sum::<f64>()
                + rows.beta[i];
            assert!(
                (pw - exact(p.y()[i])).abs() < 1e-9 * rho * g,
                "wall {i}: {pw} vs {}",
                exact(p.y()[i])
            );
            checked += 1;
        }
        assert!(checked > 80, "{checked} wall rows checked");
    }

    /// The rows of a tank of several blocks of particles (3,200 fluid and 546 wall particles:
    /// the walls in the last two blocks, the first of them holding fluid too) read back through
    /// `row` as the formula gives them particle by particle (bit for bit: alpha_wf =
    /// W_wf / sum W_wf over the fluid pairs, beta_w = rho0 sum alpha_wf g . (r_w - r_f)), the
    /// same with one and with two threads, and exact for a hydrostatic pressure (measured
    /// 1.9e-16 of rho g at most; bound 1e-15). Rebuilt on a set of one block, the same rows
    /// give that set's rows and none past its end.
    #[test]
    fn wall_rows_across_blocks_are_the_formula_on_any_thread_count() {
        let d = 0.0125;
        let mut p = ParticleSet::new();
        let (pos, sp) = block([0.0, 0.0], [1.0, 0.5], d).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = tank_walls([0.0, 0.0], [1.0, 0.6], d, 3).unwrap();
        p.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        let walls = (0..p.len()).filter(|&i| !p.is_fluid(i)).count();
        assert_eq!((p.len() - walls, walls), (3200, 546));
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let grid = pair_mean_grid(&p, &s);
        let pairs = pair_mean(&grid, &p, &s);
        let (rho, g, h) = (1000.0, 9.81, 0.5);
        let build = |threads: usize| {
            let pool = crate::parallel::thread_pool(threads).unwrap();
            let mut rows = WallRows::default();
            pool.install(|| {
                rows.build(&p, &s, SmoothingRule::PairMean, &pairs, rho, [0.0, -g], &[])
            });
            rows
        };
        let (one, two) = (build(1), build(2));
        let exact = |y: f64| rho * g * (h - y);
        let mut worst: f64 = 0.0;
        for i in 0..p.len() {
            let (cols, weights) = one.row(i);
            assert_eq!((cols, weights), two.row(i), "row {i}");
            assert_eq!(one.beta[i].to_bits(), two.beta[i].to_bits(), "beta {i}");
            let (mut want, mut sum, mut lift) = (Vec::new(), 0.0, 0.0);
            if !p.is_fluid(i) {
                pairs.visit(i, |nb| {
                    let wij = w::<D2>(nb.r, s.pair(SmoothingRule::PairMean, i, nb.j));
                    if p.is_fluid(nb.j) && wij > 0.0 {
                        want.push((nb.j as u32, wij));
                        lift -= wij * D2::dot(&[0.0, -g], &nb.dx);
                        sum += wij;
                    }
                });
            }
            let want: Vec<(u32, f64)> = want.iter().map(|&(j, v)| (j, v / sum)).collect();
            let got: Vec<(u32, f64)> = cols.iter().copied().zip(weights.iter().copied()).collect();
            assert_eq!(got, want, "row {i}");
            let beta = if sum > 0.0 { rho * lift / sum } else { 0.0 };
            assert_eq!(one.beta[i].to_bits(), beta.to_bits(), "beta {i}");
            if !cols.is_empty() {
                let pw: f64 = cols
                    .iter()
                    .zip(weights)
                    .map(|(&f, a)| a * exact(p.y()[f as usize]))
                    .sum::<f64>()
                    + one.beta[i];
                worst = worst.max((pw - exact(p.y()[i])).abs() / (rho * g));
            }
        }
        assert!(
            worst < 1e-15,
            "hydrostatic extrapolation off by {worst:e} of rho g"
        );
        // The smaller set's rows from the buffers of the larger one.
        let small = tank(3);
        assert!(small.len() <= WALL_BLOCK);
        let s_small = Smoothing::new(small.spacing(), 1.3).unwrap();
        let grid = pair_mean_grid(&small, &s_small);
        let pairs = pair_mean(&grid, &small, &s_small);
        let mut fresh = WallRows::default();
        let mut reused = one;
        for rows in [&mut fresh, &mut reused] {
            rows.build(
                &small,
                &s_small,
                SmoothingRule::PairMean,
                &pairs,
                rho,
                [0.0, -g],
                &[],
            );
        }
        for i in 0..small.len() {
            assert_eq!(fresh.row(i), reused.row(i), "row {i}");
        }
        assert_eq!(fresh.beta, reused.beta);
        let n = small.len();
        assert!(
            std::panic::catch_unwind(|| reused.row(n)).is_err(),
            "a row past the set"
        );
    }

    /// Over a step, fluid heading for the floor stops at the gap: one beyond it keeps the
    /// approach that ends there, one within it loses its approach, one moving away or along the
    /// wall keeps its velocity, and in a corner both walls keep it out.
    #[test]
    fn no_approach_stops_a_step_at_the_gap() {
        let p = tank(3);
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        let grid = pair_mean_grid(&p, &s);
        let pairs = pair_mean(&grid, &p, &s);
        let (d, gap, dt) = (0.05, 0.25, 0.01);
        // The bottom row sits half a spacing above the floor's surface (y = 0).
        let (mid, corner, second) = (
            fluid_at(&p, 0.525, 0.025),
            fluid_at(&p, 0.025, 0.025),
            fluid_at(&p, 0.525, 0.075),
        );
        let zero = vec![0.0; p.len()];
        let mut u = vec![0.0; p.len()];
        let mut v = vec![0.0; p.len()];
        // 2 spacings per step towards the floor, 0.3 along it.
        v[mid] = -2.0 * d / dt;
        u[mid] = 0.3;
        // Into the corner, 0.6 spacings per step along each axis.
        u[corner] = -3.0;
        v[corner] = -3.0;
        // Away from the floor.
        v[second] = 0.7;
        let (u0, v0) = (u.clone(), v.clone());
        let mut x0 = p.x().to_vec();
        let mut y0 = p.y().to_vec();
        let guard = |x0: &[f64], y0: &[f64], u: &mut Vec<f64>, v: &mut Vec<f64>| {
            let zero = [zero.clone(), zero.clone()];
            let start = [x0.to_vec(), y0.to_vec()];
            with_columns([u, v], |uv| {
                stop_approach(&p, &start, &g, &pairs, gap, dt, &zero, uv)
            });
        };
        guard(&x0, &y0, &mut u, &mut v);
        // Beyond the gap at the start (0.5 d): the step ends at the gap.
        assert!(
            (p.y()[mid] + dt * v[mid] - gap * d).abs() < 1e-12,
            "{}",
            v[mid]
        );
        assert!((u[mid] - 0.3).abs() < 1e-12);
        // In the corner the wall normals turn (the surface layer's normals are smoothed over
        // the kernel): the step ends at least the gap away from both walls.
        let end = [
            p.x()[corner] + dt * u[corner],
            p.y()[corner] + dt * v[corner],
        ];
        assert!(
            end[0] >= gap * d - 1e-12 && end[1] >= gap * d - 1e-12,
            "{end:?}"
        );
        assert!(u[corner] > -3.0 && v[corner] > -3.0);
        assert_eq!(v[second], 0.7);
        for i in (0..p.len()).filter(|&i| ![mid, corner].contains(&i)) {
            assert_eq!((u[i], v[i]), (u0[i], v0[i]), "particle {i}");
        }
        // Within the gap (0.1 d above the floor): the approach goes, nothing pushes it away.
        y0[mid] = 0.1 * d;
        x0[mid] = 0.52;
        let (mut u, mut v) = (u0.clone(), v0.clone());
        guard(&x0, &y0, &mut u, &mut v);
        assert!(
            (u[mid] - 0.3).abs() < 1e-12 && v[mid].abs() < 1e-12,
            "{} {}",
            u[mid],
            v[mid]
        );
    }

    /// At the end of a step, fluid found within the gap or inside a wall goes back to the gap
    /// and loses its approach; one beyond the gap, or moving away, is left alone.
    #[test]
    fn clearance_puts_fluid_back_at_the_gap() {
        let mut p = tank(3);
        let (d, gap) = (0.05, 0.25);
        let (inside, near, corner, clear) = (
            fluid_at(&p, 0.525, 0.025),
            fluid_at(&p, 0.325, 0.025),
            fluid_at(&p, 0.025, 0.025),
            fluid_at(&p, 0.725, 0.025),
        );
        {
            // The floor's surface is y = 0: one particle 0.3 d into the floor, one 0.1 d above
            // it, one beyond both walls of the corner; the fourth stays half a spacing up.
            let (x, y) = p.positions_mut();
            y[inside] = -0.3 * d;
            y[near] = 0.1 * d;
            (x[corner], y[corner]) = (-0.2 * d, -0.2 * d);
        }
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        let grid = pair_mean_grid(&p, &s);
        let pairs = pair_mean(&grid, &p, &s);
        let zero = vec![0.0; p.len()];
        let mut u = vec![0.2; p.len()];
        let mut v = vec![-1.0; p.len()];
        v[near] = 0.5;
        let mut moved = Vec::new();
        let zero = [zero.clone(), zero];
        let count = with_columns([&mut u, &mut v], |uv| {
            keep_clear(&p, &g, &pairs, gap, &zero, uv, &mut moved)
        });
        assert_eq!(count, 3);
        let end = |i: usize| [p.x()[i] + moved[i][0], p.y()[i] + moved[i][1]];
        // Mid-floor the normal is vertical: straight up to the gap, the approach gone.
        assert!(moved[inside][0].abs() < 1e-12, "{:?}", moved[inside]);
        assert!(
            (end(inside)[1] - gap * d).abs() < 1e-12,
            "{:?}",
            end(inside)
        );
        assert!((u[inside] - 0.2).abs() < 1e-12 && v[inside].abs() < 1e-12);
        // Within the gap and leaving the wall: moved to the gap, its velocity kept.
        assert!((end(near)[1] - gap * d).abs() < 1e-12, "{:?}", end(near));
        assert_eq!((u[near], v[near]), (0.2, 0.5));
        // In the corner the normals turn (kernel-smoothed): the corner particle's is diagonal
        // and its surface point lies inside both walls' cells, so the particle ends the gap
        // from that point along the diagonal: out of both walls, but only 0.03 spacings from
        // each (docs/method.md, deviation 9).
        let c = end(corner);
        let expected = (0.5 * d + gap * d) / 2f64.sqrt() - 0.5 * d;
        // Measured 4.2e-16 d off (round-off); bound 1e-12 d.
        assert!(
            (c[0] - expected).abs() < 1e-12 * d && (c[1] - expected).abs() < 1e-12 * d,
            "{c:?} {expected}"
        );
        assert!(expected > 0.0);
        assert!(
            u[corner] >= 0.0 && v[corner] > -1.0,
            "{} {}",
            u[corner],
            v[corner]
        );
        // Half a spacing up: untouched.
        assert_eq!(moved[clear], [0.0; 2]);
        assert_eq!((u[clear], v[clear]), (0.2, -1.0));
    }

    /// With a support that reaches through the wall (h = 2 d: 4 spacings, the tank's floor is 3
    /// layers deep), the floor's outer face is among the neighbours of the bottom row; neither
    /// guard takes it for a surface the fluid faces (it would pull the row through the floor).
    #[test]
    fn the_far_face_of_a_wall_is_not_faced() {
        let p = tank(3);
        let s = Smoothing::new(p.spacing(), 2.0).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        let grid = pair_mean_grid(&p, &s);
        let pairs = pair_mean(&grid, &p, &s);
        let outer_face_in_reach = (0..p.len()).any(|i| {
            p.is_fluid(i) && {
                let mut found = false;
                pairs.visit(i, |nb| {
                    found |= g.on_surface(nb.j) && g.normal(nb.j)[1] < -0.9
                });
                found
            }
        });
        assert!(
            outer_face_in_reach,
            "the support does not reach the outer face"
        );
        let mut u = vec![0.0; p.len()];
        let mut v = vec![1.0; p.len()];
        let (count, _) = clear_still(&p, &g, &pairs, [&mut u, &mut v]);
        assert_eq!(count, 0);
        approach_still(&p, &g, &pairs, [&mut u, &mut v]);
        for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
            assert_eq!((u[i], v[i]), (0.0, 1.0), "particle {i}");
        }
    }

    /// In a channel periodic in x, a fluid particle that has drifted a whole period away from
    /// the walls' coordinates (the solver keeps unwrapped positions) still faces its wall: the
    /// clearance takes the offset by minimum image.
    #[test]
    fn clearance_faces_walls_across_periods() {
        let d = 0.05;
        let mut p = ParticleSet::new();
        let (pos, sp) = block([0.0, 0.0], [1.0, 0.5], d).unwrap();
        p.add(&pos, &sp).unwrap();
        for (lo, hi) in [(-3.0 * d, 0.0), (0.5, 0.5 + 3.0 * d)] {
            let (pos, sp) = block([0.0, lo], [1.0, hi], d).unwrap();
            p.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        }
        p.set_periodic(Some(
            PeriodicBox::with_axes([true, false], [0.0, -1.0], [1.0, 2.0]).unwrap(),
        ));
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        let i = fluid_at(&p, 0.525, 0.025);
        {
            let (x, y) = p.positions_mut();
            x[i] += 3.0;
            y[i] = 0.1 * d;
        }
        let grid = pair_mean_grid(&p, &s);
        let pairs = pair_mean(&grid, &p, &s);
        let (mut u, mut v) = (vec![0.0; p.len()], vec![-1.0; p.len()]);
        let (count, moved) = clear_still(&p, &g, &pairs, [&mut u, &mut v]);
        assert_eq!(count, 1);
        assert!(
            (p.y()[i] + moved[i][1] - 0.25 * d).abs() < 1e-12,
            "{:?}",
            moved[i]
        );
        assert!(v[i].abs() < 1e-12);
    }

    /// A wall two layers thick (accepted with h = d: 2 h - d/2 = 1.5 d): a particle found 0.8
    /// spacings inside the floor faces both of its faces; only the nearer counts, so the
    /// clearance puts it back above the floor (not out below it) and the velocity guard lets
    /// it move up.
    #[test]
    fn inside_a_thin_wall_only_the_nearer_face_counts() {
        let mut p = tank(2);
        let s = Smoothing::new(p.spacing(), 1.0).unwrap();
        let g = WallGeometry::new(&p, &s).unwrap();
        g.validate(&p, &s).unwrap();
        let d = 0.05;
        let i = fluid_at(&p, 0.525, 0.025);
        p.positions_mut().1[i] = -0.8 * d;
        let grid = pair_mean_grid(&p, &s);
        let pairs = pair_mean(&grid, &p, &s);
        let mut faced = [Faced::default(); MAX_FACED];
        let offset = |w: usize| [p.x()[i] - p.x()[w], p.y()[i] - p.y()[w]];
        let count = faced_surfaces(&g, &p, &pairs, i, offset, &mut faced);
        assert_eq!(count, 1);
        assert!(faced[0].n[1] > 0.99, "{:?}", faced[0]);
        let all = |v0: f64| (vec![0.0; p.len()], vec![v0; p.len()]);
        let (mut u, mut v) = all(-1.0);
        let (count, moved) = clear_still(&p, &g, &pairs, [&mut u, &mut v]);
        assert_eq!(count, 1);
        assert!(
            (p.y()[i] + moved[i][1] - 0.25 * d).abs() < 1e-12,
            "{:?}",
            moved[i]
        );
        assert_eq!(v[i], 0.0);
        let (mut u, mut v) = all(1.0);
        approach_still(&p, &g, &pairs, [&mut u, &mut v]);
        assert_eq!((u[i], v[i]), (0.0, 1.0));
    }
}
