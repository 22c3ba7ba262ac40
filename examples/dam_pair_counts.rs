//! Why the MR dam break does not cost half the uniform one: the pairs each smoothing rule
//! gives the fluid's rows and the walls' rows in the dam break's layouts at rest (the uniform
//! layout at the fine spacing a/(2N), the MR layout with fine walls and with walls of two
//! spacings, a/(2N) and a/N; N = 20 by default, the benchmark's, at most 40), counted by brute
//! force over every pair (docs/walls.md, "Cost"). A pair interacts
//! when r_ij < 2 h_ij, h_ij = h_large (the kernel sums of the fixed and hybrid modes, and the
//! free-surface detection's visit in every mode) or (h_i + h_j) / 2 (the pair-mean rule of the
//! variable mode and of the hybrid mode's PPE and gradient).
//!
//!     cargo run --release --example dam_pair_counts [N]

use mrisph::cases::{dam_break, Layout};
use mrisph::{ParticleSet, SolverSettings};

/// Pairs (i, j), i != j, with i a fluid (or a wall) particle, under h_large and the pair mean:
/// [fluid h_large, fluid pair mean, wall h_large, wall pair mean].
fn pair_counts(p: &ParticleSet, k: f64) -> [u64; 4] {
    let (x, y, d) = (p.x(), p.y(), p.spacing());
    let h_large = k * d.iter().copied().fold(0.0, f64::max);
    let mut counts = [0u64; 4];
    for i in 0..p.len() {
        let row = if p.is_fluid(i) { 0 } else { 2 };
        for j in (0..p.len()).filter(|&j| j != i) {
            let r = (x[i] - x[j]).hypot(y[i] - y[j]);
            counts[row] += u64::from(r < 2.0 * h_large);
            counts[row + 1] += u64::from(r < k * (d[i] + d[j]));
        }
    }
    counts
}

fn main() -> Result<(), mrisph::Error> {
    let n = match std::env::args().nth(1).map(|a| a.parse::<usize>()) {
        None => 20,
        // Brute force over every pair: N = 40 takes a few seconds.
        Some(Ok(n)) if (4..=40).contains(&n) => n,
        Some(_) => {
            eprintln!("dam_pair_counts: N must be a whole number from 4 to 40");
            std::process::exit(2);
        }
    };
    let k = SolverSettings::default().operators.smoothing_ratio;
    let layouts = [
        ("uniform fine", dam_break::case(2 * n, Layout::Uniform)?),
        (
            "MR, fine walls",
            dam_break::case(n, Layout::MultiResolution)?,
        ),
        ("MR, graded walls", dam_break::case_with_graded_walls(n)?),
    ];
    println!("dam break, coarse spacing a/{n}, fine a/{}", 2 * n);
    let uniform = pair_counts(&layouts[0].1.particles, k);
    println!(
        "{:<18} {:>9} {:>6} {:>6} | fluid rows: {:>8} {:>8} | wall rows: {:>8} {:>8}",
        "layout", "particles", "fluid", "wall", "h_large", "mean", "h_large", "mean"
    );
    for (name, case) in &layouts {
        let p = &case.particles;
        let fluid = (0..p.len()).filter(|&i| p.is_fluid(i)).count();
        let c = pair_counts(p, k);
        println!(
            "{name:<18} {:>9} {fluid:>6} {:>6} | {:>8} {:>8} | {:>8} {:>8}   \
             (fluid rows / uniform: h_large {:.2}, mean {:.2})",
            p.len(),
            p.len() - fluid,
            c[0],
            c[1],
            c[2],
            c[3],
            c[0] as f64 / uniform[0] as f64,
            c[1] as f64 / uniform[1] as f64,
        );
    }
    Ok(())
}
