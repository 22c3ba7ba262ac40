//! The 3-D wall cases at a reduced size (docs/walls_3d.md): the still tank with walls on five
//! sides, the square duct from rest against its series solution, and a wall layout that leaves
//! a 3-D corner open.

mod common;

use common::run_to;
use mrisph::cases::{duct, still_tank_3d, Layout, G};
use mrisph::layout::{block_in, tank_walls_in};
use mrisph::{MrMode, ParticleKind, ParticleSet, Solver, D3};

/// Still water in the 3-D tank (walls on five sides; uniform with 8 spacings over the depth,
/// MR with 6 and the fine bottom half) stays at rest over 20 and 12 steps of
/// 0.25 sqrt(d_fine / g) in the hybrid mode: hydrostatic below the flagged surface, at rest,
/// the flags exactly on the top layer (the edge columns, where three walls meet the surface's
/// corners, included), no particle in a wall. Measured (pressure rel L2, max speed / sqrt(gH)):
/// uniform 1.1e-8, 3.9e-9 (2,684 particles); MR 2.1e-8, 7.5e-9 (9,512). Bounds three times
/// those (the benchmark's 1e-6 and 1e-6 are above them). The PPE tolerance's footprint: from
/// the last pressure alone (`PPE_WARM_START_ORDER` 0) uniform 3.3e-9, 2.6e-9 (18 PPE
/// iterations in all against 16 with the default extrapolation), MR 1.8e-8, 8.0e-9 (15, 15).
#[test]
fn still_tank_3d_stays_hydrostatic() {
    for (n, layout, steps, pressure_bound, speed_bound) in [
        (8, Layout::Uniform, 20, 3.4e-8, 1.2e-8),
        (6, Layout::MultiResolution, 12, 6.4e-8, 2.3e-8),
    ] {
        let case = still_tank_3d::case(n, layout).unwrap();
        let mut s = case.solver(MrMode::Hybrid, 2).unwrap();
        let start = still_tank_3d::figures(&s, &case.particles);
        assert_eq!(start.top_missed + start.interior_flagged, 0, "{start:?}");
        let dt = 0.25 * (case.d_fine / G).sqrt();
        run_to(&mut s, steps as f64 * dt, dt);
        let f = still_tank_3d::figures(&s, &case.particles);
        eprintln!(
            "{layout:?} n = {n}: {} particles, {f:?}",
            case.particles.len()
        );
        let what = format!("{layout:?}: {f:?}");
        assert!(f.pressure_error <= pressure_bound, "{what}");
        assert!(f.max_speed <= speed_bound, "{what}");
        assert_eq!(
            f.interior_flagged + f.top_missed + f.corner_missed + f.outside,
            0,
            "{what}"
        );
    }
}

/// The square duct from rest (16 fine spacings across, period 6 coarse spacings along x,
/// hybrid mode): velocity rel L2 against the series solution. Measured: uniform 1.01e-2 at
/// nu t / L^2 = 0.02 and 6.11e-3 at 0.05 (2,904 particles); MR (fine within L/4 of the walls)
/// 1.84e-2 at 0.01 and 1.21e-2 at 0.02 (7,440 particles); cross-flow RMS at most 3.9e-5 U_c.
/// Bounds 1.5 times each error, never above the benchmark's 2e-2, and 1e-4 U_c cross-flow.
/// The steady state (1e-2) is the full-size run's (docs/walls_3d.md).
#[test]
fn duct_matches_the_series_solution() {
    for (n, layout, period, times) in [
        (
            16,
            Layout::Uniform,
            0.375,
            &[(0.02, 1.01e-2), (0.05, 6.11e-3)][..],
        ),
        (
            16,
            Layout::MultiResolution,
            0.75,
            &[(0.01, 1.84e-2), (0.02, 1.21e-2)][..],
        ),
    ] {
        let case = duct::case_with_period(n, layout, period).unwrap();
        let mut s = case.solver(MrMode::Hybrid, 2).unwrap();
        let dt = 0.125 * case.d_fine * case.d_fine / duct::VISCOSITY;
        let scale = duct::SIDE * duct::SIDE / duct::VISCOSITY;
        for &(t, measured) in times {
            run_to(&mut s, t * scale, dt);
            let time = s.time();
            let (e, cross) = duct::errors(&s, |y, z| duct::velocity(y, z, time));
            eprintln!(
                "{layout:?} n = {n}: {} particles, t = {t}: rel L2 {e:.3e}, cross {cross:.2e}",
                case.particles.len()
            );
            let bound = f64::min(1.5 * measured, 2e-2);
            assert!(
                e <= bound,
                "{layout:?} t = {t}: rel L2 {e:.3e} (measured {measured:.2e})"
            );
            assert!(cross <= 1e-4, "{layout:?} t = {t}: cross-flow {cross:.2e}");
        }
    }
}

/// The five walls of a tank with inside [0, 1) x [0, 1) x [0, 1.5) and spacing `d`, 3 layers,
/// without the wall particles of the vertical edge strip x < 0, y < 0 where the walls across x
/// and across y meet, and a block of water 1 deep.
fn tank_without_edge_strip(d: f64) -> ParticleSet<D3> {
    let mut p = ParticleSet::<D3>::empty();
    let (q, s) = block_in::<D3>([0.0; 3], [1.0, 1.0, 1.0], d).unwrap();
    p.add(&q, &s).unwrap();
    let (q, s) = tank_walls_in::<D3>([0.0; 3], [1.0, 1.0, 1.5], d, 3).unwrap();
    let (mut kept, mut spacing) = (Vec::new(), Vec::new());
    for (c, &sp) in q.chunks(3).zip(&s) {
        if !(c[0] < 0.0 && c[1] < 0.0 && c[2] > 0.0) {
            kept.extend_from_slice(c);
            spacing.push(sp);
        }
    }
    p.add_kind(ParticleKind::Wall, &kept, &spacing).unwrap();
    p
}

/// Walls that leave a 3-D corner open (a tank missing its vertical edge strip, where water
/// would leak between two side walls) are refused with a message that names the place.
#[test]
fn walls_leaving_a_3d_corner_open_are_named() {
    let p = tank_without_edge_strip(0.125);
    let m = Solver::new(&p).expect_err("refused").to_string();
    // The corner column's lowest particle, beside the floor's end of the missing strip.
    assert!(
        m.contains("opening at (") && m.contains("fluid particle 0 at (0.0625, 0.0625, 0.0625)"),
        "{m}"
    );
    // The same tank with its walls whole is accepted.
    let mut p = ParticleSet::<D3>::empty();
    let (q, s) = block_in::<D3>([0.0; 3], [1.0, 1.0, 1.0], 0.125).unwrap();
    p.add(&q, &s).unwrap();
    let (q, s) = tank_walls_in::<D3>([0.0; 3], [1.0, 1.0, 1.5], 0.125, 3).unwrap();
    p.add_kind(ParticleKind::Wall, &q, &s).unwrap();
    assert!(Solver::new(&p).is_ok());
}
