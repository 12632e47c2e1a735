//! Cubic and quintic joint trajectories, polled at any time, with durations from joint limits.

use crate::MotionError;
use crate::poly::Polynomial;

/// Position, velocity and acceleration of `N` joints (rad, rad/s, rad/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionState<const N: usize> {
    /// Positions (rad).
    pub q: [f64; N],
    /// Velocities (rad/s).
    pub qd: [f64; N],
    /// Accelerations (rad/s²).
    pub qdd: [f64; N],
}

impl<const N: usize> MotionState<N> {
    /// At rest at `q`.
    pub fn at_rest(q: [f64; N]) -> Self {
        MotionState {
            q,
            qd: [0.0; N],
            qdd: [0.0; N],
        }
    }

    fn is_finite(&self) -> bool {
        self.q
            .iter()
            .chain(&self.qd)
            .chain(&self.qdd)
            .all(|v| v.is_finite())
    }
}

/// Per-joint speed and acceleration bounds (rad/s, rad/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits<const N: usize> {
    /// Largest speed of each joint (rad/s).
    pub max_velocity: [f64; N],
    /// Largest acceleration of each joint (rad/s²).
    pub max_acceleration: [f64; N],
}

/// Shortest moving trajectory (s).
pub const MIN_DURATION_S: f64 = 1e-6;
/// Longest trajectory (s): eleven days.
pub const MAX_DURATION_S: f64 = 1e6;

/// Anything sampled over `[0, duration]`.
pub trait Trajectory<const N: usize> {
    /// Its length (s).
    fn duration(&self) -> f64;
    /// The state at `t`; before 0 and after the end it holds the end states.
    fn sample(&self, t: f64) -> MotionState<N>;
}

/// Which polynomial a segment is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolynomialKind {
    /// Position and velocity at both ends.
    Cubic,
    /// Position, velocity and acceleration at both ends.
    Quintic,
}

/// One polynomial per joint over `[0, duration]`: the paper's trajectory class, coefficients
/// solved once at construction.
///
/// ```
/// use hephaestus_motion::{MotionState, PolynomialTrajectory, Trajectory};
/// let traj = PolynomialTrajectory::quintic(&MotionState::at_rest([0.0, 0.0]), &MotionState::at_rest([1.0, -2.0]), 2.0).unwrap();
/// let mid = traj.sample(1.0);
/// assert!((mid.q[0] - 0.5).abs() < 1e-12 && (mid.q[1] + 1.0).abs() < 1e-12);
/// assert_eq!(traj.sample(5.0).q, [1.0, -2.0]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolynomialTrajectory<const N: usize> {
    kind: PolynomialKind,
    duration: f64,
    polys: [Polynomial; N],
    /// The boundary states as given (with the cubic's own end accelerations), returned
    /// exactly at and beyond the ends rather than re-evaluated with rounding.
    ends: [MotionState<N>; 2],
}

impl<const N: usize> PolynomialTrajectory<N> {
    /// Cubic from `start` to `end` (their accelerations are not used) over `duration` seconds.
    pub fn cubic(start: &MotionState<N>, end: &MotionState<N>, duration: f64) -> Result<Self, MotionError> {
        Self::new(PolynomialKind::Cubic, start, end, duration)
    }

    /// Quintic from `start` to `end` over `duration` seconds.
    pub fn quintic(start: &MotionState<N>, end: &MotionState<N>, duration: f64) -> Result<Self, MotionError> {
        Self::new(PolynomialKind::Quintic, start, end, duration)
    }

    /// The fastest trajectory of `kind` within `limits`: the slowest joint sets the time and
    /// every joint arrives together.
    pub fn within_limits(
        kind: PolynomialKind,
        start: &MotionState<N>,
        end: &MotionState<N>,
        limits: &MotionLimits<N>,
    ) -> Result<Self, MotionError> {
        let duration = fit_duration(kind, start, end, limits)?;
        Self::new(kind, start, end, duration)
    }

    /// A `kind` polynomial from `start` to `end` over `duration` seconds.
    pub fn new(
        kind: PolynomialKind,
        start: &MotionState<N>,
        end: &MotionState<N>,
        duration: f64,
    ) -> Result<Self, MotionError> {
        if !start.is_finite() || !end.is_finite() {
            return Err(MotionError::NotFinite);
        }
        let moves = (0..N).any(|i| start.q[i] != end.q[i]);
        // Outside this range the coefficients over- or underflow (1/T⁵, T⁵).
        let plausible = (MIN_DURATION_S..=MAX_DURATION_S).contains(&duration);
        if !(plausible || (duration == 0.0 && !moves)) {
            return Err(MotionError::InvalidDuration(duration));
        }
        let polys = std::array::from_fn(|i| {
            let (q0, v0, a0) = (start.q[i], start.qd[i], start.qdd[i]);
            let (q1, v1, a1) = (end.q[i], end.qd[i], end.qdd[i]);
            if duration == 0.0 {
                return Polynomial([q1, 0.0, 0.0, 0.0, 0.0, 0.0]);
            }
            let (t, h) = (duration, q1 - q0);
            match kind {
                PolynomialKind::Cubic => Polynomial([
                    q0,
                    v0,
                    (3.0 * h - (2.0 * v0 + v1) * t) / (t * t),
                    (-2.0 * h + (v0 + v1) * t) / (t * t * t),
                    0.0,
                    0.0,
                ]),
                PolynomialKind::Quintic => {
                    let (t2, t3) = (t * t, t * t * t);
                    Polynomial([
                        q0,
                        v0,
                        0.5 * a0,
                        (20.0 * h - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t2) / (2.0 * t3),
                        (-30.0 * h + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t2)
                            / (2.0 * t3 * t),
                        (12.0 * h - 6.0 * (v1 + v0) * t + (a1 - a0) * t2) / (2.0 * t3 * t2),
                    ])
                }
            }
        });
        let mut traj = PolynomialTrajectory {
            kind,
            duration,
            polys,
            ends: [*start, *end],
        };
        let exact = |given: &MotionState<N>, t: f64| {
            let mut s = traj.evaluate(t);
            s.q = given.q;
            s.qd = given.qd;
            if kind == PolynomialKind::Quintic {
                s.qdd = given.qdd;
            }
            s
        };
        traj.ends = [exact(start, 0.0), exact(end, duration)];
        if !traj.polys.iter().flat_map(|p| p.0).all(f64::is_finite) || !traj.ends[1].is_finite() {
            return Err(MotionError::NotFinite);
        }
        if duration == 0.0 {
            traj.ends = [MotionState::at_rest(end.q); 2];
        }
        Ok(traj)
    }

    #[inline(always)]
    fn evaluate(&self, t: f64) -> MotionState<N> {
        let mut s = MotionState {
            q: [0.0; N],
            qd: [0.0; N],
            qdd: [0.0; N],
        };
        for (i, p) in self.polys.iter().enumerate() {
            (s.q[i], s.qd[i], s.qdd[i]) = p.eval3(t);
        }
        s
    }

    /// Cubic or quintic.
    pub fn kind(&self) -> PolynomialKind {
        self.kind
    }

    /// Largest |velocity| and |acceleration| of each joint over the whole trajectory.
    pub fn peaks(&self) -> ([f64; N], [f64; N]) {
        let v = self.polys.map(|p| p.derivative().max_abs_on(self.duration));
        let a = self
            .polys
            .map(|p| p.derivative().derivative().max_abs_on(self.duration));
        (v, a)
    }
}

impl<const N: usize> Trajectory<N> for PolynomialTrajectory<N> {
    fn duration(&self) -> f64 {
        self.duration
    }

    #[inline]
    fn sample(&self, t: f64) -> MotionState<N> {
        if t <= 0.0 {
            self.ends[0]
        } else if t >= self.duration {
            self.ends[1]
        } else {
            self.evaluate(t)
        }
    }
}

/// Relative slack on limit checks so the closed-form durations pass despite rounding.
const LIMIT_SLACK: f64 = 1e-9;

/// Shortest duration for which a `kind` trajectory from `start` to `end` stays within `limits`.
///
/// Rest-to-rest moves use the closed forms (quintic: peak speed 15h/8T, peak acceleration
/// 10h/(√3 T²); cubic: 3h/2T and 6h/T²); other boundary states search for the shortest feasible
/// time, checking the exact peaks of each polynomial.
pub fn fit_duration<const N: usize>(
    kind: PolynomialKind,
    start: &MotionState<N>,
    end: &MotionState<N>,
    limits: &MotionLimits<N>,
) -> Result<f64, MotionError> {
    for i in 0..N {
        let (v, a) = (limits.max_velocity[i], limits.max_acceleration[i]);
        if !(v.is_finite() && v > 0.0 && a.is_finite() && a > 0.0) {
            return Err(MotionError::InvalidLimits { joint: i });
        }
        if start.qd[i].abs().max(end.qd[i].abs()) > v * (1.0 + LIMIT_SLACK) {
            return Err(MotionError::BoundaryExceedsLimits { joint: i });
        }
        if kind == PolynomialKind::Quintic
            && start.qdd[i].abs().max(end.qdd[i].abs()) > a * (1.0 + LIMIT_SLACK)
        {
            return Err(MotionError::BoundaryExceedsLimits { joint: i });
        }
    }
    let (kv, ka) = match kind {
        PolynomialKind::Cubic => (1.5, 6.0),
        PolynomialKind::Quintic => (15.0 / 8.0, 10.0 / 3f64.sqrt()),
    };
    let rest_to_rest = (0..N)
        .map(|i| {
            let h = (end.q[i] - start.q[i]).abs();
            (kv * h / limits.max_velocity[i]).max((ka * h / limits.max_acceleration[i]).sqrt())
        })
        .fold(0.0, f64::max);
    let at_rest = |s: &MotionState<N>| s.qd.iter().chain(&s.qdd).all(|&v| v == 0.0);
    if at_rest(start) && at_rest(end) {
        return Ok(rest_to_rest);
    }
    let feasible = |t: f64| {
        PolynomialTrajectory::new(kind, start, end, t).is_ok_and(|traj| {
            let (v, a) = traj.peaks();
            (0..N).all(|i| {
                v[i] <= limits.max_velocity[i] * (1.0 + LIMIT_SLACK)
                    && a[i] <= limits.max_acceleration[i] * (1.0 + LIMIT_SLACK)
            })
        })
    };
    // Grow until feasible, then bisect down to the shortest feasible time.
    let mut lo = 0.0;
    let mut hi = rest_to_rest.max(1e-3);
    while !feasible(hi) {
        lo = hi;
        hi *= 1.5;
        if hi > 1e5 {
            return Err(MotionError::NoFeasibleDuration);
        }
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) { hi = mid } else { lo = mid }
    }
    Ok(hi)
}
