//! Times the building blocks of a step one by one on the Taylor-Green band layout (release).
//! `cargo run --release --example component_timing -- [SCALE] [THREADS] [JITTER]`
//!
//! JITTER (default 0) moves every coordinate by up to that fraction of the fine spacing (a
//! fixed pattern), for particles off the lattice as in a running flow. Each line is the median
//! of five timings after one untimed run.
use std::time::Instant;

use mrisph::kernel_sums::kernel_density;
use mrisph::neighbours::{CellGrid, GridPairs, ListPairs};
use mrisph::operators::fused_derivatives;
use mrisph::ppe::{PpeMatrix, PpeSolverKind, PpeWork};
use mrisph::step::{shifting_terms, ShiftingSettings, ShiftingTerms};
use mrisph::{
    layout, OperatorOrder, OperatorSettings, ParticleSet, PeriodicBox, Smoothing, SmoothingRule,
    Stencils,
};

fn time<F: FnMut()>(name: &str, mut f: F) {
    f();
    let mut v = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        f();
        v.push(t.elapsed().as_secs_f64() * 1e3);
    }
    v.sort_by(f64::total_cmp);
    println!("{name:<44} {:>8.2} ms", v[2]);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scale: f64 = args.get(1).map_or(1.0, |s| s.parse().unwrap());
    let threads: usize = args.get(2).map_or(1, |s| s.parse().unwrap());
    let jitter: f64 = args.get(3).map_or(0.0, |s| s.parse().unwrap());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (mut pos, sp) = layout::band_layout(0.01 / scale, 0.005 / scale, 0.0);
        for (k, x) in pos.iter_mut().enumerate() {
            *x += jitter * (0.005 / scale) * (0.7312 * k as f64).sin();
        }
        let mut p = ParticleSet::new();
        p.add(&pos, &sp).unwrap();
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
        let n = p.len();
        let st = OperatorSettings::default();
        let s = Smoothing::new(p.spacing(), st.smoothing_ratio).unwrap();
        let u: Vec<f64> = pos.chunks(2).map(|q| (6.0 * q[0]).sin() * q[1]).collect();
        let v: Vec<f64> = pos.chunks(2).map(|q| (5.0 * q[1]).cos() * q[0]).collect();
        let sh = ShiftingSettings::default();
        let mut g6 = vec![[[0.0; 2]; 3]; n];
        for rule in [SmoothingRule::PairMean, SmoothingRule::Large] {
            println!("-- {rule:?}, {n} particles, {threads} thread(s)");
            let mut nl = mrisph::NeighbourList::new();
            time("neighbour list build", || nl.build(&p, &s, rule).unwrap());
            println!("  pairs {}", nl.pair_count());
            let mut stn = Stencils::new();
            time("stencils build (list + high order)", || {
                stn.build(&p, &s, rule, OperatorOrder::Second, &st).unwrap()
            });
            let mut g = vec![0.0; 2 * n];
            let mut l = vec![0.0; n];
            time("gradient apply", || stn.gradient(&u, &mut g));
            time("laplacian apply", || stn.laplacian(&u, &mut l));
            let mut ppe = PpeMatrix::new();
            let vol: Vec<f64> = p.spacing().iter().map(|d| d * d).collect();
            time("PPE assemble", || ppe.assemble(&stn, &vol));
            let mut y = vec![0.0; n];
            time("PPE matvec", || ppe.multiply(&u, &mut y));
            // From zero to 1e-8: with a new hierarchy each solve, and with one kept.
            let b: Vec<f64> = pos
                .chunks(2)
                .map(|q| (7.0 * q[0]).sin() * (3.0 * q[1]).cos())
                .collect();
            let mut work = PpeWork::default();
            let mut x = vec![0.0; n];
            let amg = PpeSolverKind::BiCgStabAmg;
            time("PPE solve, AMG set up each time", || {
                x.fill(0.0);
                ppe.solve(amg, &b, &mut x, 1e-8, 500, 1, &mut work);
            });
            time("PPE solve, AMG kept", || {
                x.fill(0.0);
                ppe.solve(amg, &b, &mut x, 1e-8, 500, usize::MAX, &mut work);
            });
            let mut grid = CellGrid::new();
            time("grid rebuild", || grid.rebuild(&p, &s, rule).unwrap());
            let mut rows = Vec::new();
            let mut div = vec![0.0; n];
            time("grid + fused divergence", || {
                grid.rebuild(&p, &s, rule).unwrap();
                let pairs = GridPairs {
                    grid: &grid,
                    particles: &p,
                    smoothing: &s,
                    rule,
                };
                fused_derivatives(
                    &p,
                    &s,
                    rule,
                    &st,
                    &pairs,
                    [&u, &v],
                    |d| [d[0][0] + d[1][1]],
                    &mut div,
                    &mut rows,
                    &[],
                );
            });
            let mut cnt = [0usize; 1];
            time("grid visit count only", || {
                let pairs = GridPairs {
                    grid: &grid,
                    particles: &p,
                    smoothing: &s,
                    rule,
                };
                let mut c = 0;
                for i in 0..n {
                    mrisph::neighbours::PairVisitor::visit(&pairs, i, |_| c += 1);
                }
                cnt[0] = c;
            });
            time("grad C on grid", || {
                let pairs = GridPairs {
                    grid: &grid,
                    particles: &p,
                    smoothing: &s,
                    rule,
                };
                shifting_terms(&p, &s, rule, &pairs, &sh, ShiftingTerms::default(), &mut g6);
            });
            // The hybrid mode's pass: with the own-scale term and the close-pair separation.
            let mut hybrid_terms = ShiftingTerms::default();
            hybrid_terms.own_scale = true;
            hybrid_terms.separation = true;
            time("shifting terms (own scale, separation) on grid", || {
                let pairs = GridPairs {
                    grid: &grid,
                    particles: &p,
                    smoothing: &s,
                    rule,
                };
                shifting_terms(&p, &s, rule, &pairs, &sh, hybrid_terms, &mut g6);
            });
            time("grad C on list", || {
                let pairs = ListPairs {
                    list: &nl,
                    particles: &p,
                };
                shifting_terms(&p, &s, rule, &pairs, &sh, ShiftingTerms::default(), &mut g6);
            });
            time("density on list", || {
                let pairs = ListPairs {
                    list: &nl,
                    particles: &p,
                };
                kernel_density(&p, &s, rule, &pairs, 1000.0, &mut l);
            });
        }
    });
}
