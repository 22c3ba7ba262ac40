//! The `dam-run` command: the dam break from rest to a time T, stepped as the wall-cases
//! driver steps it, with the library's stepping loop (`Solver::advance` with the default
//! `AdvancePolicy` at the given CFL: `Solver::suggest_dt` each step, a step the CFL guard
//! refuses retried with half the step up to three times, a run whose suggested step falls below
//! 1e-3 of the first stopped as blown up, the last step landing on T; fluid allowed 5 box sizes
//! beyond the walls), the uniform layout at the
//! fine spacing against the MR layout in each mode (and, with `--graded-walls`, the MR layout
//! with walls of two spacings in each mode), one after the other in one process. The
//! measure is the wall time of the whole run and the surge front along the way, so that the MR
//! runs are compared with the uniform one over the same physical time and the same flow (a
//! fixed number of steps from rest times the still column, whose PPE is easier than the
//! spreading flow's).

use std::time::Instant;

use mrisph::cases::dam_break::{self, KOSHIZUKA_OKA, MARTIN_MOYCE};
use mrisph::cases::Layout;
use std::ops::ControlFlow;

use mrisph::step::{AdvancePolicy, PhaseTimes, StopReason};
use mrisph::MrMode;

use crate::measure::configure;
use crate::report::write_json;

/// The surge front is compared with the uniform run's at T = 0.5, 1.0, ... up to the end.
const SAMPLE_EVERY: f64 = 0.5;
/// The dense comparison of the fronts: every DENSE_EVERY in T between the first and the last
/// common sample (where a thin tip's last particles part from the front and join it again,
/// the fronts can differ more between the samples than at them).
const DENSE_EVERY: f64 = 0.01;

/// The experiments are compared within 0.5 <= T <= 3 (the window).
const COMPARED: (f64, f64) = (0.5, 3.0);

/// The driver's margin: the run-up jet rises far above the tank's walls.
const DOMAIN_MARGIN: f64 = 5.0;

/// How the runs are stepped.
pub struct Options {
    /// Coarse spacings per column width (even); the fine spacing is half.
    pub n: usize,
    /// End of each run, in T = t sqrt(2 g / a).
    pub t_end: f64,
    /// CFL number of the suggested step, in (0, 1].
    pub cfl: f64,
    /// Worker threads.
    pub threads: usize,
    /// MR modes of the MR layout.
    pub modes: Vec<MrMode>,
    /// Also run the MR layout with walls of two spacings
    /// (`mrisph::cases::dam_break::case_with_graded_walls`) in each mode.
    pub graded_walls: bool,
    /// Run only the uniform layout (a reference for the runs of other processes).
    pub uniform_only: bool,
}

/// The walls of a run's layout.
#[derive(Clone, Copy, PartialEq)]
enum Walls {
    /// Walls of the fine spacing throughout (the case's layout).
    Fine,
    /// A fine skin of two layers backed by coarse layers.
    Graded,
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
    /// Z/a every DENSE_EVERY from T = SAMPLE_EVERY on, as far as the run reached.
    fronts_dense: Vec<f64>,
    /// Why the run stopped before t_end, if it did.
    stopped: Option<String>,
}

impl DamRun {
    /// T reached.
    fn reached(&self) -> f64 {
        self.series.last().map_or(0.0, |s| s.0)
    }

    /// Z/a at the last step.
    fn last_front(&self) -> f64 {
        self.series.last().map_or(f64::NAN, |s| s.1)
    }
}

/// The label of a configuration.
fn label(layout: Layout, walls: Walls, mode: MrMode) -> String {
    let kind = match (layout, walls) {
        (Layout::Uniform, _) => "uniform fine",
        (_, Walls::Fine) => "MR",
        (_, Walls::Graded) => "MR graded",
    };
    format!("dam {kind} {}", mode.name())
}

/// Runs one configuration to `o.t_end` (module documentation).
fn run_one(o: &Options, layout: Layout, walls: Walls, mode: MrMode) -> Result<DamRun, String> {
    let setup = match (layout, walls) {
        (Layout::Uniform, _) => dam_break::case(2 * o.n, layout),
        (_, Walls::Fine) => dam_break::case(o.n, layout),
        (_, Walls::Graded) => dam_break::case_with_graded_walls(o.n),
    }
    .map_err(|e| e.to_string())?;
    let mut solver = setup.solver(mode, o.threads).map_err(|e| e.to_string())?;
    configure(&mut solver, mode, o.threads, None)?;
    let mut settings = *solver.settings();
    settings.domain_margin = DOMAIN_MARGIN;
    solver.set_settings(settings).map_err(|e| e.to_string())?;
    let unit = dam_break::time_unit();
    let mut run = DamRun {
        label: label(layout, walls, mode),
        particles: solver.len(),
        seconds: 0.0,
        steps: 0,
        halved: 0,
        ppe_iterations: 0,
        times: PhaseTimes::default(),
        series: vec![(0.0, dam_break::front(&solver) / dam_break::WIDTH)],
        fronts: Vec::new(),
        fronts_dense: Vec::new(),
        stopped: None,
    };
    // The library's policy, its defaults (as the driver's): a suggested step below 1e-3 of the
    // first ends the run as blown up (the fastest water moves about 15 m/s; a step a thousand
    // times smaller means a particle hundreds of times faster, and the run would crawl on for
    // hours).
    let mut policy = AdvancePolicy::default();
    policy.cfl = o.cfl;
    let clock = Instant::now();
    // The front is read between steps, outside the solver's phases, as the driver does; it is
    // a cheap pass over the particles and counted in the wall time of every run.
    let series = &mut run.series;
    let outcome = solver.advance(o.t_end * unit, &policy, |s| {
        series.push((s.time() / unit, dam_break::front(s) / dam_break::WIDTH));
        ControlFlow::Continue(())
    });
    match outcome {
        Ok(report) => {
            run.halved = report.retries;
            if report.stop == StopReason::BlownUp {
                run.stopped = Some(format!(
                    "at T = {:.3}: the suggested step fell to {:.3e} s, below {:e} of the first \
                     ({:.3e} s): the flow has blown up",
                    report.time / unit,
                    report.suggested_dt,
                    policy.blow_up_fraction,
                    report.reference_dt
                ));
            }
        }
        Err(e) => {
            run.halved = e.report.retries;
            run.stopped = Some(format!("at T = {:.3}: {}", e.report.time / unit, e.error));
        }
    }
    run.seconds = clock.elapsed().as_secs_f64();
    run.fronts = (1..)
        .map(|k| k as f64 * SAMPLE_EVERY)
        .take_while(|&ts| ts <= o.t_end + 1e-12)
        .map_while(|ts| dam_break::interpolate(&run.series, ts))
        .collect();
    run.fronts_dense = (0..)
        .map(|k| SAMPLE_EVERY + k as f64 * DENSE_EVERY)
        .take_while(|&ts| ts <= o.t_end + 1e-12)
        .map_while(|ts| dam_break::interpolate(&run.series, ts))
        .collect();
    let stats = solver.stats();
    run.steps = stats.steps;
    run.ppe_iterations = stats.total_ppe_iterations;
    run.times = stats.times;
    Ok(run)
}

/// The largest |difference| (signed) of a run's front against an experiment's points within
/// COMPARED that the run reached, by linear interpolation between its steps (as the wall-cases
/// driver compares them); None when no point was reached.
fn worst_against(series: &[(f64, f64)], data: &[(f64, f64)]) -> Option<f64> {
    data.iter()
        .filter(|&&(t, _)| (COMPARED.0..=COMPARED.1).contains(&t))
        .filter_map(|&(t, z)| dam_break::interpolate(series, t).map(|zi| zi / z - 1.0))
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
}

/// An MR run against the uniform one: the wall-time ratio (when both reached the end) and the
/// largest |front difference| (signed) at the samples both reached, with how many, and every
/// DENSE_EVERY between them.
struct Against {
    label: String,
    ratio: Option<f64>,
    worst: Option<f64>,
    samples: usize,
    worst_dense: Option<f64>,
}

fn against(run: &DamRun, uniform: &DamRun) -> Against {
    let samples = run.fronts.len().min(uniform.fronts.len());
    let worst = (0..samples)
        .map(|k| run.fronts[k] / uniform.fronts[k] - 1.0)
        .max_by(|a, b| a.abs().total_cmp(&b.abs()));
    // Every DENSE_EVERY from the first common sample to the last (none without one).
    let worst_dense = if samples == 0 {
        None
    } else {
        let steps = ((samples - 1) as f64 * SAMPLE_EVERY / DENSE_EVERY).round() as usize;
        (0..=steps)
            .map(|k| SAMPLE_EVERY + k as f64 * DENSE_EVERY)
            .filter_map(|t| {
                let m = dam_break::interpolate(&run.series, t)?;
                let u = dam_break::interpolate(&uniform.series, t)?;
                Some(m / u - 1.0)
            })
            .max_by(|a, b| a.abs().total_cmp(&b.abs()))
    };
    let both_finished = run.stopped.is_none() && uniform.stopped.is_none();
    Against {
        label: run.label.clone(),
        ratio: both_finished.then(|| run.seconds / uniform.seconds),
        worst,
        samples,
        worst_dense,
    }
}

/// The dam break to `o.t_end` in the uniform layout and (unless `o.uniform_only`) the MR
/// layout in each mode (with `o.graded_walls`, also with walls of two spacings); prints a line as each run ends, then the
/// table, the MR/uniform ratios (and graded/fine-walled ones) and the fronts against the
/// experiments; writes JSON when asked. An error when a run failed to start or stopped early
/// (after printing and writing the others).
pub fn dam_run(o: &Options, json: Option<&str>) -> Result<(), String> {
    if !(o.cfl > 0.0 && o.cfl <= 1.0) {
        return Err(format!("--cfl {} must lie in (0, 1]", o.cfl));
    }
    if !o.n.is_multiple_of(2) {
        return Err(format!(
            "--n {} must be even (the MR column's coarse part is 1.5 n spacings high)",
            o.n
        ));
    }
    let mut configs = vec![(Layout::Uniform, Walls::Fine, MrMode::Hybrid)];
    if !o.uniform_only {
        configs.extend(
            o.modes
                .iter()
                .map(|&m| (Layout::MultiResolution, Walls::Fine, m)),
        );
    }
    if o.graded_walls && !o.uniform_only {
        configs.extend(
            o.modes
                .iter()
                .map(|&m| (Layout::MultiResolution, Walls::Graded, m)),
        );
    }
    let mut runs = Vec::new();
    let mut failed = Vec::new();
    for (layout, walls, mode) in configs {
        match run_one(o, layout, walls, mode) {
            Ok(r) => {
                println!(
                    "{}: T = {:.3} in {} steps, {:.2} s{}",
                    r.label,
                    r.reached(),
                    r.steps,
                    r.seconds,
                    r.stopped
                        .as_ref()
                        .map_or(String::new(), |why| format!("; stopped {why}"))
                );
                runs.push(r);
            }
            Err(e) => {
                println!("{}: FAILED: {e}", label(layout, walls, mode));
                failed.push((label(layout, walls, mode), e));
            }
        }
    }
    println!(
        "\nDam break from rest to T = {}, suggested dt (CFL {}), {} thread(s), coarse spacing a/{}",
        o.t_end, o.cfl, o.threads, o.n
    );
    println!(
        "{:<24} {:>9} {:>9} {:>7} {:>7} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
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
        "T end",
        "Z/a end"
    );
    for r in &runs {
        let steps = r.steps.max(1) as f64;
        println!(
            "{:<24} {:>9} {:>9.2} {:>7} {:>7} {:>9.2} {:>8.1} {:>8.2} {:>8.2} {:>8.2} {:>8.3} {:>8.3}",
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
            r.reached(),
            r.last_front(),
        );
    }
    for (label, e) in &failed {
        println!("{label:<24} FAILED: {e}");
    }
    println!(
        "(seconds: wall time of the run; PPE bld, PPE slv, shift: seconds in those phases; \
         T end, Z/a end: where the run ended)"
    );
    let uniform = runs.first().filter(|r| r.label.starts_with("dam uniform"));
    let comparisons: Vec<Against> = uniform
        .map(|u| runs[1..].iter().map(|r| against(r, u)).collect())
        .unwrap_or_default();
    for c in &comparisons {
        let ratio = c.ratio.map_or(
            "no wall-time ratio (a run stopped early)".to_string(),
            |x| format!("wall time {x:.3}x the uniform fine run's"),
        );
        let front = match (c.worst, c.worst_dense) {
            (Some(w), Some(wd)) => format!(
                "front {:+.1} % from it at worst (every {SAMPLE_EVERY} in T = {SAMPLE_EVERY} to \
                 {}), {:+.1} % every {DENSE_EVERY}",
                100.0 * w,
                c.samples as f64 * SAMPLE_EVERY,
                100.0 * wd,
            ),
            _ => "no front sample to compare".to_string(),
        };
        println!("{}: {ratio}; {front}", c.label);
    }
    // Graded against fine walls, mode by mode, in the same process (the machine's load moves
    // both alike).
    let mut graded_ratios = Vec::new();
    for g in runs
        .iter()
        .filter(|r| r.label.starts_with("dam MR graded "))
    {
        let mode = &g.label["dam MR graded ".len()..];
        let fine = runs.iter().find(|r| r.label == format!("dam MR {mode}"));
        if let Some(f) = fine.filter(|f| f.stopped.is_none() && g.stopped.is_none()) {
            let ratio = g.seconds / f.seconds;
            println!(
                "{}: wall time {ratio:.3}x the fine-walled MR run's",
                g.label
            );
            graded_ratios.push((g.label.clone(), ratio));
        }
    }
    let experiments: Vec<(String, Option<f64>, Option<f64>)> = runs
        .iter()
        .map(|r| {
            (
                r.label.clone(),
                worst_against(&r.series, &KOSHIZUKA_OKA),
                worst_against(&r.series, &MARTIN_MOYCE),
            )
        })
        .collect();
    let percent = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{:+.1} %", 100.0 * x));
    for (r, (label, ko, mm)) in runs.iter().zip(&experiments) {
        println!(
            "{label}: worst front difference ({} <= T <= {:.3}) {} against Koshizuka-Oka, {} \
             against Martin-Moyce",
            COMPARED.0,
            r.reached().min(COMPARED.1),
            percent(*ko),
            percent(*mm)
        );
    }
    if let Some(path) = json {
        let report = serde_json::json!({
            "command": "dam-run",
            "t_end": o.t_end,
            "cfl": o.cfl,
            "threads": o.threads,
            "coarse_spacings_per_width": o.n,
            "modes": if o.uniform_only {
                Vec::new()
            } else {
                o.modes.iter().map(|m| m.name()).collect::<Vec<_>>()
            },
            "uniform_only": o.uniform_only,
            "graded_walls": o.graded_walls,
            "front_sampled_every_T": SAMPLE_EVERY,
            "front_dense_every_T": DENSE_EVERY,
            "front_dense_from_T": SAMPLE_EVERY,
            "runs": runs.iter().zip(&experiments).map(|(r, (_, ko, mm))| serde_json::json!({
                "label": r.label,
                "particles": r.particles,
                "wall_seconds": r.seconds,
                "reached_T": r.reached(),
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
                "front_dense_over_a": r.fronts_dense,
                "worst_front_vs_koshizuka_oka": ko,
                "worst_front_vs_martin_moyce": mm,
                "stopped": r.stopped,
            })).chain(failed.iter().map(|(label, e)| serde_json::json!({
                "label": label, "error": e,
            }))).collect::<Vec<_>>(),
            "graded_against_fine_walls": graded_ratios.iter().map(|(label, ratio)| {
                serde_json::json!({ "label": label, "wall_time_ratio": ratio })
            }).collect::<Vec<_>>(),
            "against_uniform": comparisons.iter().map(|c| serde_json::json!({
                "label": c.label,
                "wall_time_ratio": c.ratio,
                "worst_front_difference": c.worst,
                "front_samples": c.samples,
                "worst_front_difference_dense": c.worst_dense,
                "dense_every_T": DENSE_EVERY,
            })).collect::<Vec<_>>(),
        });
        write_json(path, &report)?;
    }
    let unfinished: Vec<&str> = runs
        .iter()
        .filter(|r| r.stopped.is_some())
        .map(|r| r.label.as_str())
        .chain(failed.iter().map(|(label, _)| label.as_str()))
        .collect();
    if unfinished.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "runs that failed or stopped early: {}",
            unfinished.join(", ")
        ))
    }
}
