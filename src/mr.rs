//! The multi-resolution (MR) policy: which smoothing length a pair uses for which operation
//! (docs/method.md, "Multi-resolution").
//!
//! | operation          | fixed   | variable      | hybrid        |
//! |--------------------|---------|---------------|---------------|
//! | density            | h_large | (h_i+h_j)/2   | h_large       |
//! | particle shifting  | h_large | (h_i+h_j)/2   | h_large       |
//! | PPE source         | h_large | (h_i+h_j)/2   | h_large       |
//! | PPE Laplacian      | h_large | (h_i+h_j)/2   | (h_i+h_j)/2   |
//! | pressure gradient  | h_large | (h_i+h_j)/2   | (h_i+h_j)/2   |
//! | viscous Laplacian  | h_large | (h_i+h_j)/2   | (h_i+h_j)/2   |

use crate::error::{Error, Result};
use crate::kernel::{SMOOTHING_RATIO_RANGE, SUPPORT_RADIUS};

/// The three multi-resolution modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MrMode {
    /// Every operation on the single largest smoothing length h_large.
    Fixed,
    /// Every operation on the pair mean (h_i + h_j) / 2.
    Variable,
    /// Kernel sums (density, shifting, PPE source) on h_large; derivatives (PPE Laplacian,
    /// pressure gradient, viscosity) on the pair mean. The source paper's proposal.
    Hybrid,
}

/// The operations of an ISPH step that need a pair smoothing length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Operation {
    /// Density by kernel summation.
    Density,
    /// Particle shifting (concentration gradient).
    Shifting,
    /// Source term of the pressure Poisson equation (divergence of the predicted velocity).
    PpeSource,
    /// Laplacian of the pressure Poisson equation.
    PpeLaplacian,
    /// Pressure gradient of the correction step.
    PressureGradient,
    /// Viscous Laplacian of the prediction step.
    Viscosity,
}

impl Operation {
    /// Position of the operation in [`Operation::ALL`].
    pub fn index(self) -> usize {
        Operation::ALL
            .iter()
            .position(|&op| op == self)
            .expect("every operation is listed")
    }

    /// Every operation, in the order of the table above.
    pub const ALL: [Operation; 6] = [
        Operation::Density,
        Operation::Shifting,
        Operation::PpeSource,
        Operation::PpeLaplacian,
        Operation::PressureGradient,
        Operation::Viscosity,
    ];
}

/// How the smoothing length of a pair (i, j) is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SmoothingRule {
    /// h_ij = h_large = k d_large, the same for every pair.
    Large,
    /// h_ij = (h_i + h_j) / 2.
    PairMean,
}

impl MrMode {
    /// Every mode.
    pub const ALL: [MrMode; 3] = [MrMode::Fixed, MrMode::Variable, MrMode::Hybrid];

    /// The smoothing rule this mode uses for an operation (the table of docs/method.md, "Multi-resolution").
    pub fn rule(self, op: Operation) -> SmoothingRule {
        match (self, op) {
            (MrMode::Fixed, _) => SmoothingRule::Large,
            (MrMode::Variable, _) => SmoothingRule::PairMean,
            (MrMode::Hybrid, Operation::Density | Operation::Shifting | Operation::PpeSource) => {
                SmoothingRule::Large
            }
            (MrMode::Hybrid, _) => SmoothingRule::PairMean,
        }
    }

    /// The rule used by the generic derivative operators (gradient, Hessian, Laplacian).
    pub fn derivative_rule(self) -> SmoothingRule {
        self.rule(Operation::PressureGradient)
    }

    /// A short lower-case name ("fixed", "variable", "hybrid").
    pub fn name(self) -> &'static str {
        match self {
            MrMode::Fixed => "fixed",
            MrMode::Variable => "variable",
            MrMode::Hybrid => "hybrid",
        }
    }
}

/// Per-particle smoothing lengths h_i = k d_i and h_large = k max_i d_i.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoothing {
    h: Vec<f64>,
    h_large: f64,
    h_min: f64,
}

impl Smoothing {
    /// Smoothing lengths for the given spacings and ratio k.
    pub fn new(spacing: &[f64], k: f64) -> Result<Self> {
        validate_smoothing_ratio(k)?;
        let h: Vec<f64> = spacing.iter().map(|&d| k * d).collect();
        let h_large = h.iter().copied().fold(0.0, f64::max);
        let h_min = h.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(Self { h, h_large, h_min })
    }

    /// h_i of every particle.
    pub fn h(&self) -> &[f64] {
        &self.h
    }

    /// The largest smoothing length present (0 for an empty set).
    pub fn h_large(&self) -> f64 {
        self.h_large
    }

    /// The smallest smoothing length present (infinite for an empty set).
    pub fn h_min(&self) -> f64 {
        self.h_min
    }

    /// Whether every particle has the same smoothing length (h_min = h_large): then both rules
    /// give every pair the same h_ij, bit for bit (0.5 (h + h) = h), and the same pairs.
    pub fn is_uniform(&self) -> bool {
        self.h_min == self.h_large
    }

    /// h_ij for a pair under a rule.
    #[inline]
    pub fn pair(&self, rule: SmoothingRule, i: usize, j: usize) -> f64 {
        match rule {
            SmoothingRule::Large => self.h_large,
            SmoothingRule::PairMean => 0.5 * (self.h[i] + self.h[j]),
        }
    }

    /// The interaction cut-off 2 h_ij of a pair under a rule.
    #[inline]
    pub fn cutoff(&self, rule: SmoothingRule, i: usize, j: usize) -> f64 {
        SUPPORT_RADIUS * self.pair(rule, i, j)
    }

    /// The largest cut-off particle i can have with any partner under a rule.
    #[inline]
    pub fn max_cutoff_of(&self, rule: SmoothingRule, i: usize) -> f64 {
        match rule {
            SmoothingRule::Large => SUPPORT_RADIUS * self.h_large,
            SmoothingRule::PairMean => self.h[i] + self.h_large,
        }
    }

    /// The smallest cut-off any pair can have under a rule.
    pub fn min_cutoff(&self, rule: SmoothingRule) -> f64 {
        match rule {
            SmoothingRule::Large => SUPPORT_RADIUS * self.h_large,
            SmoothingRule::PairMean => SUPPORT_RADIUS * self.h_min,
        }
    }
}

/// Checks a smoothing ratio k = h / d against the documented range.
pub fn validate_smoothing_ratio(k: f64) -> Result<()> {
    let (lo, hi) = SMOOTHING_RATIO_RANGE;
    if !(k.is_finite() && (lo..=hi).contains(&k)) {
        return Err(Error::InvalidArgument(format!(
            "smoothing ratio k = {k} is outside [{lo}, {hi}]"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_of_method_section_2() {
        use Operation::*;
        use SmoothingRule::*;
        for op in Operation::ALL {
            assert_eq!(MrMode::Fixed.rule(op), Large);
            assert_eq!(MrMode::Variable.rule(op), PairMean);
        }
        let hybrid: Vec<_> = Operation::ALL
            .iter()
            .map(|&op| MrMode::Hybrid.rule(op))
            .collect();
        assert_eq!(
            hybrid,
            [Large, Large, Large, PairMean, PairMean, PairMean],
            "density, shifting, source on h_large; Laplacian, gradient, viscosity on the pair mean"
        );
        let _ = (
            Density,
            Shifting,
            PpeSource,
            PpeLaplacian,
            PressureGradient,
            Viscosity,
        );
    }

    #[test]
    fn pair_lengths() {
        let s = Smoothing::new(&[0.01, 0.005], 1.3).unwrap();
        assert!((s.h_large() - 0.013).abs() < 1e-15);
        assert!((s.pair(SmoothingRule::PairMean, 0, 1) - 0.00975).abs() < 1e-15);
        assert!((s.pair(SmoothingRule::Large, 1, 1) - 0.013).abs() < 1e-15);
        assert!((s.max_cutoff_of(SmoothingRule::PairMean, 1) - 0.0195).abs() < 1e-15);
        assert!(Smoothing::new(&[0.01], 0.5).is_err());
        assert!(Smoothing::new(&[0.01], f64::NAN).is_err());
    }
}
