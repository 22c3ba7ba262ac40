//! Exploration of Taylor-Green variants (development aid).
use mrisph::layout::band_layout;
use mrisph::solver::SourceForm;
use mrisph::taylor_green::TaylorGreen;
use mrisph::{MrMode, ParticleSet, SmoothingRule};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scale: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(0.4);
    let t_end: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(0.2);
    let variant = args.get(3).cloned().unwrap_or("hybrid".into());
    let own: f64 = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let (d_l, d_s) = (0.01 / scale, 0.005 / scale);
    let (pos, sp) = band_layout(d_l, d_s, 0.0);
    let mut p = ParticleSet::new();
    p.add(&pos, &sp).unwrap();
    let tg = TaylorGreen::RE_1E6;
    let mut s = tg.solver(&p).unwrap();
    let mut st = *s.settings();
    match variant.as_str() {
        "fixed" => s.set_mode(MrMode::Fixed),
        "variable" => s.set_mode(MrMode::Variable),
        "hybrid" => s.set_mode(MrMode::Hybrid),
        "hybrid-shift-pm" => {
            s.set_mode(MrMode::Hybrid);
            st.shifting.rule = Some(SmoothingRule::PairMean);
        }
        "hybrid-kg" => {
            s.set_mode(MrMode::Hybrid);
            st.source_form = SourceForm::KernelGradient;
        }
        _ => panic!("variant"),
    }
    st.shifting.own_scale_coefficient = own;
    s.set_settings(st).unwrap();
    let dt = 0.15 * d_s / 1.0;
    let steps = (t_end / dt).round() as usize;
    let band = 2.0 * 1.3 * d_l;
    let t0 = std::time::Instant::now();
    for k in 0..steps {
        if let Err(e) = s.step(dt) {
            println!("step {k} t={:.4} failed: {e}", s.time());
            break;
        }
        if k == 0 || (k + 1) % 20 == 0 || k + 1 == steps {
            let f = tg.figures(&s, band);
            let st = s.stats();
            println!(
                "step {:4} t={:.4} Ek {:.5} vel {:.3e} p {:.3e} band {:.3e} it {} res {:.1e} fb {}",
                k + 1,
                s.time(),
                f.energy_ratio,
                f.velocity_error,
                f.pressure_error,
                f.band_pressure_error,
                st.last_ppe_iterations,
                st.last_ppe_residual,
                st.last_fallbacks
            );
        }
    }
    let st = s.stats();
    println!("{} particles, {} steps, {:.1} ms/step: pred {:.2} build {:.2} solve {:.2} grad {:.2} shift {:.2} ms, mean PPE it {:.1}",
        s.len(), st.steps, t0.elapsed().as_secs_f64() * 1e3 / st.steps.max(1) as f64,
        st.times.prediction * 1e3 / st.steps as f64, st.times.ppe_build * 1e3 / st.steps as f64,
        st.times.ppe_solve * 1e3 / st.steps as f64, st.times.pressure_gradient * 1e3 / st.steps as f64,
        st.times.shifting * 1e3 / st.steps as f64, st.total_ppe_iterations as f64 / st.steps as f64);
}
