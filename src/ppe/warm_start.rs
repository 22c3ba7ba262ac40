//! The PPE's warm start extrapolated in time from the pressures of earlier steps.
//!
//! The solve stops at |b - A x| <= tolerance |b|, so the closer the initial guess, the fewer
//! iterations. The pressure at a particle changes smoothly from step to step (the particle
//! moves through a smooth field), so the polynomial through the last pressures, evaluated at
//! the new time, is closer to the new pressure than the last pressure is: p^n + O(dt) error
//! with no history, O(dt^2) from two pressures (linear), O(dt^3) from three (quadratic). The
//! guess only changes where the iteration starts: every solve still reaches the tolerance on
//! its own matrix.

/// The pressures of up to two solves before the last one, with their times, for the
/// extrapolated warm start (`SolverSettings::ppe_warm_start_order`). Buffers are reused from
/// step to step.
#[derive(Debug, Clone, Default)]
pub struct PressureHistory {
    /// (time, pressure) of the earlier solves, the newest first; `len` of them hold data.
    earlier: [(f64, Vec<f64>); 2],
    len: usize,
}

impl PressureHistory {
    /// Forgets every earlier pressure: the next warm start is the last pressure alone (as in
    /// a run restarted from a checkpoint, which saves only the last one).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The warm start for the solve at time `t` into `out`: the polynomial of degree up to
    /// `order` (0, 1 or 2; lower while fewer earlier pressures are held) through the last
    /// pressure `p` (at time `t_last`) and the earlier ones, evaluated at `t`. Returns whether
    /// it extrapolated (false: `out` is `p`).
    pub fn warm_start(
        &self,
        order: usize,
        t_last: f64,
        p: &[f64],
        t: f64,
        out: &mut Vec<f64>,
    ) -> bool {
        let usable = self.len.min(order);
        let usable = (0..usable)
            .take_while(|&k| self.earlier[k].1.len() == p.len())
            .count();
        out.clear();
        let mut nodes = [t_last, 0.0, 0.0];
        for k in 0..usable {
            nodes[k + 1] = self.earlier[k].0;
        }
        let weights = lagrange_weights(&nodes[..usable + 1], t);
        match (usable, weights) {
            (1, Some(w)) => {
                let p1 = &self.earlier[0].1;
                out.extend(p.iter().zip(p1).map(|(&a, &b)| w[0] * a + w[1] * b));
                true
            }
            (2, Some(w)) => {
                let (p1, p2) = (&self.earlier[0].1, &self.earlier[1].1);
                out.extend(
                    p.iter()
                        .zip(p1)
                        .zip(p2)
                        .map(|((&a, &b), &c)| w[0] * a + w[1] * b + w[2] * c),
                );
                true
            }
            _ => {
                out.extend_from_slice(p);
                false
            }
        }
    }

    /// Records the last pressure (time `t`) as the newest earlier one before it is replaced:
    /// `p` is swapped with the buffer of the oldest, which it returns for reuse.
    pub fn push(&mut self, t: f64, p: &mut Vec<f64>) {
        self.earlier.swap(0, 1);
        self.earlier[0].0 = t;
        std::mem::swap(&mut self.earlier[0].1, p);
        self.len = (self.len + 1).min(2);
    }
}

/// The Lagrange weights L_k(t) of the nodes `x` (L_k(x_j) = delta_kj; at most three nodes):
/// sum_k L_k(t) f(x_k) is the interpolating polynomial at t. None when two nodes coincide or a
/// weight is not finite.
fn lagrange_weights(x: &[f64], t: f64) -> Option<[f64; 3]> {
    let mut w = [0.0; 3];
    for k in 0..x.len() {
        let mut l = 1.0;
        for j in (0..x.len()).filter(|&j| j != k) {
            let gap = x[k] - x[j];
            if gap == 0.0 {
                return None;
            }
            l *= (t - x[j]) / gap;
        }
        w[k] = l;
    }
    w.iter().all(|v| v.is_finite()).then_some(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A field that is quadratic in time at each particle, sampled at uneven times.
    fn field(t: f64) -> Vec<f64> {
        (0..7)
            .map(|i| {
                let a = i as f64;
                1.0 + 0.3 * a + (2.0 - a) * t + (0.5 + 0.1 * a) * t * t
            })
            .collect()
    }

    fn history(times: &[f64]) -> PressureHistory {
        let mut h = PressureHistory::default();
        for &t in times {
            h.push(t, &mut field(t));
        }
        h
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn quadratic_extrapolation_reproduces_a_quadratic_in_time() {
        // Earlier solves at 0.1 and 0.25, the last at 0.32, the next at 0.4 (uneven steps).
        let h = history(&[0.1, 0.25]);
        let mut out = Vec::new();
        h.warm_start(2, 0.32, &field(0.32), 0.4, &mut out);
        assert!(max_diff(&out, &field(0.4)) < 1e-13, "{out:?}");
        // The linear one misses the curvature by (t - t1)(t - t0) c: 0.08 * 0.15 * c here.
        h.warm_start(1, 0.32, &field(0.32), 0.4, &mut out);
        let miss = max_diff(&out, &field(0.4));
        assert!((miss - 0.08 * 0.15 * 1.1).abs() < 1e-13, "{miss}");
        // Order 0 is the last pressure.
        h.warm_start(0, 0.32, &field(0.32), 0.4, &mut out);
        assert_eq!(out, field(0.32));
    }

    #[test]
    fn the_order_falls_to_the_pressures_held() {
        let mut h = history(&[0.25]);
        let mut out = Vec::new();
        h.warm_start(2, 0.32, &field(0.32), 0.4, &mut out);
        let linear: Vec<f64> = field(0.32)
            .iter()
            .zip(field(0.25))
            .map(|(a, b)| a + (a - b) * (0.08 / 0.07))
            .collect();
        assert!(max_diff(&out, &linear) < 1e-13);
        h.clear();
        assert_eq!(h.len, 0);
        h.warm_start(2, 0.32, &field(0.32), 0.4, &mut out);
        assert_eq!(out, field(0.32));
    }

    #[test]
    fn push_keeps_the_two_newest_and_recycles_the_oldest_buffer() {
        let mut h = history(&[0.1, 0.2]);
        let mut p = field(0.3);
        h.push(0.3, &mut p);
        assert_eq!(h.len, 2);
        // The buffer handed back is the oldest one's (t = 0.1).
        assert_eq!(p, field(0.1));
        assert_eq!(h.earlier[0], (0.3, field(0.3)));
        assert_eq!(h.earlier[1], (0.2, field(0.2)));
    }

    #[test]
    fn a_history_of_another_length_or_coincident_times_is_not_used() {
        let h = history(&[0.1, 0.2]);
        let mut out = Vec::new();
        let short = vec![1.0; 3];
        h.warm_start(2, 0.3, &short, 0.4, &mut out);
        assert_eq!(out, short);
        h.warm_start(2, 0.2, &field(0.2), 0.3, &mut out);
        assert_eq!(out, field(0.2));
    }
}
