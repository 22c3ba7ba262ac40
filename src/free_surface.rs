//! Free surfaces (docs/method.md, "Walls and free surfaces"): which fluid particles lie on a
//! free surface.
//!
//! Two tests, as in Marrone et al. (2010) and DualSPHysics:
//! - the divergence of position, div r_i = -sum_j V_j (r_i - r_j) . grad_i W(r_ij, h_i)
//!   = sum_j V_j |dW/dr (r_ij, h_i)| r_ij over every neighbour (fluid and wall), is 2 where the
//!   kernel support is full and about 1 on a flat free surface; a fluid particle below a
//!   threshold (default 1.75) is a candidate;
//! - a candidate is on the surface when the place T one smoothing length out along its normal
//!   n_i = -grad C_i / |grad C_i| (C the kernel sum of every neighbour) has no neighbour j within
//!   0.6 max(h_i, h_j) of it ("the umbrella is empty": an interior candidate's neighbours
//!   further in the fluid lie about 0.3 h from T, a surface particle's neighbours along the
//!   surface about 1.3 h; the larger h of the pair because a fine particle at an interface with
//!   coarse water, whose div r its own small kernel samples poorly, can have T between coarse
//!   particles, up to 1.09 of its h from the nearest). The second test catches the particles where a free
//!   surface meets a wall: the wall above the waterline fills part of their support, so their
//!   div r is about 1.5, yet the space along their normal is empty.
//!
//! A third pass flags the fluid particles the two tests leave with fewer than
//! `MIN_INTERIOR_NEIGHBOURS` (3) unflagged fluid neighbours: a cluster too small to hold a
//! pressure is surface throughout.
//!
//! Each particle's own smoothing length h_i is used, so that the test does not depend on the MR
//! mode and stays near 2 at resolution interfaces inside the fluid; walls fill the support, so a
//! fluid particle next to a wall is not taken for a surface particle.

use rayon::prelude::*;

use crate::kernel::{dw_dr, dw_dr_over_r};
use crate::mr::Smoothing;
use crate::neighbours::PairVisitor;
use crate::particles::ParticleSet;
use crate::space::Space;

/// div r of every fluid particle over the pairs `pairs` visits (a rule whose cut-off covers
/// 2 h_i, such as h_large), into `out`; wall particles, never flagged, get 0 (their sums would
/// be most of the work in a set with deep walls).
pub fn position_divergence<S: Space>(
    particles: &ParticleSet<S>,
    smoothing: &Smoothing,
    pairs: &impl PairVisitor<S>,
    out: &mut [f64],
) {
    let (d, h) = (particles.spacing(), smoothing.h());
    out.par_iter_mut().enumerate().for_each(|(i, div)| {
        if !particles.is_fluid(i) {
            *div = 0.0;
            return;
        }
        let mut sum = 0.0;
        pairs.visit(i, |nb| {
            sum -= S::volume(d[nb.j]) * dw_dr::<S>(nb.r, h[i]) * nb.r;
        });
        *div = sum;
    });
}

/// The umbrella's radius in units of the larger h of the pair (module documentation).
///
/// Set between the two distances it separates, not by a sweep: an interior candidate's
/// neighbours further in the fluid lie about 0.3 h from T, a surface particle's neighbours
/// along the surface about 1.3 h. What was measured is the pair's larger h against the
/// particle's own: at the MR standing wave's resolution interface T lay 0.60 to 0.77 fine h
/// from the nearest coarse particle, and with 0.6 h_i the MR hybrid wave at L/160 had 1,423
/// interface flags over 2,140 steps to t = 2.7 s, with 0.6 max(h_i, h_j) none
/// (`cargo run --release --example wave_surface_flags -- 80 2.7`; docs/method.md, "Free
/// surfaces" and "Fixed constants"). No other radius was measured.
const UMBRELLA: f64 = 0.6;

// Below div r = `Space::SPARSE_DIVERGENCE` (half its value in a full support: 1 in 2-D, 1.5 in
// 3-D) a particle is on a surface without the umbrella test: a sparse neighbourhood (a splash, a
// thin sheet) can place one neighbour near T while the rest of the support is empty. Set by that
// argument (a flat free surface gives about D - 1), not by a measurement (docs/method.md, "Fixed
// constants").

/// A fluid particle that the two tests leave unflagged but that has fewer than this many
/// unflagged fluid neighbours within its support is on the surface too: it sits inside a
/// cluster too small to hold a pressure (a drop, the tip of a jet along a wall), where the
/// walls fill the support so that div r stays above the sparse limit and a neighbour covers
/// the umbrella. Its PPE row would couple it only to walls and to known surface pressures, and
/// the pressure it got there threw the run-up jet of the dam break out faster and faster
/// (docs/method.md, "Walls and free surfaces").
///
/// Set by one case, the dam break: a 4-particle tip of the run-up sheet against the right
/// wall took 6e4, 1.8e5, then 4.2e5 Pa in three steps and the sheet's specific energy went
/// from 55 to 263 J/kg. With 3 such a tip is surface (p = 0), while the still tank keeps
/// exactly its top row flagged (80 particles uniform, 40 MR) and the uniform and MR hybrid
/// standing waves their periods and amplitudes to the digits docs/walls.md prints.
/// No other count was run (docs/method.md, "Fixed constants").
pub(crate) const MIN_INTERIOR_NEIGHBOURS: usize = 3;

/// Flags the fluid particles whose div r (in `divergence`) is below `threshold` and whose
/// umbrella is empty (module documentation), then those left with fewer than
/// `MIN_INTERIOR_NEIGHBOURS` (3) unflagged fluid neighbours; wall particles are never flagged.
/// `candidates` is scratch (the first pass's flags).
pub fn flag_surface<S: Space>(
    particles: &ParticleSet<S>,
    smoothing: &Smoothing,
    pairs: &impl PairVisitor<S>,
    divergence: &[f64],
    threshold: f64,
    candidates: &mut Vec<bool>,
    flags: &mut Vec<bool>,
) {
    first_pass(
        particles, smoothing, pairs, divergence, threshold, candidates,
    );
    let h = smoothing.h();
    let first = &*candidates;
    flags.clear();
    flags.resize(particles.len(), false);
    flags.par_iter_mut().enumerate().for_each(|(i, flag)| {
        if first[i] {
            *flag = true;
            return;
        }
        if !particles.is_fluid(i) {
            return;
        }
        let mut interior = 0;
        pairs.visit(i, |nb| {
            if nb.j != i && nb.r < 2.0 * h[i] && particles.is_fluid(nb.j) && !first[nb.j] {
                interior += 1;
            }
        });
        *flag = interior < MIN_INTERIOR_NEIGHBOURS;
    });
}

/// The two tests of the module documentation, into `flags`.
fn first_pass<S: Space>(
    particles: &ParticleSet<S>,
    smoothing: &Smoothing,
    pairs: &impl PairVisitor<S>,
    divergence: &[f64],
    threshold: f64,
    flags: &mut Vec<bool>,
) {
    let (d, h) = (particles.spacing(), smoothing.h());
    flags.clear();
    flags.resize(particles.len(), false);
    flags.par_iter_mut().enumerate().for_each(|(i, flag)| {
        if !(particles.is_fluid(i) && divergence[i] < threshold) {
            return;
        }
        if divergence[i] < S::SPARSE_DIVERGENCE {
            *flag = true;
            return;
        }
        // -grad C_i = sum_j V_j (dW/dr / r) x_ij points out of the fluid.
        let mut n = S::Vector::default();
        pairs.visit(i, |nb| {
            let f = S::volume(d[nb.j]) * dw_dr_over_r::<S>(nb.r, h[i]);
            for a in 0..S::D {
                n[a] += f * nb.dx[a];
            }
        });
        let len = S::length(&n);
        if len.is_nan() || len <= 0.0 {
            // Nothing around at all: an isolated particle is on a surface.
            *flag = true;
            return;
        }
        let t = S::vector(|a| h[i] * n[a] / len);
        let mut covered = false;
        pairs.visit(i, |nb| {
            // A neighbour covers T within UMBRELLA times the larger h of the pair: every place
            // inside a 2-D lattice of spacing d lies within d / sqrt(2) = 0.54 h of one of its
            // particles, so inside coarse water T can lie up to 1.09 fine h from the nearest
            // coarse particle, beyond 0.6 h_i but within 0.6 h_j. In 3-D a cube's centre lies
            // 0.67 h from its corners; measured on the 3-D still tank, T of an interior
            // particle lay at most 0.50 h from a neighbour, of a surface one at least 0.80 h
            // (docs/method.md, "Fixed constants").
            let off = S::vector(|a| nb.dx[a] - t[a]);
            covered |= S::length(&off) < UMBRELLA * h[i].max(h[nb.j]);
        });
        *flag = !covered;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{block, tank_walls};
    use crate::mr::SmoothingRule;
    use crate::neighbours::{CellGrid, GridPairs};
    use crate::particles::ParticleKind;

    fn flags_of(p: &ParticleSet) -> (Vec<bool>, Vec<f64>) {
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut grid = CellGrid::new();
        grid.rebuild(p, &s, SmoothingRule::Large).unwrap();
        let pairs = GridPairs {
            grid: &grid,
            particles: p,
            smoothing: &s,
            rule: SmoothingRule::Large,
        };
        let mut div = vec![0.0; p.len()];
        position_divergence(p, &s, &pairs, &mut div);
        let mut flags = Vec::new();
        flag_surface(p, &s, &pairs, &div, 1.75, &mut Vec::new(), &mut flags);
        (flags, div)
    }

    /// Still water in a tank, two resolutions (fine bottom half): exactly the top row of fluid
    /// is on the free surface; nothing next to the walls or at the resolution interface is.
    #[test]
    fn the_top_row_of_a_tank_is_the_free_surface() {
        let mut p = ParticleSet::new();
        let (fine, coarse) = (0.025, 0.05);
        let (pos, sp) = block([0.0, 0.0], [2.0, 0.5], fine).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = block([0.0, 0.5], [2.0, 1.0], coarse).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = tank_walls([0.0, 0.0], [2.0, 1.2], fine, 6).unwrap();
        p.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        let (flags, div) = flags_of(&p);
        for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
            let top = p.y()[i] > 1.0 - coarse;
            assert_eq!(
                flags[i],
                top,
                "particle {i} at y = {} div r {}",
                p.y()[i],
                div[i]
            );
        }
        let interior_min = (0..p.len())
            .filter(|&i| p.is_fluid(i) && p.y()[i] < 1.0 - coarse)
            .map(|i| div[i])
            .fold(f64::INFINITY, f64::min);
        println!("smallest div r below the top row: {interior_min:.3}");
    }

    /// A square blob of fluid with no wall: its outer ring is flagged, its inside is not.
    #[test]
    fn the_outer_ring_of_a_blob_is_the_free_surface() {
        let mut p = ParticleSet::new();
        let d = 0.1;
        let (pos, sp) = block([0.0, 0.0], [1.0, 1.0], d).unwrap();
        p.add(&pos, &sp).unwrap();
        let (flags, _) = flags_of(&p);
        for (i, &flag) in flags.iter().enumerate() {
            let (x, y) = (p.x()[i], p.y()[i]);
            let ring = x < d || y < d || x > 1.0 - d || y > 1.0 - d;
            assert_eq!(flag, ring, "({x}, {y})");
        }
    }

    /// A small cluster of fluid against a wall, above the water of a tank (the tip of a
    /// run-up jet): the divergence and umbrella tests leave some of it unflagged, the
    /// neighbour count flags all of it; the water below keeps exactly its top row flagged.
    #[test]
    fn a_small_cluster_against_a_wall_is_all_surface() {
        let d = 0.025;
        let mut p = ParticleSet::new();
        let (pos, sp) = block([0.0, 0.0], [1.0, 0.25], d).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = block([0.0, 0.5], [3.0 * d, 0.5 + 3.0 * d], d).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = tank_walls([0.0, 0.0], [1.0, 0.75], d, 6).unwrap();
        p.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        let (flags, div) = flags_of(&p);
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut grid = CellGrid::new();
        grid.rebuild(&p, &s, SmoothingRule::Large).unwrap();
        let pairs = GridPairs {
            grid: &grid,
            particles: &p,
            smoothing: &s,
            rule: SmoothingRule::Large,
        };
        let mut first = Vec::new();
        first_pass(&p, &s, &pairs, &div, 1.75, &mut first);
        let cluster: Vec<usize> = (0..p.len())
            .filter(|&i| p.is_fluid(i) && p.y()[i] > 0.4)
            .collect();
        assert_eq!(cluster.len(), 9);
        assert!(
            cluster.iter().any(|&i| !first[i]),
            "the first pass already flags the whole cluster"
        );
        for &i in &cluster {
            assert!(flags[i], "cluster particle {i} at x = {}", p.x()[i]);
        }
        for i in (0..p.len()).filter(|&i| p.is_fluid(i) && p.y()[i] < 0.4) {
            assert_eq!(
                flags[i],
                p.y()[i] > 0.25 - d,
                "particle {i} at y = {}",
                p.y()[i]
            );
        }
    }

    /// Water of two spacings in a tank, one band over the other, the fluid particles moved off
    /// the lattice by up to `jitter` of their spacing per axis (a deterministic xorshift, as a
    /// flow moves them): the wrongly flagged or missed fluid particles, against the top row of
    /// the unmoved layout.
    fn two_bands_moved(fine_on_top: bool, jitter: f64) -> usize {
        let (fine, coarse) = (0.0125, 0.025);
        let (lower, upper) = if fine_on_top {
            (coarse, fine)
        } else {
            (fine, coarse)
        };
        let mut p = ParticleSet::new();
        let (pos, sp) = block([0.0, 0.0], [1.0, 0.375], lower).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = block([0.0, 0.375], [1.0, 0.5], upper).unwrap();
        p.add(&pos, &sp).unwrap();
        let (pos, sp) = tank_walls([0.0, 0.0], [1.0, 0.7], fine, 6).unwrap();
        p.add_kind(ParticleKind::Wall, &pos, &sp).unwrap();
        let top: Vec<bool> = (0..p.len()).map(|i| p.y()[i] > 0.5 - upper).collect();
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let shifts: Vec<[f64; 2]> = (0..p.len())
            .map(|i| {
                let a = if p.is_fluid(i) {
                    jitter * p.spacing()[i]
                } else {
                    0.0
                };
                [a * uniform(), a * uniform()]
            })
            .collect();
        let (x, y) = p.positions_mut();
        for (i, s) in shifts.iter().enumerate() {
            x[i] += s[0];
            y[i] += s[1];
        }
        let (flags, div) = flags_of(&p);
        let wrong: Vec<usize> = (0..p.len())
            .filter(|&i| p.is_fluid(i) && flags[i] != top[i])
            .collect();
        for &i in wrong.iter().take(5) {
            println!(
                "particle {i} at ({:.4}, {:.4}), d {}: div r {:.3}, flagged {}",
                p.x()[i],
                p.y()[i],
                p.spacing()[i],
                div[i],
                flags[i]
            );
        }
        wrong.len()
    }

    /// Fine water over coarse water (the standing wave's MR layout) and coarse over fine (the
    /// dam break's and the tank's), moved off the lattice by up to 0.25 spacings: only the top
    /// row is on the surface. At the interface a fine particle's own kernel samples the coarse
    /// lattice poorly (div r falls below the threshold) and its normal can point into the coarse
    /// water, where the place T falls between coarse particles, further than 0.6 of the fine h
    /// from any of them (with the umbrella on the particle's own h, the fine-over-coarse layout
    /// moved by 0.1 spacings had interface particles flagged): the umbrella takes each
    /// neighbour's reach at the larger h of the pair.
    #[test]
    fn two_resolutions_moved_off_the_lattice_are_surface_on_top_only() {
        for fine_on_top in [true, false] {
            for jitter in [0.0, 0.1, 0.25] {
                let wrong = two_bands_moved(fine_on_top, jitter);
                assert_eq!(wrong, 0, "fine on top {fine_on_top}, moved by {jitter} d");
            }
        }
    }

    /// The MR dam-break column (fine lower quarter, coarse above, walls left and below): the
    /// free face at x = a crosses the resolution interface, where fine and coarse surface
    /// particles sit side by side along the surface; with the umbrella on the pair's larger h
    /// every particle of the right face and of the top row is still flagged, and none inside.
    #[test]
    fn a_surface_across_a_resolution_interface_keeps_its_flags() {
        let case =
            crate::cases::dam_break::case(20, crate::cases::Layout::MultiResolution).unwrap();
        let p = &case.particles;
        let (flags, div) = flags_of(p);
        let a = crate::cases::dam_break::WIDTH;
        let mut flagged = 0;
        for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
            let d = p.spacing()[i];
            let outline = p.x()[i] > a - d || p.y()[i] > 2.0 * a - d;
            flagged += usize::from(flags[i]);
            assert_eq!(
                flags[i],
                outline,
                "particle {i} at ({}, {}), d {d}: div r {}",
                p.x()[i],
                p.y()[i],
                div[i]
            );
        }
        // The right face: 20 fine rows and 30 coarse; the top row: 20 coarse, the corner once.
        assert_eq!(flagged, 20 + 30 + 19);
    }
}
