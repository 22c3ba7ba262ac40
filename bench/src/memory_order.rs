//! `mrisph-bench memory-order`: what the order of the particles in memory costs a step
//! (docs/performance.md, "The particles' order in memory"). The Taylor-Green band case is run
//! for a number of steps (the vortex carries the particles away from the lattice's order), then
//! two solvers are made from its state: one with the particles in the run's order, one with them
//! sorted by cells of a row-major grid. The two step in turn, a few steps each, so that a
//! machine whose speed drifts slows both alike.

use std::time::Instant;

use clap::Args;
use mrisph::cases::taylor_green::TaylorGreen;
use mrisph::{ParticleSet, Solver};

use crate::measure::{configure, median_min_max, taylor_green_case, taylor_green_particles};
use crate::Mode;

/// Options of `memory-order`.
#[derive(Args)]
pub(crate) struct MemoryOrder {
    /// Steps run before the comparison (1,333: t = 1 s at scale 1; 0: from the lattice).
    #[arg(long, default_value_t = 1333)]
    steps: usize,
    /// Pairs of timed turns (each solver's turn is `turn` steps).
    #[arg(long, default_value_t = 20)]
    pairs: usize,
    /// Steps per turn.
    #[arg(long, default_value_t = 2)]
    turn: usize,
    /// Side of the sorting cells in units of the layout's coarse spacing.
    #[arg(long, default_value_t = 2.0)]
    cell: f64,
    /// MR mode.
    #[arg(long, default_value = "hybrid")]
    mode: Mode,
    /// Resolution scale of the band layout (1: 25,000 particles).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
}

/// A solver with the state of `from` (positions, spacing, velocity, pressure) in the order
/// `order` (a permutation of its particles).
fn reordered(from: &Solver, order: &[usize], o: &MemoryOrder) -> Result<Solver, String> {
    let particles = from.particles();
    let (x, y, spacing) = (particles.x(), particles.y(), particles.spacing());
    let positions: Vec<f64> = order.iter().flat_map(|&i| [x[i], y[i]]).collect();
    let spacing: Vec<f64> = order.iter().map(|&i| spacing[i]).collect();
    let mut set = ParticleSet::new();
    set.add(&positions, &spacing).map_err(|e| e.to_string())?;
    let mut solver = TaylorGreen::RE_1E6
        .solver(&set)
        .map_err(|e| e.to_string())?;
    configure(&mut solver, o.mode.into(), o.threads, None)?;
    let u = from.velocity();
    let velocity: Vec<f64> = order.iter().flat_map(|&i| [u[0][i], u[1][i]]).collect();
    solver.set_velocity(&velocity).map_err(|e| e.to_string())?;
    let p = from.pressure();
    let pressure: Vec<f64> = order.iter().map(|&i| p[i]).collect();
    solver.set_pressure(&pressure).map_err(|e| e.to_string())?;
    Ok(solver)
}

/// Runs the comparison and prints the two step costs and their ratios.
pub(crate) fn run(o: MemoryOrder) -> Result<(), String> {
    if !(o.cell.is_finite() && o.cell > 0.0) || o.pairs == 0 || o.turn == 0 {
        return Err("--cell must be positive, --pairs and --turn at least 1".into());
    }
    let (set, d_min) = taylor_green_particles(o.scale, 0);
    let mut case = taylor_green_case(&set, d_min, o.mode.into(), o.threads, None)?;
    let started = Instant::now();
    for _ in 0..o.steps {
        case.solver.step(case.dt).map_err(|e| e.to_string())?;
    }
    println!(
        "{} particles, {} mode, {} threads: {} steps (t = {:.3} s) in {:.1} s",
        set.len(),
        case.solver.mode().name(),
        o.threads,
        o.steps,
        case.solver.time(),
        started.elapsed().as_secs_f64()
    );
    // Row-major cells of the unit square (the periodic box), a particle's position wrapped.
    let coarse = 0.01 / o.scale;
    let side = o.cell * coarse;
    let cells = (1.0 / side).ceil() as usize;
    let particles = case.solver.particles();
    let cell_of = |i: usize| {
        let at = |v: f64| ((v.rem_euclid(1.0) / side) as usize).min(cells - 1);
        at(particles.y()[i]) * cells + at(particles.x()[i])
    };
    let as_run: Vec<usize> = (0..set.len()).collect();
    let mut sorted = as_run.clone();
    sorted.sort_by_key(|&i| (cell_of(i), i));
    let mut solvers = [
        ("as run", reordered(&case.solver, &as_run, &o)?),
        ("cell order", reordered(&case.solver, &sorted, &o)?),
    ];
    for (_, solver) in solvers.iter_mut() {
        for _ in 0..3 {
            solver.step(case.dt).map_err(|e| e.to_string())?;
        }
    }
    let mut seconds = [0.0f64; 2];
    let mut ratios = Vec::with_capacity(o.pairs);
    for _ in 0..o.pairs {
        let mut turn = [0.0f64; 2];
        for (k, (_, solver)) in solvers.iter_mut().enumerate() {
            let t0 = Instant::now();
            for _ in 0..o.turn {
                solver.step(case.dt).map_err(|e| e.to_string())?;
            }
            turn[k] = t0.elapsed().as_secs_f64();
            seconds[k] += turn[k];
        }
        ratios.push(turn[1] / turn[0]);
    }
    let (median, _, _) = median_min_max(&ratios);
    ratios.sort_by(|a, b| a.total_cmp(b));
    let quartile = |q: f64| ratios[((ratios.len() - 1) as f64 * q).round() as usize];
    let steps = (o.pairs * o.turn) as f64;
    for (k, (name, solver)) in solvers.iter().enumerate() {
        println!(
            "{name:<10} {:8.2} ms per step, {} PPE iterations in all",
            1e3 * seconds[k] / steps,
            solver.stats().total_ppe_iterations
        );
    }
    println!(
        "cell order / as run: total {:.3}, per-turn median {:.3} (quartiles {:.3}-{:.3})",
        seconds[1] / seconds[0],
        median,
        quartile(0.25),
        quartile(0.75)
    );
    Ok(())
}
