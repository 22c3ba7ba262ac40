//! mrisph-bench: release-mode timings of mrisph's building blocks.
//!
//! ```text
//! mrisph-bench operators [--scale S] [--threads N] [--repeat R]
//! ```
//! `operators` times, on the Taylor-Green band layout (method.md §6; scale 1 = 25,000
//! particles, periodic), the evaluation of the gradient and the Laplacian of a field: stencil
//! construction (neighbour search and moment matrices) plus both applications, for each MR mode
//! and operator order. Each measurement is repeated R times (default 7); the median, minimum and
//! maximum are printed.

use std::time::Instant;

use mrisph::{
    layout, MrMode, OperatorOrder, OperatorSettings, ParticleSet, PeriodicBox, Smoothing, Stencils,
};

struct Options {
    scale: f64,
    threads: usize,
    repeat: usize,
}

fn parse(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        scale: 1.0,
        threads: 1,
        repeat: 7,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .ok_or_else(|| format!("{a} needs a value"))
                .cloned()
        };
        match a.as_str() {
            "--scale" => o.scale = value()?.parse().map_err(|e| format!("--scale: {e}"))?,
            "--threads" => o.threads = value()?.parse().map_err(|e| format!("--threads: {e}"))?,
            "--repeat" => o.repeat = value()?.parse().map_err(|e| format!("--repeat: {e}"))?,
            other => return Err(format!("unknown option {other}")),
        }
    }
    if o.scale.is_nan() || o.scale <= 0.0 || o.repeat == 0 || o.threads == 0 {
        return Err("scale, threads and repeat must be positive".into());
    }
    Ok(o)
}

fn median_min_max(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    (v[v.len() / 2], v[0], v[v.len() - 1])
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
            let pairs = stencils.neighbours().pair_count();
            let (med, min, max) = median_min_max(times);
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

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: mrisph-bench operators [--scale S] [--threads N] [--repeat R]";
    match args.first().map(String::as_str) {
        Some("operators") => match parse(&args[1..]) {
            Ok(o) => operators(&o),
            Err(e) => {
                eprintln!("{e}\n{usage}");
                std::process::exit(2);
            }
        },
        Some("-h" | "--help") => println!("{usage}"),
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}
