//! The checks that refuse a step (docs/method.md, "One time step"): a time step above the CFL limit,
//! too many particles on lower-order stencils, a PPE solve that did not converge or diverged,
//! and non-finite values. Each reads what a phase wrote and returns the error that names the
//! cause and the particle; none writes anything.

use super::{InFlight, StepInput};
use crate::error::{Error, Result};
use crate::operators::FallbackReport;
use crate::ppe::PpeReport;
use crate::space::Space;

/// Refuses a predicted velocity that moves some particle further than `max_cfl` of its spacing
/// in one step (a NaN velocity counts as infinitely fast).
pub(crate) fn check_cfl<S: Space>(input: &StepInput<'_, S>, flight: &InFlight<S>) -> Result<()> {
    check_speeds(input, flight.u_star.as_ref())
}

/// Refuses a corrected velocity u^{n+1} that would carry some particle further than `max_cfl`
/// of its spacing in one step: a projection that had to accelerate a particle that much (a
/// degenerate pressure field) is not taken.
pub(crate) fn check_corrected<S: Space>(
    input: &StepInput<'_, S>,
    flight: &InFlight<S>,
) -> Result<()> {
    check_speeds(input, flight.u_new.as_ref())
}

fn check_speeds<S: Space>(input: &StepInput<'_, S>, u: &[Vec<f64>]) -> Result<()> {
    let dt = input.dt;
    let (mut cfl, mut fastest) = (0.0, 0);
    for (i, d) in input.particles.spacing().iter().enumerate() {
        let c = dt * S::norm2(&S::vector(|a| u[a][i])).sqrt() / d;
        let c = if c.is_nan() { f64::INFINITY } else { c };
        if c > cfl {
            (cfl, fastest) = (c, i);
        }
    }
    let limit = input.settings.max_cfl;
    if cfl > limit {
        return Err(Error::TimeStepTooLarge {
            cfl,
            limit,
            index: fastest,
        });
    }
    Ok(())
}

/// Refuses a step on which more than the accepted fraction of the particles fell back to a
/// lower-order stencil in any of the step's stencil families.
pub(crate) fn check_fallbacks<S: Space>(
    input: &StepInput<'_, S>,
    reports: &[FallbackReport],
) -> Result<()> {
    let n = input.particles.len();
    let limit = input.settings.max_fallback_fraction;
    for report in reports {
        if report.total() as f64 > limit * n as f64 {
            let (worst, condition) = report.worst.unwrap_or((0, f64::INFINITY));
            return Err(Error::DeficientStencils {
                count: report.total(),
                total: n,
                limit,
                worst,
                condition,
            });
        }
    }
    Ok(())
}

/// Refuses a PPE solve that diverged or missed its tolerance.
pub(crate) fn check_ppe<S: Space>(input: &StepInput<'_, S>, report: &PpeReport) -> Result<()> {
    if report.diverged {
        return Err(Error::PpeDiverged {
            iterations: report.iterations,
            residual: report.relative_residual,
            worst: report.worst,
        });
    }
    if !report.converged {
        return Err(Error::PpeNotConverged {
            iterations: report.iterations,
            residual: report.relative_residual,
            tolerance: input.settings.ppe_tolerance,
            worst: report.worst,
        });
    }
    Ok(())
}

/// Refuses a step that takes a fluid particle out of the domain the walls enclose: beyond the
/// walls' bounding box, along each axis that is not periodic, by more than the domain margin
/// times the box's size (sets with walls only).
pub(crate) fn check_domain<S: Space>(input: &StepInput<'_, S>, flight: &InFlight<S>) -> Result<()> {
    if input.fluid.is_empty() {
        return Ok(());
    }
    let p = &flight.star;
    let periodic = S::flags(|d| p.periodic().is_some_and(|b| b.is_periodic(d)));
    let (mut lo, mut hi) = (
        S::vector(|_| f64::INFINITY),
        S::vector(|_| f64::NEG_INFINITY),
    );
    for i in (0..p.len()).filter(|&i| !input.fluid[i]) {
        let q = p.position(i);
        for d in 0..S::D {
            lo[d] = lo[d].min(q[d]);
            hi[d] = hi[d].max(q[d]);
        }
    }
    let m = input.settings.domain_margin;
    let size = S::vector(|d| (hi[d] - lo[d]).max(p.spacing()[0]));
    let lower = S::vector(|d| lo[d] - m * size[d]);
    let upper = S::vector(|d| hi[d] + m * size[d]);
    for i in (0..p.len()).filter(|&i| input.fluid[i]) {
        let q = p.position(i);
        if (0..S::D).any(|d| !periodic[d] && !(lower[d]..=upper[d]).contains(&q[d])) {
            return Err(Error::LeftDomain {
                index: i,
                position: q.as_ref().to_vec(),
                bounds: [lower.as_ref().to_vec(), upper.as_ref().to_vec()],
            });
        }
    }
    Ok(())
}

/// Refuses non-finite pressure, velocity or positions in the in-flight state.
pub(crate) fn check_finite<S: Space>(flight: &InFlight<S>) -> Result<()> {
    let fields = std::iter::once(("pressure", &flight.pressure[..]))
        .chain(flight.u_new.as_ref().iter().map(|u| ("velocity", &u[..])))
        .chain(flight.star.coords().iter().map(|x| ("position", &x[..])));
    for (field, values) in fields {
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite { field, index });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mr::Smoothing;
    use crate::particles::ParticleSet;
    use crate::step::{Rules, SolverSettings};

    fn with_input<R>(f: impl FnOnce(&StepInput<'_>) -> R) -> R {
        let mut p = ParticleSet::new();
        p.add(&[0.0, 0.0, 1.0, 0.0, 2.0, 0.0], &[0.1, 0.2, 0.1])
            .unwrap();
        let smoothing = Smoothing::new(p.spacing(), 1.3).unwrap();
        let settings = SolverSettings::default();
        let rules = Rules::HYBRID;
        let input = StepInput::without_walls(&p, &smoothing, &settings, rules, 0.01);
        f(&input)
    }

    #[test]
    fn cfl_names_the_fastest_particle_and_nan_is_infinitely_fast() {
        with_input(|input| {
            let mut flight = InFlight {
                u_star: [vec![1.0, 15.0, 5.0], vec![0.0, 0.0, 0.0]],
                ..InFlight::default()
            };
            // CFL numbers 0.1, 0.75, 0.5: accepted at the default limit 1.
            check_cfl(input, &flight).unwrap();
            flight.u_star[0][2] = 12.0; // 1.2
            match check_cfl(input, &flight) {
                Err(Error::TimeStepTooLarge { cfl, index: 2, .. }) => {
                    assert!((cfl - 1.2).abs() < 1e-12)
                }
                other => panic!("{other:?}"),
            }
            flight.u_star[1][0] = f64::NAN;
            assert!(matches!(
                check_cfl(input, &flight),
                Err(Error::TimeStepTooLarge { index: 0, .. })
            ));
        });
    }

    #[test]
    fn fallbacks_above_the_fraction_are_refused_with_the_worst_particle() {
        with_input(|input| {
            let none = FallbackReport::default();
            check_fallbacks(input, &[none, none]).unwrap();
            // 1 of 3 is above the default fraction 0.1.
            let one = FallbackReport {
                first_order: 1,
                zeroth_order: 0,
                worst: Some((2, 3e7)),
            };
            match check_fallbacks(input, &[none, one]) {
                Err(Error::DeficientStencils {
                    count: 1,
                    total: 3,
                    worst: 2,
                    ..
                }) => {}
                other => panic!("{other:?}"),
            }
        });
    }

    #[test]
    fn ppe_outcomes_map_to_their_errors() {
        with_input(|input| {
            let ok = PpeReport {
                converged: true,
                ..PpeReport::default()
            };
            check_ppe(input, &ok).unwrap();
            let slow = PpeReport {
                iterations: 7,
                worst: 1,
                ..PpeReport::default()
            };
            assert!(matches!(
                check_ppe(input, &slow),
                Err(Error::PpeNotConverged { iterations: 7, .. })
            ));
            let wild = PpeReport {
                diverged: true,
                worst: 2,
                ..PpeReport::default()
            };
            assert!(matches!(
                check_ppe(input, &wild),
                Err(Error::PpeDiverged { worst: 2, .. })
            ));
        });
    }

    #[test]
    fn the_first_non_finite_value_is_named() {
        let mut flight: InFlight = InFlight {
            pressure: vec![0.0; 3],
            u_new: [vec![0.0; 3], vec![0.0, f64::INFINITY, 0.0]],
            ..InFlight::default()
        };
        flight.star.add(&[0.0; 6], &[0.1; 3]).unwrap();
        assert!(matches!(
            check_finite(&flight),
            Err(Error::NonFinite {
                field: "velocity",
                index: 1
            })
        ));
        flight.u_new[1][1] = 0.0;
        check_finite(&flight).unwrap();
    }
}
