//! Where the dam break's kinetic energy comes from: the solver's energy budget per phase
//! (`SolverStats::energy`: prediction, projection, velocity filter, shifting), the fluid's
//! kinetic, potential and total energy, and the fastest particle, every `every` in
//! T = t sqrt(2 g / a); from T = `watch` on, each step in which the projection or the shifting
//! changed the kinetic energy by more than 5 J/m, with the particle that gained most (its
//! position, spacing, speed before and after, pressure, free-surface flag and how many fluid and
//! wall particles lie within 2.6 coarse spacings; the flag is the one at the end of the step,
//! not the one the step's PPE used at the predicted positions). The measurement behind
//! docs/walls.md, "Why the MR fixed run blows up, and the variable one did".
//!
//!     cargo run --release --example dam_energy_budget -- MODE LAYOUT T_END [EVERY [WATCH]]
//!
//! MODE: fixed, variable or hybrid; LAYOUT: uniform (a/40) or mr (the case's MR layout);
//! the step is `suggest_dt(0.2)`, retried with half the step up to three times when the CFL
//! guard refuses it, and the run ends when it falls below 1e-3 of the first, as in the
//! wall-cases driver.

use mrisph::cases::{dam_break, Layout, G, RHO};
use mrisph::{EnergyBudget, Error, MrMode, Solver};

/// Reports a step whose projection or shifting changed the kinetic energy by more than this
/// (J per metre of tank).
const EVENT: f64 = 5.0;

const USAGE: &str =
    "usage: dam_energy_budget fixed|variable|hybrid uniform|mr T_END [EVERY [WATCH]]";

/// Prints the usage with what is wrong and exits with status 2.
fn refuse(why: &str) -> ! {
    eprintln!("dam_energy_budget: {why}\n{USAGE}");
    std::process::exit(2);
}

/// Argument k as a number (`default` when absent); refuses a non-number or one out of `valid`.
fn number(args: &[String], k: usize, default: f64, valid: impl Fn(f64) -> bool) -> f64 {
    let x = args.get(k).map_or(default, |s| {
        s.parse()
            .unwrap_or_else(|_| refuse(&format!("argument {k} ({s}) is not a number")))
    });
    if !valid(x) {
        refuse(&format!("argument {k} ({x}) is out of range"));
    }
    x
}

/// Kinetic and potential energy of the fluid (J per metre), and the fastest fluid particle.
fn energies(s: &Solver) -> (f64, f64, usize) {
    let p = s.particles();
    let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
    let (mut ke, mut pe, mut fastest) = (0.0, 0.0, 0);
    for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
        let m = RHO * p.spacing()[i] * p.spacing()[i];
        ke += 0.5 * m * (u[i] * u[i] + v[i] * v[i]);
        pe += m * G * p.y()[i];
        if u[i].hypot(v[i]) > u[fastest].hypot(v[fastest]) || !p.is_fluid(fastest) {
            fastest = i;
        }
    }
    (ke, pe, fastest)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if !(4..=6).contains(&args.len()) {
        refuse("three to five arguments");
    }
    let mode = match args[1].as_str() {
        "fixed" => MrMode::Fixed,
        "variable" => MrMode::Variable,
        "hybrid" => MrMode::Hybrid,
        other => refuse(&format!("unknown mode {other}")),
    };
    let layout = match args[2].as_str() {
        "uniform" => Layout::Uniform,
        "mr" => Layout::MultiResolution,
        other => refuse(&format!("unknown layout {other}")),
    };
    let (t_end, every, watch) = (
        number(&args, 3, f64::NAN, |x| x.is_finite() && x > 0.0),
        number(&args, 4, 0.25, |x| x.is_finite() && x > 0.0),
        number(&args, 5, f64::INFINITY, |x| !x.is_nan()),
    );
    let steps_from = if watch.is_finite() {
        format!("the steps from T = {watch}")
    } else {
        "no steps".to_string()
    };
    println!(
        "dam break, {} layout, {} mode, to T = {t_end}; the budget every {every}, {steps_from}",
        args[2],
        mode.name()
    );
    let n = if layout == Layout::Uniform { 40 } else { 20 };
    let case = dam_break::case(n, layout).expect("the case builds");
    let mut s = case.solver(mode, 2).expect("the solver accepts the case");
    // The driver's margin: the run-up jet rises far above the tank.
    let mut settings = *s.settings();
    settings.domain_margin = 5.0;
    s.set_settings(settings).expect("valid settings");
    let unit = dam_break::time_unit();
    let reach = 2.6 * case.d_coarse;
    let (mut next, mut last, mut first_dt) = (0.0, EnergyBudget::default(), None);
    loop {
        let t = s.time() / unit;
        if t >= next - 1e-12 {
            let (ke, pe, i) = energies(&s);
            let b = s.stats().energy;
            let p = s.particles();
            let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
            println!(
                "T = {t:5.2}: KE {ke:8.1} PE {pe:8.1} total {:8.1} J/m | since the last line: \
                 prediction {:+8.1} projection {:+8.1} filter {:+8.1} shifting {:+8.1} | fastest \
                 {:.2} m/s at ({:.3}, {:.3}), d = {:.4}",
                ke + pe,
                b.prediction - last.prediction,
                b.projection - last.projection,
                b.filter - last.filter,
                b.shifting - last.shifting,
                u[i].hypot(v[i]),
                p.x()[i],
                p.y()[i],
                p.spacing()[i]
            );
            last = b;
            next += every;
        }
        if t >= t_end {
            break;
        }
        let before: Vec<f64> = {
            let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
            u.iter().zip(v).map(|(a, b)| a * a + b * b).collect()
        };
        let mut dt = s.suggest_dt(0.2).expect("a valid CFL number");
        // The driver's rule: a step a thousand times below the first means a blown-up flow.
        if dt < 1e-3 * *first_dt.get_or_insert(dt) {
            println!("blown up at T = {t:.3}: the suggested step fell to {dt:.3e} s");
            break;
        }
        let mut result = s.step(dt);
        for _ in 0..3 {
            if !matches!(result, Err(Error::TimeStepTooLarge { .. })) {
                break;
            }
            dt *= 0.5;
            result = s.step(dt);
        }
        if let Err(e) = result {
            println!("stopped at T = {:.3}: {e}", s.time() / unit);
            break;
        }
        let step = s.stats().last_energy;
        if t < watch || (step.projection.abs() <= EVENT && step.shifting.abs() <= EVENT) {
            continue;
        }
        let p = s.particles();
        let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
        let gain = |i: usize| {
            0.5 * RHO * p.spacing()[i] * p.spacing()[i] * (u[i] * u[i] + v[i] * v[i] - before[i])
        };
        let Some(i) = (0..p.len())
            .filter(|&i| p.is_fluid(i))
            .max_by(|&a, &b| gain(a).total_cmp(&gain(b)))
        else {
            continue;
        };
        let near = |fluid: bool| {
            (0..p.len())
                .filter(|&j| p.is_fluid(j) == fluid)
                .filter(|&j| (p.x()[j] - p.x()[i]).hypot(p.y()[j] - p.y()[i]) < reach)
                .count()
        };
        println!(
            "  step {} (T = {:.4}): projection {:+7.1} filter {:+7.1} shifting {:+7.1} J/m; most \
             gained by particle {i}: {:+.1} J/m at ({:.3}, {:.3}), d = {:.3}, {:.2} -> {:.2} m/s, \
             p = {:.3e} Pa, surface {}, {} fluid and {} wall particles within {reach:.3} m",
            s.stats().steps,
            s.time() / unit,
            step.projection,
            step.filter,
            step.shifting,
            gain(i),
            p.x()[i],
            p.y()[i],
            p.spacing()[i],
            before[i].sqrt(),
            u[i].hypot(v[i]),
            s.pressure()[i],
            s.free_surface()[i],
            near(true) - 1,
            near(false)
        );
    }
}
