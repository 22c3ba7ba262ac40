//! Particle layouts: the benchmark cases' (docs/method.md, "Benchmark 1" and "Benchmark 2"),
//! rectangular blocks of one spacing, and the wall layers of an open-topped rectangular tank.

use crate::error::{Error, Result};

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
/// interleaved positions and spacings, row by row from the bottom.
pub fn block(min: [f64; 2], max: [f64; 2], d: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    let nx = whole_cells(max[0] - min[0], d, "block width")?;
    let ny = whole_cells(max[1] - min[1], d, "block height")?;
    if nx.checked_mul(ny).is_none_or(|n| n > MAX_BLOCK) {
        return Err(Error::InvalidArgument(format!(
            "a block of {nx} x {ny} particles exceeds the {MAX_BLOCK} one call may make"
        )));
    }
    let mut positions = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            positions.extend([min[0] + (i as f64 + 0.5) * d, min[1] + (j as f64 + 0.5) * d]);
        }
    }
    Ok((positions, vec![d; nx * ny]))
}

/// The wall layers of an open-topped rectangular tank whose inside is [min, max): `layers`
/// layers of spacing `d` below the bottom (corners included) and beside both sides up to
/// `max[1]`, each particle on the centre of its lattice cell. The inside's sides must be whole
/// multiples of `d`. To give the first fluid particles a full support, `layers` must be at least
/// (2 h_large - d/2) / d: 3 for walls of the fluid's spacing at k = 1.3.
pub fn tank_walls(
    min: [f64; 2],
    max: [f64; 2],
    d: f64,
    layers: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    if layers == 0 {
        return Err(Error::InvalidArgument(
            "a tank wall needs at least one layer".into(),
        ));
    }
    whole_cells(max[0] - min[0], d, "tank width")?;
    whole_cells(max[1] - min[1], d, "tank height")?;
    let t = layers as f64 * d;
    let parts = [
        block([min[0] - t, min[1] - t], [max[0] + t, min[1]], d)?,
        block([min[0] - t, min[1]], [min[0], max[1]], d)?,
        block([max[0], min[1]], [max[0] + t, max[1]], d)?,
    ];
    let (mut positions, mut spacing) = (Vec::new(), Vec::new());
    for (p, s) in parts {
        positions.extend(p);
        spacing.extend(s);
    }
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
}
