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

/// The kernel at one smoothing length with its divisions done once (one reciprocal; the
/// normalisations as powers of it): for pair loops that evaluate W and dW/dr / r many times at
/// the same h, or once each at a pair's own h. Equal to [`w`] and [`dw_dr_over_r`] up to
/// round-off ([`ScaledKernel::terms`]).
#[derive(Debug, Clone, Copy)]
pub struct ScaledKernel {
    inv_h: f64,
    value_factor: f64,
    over_r_factor: f64,
}

impl ScaledKernel {
    /// The kernel at smoothing length h in S's dimension.
    #[inline]
    pub fn new<S: Space>(h: f64) -> Self {
        let inv_h = 1.0 / h;
        // inv_h^D and inv_h^(D+2).
        let mut power = inv_h;
        for _ in 1..S::D {
            power *= inv_h;
        }
        Self {
            inv_h,
            value_factor: S::kernel_factor(1.0) * power,
            over_r_factor: S::gradient_over_r_factor(1.0) * (power * inv_h * inv_h),
        }
    }

    /// Whether r lies inside the support (r < 2h), with W(r, h) and dW/dr (r, h) / r (finite at
    /// r = 0), computed without a branch (for loops the compiler vectorises): outside the
    /// support the two values are meaningless (finite for a finite r), to be discarded by the
    /// caller.
    #[inline(always)]
    pub fn terms(&self, r: f64) -> (bool, f64, f64) {
        let q = r * self.inv_h;
        let t = 1.0 - 0.5 * q;
        let t2 = t * t;
        (
            q < SUPPORT_RADIUS,
            self.value_factor * t2 * t2 * (2.0 * q + 1.0),
            -self.over_r_factor * t * t * t,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{D2, D3};

    /// The kernel with its divisions done once equals W and dW/dr / r to round-off (relative
    /// to their values at r = 0: near the end of the support 1 - q/2 cancels, so the error
    /// relative to the value itself grows), over the support and beyond it (where `terms`
    /// says the pair is outside), in both dimensions. Measured: 6.9e-16 (2-D), 5.1e-16 (3-D); bound 2e-15.
    #[test]
    fn the_scaled_kernel_is_the_kernel() {
        fn worst<S: Space>() -> f64 {
            let mut worst: f64 = 0.0;
            for h in [0.013, 0.13, 1.7] {
                let k = ScaledKernel::new::<S>(h);
                let (w0, g0) = (w::<S>(0.0, h), dw_dr_over_r::<S>(0.0, h).abs());
                for step in 0..=220 {
                    let r = h * step as f64 / 100.0;
                    let (inside, value, over_r) = k.terms(r);
                    assert_eq!(inside, r < SUPPORT_RADIUS * h, "r = {r}, h = {h}");
                    let (value, over_r) = if inside { (value, over_r) } else { (0.0, 0.0) };
                    worst = worst
                        .max((value - w::<S>(r, h)).abs() / w0)
                        .max((over_r - dw_dr_over_r::<S>(r, h)).abs() / g0);
                }
            }
            worst
        }
        let (d2, d3) = (worst::<D2>(), worst::<D3>());
        eprintln!("scaled kernel: {d2:e} (2-D), {d3:e} (3-D)");
        assert!(d2 <= 2e-15 && d3 <= 2e-15, "{d2:e}, {d3:e}");
    }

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
