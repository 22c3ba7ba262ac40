//! Wall-bounded cases at a small size (docs/method.md, "Benchmarks 3 to 6"): channel flow
//! against the series solution, the still tank, the standing wave's period, and the checks of
//! wall layouts.

mod common;

use common::{parameter_code, run_to, state_bits};
use mrisph::cases::{dam_break, poiseuille, tank, wave, Case, Layout, G};
use mrisph::{MrMode, ParticleKind, ParticleSet, PeriodicBox, Solver};

/// Channel flow from rest (Re = 10, 16 fine spacings across, 32 in the variable mode): velocity
/// rel L2 against the series solution at t = 0.1, 0.3 and 0.8 H^2/nu and against the steady
/// profile at the end, in every mode on the multi-resolution layout and on the uniform one. The
/// variable-mode runs have the benchmark's 32 spacings: their velocity filter (eps = 0.03,
/// docs/method.md, deviation 3) acts on the no-slip shear next to the walls, and at 16 spacings
/// their steady errors are 2.0e-2 (MR) and 1.3e-2 (uniform; the MR run's 8.0e-3 at 32). Each
/// error is bounded by twice its measured value (the table below), and never above the
/// benchmark's targets (2e-2 transient, 1e-2 steady, 1e-3 U_max wall-normal RMS).
#[test]
fn channel_flow_matches_the_series_solution() {
    // Measured rel L2 at t = 0.1, 0.3, 0.8 H^2/nu and steady, and the largest wall-normal RMS.
    for (layout, mode, n, measured, normal) in [
        (
            Layout::MultiResolution,
            MrMode::Fixed,
            16,
            [7.18e-3, 7.65e-4, 3.24e-5, 3.78e-4],
            2.03e-5,
        ),
        (
            Layout::MultiResolution,
            MrMode::Variable,
            32,
            [3.22e-3, 5.35e-3, 7.67e-3, 8.02e-3],
            2.35e-5,
        ),
        (
            Layout::MultiResolution,
            MrMode::Hybrid,
            16,
            [4.62e-3, 4.14e-3, 7.14e-3, 7.49e-3],
            1.28e-5,
        ),
        (
            Layout::Uniform,
            MrMode::Hybrid,
            16,
            [4.11e-3, 4.40e-3, 4.37e-3, 4.72e-3],
            1.38e-4,
        ),
        (
            Layout::Uniform,
            MrMode::Variable,
            32,
            [4.45e-3, 5.87e-3, 6.41e-3, 6.75e-3],
            6.77e-5,
        ),
    ] {
        let case = poiseuille::case(n, layout).unwrap();
        let mut s = case.solver(mode, 2).unwrap();
        let dt = 0.125 * case.d_fine * case.d_fine / poiseuille::VISCOSITY;
        let scale = poiseuille::HEIGHT.powi(2) / poiseuille::VISCOSITY;
        let normal_bound = f64::min(2.0 * normal, 1e-3);
        for (k, t) in [0.1, 0.3, 0.8].into_iter().enumerate() {
            run_to(&mut s, t * scale, dt);
            let time = s.time();
            let (e, v) = poiseuille::errors(&s, |y| poiseuille::velocity(y, time));
            assert!(
                e <= f64::min(2.0 * measured[k], 2e-2),
                "{layout:?} {mode:?} t = {t} H^2/nu: rel L2 {e:.3e} (measured {:.2e})",
                measured[k]
            );
            assert!(
                v <= normal_bound,
                "{layout:?} {mode:?}: wall-normal RMS {v:.3e} U_max (measured {normal:.2e})"
            );
        }
        let (e, _) = poiseuille::errors(&s, poiseuille::steady);
        assert!(
            e <= f64::min(2.0 * measured[3], 1e-2),
            "{layout:?} {mode:?} steady: rel L2 {e:.3e} (measured {:.2e})",
            measured[3]
        );
    }
}

/// Still water (10 spacings over the depth, the fine bottom half in the MR layout) stays at
/// rest to t = 20 sqrt(H/g): hydrostatic to round-off below the flagged surface, at rest to
/// round-off, the surface height where it started, the flags on the top layer only, no particle
/// in a wall. Measured (pressure rel L2, max speed / sqrt(gH), surface drift): uniform hybrid
/// 1.85e-8, 5.5e-10, 3.0e-9; MR hybrid 8.1e-8, 2.1e-9, 2.6e-11; MR fixed 6.9e-9, 5.2e-9,
/// 3.6e-10; MR variable 1.4e-8, 1.4e-9, 2.6e-10. The bounds are three times each run's
/// pressure and speed (the benchmark's targets, 1e-2 and 1e-3, are four to five orders above
/// them) and
/// 1e-8 of the drift for all: the step is bitwise the same whatever the threads, so the
/// margin only covers the rounding's accumulation over the 633 steps under another compiler.
/// These are the PPE tolerance's (1e-8) footprint: from the last pressure alone
/// (`PPE_WARM_START_ORDER` 0) the same runs measured 1.0e-8, 4.6e-10, 1.0e-11 (uniform
/// hybrid), 1.1e-7, 6.0e-10, 6.3e-10 (MR hybrid), 4.0e-8, 5.2e-10, 9.4e-10 (MR fixed) and
/// 3.3e-9, 3.8e-10, 3.4e-10 (MR variable), with 274, 437, 267, 441 PPE iterations in all
/// against 159, 202, 243, 223 with the default extrapolated warm start, which carries each
/// solve's error within the tolerance into the next guess instead of repeating the last one.
#[test]
fn still_tank_stays_hydrostatic() {
    for (layout, mode, pressure_bound, speed_bound) in [
        (Layout::Uniform, MrMode::Hybrid, 5.6e-8, 1.7e-9),
        (Layout::MultiResolution, MrMode::Hybrid, 2.5e-7, 6.4e-9),
        (Layout::MultiResolution, MrMode::Fixed, 2.1e-8, 1.6e-8),
        (Layout::MultiResolution, MrMode::Variable, 4.2e-8, 4.2e-9),
    ] {
        let case = tank::case(10, layout).unwrap();
        let mut s = case.solver(mode, 2).unwrap();
        let start = tank::figures(&s, &case.particles);
        assert_eq!(start.top_missed + start.interior_flagged, 0, "{start:?}");
        let dt = 0.1 * (case.d_fine / G).sqrt();
        run_to(&mut s, 20.0 * (tank::DEPTH / G).sqrt(), dt);
        let f = tank::figures(&s, &case.particles);
        let what = format!("{layout:?} {mode:?}: {f:?}");
        assert!(f.pressure_error <= pressure_bound, "{what}");
        assert!(f.max_speed <= speed_bound, "{what}");
        let drift = (f.surface_height - start.surface_height).abs() / start.surface_height;
        assert!(drift <= 1e-8, "{what}: drift {drift:.2e}");
        assert_eq!(f.interior_flagged + f.top_missed + f.outside, 0, "{what}");
    }
}

/// The elevation at the left wall (t, eta) of a standing wave in the hybrid mode, from rest
/// over `periods` linear periods with dt = `dt_scale` sqrt(d_fine / g); `after_step` sees the
/// solver after each step.
fn wave_record(
    case: &Case,
    dt_scale: f64,
    periods: f64,
    mut after_step: impl FnMut(&Solver),
) -> Vec<(f64, f64)> {
    let mut s = case.solver(MrMode::Hybrid, 2).unwrap();
    let dt = dt_scale * (case.d_fine / G).sqrt();
    let mut series = vec![(0.0, wave::elevation_at_wall(&s, case.d_fine))];
    while s.time() < periods * wave::linear_period() {
        s.step(dt).unwrap();
        series.push((s.time(), wave::elevation_at_wall(&s, case.d_fine)));
        after_step(&s);
    }
    series
}

/// The fit of an elevation record of an A = 0.02 L wave: a standing wave by the driver's test
/// (residual at most 0.1 A) whose fitted period is within `bound` of linear theory.
fn fitted_standing_wave(series: &[(f64, f64)], bound: f64) -> wave::ElevationFit {
    let fit = wave::fit_elevation(series).expect("a record of at least 1.5 periods");
    let ratio = fit.period / wave::linear_period();
    assert!(
        (ratio - 1.0).abs() <= bound,
        "fitted period ratio {ratio}: {fit:?}"
    );
    assert!(
        fit.residual_rms <= 0.1 * 0.02,
        "not a standing wave: {fit:?}"
    );
    fit
}

/// A standing wave (A = 0.02 L, 40 spacings over L, uniform, hybrid) oscillates with the
/// linear period: the first mode's period fitted to the elevation at the wall over 1.8 periods
/// (`wave::fit_elevation`, which separates it from the free second mode that the start from
/// rest excites) within 2.5 % (measured 2.0 % at this size; the excess is first order in the
/// spacing: 1.04 % at 80 spacings, where the benchmark's bound is 2 %), and the first interval
/// between down-crossings within 2 % as before (measured 1.2 %: the free second mode shifts the
/// crossings).
#[test]
fn standing_wave_keeps_the_linear_period() {
    let case = wave::case(40, Layout::Uniform, 0.02).unwrap();
    let period = wave::linear_period();
    let series = wave_record(&case, 0.1, 1.8, |_| ());
    let fit = fitted_standing_wave(&series, 2.5e-2);
    // Fitted residual measured 0.0014 A; bound 0.004 A.
    assert!(fit.residual_rms <= 0.004 * 0.02, "{fit:?}");
    let (periods, amplitudes) = wave::periods_and_amplitudes(&series);
    assert!(!periods.is_empty(), "no full period in {series:?}");
    let ratio = periods[0] / period;
    assert!((ratio - 1.0).abs() <= 2e-2, "period ratio {ratio}");
    // Half peak-to-peak over the period against the initial 0.02 m: the first-order time
    // integration damps about exp(-pi omega dt) a period (0.92 at this dt; measured 0.94).
    assert!(amplitudes[0] > 0.9 * 0.02, "amplitude {amplitudes:?}");
    // The free second mode is second order in A: (pi A / L) A = 1.3e-3 m sets its scale
    // (measured 5.7e-4 m here, 6.5e-4 m at 80 spacings, 1.7e-4 m with A = 0.01 L).
    assert!(fit.second_mode < 1.3e-3, "{fit:?}");
}

/// The MR standing wave (the benchmark's layout: L/40 below a fine band of L/80 within L/8 of
/// the surface, hybrid mode, the driver's dt = 0.05 sqrt(d_fine / g)) over 1.8 periods: the
/// first mode's fitted period within the benchmark's 2 % (measured 1.75 %; 1.71 % over the
/// driver's 4 periods), with no interface particle flagged (the fine band's lowest rows lie
/// more than 8 fine spacings below the surface).
#[test]
fn mr_standing_wave_keeps_the_linear_period() {
    let case = wave::case(40, Layout::MultiResolution, 0.02).unwrap();
    let mut deep_flags = 0;
    let series = wave_record(&case, 0.05, 1.8, |s| {
        let p = s.particles();
        deep_flags += (0..p.len())
            .filter(|&i| s.free_surface()[i] && p.y()[i] < wave::DEPTH - 8.0 * case.d_fine)
            .count();
    });
    assert_eq!(deep_flags, 0);
    let fit = fitted_standing_wave(&series, 2e-2);
    // Fitted residual measured 0.0022 A; bound 0.006 A.
    assert!(fit.residual_rms <= 0.006 * 0.02, "{fit:?}");
}

/// The first steps of the dam break: the front leaves the column and advances along the floor
/// without a refused step, at the speed of the experiments' early stage (T <= 0.8): within
/// 1.5 % of Koshizuka and Oka's front at T = 0.8.
#[test]
fn dam_break_front_starts_to_advance() {
    let case = dam_break::case(10, Layout::Uniform).unwrap();
    let mut s = case.solver(MrMode::Hybrid, 2).unwrap();
    let unit = dam_break::time_unit();
    while s.time() < 0.8 * unit {
        let dt = s.suggest_dt(0.2).unwrap();
        s.step(dt).unwrap();
    }
    let z = dam_break::front(&s) / dam_break::WIDTH;
    let reference = dam_break::interpolate(&dam_break::KOSHIZUKA_OKA, s.time() / unit).unwrap();
    // Measured 0.5 % ahead (Z/a 1.2886 against 1.2820) at 10 particles over the column width;
    // bound 1.5 %.
    assert!(
        (z - reference).abs() <= 0.015 * reference,
        "Z/a {z} against {reference}"
    );
}

/// The MR dam break with walls of two spacings (a fine skin of two layers, coarse layers behind)
/// against fine walls throughout, coarse spacing a/8: the solver accepts it (it refuses 2 or 3
/// fine layers alone, or 2 fine + 1 coarse), it has 504 wall particles instead of 850, and the
/// front at T = 0.8 is the same within 0.4 % (0.14 % measured; the uniform layout's front is
/// 0.7 % ahead, walls of 3 coarse layers 1.2 %).
#[test]
fn graded_walls_give_the_dam_break_front_of_fine_walls() {
    let unit = dam_break::time_unit();
    let front = |case: &mrisph::cases::Case| {
        let mut s = case.solver(MrMode::Hybrid, 2).unwrap();
        while s.time() < 0.8 * unit {
            let dt = s.suggest_dt(0.2).unwrap();
            s.step(dt).unwrap();
        }
        dam_break::front(&s) / dam_break::WIDTH
    };
    let fine = dam_break::case(8, Layout::MultiResolution).unwrap();
    let graded = dam_break::case_with_graded_walls(8).unwrap();
    assert_eq!(
        (graded.particles.wall_count(), fine.particles.wall_count()),
        (504, 850)
    );
    let (zf, zg) = (front(&fine), front(&graded));
    // Measured 0.14 %; bound 0.4 %.
    assert!((zg / zf - 1.0).abs() <= 0.004, "Z/a {zg} graded, {zf} fine");
}

fn fluid_block(p: &mut ParticleSet, min: [f64; 2], max: [f64; 2], d: f64) {
    let (q, s) = mrisph::layout::block(min, max, d).unwrap();
    p.add(&q, &s).unwrap();
}

fn walls(p: &mut ParticleSet, d: f64, layers: usize) {
    let (q, s) = mrisph::layout::tank_walls([0.0, 0.0], [1.0, 1.0], d, layers).unwrap();
    p.add_kind(ParticleKind::Wall, &q, &s).unwrap();
}

/// Bad wall layouts are refused with a message that names the place.
#[test]
fn bad_wall_layouts_are_named() {
    let d = 0.1;
    let message = |p: &ParticleSet| Solver::new(p).expect_err("refused").to_string();
    // Walls only.
    let mut p = ParticleSet::new();
    walls(&mut p, d, 3);
    assert!(message(&p).contains("fluid"), "{}", message(&p));
    // A wall of 2 layers where 3 are needed (2 k d - d/2 = 2.1 d).
    let mut p = ParticleSet::new();
    fluid_block(&mut p, [0.0, 0.0], [1.0, 0.5], d);
    walls(&mut p, d, 2);
    let m = message(&p);
    assert!(m.contains("wall") && m.contains("particle"), "{m}");
    // A fluid particle inside the wall (closer than half a spacing to a wall particle).
    let mut p = ParticleSet::new();
    fluid_block(&mut p, [0.0, 0.0], [1.0, 0.5], d);
    p.add(&[-0.06, 0.25], &[d]).unwrap();
    walls(&mut p, d, 3);
    let m = message(&p);
    assert!(
        m.contains("fluid particle 50") && m.contains("closer than half"),
        "{m}"
    );
    // Walls deep enough at k = 1.3 are too thin at k = 2, which the solver refuses unchanged.
    let mut p = ParticleSet::new();
    fluid_block(&mut p, [0.0, 0.0], [1.0, 0.5], d);
    walls(&mut p, d, 3);
    let mut s = Solver::new(&p).unwrap();
    let code = mrisph::step::PARAMETERS
        .iter()
        .find(|q| q.name == "SMOOTHING_RATIO")
        .unwrap()
        .code;
    let m = s.set_parameter(code, 2.0).unwrap_err().to_string();
    assert!(m.contains("deep") && m.contains("layers"), "{m}");
    assert_eq!(s.parameter(code).unwrap(), 1.3);
    // Periodic along x, which the side walls close.
    let mut p = ParticleSet::new();
    fluid_block(&mut p, [0.0, 0.0], [1.0, 0.5], d);
    walls(&mut p, d, 3);
    p.set_periodic(Some(
        PeriodicBox::with_axes([true, false], [-0.3, 0.0], [1.3, 1.0]).unwrap(),
    ));
    assert!(message(&p).contains("periodic along x"), "{}", message(&p));
}

/// The suggested time step is the smallest of its three limits.
#[test]
fn suggested_time_step_takes_the_smallest_limit() {
    let case = tank::case(10, Layout::Uniform).unwrap();
    let mut s = case.solver(MrMode::Hybrid, 1).unwrap();
    let d = case.d_fine;
    let body = 0.25 * (d / G).sqrt();
    assert_eq!(s.suggest_dt(0.25).unwrap(), body);
    let n = s.len();
    let mut vel = vec![0.0; 2 * n];
    vel[0] = 2.0;
    s.set_velocity(&vel).unwrap();
    assert_eq!(s.suggest_dt(0.25).unwrap(), (0.25 * d / 2.0).min(body));
    let mut settings = *s.settings();
    settings.viscosity = 1.0;
    s.set_settings(settings).unwrap();
    assert_eq!(s.suggest_dt(0.25).unwrap(), 0.125 * d * d);
    assert!(s.suggest_dt(0.0).is_err() && s.suggest_dt(1.5).is_err());
}

/// A checkpoint of a wall-bounded run keeps the kinds, the periodic axes and every setting
/// (non-default ones included), and the run continues bitwise.
#[test]
fn checkpoints_keep_kinds_axes_and_settings() {
    use mrisph::io::checkpoint::{load, save};
    let dir = std::env::temp_dir().join(format!("mrisph-walls-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("channel.ckpt");
    let case = poiseuille::case(8, Layout::Uniform).unwrap();
    let mut s = case.solver(MrMode::Fixed, 2).unwrap();
    for (name, value) in [
        ("FREE_SURFACE_THRESHOLD", 1.6),
        ("SLIP_WALLS", 0.0),
        ("MAX_CFL", 0.4),
    ] {
        let code = mrisph::step::PARAMETERS
            .iter()
            .find(|p| p.name == name)
            .unwrap()
            .code;
        s.set_parameter(code, value).unwrap();
    }
    let dt = 0.125 * case.d_fine * case.d_fine / poiseuille::VISCOSITY;
    for _ in 0..3 {
        s.step(dt).unwrap();
    }
    save(&s, &path).unwrap();
    let mut resumed = load(&path).unwrap();
    assert_eq!(resumed.settings(), s.settings());
    assert_eq!(resumed.particles().kinds(), s.particles().kinds());
    assert_eq!(resumed.particles().periodic(), s.particles().periodic());
    assert_eq!(resumed.mode(), MrMode::Fixed);
    for _ in 0..2 {
        s.step(dt).unwrap();
        resumed.step(dt).unwrap();
    }
    assert_eq!(state_bits(&resumed), state_bits(&s));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes a checkpoint file of format `version` around `payload`: magic, version, length,
/// payload, CRC-32 (the layout of src/io/checkpoint.rs).
fn write_checkpoint_file(path: &std::path::Path, version: u32, payload: &[u8]) {
    let mut body = version.to_le_bytes().to_vec();
    body.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    body.extend_from_slice(payload);
    let mut file = b"MRISPHCK".to_vec();
    file.extend_from_slice(&body);
    file.extend_from_slice(&mrisph::io::checkpoint::crc32(&body).to_le_bytes());
    std::fs::write(path, file).unwrap();
}

/// A Taylor-Green solver on the uniform layout (d = 0.1) after `prepare`, saved into a fresh
/// temporary directory named after `tag`: the directory, the solver and the checkpoint's payload
/// as formats 2 to 4 lay it out (the bytes between the length and the CRC, without the
/// dimension byte that format 5 puts first).
fn saved_taylor_green(
    tag: &str,
    prepare: impl FnOnce(&mut Solver),
) -> (std::path::PathBuf, Solver, Vec<u8>) {
    let dir = std::env::temp_dir().join(format!("mrisph-walls-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (pos, spacing) = mrisph::layout::uniform_layout(0.1);
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    let mut s = mrisph::taylor_green::TaylorGreen::RE_1E6
        .solver(&p)
        .unwrap();
    prepare(&mut s);
    let current = dir.join("current.ckpt");
    mrisph::io::checkpoint::save(&s, &current).unwrap();
    let data = std::fs::read(&current).unwrap();
    assert_eq!(data[20], 2, "format 5 records the dimension first");
    let payload = data[21..data.len() - 4].to_vec();
    (dir, s, payload)
}

/// A version-2 checkpoint (before wall particles: no kinds, periodic on both axes) is still
/// read, every particle fluid. The file is made from a current one by removing the kinds, the
/// axis flags and the energy budget (the 32 bytes before the thread count).
#[test]
fn version_2_checkpoints_are_still_read() {
    let (dir, s, payload) = saved_taylor_green("v2", |_| {});
    let n = s.particles().len();
    let kinds_at = 8 + 24 * n;
    assert_eq!(payload[kinds_at + n], 2, "per-axis periodicity code");
    let mut v2_payload = payload[..kinds_at].to_vec();
    v2_payload.push(1);
    let threads_at = payload.len() - 8;
    v2_payload.extend_from_slice(&payload[kinds_at + n + 3..threads_at - 32]);
    v2_payload.extend_from_slice(&payload[threads_at..]);
    let v2 = dir.join("v2.ckpt");
    write_checkpoint_file(&v2, 2, &v2_payload);
    let loaded = mrisph::io::checkpoint::load::<mrisph::D2>(&v2).unwrap();
    assert_eq!(loaded.particles().fluid_count(), n);
    assert_eq!(loaded.particles().periodic(), s.particles().periodic());
    assert_eq!(state_bits(&loaded), state_bits(&s));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The checkpoint's (code u32, value f64) pair of a parameter.
fn parameter_pair(code: u32, value: f64) -> Vec<u8> {
    let mut b = code.to_le_bytes().to_vec();
    b.extend_from_slice(&value.to_le_bytes());
    b
}

/// A checkpoint payload without the parameters from `first` (stored with `value`) to the last
/// of the table, which are stored in code order after their count: the payload of a file
/// written before those parameters existed, and where the count was.
fn without_parameters_from(payload: &[u8], first: u32, value: f64) -> (Vec<u8>, usize) {
    let total = mrisph::step::PARAMETERS.len();
    let at = payload
        .windows(12)
        .position(|w| w == parameter_pair(first, value).as_slice())
        .expect("the first removed parameter is stored");
    let count_at = at - first as usize * 12 - 8;
    assert_eq!(
        &payload[count_at..count_at + 8],
        &(total as u64).to_le_bytes()
    );
    let end = count_at + 8 + total * 12;
    let mut old = payload[..count_at].to_vec();
    old.extend_from_slice(&(first as u64).to_le_bytes());
    old.extend_from_slice(&payload[count_at + 8..at]);
    old.extend_from_slice(&payload[end..]);
    (old, count_at)
}

/// The solver a build that stored the parameters up to code `first` only would write and read
/// back: `payload` (from [`saved_taylor_green`]) without them (`value`: the first one's stored
/// value), written to `dir`/before.ckpt as format `version` (from 5 on, the dimension first).
fn load_without_parameters(
    dir: &std::path::Path,
    payload: &[u8],
    first: u32,
    value: f64,
    version: u32,
) -> Solver {
    let (old, _) = without_parameters_from(payload, first, value);
    let file = if version >= 5 {
        let mut file = vec![2u8];
        file.extend_from_slice(&old);
        file
    } else {
        old
    };
    let path = dir.join("before.ckpt");
    write_checkpoint_file(&path, version, &file);
    mrisph::io::checkpoint::load::<mrisph::D2>(&path).unwrap()
}

/// A version-3 checkpoint (before the energy budget) is still read: the same state, the budget
/// counting from the load, the PPE positions of the study (PPE_POSITION_FRACTION 1). The file
/// is made from a current one by removing parameters 34 and later (the PPE position fractions,
/// the per-mode filters) and the budget's 32 bytes before the thread count.
#[test]
fn version_3_checkpoints_are_still_read() {
    let (dir, s, payload) = saved_taylor_green("v3", |s| {
        // A non-default fraction in the file, so that the test sees which one the load keeps.
        s.set_parameter(34, 0.6).unwrap();
        s.step(0.01).unwrap();
    });
    assert!(s.stats().energy.total() != 0.0, "a step changes the energy");
    let (trimmed, _) = without_parameters_from(&payload, 34, 0.6);
    let threads_at = trimmed.len() - 8;
    let mut v3_payload = trimmed[..threads_at - 32].to_vec();
    v3_payload.extend_from_slice(&trimmed[threads_at..]);
    let v3 = dir.join("v3.ckpt");
    write_checkpoint_file(&v3, 3, &v3_payload);
    let loaded = mrisph::io::checkpoint::load::<mrisph::D2>(&v3).unwrap();
    assert_eq!(state_bits(&loaded), state_bits(&s));
    assert_eq!(loaded.stats().steps, 1);
    assert_eq!(loaded.stats().energy, mrisph::EnergyBudget::default());
    // Computed before the PPE position fraction existed: it continues with the study's 1.
    assert_eq!(loaded.settings().ppe_position_fraction, 1.0);
    // and before the per-mode filters: the variable mode keeps the file's HYPERVISCOSITY.
    assert_eq!(
        loaded.settings().hyperviscosity_variable,
        loaded.settings().hyperviscosity
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A version-4 checkpoint written before each mode had its own velocity filter (parameters 36
/// and 37 absent, HYPERVISCOSITY then the filter of both pair-mean modes) continues a
/// variable-mode run with the filter it was computed with: the file's HYPERVISCOSITY, not the
/// variable mode's new default; the fixed mode keeps no filter, as then.
#[test]
fn checkpoints_before_the_per_mode_filter_keep_the_variable_modes_filter() {
    assert_eq!(
        mrisph::step::parameter(36).map(|p| p.name),
        Some("HYPERVISCOSITY_VARIABLE")
    );
    let (dir, s, payload) = saved_taylor_green("filter", |s| {
        s.set_mode(MrMode::Variable);
        s.set_parameter(20, 0.02).unwrap();
        s.step(0.01).unwrap();
    });
    assert_eq!(s.settings().hyperviscosity_variable, 0.03, "the default");
    let loaded = load_without_parameters(&dir, &payload, 36, 0.03, 4);
    assert_eq!(loaded.settings().hyperviscosity_variable, 0.02);
    assert_eq!(loaded.settings().hyperviscosity, 0.02);
    assert_eq!(loaded.settings().hyperviscosity_fixed, 0.0);
    assert_eq!(loaded.mode(), MrMode::Variable);
    assert_eq!(state_bits(&loaded), state_bits(&s));
    // A current file keeps its own value.
    let current = mrisph::io::checkpoint::load::<mrisph::D2>(&dir.join("current.ckpt")).unwrap();
    assert_eq!(current.settings().hyperviscosity_variable, 0.03);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A checkpoint written before the carried divergence existed (parameter 40 absent) continues a
/// run at theta below 1 with the plain source, as it was computed; a current file keeps the
/// term (the default).
#[test]
fn checkpoints_before_the_carried_divergence_keep_the_plain_source() {
    let code = parameter_code("PPE_CARRIED_DIVERGENCE");
    assert_eq!(code, 40);
    let (dir, s, payload) = saved_taylor_green("carried", |s| {
        s.set_parameter(parameter_code("PPE_POSITION_FRACTION"), 0.6)
            .unwrap();
        s.step(0.01).unwrap();
    });
    assert!(s.settings().ppe_carried_divergence, "the default");
    let loaded = load_without_parameters(&dir, &payload, code as u32, 1.0, 5);
    assert!(!loaded.settings().ppe_carried_divergence);
    assert_eq!(loaded.settings().ppe_position_fraction, 0.6);
    assert_eq!(state_bits(&loaded), state_bits(&s));
    let current = mrisph::io::checkpoint::load::<mrisph::D2>(&dir.join("current.ckpt")).unwrap();
    assert!(current.settings().ppe_carried_divergence);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Fluid thrown out of an open tank (no gravity, upward velocity, no margin) is refused with
/// `Error::LeftDomain` naming the particle, not carried on as NaN; the refused step changes
/// nothing.
#[test]
fn fluid_leaving_the_tank_is_refused() {
    let d = 0.1;
    let mut p = ParticleSet::new();
    fluid_block(&mut p, [0.0, 0.5], [1.0, 0.9], d);
    walls(&mut p, d, 3);
    let mut s = Solver::new(&p).unwrap();
    let code = parameter_code;
    s.set_parameter(code("DOMAIN_MARGIN"), 0.0).unwrap();
    let vel: Vec<f64> = (0..p.len())
        .flat_map(|i| {
            if p.is_fluid(i) {
                [0.0, 1.0]
            } else {
                [0.0, 0.0]
            }
        })
        .collect();
    s.set_velocity(&vel).unwrap();
    for _ in 0..40 {
        let before = state_bits(&s);
        match s.step(0.02) {
            Ok(()) => continue,
            Err(mrisph::Error::LeftDomain {
                index, position, ..
            }) => {
                // The walls' bounding box ends at the top wall particles' centres, y = 0.95.
                assert!(
                    p.is_fluid(index) && position[1] > 0.95,
                    "{index} {position:?}"
                );
                assert_eq!(state_bits(&s), before, "the refused step changed the state");
                return;
            }
            Err(e) => panic!("unexpected error: {e}"),
        }
    }
    panic!("the fluid never left the tank");
}

/// With the PPE at 0.6 of the step (free-surface detection off, so that the fraction applies)
/// translating walls end the step at r^n + dt u_w exactly, as with the study's 1, and the
/// fluid stays inside them.
#[test]
fn moving_walls_end_the_step_where_their_velocity_takes_them() {
    let d = 0.1;
    let mut p = ParticleSet::new();
    fluid_block(&mut p, [0.0, 0.0], [1.0, 0.6], d);
    walls(&mut p, d, 3);
    let code = parameter_code;
    let dt = 0.01;
    for theta in [1.0, 0.6] {
        let mut s = Solver::new(&p).unwrap();
        s.set_parameter(code("FREE_SURFACE"), 2.0).unwrap(); // off
                                                             // Whichever of the two fractions the mode uses.
        s.set_parameter(code("PPE_POSITION_FRACTION"), theta)
            .unwrap();
        s.set_parameter(code("PPE_POSITION_FRACTION_OTHER"), theta)
            .unwrap();
        let wall_u = [0.3, -0.1];
        let vel: Vec<f64> = (0..p.len())
            .flat_map(|i| if p.is_fluid(i) { [0.0, 0.0] } else { wall_u })
            .collect();
        s.set_velocity(&vel).unwrap();
        s.step(dt).unwrap();
        let q = s.particles();
        for i in (0..p.len()).filter(|&i| !p.is_fluid(i)) {
            assert_eq!(
                q.x()[i],
                p.x()[i] + dt * wall_u[0],
                "theta {theta}, wall {i}"
            );
            assert_eq!(
                q.y()[i],
                p.y()[i] + dt * wall_u[1],
                "theta {theta}, wall {i}"
            );
        }
        let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
        assert!(
            (0..p.len()).all(|i| p.is_fluid(i) || (u[i], v[i]) == (wall_u[0], wall_u[1])),
            "theta {theta}: the walls keep their velocity"
        );
        assert!(u.iter().chain(v).all(|x| x.is_finite()));
    }
}

/// A checkpoint written before the extrapolated warm start existed (parameter 41 absent)
/// continues with the last pressure as each solve's initial guess, as the run was computed; a
/// current file keeps its own order (the default, 2).
#[test]
fn checkpoints_before_the_warm_start_order_start_from_the_last_pressure() {
    let code = parameter_code("PPE_WARM_START_ORDER");
    assert_eq!(code, 41);
    let (dir, s, payload) = saved_taylor_green("warm", |s| s.step(0.01).unwrap());
    assert_eq!(s.settings().ppe_warm_start_order, 2, "the default");
    let loaded = load_without_parameters(&dir, &payload, code as u32, 2.0, 5);
    assert_eq!(loaded.settings().ppe_warm_start_order, 0);
    assert_eq!(state_bits(&loaded), state_bits(&s));
    let current = mrisph::io::checkpoint::load::<mrisph::D2>(&dir.join("current.ckpt")).unwrap();
    assert_eq!(current.settings().ppe_warm_start_order, 2);
    std::fs::remove_dir_all(&dir).unwrap();
}
