//! Differential operators on particles: zeroth-order SPH (method.md §3.1) and high-order
//! Taylor-series-consistent least squares (method.md §3.2), both in stencil form.
//!
//! Every operator is a stencil: L phi_i = sum_j c_ij (phi_j - phi_i). A [`Stencils`] holds, for one
//! smoothing rule, the neighbour lists and one coefficient row per pair with the five derivatives
//! (d/dx, d/dy, d2/dx2, d2/dxdy, d2/dy2). The Laplacian's coefficient is c_xx + c_yy. Stencils are
//! built once and applied to any number of fields.

mod taylor;
mod zeroth;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mr::{MrMode, Smoothing, SmoothingRule};
use crate::neighbours::{Neighbour, NeighbourList};
use crate::parallel::for_each_row_mut;
use crate::particles::ParticleSet;

/// Which family of operators to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OperatorOrder {
    /// Standard SPH: kernel-gradient gradient and Morris Laplacian (method.md §3.1).
    Zeroth,
    /// Second-order Taylor-series least squares (method.md §3.2, eq. 1 of the source paper).
    High,
}

/// The weight omega_ij of the least-squares fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaylorWeight {
    /// omega_ij = V_j |dW/dr|, the source paper's weight (default).
    Paper,
    /// omega_ij = V_j |dW/dr| / r, which reduces to the Bonet-Lok correction at first order.
    OverR,
}

/// The order a particle's stencil was actually built with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum StencilLevel {
    /// The full second-order fit (the normal case for high-order operators).
    #[default]
    Second,
    /// Fallback: a first-order fit for the gradient, the Morris form for second derivatives.
    First,
    /// Fallback (or requested): kernel-gradient gradient and Morris Laplacian.
    Zeroth,
}

/// Settings of the operators, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorSettings {
    /// Ratio k = h / d (default 1.3).
    pub smoothing_ratio: f64,
    /// Weight of the least-squares fit (default [`TaylorWeight::Paper`]).
    pub weight: TaylorWeight,
    /// Largest accepted 1-norm condition number of a particle's scaled moment matrix M_i before
    /// its stencil falls back to a lower order (default 1e6; a regular lattice gives about 10).
    pub max_condition: f64,
}

impl Default for OperatorSettings {
    fn default() -> Self {
        Self {
            smoothing_ratio: crate::kernel::DEFAULT_SMOOTHING_RATIO,
            weight: TaylorWeight::Paper,
            max_condition: 1e6,
        }
    }
}

impl OperatorSettings {
    /// Checks every setting against its documented range.
    pub fn validate(&self) -> Result<()> {
        crate::mr::validate_smoothing_ratio(self.smoothing_ratio)?;
        if !(self.max_condition.is_finite() && self.max_condition >= 1.0) {
            return Err(Error::InvalidArgument(format!(
                "maximum condition number {} must be finite and at least 1",
                self.max_condition
            )));
        }
        Ok(())
    }
}

/// How many particles' stencils fell back to a lower order than requested.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FallbackReport {
    /// Particles on the first-order fallback.
    pub first_order: usize,
    /// Particles on the zeroth-order fallback (high order requested).
    pub zeroth_order: usize,
    /// The fallback particle with the worst moment matrix and its condition number (infinite
    /// when singular); None without fallbacks.
    pub worst: Option<(usize, f64)>,
}

impl FallbackReport {
    /// Total number of particles that fell back.
    pub fn total(&self) -> usize {
        self.first_order + self.zeroth_order
    }
}

/// One stencil coefficient row: weights of (phi_j - phi_i) for d/dx, d/dy, d2/dx2, d2/dxdy, d2/dy2.
pub type Coefficients = [f64; 5];

/// Stencils of every particle for one smoothing rule and operator order.
#[derive(Debug, Clone, Default)]
pub struct Stencils {
    order: Option<OperatorOrder>,
    neighbours: NeighbourList,
    coefficients: Vec<Coefficients>,
    levels: Vec<StencilLevel>,
    conditions: Vec<f64>,
    rows: Vec<(StencilLevel, f64)>,
    report: FallbackReport,
}

/// Everything a per-particle stencil builder reads.
pub(crate) struct StencilInput<'a> {
    pub particles: &'a ParticleSet,
    pub smoothing: &'a Smoothing,
    pub rule: SmoothingRule,
    pub settings: &'a OperatorSettings,
}

impl Stencils {
    /// Empty stencils; call [`Stencils::build`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds neighbour lists and stencils (reusing the buffers of an earlier build).
    pub fn build(
        &mut self,
        particles: &ParticleSet,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        order: OperatorOrder,
        settings: &OperatorSettings,
    ) -> Result<()> {
        settings.validate()?;
        self.neighbours.build(particles, smoothing, rule)?;
        self.compute(particles, smoothing, rule, order, settings);
        Ok(())
    }

    /// Builds only the neighbour lists (for kernel sums); coefficients are left empty.
    pub fn build_neighbours(
        &mut self,
        particles: &ParticleSet,
        smoothing: &Smoothing,
        rule: SmoothingRule,
    ) -> Result<()> {
        self.order = None;
        self.coefficients.clear();
        self.levels.clear();
        self.conditions.clear();
        self.report = FallbackReport::default();
        self.neighbours.build(particles, smoothing, rule)
    }

    /// Computes the coefficients on the neighbour lists already built for `rule`.
    pub fn compute(
        &mut self,
        particles: &ParticleSet,
        smoothing: &Smoothing,
        rule: SmoothingRule,
        order: OperatorOrder,
        settings: &OperatorSettings,
    ) {
        assert_eq!(
            self.neighbours.rule(),
            Some(rule),
            "neighbours built for another rule"
        );
        let n = particles.len();
        self.coefficients.clear();
        self.coefficients
            .resize(self.neighbours.pair_count(), [0.0; 5]);
        self.rows.clear();
        self.rows.resize(n, (StencilLevel::Second, 1.0));
        let input = StencilInput {
            particles,
            smoothing,
            rule,
            settings,
        };
        let neighbours = &self.neighbours;
        for_each_row_mut(
            neighbours.offsets(),
            &mut self.coefficients,
            &mut self.rows,
            &|i, row, info| {
                *info = match order {
                    OperatorOrder::High => taylor::build_row(&input, i, neighbours.of(i), row),
                    OperatorOrder::Zeroth => {
                        zeroth::build_row(&input, i, neighbours.of(i), row);
                        (StencilLevel::Zeroth, f64::NAN)
                    }
                };
            },
        );
        self.order = Some(order);
        self.levels.clear();
        self.levels.extend(self.rows.iter().map(|r| r.0));
        self.conditions.clear();
        self.conditions.extend(self.rows.iter().map(|r| r.1));
        let mut report = FallbackReport::default();
        if order == OperatorOrder::High {
            for (i, &(level, condition)) in self.rows.iter().enumerate() {
                match level {
                    StencilLevel::Second => continue,
                    StencilLevel::First => report.first_order += 1,
                    StencilLevel::Zeroth => report.zeroth_order += 1,
                }
                if report.worst.is_none_or(|(_, c)| condition > c) {
                    report.worst = Some((i, condition));
                }
            }
        }
        self.report = report;
    }

    /// The operator order the stencils were built for.
    pub fn order(&self) -> Option<OperatorOrder> {
        self.order
    }

    /// Number of particles covered.
    pub fn len(&self) -> usize {
        self.neighbours.len()
    }

    /// True when no particle is covered.
    pub fn is_empty(&self) -> bool {
        self.neighbours.is_empty()
    }

    /// The neighbour lists the stencils are built on.
    pub fn neighbours(&self) -> &NeighbourList {
        &self.neighbours
    }

    /// Particle i's neighbours and their coefficient rows.
    #[inline]
    pub fn row(&self, i: usize) -> (&[Neighbour], &[Coefficients]) {
        let o = self.neighbours.offsets();
        (self.neighbours.of(i), &self.coefficients[o[i]..o[i + 1]])
    }

    /// The level each particle's stencil was built with.
    pub fn levels(&self) -> &[StencilLevel] {
        &self.levels
    }

    /// Each particle's moment-matrix condition number (1-norm of the scaled 5 x 5 matrix;
    /// infinite when singular, NaN for zeroth-order stencils).
    pub fn conditions(&self) -> &[f64] {
        &self.conditions
    }

    /// How many particles fell back to a lower order.
    pub fn fallbacks(&self) -> FallbackReport {
        self.report
    }

    /// Gradient of phi into `out` = [dx0, dy0, dx1, dy1, ...].
    pub fn gradient(&self, phi: &[f64], out: &mut [f64]) {
        self.check(phi, out, 2);
        out.par_chunks_mut(2).enumerate().for_each(|(i, g)| {
            let v = self.apply(i, phi, [0, 1]);
            g.copy_from_slice(&v);
        });
    }

    /// Laplacian of phi into `out` (one value per particle).
    pub fn laplacian(&self, phi: &[f64], out: &mut [f64]) {
        self.check(phi, out, 1);
        out.par_iter_mut().enumerate().for_each(|(i, l)| {
            let (nb, c) = self.row(i);
            let phi_i = phi[i];
            let mut sum = 0.0;
            for (n, c) in nb.iter().zip(c) {
                sum += (c[2] + c[4]) * (phi[n.j] - phi_i);
            }
            *l = sum;
        });
    }

    /// Hessian of phi into `out` = [xx0, xy0, yy0, xx1, ...]. Meaningful for high-order stencils;
    /// a particle on a fallback gets the Morris Laplacian split evenly on the diagonal.
    pub fn hessian(&self, phi: &[f64], out: &mut [f64]) {
        self.check(phi, out, 3);
        out.par_chunks_mut(3).enumerate().for_each(|(i, hs)| {
            let v = self.apply(i, phi, [2, 3, 4]);
            hs.copy_from_slice(&v);
        });
    }

    /// Divergence of the vector field (u, v) into `out`.
    pub fn divergence(&self, u: &[f64], v: &[f64], out: &mut [f64]) {
        self.check(u, out, 1);
        self.check(v, out, 1);
        out.par_iter_mut().enumerate().for_each(|(i, d)| {
            let (nb, c) = self.row(i);
            let (ui, vi) = (u[i], v[i]);
            let mut sum = 0.0;
            for (n, c) in nb.iter().zip(c) {
                sum += c[0] * (u[n.j] - ui) + c[1] * (v[n.j] - vi);
            }
            *d = sum;
        });
    }

    #[inline]
    fn apply<const K: usize>(&self, i: usize, phi: &[f64], rows: [usize; K]) -> [f64; K] {
        let (nb, c) = self.row(i);
        let phi_i = phi[i];
        let mut acc = [0.0; K];
        for (n, c) in nb.iter().zip(c) {
            let d = phi[n.j] - phi_i;
            for (a, &r) in acc.iter_mut().zip(&rows) {
                *a += c[r] * d;
            }
        }
        acc
    }

    fn check(&self, phi: &[f64], out: &[f64], width: usize) {
        assert_eq!(
            phi.len(),
            self.len(),
            "field length must match the stencils"
        );
        assert_eq!(
            out.len(),
            width * self.len(),
            "output length must match the stencils"
        );
    }
}

/// The derivative a one-shot evaluation computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivative {
    /// (d/dx, d/dy): two values per particle.
    Gradient,
    /// d2/dx2 + d2/dy2: one value per particle.
    Laplacian,
    /// (d2/dx2, d2/dxdy, d2/dy2): three values per particle; high order only.
    Hessian,
}

impl Derivative {
    /// Values per particle in the output.
    pub fn width(self) -> usize {
        match self {
            Derivative::Gradient => 2,
            Derivative::Laplacian => 1,
            Derivative::Hessian => 3,
        }
    }
}

/// Builds the stencils of `mode`'s derivative rule and evaluates one derivative of `phi` into
/// `out` (values in particle order). Validates every input first; on error `out` is untouched.
pub fn evaluate(
    particles: &ParticleSet,
    settings: &OperatorSettings,
    mode: MrMode,
    order: OperatorOrder,
    derivative: Derivative,
    phi: &[f64],
    out: &mut [f64],
) -> Result<FallbackReport> {
    let n = particles.len();
    if n == 0 {
        return Err(Error::InvalidArgument("the particle set is empty".into()));
    }
    if phi.len() != n {
        return Err(Error::LengthMismatch {
            what: "field values (1 per particle)",
            expected: n,
            actual: phi.len(),
        });
    }
    if out.len() != derivative.width() * n {
        return Err(Error::LengthMismatch {
            what: "output buffer",
            expected: derivative.width() * n,
            actual: out.len(),
        });
    }
    if derivative == Derivative::Hessian && order == OperatorOrder::Zeroth {
        return Err(Error::InvalidArgument(
            "the Hessian is only available with high-order operators".into(),
        ));
    }
    if let Some(index) = phi.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidParticle {
            index,
            reason: format!("field value {} is not finite", phi[index]),
        });
    }
    settings.validate()?;
    let smoothing = Smoothing::new(particles.spacing(), settings.smoothing_ratio)?;
    let mut stencils = Stencils::new();
    stencils.build(
        particles,
        &smoothing,
        mode.derivative_rule(),
        order,
        settings,
    )?;
    match derivative {
        Derivative::Gradient => stencils.gradient(phi, out),
        Derivative::Laplacian => stencils.laplacian(phi, out),
        Derivative::Hessian => stencils.hessian(phi, out),
    }
    Ok(stencils.fallbacks())
}
