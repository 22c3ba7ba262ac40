//! `mrisph-bench periodic-3d`: the periodic 3-D cases of docs/periodic_3d.md.
//!
//! - `vortex`: the Taylor-Green vortex extruded along a periodic z against the 2-D run at the
//!   same in-plane resolution, both to T with the same step; E_k, velocity and pressure errors
//!   and max |w| over time (CSV), the pressure on the slice z < d at the end (CSV), a JSON
//!   summary.
//! - `abc`: the ABC flow in the unit cube to one e-folding time, uniform and with a fine slab
//!   along z, in each MR mode; errors over time (CSV) and a JSON summary.
//! - `cost`: seconds per particle-step per phase of the extruded vortex at several sizes
//!   against the 2-D band case, PPE iterations and the resident memory per particle.

use std::fmt::Write as _;
use std::time::Instant;

use clap::{Args, Subcommand};
use mrisph::cases::abc::Abc;
use mrisph::cases::taylor_green_3d::{band_layout_3d, ExtrudedVortex};
use mrisph::cases::Layout;
use mrisph::layout::band_layout;
use mrisph::step::PhaseTimes;
use mrisph::taylor_green::TaylorGreen;
use mrisph::{MrMode, ParticleSet, Solver, Space};

use crate::Mode;

/// The periodic 3-D cases.
#[derive(Args)]
pub struct Periodic3d {
    #[command(subcommand)]
    case: Case3d,
}

#[derive(Subcommand)]
enum Case3d {
    /// The extruded Taylor-Green vortex against the 2-D run.
    Vortex {
        /// Coarse cells per unit length (the fine spacing is half; 40: the 2-D test's 4,000).
        #[arg(long, default_value_t = 40)]
        n: usize,
        /// Coarse layers along z (the fine particles have twice as many).
        #[arg(long, default_value_t = 8)]
        layers: usize,
        /// End time (s).
        #[arg(long, default_value_t = 1.0)]
        t_end: f64,
        /// MR modes.
        #[arg(long, value_delimiter = ',', default_values = ["hybrid"])]
        modes: Vec<Mode>,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Output folder of the CSV and JSON files.
        #[arg(long, default_value = "docs/data")]
        out: String,
    },
    /// The ABC flow to one e-folding time, uniform and with a fine slab.
    Abc {
        /// Cells per side of the uniform layout (the slab layout's coarse spacing).
        #[arg(long, default_value_t = 24)]
        n: usize,
        /// Reynolds number A / (nu k).
        #[arg(long, default_value_t = 2.0)]
        re: f64,
        /// The fine slab's width as a fraction of the side.
        #[arg(long, default_value_t = 1.0 / 3.0)]
        slab: f64,
        /// MR modes of the slab layout (the uniform one runs in the first).
        #[arg(long, value_delimiter = ',', default_values = ["hybrid", "fixed"])]
        modes: Vec<Mode>,
        /// CFL number of the time step (from the speed and the viscous limit at t = 0).
        #[arg(long, default_value_t = 0.15)]
        cfl: f64,
        /// End time in e-folding times.
        #[arg(long, default_value_t = 1.0)]
        t_end: f64,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Output folder of the CSV and JSON files.
        #[arg(long, default_value = "docs/data")]
        out: String,
    },
    /// Per-particle-step cost of the extruded vortex against the 2-D band case.
    Cost {
        /// Coarse cells per unit length of each 3-D size (28: 28,224 particles; 84: 254,016).
        #[arg(long, value_delimiter = ',', default_values_t = [28usize, 84])]
        n: Vec<usize>,
        /// MR modes.
        #[arg(long, value_delimiter = ',', default_values = ["hybrid", "fixed"])]
        modes: Vec<Mode>,
        /// Timed steps per repeat.
        #[arg(long, default_value_t = 5)]
        steps: usize,
        /// Untimed steps first.
        #[arg(long, default_value_t = 2)]
        warmup: usize,
        /// Repeats.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// The JSON report.
        #[arg(long)]
        json: Option<String>,
    },
}

/// The vortex at Re = 1e6 and its figures, in 2-D or extruded.
enum Vortex {
    Plane(Box<Solver>, TaylorGreen),
    Extruded(Box<Solver<mrisph::D3>>, ExtrudedVortex),
}

/// The figures of one sample: t, E_k ratio, velocity error, pressure error, band error, max |w|.
type Sample = [f64; 6];

impl Vortex {
    fn step(&mut self, dt: f64) -> Result<(), String> {
        match self {
            Vortex::Plane(s, _) => s.step(dt),
            Vortex::Extruded(s, _) => s.step(dt),
        }
        .map_err(|e| e.to_string())
    }

    fn sample(&self, band: f64) -> Sample {
        match self {
            Vortex::Plane(s, tg) => {
                let f = tg.figures(s.as_ref(), band);
                let w = 0.0;
                let t = s.time();
                [
                    t,
                    f.energy_ratio,
                    f.velocity_error,
                    f.pressure_error,
                    f.band_pressure_error,
                    w,
                ]
            }
            Vortex::Extruded(s, v) => {
                let f = v.figures(s, band);
                [
                    s.time(),
                    f.plane.energy_ratio,
                    f.plane.velocity_error,
                    f.plane.pressure_error,
                    f.plane.band_pressure_error,
                    f.max_w,
                ]
            }
        }
    }

    fn stats(&self) -> mrisph::SolverStats {
        match self {
            Vortex::Plane(s, _) => s.stats(),
            Vortex::Extruded(s, _) => s.stats(),
        }
    }
}

/// The 2-D band layout of coarse spacing 1 / n.
pub fn band_2d(n: usize) -> Result<ParticleSet, String> {
    let d = 1.0 / n as f64;
    let (p, s) = band_layout(d, 0.5 * d, 0.0);
    let mut set = ParticleSet::new();
    set.add(&p, &s).map_err(|e| e.to_string())?;
    Ok(set)
}

/// The extruded band layout of coarse spacing 1 / n over `layers` coarse layers, and its
/// vortex.
pub fn band_3d(
    n: usize,
    layers: usize,
) -> Result<(ParticleSet<mrisph::D3>, ExtrudedVortex), String> {
    let d = 1.0 / n as f64;
    let depth = layers as f64 * d;
    let set = band_layout_3d(d, 0.5 * d, depth).map_err(|e| e.to_string())?;
    let v = ExtrudedVortex {
        vortex: TaylorGreen::RE_1E6,
        depth,
    };
    Ok((set, v))
}

fn write(path: &str, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{path}: {e}"))
}

/// The resident set size of this process in bytes (Linux; 0 elsewhere).
fn rss() -> f64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<f64>().ok())
        .map_or(0.0, |pages| pages * 4096.0)
}

/// Runs the command.
pub fn run(c: Periodic3d) -> Result<(), String> {
    match c.case {
        Case3d::Vortex {
            n,
            layers,
            t_end,
            modes,
            threads,
            out,
        } => vortex(n, layers, t_end, &modes, threads, &out),
        Case3d::Abc {
            n,
            re,
            slab,
            modes,
            cfl,
            t_end,
            threads,
            out,
        } => abc(n, re, slab, &modes, cfl, t_end, threads, &out),
        Case3d::Cost {
            n,
            modes,
            steps,
            warmup,
            repeat,
            threads,
            json,
        } => cost(
            &n,
            &modes,
            [warmup, steps, repeat],
            threads,
            json.as_deref(),
        ),
    }
}

fn vortex(
    n: usize,
    layers: usize,
    t_end: f64,
    modes: &[Mode],
    threads: usize,
    out: &str,
) -> Result<(), String> {
    let d = 1.0 / n as f64;
    let dt = 0.15 * 0.5 * d;
    let steps = (t_end / dt).round() as usize;
    let band = 2.0 * 1.3 * d;
    let every = (steps / 40).max(1);
    let mut summary = Vec::new();
    for &mode in modes {
        let mode: MrMode = mode.into();
        let mut csv = String::from(
            "dim,t,energy_ratio,velocity_error,pressure_error,band_pressure_error,max_w\n",
        );
        let mut ends = Vec::new();
        for dim in [2, 3] {
            let mut v = if dim == 2 {
                let tg = TaylorGreen::RE_1E6;
                let mut s = tg.solver(&band_2d(n)?).map_err(|e| e.to_string())?;
                s.set_mode(mode);
                s.set_threads(threads).map_err(|e| e.to_string())?;
                Vortex::Plane(Box::new(s), tg)
            } else {
                let (set, v) = band_3d(n, layers)?;
                let mut s = v.solver(&set).map_err(|e| e.to_string())?;
                s.set_mode(mode);
                s.set_threads(threads).map_err(|e| e.to_string())?;
                Vortex::Extruded(Box::new(s), v)
            };
            let len = match &v {
                Vortex::Plane(s, _) => s.len(),
                Vortex::Extruded(s, _) => s.len(),
            };
            let wall = Instant::now();
            let mut max_w: f64 = 0.0;
            let mut half = None;
            for k in 1..=steps {
                v.step(dt)
                    .map_err(|e| format!("{dim}-D {} step {k}: {e}", mode.name()))?;
                let sample = v.sample(band);
                max_w = max_w.max(sample[5]);
                if k % every == 0 || k == steps {
                    let _ = writeln!(
                        csv,
                        "{dim},{:.6},{:.8},{:.6e},{:.6e},{:.6e},{:.3e}",
                        sample[0], sample[1], sample[2], sample[3], sample[4], sample[5]
                    );
                }
                if k == steps / 2 {
                    half = Some(sample);
                }
            }
            let seconds = wall.elapsed().as_secs_f64();
            let end = v.sample(band);
            let stats = v.stats();
            println!(
                "{dim}-D {} ({len} particles, {steps} steps, {:.3} s/step): t = {:.4}: Ek ratio {:.5}, velocity {:.3e}, pressure {:.3e}, band {:.3e}, max |w| over the run {:.2e}, PPE iterations {:.1}/step",
                mode.name(),
                seconds / steps as f64,
                end[0],
                end[1],
                end[2],
                end[3],
                end[4],
                max_w,
                stats.total_ppe_iterations as f64 / stats.steps as f64
            );
            if let (3, Vortex::Extruded(s, ev)) = (dim, &v) {
                // The pressure on the slice z < d of each particle (its lowest layer).
                let p = s.particles();
                let mut slice = String::from("x,y,spacing,pressure,pressure_exact\n");
                for i in 0..p.len() {
                    let r = p.wrapped(i);
                    if r[2] < p.spacing()[i] {
                        let _ = writeln!(
                            slice,
                            "{:.6},{:.6},{:.6},{:.6e},{:.6e}",
                            r[0],
                            r[1],
                            p.spacing()[i],
                            s.pressure()[i],
                            ev.pressure(r[0], r[1], r[2], s.time())
                        );
                    }
                }
                write(
                    &format!("{out}/periodic_3d_vortex_slice_{}.csv", mode.name()),
                    &slice,
                )?;
            }
            let fig = |s: &Sample| {
                serde_json::json!({
                    "t": s[0], "energy_ratio": s[1], "velocity_error": s[2],
                    "pressure_error": s[3], "band_pressure_error": s[4], "max_w": s[5],
                })
            };
            ends.push(serde_json::json!({
                "dimension": dim,
                "particles": len,
                "steps": steps,
                "dt": dt,
                "seconds_per_step": seconds / steps as f64,
                "ppe_iterations_per_step": stats.total_ppe_iterations as f64 / stats.steps as f64,
                "max_w_over_run": max_w,
                "half": half.as_ref().map(fig),
                "end": fig(&end),
            }));
        }
        write(
            &format!("{out}/periodic_3d_vortex_{}.csv", mode.name()),
            &csv,
        )?;
        let ratio = |key: &str| {
            ends[1]["end"][key].as_f64().unwrap_or(f64::NAN)
                / ends[0]["end"][key].as_f64().unwrap_or(f64::NAN)
        };
        let ek_deficit = (1.0 - ends[1]["end"]["energy_ratio"].as_f64().unwrap_or(f64::NAN))
            / (1.0 - ends[0]["end"]["energy_ratio"].as_f64().unwrap_or(f64::NAN));
        println!(
            "{}: 3-D / 2-D at the end: Ek deficit {ek_deficit:.4}, velocity {:.4}, pressure {:.4}",
            mode.name(),
            ratio("velocity_error"),
            ratio("pressure_error")
        );
        summary.push(serde_json::json!({
            "mode": mode.name(),
            "n": n,
            "layers": layers,
            "runs": ends,
            "ratio_3d_2d": {
                "energy_deficit": ek_deficit,
                "velocity_error": ratio("velocity_error"),
                "pressure_error": ratio("pressure_error"),
            },
        }));
    }
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    write(&format!("{out}/periodic_3d_vortex.json"), &text)
}

#[allow(clippy::too_many_arguments)]
fn abc(
    n: usize,
    re: f64,
    slab: f64,
    modes: &[Mode],
    cfl: f64,
    t_end: f64,
    threads: usize,
    out: &str,
) -> Result<(), String> {
    let flow = Abc::unit_cube(re);
    let d = flow.side() / n as f64;
    let modes: Vec<MrMode> = modes.iter().map(|&m| m.into()).collect();
    let mut configs = vec![("uniform", Layout::Uniform, modes[0])];
    for &m in &modes {
        configs.push(("slab", Layout::MultiResolution, m));
    }
    let mut csv = String::from(
        "layout,mode,t,energy_ratio,energy_ratio_mean,velocity_error,pressure_error\n",
    );
    let mut summary = Vec::new();
    for (name, layout, mode) in configs {
        let set = flow.particles(d, layout, slab).map_err(|e| e.to_string())?;
        let mut s = flow.solver(&set).map_err(|e| e.to_string())?;
        s.set_mode(mode);
        s.set_threads(threads).map_err(|e| e.to_string())?;
        let dt = s.suggest_dt(cfl).map_err(|e| e.to_string())?;
        let t = t_end * flow.e_folding_time();
        let steps = (t / dt).ceil() as usize;
        let dt = t / steps as f64;
        let every = (steps / 40).max(1);
        let wall = Instant::now();
        for k in 1..=steps {
            s.step(dt)
                .map_err(|e| format!("{name} {} step {k}: {e}", mode.name()))?;
            if k % every == 0 || k == steps {
                let f = flow.figures(&s);
                let _ = writeln!(
                    csv,
                    "{name},{},{:.6},{:.8},{:.8},{:.6e},{:.6e}",
                    mode.name(),
                    s.time(),
                    f.energy_ratio,
                    f.energy_ratio_mean,
                    f.velocity_error,
                    f.pressure_error
                );
            }
        }
        let seconds = wall.elapsed().as_secs_f64();
        let f = flow.figures(&s);
        let stats = s.stats();
        println!(
            "ABC {name} {} ({} particles, Re {re}, {steps} steps of {dt:.3e} s, {:.3} s/step): t = {:.4} ({} e-folding): Ek ratio {:.5} (mean {:.5}), velocity {:.3e}, pressure {:.3e}, PPE iterations {:.1}/step",
            mode.name(),
            s.len(),
            seconds / steps as f64,
            s.time(),
            t_end,
            f.energy_ratio,
            f.energy_ratio_mean,
            f.velocity_error,
            f.pressure_error,
            stats.total_ppe_iterations as f64 / stats.steps as f64
        );
        summary.push(serde_json::json!({
            "layout": name, "mode": mode.name(), "particles": s.len(), "re": re,
            "n": n, "slab": slab, "steps": steps, "dt": dt, "t": s.time(),
            "seconds_per_step": seconds / steps as f64,
            "ppe_iterations_per_step": stats.total_ppe_iterations as f64 / stats.steps as f64,
            "energy_ratio": f.energy_ratio, "energy_ratio_mean": f.energy_ratio_mean,
            "velocity_error": f.velocity_error, "pressure_error": f.pressure_error,
        }));
    }
    write(&format!("{out}/periodic_3d_abc.csv"), &csv)?;
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    write(&format!("{out}/periodic_3d_abc.json"), &text)
}

/// Per-phase seconds per step, PPE iterations per step (one entry per repeat) of a solver.
fn time_steps<S: Space>(
    s: &mut Solver<S>,
    dt: f64,
    [warmup, steps, repeat]: [usize; 3],
) -> Result<(Vec<[f64; 6]>, Vec<f64>), String> {
    for _ in 0..warmup {
        s.step(dt).map_err(|e| e.to_string())?;
    }
    let (mut rows, mut its) = (Vec::new(), Vec::new());
    for _ in 0..repeat {
        let before = s.stats();
        let wall = Instant::now();
        for _ in 0..steps {
            s.step(dt).map_err(|e| e.to_string())?;
        }
        let wall = wall.elapsed().as_secs_f64();
        let after = s.stats();
        let (a, b): (PhaseTimes, PhaseTimes) = (after.times, before.times);
        let k = steps as f64;
        rows.push([
            (a.prediction - b.prediction) / k,
            (a.ppe_build - b.ppe_build) / k,
            (a.ppe_solve - b.ppe_solve) / k,
            (a.pressure_gradient - b.pressure_gradient) / k,
            (a.shifting - b.shifting) / k,
            wall / k,
        ]);
        its.push((after.total_ppe_iterations - before.total_ppe_iterations) as f64 / k);
    }
    Ok((rows, its))
}

const PHASE_NAMES: [&str; 6] = [
    "prediction",
    "ppe_build",
    "ppe_solve",
    "pressure_gradient",
    "shifting",
    "total",
];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn cost(
    sizes: &[usize],
    modes: &[Mode],
    plan: [usize; 3],
    threads: usize,
    json: Option<&str>,
) -> Result<(), String> {
    let mut report = Vec::new();
    println!(
        "{:<22} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>8}",
        "configuration",
        "particles",
        "predict",
        "PPE bld",
        "PPE slv",
        "p grad",
        "shift",
        "total",
        "its",
        "KB/part"
    );
    for &mode in modes {
        let mode: MrMode = mode.into();
        let mut base: Option<Vec<f64>> = None;
        // The 2-D band case at scale 1 (25,000 particles), then each 3-D size.
        for n in std::iter::once(0).chain(sizes.iter().copied()) {
            let rss0 = rss();
            let (label, len, rows, its, rss1) = if n == 0 {
                let tg = TaylorGreen::RE_1E6;
                let mut s = tg.solver(&band_2d(100)?).map_err(|e| e.to_string())?;
                s.set_mode(mode);
                s.set_threads(threads).map_err(|e| e.to_string())?;
                let (rows, its) = time_steps(&mut s, 0.15 * 0.005, plan)?;
                ("2-D band".to_string(), s.len(), rows, its, rss())
            } else {
                let (set, v) = band_3d(n, 8)?;
                let mut s = v.solver(&set).map_err(|e| e.to_string())?;
                drop(set);
                s.set_mode(mode);
                s.set_threads(threads).map_err(|e| e.to_string())?;
                let (rows, its) = time_steps(&mut s, 0.15 * 0.5 / n as f64, plan)?;
                (format!("3-D vortex n={n}"), s.len(), rows, its, rss())
            };
            let per: Vec<f64> = (0..6)
                .map(|k| median(rows.iter().map(|r| r[k]).collect()) * 1e6 / len as f64)
                .collect();
            let kb = (rss1 - rss0) / len as f64 / 1024.0;
            let its = median(its);
            println!(
                "{:<22} {:>8} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>6.1} {:>8.2}",
                format!("{label} {}", mode.name()),
                len,
                per[0],
                per[1],
                per[2],
                per[3],
                per[4],
                per[5],
                its,
                kb
            );
            let ratio: Option<Vec<f64>> = base
                .as_ref()
                .map(|b| per.iter().zip(b).map(|(p, q)| p / q).collect());
            if let Some(r) = &ratio {
                println!(
                    "{:<22} {:>8} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2}",
                    "  3-D / 2-D", "", r[0], r[1], r[2], r[3], r[4], r[5]
                );
            }
            let phases: serde_json::Map<String, serde_json::Value> = PHASE_NAMES
                .iter()
                .zip(&per)
                .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
                .collect();
            report.push(serde_json::json!({
                "configuration": label, "mode": mode.name(), "particles": len,
                "threads": threads, "microseconds_per_particle_step": phases,
                "ratio_to_2d": ratio, "ppe_iterations_per_step": its,
                "rss_delta_bytes_per_particle": (rss1 - rss0) / len as f64,
            }));
            if n == 0 {
                base = Some(per);
            }
        }
    }
    println!("(microseconds per particle-step, median over repeats; KB/part: resident-memory growth over the run per particle)");
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        write(path, &text)?;
    }
    Ok(())
}
