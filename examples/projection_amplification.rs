//! The measurement behind the scale-selective velocity filter (docs/method.md, deviations):
//! the discrete projection u <- u - G L^-1 D u applied repeatedly to a random velocity field on
//! the fixed two-resolution band lattice (no motion; the PPE solved by sparse LU, so no solver
//! error), with h_large operators and with pair-mean operators. An exact projection would
//! reach a fixed point after one application; this one, L not being D G, keeps changing the
//! field, and with the pair mean some particle-scale modes grow.
//!
//! ```text
//! cargo run --release --example projection_amplification -- [SCALE] [APPLICATIONS]
//! ```
//! Defaults: scale 0.4 (4,000 particles), 60 applications. Prints the RMS velocity after every
//! 10 applications and the mean growth per application over the last 40.

use mrisph::layout::band_layout;
use mrisph::ppe::{PpeMatrix, PpeSolverKind, PpeWork};
use mrisph::{
    OperatorOrder, OperatorSettings, ParticleSet, PeriodicBox, Smoothing, SmoothingRule, Stencils,
};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numeric arguments: SCALE APPLICATIONS"))
        .collect();
    let scale = args.first().copied().unwrap_or(0.4);
    let applications = args.get(1).copied().unwrap_or(60.0) as usize;
    let (pos, spacing) = band_layout(0.01 / scale, 0.005 / scale, 0.0);
    let mut particles = ParticleSet::new();
    particles.add(&pos, &spacing).expect("valid layout");
    particles.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
    let n = particles.len();
    let settings = OperatorSettings::default();
    let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio).unwrap();
    let volumes: Vec<f64> = spacing.iter().map(|d| d * d).collect();
    println!("{n} particles, {applications} applications of u <- u - G L^-1 D u");
    for (name, rule) in [
        ("h_large", SmoothingRule::Large),
        ("pair mean", SmoothingRule::PairMean),
    ] {
        let mut st = Stencils::new();
        st.build(
            &particles,
            &smoothing,
            rule,
            OperatorOrder::Second,
            &settings,
        )
        .expect("stencils");
        let mut ppe = PpeMatrix::new();
        ppe.assemble(&st, &volumes);
        let mut work = PpeWork::default();
        // A random field with a fixed seed (64-bit LCG).
        let mut state = 0x5eed_u64;
        let mut random = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            2.0 * ((state >> 11) as f64 / (1u64 << 53) as f64) - 1.0
        };
        let mut u: Vec<f64> = (0..n).map(|_| random()).collect();
        let mut v: Vec<f64> = (0..n).map(|_| random()).collect();
        let (mut div, mut p, mut grad) = (vec![0.0; n], vec![0.0; n], vec![0.0; 2 * n]);
        let rms = |u: &[f64], v: &[f64]| {
            (u.iter().chain(v).map(|x| x * x).sum::<f64>() / n as f64).sqrt()
        };
        let mut history = vec![rms(&u, &v)];
        print!("{name:>9}: {:.4}", history[0]);
        for k in 1..=applications {
            st.divergence(&[&u, &v], &mut div);
            p.fill(0.0);
            let report = ppe.solve(PpeSolverKind::SparseLu, &div, &mut p, 1e-6, 1, 1, &mut work);
            assert!(report.converged, "LU solve failed: {report:?}");
            st.gradient(&p, &mut grad);
            for i in 0..n {
                u[i] -= grad[2 * i];
                v[i] -= grad[2 * i + 1];
            }
            history.push(rms(&u, &v));
            if k % 10 == 0 {
                print!(" -> {:.4} ({k})", history[k]);
            }
        }
        let span = 40.min(applications.saturating_sub(1)).max(1);
        let last = history[applications];
        let before = history[applications - span];
        println!(
            "\n{name:>9}: growth per application over the last {span}: {:+.3} %",
            100.0 * ((last / before).powf(1.0 / span as f64) - 1.0)
        );
    }
}
