//! The Taylor-Green vortex (docs/method.md, "Benchmark 2") against its exact solution, in every
//! MR mode.

mod common;

use common::{parameter_code, stencils_on};
use mrisph::layout::{band_layout, uniform_layout};
use mrisph::step::Solver;
use mrisph::taylor_green::TaylorGreen;
use mrisph::{MrMode, ParticleSet};

/// The band layout with coarse and fine spacings `d_large` and `d_small`.
fn band(d_large: f64, d_small: f64) -> ParticleSet {
    let (pos, spacing) = band_layout(d_large, d_small, 0.0);
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    p
}

/// The band layout at resolution scale 0.4: 4,000 particles, d = 0.025 / 0.0125.
fn band_04() -> ParticleSet {
    band(0.025, 0.0125)
}

const D_LARGE: f64 = 0.025;
const DT: f64 = 0.15 * 0.0125; // the CFL rule, 1.875e-3 s

fn solver(tg: &TaylorGreen, particles: &ParticleSet, mode: MrMode) -> Solver {
    let mut s = tg.solver(particles).unwrap();
    s.set_mode(mode);
    s
}

/// From the exact state, the first step's pressure matches the exact pressure: relative L2 at
/// most 3e-2 in every mode (measured 1.14e-2 fixed, 1.29e-2 variable, 1.98e-2 hybrid; an
/// independent prototype: 1.2e-2 to 1.9e-2).
#[test]
fn first_step_pressure_matches_the_exact_pressure() {
    let tg = TaylorGreen::RE_1E6;
    let particles = band_04();
    for mode in MrMode::ALL {
        let mut s = solver(&tg, &particles, mode);
        // Start the PPE from zero so the exact warm start cannot help.
        s.set_pressure(&vec![0.0; s.len()]).unwrap();
        s.step(DT).unwrap();
        let f = tg.figures(&s, 2.0 * 1.3 * D_LARGE);
        println!(
            "{mode:?}: first-step pressure error {:.3e}",
            f.pressure_error
        );
        assert!(f.pressure_error <= 3e-2, "{mode:?}: {}", f.pressure_error);
        // The projection's first-order loss, 2 pi^2 U^2 dt^2 = 6.9e-5 of the energy (deviation
        // 11 of docs/method.md): measured 6.8e-5 (fixed) to 7.5e-5 (hybrid); bound 2e-4.
        assert!(
            (f.energy_ratio - 1.0).abs() <= 2e-4,
            "{mode:?}: energy ratio {}",
            f.energy_ratio
        );
    }
}

/// A short run to t = 0.2 s keeps E_k / E_k,exact >= 0.99, the pressure relative L2 <= 3e-2
/// and the velocity's <= 1e-2 in every mode (measured 0.9907 to 0.9923, 1.39e-2 to 2.10e-2 and
/// 4.0e-3 to 5.5e-3; prototype: 0.993 and 1.9e-2 to 2.3e-2 where it was stable).
#[test]
fn short_run_keeps_energy_and_pressure() {
    let tg = TaylorGreen::RE_1E6;
    let particles = band_04();
    for mode in MrMode::ALL {
        let mut s = solver(&tg, &particles, mode);
        s.set_threads(2).unwrap();
        let steps = (0.2 / DT).round() as usize;
        for k in 0..steps {
            s.step(DT)
                .unwrap_or_else(|e| panic!("{mode:?} step {k}: {e}"));
        }
        let f = tg.figures(&s, 2.0 * 1.3 * D_LARGE);
        println!(
            "{mode:?} at t = {:.4}: Ek ratio {:.5}, velocity {:.3e}, pressure {:.3e}, band {:.3e}, mean PPE iterations {:.1}",
            s.time(),
            f.energy_ratio,
            f.velocity_error,
            f.pressure_error,
            f.band_pressure_error,
            s.stats().total_ppe_iterations as f64 / s.stats().steps as f64
        );
        assert!(
            f.energy_ratio >= 0.99 && f.energy_ratio <= 1.0,
            "{mode:?} energy {}",
            f.energy_ratio
        );
        assert!(
            f.pressure_error <= 3e-2,
            "{mode:?} pressure {}",
            f.pressure_error
        );
        assert!(
            f.velocity_error <= 1e-2,
            "{mode:?} velocity {}",
            f.velocity_error
        );
    }
}

/// At Re = 100 on uniform particles (d = 0.02) the maximum speed decays as e^{-8 pi^2 nu t}
/// to within 2 % at t = 0.5 s (measured 0.80 % below: 0.6679 against 0.6733).
#[test]
fn viscous_decay_at_re_100() {
    let tg = TaylorGreen {
        speed: 1.0,
        viscosity: 0.01,
        density: 1000.0,
    };
    let (pos, spacing) = uniform_layout(0.02);
    let mut particles = ParticleSet::new();
    particles.add(&pos, &spacing).unwrap();
    let mut s = solver(&tg, &particles, MrMode::Hybrid);
    let dt: f64 = 0.15 * 0.02;
    let steps = (0.5 / dt).round() as usize;
    let max_speed = |s: &Solver| {
        let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
        u.iter()
            .zip(v)
            .map(|(a, b)| (a * a + b * b).sqrt())
            .fold(0.0, f64::max)
    };
    let u0 = max_speed(&s);
    for _ in 0..steps {
        s.step(dt).unwrap();
    }
    let expected = (tg.decay_rate() * s.time()).exp();
    let ratio = max_speed(&s) / u0;
    println!(
        "Re 100: max speed ratio {ratio:.5}, exact {expected:.5} at t = {:.3}",
        s.time()
    );
    assert!(
        (ratio / expected - 1.0).abs() < 0.02,
        "{ratio} vs {expected}"
    );
}

/// The projection's first-order energy loss (docs/method.md, deviation 11): with the PPE at
/// r^n + theta dt u*, a particle loses (2 theta - 1) dt^2 |grad p / rho0|^2 per step, and for
/// this vortex <|grad p / rho0|^2> / <|u|^2> = 2 pi^2 U^2, so going from theta = 1 to 0.6 saves
/// 0.8 * 2 pi^2 U^2 dt of the energy per second. Measured on the coarse band layout
/// (d = 0.05 / 0.025, hybrid, 53 steps, the carried divergence removed as by default):
/// 5.79e-2 against 5.92e-2 predicted, 2.2 % off (6.6e-2 without the removal); bound 10 %.
#[test]
fn ppe_position_fraction_removes_the_first_order_energy_loss() {
    let p = band(0.05, 0.025);
    let tg = TaylorGreen::RE_1E6;
    let dt = 0.15 * 0.025;
    let code = parameter_code("PPE_POSITION_FRACTION");
    let loss_per_second = |theta: f64| {
        let mut s = solver(&tg, &p, MrMode::Hybrid);
        s.set_parameter(code, theta).unwrap();
        let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
        let d = s.particles().spacing();
        let e0: f64 = (0..u.len())
            .map(|i| 0.5 * tg.density * d[i] * d[i] * (u[i] * u[i] + v[i] * v[i]))
            .sum();
        for _ in 0..53 {
            s.step(dt).unwrap();
        }
        -s.stats().energy.total() / (e0 * s.time())
    };
    let (study, earlier) = (loss_per_second(1.0), loss_per_second(0.6));
    let predicted = 0.8 * 2.0 * std::f64::consts::PI.powi(2) * tg.speed.powi(2) * dt;
    let saved = study - earlier;
    println!("theta 1 loses {study:.4e}/s, 0.6 {earlier:.4e}/s: saved {saved:.4e}, predicted {predicted:.4e}");
    assert!(
        (saved - predicted).abs() <= 0.1 * predicted,
        "theta 1 loses {study:.4e}/s, 0.6 {earlier:.4e}/s: saved {saved:.4e}, predicted {predicted:.4e}"
    );
}

/// The root mean square of the high-order divergence (h_large rule, the hybrid mode's source
/// rule) of the solver's velocity at its positions.
fn rms_divergence(s: &Solver) -> f64 {
    use mrisph::{OperatorOrder, OperatorSettings, SmoothingRule};
    let p = s.particles();
    let settings = OperatorSettings::default();
    let stencils = stencils_on(p, SmoothingRule::Large, OperatorOrder::Second, &settings);
    let u = s.velocity();
    let mut div = vec![0.0; p.len()];
    stencils.divergence(&[&u[0], &u[1]], &mut div);
    (div.iter().map(|d| d * d).sum::<f64>() / div.len() as f64).sqrt()
}

/// Deviation 11's carried divergence (docs/method.md): with the PPE at r^n + theta dt u* and the
/// source (rho0 / (theta dt)) div u*, a divergence that u^n already has is multiplied by
/// 1 - 1/theta per step (-2/3 at theta = 0.6); with MRISPH_PARAM_PPE_CARRIED_DIVERGENCE (the
/// default) the source takes (1/theta - 1) div u^n at r^n back and the step removes it as with
/// theta = 1. u^n is the vortex plus the divergent field a grad phi, phi = cos(2 pi x)
/// cos(2 pi y), |a grad phi| <= 0.1 U; one step, shifting off; the ratio of the RMS
/// divergence after the step to that before. Measured, hybrid: theta = 1: 0.06695; 0.6 without:
/// 0.5677 (2/3 less what the projection's discretisation removes); 0.6 with: 0.06696, 2.5e-4 of
/// it from theta = 1 (bound 1e-3). Fixed: 0.07967, 0.5458, 0.07969 (the divergence from the
/// viscous fit), the same to six digits inviscid (from a fit of its own).
#[test]
fn a_carried_divergence_is_removed_below_theta_one() {
    let p = band(0.05, 0.025);
    let tg = TaylorGreen::RE_1E6;
    let code = parameter_code;
    let tau = 2.0 * std::f64::consts::PI;
    let a = 0.1 * tg.speed / tau;
    let ratio = |(mode, inviscid): (MrMode, bool), theta: f64, carried: f64| {
        let mut s = solver(&tg, &p, mode);
        if inviscid {
            s.set_parameter(code("VISCOSITY"), 0.0).unwrap();
        }
        s.set_parameter(code("PPE_POSITION_FRACTION"), theta)
            .unwrap();
        s.set_parameter(code("PPE_CARRIED_DIVERGENCE"), carried)
            .unwrap();
        s.set_parameter(code("SHIFTING_COEFFICIENT"), 0.0).unwrap();
        let (x, y) = (s.particles().x().to_vec(), s.particles().y().to_vec());
        let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
        let velocity: Vec<f64> = (0..x.len())
            .flat_map(|i| {
                let (sx, cx) = (tau * x[i]).sin_cos();
                let (sy, cy) = (tau * y[i]).sin_cos();
                [u[i] - a * tau * sx * cy, v[i] - a * tau * cx * sy]
            })
            .collect();
        s.set_velocity(&velocity).unwrap();
        let before = rms_divergence(&s);
        s.step(0.15 * 0.025).unwrap();
        rms_divergence(&s) / before
    };
    // Fixed and inviscid: no viscous fit to share, the carried divergence has a fit of its own.
    for mode in [
        (MrMode::Hybrid, false),
        (MrMode::Fixed, false),
        (MrMode::Fixed, true),
    ] {
        let study = ratio(mode, 1.0, 1.0);
        let (plain, carried) = (ratio(mode, 0.6, 0.0), ratio(mode, 0.6, 1.0));
        println!(
            "{mode:?}: theta 1: {study:.6}, 0.6 plain: {plain:.6}, 0.6 carried removed: {carried:.6}"
        );
        assert!(
            study < 0.1,
            "{mode:?}: theta = 1 leaves {study} of the divergence"
        );
        assert!(
            (carried - study).abs() <= 1e-3 * study,
            "{mode:?}: theta 0.6 with the carried divergence removed leaves {carried}, theta 1 {study}"
        );
        assert!(
            (0.5..=0.7).contains(&plain),
            "{mode:?}: theta 0.6 plain leaves {plain} (1/theta - 1 = 2/3)"
        );
    }
}
