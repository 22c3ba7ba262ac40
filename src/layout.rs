//! Particle layouts: the benchmark cases' (docs/method.md, "Benchmark 1" and "Benchmark 2"),
//! rectangular blocks of one spacing, and the wall layers of an open-topped rectangular tank.

use crate::error::{Error, Result};
use crate::space::{Space, D2};

/// The two-resolution band layout on the unit square: coarse particles (spacing `d_large`) where
/// y < 0.25 or y >= 0.75, fine particles (spacing `d_small`) where 0.25 <= y < 0.75, each on the
/// centres of its own lattice cells, over the square padded by `pad` on every side (pad = 0 for
/// the periodic Taylor-Green case). The band edges should lie on lattice lines of both sizes.
///
/// Returns interleaved positions `[x0, y0, ...]` and spacings, coarse particles first, each
/// group row by row.
pub fn band_layout(d_large: f64, d_small: f64, pad: f64) -> (Vec<f64>, Vec<f64>) {
    let mut positions = Vec::new();
    let mut spacing = Vec::new();
    let fine = |y: f64| (0.25..0.75).contains(&y);
    for (d, want_fine) in [(d_large, false), (d_small, true)] {
        let centres = lattice_centres(d, -pad, 1.0 + pad);
        for &y in &centres {
            if fine(y) != want_fine {
                continue;
            }
            for &x in &centres {
                positions.extend([x, y]);
                spacing.push(d);
            }
        }
    }
    (positions, spacing)
}

/// A uniform lattice of spacing `d` on the cell centres of [0, 1)^2.
pub fn uniform_layout(d: f64) -> (Vec<f64>, Vec<f64>) {
    let centres = lattice_centres(d, 0.0, 1.0);
    let mut positions = Vec::with_capacity(2 * centres.len() * centres.len());
    for &y in &centres {
        for &x in &centres {
            positions.extend([x, y]);
        }
    }
    let n = positions.len() / 2;
    (positions, vec![d; n])
}

/// The number of whole cells of side `d` in a length, or an error when the length is not a
/// whole multiple of `d` (to a relative 1e-9).
fn whole_cells(length: f64, d: f64, what: &str) -> Result<usize> {
    if !(d.is_finite() && d > 0.0 && length.is_finite() && length > 0.0) {
        return Err(Error::InvalidArgument(format!(
            "{what}: length {length} and spacing {d} must be finite and positive"
        )));
    }
    let cells = (length / d).round();
    if (length / d - cells).abs() > 1e-9 * cells.max(1.0) || cells > 1e8 {
        return Err(Error::InvalidArgument(format!(
            "{what}: length {length} is not a whole number of spacings {d} ({:.6} cells)",
            length / d
        )));
    }
    Ok(cells as usize)
}

/// The most particles one block may hold (1.6 GB of positions).
const MAX_BLOCK: usize = 100_000_000;

/// A rectangular block [min, max) filled with particles of spacing `d` on the centres of its
/// lattice cells (min + (i + 1/2) d). Both sides must be whole multiples of `d`. Returns
/// interleaved positions and spacings, row by row from the bottom (the 2-D instance of
/// [`block_in`]).
pub fn block(min: [f64; 2], max: [f64; 2], d: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    block_in::<D2>(min, max, d)
}

/// A block [min, max) of S's dimension (a rectangle in 2-D, a box in 3-D) filled with particles
/// of spacing `d` on the centres of its lattice cells (min + (i + 1/2) d). Every side must be
/// a whole multiple of `d`. Returns interleaved positions (D per particle) and spacings, x
/// fastest, then y, then z.
pub fn block_in<S: Space>(min: S::Vector, max: S::Vector, d: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    const SIDES: [&str; 3] = ["block width", "block height", "block depth"];
    // In 3-D the second side is the depth (y) and the third the height (z, up).
    let side = |axis: usize| match (S::D, axis) {
        (3, 1) => SIDES[2],
        (3, 2) => SIDES[1],
        _ => SIDES[axis],
    };
    let mut cells = S::Counts::default();
    for axis in 0..S::D {
        cells[axis] = whole_cells(max[axis] - min[axis], d, side(axis))?;
    }
    let total = cells
        .as_ref()
        .iter()
        .try_fold(1usize, |n, &c| n.checked_mul(c))
        .filter(|&n| n <= MAX_BLOCK);
    let Some(total) = total else {
        let shown: Vec<String> = cells.as_ref().iter().map(|c| c.to_string()).collect();
        return Err(Error::InvalidArgument(format!(
            "a block of {} particles exceeds the {MAX_BLOCK} one call may make",
            shown.join(" x ")
        )));
    };
    let mut positions = Vec::with_capacity(S::D * total);
    let mut index = S::Counts::default();
    for _ in 0..total {
        positions.extend((0..S::D).map(|axis| min[axis] + (index[axis] as f64 + 0.5) * d));
        // The next cell: x fastest.
        for axis in 0..S::D {
            index[axis] += 1;
            if index[axis] < cells[axis] {
                break;
            }
            index[axis] = 0;
        }
    }
    Ok((positions, vec![d; total]))
}

/// The wall layers of an open-topped rectangular tank whose inside is [min, max): `layers`
/// layers of spacing `d` below the bottom (corners included) and beside both sides up to
/// `max[1]`, each particle on the centre of its lattice cell. The inside's sides must be whole
/// multiples of `d`. To give the first fluid particles a full support, `layers` must be at least
/// (2 h_large - d/2) / d: 3 for walls of the fluid's spacing at k = 1.3 (the 2-D instance of
/// [`tank_walls_in`]).
pub fn tank_walls(
    min: [f64; 2],
    max: [f64; 2],
    d: f64,
    layers: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    tank_walls_in::<D2>(min, max, d, layers)
}

/// The wall layers of an open-topped tank of S's dimension whose inside is [min, max), the
/// last axis up (y in 2-D, z in 3-D): `layers` layers of spacing `d` below the bottom (edges
/// and corners included), then beside the inside along each horizontal axis in turn (x, then
/// y), up to the top `max[D - 1]`, which stays open. In 3-D the walls across x span the
/// sides' full extent along y (corners included) and those across y the inside's along x: five
/// walls, no particle twice. The parts come in that order (2-D: bottom, left, right). The
/// inside's sides must be whole multiples of `d`; the layers needed are as in 2-D.
pub fn tank_walls_in<S: Space>(
    min: S::Vector,
    max: S::Vector,
    d: f64,
    layers: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    if layers == 0 {
        return Err(Error::InvalidArgument(
            "a tank wall needs at least one layer".into(),
        ));
    }
    const SIDES: [&str; 3] = ["tank width", "tank height", "tank depth"];
    let up = S::D - 1;
    for axis in 0..S::D {
        let what = if axis == up {
            SIDES[1]
        } else if axis == 0 {
            SIDES[0]
        } else {
            SIDES[2]
        };
        whole_cells(max[axis] - min[axis], d, what)?;
    }
    let t = layers as f64 * d;
    // The bottom: every horizontal axis widened by the walls' thickness on both ends.
    let mut parts = vec![block_in::<S>(
        S::vector(|a| min[a] - t),
        S::vector(|a| if a == up { min[a] } else { max[a] + t }),
        d,
    )?];
    for axis in 0..up {
        // Along the axes before `axis` the inside's extent (those walls cover the corners),
        // along the later horizontal ones widened, vertically the inside's height.
        let extent = |a: usize| {
            if a < axis || a == up {
                (min[a], max[a])
            } else {
                (min[a] - t, max[a] + t)
            }
        };
        let low = block_in::<S>(
            S::vector(|a| if a == axis { min[a] - t } else { extent(a).0 }),
            S::vector(|a| if a == axis { min[a] } else { extent(a).1 }),
            d,
        )?;
        let high = block_in::<S>(
            S::vector(|a| if a == axis { max[a] } else { extent(a).0 }),
            S::vector(|a| if a == axis { max[a] + t } else { extent(a).1 }),
            d,
        )?;
        parts.push(low);
        parts.push(high);
    }
    let (mut positions, mut spacing) = (Vec::new(), Vec::new());
    for (p, s) in parts {
        positions.extend(p);
        spacing.extend(s);
    }
    Ok((positions, spacing))
}

/// The walls of an open-topped rectangular tank whose inside is [min, max), of two spacings: a
/// skin of `skin_layers` layers of the fine spacing `d_fine` next to the inside (what fine fluid
/// at the wall sees at its own scale) and behind it layers of the coarse spacing `d_coarse`
/// until the wall is at least `depth` deep. With `depth` = `cases::wall_depth(d_coarse,
/// d_fine)` (2 h_large - d_fine / 2, what a fine particle at the wall needs when its sums run
/// on h_large) it gives that depth with fewer particles than fine layers all through: for
/// d_coarse = 2 d_fine and k = 1.3, 2 fine + 2 coarse layers, 120 particles per unit length of
/// wall at d_fine = 1/40 against 200 for 5 fine layers. The skin's thickness and the inside's
/// sides must be whole numbers of coarse spacings (the coarse layers tile the ring around the
/// skin). The parts are two [`tank_walls`] calls, which in the C ABI are two
/// `mrisph_particles_add_tank_walls` calls: the skin over [min, max), then the coarse layers
/// over `[min[0] - t, min[1] - t]` to `[max[0] + t, max[1]]`, t the skin's thickness. The
/// wall-surface test is checked for spacing ratios of 2 (docs/method.md, "Walls and free
/// surfaces").
pub fn graded_tank_walls(
    min: [f64; 2],
    max: [f64; 2],
    [d_fine, d_coarse]: [f64; 2],
    skin_layers: usize,
    depth: f64,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let what = "graded tank walls";
    if !(d_fine.is_finite() && d_fine > 0.0 && d_coarse.is_finite() && d_coarse > 0.0) {
        return Err(Error::InvalidArgument(format!(
            "{what}: the spacings {d_fine} and {d_coarse} must be finite and positive"
        )));
    }
    if d_coarse <= d_fine {
        return Err(Error::InvalidArgument(format!(
            "{what}: the coarse spacing {d_coarse} must exceed the fine one {d_fine}"
        )));
    }
    if skin_layers == 0 {
        return Err(Error::InvalidArgument(format!(
            "{what}: the fine skin needs at least one layer"
        )));
    }
    let skin = skin_layers as f64 * d_fine;
    whole_cells(
        skin,
        d_coarse,
        &format!("{what}: the fine skin's thickness"),
    )?;
    for (k, side) in ["width", "height"].iter().enumerate() {
        for d in [d_fine, d_coarse] {
            whole_cells(max[k] - min[k], d, &format!("{what}: the inside's {side}"))?;
        }
    }
    if !(depth.is_finite() && depth > skin + 1e-9 * d_coarse) {
        return Err(Error::InvalidArgument(format!(
            "{what}: the depth {depth} must exceed the fine skin's thickness {skin}"
        )));
    }
    let coarse_layers = (((depth - skin) / d_coarse - 1e-9).ceil() as usize).max(1);
    let (mut positions, mut spacing) = tank_walls(min, max, d_fine, skin_layers)?;
    let (p, s) = tank_walls(
        [min[0] - skin, min[1] - skin],
        [max[0] + skin, max[1]],
        d_coarse,
        coarse_layers,
    )?;
    positions.extend(p);
    spacing.extend(s);
    Ok((positions, spacing))
}

/// Cell centres (i + 1/2) d of the lattice anchored at 0 that lie in [lo, hi) (within round-off
/// of d: a centre within 1e-9 d of hi is excluded, one within 1e-9 d of lo included).
fn lattice_centres(d: f64, lo: f64, hi: f64) -> Vec<f64> {
    let first = ((lo / d) - 0.5 - 1e-9).ceil() as i64;
    let last = ((hi / d) - 0.5 - 1e-9).ceil() as i64 - 1;
    (first..=last).map(|i| (i as f64 + 0.5) * d).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taylor_green_band_counts() {
        let (p, s) = band_layout(0.01, 0.005, 0.0);
        assert_eq!(s.len(), 25_000);
        assert_eq!(s.iter().filter(|&&d| d == 0.01).count(), 5_000);
        assert_eq!(p.len(), 50_000);
        let (_, s) = band_layout(0.025, 0.0125, 0.0);
        assert_eq!(s.len(), 4_000);
        let (_, s) = uniform_layout(0.02);
        assert_eq!(s.len(), 2_500);
    }

    #[test]
    fn blocks_and_tank_walls() {
        let (p, s) = block([0.0, 1.0], [0.5, 1.2], 0.1).unwrap();
        assert_eq!(s.len(), 10);
        assert_eq!(&p[..4], &[0.05, 1.05, 0.15000000000000002, 1.05]);
        assert!(block([0.0, 0.0], [0.55, 1.0], 0.1).is_err());
        assert!(block([0.0, 0.0], [1.0, 1.0], -0.1).is_err());
        // A 1 x 1 tank, spacing 0.1, 3 layers: bottom 16 x 3, sides 3 x 10 each.
        let (p, s) = tank_walls([0.0, 0.0], [1.0, 1.0], 0.1, 3).unwrap();
        assert_eq!(s.len(), 16 * 3 + 2 * 3 * 10);
        assert!(p.chunks(2).all(|q| q[1] < 0.0 || q[0] < 0.0 || q[0] > 1.0));
        assert!(tank_walls([0.0, 0.0], [1.0, 1.0], 0.1, 0).is_err());
    }

    /// In 3-D: a box lattice x fastest, and an open-topped tank's five walls tiling the shell
    /// around the inside (below it and beside it up to its top), no particle twice.
    #[test]
    fn blocks_and_tank_walls_in_3d() {
        use crate::space::D3;
        let (p, s) = block_in::<D3>([0.0, 0.0, 1.0], [0.2, 0.3, 1.1], 0.1).unwrap();
        assert_eq!(s.len(), 2 * 3);
        assert_eq!(
            &p[..6],
            &[0.05, 0.05, 1.05, 0.15000000000000002, 0.05, 1.05]
        );
        assert!(block_in::<D3>([0.0; 3], [1.0, 1.0, 0.55], 0.1)
            .unwrap_err()
            .to_string()
            .contains("block height"));
        let (min, max, d, layers) = ([0.0, 0.0, 0.0], [1.0, 0.5, 0.5], 0.1, 2);
        let (p, s) = tank_walls_in::<D3>(min, max, d, layers).unwrap();
        let t = 0.2;
        // The shell: (1.4 x 0.9 x 0.7) minus the inside (1 x 0.5 x 0.5), in cells.
        let shell = (14 * 9 * 7) - (10 * 5 * 5);
        assert_eq!(s.len(), shell);
        let cells: std::collections::BTreeSet<[i64; 3]> = p
            .chunks(3)
            .map(|q| std::array::from_fn(|a| ((q[a] - min[a] + t) / d - 0.5).round() as i64))
            .collect();
        assert_eq!(cells.len(), shell, "no particle twice");
        assert!(p.chunks(3).all(|q| {
            let inside = (0..3).all(|a| q[a] > min[a] && q[a] < max[a]);
            !inside && q[2] < max[2] && (0..2).all(|a| q[a] > min[a] - t && q[a] < max[a] + t)
        }));
        // 2-D is the instance of the generic code, as before.
        assert_eq!(
            tank_walls([0.0, 0.0], [1.0, 1.0], 0.1, 3).unwrap(),
            tank_walls_in::<D2>([0.0, 0.0], [1.0, 1.0], 0.1, 3).unwrap()
        );
    }

    /// The cells of graded walls: every one inside the ring [min - depth_built, max) minus the
    /// inside (sides up to max[1]), no two overlapping, their areas adding up to the ring's: the
    /// wall is the ring, filled.
    fn assert_tiles_ring(min: [f64; 2], max: [f64; 2], p: &[f64], s: &[f64], depth: f64) {
        let outer = ([min[0] - depth, min[1] - depth], [max[0] + depth, max[1]]);
        let pts: Vec<[f64; 2]> = p.chunks(2).map(|q| [q[0], q[1]]).collect();
        let eps = 1e-12;
        for (i, a) in pts.iter().enumerate() {
            let h = 0.5 * s[i];
            let inside_ring = a[0] - h >= outer.0[0] - eps
                && a[0] + h <= outer.1[0] + eps
                && a[1] - h >= outer.0[1] - eps
                && a[1] + h <= outer.1[1] + eps;
            let in_tank =
                a[0] + h > min[0] + eps && a[0] - h < max[0] - eps && a[1] + h > min[1] + eps;
            assert!(
                inside_ring && !in_tank,
                "cell of {a:?} (d {}) outside the ring",
                s[i]
            );
            for (j, b) in pts.iter().enumerate().skip(i + 1) {
                let gap = 0.5 * (s[i] + s[j]);
                assert!(
                    (a[0] - b[0]).abs() >= gap - eps || (a[1] - b[1]).abs() >= gap - eps,
                    "cells of {a:?} and {b:?} overlap"
                );
            }
        }
        let area: f64 = s.iter().map(|d| d * d).sum();
        let ring = (outer.1[0] - outer.0[0]) * (outer.1[1] - outer.0[1])
            - (max[0] - min[0]) * (max[1] - min[1]);
        assert!(
            (area - ring).abs() < 1e-9 * ring,
            "area {area}, ring {ring}"
        );
    }

    /// Two fine layers (0.1 thick) and coarse layers of 0.1 to a depth of 0.25: two coarse
    /// layers (the wall 0.3 deep), tiling the ring; off the origin with a spacing ratio of 3 as
    /// well; bad arguments refused with what is wrong.
    #[test]
    fn graded_tank_walls_tile_the_ring() {
        let (min, max) = ([0.0, 0.0], [1.0, 1.0]);
        let (p, s) = graded_tank_walls(min, max, [0.05, 0.1], 2, 0.25).unwrap();
        // Skin: bottom 24 x 2, sides 2 x 20 each; coarse: bottom 16 x 2, sides 2 x 11 each.
        let fine = s.iter().filter(|&&d| d == 0.05).count();
        assert_eq!(fine, 24 * 2 + 2 * 2 * 20);
        assert_eq!(s.len() - fine, 16 * 2 + 2 * 2 * 11);
        assert_tiles_ring(min, max, &p, &s, 0.3);
        // Ratio 3, off the origin: a skin of 3 layers of 0.05 (one coarse cell), then coarse
        // layers of 0.15 to 0.4: two (the wall 0.45 deep).
        let (min, max) = ([0.3, -0.15], [1.2, 0.75]);
        let (p, s) = graded_tank_walls(min, max, [0.05, 0.15], 3, 0.4).unwrap();
        assert_tiles_ring(min, max, &p, &s, 0.45);
        let err = |min, max, d, skin, depth| {
            graded_tank_walls(min, max, d, skin, depth)
                .unwrap_err()
                .to_string()
        };
        let (min, max) = ([0.0, 0.0], [1.0, 1.0]);
        assert!(err(min, max, [0.05, 0.1], 3, 0.25).contains("skin's thickness"));
        assert!(err(min, max, [0.05, 0.1], 2, 0.1).contains("must exceed the fine skin"));
        assert!(err(min, max, [0.1, 0.05], 2, 0.25).contains("must exceed the fine one"));
        assert!(err(min, max, [-0.05, 0.1], 2, 0.25).contains("finite and positive"));
        assert!(err(min, max, [0.05, 0.1], 0, 0.25).contains("at least one layer"));
        assert!(err(min, [1.05, 1.0], [0.05, 0.1], 2, 0.25).contains("the inside's width"));
    }
}
