//! `mrisph-bench operators-3d`: the discretisation benchmark of docs/method.md ("Benchmark 1")
//! in the unit cube (docs/operators_3d.md).
//!
//! G(x, y, z) = -(x^3 + y^3 + z^3) + exp(-|r - b|^2 / a^2), a = 0.1, b = (0.5, 0.5, 0.5);
//! coarse particles (spacing 1/n) where z < 0.25 or z >= 0.75, fine ones (1/(2n)) between,
//! each on the centres of its own lattice cells, padded by 2 h_large outside the cube so that
//! every particle inside has a full support. For each n the relative L2 and max errors of
//! dG/dx and lap G over the cube and over the interface bands |z - 0.25|, |z - 0.75| <
//! 2 h_large, zeroth and high order, in the fixed, variable and hybrid modes; the observed
//! orders between consecutive n; the cost (stencil build per particle, pairs per particle,
//! fallbacks, condition numbers at the interface) against the 2-D benchmark layout. Stencil
//! rows are built for the particles inside the cube only, at most `chunk` rows at a time, so
//! that the fixed mode's stencils (about 590 pairs per fine particle) fit in memory.

use std::fmt::Write as _;
use std::io::Write as _;
use std::time::Instant;

use mrisph::{
    layout, MrMode, OperatorOrder, OperatorSettings, ParticleSet, Smoothing, Space, Stencils, D2,
    D3,
};

/// The options of the `operators-3d` command.
pub struct Options {
    /// Coarse cells per unit length (multiples of 4), one table each.
    pub n: Vec<usize>,
    /// Worker threads.
    pub threads: usize,
    /// The most stencil rows built at a time.
    pub chunk: usize,
    /// Where to write the table (stdout too).
    pub out: Option<String>,
    /// Where to write the slice y = 0.5 of the largest n as CSV.
    pub csv: Option<String>,
}

/// The test function's width a and centre b.
const A: f64 = 0.1;
const B: f64 = 0.5;
/// The smoothing ratio k = h / d.
const K: f64 = 1.3;

fn gauss(p: &[f64]) -> f64 {
    let r2: f64 = p.iter().map(|c| (c - B) * (c - B)).sum();
    (-r2 / (A * A)).exp()
}

/// G at p (2 or 3 coordinates).
fn value(p: &[f64]) -> f64 {
    -p.iter().map(|c| c * c * c).sum::<f64>() + gauss(p)
}

/// dG/dx at p.
fn dx(p: &[f64]) -> f64 {
    -3.0 * p[0] * p[0] - 2.0 * (p[0] - B) / (A * A) * gauss(p)
}

/// lap G at p: -6 sum x_a + (4 |r - b|^2 / a^4 - 2 D / a^2) E.
fn laplacian(p: &[f64]) -> f64 {
    let r2: f64 = p.iter().map(|c| (c - B) * (c - B)).sum();
    let a2 = A * A;
    -6.0 * p.iter().sum::<f64>() + (4.0 * r2 / (a2 * a2) - 2.0 * p.len() as f64 / a2) * gauss(p)
}

/// The centres (i + 1/2) d of the lattice cells of side d that lie in [lo, hi].
fn centres(d: f64, lo: f64, hi: f64) -> Vec<f64> {
    let first = ((lo / d) - 0.5 - 1e-9).ceil() as i64;
    let last = ((hi / d) - 0.5 - 1e-9).ceil() as i64 - 1;
    (first..=last).map(|i| (i as f64 + 0.5) * d).collect()
}

/// The 3-D band layout: interleaved positions and spacings.
fn band_3d(n: usize) -> (Vec<f64>, Vec<f64>) {
    let d_large = 1.0 / n as f64;
    let pad = 2.0 * K * d_large;
    let mut pos = Vec::new();
    let mut spacing = Vec::new();
    for (d, want_fine) in [(d_large, false), (0.5 * d_large, true)] {
        let c = centres(d, -pad, 1.0 + pad);
        for &z in &c {
            if (0.25..0.75).contains(&z) != want_fine {
                continue;
            }
            for &y in &c {
                for &x in &c {
                    pos.extend([x, y, z]);
                    spacing.push(d);
                }
            }
        }
    }
    (pos, spacing)
}

/// Numerical dG/dx and lap G for one mode and order, with the cost of the stencils.
struct Fields {
    dx: Vec<f64>,
    lap: Vec<f64>,
    build_s: f64,
    rows: usize,
    pairs: usize,
    first_order: usize,
    zeroth_order: usize,
    conditions: Vec<f64>,
}

/// Builds the stencils of the particles `inside` flags, `chunk` rows at a time, and applies them.
fn fields<S: Space>(
    particles: &ParticleSet<S>,
    phi: &[f64],
    inside: &[bool],
    mode: MrMode,
    order: OperatorOrder,
    chunk: usize,
) -> Fields {
    let n = particles.len();
    let settings = OperatorSettings::default();
    let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio).unwrap();
    let rows: Vec<usize> = (0..n).filter(|&i| inside[i]).collect();
    let mut out = Fields {
        dx: vec![0.0; n],
        lap: vec![0.0; n],
        build_s: 0.0,
        rows: rows.len(),
        pairs: 0,
        first_order: 0,
        zeroth_order: 0,
        conditions: vec![f64::NAN; n],
    };
    let mut grad = vec![0.0; S::D * n];
    let mut lap = vec![0.0; n];
    let mut active = vec![false; n];
    for part in rows.chunks(chunk.max(1)) {
        // Fresh stencils per chunk: a reused one would keep every block's capacity.
        let mut stencils = Stencils::<S>::empty();
        active.fill(false);
        for &i in part {
            active[i] = true;
        }
        let t = Instant::now();
        stencils
            .build_for(
                particles,
                &smoothing,
                mode.derivative_rule(),
                order,
                &settings,
                &active,
                &[],
                (&[], 0.0),
                false,
            )
            .expect("valid stencils");
        out.build_s += t.elapsed().as_secs_f64();
        out.pairs += stencils.pair_count();
        let report = stencils.fallbacks();
        out.first_order += report.first_order;
        out.zeroth_order += report.zeroth_order;
        stencils.gradient(phi, &mut grad);
        stencils.laplacian(phi, &mut lap);
        for &i in part {
            out.dx[i] = grad[S::D * i];
            out.lap[i] = lap[i];
            out.conditions[i] = stencils.conditions()[i];
        }
    }
    out
}

/// Relative L2 (volume-weighted) and max errors over the particles `select` flags.
fn errors(spacing: &[f64], dim: i32, num: &[f64], exact: &[f64], select: &[bool]) -> (f64, f64) {
    let (mut e2, mut x2, mut emax, mut xmax) = (0.0, 0.0, 0.0f64, 0.0f64);
    for i in 0..num.len() {
        if !select[i] {
            continue;
        }
        let v = spacing[i].powi(dim);
        let e = num[i] - exact[i];
        e2 += v * e * e;
        x2 += v * exact[i] * exact[i];
        emax = emax.max(e.abs());
        xmax = xmax.max(exact[i].abs());
    }
    ((e2 / x2).sqrt(), emax / xmax)
}

/// x in C's %.3e form (two-digit exponent), as the 2-D table prints it.
fn sci(x: f64) -> String {
    let s = format!("{x:.3e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let (sign, digits) = e.strip_prefix('-').map_or(("+", e), |d| ("-", d));
            format!("{m}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

/// Median and max of the finite values among `v` where `select` holds.
fn median_max(v: &[f64], select: &[bool]) -> (f64, f64) {
    let mut w: Vec<f64> = v
        .iter()
        .zip(select)
        .filter(|(c, &s)| s && c.is_finite())
        .map(|(c, _)| *c)
        .collect();
    if w.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    w.sort_by(|a, b| a.total_cmp(b));
    (w[w.len() / 2], w[w.len() - 1])
}

const ORDERS: [(OperatorOrder, &str); 2] = [
    (OperatorOrder::Zeroth, "zeroth"),
    (OperatorOrder::Second, "high"),
];

/// One resolution's table; returns its text and the high-order errors (L2 cube and band of
/// dG/dx and lap G per mode) for the orders of convergence.
fn resolution(
    n: usize,
    chunk: usize,
    csv: Option<&str>,
) -> Result<(String, Vec<[f64; 4]>), String> {
    let (pos, spacing) = band_3d(n);
    let mut particles = ParticleSet::<D3>::empty();
    particles.add(&pos, &spacing).map_err(|e| e.to_string())?;
    let np = particles.len();
    let p = |i: usize| &pos[3 * i..3 * i + 3];
    let inside: Vec<bool> = (0..np)
        .map(|i| p(i).iter().all(|c| (0.0..=1.0).contains(c)))
        .collect();
    let w = 2.0 * K / n as f64;
    let band: Vec<bool> = (0..np)
        .map(|i| inside[i] && ((p(i)[2] - 0.25).abs() < w || (p(i)[2] - 0.75).abs() < w))
        .collect();
    let phi: Vec<f64> = (0..np).map(|i| value(p(i))).collect();
    let exact_dx: Vec<f64> = (0..np).map(|i| dx(p(i))).collect();
    let exact_lap: Vec<f64> = (0..np).map(|i| laplacian(p(i))).collect();
    let inside_count = inside.iter().filter(|&&b| b).count();
    let mut text = String::new();
    let _ = writeln!(
        text,
        "3-D discretisation benchmark: n = {n} (d = 1/{n} / 1/{}), {np} particles ({inside_count} in the cube), k = {K}, a = {A}, b = ({B}, {B}, {B})",
        2 * n
    );
    let _ = writeln!(
        text,
        "relative errors over the unit cube and over the interface bands |z - 0.25|, |z - 0.75| < 2 h_large ({} particles)\n",
        band.iter().filter(|&&b| b).count()
    );
    let _ = writeln!(
        text,
        "order    mode      field  |  L2 cube    max cube  |    L2 band   max band"
    );
    let _ = writeln!(
        text,
        "---------------------------+-----------------------+----------------------"
    );
    let mut cost = String::new();
    let mut high = Vec::new();
    let mut slice: Vec<(MrMode, OperatorOrder, Vec<f64>)> = Vec::new();
    for (order, oname) in ORDERS {
        for mode in MrMode::ALL {
            let f = fields(&particles, &phi, &inside, mode, order, chunk);
            let mut row = [0.0; 4];
            for (k, (fname, num, exact)) in
                [("dGdx", &f.dx, &exact_dx), ("lapG", &f.lap, &exact_lap)]
                    .into_iter()
                    .enumerate()
            {
                let (l2c, mxc) = errors(&spacing, 3, num, exact, &inside);
                let (l2b, mxb) = errors(&spacing, 3, num, exact, &band);
                row[2 * k] = l2c;
                row[2 * k + 1] = l2b;
                let _ = writeln!(
                    text,
                    "{oname:<8} {:<9} {fname}   |  {}  {} |  {}  {}",
                    mode.name(),
                    sci(l2c),
                    sci(mxc),
                    sci(l2b),
                    sci(mxb)
                );
            }
            if order == OperatorOrder::Second {
                high.push(row);
                let rest: Vec<bool> = (0..np).map(|i| inside[i] && !band[i]).collect();
                let (cb_med, cb_max) = median_max(&f.conditions, &band);
                let (cr_med, cr_max) = median_max(&f.conditions, &rest);
                let _ = writeln!(
                    cost,
                    "{:<9} {:>8.3} us {:>8.1} {:>8.1} ns {:>6} {:>6} | {cb_med:>9.1} {cb_max:>9.1} | {cr_med:>9.1} {cr_max:>9.1}",
                    mode.name(),
                    f.build_s * 1e6 / f.rows as f64,
                    f.pairs as f64 / f.rows as f64,
                    f.build_s * 1e9 / f.pairs as f64,
                    f.first_order,
                    f.zeroth_order,
                );
            }
            if mode != MrMode::Hybrid {
                slice.push((mode, order, f.lap));
            }
        }
    }
    let _ = writeln!(
        text,
        "\nhigh-order stencils (3-D, rows inside the cube, built at most {chunk} at a time):"
    );
    let _ = writeln!(
        text,
        "mode      build/particle  pairs/p  build/pair  1st  0th |  cond band median / max | cond elsewhere median / max"
    );
    text.push_str(&cost);
    if let Some(path) = csv {
        let mut out = String::from("x,z,d,exact_lap");
        for (mode, order, _) in &slice {
            let o = if *order == OperatorOrder::Second {
                "high"
            } else {
                "zeroth"
            };
            let _ = write!(out, ",err_lap_{o}_{}", mode.name());
        }
        out.push('\n');
        for i in 0..np {
            let q = p(i);
            let d = spacing[i];
            if !(inside[i] && q[1] >= 0.5 && q[1] < 0.5 + d) {
                continue;
            }
            let _ = write!(out, "{},{},{},{:.9e}", q[0], q[2], d, exact_lap[i]);
            for (_, _, lap) in &slice {
                let _ = write!(out, ",{:.6e}", lap[i] - exact_lap[i]);
            }
            out.push('\n');
        }
        write(path, &out)?;
    }
    Ok((text, high))
}

/// The 2-D benchmark layout's high-order stencil cost and conditions, for comparison.
fn cost_2d() -> Result<String, String> {
    let (pos, spacing) = layout::band_layout(0.01, 0.005, 3.0 * K * 0.01);
    let mut particles = ParticleSet::<D2>::new();
    particles.add(&pos, &spacing).map_err(|e| e.to_string())?;
    let np = particles.len();
    let p = |i: usize| &pos[2 * i..2 * i + 2];
    let inside: Vec<bool> = (0..np)
        .map(|i| p(i).iter().all(|c| (0.0..=1.0).contains(c)))
        .collect();
    let w = 2.0 * K * 0.01;
    let band: Vec<bool> = (0..np)
        .map(|i| inside[i] && ((p(i)[1] - 0.25).abs() < w || (p(i)[1] - 0.75).abs() < w))
        .collect();
    let rest: Vec<bool> = (0..np).map(|i| inside[i] && !band[i]).collect();
    let phi: Vec<f64> = (0..np).map(|i| value(p(i))).collect();
    let mut text = String::from(
        "\nhigh-order stencils (2-D benchmark layout, d = 0.01 / 0.005, rows inside the square):\n",
    );
    text.push_str(
        "mode      build/particle  pairs/p  build/pair  1st  0th |  cond band median / max | cond elsewhere median / max\n",
    );
    for mode in [MrMode::Fixed, MrMode::Variable] {
        let f = fields(&particles, &phi, &inside, mode, OperatorOrder::Second, np);
        let (cb_med, cb_max) = median_max(&f.conditions, &band);
        let (cr_med, cr_max) = median_max(&f.conditions, &rest);
        let _ = writeln!(
            text,
            "{:<9} {:>8.3} us {:>8.1} {:>8.1} ns {:>6} {:>6} | {cb_med:>9.1} {cb_max:>9.1} | {cr_med:>9.1} {cr_max:>9.1}",
            mode.name(),
            f.build_s * 1e6 / f.rows as f64,
            f.pairs as f64 / f.rows as f64,
            f.build_s * 1e9 / f.pairs as f64,
            f.first_order,
            f.zeroth_order,
        );
    }
    Ok(text)
}

/// Writes `text` to `path`, creating its folder.
fn write(path: &str, text: &str) -> Result<(), String> {
    if let Some(dir) = std::path::Path::new(path).parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("{path}: {e}"))
}

/// Runs the command.
pub fn operators_3d(options: &Options) -> Result<(), String> {
    if options.n.is_empty() || options.n.iter().any(|&n| n < 4 || n % 4 != 0) {
        return Err("--n takes multiples of 4 (the band edges on both lattices)".into());
    }
    let pool = mrisph::parallel::thread_pool(options.threads).map_err(|e| e.to_string())?;
    let mut all = String::new();
    let mut emit = |s: &str| {
        print!("{s}");
        let _ = std::io::stdout().flush();
        all.push_str(s);
    };
    emit(&format!(
        "mrisph-bench operators-3d: {} thread(s)\n\n",
        options.threads
    ));
    let t0 = Instant::now();
    let mut highs: Vec<(usize, Vec<[f64; 4]>)> = Vec::new();
    let last = *options.n.last().unwrap();
    for &n in &options.n {
        let csv = if n == last {
            options.csv.as_deref()
        } else {
            None
        };
        let (text, high) = pool.install(|| resolution(n, options.chunk, csv))?;
        emit(&text);
        emit(&format!(
            "(n = {n}: {:.1} s so far)\n\n",
            t0.elapsed().as_secs_f64()
        ));
        highs.push((n, high));
    }
    if highs.len() > 1 {
        let mut text = String::from(
            "observed orders of the high-order errors (log(e1/e2)/log(n2/n1)), relative L2:\n",
        );
        text.push_str("n1 -> n2   mode      dGdx cube  dGdx band  lapG cube  lapG band\n");
        for w in highs.windows(2) {
            let ((n1, e1), (n2, e2)) = (&w[0], &w[1]);
            let ratio = (*n2 as f64 / *n1 as f64).ln();
            for (m, mode) in MrMode::ALL.iter().enumerate() {
                let o: Vec<f64> = (0..4).map(|k| (e1[m][k] / e2[m][k]).ln() / ratio).collect();
                let _ = writeln!(
                    text,
                    "{n1:>3} -> {n2:<3} {:<9} {:>9.2} {:>10.2} {:>10.2} {:>10.2}",
                    mode.name(),
                    o[0],
                    o[1],
                    o[2],
                    o[3]
                );
            }
        }
        emit(&text);
    }
    let text = pool.install(cost_2d)?;
    emit(&text);
    emit(&format!(
        "\ntotal {:.1} s (the hybrid mode's derivative rule is the variable mode's pair mean)\n",
        t0.elapsed().as_secs_f64()
    ));
    if let Some(path) = &options.out {
        write(path, &all)?;
    }
    Ok(())
}
