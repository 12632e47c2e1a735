//! The least time a path allows: how fast the joints could go along the same path, from rest to
//! rest, within their velocity and acceleration limits — the bound a planned move is measured
//! against, not a trajectory to follow.
//!
//! Time-optimal path parameterisation by numerical integration (Bobrow; Pham's "TOPP"): the path
//! is taken by its joint-space arc length `s`; at each of its knots the velocity limits cap
//! `ṡ²` and the acceleration limits bound `s̈` for a given `ṡ²`
//! (`|q′(s)·s̈ + q″(s)·ṡ²| ≤ a`); a forward pass accelerates as hard as allowed from rest, a
//! backward pass brakes as hard as allowed into rest, and the profile is the lower of the two.
//! Written here because no kept crate parameterises a sampled joint path in time.
//!
//! ```
//! use hephaestus_motion::{MotionLimits, least_time};
//! // One joint, 90° at 150°/s and 600°/s²: 0.6 s at speed plus 0.25 s speeding up and braking.
//! let limits = MotionLimits { max_velocity: [150f64.to_radians()], max_acceleration: [600f64.to_radians()] };
//! let path = [[0.0], [90f64.to_radians()]];
//! assert!((least_time(&path, &limits) - 0.85).abs() < 0.005);
//! ```

use crate::MotionLimits;

/// Knots the path is resampled at, at least and at most: a straight path's bound is then within
/// 0.5 % of the closed form, a curved one's curvature read over no finer steps than its samples.
const MIN_KNOTS: usize = 400;
const MAX_KNOTS: usize = 4000;

/// The least time (s) in which the joints can traverse `path` (positions in order, rad), at rest
/// at both ends, within `limits`; 0 for a path that goes nowhere. Non-finite positions or limits
/// that are not positive give NaN.
pub fn least_time<const N: usize>(path: &[[f64; N]], limits: &MotionLimits<N>) -> f64 {
    let limits_ok = limits
        .max_velocity
        .iter()
        .chain(&limits.max_acceleration)
        .all(|v| v.is_finite() && *v > 0.0);
    if !limits_ok || path.iter().flatten().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let Some(knots) = resampled(path) else {
        return 0.0;
    };
    let (h, k) = (knots.step, knots.points.len() - 1);
    // Per knot: q′ and q″ by central differences (one-sided at the ends).
    let derivative = |i: usize| -> ([f64; N], [f64; N]) {
        let p = &knots.points;
        let (a, b) = (i.saturating_sub(1), (i + 1).min(k));
        let d = std::array::from_fn(|j| (p[b][j] - p[a][j]) / ((b - a) as f64 * h));
        let c = if i == 0 || i == k {
            [0.0; N]
        } else {
            std::array::from_fn(|j| (p[i + 1][j] - 2.0 * p[i][j] + p[i - 1][j]) / (h * h))
        };
        (d, c)
    };
    let slopes: Vec<([f64; N], [f64; N])> = (0..=k).map(derivative).collect();
    // The largest ṡ² each knot allows: every joint within its speed, and its path's bend within
    // its acceleration at no s̈.
    let cap: Vec<f64> = slopes
        .iter()
        .map(|(d, c)| {
            (0..N)
                .map(|j| {
                    let v = limits.max_velocity[j];
                    let speed = if d[j] == 0.0 {
                        f64::INFINITY
                    } else {
                        (v / d[j]).powi(2)
                    };
                    let bend = if c[j] == 0.0 {
                        f64::INFINITY
                    } else {
                        limits.max_acceleration[j] / c[j].abs()
                    };
                    speed.min(bend)
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    // The range of s̈ at knot `i` with ṡ² = `x`.
    let accel = |i: usize, x: f64| -> (f64, f64) {
        let (d, c) = &slopes[i];
        let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
        for j in 0..N {
            if d[j] == 0.0 {
                continue;
            }
            let a = limits.max_acceleration[j];
            let (u0, u1) = ((-a - c[j] * x) / d[j], (a - c[j] * x) / d[j]);
            low = low.max(u0.min(u1));
            high = high.min(u0.max(u1));
        }
        (low, high)
    };
    // Forward from rest, as hard as allowed; backward into rest, braking as hard as allowed.
    let mut x = vec![0.0; k + 1];
    for i in 0..k {
        let (_, up) = accel(i, x[i]);
        x[i + 1] = (x[i] + 2.0 * up.max(0.0) * h).min(cap[i + 1]).max(0.0);
    }
    x[k] = 0.0;
    for i in (1..=k).rev() {
        let (down, _) = accel(i, x[i]);
        let braked = (x[i] - 2.0 * down.min(0.0) * h).max(0.0);
        x[i - 1] = x[i - 1].min(braked);
    }
    // Between knots s̈ is constant: each step takes 2h / (ṡᵢ + ṡᵢ₊₁).
    x.windows(2)
        .map(|w| {
            let sum = w[0].sqrt() + w[1].sqrt();
            if sum > 0.0 { 2.0 * h / sum } else { f64::INFINITY }
        })
        .sum()
}

/// A path resampled at equal steps of its joint-space arc length.
struct Knots<const N: usize> {
    points: Vec<[f64; N]>,
    step: f64,
}

/// `path` at equal steps of arc length (as many as it has samples, within the knot bounds);
/// none for a path of no length.
fn resampled<const N: usize>(path: &[[f64; N]]) -> Option<Knots<N>> {
    let length = |a: &[f64; N], b: &[f64; N]| (0..N).map(|j| (b[j] - a[j]).powi(2)).sum::<f64>().sqrt();
    let mut along = vec![0.0];
    for w in path.windows(2) {
        along.push(along.last().copied().unwrap_or(0.0) + length(&w[0], &w[1]));
    }
    let total = *along.last()?;
    if total <= 1e-12 {
        return None;
    }
    let k = path.len().clamp(MIN_KNOTS, MAX_KNOTS);
    let step = total / k as f64;
    let mut points = Vec::with_capacity(k + 1);
    let mut seg = 0;
    for i in 0..=k {
        let s = (i as f64 * step).min(total);
        while seg + 2 < along.len() && along[seg + 1] < s {
            seg += 1;
        }
        let span = along[seg + 1] - along[seg];
        let f = if span > 0.0 { (s - along[seg]) / span } else { 0.0 };
        points.push(std::array::from_fn(|j| {
            path[seg][j] + f * (path[seg + 1][j] - path[seg][j])
        }));
    }
    Some(Knots { points, step })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PolynomialKind, Trajectory, WaypointTrajectory};
    use proptest::prelude::*;

    fn limits<const N: usize>(v_deg: f64, a_deg: f64) -> MotionLimits<N> {
        MotionLimits {
            max_velocity: [v_deg.to_radians(); N],
            max_acceleration: [a_deg.to_radians(); N],
        }
    }

    /// The rest-to-rest time of one joint moving `d` (trapezoid or triangle), by hand.
    fn trapezoid(d: f64, v: f64, a: f64) -> f64 {
        if d * a > v * v {
            d / v + v / a
        } else {
            2.0 * (d / a).sqrt()
        }
    }

    #[test]
    fn a_straight_move_takes_the_trapezoid_of_its_slowest_joint() {
        let l = limits::<3>(150.0, 600.0);
        let (v, a) = (l.max_velocity[0], l.max_acceleration[0]);
        for (from, to) in [
            ([0.0, 0.0, 0.0], [90.0, 0.0, 0.0]),
            ([10.0, -20.0, 5.0], [40.0, 60.0, -30.0]),
            ([0.0, 0.0, 0.0], [5.0, 2.0, 0.0]),
        ] {
            let (from, to) = (from.map(f64::to_radians), to.map(f64::to_radians));
            let slowest = (0..3).map(|j| (to[j] - from[j]).abs()).fold(0.0, f64::max);
            let expected = trapezoid(slowest, v, a);
            let got = least_time(&[from, to], &l);
            assert!((got / expected - 1.0).abs() < 0.005, "{got} vs {expected}");
        }
    }

    #[test]
    fn nowhere_takes_no_time_and_nonsense_is_said() {
        let l = limits::<2>(150.0, 600.0);
        assert_eq!(least_time(&[[0.3, 0.1], [0.3, 0.1]], &l), 0.0);
        assert_eq!(least_time::<2>(&[], &l), 0.0);
        assert!(least_time(&[[0.0, 0.0], [f64::NAN, 1.0]], &l).is_nan());
        let mut bad = l;
        bad.max_acceleration[1] = 0.0;
        assert!(least_time(&[[0.0, 0.0], [1.0, 1.0]], &bad).is_nan());
    }

    /// A path through a corner, flowed through by the blended waypoint trajectory: the least time
    /// along the same path is below the trajectory's (which keeps to the limits) and above the
    /// time of the longest straight leg alone.
    #[test]
    fn a_flowing_move_is_bounded_by_its_own_path() {
        let l = limits::<2>(150.0, 600.0);
        let chain = [[0.0, 0.0], [1.2, 0.2], [1.4, 1.3]];
        let traj = WaypointTrajectory::through(PolynomialKind::Quintic, &chain, &l).unwrap();
        let n = 400;
        let path: Vec<[f64; 2]> = (0..=n)
            .map(|i| traj.sample(traj.duration() * i as f64 / n as f64).q)
            .collect();
        let bound = least_time(&path, &l);
        let leg = trapezoid(1.2, l.max_velocity[0], l.max_acceleration[0]);
        assert!(bound < traj.duration(), "{bound} vs {}", traj.duration());
        assert!(bound > leg, "{bound} vs one leg's {leg}");
    }

    proptest! {
        /// The quintic a rest-to-rest move follows, sampled as the arm samples it, is never faster
        /// than its bound, and its bound is the straight move's.
        #[test]
        fn a_quintic_is_no_faster_than_its_bound(
            from in prop::array::uniform3(-1.5f64..1.5),
            to in prop::array::uniform3(-1.5f64..1.5),
        ) {
            let l = limits::<3>(150.0, 600.0);
            let traj = crate::PolynomialTrajectory::within_limits(
                PolynomialKind::Quintic,
                &crate::MotionState::at_rest(from),
                &crate::MotionState::at_rest(to),
                &l,
            ).unwrap();
            let ticks = (traj.duration() * 100.0).ceil() as usize;
            let path: Vec<[f64; 3]> = (0..=ticks)
                .map(|i| traj.sample((i as f64 / 100.0).min(traj.duration())).q)
                .collect();
            let bound = least_time(&path, &l);
            let straight = least_time(&[from, to], &l);
            prop_assert!(bound <= traj.duration() + 1e-9);
            prop_assert!((bound - straight).abs() <= 0.01 * straight.max(1e-3), "{} vs {}", bound, straight);
        }
    }
}
