//! Particle shifting (docs/method.md, "Particle shifting"): the shift terms, their application
//! with the limit, and the Taylor correction of the carried velocity.
//!
//! Fickian shifting (Lind et al. 2012): grad C_i = sum_j V_j [1 + R (W_ij / W(d_i, h_ij))^n]
//! grad_i W_ij and dr_i = -D_i grad C_i with D_i = A h_i |u_i| dt, limited to |dr_i| <= 0.1 h_i.
//! Two terms on the particles' own scale can be added: the close-pair separation (the default,
//! in every mode) and, in the hybrid mode, where the Fickian term runs on the wide h_large
//! kernel while the derivatives use the pair mean, a light Fickian term on (h_i + h_j)/2.
//!
//! Near a free surface (a flagged particle or one within 2 h_i of a flagged particle) only the
//! shift's component along the surface is kept, dr <- (I - n n) dr with n = -grad C / |grad C|
//! (Lind et al. 2012), so that the surface does not diffuse. Wall particles are neighbours of
//! every term (they fill the support and push fluid away when closer than beta times the mean
//! spacing) but are not shifted.
//!
//! Reads r^{n+1} and u^{n+1} of the in-flight state, its free-surface flags and the derivative
//! stencils built at r* (for the velocity gradients of the Taylor correction); writes the shifted
//! positions and the corrected velocity.

use rayon::prelude::*;

use super::{InFlight, ShiftingSettings, StepInput};
use crate::error::Result;
use crate::kernel::ScaledKernel;
use crate::mr::{Smoothing, SmoothingRule};
use crate::neighbours::{
    grid_pairs, marked_grid_pairs, CellGrid, GridPairs, MarkedPairs, OnlyPairs, PairVisitor,
};
use crate::operators::Stencils;
use crate::particles::ParticleSet;
use crate::space::Space;
use crate::walls::keep_clear;

/// The shifting phase's buffers.
#[derive(Debug, Default)]
pub(crate) struct ShiftWork<S: Space> {
    terms: Vec<[S::Vector; 3]>,
    /// Gradients of the D velocity components, D D values per particle (component c's at
    /// D D i + D c).
    grad: Vec<f64>,
    /// Hessians of u and v (second-order velocity correction only).
    hess: S::Columns,
    /// Particles whose shift is kept tangential to the free surface (empty without one).
    near_surface: Vec<bool>,
    /// The displacements that keep fluid particles clear of the walls.
    clearance: Vec<S::Vector>,
    /// The neighbours the free-surface test reads (flagged and usable).
    surface_neighbours: Vec<bool>,
}

/// Which terms of the shift [`shifting_terms`] computes besides the concentration gradient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct ShiftingTerms {
    /// The own-scale concentration gradient on the pair mean (h_i + h_j)/2.
    pub own_scale: bool,
    /// The close-pair separation displacement.
    pub separation: bool,
}

/// Shifts the particles of `flight` and corrects their velocity; returns the rule of the
/// pairs the terms were summed on (None when shifting is off).
pub(crate) fn shift<S: Space>(
    input: &StepInput<'_, S>,
    derivative: &Stencils<S>,
    flight: &mut InFlight<S>,
    work: &mut ShiftWork<S>,
    grid: &mut CellGrid<S>,
) -> Result<Option<SmoothingRule>> {
    let sh = input.settings.shifting;
    let rule = input.rules.shifting;
    // The own-scale Fickian term serves modes whose derivatives use the pair mean while
    // shifting runs on h_large (the hybrid mode). The close-pair separation acts at the
    // particles' own spacing in every mode: the Fickian term on h_large is flat at a fine
    // particle's scale in the fixed mode too, where fine particles pair up without it
    // (docs/method.md, deviation 1).
    let own_scale_modes =
        rule == SmoothingRule::Large && input.rules.derivative == SmoothingRule::PairMean;
    let terms = ShiftingTerms {
        own_scale: sh.own_scale_coefficient > 0.0 && own_scale_modes,
        separation: sh.separation_coefficient > 0.0,
    };
    if !(sh.coefficient > 0.0 || terms.own_scale || terms.separation) {
        return Ok(None);
    }
    let n = flight.star.len();
    work.terms.resize(n, [S::Vector::default(); 3]);
    let pairs = grid_pairs(rule, grid, &flight.star, input.smoothing)?;
    let used = pairs.grid.rule();
    let pairs = OnlyPairs {
        pairs: &pairs,
        keep: &flight.usable,
    };
    if flight.usable.is_empty() {
        // No wall: the plain pairs, so that the periodic case's inner loop stays as it was.
        shifting_terms(
            &flight.star,
            input.smoothing,
            rule,
            pairs.pairs,
            &sh,
            terms,
            &mut work.terms,
        );
    } else {
        shifting_terms(
            &flight.star,
            input.smoothing,
            rule,
            &pairs,
            &sh,
            terms,
            &mut work.terms,
        );
    }
    work.near_surface.clear();
    if flight.surface.iter().any(|&f| f) {
        let (surface, usable) = (&flight.surface, &flight.usable);
        // Only the flagged usable neighbours count: the grid marked with them visits those
        // pairs of the terms' pass in its order, without testing the other candidates.
        work.surface_neighbours.clear();
        work.surface_neighbours
            .extend((0..n).map(|j| surface[j] && (usable.is_empty() || usable[j])));
        grid.mark(&work.surface_neighbours);
        let pairs = MarkedPairs {
            pairs: GridPairs {
                grid,
                particles: &flight.star,
                smoothing: input.smoothing,
                rule,
            },
        };
        let h = input.smoothing.h();
        work.near_surface.resize(n, false);
        work.near_surface
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, near)| {
                // Only the fluid's entries are read (walls do not shift).
                let mut found = surface[i];
                if input.is_fluid(i) {
                    pairs.visit(i, |nb| found |= nb.r < 2.0 * h[i]);
                }
                *near = found;
            });
    }
    // The D components' gradients in one pass over the stencils.
    work.grad.resize(S::D * S::D * n, 0.0);
    let u = flight.u_new.as_ref();
    match S::D {
        2 => derivative.gradients([&u[0], &u[1]], &mut work.grad),
        _ => derivative.gradients([&u[0], &u[1], &u[2]], &mut work.grad),
    }
    if sh.velocity_correction_order >= 2 {
        for (hess, u) in work.hess.as_mut().iter_mut().zip(flight.u_new.as_ref()) {
            hess.resize(S::HESSIAN.len() * n, 0.0);
            derivative.hessian(u, hess);
        }
    }
    apply(input, terms, work, flight);
    Ok(used)
}

/// Keeps the fluid clear of the walls at the end of the step (`crate::walls::keep_clear`, the
/// wall gap in position; docs/method.md, deviation 9): moves the fluid particles of `flight`
/// that shifting or the velocity filter left nearer a wall surface than the gap, and removes
/// their approach speed. `[u, v]` holds the walls' prescribed velocities (the state's).
/// Returns how many particles moved (0 without walls or with the gap off).
pub(crate) fn keep_clear_of_walls<S: Space>(
    input: &StepInput<'_, S>,
    u: &[Vec<f64>],
    flight: &mut InFlight<S>,
    work: &mut ShiftWork<S>,
    grid: &mut CellGrid<S>,
) -> Result<usize> {
    let gap = input.settings.wall_gap;
    if input.fluid.is_empty() || gap <= 0.0 {
        return Ok(0);
    }
    // Only the surface-layer wall particles among the neighbours act: the others' candidates
    // are not tested (the same pairs in the same order).
    let surface = input.walls.surface_flags();
    let pairs = marked_grid_pairs(
        input.rules.derivative,
        grid,
        &flight.star,
        input.smoothing,
        surface,
    )?;
    let moved = keep_clear(
        &flight.star,
        input.walls,
        &pairs,
        gap,
        u,
        flight.u_new.as_mut(),
        &mut work.clearance,
    );
    if moved > 0 {
        let x = flight.star.coords_mut();
        for (i, m) in work.clearance.iter().enumerate() {
            for a in 0..S::D {
                x[a][i] += m[a];
            }
        }
    }
    Ok(moved)
}

/// dr_i = -D_i (A grad C_i + A_own grad C_i,own) + separation_i, limited to the shifting limit,
/// added to the positions; the velocity corrected by its Taylor expansion u' = u + grad u . dr
/// (+ dr . H . dr / 2 at second order).
fn apply<S: Space>(
    input: &StepInput<'_, S>,
    terms: ShiftingTerms,
    work: &ShiftWork<S>,
    flight: &mut InFlight<S>,
) {
    let sh = input.settings.shifting;
    let n = flight.star.len();
    let h = input.smoothing.h();
    let dt = input.dt;
    let a = sh.coefficient;
    let a_own = if terms.own_scale {
        sh.own_scale_coefficient
    } else {
        0.0
    };
    let u = flight.u_new.as_mut();
    let speed = |u: &[Vec<f64>], i: usize| S::norm2(&S::vector(|k| u[k][i])).sqrt();
    let max_speed = if sh.global_speed {
        (0..n).map(|i| speed(u, i)).fold(0.0, f64::max)
    } else {
        0.0
    };
    let x = flight.star.coords_mut();
    let (grad, hess) = (&work.grad[..], work.hess.as_ref());
    let width = S::HESSIAN.len();
    for i in (0..n).filter(|&i| input.is_fluid(i)) {
        let s = if sh.global_speed {
            max_speed
        } else {
            speed(u, i)
        };
        let d = h[i] * s * dt;
        let [t, t_own, separation] = &work.terms[i];
        let mut dr = S::vector(|k| -d * (a * t[k] + a_own * t_own[k]) + separation[k]);
        if !work.near_surface.is_empty() && work.near_surface[i] {
            // Only the part along the surface: n = -grad C / |grad C|.
            let g = S::length(t);
            if g > 0.0 {
                let normal = S::vector(|k| -t[k] / g);
                let along = S::dot(&dr, &normal);
                for k in 0..S::D {
                    dr[k] -= along * normal[k];
                }
            }
        }
        let len = S::norm2(&dr).sqrt();
        let limit = sh.max_fraction * h[i];
        if len > limit {
            for k in 0..S::D {
                dr[k] *= limit / len;
            }
        }
        for k in 0..S::D {
            x[k][i] += dr[k];
        }
        if sh.velocity_correction_order >= 1 {
            let gradients = &grad[S::D * S::D * i..S::D * S::D * (i + 1)];
            for (u, g) in u.iter_mut().zip(gradients.chunks_exact(S::D)) {
                let mut change = g[0] * dr[0];
                for k in 1..S::D {
                    change += g[k] * dr[k];
                }
                u[i] += change;
            }
        }
        if sh.velocity_correction_order >= 2 {
            for c in 0..S::D {
                u[c][i] += S::hessian_form(&hess[c][width * i..width * (i + 1)], &dr);
            }
        }
    }
}

/// The shifting terms of every fluid particle at the particles' current positions (wall
/// particles get zeros), in one pass over the pairs `pairs` visits for `rule` (pairs out of
/// range contribute zero through the kernel's support). For fluid particle i, `out[i]` receives:
/// - `[0]` the concentration gradient grad C_i on `rule`;
/// - `[1]` with `terms.own_scale`, the same on the pair mean (else 0);
/// - `[2]` with `terms.separation`, the close-pair separation (else 0): for r_ij < beta s_ij,
///   s_ij = (d_i + d_j)/2, particle i moves by -gamma (beta s_ij - r_ij) V_j / (V_i + V_j) along
///   x_ij / r_ij.
///
/// The pair-mean and separation pairs lie within any rule's pairs (h_i + h_j <= 2 h_large, and
/// beta s_ij < h_i + h_j for k >= 1), so one pass serves all three.
#[allow(clippy::needless_range_loop)]
pub fn shifting_terms<S: Space>(
    particles: &ParticleSet<S>,
    smoothing: &Smoothing,
    rule: SmoothingRule,
    pairs: &impl PairVisitor<S>,
    settings: &ShiftingSettings,
    terms: ShiftingTerms,
    out: &mut [[S::Vector; 3]],
) {
    let pass = TermPass {
        particles,
        smoothing,
        rule,
        pairs,
        terms,
        r_ac: settings.anti_clumping_weight,
        n_ac: settings.anti_clumping_exponent,
        gamma: settings.separation_coefficient,
        beta: settings.separation_threshold,
        large: ScaledKernel::new::<S>(smoothing.h_large()),
    };
    out.par_iter_mut()
        .enumerate()
        .for_each_init(TermScratch::default, |scratch, (i, o)| {
            // Wall particles do not shift: their terms stay zero.
            *o = if particles.is_fluid(i) {
                particle_terms(&pass, scratch, i)
            } else {
                [S::Vector::default(); 3]
            };
        });
}

/// What [`shifting_terms`] reads for every particle: the particles, the pairs, the terms asked
/// for, the settings and the wide kernel.
struct TermPass<'a, S: Space, V> {
    particles: &'a ParticleSet<S>,
    smoothing: &'a Smoothing,
    rule: SmoothingRule,
    pairs: &'a V,
    terms: ShiftingTerms,
    r_ac: f64,
    n_ac: i32,
    gamma: f64,
    beta: f64,
    /// The kernel at h_large.
    large: ScaledKernel,
}

/// One particle's neighbours and the per-pair factors of its shifting terms, in columns;
/// reused from particle to particle.
#[derive(Debug, Default)]
struct TermScratch<S: Space> {
    neighbours: Vec<crate::neighbours::Neighbour<S>>,
    /// r_ij.
    r: Vec<f64>,
    /// V_j.
    volume: Vec<f64>,
    /// h_ij = (h_i + h_j) / 2.
    pair_h: Vec<f64>,
    /// The concentration gradient's factor on the pass's rule.
    rule_factor: Vec<f64>,
    /// The same on the pair mean (the own-scale term).
    own_factor: Vec<f64>,
}

/// The three terms of fluid particle i (see [`shifting_terms`]).
///
/// The per-pair factors V_j [1 + R (W_ij / W(d_i, h))^n] (dW/dr / r) are computed a column at a
/// time, without branches, which the compiler vectorises (four pairs at a time where the CPU
/// has AVX2); the sums over the pairs then run in the neighbours' order. Every value is made
/// by the same operations as one pair at a time, so the result has the same bits.
fn particle_terms<S: Space, V: PairVisitor<S>>(
    pass: &TermPass<'_, S, V>,
    scratch: &mut TermScratch<S>,
    i: usize,
) -> [S::Vector; 3] {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), all `particle_terms_avx2`
        // requires.
        #[allow(unsafe_code)]
        return unsafe { particle_terms_avx2(pass, scratch, i) };
    }
    particle_terms_portable(pass, scratch, i)
}

/// [`particle_terms`] compiled for AVX2 (to be called only where the CPU has it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn particle_terms_avx2<S: Space, V: PairVisitor<S>>(
    pass: &TermPass<'_, S, V>,
    scratch: &mut TermScratch<S>,
    i: usize,
) -> [S::Vector; 3] {
    particle_terms_portable(pass, scratch, i)
}

/// The body of [`particle_terms`], inlined into each compiled version.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn particle_terms_portable<S: Space, V: PairVisitor<S>>(
    c: &TermPass<'_, S, V>,
    scratch: &mut TermScratch<S>,
    i: usize,
) -> [S::Vector; 3] {
    let (particles, smoothing, terms) = (c.particles, c.smoothing, c.terms);
    let spacing = particles.spacing();
    let h = smoothing.h();
    let d_i = spacing[i];
    let nbs = &mut scratch.neighbours;
    nbs.clear();
    c.pairs.visit(i, |nb| nbs.push(nb));
    let n = nbs.len();
    for column in [
        &mut scratch.r,
        &mut scratch.volume,
        &mut scratch.pair_h,
        &mut scratch.rule_factor,
        &mut scratch.own_factor,
    ] {
        if column.len() < n {
            column.resize(n, 0.0);
        }
    }
    let (r, volume, pair_h) = (
        &mut scratch.r[..n],
        &mut scratch.volume[..n],
        &mut scratch.pair_h[..n],
    );
    for (k, nb) in nbs.iter().enumerate() {
        r[k] = nb.r;
        volume[k] = S::volume(spacing[nb.j]);
        pair_h[k] = 0.5 * (h[i] + h[nb.j]);
    }
    let (r, volume, pair_h) = (&*r, &*volume, &*pair_h);
    let rule_factor = &mut scratch.rule_factor[..n];
    let own_factor = &mut scratch.own_factor[..n];
    // The anti-clumping exponent decided once, outside the loops (a loop with a choice
    // inside is not vectorised).
    if c.n_ac == 4 {
        factor_columns::<S, V, true>(c, d_i, (r, volume, pair_h), rule_factor, own_factor);
    } else {
        factor_columns::<S, V, false>(c, d_i, (r, volume, pair_h), rule_factor, own_factor);
    }
    let vi = S::volume(d_i);
    let mut acc = [S::Vector::default(); 3];
    for (k, nb) in nbs.iter().enumerate() {
        for a in 0..S::D {
            acc[0][a] += rule_factor[k] * nb.dx[a];
        }
        if terms.own_scale {
            for a in 0..S::D {
                acc[1][a] += own_factor[k] * nb.dx[a];
            }
        }
        if terms.separation {
            let target = c.beta * 0.5 * (d_i + spacing[nb.j]);
            if nb.r < target && nb.r != 0.0 {
                let vj = volume[k];
                let push = c.gamma * (target - nb.r) * vj / (vi + vj) / nb.r;
                for a in 0..S::D {
                    acc[2][a] -= push * nb.dx[a];
                }
            }
        }
    }
    acc
}

/// 1 / W(d_i, h) for the kernel at h (infinite where d_i lies outside its support, where W is
/// 0).
#[inline(always)]
fn inverse_reference(kernel: &ScaledKernel, d_i: f64) -> f64 {
    let (inside, w, _) = kernel.terms(d_i);
    if inside {
        1.0 / w
    } else {
        f64::INFINITY
    }
}

/// The gradient factor of one pair, V_j [1 + R (W_ij / W(d_i, h))^n] (dW/dr / r), for the kernel
/// at h and `reference` = 1 / W(d_i, h); exactly 0 outside the kernel's support. `FOURTH`: the
/// exponent n is 4 (the default; its power is two squarings).
#[inline(always)]
fn gradient_factor<S: Space, V, const FOURTH: bool>(
    c: &TermPass<'_, S, V>,
    kernel: &ScaledKernel,
    reference: f64,
    r: f64,
    volume: f64,
) -> f64 {
    let (inside, wij, dw_over_r) = kernel.terms(r);
    let ratio = wij * reference;
    let power = if FOURTH {
        let r2 = ratio * ratio;
        r2 * r2
    } else {
        integer_power(ratio, c.n_ac)
    };
    // grad_i W_ij = dW/dr (r_i - r_j) / r = -(dW/dr / r) x_ij.
    let f = -volume * (1.0 + c.r_ac * power) * dw_over_r;
    if inside && wij != 0.0 {
        f
    } else {
        0.0
    }
}

/// The gradient factors of every pair of one particle: on the pass's rule into `rule_factor`,
/// and with `terms.own_scale` on the pair mean into `own_factor`. `(r, volume, pair_h)`: the
/// pairs' distances, V_j and (h_i + h_j) / 2.
#[inline(always)]
fn factor_columns<S: Space, V, const FOURTH: bool>(
    c: &TermPass<'_, S, V>,
    d_i: f64,
    (r, volume, pair_h): (&[f64], &[f64], &[f64]),
    rule_factor: &mut [f64],
    own_factor: &mut [f64],
) {
    let n = rule_factor.len();
    let (r, volume, pair_h) = (&r[..n], &volume[..n], &pair_h[..n]);
    // The kernel set up per pair, at its own length.
    let pair_mean = |out: &mut [f64]| {
        for (((out, &h), &r), &v) in out.iter_mut().zip(pair_h).zip(r).zip(volume) {
            let kernel = ScaledKernel::new::<S>(h);
            let reference = inverse_reference(&kernel, d_i);
            *out = gradient_factor::<S, V, FOURTH>(c, &kernel, reference, r, v);
        }
    };
    match c.rule {
        SmoothingRule::Large => {
            let reference = inverse_reference(&c.large, d_i);
            for ((out, &r), &v) in rule_factor.iter_mut().zip(r).zip(volume) {
                *out = gradient_factor::<S, V, FOURTH>(c, &c.large, reference, r, v);
            }
        }
        SmoothingRule::PairMean => pair_mean(rule_factor),
    }
    if c.terms.own_scale {
        pair_mean(&mut own_factor[..n]);
    }
}

/// x^n for n >= 0 by binary powering in the order of the runtime's `__powidf2` (the call
/// `powi` makes for an exponent known only at run time; a library call on baseline x86-64,
/// which the compiler kept in the shifting loop even on the n = 4 path's branch), so that
/// every exponent gives the bits `powi` gave.
#[inline]
fn integer_power(mut x: f64, mut n: i32) -> f64 {
    let mut p = 1.0;
    loop {
        if n & 1 == 1 {
            p *= x;
        }
        n /= 2;
        if n == 0 {
            return p;
        }
        x *= x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::{ListPairs, NeighbourList};
    use crate::particles::PeriodicBox;

    fn lattice(n: usize, d: f64) -> ParticleSet {
        let mut pos = Vec::new();
        for j in 0..n {
            for i in 0..n {
                pos.extend([(i as f64 + 0.5) * d, (j as f64 + 0.5) * d]);
            }
        }
        let mut p = ParticleSet::new();
        p.add(&pos, &vec![d; n * n]).unwrap();
        let l = n as f64 * d;
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [l, l]).unwrap()));
        p
    }

    /// On a periodic lattice every term vanishes; a displaced particle is pushed back by the
    /// concentration gradient and, closer than beta d to a neighbour, by the separation.
    #[test]
    fn lattice_is_a_fixed_point_and_displacement_is_restored() {
        let mut p = lattice(20, 0.05);
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut nl = NeighbourList::new();
        nl.build(&p, &s, SmoothingRule::PairMean).unwrap();
        let settings = ShiftingSettings::default();
        let mut g = vec![[[0.0; 2]; 3]; 400];
        let all = ShiftingTerms {
            own_scale: true,
            separation: true,
        };
        let pairs = ListPairs {
            list: &nl,
            particles: &p,
        };
        shifting_terms(
            &p,
            &s,
            SmoothingRule::PairMean,
            &pairs,
            &settings,
            all,
            &mut g,
        );
        // Measured 5.6e-14 at most (round-off of terms of order 1/h = 15 /m); bound 1e-12.
        assert!(
            g.iter().flatten().flatten().all(|v| v.abs() < 1e-12),
            "lattice gradient and separation not zero"
        );
        // Move particle 210 towards +x: its gradient points to +x (denser there), so the shift
        // -D grad C moves it back.
        p.positions_mut().0[210] += 0.01;
        let pairs = ListPairs {
            list: &nl,
            particles: &p,
        };
        shifting_terms(
            &p,
            &s,
            SmoothingRule::PairMean,
            &pairs,
            &settings,
            all,
            &mut g,
        );
        let gi: Vec<f64> = g[210].iter().flatten().copied().collect();
        // Measured grad C = (6.05, -1.5e-14) /m; bound 1e-12 across.
        assert!(gi[0] > 0.0 && gi[1].abs() < 1e-12);
        // On the pair mean (the rule of these pairs) the own-scale term is the main one.
        assert_eq!((gi[0], gi[1]), (gi[2], gi[3]));
        // 0.01 towards a neighbour at 0.05 leaves 0.04 < 0.9 * 0.05: particle 211 pushes back
        // by gamma (0.045 - 0.04) / 2 = 1.25e-3 (equal volumes).
        assert!(
            (gi[4] + 0.5 * 0.005 / 2.0).abs() < 1e-12,
            "separation {}",
            gi[4]
        );
        assert!(gi[5].abs() < 1e-12);
    }

    /// The shifting loop's power equals `powi` bit for bit for every accepted exponent (the
    /// exponent hidden from the compiler, as the run-time setting is).
    #[test]
    fn integer_power_is_powi() {
        for n in 0..=16 {
            for x in [0.0, 0.37, 0.999, 1.0, 1.7, 0.123456789] {
                let n = std::hint::black_box(n);
                let (a, b) = (integer_power(x, n), f64::powi(x, n));
                assert_eq!(a.to_bits(), b.to_bits(), "{x}^{n}: {a} against {b}");
            }
        }
    }

    /// On the initial two-resolution band lattice (resolution 0.4, periodic) the close-pair
    /// separation is zero everywhere, interfaces included, while the Fickian terms are not zero
    /// at the interfaces: the h_large gradient only slightly (its kernel spans both lattices
    /// evenly), the pair-mean one strongly (the pair mean breaks the partition of unity there).
    /// The shift each would give per step at |u| = 1 m/s and dt = 0.15 d_small, as a fraction of
    /// the particle's spacing, is printed and bounded (docs/method.md, deviations).
    #[test]
    fn interface_shift_on_the_initial_band_lattice() {
        let (pos, spacing) = crate::layout::band_layout(0.025, 0.0125, 0.0);
        let mut p = ParticleSet::new();
        p.add(&pos, &spacing).unwrap();
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
        let s = Smoothing::new(p.spacing(), 1.3).unwrap();
        let mut grid = CellGrid::new();
        let pairs = crate::neighbours::grid_pairs(SmoothingRule::Large, &mut grid, &p, &s).unwrap();
        let mut t = vec![[[0.0; 2]; 3]; p.len()];
        let all = ShiftingTerms {
            own_scale: true,
            separation: true,
        };
        let settings = ShiftingSettings::default();
        shifting_terms(&p, &s, SmoothingRule::Large, &pairs, &settings, all, &mut t);
        let dt = 0.15 * 0.0125;
        let (mut large, mut own) = (0.0f64, 0.0f64);
        for (i, ti) in t.iter().enumerate() {
            let ti: Vec<f64> = ti.iter().flatten().copied().collect();
            assert_eq!((ti[4], ti[5]), (0.0, 0.0), "separation at particle {i}");
            // dr / d = A h_i |u| dt |grad C| / d_i with A = 1 (A = 2 for the default main term).
            let scale = s.h()[i] * dt / spacing[i];
            large = large.max(scale * ti[0].hypot(ti[1]));
            own = own.max(scale * ti[2].hypot(ti[3]));
        }
        println!(
            "largest shift per unit coefficient on the initial lattice: h_large {:.2} %, pair mean {:.1} % of the spacing",
            100.0 * large,
            100.0 * own
        );
        // Measured 6.22 % (pair mean) and 0.586 % (h_large), the figures of docs/method.md;
        // bounds 6.2 +- 0.1 % and 0.59 +- 0.01 %.
        assert!(
            (own - 0.062).abs() <= 1e-3,
            "the pair-mean term's interface shift: {own}"
        );
        assert!(
            (large - 0.0059).abs() <= 1e-4,
            "the h_large term's interface shift: {large}"
        );
    }

    /// A shifted particle carries u' = u(r) + grad u . dr (+ dr . H . dr / 2): with the quadratic
    /// field u = x^2 + y^2, v = 2xy the second-order correction is exact at the shifted
    /// position (the stencils are exact for quadratics), the first-order one misses
    /// dr . H . dr / 2, and without a correction the velocity is the unshifted one.
    #[test]
    fn velocity_correction_orders_on_a_quadratic_field() {
        use crate::operators::{OperatorOrder, Stencils};
        use crate::step::{InFlight, Rules, SolverSettings, StepInput};
        let d = 0.05;
        let (mut pos, mut spacing) = (Vec::new(), Vec::new());
        for j in 0..16 {
            for i in 0..16 {
                // A jittered lattice, so that the concentration gradient (and the shift) is
                // not zero.
                let jitter = 0.15 * d * (((i * 7 + j * 13) % 5) as f64 / 4.0 - 0.5);
                pos.extend([(i as f64 + 0.5) * d + jitter, (j as f64 + 0.5) * d - jitter]);
                spacing.push(d);
            }
        }
        let mut particles = ParticleSet::new();
        particles.add(&pos, &spacing).unwrap();
        let n = particles.len();
        let smoothing = Smoothing::new(particles.spacing(), 1.3).unwrap();
        let field = |x: f64, y: f64| [x * x + y * y, 2.0 * x * y];
        let run = |order: u8| {
            let mut settings = SolverSettings::default();
            settings.shifting.velocity_correction_order = order;
            let rules = Rules {
                derivative: SmoothingRule::PairMean,
                viscous: SmoothingRule::PairMean,
                source: SmoothingRule::PairMean,
                shifting: SmoothingRule::PairMean,
            };
            let input = StepInput::without_walls(&particles, &smoothing, &settings, rules, 0.05);
            let mut stencils = Stencils::new();
            stencils
                .build(
                    &particles,
                    &smoothing,
                    SmoothingRule::PairMean,
                    OperatorOrder::Second,
                    &settings.operators,
                )
                .unwrap();
            let (u, v): (Vec<f64>, Vec<f64>) = (0..n)
                .map(|i| {
                    let [u, v] = field(particles.x()[i], particles.y()[i]);
                    (u, v)
                })
                .unzip();
            let mut flight = InFlight {
                star: particles.clone(),
                u_new: [u, v],
                ..InFlight::default()
            };
            shift(
                &input,
                &stencils,
                &mut flight,
                &mut ShiftWork::default(),
                &mut CellGrid::new(),
            )
            .unwrap();
            flight
        };
        let (mut largest_shift, mut first_order_miss) = (0.0f64, 0.0f64);
        for order in 0..=2u8 {
            let flight = run(order);
            for i in 0..n {
                let (x, y) = (flight.star.x()[i], flight.star.y()[i]);
                let (dx, dy) = (x - particles.x()[i], y - particles.y()[i]);
                let exact = field(x, y);
                let got = [flight.u_new[0][i], flight.u_new[1][i]];
                // dr . H . dr / 2 of u (H = 2 I) and of v (H = [[0, 2], [2, 0]]).
                let miss = [dx * dx + dy * dy, 2.0 * dx * dy];
                let expected = match order {
                    0 => field(particles.x()[i], particles.y()[i]),
                    1 => [exact[0] - miss[0], exact[1] - miss[1]],
                    _ => exact,
                };
                for c in 0..2 {
                    assert!(
                        (got[c] - expected[c]).abs() < 1e-11,
                        "order {order}, particle {i}, component {c}: {} against {}",
                        got[c],
                        expected[c]
                    );
                }
                largest_shift = largest_shift.max(dx.hypot(dy));
                first_order_miss = first_order_miss.max(miss[0]);
            }
        }
        assert!(
            largest_shift > 1e-3 * d,
            "the particles were hardly shifted: {largest_shift}"
        );
        assert!(
            first_order_miss > 1e-9,
            "first-order miss {first_order_miss}"
        );
    }
}
