//! Long-run stability of the Taylor-Green vortex (development aid and reproducible study).
//!
//! ```text
//! cargo run --release --example stability_study -- MODE SCALE T_END A A_OWN GLOBAL [THREADS [GAMMA [BETA]]]
//! ```
//! MODE fixed|variable|hybrid; A the shifting coefficient; A_OWN the own-scale coefficient;
//! GLOBAL 1 to use the set's largest speed in D = A h |u| dt. Prints the figures of merit every
//! 0.25 s and where the run stops.

use mrisph::layout::band_layout;
use mrisph::taylor_green::TaylorGreen;
use mrisph::{MrMode, ParticleSet};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |k: usize, default: &str| args.get(k).cloned().unwrap_or(default.into());
    let mode = match get(0, "hybrid").as_str() {
        "fixed" => MrMode::Fixed,
        "variable" => MrMode::Variable,
        _ => MrMode::Hybrid,
    };
    let num = |k: usize, d: &str| get(k, d).parse::<f64>().expect("number");
    let (scale, t_end, a, a_own, global) = (
        num(1, "0.4"),
        num(2, "2"),
        num(3, "2"),
        num(4, "1"),
        num(5, "0") != 0.0,
    );
    let threads = num(6, "2") as usize;
    let (gamma, beta) = (num(7, "0.5"), num(8, "0.9"));
    let (correct, cfl) = (num(9, "1") != 0.0, num(10, "0.15"));
    let (d_large, d_small) = (0.01 / scale, 0.005 / scale);
    let (pos, spacing) = band_layout(d_large, d_small, 0.0);
    let mut particles = ParticleSet::new();
    particles.add(&pos, &spacing).expect("layout");
    let tg = TaylorGreen::RE_1E6;
    let mut solver = tg.solver(&particles).expect("solver");
    solver.set_mode(mode);
    let mut st = *solver.settings();
    st.shifting.coefficient = a;
    st.shifting.own_scale_coefficient = a_own;
    st.shifting.global_speed = global;
    st.shifting.separation_coefficient = gamma;
    st.shifting.separation_threshold = beta;
    st.shifting.correct_velocity = correct;
    st.hyperviscosity = num(11, "0");
    solver.set_settings(st).expect("settings");
    let dt = cfl * d_small;
    let steps = (t_end / dt).round() as usize;
    let every = (0.25 / dt).round() as usize;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    println!(
        "{mode:?} scale {scale} A {a} A_own {a_own} global {global}: {} particles",
        particles.len()
    );
    pool.install(|| {
        for k in 1..=steps {
            if let Err(e) = solver.step(dt) {
                println!("  stopped at t = {:.3}: {e}", solver.time());
                break;
            }
            if k % every == 0 || k == steps {
                let f = tg.figures(&solver, 2.0 * 1.3 * d_large);
                println!(
                    "  t = {:.3}: Ek {:.5} vel {:.3e} p {:.3e} band {:.3e} PPE it {} fallbacks {}",
                    solver.time(),
                    f.energy_ratio,
                    f.velocity_error,
                    f.pressure_error,
                    f.band_pressure_error,
                    solver.stats().last_ppe_iterations,
                    solver.stats().last_fallbacks
                );
            }
        }
    });
}
