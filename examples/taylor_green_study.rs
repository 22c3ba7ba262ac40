//! The Taylor-Green vortex at Re = 1e6 with any settings, for studies (docs/taylor_green.md and
//! the README's tables name the command of each row).
//!
//! ```text
//! cargo run --release --example taylor_green_study -- [--mode fixed|variable|hybrid]
//!     [--scale S] [--t-end T] [--threads N] [--cfl C] [--every DT] [--set NAME=VALUE ...]
//! ```
//!
//! Defaults: hybrid, scale 0.4 (4,000 particles; 25 S must be a whole number), t_end 1 s, 2 threads, dt = C d_small / U with
//! C = 0.15, figures every 0.25 s. `--set` takes any parameter of the settings table by its
//! name without the `MRISPH_PARAM_` prefix, e.g. `--set HYPERVISCOSITY=0`
//! `--set SHIFTING_SMOOTHING=2`. Prints E_k/E_k,exact, the velocity and pressure relative L2
//! errors, the band pressure error and a disorder indicator (the fraction of fine and of coarse
//! particles with a neighbour closer than 0.8 of the pair's mean spacing) at each report time,
//! where the run stops if a step fails, and the kinetic-energy budget of the run.

use mrisph::layout::band_layout;
use mrisph::mr::{Smoothing, SmoothingRule};
use mrisph::neighbours::NeighbourList;
use mrisph::step::{Solver, PARAMETERS};
use mrisph::taylor_green::TaylorGreen;
use mrisph::{MrMode, ParticleSet};

fn main() {
    if let Err(e) = run() {
        eprintln!("taylor_green_study: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let (mut mode, mut scale, mut t_end, mut threads, mut cfl, mut every) =
        (MrMode::Hybrid, 0.4, 1.0, 2usize, 0.15, 0.25);
    let mut sets: Vec<(i32, f64, String)> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--help" || a == "-h" {
            println!(
                "taylor_green_study [--mode fixed|variable|hybrid] [--scale S] [--t-end T] \
                 [--threads N] [--cfl C] [--every DT] [--set NAME=VALUE ...]\n\
                 NAME: any MRISPH_PARAM_* parameter without its prefix, e.g. HYPERVISCOSITY"
            );
            return Ok(());
        }
        let v = args.next().ok_or_else(|| format!("{a} needs a value"))?;
        let num = |v: &str| v.parse::<f64>().map_err(|e| format!("{a} {v}: {e}"));
        match a.as_str() {
            "--mode" => {
                mode = MrMode::ALL
                    .into_iter()
                    .find(|m| m.name() == v)
                    .ok_or_else(|| format!("unknown mode {v}"))?
            }
            "--scale" => scale = num(&v)?,
            "--t-end" => t_end = num(&v)?,
            "--threads" => threads = num(&v)? as usize,
            "--cfl" => cfl = num(&v)?,
            "--every" => every = num(&v)?,
            "--set" => {
                let (name, value) = v
                    .split_once('=')
                    .ok_or_else(|| format!("--set {v}: expected NAME=VALUE"))?;
                let p = PARAMETERS
                    .iter()
                    .find(|p| p.name.eq_ignore_ascii_case(name))
                    .ok_or_else(|| format!("unknown parameter {name}"))?;
                sets.push((p.code, num(value)?, format!("{}={value}", p.name)));
            }
            other => return Err(format!("unknown option {other}")),
        }
    }
    // The band edges y = 0.25 and 0.75 must fall on lattice lines of both spacings.
    let lines = 25.0 * scale;
    if !(scale > 0.0 && (lines - lines.round()).abs() < 1e-9) {
        return Err(format!(
            "--scale {scale}: 25 S must be a whole number (e.g. 0.4, 0.52, 0.72, 1, 1.4)"
        ));
    }
    let (d_large, d_small) = (0.01 / scale, 0.005 / scale);
    let (pos, spacing) = band_layout(d_large, d_small, 0.0);
    let mut particles = ParticleSet::new();
    particles.add(&pos, &spacing).map_err(|e| e.to_string())?;
    let tg = TaylorGreen::RE_1E6;
    let mut solver = tg.solver(&particles).map_err(|e| e.to_string())?;
    solver.set_mode(mode);
    solver.set_threads(threads).map_err(|e| e.to_string())?;
    for (code, value, _) in &sets {
        solver
            .set_parameter(*code, *value)
            .map_err(|e| e.to_string())?;
    }
    let dt = cfl * d_small / tg.speed;
    let steps = (t_end / dt).round() as usize;
    let report = ((every / dt).round() as usize).max(1);
    let settings: Vec<&str> = sets.iter().map(|s| s.2.as_str()).collect();
    println!(
        "{} mode, scale {scale} ({} particles), dt = {dt:.4e} s, settings: {}",
        mode.name(),
        particles.len(),
        if settings.is_empty() {
            "defaults".to_string()
        } else {
            settings.join(" ")
        }
    );
    println!(
        "{:>8} {:>10} {:>11} {:>11} {:>11} {:>9} {:>9}",
        "t", "E_k ratio", "velocity", "pressure", "band", "close f", "close c"
    );
    let mut neighbours = NeighbourList::new();
    let band = 2.0 * 1.3 * d_large;
    let energy_start = kinetic_energy(&solver);
    for k in 1..=steps {
        if let Err(e) = solver.step(dt) {
            println!("stopped at t = {:.4} s (step {k}): {e}", solver.time());
            print_energy_budget(&solver, energy_start);
            // A refused step is a failed run: exit status 1 (usage and set-up errors give 2).
            std::process::exit(1);
        }
        if k % report == 0 || k == steps {
            let f = tg.figures(&solver, band);
            let [fine, coarse] = close_fractions(&solver, d_small, &mut neighbours)?;
            println!(
                "{:>8.4} {:>10.5} {:>11.3e} {:>11.3e} {:>11.3e} {:>8.2}% {:>8.2}%",
                solver.time(),
                f.energy_ratio,
                f.velocity_error,
                f.pressure_error,
                f.band_pressure_error,
                100.0 * fine,
                100.0 * coarse
            );
        }
    }
    let st = solver.stats();
    println!(
        "completed to t = {:.4} s: {} steps, {:.1} PPE iterations per step, {} stencil fallbacks in all",
        solver.time(),
        st.steps,
        st.total_ppe_iterations as f64 / st.steps.max(1) as f64,
        st.total_fallbacks
    );
    print_energy_budget(&solver, energy_start);
    Ok(())
}

/// The fluid's kinetic energy sum_i rho0 V_i |u_i|^2 / 2 (V_i = d_i^2), as the solver's budget
/// counts it.
fn kinetic_energy(solver: &Solver) -> f64 {
    let (u, v) = (&solver.velocity()[0], &solver.velocity()[1]);
    let d = solver.particles().spacing();
    let sum: f64 = (0..u.len())
        .map(|i| d[i] * d[i] * (u[i] * u[i] + v[i] * v[i]))
        .sum();
    0.5 * solver.settings().density * sum
}

/// The kinetic-energy budget of the run (docs/taylor_green.md): each part's change over the
/// run per second of simulated time, as a fraction of the initial kinetic energy.
fn print_energy_budget(solver: &Solver, energy_start: f64) {
    let e = solver.stats().energy;
    let per_second = 1.0 / (solver.time().max(f64::MIN_POSITIVE) * energy_start);
    println!(
        "energy budget, change per second / E_k(0): prediction {:+.3e}, projection {:+.3e}, \
         filter {:+.3e}, shifting {:+.3e}, total {:+.3e} (measured {:+.3e})",
        e.prediction * per_second,
        e.projection * per_second,
        e.filter * per_second,
        e.shifting * per_second,
        e.total() * per_second,
        (kinetic_energy(solver) - energy_start) * per_second
    );
}

/// The fractions of fine (spacing `d_small`) and of coarse particles that have a neighbour
/// closer than 0.8 of the pair's mean spacing (d_i + d_j)/2.
fn close_fractions(
    solver: &Solver,
    d_small: f64,
    neighbours: &mut NeighbourList,
) -> Result<[f64; 2], String> {
    let particles = solver.particles();
    let smoothing = Smoothing::new(particles.spacing(), 1.0).map_err(|e| e.to_string())?;
    neighbours
        .build(particles, &smoothing, SmoothingRule::PairMean)
        .map_err(|e| e.to_string())?;
    let (mut close, mut count) = ([0usize; 2], [0usize; 2]);
    for (i, &d) in particles.spacing().iter().enumerate() {
        let group = usize::from(d > 1.5 * d_small);
        count[group] += 1;
        if neighbours
            .of(i)
            .iter()
            .any(|nb| nb.r < 0.4 * (d + particles.spacing()[nb.j]))
        {
            close[group] += 1;
        }
    }
    Ok([0, 1].map(|g| close[g] as f64 / count[g].max(1) as f64))
}
