//! mrisph-bench: release-mode timings of mrisph (build with `cargo build --release`).
//!
//! ```text
//! mrisph-bench taylor-green [--modes fixed,variable,hybrid] [--scale S] [--steps N] [--warmup W]
//!                           [--repeat R] [--threads N] [--ppe NAME] [--json FILE]
//! mrisph-bench scaling      [--layouts band,uniform] [--sizes 25k,100k,400k,1.6M] [--modes ...]
//!                           [--steps N] [--warmup W] [--repeat R] [--threads N] [--ppe NAME]
//!                           [--json FILE]
//! mrisph-bench threads      [--threads-list 1,2] [--modes ...] [--scale S] [--steps N] ...
//! mrisph-bench solvers      [--ppe-list jacobi,amg,lu] [--modes ...] [--scale S] [--steps N] ...
//! mrisph-bench operators    [--scale S] [--threads N] [--repeat R]
//! mrisph-bench floor        [--scale S] [--threads N] [--repeat R] [--json FILE]
//! ```
//!
//! `taylor-green` runs the Taylor-Green case of method.md §6 (band layout, 25,000 particles at
//! scale 1, dt = 0.15 d_min / U): after W warm-up steps (default 3, not timed), R repeats
//! (default 5) of N steps (default 10) per mode. Each repeat gives per-phase seconds per step;
//! the median over repeats and the spread (min, max) are printed, with PPE iterations, matrix
//! non-zeros, and the hybrid/fixed and variable/fixed ratios of the medians measured side by side
//! in the same run. `scaling` prints the per-particle-step cost for several sizes and layouts;
//! `threads` the same case at several thread counts; `solvers` the PPE solvers side by side.
//! `floor` measures this machine's memory bandwidth (a STREAM-like triad, in and out of cache)
//! and sets the PPE matrix-vector product, the stencil build and a grid pass of the Taylor-Green
//! case against the time their bytes need at that bandwidth. `--json FILE` writes every number.

use std::fmt::Write as _;
use std::time::Instant;

use mrisph::ppe::PpeSolverKind;
use mrisph::solver::PhaseTimes;
use mrisph::taylor_green::TaylorGreen;
use mrisph::{
    layout, MrMode, OperatorOrder, OperatorSettings, ParticleSet, PeriodicBox, Smoothing, Stencils,
};

const USAGE: &str =
    "usage: mrisph-bench taylor-green|scaling|threads|solvers|operators|floor [options]
  --modes fixed,variable,hybrid   MR modes (default: all three)
  --scale S                       resolution scale (1: 25,000 band particles)
  --steps N --warmup W --repeat R timed steps per repeat (10), untimed steps first (3), repeats (5)
  --threads N                     worker threads of the solver (default 1)
  --ppe NAME                      PPE solver: jacobi, amg, lu (default: the library default)
  --threads-list 1,2              (threads) thread counts
  --ppe-list jacobi,amg,lu        (solvers) PPE solvers
  --layouts band,uniform          (scaling) layouts
  --sizes 25k,100k,400k,1.6M      (scaling) particle counts, about
  --json FILE                     also write the numbers as JSON";

#[derive(Debug, Clone)]
struct Options {
    modes: Vec<MrMode>,
    scale: f64,
    steps: usize,
    warmup: usize,
    repeat: usize,
    threads: usize,
    ppe: Option<PpeSolverKind>,
    threads_list: Vec<usize>,
    ppe_list: Vec<PpeSolverKind>,
    layouts: Vec<Layout>,
    sizes: Vec<usize>,
    json: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Layout {
    Band,
    Uniform,
}

impl Layout {
    fn name(self) -> &'static str {
        match self {
            Layout::Band => "band",
            Layout::Uniform => "uniform",
        }
    }
}

fn list<T>(s: &str, f: impl Fn(&str) -> Result<T, String>) -> Result<Vec<T>, String> {
    s.split(',').map(|x| f(x.trim())).collect()
}

fn mode_from(s: &str) -> Result<MrMode, String> {
    MrMode::ALL
        .into_iter()
        .find(|m| m.name() == s)
        .ok_or_else(|| format!("unknown mode {s}"))
}

fn ppe_from(s: &str) -> Result<PpeSolverKind, String> {
    PpeSolverKind::all()
        .into_iter()
        .find(|k| k.name() == s)
        .ok_or_else(|| format!("unknown PPE solver {s}"))
}

fn size_from(s: &str) -> Result<usize, String> {
    let (num, mult) = match s.chars().last() {
        Some('k' | 'K') => (&s[..s.len() - 1], 1e3),
        Some('M' | 'm') => (&s[..s.len() - 1], 1e6),
        _ => (s, 1.0),
    };
    let v: f64 = num.parse().map_err(|e| format!("size {s}: {e}"))?;
    if v.is_nan() || v <= 0.0 {
        return Err(format!("size {s} must be positive"));
    }
    Ok((v * mult).round() as usize)
}

fn parse(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        modes: MrMode::ALL.to_vec(),
        scale: 1.0,
        steps: 10,
        warmup: 3,
        repeat: 5,
        threads: 1,
        ppe: None,
        threads_list: vec![1, 2],
        ppe_list: PpeSolverKind::all().to_vec(),
        layouts: vec![Layout::Band, Layout::Uniform],
        sizes: vec![25_000, 100_000, 400_000, 1_600_000],
        json: None,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let v = it.next().ok_or_else(|| format!("{a} needs a value"))?;
        let num =
            |what: &str| -> Result<usize, String> { v.parse().map_err(|e| format!("{what}: {e}")) };
        match a.as_str() {
            "--modes" => o.modes = list(v, mode_from)?,
            "--scale" => o.scale = v.parse().map_err(|e| format!("--scale: {e}"))?,
            "--steps" => o.steps = num("--steps")?,
            "--warmup" => o.warmup = num("--warmup")?,
            "--repeat" => o.repeat = num("--repeat")?,
            "--threads" => o.threads = num("--threads")?,
            "--ppe" => o.ppe = Some(ppe_from(v)?),
            "--threads-list" => {
                o.threads_list = list(v, |s| s.parse().map_err(|e| format!("{s}: {e}")))?
            }
            "--ppe-list" => o.ppe_list = list(v, ppe_from)?,
            "--layouts" => {
                o.layouts = list(v, |s| match s {
                    "band" => Ok(Layout::Band),
                    "uniform" => Ok(Layout::Uniform),
                    _ => Err(format!("unknown layout {s}")),
                })?
            }
            "--sizes" => o.sizes = list(v, size_from)?,
            "--json" => o.json = Some(v.clone()),
            other => return Err(format!("unknown option {other}")),
        }
    }
    if !(o.scale > 0.0 && o.scale.is_finite())
        || o.steps == 0
        || o.repeat == 0
        || o.threads == 0
        || o.threads_list.contains(&0)
        || o.modes.is_empty()
    {
        return Err("scale, steps, repeat and threads must be positive; modes not empty".into());
    }
    Ok(o)
}

/// The median, minimum and maximum of a sample.
fn median_min_max(v: &[f64]) -> (f64, f64, f64) {
    let mut v = v.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (median, v[0], v[n - 1])
}

/// The phases reported, with how to read them from the accumulated times.
/// A phase's name and how to read it from accumulated times.
type Phase = (&'static str, fn(&PhaseTimes) -> f64);

const PHASES: [Phase; 7] = [
    ("prediction", |t| t.prediction),
    ("ppe_build", |t| t.ppe_build),
    ("ppe_solve", |t| t.ppe_solve),
    ("pressure_gradient", |t| t.pressure_gradient),
    ("shifting", |t| t.shifting),
    ("correction", |t| t.correction()),
    ("total", |t| t.total()),
];

/// One configuration's measurement: per repeat, seconds per step for each phase.
#[derive(Debug, Clone)]
struct Measurement {
    label: String,
    mode: MrMode,
    particles: usize,
    threads: usize,
    ppe: PpeSolverKind,
    /// Seconds per step, indexed `[repeat][phase]`.
    per_step: Vec<[f64; PHASES.len()]>,
    /// PPE iterations per step, per repeat.
    iterations: Vec<f64>,
    nonzeros: usize,
    /// Figures after the run: E_k ratio and pressure error.
    energy_ratio: f64,
    pressure_error: f64,
}

impl Measurement {
    fn phase(&self, k: usize) -> (f64, f64, f64) {
        let v: Vec<f64> = self.per_step.iter().map(|p| p[k]).collect();
        median_min_max(&v)
    }

    fn total(&self) -> f64 {
        self.phase(PHASES.len() - 1).0
    }

    fn correction(&self) -> f64 {
        self.phase(PHASES.len() - 2).0
    }
}

/// A Taylor-Green particle set: band layout at resolution `scale` or a uniform lattice of
/// spacing `1 / side`.
fn particles(layout: Layout, scale: f64, side: usize) -> (ParticleSet, f64) {
    let (pos, spacing) = match layout {
        Layout::Band => layout::band_layout(0.01 / scale, 0.005 / scale, 0.0),
        Layout::Uniform => layout::uniform_layout(1.0 / side as f64),
    };
    let d_min = spacing.iter().copied().fold(f64::INFINITY, f64::min);
    let mut set = ParticleSet::new();
    set.add(&pos, &spacing).expect("valid layout");
    (set, d_min)
}

/// Runs one configuration: warm-up steps, then `repeat` timed runs of `steps` steps.
fn measure(
    o: &Options,
    label: String,
    set: &ParticleSet,
    d_min: f64,
    mode: MrMode,
    threads: usize,
    ppe: Option<PpeSolverKind>,
) -> Result<Measurement, String> {
    let tg = TaylorGreen::RE_1E6;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let mut solver = tg.solver(set).map_err(|e| e.to_string())?;
    solver.set_mode(mode);
    let mut settings = *solver.settings();
    if let Some(k) = ppe {
        settings.ppe_solver = k;
    }
    solver.set_settings(settings).map_err(|e| e.to_string())?;
    let dt = 0.15 * d_min / tg.speed;
    let step = |solver: &mut mrisph::solver::Solver| -> Result<(), String> {
        pool.install(|| solver.step(dt))
            .map_err(|e| format!("{label}: step {} failed: {e}", solver.stats().steps))
    };
    for _ in 0..o.warmup {
        step(&mut solver)?;
    }
    let mut per_step = Vec::new();
    let mut iterations = Vec::new();
    for _ in 0..o.repeat {
        let before = solver.stats().times;
        let its_before = solver.stats().total_ppe_iterations;
        let wall = Instant::now();
        for _ in 0..o.steps {
            step(&mut solver)?;
        }
        let wall = wall.elapsed().as_secs_f64();
        let after = solver.stats().times;
        let delta = PhaseTimes {
            prediction: after.prediction - before.prediction,
            ppe_build: after.ppe_build - before.ppe_build,
            ppe_solve: after.ppe_solve - before.ppe_solve,
            pressure_gradient: after.pressure_gradient - before.pressure_gradient,
            shifting: after.shifting - before.shifting,
            output: 0.0,
        };
        let mut row = [0.0; PHASES.len()];
        for (k, (_, f)) in PHASES.iter().enumerate() {
            row[k] = f(&delta) / o.steps as f64;
        }
        // The total is the wall time of the steps (phases plus the checks between them).
        row[PHASES.len() - 1] = wall / o.steps as f64;
        per_step.push(row);
        iterations.push((solver.stats().total_ppe_iterations - its_before) as f64 / o.steps as f64);
    }
    let f = tg.figures(&solver, 0.02);
    Ok(Measurement {
        label,
        mode,
        particles: set.len(),
        threads,
        ppe: solver.settings().ppe_solver,
        per_step,
        iterations,
        nonzeros: solver.stats().last_ppe_nonzeros,
        energy_ratio: f.energy_ratio,
        pressure_error: f.pressure_error,
    })
}

fn print_table(title: &str, ms: &[Measurement]) {
    println!("\n{title}");
    println!(
        "{:<28} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>16} {:>6} {:>9} {:>8}",
        "configuration",
        "predict",
        "PPE bld",
        "PPE slv",
        "p grad",
        "shift",
        "correct",
        "total",
        "total min-max",
        "its",
        "nnz",
        "us/p.st"
    );
    for m in ms {
        let mut line = format!("{:<28}", m.label);
        for k in 0..PHASES.len() {
            let _ = write!(line, " {:>9.2}", m.phase(k).0 * 1e3);
        }
        let (_, lo, hi) = m.phase(PHASES.len() - 1);
        let its = median_min_max(&m.iterations).0;
        let _ = write!(
            line,
            " {:>16} {:>6.0} {:>9} {:>8.2}",
            format!("{:.1}-{:.1}", lo * 1e3, hi * 1e3),
            its,
            m.nonzeros,
            m.total() * 1e6 / m.particles as f64
        );
        println!("{line}");
    }
    println!(
        "(milliseconds per step, median over repeats; us/p.st: microseconds per particle-step)"
    );
}

fn ratios(ms: &[Measurement]) -> Vec<(String, f64, f64)> {
    let find = |mode: MrMode| ms.iter().find(|m| m.mode == mode);
    let mut out = Vec::new();
    if let Some(fixed) = find(MrMode::Fixed) {
        for mode in [MrMode::Hybrid, MrMode::Variable] {
            if let Some(m) = find(mode) {
                out.push((
                    format!("{}/fixed", mode.name()),
                    m.total() / fixed.total(),
                    m.correction() / fixed.correction(),
                ));
            }
        }
    }
    out
}

fn json_of(command: &str, o: &Options, ms: &[Measurement]) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "{{\n  \"command\": \"{command}\",\n  \"steps\": {}, \"warmup\": {}, \"repeat\": {},\n  \"machine\": {{\"threads_available\": {}}},\n  \"measurements\": [",
        o.steps,
        o.warmup,
        o.repeat,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    for (k, m) in ms.iter().enumerate() {
        let _ = write!(
            s,
            "{}\n    {{\"label\": \"{}\", \"mode\": \"{}\", \"particles\": {}, \"threads\": {}, \"ppe\": \"{}\", \"nonzeros\": {}, \"ppe_iterations_median\": {}, \"energy_ratio\": {}, \"pressure_error\": {}, \"seconds_per_step\": {{",
            if k == 0 { "" } else { "," },
            m.label,
            m.mode.name(),
            m.particles,
            m.threads,
            m.ppe.name(),
            m.nonzeros,
            median_min_max(&m.iterations).0,
            m.energy_ratio,
            m.pressure_error
        );
        for (p, (name, _)) in PHASES.iter().enumerate() {
            let (med, lo, hi) = m.phase(p);
            let _ = write!(
                s,
                "{}\"{name}\": {{\"median\": {med:e}, \"min\": {lo:e}, \"max\": {hi:e}}}",
                if p == 0 { "" } else { ", " }
            );
        }
        let _ = write!(
            s,
            "}}, \"microseconds_per_particle_step\": {}}}",
            m.total() * 1e6 / m.particles as f64
        );
    }
    s.push_str("\n  ],\n  \"ratios\": [");
    for (k, (name, total, corr)) in ratios(ms).iter().enumerate() {
        let _ = write!(
            s,
            "{}\n    {{\"name\": \"{name}\", \"per_step\": {total}, \"correction\": {corr}}}",
            if k == 0 { "" } else { "," }
        );
    }
    s.push_str("\n  ]\n}\n");
    s
}

fn finish(command: &str, o: &Options, ms: &[Measurement]) -> Result<(), String> {
    for (name, total, corr) in ratios(ms) {
        println!("{name}: per step {total:.3}, correction phase {corr:.3}");
    }
    if let Some(path) = &o.json {
        std::fs::write(path, json_of(command, o, ms)).map_err(|e| format!("{path}: {e}"))?;
        println!("numbers written to {path}");
    }
    Ok(())
}

fn taylor_green(o: &Options) -> Result<(), String> {
    let (set, d_min) = particles(Layout::Band, o.scale, 0);
    let mut ms = Vec::new();
    for &mode in &o.modes {
        let label = format!("{} {} thr", mode.name(), o.threads);
        ms.push(measure(o, label, &set, d_min, mode, o.threads, o.ppe)?);
    }
    print_table(
        &format!(
            "Taylor-Green band case: {} particles, {} thread(s), {} steps x {} repeats after {} warm-up",
            set.len(),
            o.threads,
            o.steps,
            o.repeat,
            o.warmup
        ),
        &ms,
    );
    finish("taylor-green", o, &ms)
}

fn threads(o: &Options) -> Result<(), String> {
    let (set, d_min) = particles(Layout::Band, o.scale, 0);
    let mut ms = Vec::new();
    for &mode in &o.modes {
        for &t in &o.threads_list {
            let label = format!("{} {t} thr", mode.name());
            ms.push(measure(o, label, &set, d_min, mode, t, o.ppe)?);
        }
    }
    print_table(
        &format!("Thread scaling, {} band particles", set.len()),
        &ms,
    );
    for &mode in &o.modes {
        let of = |t: usize| {
            ms.iter()
                .find(|m| m.mode == mode && m.threads == t)
                .map(Measurement::total)
        };
        if let (Some(one), true) = (of(1), o.threads_list.contains(&1)) {
            for &t in o.threads_list.iter().filter(|&&t| t != 1) {
                if let Some(tt) = of(t) {
                    println!(
                        "{}: {t} threads {:.2}x faster than 1",
                        mode.name(),
                        one / tt
                    );
                }
            }
        }
    }
    finish("threads", o, &ms)
}

fn solvers(o: &Options) -> Result<(), String> {
    let (set, d_min) = particles(Layout::Band, o.scale, 0);
    let mut ms = Vec::new();
    for &mode in &o.modes {
        for &k in &o.ppe_list {
            let label = format!("{} {}", mode.name(), k.name());
            ms.push(measure(o, label, &set, d_min, mode, o.threads, Some(k))?);
        }
    }
    print_table(
        &format!(
            "PPE solvers, {} band particles, {} thread(s)",
            set.len(),
            o.threads
        ),
        &ms,
    );
    finish("solvers", o, &ms)
}

fn scaling(o: &Options) -> Result<(), String> {
    let mut ms = Vec::new();
    for &layout in &o.layouts {
        for &size in &o.sizes {
            let (set, d_min) = match layout {
                // 25,000 particles per unit scale squared.
                Layout::Band => particles(layout, (size as f64 / 25_000.0).sqrt(), 0),
                // A side that is a multiple of 10 near sqrt(size).
                Layout::Uniform => {
                    let side = (((size as f64).sqrt() / 10.0).round() as usize).max(1) * 10;
                    particles(layout, 1.0, side)
                }
            };
            for &mode in &o.modes {
                let label = format!("{} {} {}", layout.name(), mode.name(), set.len());
                let m = measure(o, label, &set, d_min, mode, o.threads, o.ppe)?;
                println!(
                    "  {}: {:.2} ms/step, {:.3} us per particle-step",
                    m.label,
                    m.total() * 1e3,
                    m.total() * 1e6 / m.particles as f64
                );
                ms.push(m);
            }
        }
    }
    print_table(&format!("Size scaling, {} thread(s)", o.threads), &ms);
    for &layout in &o.layouts {
        for &mode in &o.modes {
            let group: Vec<&Measurement> = ms
                .iter()
                .filter(|m| m.mode == mode && m.label.starts_with(layout.name()))
                .collect();
            if let (Some(first), Some(last)) = (group.first(), group.last()) {
                let cost = |m: &Measurement| m.total() / m.particles as f64;
                println!(
                    "{} {}: per-particle-step cost at {} particles is {:.2}x that at {}",
                    layout.name(),
                    mode.name(),
                    last.particles,
                    cost(last) / cost(first),
                    first.particles
                );
            }
        }
    }
    finish("scaling", o, &ms)
}

fn operators(o: &Options) {
    let (pos, spacing) = layout::band_layout(0.01 / o.scale, 0.005 / o.scale, 0.0);
    let mut particles = ParticleSet::new();
    particles.add(&pos, &spacing).expect("valid layout");
    particles.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
    let n = particles.len();
    let phi: Vec<f64> = pos
        .chunks(2)
        .map(|p| {
            (2.0 * std::f64::consts::PI * p[0]).sin() * (2.0 * std::f64::consts::PI * p[1]).cos()
        })
        .collect();
    let settings = OperatorSettings::default();
    let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(o.threads)
        .build()
        .expect("thread pool");
    println!(
        "gradient + Laplacian on the Taylor-Green band layout: {n} particles, {} thread(s), {} repeats",
        o.threads, o.repeat
    );
    println!(
        "{:<8} {:<9} {:>10} {:>12} {:>12} {:>12} {:>12}",
        "order", "mode", "pairs", "median ms", "min ms", "max ms", "ns/pair"
    );
    for order in [OperatorOrder::High, OperatorOrder::Zeroth] {
        for mode in [MrMode::Fixed, MrMode::Variable] {
            let mut stencils = Stencils::new();
            let mut grad = vec![0.0; 2 * n];
            let mut lap = vec![0.0; n];
            let mut times = Vec::with_capacity(o.repeat);
            for _ in 0..o.repeat + 1 {
                let t = Instant::now();
                pool.install(|| {
                    stencils
                        .build(
                            &particles,
                            &smoothing,
                            mode.derivative_rule(),
                            order,
                            &settings,
                        )
                        .unwrap();
                    stencils.gradient(&phi, &mut grad);
                    stencils.laplacian(&phi, &mut lap);
                });
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            times.remove(0); // the first run warms buffers and caches
            let pairs = stencils.pair_count();
            let (med, min, max) = median_min_max(&times);
            println!(
                "{:<8} {:<9} {:>10} {:>12.2} {:>12.2} {:>12.2} {:>12.1}",
                format!("{order:?}").to_lowercase(),
                mode.name(),
                pairs,
                med,
                min,
                max,
                med * 1e6 / pairs as f64
            );
        }
    }
    println!("(hybrid mode uses the variable mode's pair-mean stencils for derivatives)");
}

/// The best (smallest) time of `repeat` runs of `f`, after one warm-up run.
fn best_of<F: FnMut()>(repeat: usize, mut f: F) -> f64 {
    f();
    (0..repeat)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Bytes per second of the triad a = b + s c over arrays of `len` doubles (24 bytes per entry:
/// two reads and one write; write-allocate traffic not counted, as in STREAM).
fn triad_bandwidth(len: usize, repeat: usize) -> f64 {
    use rayon::prelude::*;
    let b = vec![1.0f64; len];
    let c = vec![2.0f64; len];
    let mut a = vec![0.0f64; len];
    let t = best_of(repeat, || {
        a.par_chunks_mut(1 << 14)
            .zip(b.par_chunks(1 << 14).zip(c.par_chunks(1 << 14)))
            .for_each(|(a, (b, c))| {
                for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
                    *a = b + 3.0 * c;
                }
            });
        std::hint::black_box(&a);
    });
    24.0 * len as f64 / t
}

fn floor(o: &Options) -> Result<(), String> {
    use mrisph::ppe::PpeMatrix;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(o.threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let repeat = o.repeat.max(3);
        // 3 x 512 MiB (beyond every cache) and 3 x 1 MiB (within L2).
        let dram = triad_bandwidth(64 << 20, repeat);
        let cache = triad_bandwidth(1 << 17, 50 * repeat);
        println!(
            "memory bandwidth ({} thread(s), triad): {:.1} GB/s from memory, {:.1} GB/s within cache",
            o.threads,
            dram * 1e-9,
            cache * 1e-9
        );
        let (pos, spacing) = layout::band_layout(0.01 / o.scale, 0.005 / o.scale, 0.0);
        let mut particles = ParticleSet::new();
        particles.add(&pos, &spacing).expect("valid layout");
        particles.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
        let n = particles.len();
        let settings = OperatorSettings::default();
        let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio).unwrap();
        let volumes: Vec<f64> = spacing.iter().map(|d| d * d).collect();
        let x: Vec<f64> = pos.chunks(2).map(|p| (6.0 * p[0]).sin() + p[1]).collect();
        let mut y = vec![0.0; n];
        let mut json = format!(
            "{{\n  \"threads\": {},\n  \"triad_bytes_per_second\": {{\"memory\": {dram:e}, \"cache\": {cache:e}}},\n  \"cases\": [",
            o.threads
        );
        for (k, mode) in [MrMode::Hybrid, MrMode::Fixed].into_iter().enumerate() {
            let rule = mode.derivative_rule();
            let mut stencils = Stencils::new();
            let build = best_of(repeat, || {
                stencils
                    .build(&particles, &smoothing, rule, OperatorOrder::High, &settings)
                    .unwrap()
            });
            let pairs = stencils.pair_count();
            let mut matrix = PpeMatrix::new();
            matrix.assemble(&stencils, &volumes);
            let nnz = matrix.nonzeros();
            let spmv = best_of(20 * repeat, || matrix.multiply(&x, &mut y));
            // Off-diagonal value and column, diagonal, x_i, y_i and the row offset per row
            // (x_j gathered from cache).
            let spmv_bytes = (12 * nnz + 32 * n) as f64;
            // Written by the build: index and five coefficients per pair; read: the particles.
            let build_bytes = (44 * pairs + 32 * n) as f64;
            let floor_of = |bytes: f64| (bytes / dram, bytes / cache);
            let (spmv_dram, spmv_cache) = floor_of(spmv_bytes);
            let (build_dram, _) = floor_of(build_bytes);
            println!(
                "{} ({} rule): {n} particles, {nnz} matrix non-zeros, {pairs} pairs",
                mode.name(),
                if rule == mrisph::SmoothingRule::Large { "h_large" } else { "pair-mean" }
            );
            println!(
                "  PPE product: {:.3} ms for {:.2} MB = {:.2}x the memory floor ({:.3} ms), {:.2}x the cache floor ({:.3} ms)",
                spmv * 1e3,
                spmv_bytes * 1e-6,
                spmv / spmv_dram,
                spmv_dram * 1e3,
                spmv / spmv_cache,
                spmv_cache * 1e3
            );
            println!(
                "  stencil build (grid, search, fit): {:.2} ms for {:.1} MB written = {:.1}x one pass at memory bandwidth ({:.3} ms)",
                build * 1e3,
                build_bytes * 1e-6,
                build / build_dram,
                build_dram * 1e3
            );
            let _ = write!(
                json,
                "{}\n    {{\"mode\": \"{}\", \"particles\": {n}, \"nonzeros\": {nnz}, \"pairs\": {pairs}, \"spmv_seconds\": {spmv:e}, \"spmv_bytes\": {spmv_bytes:e}, \"spmv_memory_floor_seconds\": {spmv_dram:e}, \"spmv_cache_floor_seconds\": {spmv_cache:e}, \"build_seconds\": {build:e}, \"build_bytes\": {build_bytes:e}, \"build_memory_floor_seconds\": {build_dram:e}}}",
                if k == 0 { "" } else { "," },
                mode.name()
            );
        }
        json.push_str("\n  ]\n}\n");
        if let Some(path) = &o.json {
            std::fs::write(path, json).map_err(|e| format!("{path}: {e}"))?;
            println!("numbers written to {path}");
        }
        Ok(())
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let command = args.first().map(String::as_str).unwrap_or("");
    if matches!(command, "-h" | "--help") {
        println!("{USAGE}");
        return;
    }
    let result = parse(args.get(1..).unwrap_or(&[])).and_then(|o| match command {
        "taylor-green" => taylor_green(&o),
        "threads" => threads(&o),
        "solvers" => solvers(&o),
        "scaling" => scaling(&o),
        "operators" => {
            operators(&o);
            Ok(())
        }
        "floor" => floor(&o),
        _ => Err(format!("unknown command '{command}'")),
    });
    if let Err(e) = result {
        eprintln!("mrisph-bench: {e}\n{USAGE}");
        std::process::exit(2);
    }
}
