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

use crate::{MotionLimits, MotionState, Trajectory};

/// Knots the path is resampled at, at least and at most: a straight path's bound is then within
/// 0.5 % of the closed form, a curved one's curvature read over no finer steps than its samples.
const MIN_KNOTS: usize = 400;
const MAX_KNOTS: usize = 4000;

/// The least time (s) in which the joints can traverse `path` (positions in order, rad), at rest
/// at both ends, within `limits`; 0 for a path that goes nowhere. Non-finite positions or limits
/// that are not positive give NaN.
pub fn least_time<const N: usize>(path: &[[f64; N]], limits: &MotionLimits<N>) -> f64 {
    match Fastest::along(path, limits) {
        Ok(Some(f)) => f.times.last().copied().unwrap_or(0.0),
        Ok(None) => 0.0,
        Err(()) => f64::NAN,
    }
}

/// The time-optimal traversal of a path: its knots at equal steps of arc length, `ṡ` at each
/// (the arc length's rate, rad/s), and the time each is reached.
pub(crate) struct Fastest<const N: usize> {
    pub knots: Knots<N>,
    /// `ṡ` at each knot.
    pub speed: Vec<f64>,
    /// When each knot is passed (s from the start).
    pub times: Vec<f64>,
}

impl<const N: usize> Fastest<N> {
    /// The fastest traversal of `path` within `limits`; none for a path of no length, an error
    /// for non-finite positions or limits that are not positive.
    pub fn along(path: &[[f64; N]], limits: &MotionLimits<N>) -> Result<Option<Fastest<N>>, ()> {
        let limits_ok = limits
            .max_velocity
            .iter()
            .chain(&limits.max_acceleration)
            .all(|v| v.is_finite() && *v > 0.0);
        if !limits_ok || path.iter().flatten().any(|v| !v.is_finite()) {
            return Err(());
        }
        let Some(knots) = resampled(path) else {
            return Ok(None);
        };
        let x = squared_speeds(&knots, limits);
        let h = knots.step;
        let mut times = Vec::with_capacity(x.len());
        let mut t = 0.0;
        times.push(0.0);
        // Between knots s̈ is constant: each step takes 2h / (ṡᵢ + ṡᵢ₊₁).
        for w in x.windows(2) {
            let sum = w[0].sqrt() + w[1].sqrt();
            t += if sum > 0.0 { 2.0 * h / sum } else { f64::INFINITY };
            times.push(t);
        }
        Ok(Some(Fastest {
            speed: x.iter().map(|v| v.sqrt()).collect(),
            knots,
            times,
        }))
    }
}

/// `ṡ²` at each knot of the fastest traversal within `limits`, at rest at both ends.
fn squared_speeds<const N: usize>(knots: &Knots<N>, limits: &MotionLimits<N>) -> Vec<f64> {
    let (h, k) = (knots.step, knots.points.len() - 1);
    let slopes: Vec<([f64; N], [f64; N])> = (0..=k).map(|i| knots.slopes(i)).collect();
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
    x
}

/// A path resampled at equal steps of its joint-space arc length.
pub(crate) struct Knots<const N: usize> {
    pub points: Vec<[f64; N]>,
    pub step: f64,
}

impl<const N: usize> Knots<N> {
    /// `q′` and `q″` at knot `i` by central differences (one-sided at the ends, `q″` 0 there).
    pub fn slopes(&self, i: usize) -> ([f64; N], [f64; N]) {
        slopes_of(&self.points, self.step, i)
    }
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

/// Steps the time law is tabulated at (s).
const LAW_STEP_S: f64 = 0.001;

/// A path followed as fast as the joints' limits allow, its time law an s-curve: the fastest
/// traversal's arc length averaged over the last `smoothing_s`, so that the acceleration ramps
/// over that time instead of jumping (jerk at most the acceleration's range over
/// `smoothing_s`), for `smoothing_s` of time more. Samples between the knots interpolate the
/// path; velocities and accelerations are the path's slopes times the time law's.
#[derive(Debug, Clone)]
pub struct FastestTrajectory<const N: usize> {
    points: Vec<[f64; N]>,
    step: f64,
    /// Arc length, its rate and its acceleration at each step of [`LAW_STEP_S`].
    law: Vec<[f64; 3]>,
    duration: f64,
}

impl<const N: usize> FastestTrajectory<N> {
    /// Along `path` (positions in order, rad) from rest to rest within `limits`, the time law
    /// smoothed over `smoothing_s` (0 for none); `None` for a path of no length, non-finite
    /// positions or limits that are not positive, or a smoothing that is negative, not finite
    /// or over a second.
    pub fn along(path: &[[f64; N]], limits: &MotionLimits<N>, smoothing_s: f64) -> Option<Self> {
        if !(0.0..=1.0).contains(&smoothing_s) {
            return None;
        }
        // The smoothing and the bends read between knots may carry a joint a little past a
        // limit: planned again within limits lowered by what went over, until none does.
        let mut planned = *limits;
        for _ in 0..4 {
            let traj = Self::planned(path, &planned, smoothing_s)?;
            let (v, a) = traj.peaks(limits);
            if v <= 1.0 + 1e-3 && a <= 1.0 + 1e-3 {
                return Some(traj);
            }
            for j in 0..N {
                planned.max_velocity[j] /= v.max(1.0);
                planned.max_acceleration[j] /= a.max(1.0);
            }
        }
        None
    }

    /// The largest share of `limits` any joint's velocity and acceleration reach, at each step
    /// of the time law.
    fn peaks(&self, limits: &MotionLimits<N>) -> (f64, f64) {
        let steps = self.law.len();
        (0..steps).fold((0.0f64, 0.0f64), |(v, a), k| {
            let m = self.sample(k as f64 * LAW_STEP_S);
            (
                (0..N)
                    .map(|j| m.qd[j].abs() / limits.max_velocity[j])
                    .fold(v, f64::max),
                (0..N)
                    .map(|j| m.qdd[j].abs() / limits.max_acceleration[j])
                    .fold(a, f64::max),
            )
        })
    }

    fn planned(path: &[[f64; N]], limits: &MotionLimits<N>, smoothing_s: f64) -> Option<Self> {
        let fastest = Fastest::along(path, limits).ok()??;
        let (h, times, speed) = (fastest.knots.step, &fastest.times, &fastest.speed);
        let total = *times.last()?;
        if !total.is_finite() {
            return None;
        }
        let length = h * (speed.len() - 1) as f64;
        // The fastest law at time t: arc length and rate (constant acceleration between knots).
        let mut knot = 0;
        let mut raw = |t: f64| -> (f64, f64) {
            if t <= 0.0 {
                return (0.0, 0.0);
            }
            if t >= total {
                return (length, 0.0);
            }
            while knot + 2 < times.len() && times[knot + 1] <= t {
                knot += 1;
            }
            let (v0, v1) = (speed[knot], speed[knot + 1]);
            let span = times[knot + 1] - times[knot];
            let a = if span > 0.0 { (v1 - v0) / span } else { 0.0 };
            let tau = t - times[knot];
            (
                (knot as f64 * h + v0 * tau + 0.5 * a * tau * tau).min(length),
                v0 + a * tau,
            )
        };
        let window = (smoothing_s / LAW_STEP_S).round() as usize;
        let steps = ((total + smoothing_s) / LAW_STEP_S).ceil() as usize + 1;
        let samples: Vec<(f64, f64)> = (0..steps + window).map(|k| raw(k as f64 * LAW_STEP_S)).collect();
        let law = (0..steps)
            .map(|k| {
                if window == 0 {
                    let (s, v) = samples[k];
                    let a = if k > 0 {
                        (v - samples[k - 1].1) / LAW_STEP_S
                    } else {
                        0.0
                    };
                    return [s, v, a];
                }
                // The mean of the last `window` steps: the raw law before 0 at rest at 0.
                let at = |j: isize| if j < 0 { (0.0, 0.0) } else { samples[j as usize] };
                let (k, w) = (k as isize, window as isize);
                let sum: f64 = (k - w + 1..=k).map(|j| at(j).0).sum();
                let rate = (at(k).0 - at(k - w).0) / (w as f64 * LAW_STEP_S);
                let accel = (at(k).1 - at(k - w).1) / (w as f64 * LAW_STEP_S);
                [sum / w as f64, rate, accel]
            })
            .collect();
        Some(FastestTrajectory {
            points: fastest.knots.points,
            step: h,
            law,
            duration: (steps - 1) as f64 * LAW_STEP_S,
        })
    }

    /// When the path's arc length first reaches `s` (rad), its end's time past its end.
    pub fn time_at(&self, s: f64) -> f64 {
        let k = self.law.partition_point(|l| l[0] < s);
        (k as f64 * LAW_STEP_S).min(self.duration)
    }

    /// The joint-space arc length of the path (rad).
    pub fn length(&self) -> f64 {
        self.step * (self.points.len() - 1) as f64
    }
}

impl<const N: usize> Trajectory<N> for FastestTrajectory<N> {
    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample(&self, t: f64) -> MotionState<N> {
        let u = (t / LAW_STEP_S).clamp(0.0, (self.law.len() - 1) as f64);
        let k = (u.floor() as usize).min(self.law.len().saturating_sub(2));
        let f = u - k as f64;
        let (a, b) = (self.law[k], self.law[(k + 1).min(self.law.len() - 1)]);
        let [s, rate, accel] = std::array::from_fn(|i| a[i] + f * (b[i] - a[i]));
        let last = self.points.len() - 1;
        let x = (s / self.step).clamp(0.0, last as f64);
        let i = (x.floor() as usize).min(last.saturating_sub(1));
        let g = x - i as f64;
        let (p, q) = (&self.points[i], &self.points[(i + 1).min(last)]);
        let (d, c) = slopes_of(
            &self.points,
            self.step,
            if g < 0.5 { i } else { (i + 1).min(last) },
        );
        MotionState {
            q: std::array::from_fn(|j| p[j] + g * (q[j] - p[j])),
            qd: std::array::from_fn(|j| d[j] * rate),
            qdd: std::array::from_fn(|j| d[j] * accel + c[j] * rate * rate),
        }
    }
}

/// Knots each side a path's bend is read over: a path resampled from samples bends at them,
/// not between, and a second difference over neighbouring knots alone would see those corners.
const BEND_SPAN: usize = 4;

/// `q′` and `q″` of `points` (at equal steps `h` of arc length) at knot `i`: `q′` over the
/// knots beside it, `q″` over [`BEND_SPAN`] each side (fewer near the ends, none at them).
fn slopes_of<const N: usize>(points: &[[f64; N]], h: f64, i: usize) -> ([f64; N], [f64; N]) {
    let k = points.len() - 1;
    let (a, b) = (i.saturating_sub(1), (i + 1).min(k));
    let d = std::array::from_fn(|j| (points[b][j] - points[a][j]) / ((b - a).max(1) as f64 * h));
    let m = BEND_SPAN.min(i).min(k - i);
    let c = if m == 0 {
        [0.0; N]
    } else {
        let span = m as f64 * h;
        std::array::from_fn(|j| (points[i + m][j] - 2.0 * points[i][j] + points[i - m][j]) / (span * span))
    };
    (d, c)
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

    #[test]
    fn the_fastest_profile_meets_the_limits_and_its_bound() {
        let l = limits::<3>(150.0, 600.0);
        let (from, to) = ([0.0, 0.2, -0.1], [1.4, -0.3, 0.6]);
        let bound = least_time(&[from, to], &l);
        // Unsmoothed: the bound itself, to the law's millisecond.
        let bang = FastestTrajectory::along(&[from, to], &l, 0.0).unwrap();
        assert!(
            (bang.duration() / bound - 1.0).abs() < 0.01,
            "{} vs {bound}",
            bang.duration()
        );
        // An s-curve over 30 ms: 30 ms longer, within the limits, at rest at its ends.
        let s = FastestTrajectory::along(&[from, to], &l, 0.03).unwrap();
        assert!(
            s.duration() >= bound && s.duration() <= bound + 0.032,
            "{} vs {bound}",
            s.duration()
        );
        assert!(s.duration() < 1.05 * bound);
        let (v, a) = s.peaks(&l);
        assert!(
            v <= 1.001 && a <= 1.001,
            "velocity {v}, acceleration {a} of the limits"
        );
        assert!(v > 0.99, "it reaches the speed limit: {v}");
        let (start, end) = (s.sample(0.0), s.sample(s.duration()));
        for j in 0..3 {
            assert!((start.q[j] - from[j]).abs() < 1e-12 && (end.q[j] - to[j]).abs() < 1e-9);
            assert!(start.qd[j].abs() < 1e-9 && end.qd[j].abs() < 1e-9);
        }
        // The acceleration ramps: no step between milliseconds larger than the range over 30 ms.
        let accel = |t: f64| s.sample(t).qdd[0];
        let worst_step = (1..(s.duration() * 1000.0) as usize)
            .map(|k| (accel(k as f64 / 1000.0) - accel((k - 1) as f64 / 1000.0)).abs())
            .fold(0.0, f64::max);
        assert!(
            worst_step < 2.0 * l.max_acceleration[0] / 30.0 * 1.05,
            "{worst_step}"
        );
        assert!(FastestTrajectory::along(&[from, from], &l, 0.03).is_none());
        assert!(FastestTrajectory::along(&[from, to], &l, -1.0).is_none());
    }

    /// A blended passage through a corner, followed along its own path as fast as the limits
    /// allow: faster than the blend, within the limits.
    #[test]
    fn a_flowing_path_is_followed_faster_within_the_limits() {
        let l = limits::<2>(150.0, 600.0);
        let chain = [[0.0, 0.0], [1.2, 0.2], [1.4, 1.3]];
        let blend = WaypointTrajectory::through(PolynomialKind::Quintic, &chain, &l).unwrap();
        let path: Vec<[f64; 2]> = (0..=400)
            .map(|i| blend.sample(blend.duration() * i as f64 / 400.0).q)
            .collect();
        let fast = FastestTrajectory::along(&path, &l, 0.03).unwrap();
        assert!(
            fast.duration() < 0.9 * blend.duration(),
            "{} vs {}",
            fast.duration(),
            blend.duration()
        );
        assert!(
            fast.duration() <= 1.05 * least_time(&path, &l) + 0.032,
            "{}",
            fast.duration()
        );
        let (v, a) = fast.peaks(&l);
        assert!(
            v <= 1.002 && a <= 1.002,
            "velocity {v}, acceleration {a} of the limits"
        );
        // The via point's arc length is reached once, between the ends.
        let t = fast.time_at(1.2f64.hypot(0.2));
        assert!(t > 0.2 * fast.duration() && t < 0.8 * fast.duration(), "{t}");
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
