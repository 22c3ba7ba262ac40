//! `mrisph-bench work-precision`: the Taylor-Green vortex run to a time at several resolutions,
//! error against the computer time it took (docs/performance.md, "Accuracy per second").

use std::time::Instant;

use clap::Args;
use mrisph::cases::taylor_green::TaylorGreen;
use mrisph::MrMode;

use crate::measure::{taylor_green_case, taylor_green_particles};
use crate::report::write_json;
use crate::Mode;

/// Options of `work-precision`.
#[derive(Args)]
pub(crate) struct WorkPrecision {
    /// Resolution scales of the band layout (1: 25,000 particles, fine spacing 0.005).
    #[arg(long, value_delimiter = ',', default_values_t = [0.5, 0.71, 1.0])]
    scales: Vec<f64>,
    /// MR modes on the band layout.
    #[arg(long, value_delimiter = ',', default_values = ["fixed", "variable", "hybrid"])]
    modes: Vec<Mode>,
    /// Also run the uniform lattice at each scale's fine spacing (every mode is the same there).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    uniform: bool,
    /// End time in seconds.
    #[arg(long, default_value_t = 0.5)]
    t_end: f64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// The JSON report.
    #[arg(long)]
    json: Option<String>,
}

/// Runs every configuration to `t_end` (the last step shortened to land on it) and prints the
/// errors with the wall time of the steps.
pub(crate) fn run(o: WorkPrecision) -> Result<(), String> {
    let mut configs: Vec<(String, f64, usize, MrMode)> = Vec::new();
    for &scale in &o.scales {
        for &m in &o.modes {
            let mode: MrMode = m.into();
            configs.push((format!("band {} {scale}", mode.name()), scale, 0, mode));
        }
        if o.uniform {
            // The band layout's fine spacing is 0.005 / scale.
            let side = (200.0 * scale).round() as usize;
            configs.push((format!("uniform {scale}"), scale, side, MrMode::Hybrid));
        }
    }
    println!(
        "{:<22} {:>9} {:>6} {:>10} {:>11} {:>11} {:>9}",
        "configuration", "particles", "steps", "seconds", "p rel L2", "u rel L2", "Ek ratio"
    );
    let mut rows = Vec::new();
    for (label, scale, side, mode) in configs {
        let (set, d_min) = taylor_green_particles(scale, side);
        let mut case = taylor_green_case(&set, d_min, mode, o.threads, None)?;
        let solver = &mut case.solver;
        let start = Instant::now();
        while solver.time() < o.t_end - 1e-12 {
            let dt = case.dt.min(o.t_end - solver.time());
            solver
                .step(dt)
                .map_err(|e| format!("{label}: step {}: {e}", solver.stats().steps + 1))?;
        }
        let seconds = start.elapsed().as_secs_f64();
        let f = TaylorGreen::RE_1E6.figures(solver, 0.02);
        println!(
            "{label:<22} {:>9} {:>6} {seconds:>10.2} {:>11.4e} {:>11.4e} {:>9.5}",
            set.len(),
            solver.stats().steps,
            f.pressure_error,
            f.velocity_error,
            f.energy_ratio
        );
        rows.push(serde_json::json!({
            "configuration": label,
            "layout": if side > 0 { "uniform" } else { "band" },
            "mode": mode.name(),
            "scale": scale,
            "particles": set.len(),
            "steps": solver.stats().steps,
            "seconds": seconds,
            "pressure_error": f.pressure_error,
            "velocity_error": f.velocity_error,
            "energy_ratio": f.energy_ratio,
            "band_pressure_error": f.band_pressure_error,
        }));
    }
    if let Some(path) = &o.json {
        let report = serde_json::json!({
            "command": "work-precision",
            "t_end": o.t_end,
            "threads": o.threads,
            "runs": rows,
        });
        write_json(path, &report)?;
    }
    Ok(())
}
