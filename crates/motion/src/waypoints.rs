//! A chain of polynomial segments through waypoints, velocity continuous at every joint.

use crate::MotionError;
use crate::trajectory::{
    MotionLimits, MotionState, PolynomialKind, PolynomialTrajectory, Trajectory, fit_duration,
};

/// Segments back to back; at each interior waypoint velocity is continuous (and, for quintic
/// segments, acceleration is zero on both sides, so it is continuous too).
#[derive(Debug, Clone, PartialEq)]
pub struct WaypointTrajectory<const N: usize> {
    /// Start time of each segment, and the segment.
    segments: Vec<(f64, PolynomialTrajectory<N>)>,
}

/// Interior velocity: the harmonic mean of the neighbouring slopes, zero where the joint turns
/// back (so it does not overshoot a waypoint it was meant to stop at). The harmonic mean (as in
/// monotone cubic interpolation) is never more than twice the smaller slope: a joint that
/// barely moves on one side of a waypoint barely moves through it, where the plain mean would
/// swing it through at half the other side's speed.
fn blend_velocity(prev: f64, next: f64) -> f64 {
    if prev * next <= 0.0 {
        0.0
    } else {
        2.0 * prev * next / (prev + next)
    }
}

impl<const N: usize> WaypointTrajectory<N> {
    /// Through `points` at the given `times` (strictly increasing, first is the start time 0).
    pub fn through_timed(
        kind: PolynomialKind,
        points: &[[f64; N]],
        times: &[f64],
    ) -> Result<Self, MotionError> {
        if points.len() < 2 || points.len() != times.len() {
            return Err(MotionError::TooFewWaypoints(points.len()));
        }
        if times.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan()) || times[0] != 0.0 {
            return Err(MotionError::TimesNotIncreasing);
        }
        let velocities = Self::velocities(points, times);
        let segments = (0..points.len() - 1)
            .map(|k| {
                let (start, end) = Self::ends(points, &velocities, k);
                Ok((
                    times[k],
                    PolynomialTrajectory::new(kind, &start, &end, times[k + 1] - times[k])?,
                ))
            })
            .collect::<Result<_, MotionError>>()?;
        Ok(WaypointTrajectory { segments })
    }

    /// [`WaypointTrajectory::through_timed`], refused when any segment asks more speed or
    /// acceleration of a joint than `limits` allow (its peaks, not samples).
    pub fn through_timed_within(
        kind: PolynomialKind,
        points: &[[f64; N]],
        times: &[f64],
        limits: &MotionLimits<N>,
    ) -> Result<Self, MotionError> {
        let traj = Self::through_timed(kind, points, times)?;
        for (segment, (_, s)) in traj.segments.iter().enumerate() {
            let (v, a) = s.peaks();
            for joint in 0..N {
                let checks = [
                    (v[joint], limits.max_velocity[joint], "rad/s"),
                    (a[joint], limits.max_acceleration[joint], "rad/s²"),
                ];
                for (needed, limit, unit) in checks {
                    // A hair over is the rounding of a segment timed exactly at its limit.
                    if needed > limit * (1.0 + 1e-9) {
                        return Err(MotionError::BeyondLimits {
                            segment,
                            joint,
                            needed,
                            limit,
                            unit,
                        });
                    }
                }
            }
        }
        Ok(traj)
    }

    /// Through `points` as fast as `limits` allow: each segment first gets its rest-to-rest
    /// time, the blend velocities follow from those times, then each segment is stretched just
    /// enough to stay within the limits with them.
    pub fn through(
        kind: PolynomialKind,
        points: &[[f64; N]],
        limits: &MotionLimits<N>,
    ) -> Result<Self, MotionError> {
        let times = Self::rest_to_rest_times(kind, points, limits)?;
        Self::through_with_velocities(kind, points, &Self::velocities(points, &times), limits)
    }

    /// The start time of each waypoint if every segment were its own move from rest to rest
    /// within `limits` (each at least 1 ms).
    pub fn rest_to_rest_times(
        kind: PolynomialKind,
        points: &[[f64; N]],
        limits: &MotionLimits<N>,
    ) -> Result<Vec<f64>, MotionError> {
        if points.len() < 2 {
            return Err(MotionError::TooFewWaypoints(points.len()));
        }
        let mut times = vec![0.0];
        for w in points.windows(2) {
            let t = fit_duration(
                kind,
                &MotionState::at_rest(w[0]),
                &MotionState::at_rest(w[1]),
                limits,
            )?;
            times.push(times.last().copied().unwrap_or(0.0) + t.max(1e-3));
        }
        Ok(times)
    }

    /// Through `points`, passing each with the velocity given for it (one per point; the ends'
    /// too), every segment as short as `limits` allow with those velocities. A velocity beyond
    /// a joint's limit is refused.
    pub fn through_with_velocities(
        kind: PolynomialKind,
        points: &[[f64; N]],
        velocities: &[[f64; N]],
        limits: &MotionLimits<N>,
    ) -> Result<Self, MotionError> {
        if points.len() < 2 {
            return Err(MotionError::TooFewWaypoints(points.len()));
        }
        if velocities.len() != points.len() {
            return Err(MotionError::VelocityCount {
                points: points.len(),
                velocities: velocities.len(),
            });
        }
        let mut start_time = 0.0;
        let segments = (0..points.len() - 1)
            .map(|k| {
                let (start, end) = Self::ends(points, velocities, k);
                let t = fit_duration(kind, &start, &end, limits)?.max(1e-3);
                let seg = (start_time, PolynomialTrajectory::new(kind, &start, &end, t)?);
                start_time += t;
                Ok(seg)
            })
            .collect::<Result<_, MotionError>>()?;
        Ok(WaypointTrajectory { segments })
    }

    /// Boundary states of segment `k`: the waypoints with their blend velocities, and zero
    /// acceleration (so quintic chains are acceleration-continuous too).
    fn ends(points: &[[f64; N]], velocities: &[[f64; N]], k: usize) -> (MotionState<N>, MotionState<N>) {
        let at = |k: usize| MotionState {
            q: points[k],
            qd: velocities[k],
            qdd: [0.0; N],
        };
        (at(k), at(k + 1))
    }

    fn velocities(points: &[[f64; N]], times: &[f64]) -> Vec<[f64; N]> {
        let n = points.len();
        let slope = |k: usize, i: usize| (points[k + 1][i] - points[k][i]) / (times[k + 1] - times[k]);
        (0..n)
            .map(|k| {
                if k == 0 || k == n - 1 {
                    [0.0; N]
                } else {
                    std::array::from_fn(|i| blend_velocity(slope(k - 1, i), slope(k, i)))
                }
            })
            .collect()
    }

    /// The segments with their start times.
    pub fn segments(&self) -> &[(f64, PolynomialTrajectory<N>)] {
        &self.segments
    }

    /// The time each waypoint is reached.
    pub fn waypoint_times(&self) -> Vec<f64> {
        std::iter::once(0.0)
            .chain(self.segments.iter().map(|(t0, s)| t0 + s.duration()))
            .collect()
    }
}

impl<const N: usize> Trajectory<N> for WaypointTrajectory<N> {
    fn duration(&self) -> f64 {
        self.segments.last().map_or(0.0, |(t0, s)| t0 + s.duration())
    }

    fn sample(&self, t: f64) -> MotionState<N> {
        // Segments are few; the last one starting at or before t holds it.
        let k = self
            .segments
            .partition_point(|(t0, _)| *t0 <= t)
            .saturating_sub(1);
        let (t0, seg) = &self.segments[k];
        seg.sample(t - t0)
    }
}
