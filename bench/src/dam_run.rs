//! The `dam-run` command: the dam break from rest to a time T, with the time step that
//! `Solver::suggest_dt` gives each step (as the wall-cases driver steps it), the uniform layout
//! at the fine spacing against the MR layout in each mode, one after the other in one run. The
//! measure is the wall time of the whole run and the surge front along the way, so that the MR
//! runs are compared with the uniform one over the same physical time and the same flow (a
//! fixed number of steps from rest times the still column, whose PPE is easier than the
//! spreading flow's).

use std::time::Instant;

use mrisph::cases::dam_break::{self, KOSHIZUKA_OKA, MARTIN_MOYCE};
use mrisph::cases::Layout;
use mrisph::step::PhaseTimes;
use mrisph::{Error, MrMode};

use crate::measure::configure;
use crate::report::write_json;

/// The surge front is sampled at T = 0.5, 1.0, ... up to the end.
const SAMPLE_EVERY: f64 = 0.5;

/// How the runs are stepped.
pub struct Options {
    /// Coarse spacings per column width; the fine spacing is half.
    pub n: usize,
    /// End of each run, in T = t sqrt(2 g / a).
    pub t_end: f64,
    /// CFL number of the suggested step.
    pub cfl: f64,
    /// Worker threads.
    pub threads: usize,
    /// MR modes of the MR layout.
    pub modes: Vec<MrMode>,
}

/// One run's outcome.
struct DamRun {
    label: String,
    particles: usize,
    seconds: f64,
    steps: u64,
    halved: u64,
    ppe_iterations: u64,
    times: PhaseTimes,
    /// (T, Z/a) after every step, from (0, Z/a at rest).
    series: Vec<(f64, f64)>,
    /// Z/a at T = SAMPLE_EVERY, 2 SAMPLE_EVERY, ... (interpolated between steps).
    fronts: Vec<f64>,
    /// Why the run stopped before t_end, if it did.
    stopped: Option<String>,
}

/// Runs one configuration to `o.t_end`: suggested step, a step the CFL guard refuses retried
/// with half the step up to three times (the driver's rule).
fn run_one(o: &Options, layout: Layout, mode: MrMode) -> Result<DamRun, String> {
    let n = if layout == Layout::Uniform {
        2 * o.n
    } else {
        o.n
    };
    let setup = dam_break::case(n, layout).map_err(|e| e.to_string())?;
    let mut solver = setup.solver(mode, o.threads).map_err(|e| e.to_string())?;
    configure(&mut solver, mode, o.threads, None)?;
    let unit = dam_break::time_unit();
    let mut run = DamRun {
        label: format!("dam {} {}", layout_name(layout), mode.name()),
        particles: solver.len(),
        seconds: 0.0,
        steps: 0,
        halved: 0,
        ppe_iterations: 0,
        times: PhaseTimes::default(),
        series: vec![(0.0, dam_break::front(&solver) / dam_break::WIDTH)],
        fronts: Vec::new(),
        stopped: None,
    };
    let clock = Instant::now();
    while solver.time() / unit < o.t_end {
        let mut dt = match solver.suggest_dt(o.cfl) {
            Ok(dt) => dt,
            Err(e) => {
                run.stopped = Some(e.to_string());
                break;
            }
        };
        let mut result = solver.step(dt);
        for _ in 0..3 {
            if !matches!(result, Err(Error::TimeStepTooLarge { .. })) {
                break;
            }
            dt *= 0.5;
            run.halved += 1;
            result = solver.step(dt);
        }
        if let Err(e) = result {
            run.stopped = Some(format!("at T = {:.3}: {e}", solver.time() / unit));
            break;
        }
        // The front is read between steps, outside the solver's phases, as the driver does;
        // it is a cheap pass over the particles and counted in the wall time of both runs.
        run.series.push((
            solver.time() / unit,
            dam_break::front(&solver) / dam_break::WIDTH,
        ));
    }
    run.seconds = clock.elapsed().as_secs_f64();
    run.fronts = (1..)
        .map(|k| k as f64 * SAMPLE_EVERY)
        .take_while(|&ts| ts <= o.t_end + 1e-12)
        .map_while(|ts| dam_break::interpolate(&run.series, ts))
        .collect();
    let stats = solver.stats();
    run.steps = stats.steps;
    run.ppe_iterations = stats.total_ppe_iterations;
    run.times = stats.times;
    Ok(run)
}

/// The largest |difference| (signed) of a run's front against the experiments' points within
/// 0.5 <= T <= 3 that the run reached, by linear interpolation between its steps (as the
/// wall-cases driver compares them).
fn worst_against(series: &[(f64, f64)], data: &[(f64, f64)]) -> Option<f64> {
    data.iter()
        .filter(|&&(t, _)| (0.5..=3.0).contains(&t))
        .filter_map(|&(t, z)| dam_break::interpolate(series, t).map(|zi| zi / z - 1.0))
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
}

/// The dam break to `o.t_end` in the uniform layout and the MR layout in each mode; prints the
/// table and the MR/uniform ratios of the wall time, writes JSON when asked. An error when a run
/// failed to start or stopped early (after printing the others).
pub fn dam_run(o: &Options, json: Option<&str>) -> Result<(), String> {
    let mut configs = vec![(Layout::Uniform, MrMode::Hybrid)];
    configs.extend(o.modes.iter().map(|&m| (Layout::MultiResolution, m)));
    let mut runs = Vec::new();
    for (layout, mode) in configs {
        match run_one(o, layout, mode) {
            Ok(r) => runs.push(r),
            Err(e) => {
                println!("dam {} {}: FAILED: {e}", layout_name(layout), mode.name());
            }
        }
    }
    println!(
        "\nDam break from rest to T = {}, suggested dt (CFL {}), {} thread(s), coarse spacing a/{}",
        o.t_end, o.cfl, o.threads, o.n
    );
    println!(
        "{:<24} {:>9} {:>9} {:>7} {:>7} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "configuration",
        "particles",
        "seconds",
        "steps",
        "halved",
        "ms/step",
        "its",
        "PPE bld",
        "PPE slv",
        "shift",
        "Z/a end"
    );
    for r in &runs {
        let steps = r.steps.max(1) as f64;
        println!(
            "{:<24} {:>9} {:>9.2} {:>7} {:>7} {:>9.2} {:>8.1} {:>8.2} {:>8.2} {:>8.2} {:>8.3}",
            r.label,
            r.particles,
            r.seconds,
            r.steps,
            r.halved,
            r.seconds * 1e3 / steps,
            r.ppe_iterations as f64 / steps,
            r.times.ppe_build,
            r.times.ppe_solve,
            r.times.shifting,
            r.fronts.last().copied().unwrap_or(f64::NAN),
        );
        if let Some(why) = &r.stopped {
            println!("  {} stopped {why}", r.label);
        }
    }
    println!("(seconds: wall time of the run; PPE bld, PPE slv, shift: seconds in those phases)");
    let uniform = runs.first().filter(|r| r.label.starts_with("dam uniform"));
    let mut ratios = Vec::new();
    if let Some(u) = uniform {
        for r in &runs[1..] {
            let compared = r.fronts.len().min(u.fronts.len());
            let worst = (0..compared)
                .map(|k| r.fronts[k] / u.fronts[k] - 1.0)
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(f64::NAN);
            let ratio = r.seconds / u.seconds;
            println!(
                "{}: wall time {:.3}x the uniform fine run's; front within {:+.1} % of it \
                 (T = {SAMPLE_EVERY}, {}, ..., {})",
                r.label,
                ratio,
                100.0 * worst,
                2.0 * SAMPLE_EVERY,
                compared as f64 * SAMPLE_EVERY
            );
            ratios.push((r.label.clone(), ratio, worst));
        }
    }
    for r in &runs {
        if let (Some(ko), Some(mm)) = (
            worst_against(&r.series, &KOSHIZUKA_OKA),
            worst_against(&r.series, &MARTIN_MOYCE),
        ) {
            println!(
                "{}: worst front difference (0.5 <= T <= 3) {:+.1} % against Koshizuka-Oka, \
                 {:+.1} % against Martin-Moyce",
                r.label,
                100.0 * ko,
                100.0 * mm
            );
        }
    }
    if let Some(path) = json {
        let report = serde_json::json!({
            "command": "dam-run",
            "t_end": o.t_end,
            "cfl": o.cfl,
            "threads": o.threads,
            "coarse_spacings_per_width": o.n,
            "front_sampled_every_T": SAMPLE_EVERY,
            "runs": runs.iter().map(|r| serde_json::json!({
                "label": r.label,
                "particles": r.particles,
                "wall_seconds": r.seconds,
                "steps": r.steps,
                "halved_steps": r.halved,
                "ppe_iterations": r.ppe_iterations,
                "seconds": {
                    "prediction": r.times.prediction,
                    "ppe_build": r.times.ppe_build,
                    "ppe_solve": r.times.ppe_solve,
                    "pressure_gradient": r.times.pressure_gradient,
                    "shifting": r.times.shifting,
                },
                "front_over_a": r.fronts,
                "stopped": r.stopped,
            })).collect::<Vec<_>>(),
            "against_uniform": ratios.iter().map(|(label, ratio, worst)| serde_json::json!({
                "label": label, "wall_time_ratio": ratio, "worst_front_difference": worst,
            })).collect::<Vec<_>>(),
        });
        write_json(path, &report)?;
    }
    let stopped: Vec<&str> = runs
        .iter()
        .filter(|r| r.stopped.is_some())
        .map(|r| r.label.as_str())
        .collect();
    if stopped.is_empty() && runs.len() == o.modes.len() + 1 {
        Ok(())
    } else {
        Err(format!(
            "runs that failed or stopped early: {}",
            if stopped.is_empty() {
                "see above".to_string()
            } else {
                stopped.join(", ")
            }
        ))
    }
}

fn layout_name(layout: Layout) -> &'static str {
    if layout == Layout::Uniform {
        "uniform fine"
    } else {
        "MR"
    }
}
