//! The hybrid mode's shifting study (README, "The hybrid mode's particle shifting"): runs the
//! Taylor-Green vortex at Re = 1e6 with each shifting variant and prints the figures of merit.
//!
//! ```text
//! cargo run --release --example shifting_study -- [scale] [t_end] [threads]
//! ```
//! Defaults: scale 0.4 (4,000 particles), t_end 1 s, 2 threads.

use mrisph::layout::band_layout;
use mrisph::solver::SolverSettings;
use mrisph::taylor_green::TaylorGreen;
use mrisph::{MrMode, ParticleSet, SmoothingRule};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numeric arguments: scale t_end threads"))
        .collect();
    let scale = args.first().copied().unwrap_or(0.4);
    let t_end = args.get(1).copied().unwrap_or(1.0);
    let threads = args.get(2).copied().unwrap_or(2.0) as usize;
    let (d_large, d_small) = (0.01 / scale, 0.005 / scale);
    let (pos, spacing) = band_layout(d_large, d_small, 0.0);
    let mut particles = ParticleSet::new();
    particles.add(&pos, &spacing).expect("valid layout");
    let tg = TaylorGreen::RE_1E6;
    let dt = 0.15 * d_small / tg.speed;
    let steps = (t_end / dt).round() as usize;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    // (name, shifting rule override, Fickian own-scale A_own, separation gamma)
    let variants: [(&str, Option<SmoothingRule>, f64, f64); 7] = [
        ("paper: shifting on h_large only", None, 0.0, 0.0),
        ("Fickian own scale A_own = 0.1", None, 0.1, 0.0),
        ("Fickian own scale A_own = 0.3", None, 0.3, 0.0),
        ("Fickian own scale A_own = 0.5", None, 0.5, 0.0),
        ("Fickian own scale A_own = 1", None, 1.0, 0.0),
        ("close-pair separation (default)", None, 0.0, 0.5),
        (
            "shifting on (h_i+h_j)/2 only",
            Some(SmoothingRule::PairMean),
            0.0,
            0.0,
        ),
    ];
    println!(
        "hybrid mode, {} particles, dt = {dt:.4e} s, {steps} steps to t = {t_end} s",
        particles.len()
    );
    println!(
        "{:<40} {:>10} {:>12} {:>12} {:>12} {:>12}",
        "variant", "t reached", "Ek ratio", "velocity", "pressure", "band p"
    );
    for (name, rule, own, separation) in variants {
        let mut solver = tg.solver(&particles).expect("solver");
        solver.set_mode(MrMode::Hybrid);
        let mut settings: SolverSettings = *solver.settings();
        settings.shifting.rule = rule;
        settings.shifting.own_scale_coefficient = own;
        settings.shifting.separation_coefficient = separation;
        solver.set_settings(settings).expect("settings");
        let mut failure = None;
        pool.install(|| {
            for _ in 0..steps {
                if let Err(e) = solver.step(dt) {
                    failure = Some(e);
                    break;
                }
            }
        });
        let f = tg.figures(&solver, 2.0 * 1.3 * d_large);
        println!(
            "{name:<40} {:>10.4} {:>12.5} {:>12.3e} {:>12.3e} {:>12.3e}{}",
            solver.time(),
            f.energy_ratio,
            f.velocity_error,
            f.pressure_error,
            f.band_pressure_error,
            failure.map_or(String::new(), |e| format!("  FAILED: {e}"))
        );
    }
}
