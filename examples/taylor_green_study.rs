//! The Taylor-Green vortex at Re = 1e6 with any settings, for studies (docs/taylor_green.md and
//! the README's tables name the command of each row).
//!
//! ```text
//! cargo run --release --example taylor_green_study -- [--mode fixed|variable|hybrid]
//!     [--scale S] [--t-end T] [--threads N] [--cfl C] [--every DT] [--set NAME=VALUE ...]
//! ```
//!
//! Defaults: hybrid, scale 0.4 (4,000 particles), t_end 1 s, 2 threads, dt = C d_small / U with
//! C = 0.15, figures every 0.25 s. `--set` takes any parameter of the settings table by its
//! name without the `MRISPH_PARAM_` prefix, e.g. `--set HYPERVISCOSITY=0`
//! `--set SHIFTING_SMOOTHING=2`. Prints E_k/E_k,exact, the velocity and pressure relative L2
//! errors and the band pressure error at each report time, and where the run stops if a step
//! fails.

use mrisph::layout::band_layout;
use mrisph::step::PARAMETERS;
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
        "{:>8} {:>10} {:>11} {:>11} {:>11}",
        "t", "E_k ratio", "velocity", "pressure", "band"
    );
    let band = 2.0 * 1.3 * d_large;
    for k in 1..=steps {
        if let Err(e) = solver.step(dt) {
            println!("stopped at t = {:.4} s (step {k}): {e}", solver.time());
            // A refused step is a failed run: exit status 1 (usage and set-up errors give 2).
            std::process::exit(1);
        }
        if k % report == 0 || k == steps {
            let f = tg.figures(&solver, band);
            println!(
                "{:>8.4} {:>10.5} {:>11.3e} {:>11.3e} {:>11.3e}",
                solver.time(),
                f.energy_ratio,
                f.velocity_error,
                f.pressure_error,
                f.band_pressure_error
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
    Ok(())
}
