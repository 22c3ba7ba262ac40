//! `mrisph-bench walls-3d`: the 3-D wall cases at full size (docs/walls_3d.md).
//!
//! - `--what tank`: the still tank (mrisph::cases::still_tank_3d), uniform and MR, hybrid mode,
//!   to `--t-end` sqrt(H/g) with dt = 0.25 sqrt(d_fine / g): pressure rel L2, max speed, flags;
//!   the final pressure against depth as CSV (`--csv`).
//! - `--what duct`: the square duct (mrisph::cases::duct), uniform and MR, hybrid mode, from rest
//!   to `--t-end` L^2/nu with dt = 0.125 d_fine^2 / nu: velocity rel L2 against the series at
//!   each tenth of the run's sample times; the last profile across the duct (z = L/2 row) as CSV.
//! - `--what cost`: `--steps` steps of the uniform duct at `--n` spacings across (after 2 warm-up
//!   steps) and of the 2-D channel (mrisph::cases::poiseuille) at about the same fluid count:
//!   per-phase microseconds per particle-step, PPE iterations, peak memory per particle.
//! - `--what constants`: the measurements behind the 3-D constants on the still tank at t = 0:
//!   div r by place (interior, side walls, edges, top layer, its edges and corners), the
//!   umbrella's nearest-neighbour distance by place, and the wall surfaces a fluid particle
//!   faces by place.
//!
//! `--json FILE` writes every number.

use std::collections::BTreeMap;
use std::time::Instant;

use clap::{Args, ValueEnum};
use mrisph::cases::{duct, poiseuille, still_tank_3d, Case, Layout, G};
use mrisph::neighbours::{grid_pairs, CellGrid, PairVisitor};
use mrisph::{MrMode, Smoothing, SmoothingRule, Space, D3};
use serde_json::{json, Value};

/// What `walls-3d` runs.
#[derive(Clone, Copy, ValueEnum)]
pub enum What {
    Tank,
    Duct,
    Cost,
    Constants,
}

/// The options of `walls-3d`.
#[derive(Args)]
pub struct Walls3d {
    /// What to run.
    #[arg(long, value_enum)]
    what: What,
    /// Coarse spacings over the depth (tank) or fine spacings across L (duct, a multiple of 8).
    #[arg(long, default_value_t = 16)]
    n: usize,
    /// End of the run (tank: sqrt(H/g); duct: L^2/nu).
    #[arg(long, default_value_t = 0.3)]
    t_end: f64,
    /// Period of the duct along x in units of L.
    #[arg(long, default_value_t = 1.0)]
    period: f64,
    /// Steps of the cost runs.
    #[arg(long, default_value_t = 5)]
    steps: usize,
    /// Worker threads of the solver.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Layouts (uniform, mr).
    #[arg(long, value_delimiter = ',', default_values = ["uniform", "mr"])]
    layouts: Vec<String>,
    /// Write every number as JSON.
    #[arg(long)]
    json: Option<String>,
    /// Write the profile (duct) or pressure against depth (tank) as CSV, one file per layout:
    /// FILE with the layout's name before the extension.
    #[arg(long)]
    csv: Option<String>,
}

fn layout(name: &str) -> Result<Layout, String> {
    match name {
        "uniform" => Ok(Layout::Uniform),
        "mr" => Ok(Layout::MultiResolution),
        _ => Err(format!("unknown layout {name} (uniform, mr)")),
    }
}

fn csv_path(base: &str, name: &str) -> String {
    match base.rsplit_once('.') {
        Some((stem, ext)) => format!("{stem}_{name}.{ext}"),
        None => format!("{base}_{name}"),
    }
}

fn write(path: &str, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{path}: {e}"))
}

/// Peak resident memory of this process (kB), from /proc/self/status.
fn peak_kb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Runs `walls-3d`.
pub fn run(a: &Walls3d) -> Result<(), String> {
    let out = match a.what {
        What::Tank => tank(a)?,
        What::Duct => duct_runs(a)?,
        What::Cost => cost(a)?,
        What::Constants => constants(a)?,
    };
    println!("{}", serde_json::to_string_pretty(&out).unwrap());
    if let Some(path) = &a.json {
        write(path, &serde_json::to_string_pretty(&out).unwrap())?;
    }
    Ok(())
}

fn tank(a: &Walls3d) -> Result<Value, String> {
    let mut runs = Vec::new();
    for name in &a.layouts {
        let case = still_tank_3d::case(a.n, layout(name)?).map_err(|e| e.to_string())?;
        let mut s = case
            .solver(MrMode::Hybrid, a.threads)
            .map_err(|e| e.to_string())?;
        let dt = 0.25 * (case.d_fine / G).sqrt();
        let t_end = a.t_end * (still_tank_3d::DEPTH / G).sqrt();
        let clock = Instant::now();
        let start = still_tank_3d::figures(&s, &case.particles);
        while s.time() < t_end - 1e-12 {
            s.step(dt.min(t_end - s.time()))
                .map_err(|e| e.to_string())?;
        }
        let f = still_tank_3d::figures(&s, &case.particles);
        let stats = s.stats();
        eprintln!("tank {name}: {f:?}");
        if let Some(base) = &a.csv {
            let p = s.particles();
            let mut text = String::from("z,spacing,pressure,hydrostatic\n");
            for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
                let z = p.coord(2)[i];
                let exact = mrisph::cases::RHO * G * (f.surface_height - z);
                text += &format!("{z},{},{},{exact}\n", p.spacing()[i], s.pressure()[i]);
            }
            write(&csv_path(base, name), &text)?;
        }
        runs.push(json!({
            "layout": name, "n": a.n, "particles": case.particles.len(),
            "fluid": case.particles.fluid_count(), "steps": stats.steps,
            "t_end_sqrt_h_over_g": a.t_end, "wall_s": clock.elapsed().as_secs_f64(),
            "pressure_rel_l2": f.pressure_error, "max_speed_over_sqrt_gh": f.max_speed,
            "surface_height_start": start.surface_height, "surface_height": f.surface_height,
            "interior_flagged": f.interior_flagged, "top_missed": f.top_missed,
            "corner_missed": f.corner_missed, "outside": f.outside,
            "start_top_missed": start.top_missed, "start_interior_flagged": start.interior_flagged,
            "ppe_iterations": stats.total_ppe_iterations,
        }));
    }
    Ok(json!({ "case": "still tank 3-D", "mode": "hybrid", "runs": runs }))
}

fn duct_runs(a: &Walls3d) -> Result<Value, String> {
    let mut runs = Vec::new();
    for name in &a.layouts {
        let case = duct::case_with_period(a.n, layout(name)?, a.period * duct::SIDE)
            .map_err(|e| e.to_string())?;
        let mut s = case
            .solver(MrMode::Hybrid, a.threads)
            .map_err(|e| e.to_string())?;
        let scale = duct::SIDE * duct::SIDE / duct::VISCOSITY;
        let dt = 0.125 * case.d_fine * case.d_fine / duct::VISCOSITY;
        let clock = Instant::now();
        let mut samples = Vec::new();
        let marks: Vec<f64> = [0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0]
            .into_iter()
            .filter(|&t| t <= a.t_end + 1e-12)
            .collect();
        for t in marks {
            while s.time() < t * scale - 1e-12 {
                s.step(dt.min(t * scale - s.time()))
                    .map_err(|e| e.to_string())?;
            }
            let time = s.time();
            let (e, cross) = duct::errors(&s, |y, z| duct::velocity(y, z, time));
            let (es, _) = duct::errors(&s, duct::steady);
            eprintln!("duct {name} t = {t}: rel L2 {e:.3e} (steady {es:.3e}), cross {cross:.2e}");
            samples.push(json!({ "t_nu_over_l2": t, "rel_l2": e, "rel_l2_steady": es,
                "cross_rms_over_uc": cross, "wall_s": clock.elapsed().as_secs_f64() }));
        }
        if let Some(base) = &a.csv {
            let p = s.particles();
            let time = s.time();
            let mut text = String::from("y,z,spacing,u,series\n");
            for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
                let (y, z) = (p.coord(1)[i], p.coord(2)[i]);
                let series = duct::velocity(y, z, time);
                text += &format!(
                    "{y},{z},{},{},{series}\n",
                    p.spacing()[i],
                    s.velocity()[0][i]
                );
            }
            write(&csv_path(base, name), &text)?;
        }
        let stats = s.stats();
        runs.push(json!({
            "layout": name, "n": a.n, "period_l": a.period, "particles": case.particles.len(),
            "fluid": case.particles.fluid_count(), "steps": stats.steps,
            "ppe_iterations": stats.total_ppe_iterations, "samples": samples,
        }));
    }
    Ok(json!({ "case": "square duct", "mode": "hybrid", "runs": runs }))
}

/// Per-phase microseconds per particle-step, PPE iterations per step, and the particle count
/// of `steps` steps of `case`'s solver after 2 warm-up steps.
fn cost_of<S: Space>(
    case: &Case<S>,
    dt: f64,
    steps: usize,
    threads: usize,
) -> Result<Value, String> {
    let mut s = case
        .solver(MrMode::Hybrid, threads)
        .map_err(|e| e.to_string())?;
    for _ in 0..2 {
        s.step(dt).map_err(|e| e.to_string())?;
    }
    let before = s.stats();
    let clock = Instant::now();
    for _ in 0..steps {
        s.step(dt).map_err(|e| e.to_string())?;
    }
    let wall = clock.elapsed().as_secs_f64();
    let after = s.stats();
    let n = case.particles.len() as f64;
    let per = |a: f64, b: f64| (a - b) * 1e6 / (n * steps as f64);
    let (t1, t0) = (after.times, before.times);
    Ok(json!({
        "dimension": S::D, "particles": case.particles.len(), "fluid": case.particles.fluid_count(),
        "steps": steps, "threads": threads,
        "us_per_particle_step": {
            "prediction": per(t1.prediction, t0.prediction),
            "ppe_build": per(t1.ppe_build, t0.ppe_build),
            "ppe_solve": per(t1.ppe_solve, t0.ppe_solve),
            "pressure_gradient": per(t1.pressure_gradient, t0.pressure_gradient),
            "shifting": per(t1.shifting, t0.shifting),
            "total": per(t1.total(), t0.total()),
            "wall_clock": wall * 1e6 / (n * steps as f64),
        },
        "ppe_iterations_per_step":
            (after.total_ppe_iterations - before.total_ppe_iterations) as f64 / steps as f64,
        "ppe_nonzeros_per_particle": after.last_ppe_nonzeros as f64 / n,
    }))
}

fn cost(a: &Walls3d) -> Result<Value, String> {
    let case = duct::case_with_period(a.n, Layout::Uniform, a.period * duct::SIDE)
        .map_err(|e| e.to_string())?;
    let dt = 0.125 * case.d_fine * case.d_fine / duct::VISCOSITY;
    let base_kb = peak_kb();
    let three = cost_of(&case, dt, a.steps, a.threads)?;
    let peak = peak_kb();
    let memory = match (base_kb, peak) {
        (Some(b), Some(p)) => json!(p * 1024.0 / case.particles.len() as f64)
            .as_f64()
            .map(|v| json!({ "peak_bytes_per_particle": v, "start_kb": b, "peak_kb": p })),
        _ => None,
    };
    drop(case);
    // The 2-D channel with about the same fluid count (n2 x n2, period H), n2 a multiple of 8.
    let fluid3 = three["fluid"].as_f64().unwrap_or(0.0);
    let n2 = (((fluid3.sqrt() / 8.0).round() as usize).max(2)) * 8;
    let c2 = poiseuille::case(n2, Layout::Uniform).map_err(|e| e.to_string())?;
    let dt2 = 0.125 * c2.d_fine * c2.d_fine / poiseuille::VISCOSITY;
    let two = cost_of(&c2, dt2, a.steps, a.threads)?;
    Ok(
        json!({ "case": "duct (uniform, hybrid) against the 2-D channel",
        "duct_n": a.n, "channel_n": n2, "duct": three, "duct_memory": memory, "channel": two }),
    )
}

/// The Wendland C2 kernel's dW/dr in 3-D (support 2h), from the trait's factors.
fn dw_dr(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 2.0 {
        return 0.0;
    }
    -D3::gradient_factor(h) * q * (1.0 - 0.5 * q).powi(3)
}

/// dW/dr / r in 3-D.
fn dw_dr_over_r(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 2.0 {
        return 0.0;
    }
    -D3::gradient_over_r_factor(h) * (1.0 - 0.5 * q).powi(3)
}

/// The place label of a tank particle.
fn label(p: still_tank_3d::Place) -> String {
    let level = ["bottom", "middle", "top"][p.level];
    let sides = ["face", "side", "edge"][p.sides];
    format!("{level} {sides}")
}

/// min, mean, max of each label's values.
fn summary(values: &BTreeMap<String, Vec<f64>>) -> Value {
    let mut out = serde_json::Map::new();
    for (k, v) in values {
        let min = v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        out.insert(
            k.clone(),
            json!({ "count": v.len(), "min": min, "mean": mean, "max": max }),
        );
    }
    Value::Object(out)
}

fn constants(a: &Walls3d) -> Result<Value, String> {
    let mut by_layout = Vec::new();
    for name in &a.layouts {
        let case = still_tank_3d::case(a.n, layout(name)?).map_err(|e| e.to_string())?;
        let p = &case.particles;
        let s = case
            .solver(MrMode::Hybrid, a.threads)
            .map_err(|e| e.to_string())?;
        let smoothing = Smoothing::new(p.spacing(), 1.3).map_err(|e| e.to_string())?;
        let mut grid = CellGrid::<D3>::empty();
        let pairs = grid_pairs(SmoothingRule::Large, &mut grid, p, &smoothing)
            .map_err(|e| e.to_string())?;
        let (d, h) = (p.spacing(), smoothing.h());
        let walls = s.walls();
        let (mut div, mut umbrella, mut faced) =
            (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
        for i in (0..p.len()).filter(|&i| p.is_fluid(i)) {
            let key = label(still_tank_3d::place(p, i));
            // div r and the normal -grad C / |grad C| (C over every neighbour).
            let (mut dv, mut g) = (0.0, [0.0; 3]);
            pairs.visit(i, |nb| {
                dv -= D3::volume(d[nb.j]) * dw_dr(nb.r, h[i]) * nb.r;
                let f = D3::volume(d[nb.j]) * dw_dr_over_r(nb.r, h[i]);
                for (k, gk) in g.iter_mut().enumerate() {
                    *gk += f * nb.dx[k];
                }
            });
            div.entry(key.clone()).or_insert_with(Vec::new).push(dv);
            // The umbrella: the nearest neighbour to T = r_i + h_i n_i in units of max(h_i, h_j).
            let len = D3::length(&g);
            if len > 1e-9 / h[i] {
                let t: [f64; 3] = std::array::from_fn(|k| g[k] / len * h[i]);
                let mut nearest = f64::INFINITY;
                pairs.visit(i, |nb| {
                    if nb.j != i {
                        // nb.dx = r_j - r_i, so r_j - T = dx - t.
                        let q: [f64; 3] = std::array::from_fn(|k| nb.dx[k] - t[k]);
                        nearest = nearest.min(D3::length(&q) / h[i].max(h[nb.j]));
                    }
                });
                umbrella
                    .entry(key.clone())
                    .or_insert_with(Vec::new)
                    .push(nearest);
            }
            // The wall surfaces i faces (the library's rule: within the footprint off the
            // normal line, in front of the surface or less than FACING_DEPTH = 1.25 behind).
            let mut count = 0.0;
            pairs.visit(i, |nb| {
                if walls.on_surface(nb.j) {
                    let n = walls.normal(nb.j);
                    let off = D3::off_axis(&nb.dx, &n) <= D3::FOOTPRINT * d[nb.j];
                    // r_i - r_w = -dx.
                    let distance = -D3::dot(&nb.dx, &n) - 0.5 * d[nb.j];
                    if off && distance > -1.25 * d[i].max(d[nb.j]) {
                        count += 1.0;
                    }
                }
            });
            if count > D3::MAX_FACED as f64 {
                eprintln!(
                    "{name}: fluid particle {i} at {:?} (spacing {}) faces {count} wall surfaces",
                    p.position(i),
                    d[i]
                );
            }
            faced.entry(key).or_insert_with(Vec::new).push(count);
        }
        by_layout.push(json!({
            "layout": name, "n": a.n, "particles": p.len(),
            "div_r": summary(&div), "umbrella_nearest_over_h": summary(&umbrella),
            "faced_surfaces": summary(&faced),
        }));
    }
    Ok(json!({ "case": "still tank 3-D at t = 0", "by_layout": by_layout }))
}
