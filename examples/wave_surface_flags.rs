//! The free-surface flags of the multi-resolution standing wave (docs/method.md, "Walls and
//! free surfaces": the umbrella on the larger h of the pair): steps the MR layout of
//! `mrisph::cases::wave` in the hybrid mode with the driver's step and counts, after each step,
//! the steps with no flagged particle within 1.5 fine spacings of the left wall (where the
//! elevation is read) and the flagged particles deeper than the wave's trough less three fine
//! spacings (interior particles held at p = 0), printing the first of each with its div r.
//!
//!     cargo run --release --example wave_surface_flags -- N T_END
//!
//! N: coarse spacings over the tank's width L (the fine band has half the spacing; 40 is the
//! documented L/80 case, 80 the L/160 one); T_END in seconds.

use mrisph::cases::{wave, Layout, G};
use mrisph::free_surface::position_divergence;
use mrisph::neighbours::{CellGrid, GridPairs};
use mrisph::{MrMode, Smoothing, SmoothingRule};

/// The wave's amplitude over L, as in the driver.
const AMPLITUDE: f64 = 0.02;
/// How many anomalies of each kind are printed.
const PRINTED: usize = 5;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: wave_surface_flags N T_END (N a multiple of 8, T_END > 0 in seconds)";
    let (n, t_end) = match (
        args.get(1).and_then(|s| s.parse::<usize>().ok()),
        args.get(2).and_then(|s| s.parse::<f64>().ok()),
    ) {
        (Some(n), Some(t)) if args.len() == 3 && n > 0 && n % 8 == 0 && t > 0.0 => (n, t),
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    };
    let case = wave::case(n, Layout::MultiResolution, AMPLITUDE * wave::LENGTH)
        .unwrap_or_else(|e| panic!("the case: {e}"));
    let d_fine = case.d_fine;
    let mut s = case.solver(MrMode::Hybrid, 2).unwrap();
    let dt = 0.05 * (d_fine / G).sqrt();
    let deep = wave::DEPTH - AMPLITUDE * wave::LENGTH - 3.0 * d_fine;
    let (mut steps, mut unread, mut deep_steps, mut deep_flags) = (0usize, 0usize, 0usize, 0usize);
    while s.time() < t_end {
        if let Err(e) = s.step(dt) {
            println!("stopped at t = {:.4} s: {e}", s.time());
            break;
        }
        steps += 1;
        let p = s.particles();
        let flags = s.free_surface();
        let at_wall = (0..p.len()).any(|i| flags[i] && p.x()[i] < 1.5 * d_fine);
        let deep_now: Vec<usize> = (0..p.len())
            .filter(|&i| flags[i] && p.y()[i] < deep)
            .collect();
        if !at_wall {
            unread += 1;
            if unread <= PRINTED {
                println!(
                    "t = {:.4} s: no flagged particle at the left wall",
                    s.time()
                );
            }
        }
        if deep_now.is_empty() {
            continue;
        }
        deep_steps += 1;
        deep_flags += deep_now.len();
        if deep_steps <= PRINTED {
            // div r on each particle's own h, as the detection computes it.
            let smoothing = Smoothing::new(p.spacing(), s.settings().operators.smoothing_ratio)
                .unwrap_or_else(|e| panic!("{e}"));
            let mut grid = CellGrid::new();
            grid.rebuild(p, &smoothing, SmoothingRule::Large)
                .unwrap_or_else(|e| panic!("{e}"));
            let pairs = GridPairs {
                grid: &grid,
                particles: p,
                smoothing: &smoothing,
                rule: SmoothingRule::Large,
            };
            let mut div = vec![0.0; p.len()];
            position_divergence(p, &smoothing, &pairs, &mut div);
            for &i in &deep_now {
                println!(
                    "t = {:.4} s: particle {i} flagged at ({:.4}, {:.4}), spacing {}, div r {:.3}",
                    s.time(),
                    p.x()[i],
                    p.y()[i],
                    p.spacing()[i],
                    div[i]
                );
            }
        }
    }
    println!(
        "{steps} steps to t = {:.4} s: {unread} without a flagged particle at the left wall, \
         {deep_steps} with flagged particles below y = {deep:.4} m ({deep_flags} flags in all)",
        s.time()
    );
}
