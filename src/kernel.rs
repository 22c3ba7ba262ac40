//! The Wendland C2 smoothing kernel (docs/method.md, "Particles and kernel").
//!
//! With q = r / h and support radius 2h:
//! W(r, h) = alpha_D / h^D (1 - q/2)^4 (2q + 1) for q < 2, else 0, with alpha_2 = 7 / (4 pi)
//! and alpha_3 = 21 / (16 pi) ([`Space::kernel_factor`]).

use crate::space::Space;
#[cfg(test)]
use std::f64::consts::PI;

/// The support radius of the kernel in units of h: W(r, h) = 0 for r >= 2h.
pub const SUPPORT_RADIUS: f64 = 2.0;

/// Default ratio k = h / d between smoothing length and particle spacing.
pub const DEFAULT_SMOOTHING_RATIO: f64 = 1.3;

/// The range of smoothing ratios k that the method is documented for.
pub const SMOOTHING_RATIO_RANGE: (f64, f64) = (1.0, 2.0);

/// Kernel value W(r, h) in S's dimension.
#[inline]
pub fn w<S: Space>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= SUPPORT_RADIUS {
        return 0.0;
    }
    let t = 1.0 - 0.5 * q;
    let t2 = t * t;
    S::kernel_factor(h) * t2 * t2 * (2.0 * q + 1.0)
}

/// Radial derivative dW/dr (r, h) in S's dimension, non-positive.
#[inline]
pub fn dw_dr<S: Space>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= SUPPORT_RADIUS {
        return 0.0;
    }
    let t = 1.0 - 0.5 * q;
    -S::gradient_factor(h) * q * t * t * t
}

/// dW/dr divided by r in S's dimension, finite at r = 0 (where it equals -35 / (4 pi h^4) in
/// 2-D, -105 / (16 pi h^5) in 3-D).
#[inline]
pub fn dw_dr_over_r<S: Space>(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= SUPPORT_RADIUS {
        return 0.0;
    }
    let t = 1.0 - 0.5 * q;
    -S::gradient_over_r_factor(h) * t * t * t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{D2, D3};

    /// Integral of W over the plane by a fine polar quadrature must be 1.
    #[test]
    fn kernel_is_normalised() {
        let h = 0.37;
        let n = 20_000;
        let dr = SUPPORT_RADIUS * h / n as f64;
        let integral: f64 = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                2.0 * PI * r * w::<D2>(r, h) * dr
            })
            .sum();
        assert!((integral - 1.0).abs() < 1e-8, "integral = {integral}");
        let volume: f64 = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                4.0 * PI * r * r * w::<D3>(r, h) * dr
            })
            .sum();
        assert!((volume - 1.0).abs() < 1e-8, "3-D integral = {volume}");
    }

    /// dW/dr agrees with a central finite difference of W, and dW/dr / r with their ratio.
    #[test]
    fn derivative_matches_finite_difference() {
        let h = 0.8;
        for i in 1..40 {
            let r = i as f64 * 0.04;
            let eps = 1e-6;
            let fd = (w::<D2>(r + eps, h) - w::<D2>(r - eps, h)) / (2.0 * eps);
            assert!((dw_dr::<D2>(r, h) - fd).abs() < 1e-7, "r = {r}");
            assert!((dw_dr_over_r::<D2>(r, h) - dw_dr::<D2>(r, h) / r).abs() < 1e-12);
            let fd = (w::<D3>(r + eps, h) - w::<D3>(r - eps, h)) / (2.0 * eps);
            assert!((dw_dr::<D3>(r, h) - fd).abs() < 1e-7, "r = {r}");
            assert!((dw_dr_over_r::<D3>(r, h) - dw_dr::<D3>(r, h) / r).abs() < 1e-12);
        }
    }

    #[test]
    fn compact_support() {
        let h = 0.5;
        assert_eq!(w::<D2>(1.0, h), 0.0);
        assert_eq!(dw_dr::<D2>(1.0, h), 0.0);
        assert!(w::<D2>(0.999_999, h) > 0.0);
        assert!(dw_dr::<D2>(0.0, h) == 0.0);
        assert!((dw_dr_over_r::<D2>(0.0, h) + 35.0 / (4.0 * PI * h.powi(4))).abs() < 1e-12);
        assert!((dw_dr_over_r::<D3>(0.0, h) + 105.0 / (16.0 * PI * h.powi(5))).abs() < 1e-10);
        assert_eq!(w::<D3>(1.0, h), 0.0);
    }
}
