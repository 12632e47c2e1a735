//! A polynomial of degree ≤ 5 in time, with the derivatives and extrema trajectories need.

/// `c[0] + c[1] t + … + c[5] t⁵`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Polynomial(pub [f64; 6]);

impl Polynomial {
    /// Position, velocity and acceleration at `t` (Horner's scheme).
    #[inline(always)]
    pub fn eval3(&self, t: f64) -> (f64, f64, f64) {
        let c = &self.0;
        let p = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
        let v = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
        let a = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        (p, v, a)
    }

    pub fn derivative(&self) -> Polynomial {
        let c = &self.0;
        Polynomial([c[1], 2.0 * c[2], 3.0 * c[3], 4.0 * c[4], 5.0 * c[5], 0.0])
    }

    fn value(&self, t: f64) -> f64 {
        self.0.iter().rev().fold(0.0, |acc, &c| acc * t + c)
    }

    fn degree(&self) -> usize {
        self.0.iter().rposition(|&c| c != 0.0).unwrap_or(0)
    }

    /// Largest |p(t)| over `[0, t_end]`: at an end or where p′ vanishes.
    pub fn max_abs_on(&self, t_end: f64) -> f64 {
        let mut best = self.value(0.0).abs().max(self.value(t_end).abs());
        let mut roots = Vec::with_capacity(5);
        self.derivative().roots_in(0.0, t_end, &mut roots);
        for r in roots {
            best = best.max(self.value(r).abs());
        }
        best
    }

    /// Real roots in `[lo, hi]`: the roots of p′ cut the interval into monotone pieces, each
    /// holding at most one root, found by bisection. Exact enough for limits checks and never
    /// fails to converge, unlike a general polynomial solver.
    fn roots_in(&self, lo: f64, hi: f64, out: &mut Vec<f64>) {
        if self.degree() == 0 {
            return;
        }
        let mut cuts = Vec::with_capacity(6);
        cuts.push(lo);
        self.derivative().roots_in(lo, hi, &mut cuts);
        cuts.push(hi);
        for w in cuts.windows(2) {
            let (mut a, mut b) = (w[0], w[1]);
            let (fa, fb) = (self.value(a), self.value(b));
            if fa == 0.0 {
                out.push(a);
                continue;
            }
            if fa.signum() == fb.signum() {
                continue;
            }
            for _ in 0..80 {
                let m = 0.5 * (a + b);
                if (self.value(m) > 0.0) == (fa > 0.0) {
                    a = m
                } else {
                    b = m
                }
            }
            out.push(0.5 * (a + b));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_abs_finds_interior_extremum() {
        // p = t (1 − t): peak 0.25 at t = 0.5.
        let p = Polynomial([0.0, 1.0, -1.0, 0.0, 0.0, 0.0]);
        assert!((p.max_abs_on(1.0) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn roots_of_a_quintic() {
        // (t − 0.1)(t − 0.4)(t − 0.7)(t − 0.9)(t − 2) expanded.
        let r = [0.1, 0.4, 0.7, 0.9, 2.0];
        let mut c = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for (k, &root) in r.iter().enumerate() {
            for i in (0..=k + 1).rev() {
                c[i] = if i > 0 { c[i - 1] } else { 0.0 } - root * c[i];
            }
        }
        let mut roots = vec![];
        Polynomial(c).roots_in(0.0, 1.0, &mut roots);
        assert_eq!(roots.len(), 4);
        for (a, b) in roots.iter().zip(r) {
            assert!((a - b).abs() < 1e-10, "{roots:?}");
        }
    }
}
