//! How the tool gets where the state machine sends it: a target at the edge of the reach moved
//! within a slack, a passage through via points flowing where it keeps to the corridor over the
//! ball and the safe height, else stop by stop (by way of home where the direct path is low).

use hephaestus_arm::{Arm, ArmError, MoveReport, TrackingSample};
use hephaestus_kinematics::JointVector;
use hephaestus_link::ArmLink;
use hephaestus_motion::{Trajectory, WaypointTrajectory};
use nalgebra::Vector3;

use crate::machine::Passage;

/// How far a tool target may be moved, towards or away from the base's axis, to bring it inside
/// the joint limits: a ball located at the very edge of the reach is still grasped (the fingers
/// close over more than this), one truly out of reach is still refused.
pub const REACH_SLACK_MM: f64 = 1.5;

/// Joint angles (seeded by `seed`) that put the tool at `x`, or at `x` moved by
/// [`REACH_SLACK_MM`] in or out along the base's radius when the kinematics refuse `x` itself;
/// the first refusal when neither helps.
fn solve_within_slack<L: ArmLink>(
    arm: &Arm<L>,
    x: &Vector3<f64>,
    seed: &JointVector,
) -> Result<JointVector, ArmError> {
    let solve = |x: &Vector3<f64>| arm.model().solve_ik(x, seed, &arm.settings.solver).map(|s| s.q);
    let refused = match solve(x) {
        Err(e) => ArmError::Ik(e),
        Ok(q) => return Ok(q),
    };
    let radial = Vector3::new(x.x, x.y, 0.0);
    let Some(out) = radial.try_normalize(1e-9) else {
        return Err(refused);
    };
    [x - out * REACH_SLACK_MM, x + out * REACH_SLACK_MM]
        .iter()
        .find_map(|nudged| solve(nudged).ok())
        .ok_or(refused)
}

/// [`Arm::move_cp`] to `x`, or, when the kinematics refuse it, to `x` moved by
/// [`REACH_SLACK_MM`] in or out along the base's radius; the first refusal when neither helps.
pub fn move_within_slack<L: ArmLink>(arm: &mut Arm<L>, x: &Vector3<f64>) -> Result<MoveReport, ArmError> {
    let seed = arm.measured_jp()?;
    let q = solve_within_slack(arm, x, &seed)?;
    arm.move_jp(&q)
}

/// The lowest the tool may pass over the table on a move between poses (mm): a held ball's
/// bottom (12 mm below the tool) then clears the bins' 30 mm walls and the balls on the board.
pub const SAFE_HEIGHT_MM: f64 = 55.0;

/// How far the tool may stray from the vertical through a ball while it is lower than the
/// point above the ball (mm): the moves from rest to rest a flowing one replaces (straight in
/// joint space, so not quite straight down) stray up to 3.4 mm over the board (243 ball
/// positions 10 mm apart), and a flowing path may stray as far, but little more.
pub const CORRIDOR_MM: f64 = 4.0;

impl Passage {
    /// Whether `traj` keeps to the corridor over the ball (on the segment between the ball and
    /// the point above it) and, past that point, to the safe height where asked.
    fn allows(&self, model: &hephaestus_kinematics::ArmModel, traj: &WaypointTrajectory<3>, dt: f64) -> bool {
        let top = self.points.first().map_or(f64::INFINITY, |p| p.z) - 0.5;
        let times = traj.waypoint_times();
        let above_at = times.get(1).copied().unwrap_or(0.0);
        // A pick ends at the ball; a carry begins there.
        let picks = self.points.last() == Some(&self.ball);
        let near_ball = |t: f64| {
            if picks {
                t >= times[times.len() - 2]
            } else {
                t <= above_at
            }
        };
        let ticks = (traj.duration() / dt).ceil() as usize;
        (0..=ticks).all(|k| {
            let t = (k as f64 * dt).min(traj.duration());
            let tool = model.forward(&traj.sample(t).q.into());
            let in_corridor =
                !near_ball(t) || tool.z >= top || (tool.xy() - self.ball.xy()).norm() <= CORRIDOR_MM;
            let clear = !self.clear || t <= above_at || tool.z >= SAFE_HEIGHT_MM;
            // Nothing on a passage is lower than the ball: a pick must not overshoot into the table.
            in_corridor && clear && tool.z >= self.ball.z - 1.0
        })
    }

    /// Joint velocities to pass the via points of `chain` (joint angles of the points, after
    /// the start `from`) with: straight down onto the ball (or up from it) at the point above
    /// it, along the bisector of the legs in and out at any other; the speed the slower
    /// neighbouring leg averages from rest to rest, scaled to 90 % of the joint limits where it
    /// would exceed them. `None` for a chain with no via point or a via at a singular pose.
    fn via_velocities(
        &self,
        model: &hephaestus_kinematics::ArmModel,
        kind: hephaestus_motion::PolynomialKind,
        from: &JointVector,
        chain: &[JointVector],
    ) -> Option<Vec<JointVector>> {
        let joints: Vec<JointVector> = std::iter::once(*from).chain(chain.iter().copied()).collect();
        let arrays: Vec<[f64; 3]> = joints.iter().map(|&q| q.into()).collect();
        let limits = hephaestus_motion::arm_limits(model);
        let times = WaypointTrajectory::rest_to_rest_times(kind, &arrays, &limits).ok()?;
        let tool: Vec<Vector3<f64>> = joints.iter().map(|q| model.forward(q)).collect();
        let picks = self.points.last() == Some(&self.ball);
        (1..joints.len() - 1)
            .map(|k| {
                let (inbound, outbound) = (tool[k] - tool[k - 1], tool[k + 1] - tool[k]);
                let speed = (inbound.norm() / (times[k] - times[k - 1]))
                    .min(outbound.norm() / (times[k + 1] - times[k]));
                let direction = if k == 1 {
                    Vector3::z() * if picks { -1.0 } else { 1.0 }
                } else {
                    (inbound.try_normalize(1e-9)? + outbound.try_normalize(1e-9)?).try_normalize(1e-9)?
                };
                let qd = model.jacobian(&joints[k]).try_inverse()? * direction * speed;
                let worst = (0..3)
                    .map(|i| qd[i].abs() / model.joints()[i].max_velocity)
                    .fold(0.0, f64::max);
                Some(if worst > 0.9 { qd * (0.9 / worst) } else { qd })
            })
            .collect()
    }
}

/// Move the tool along `passage`: one flowing move when its path keeps to the passage's
/// corridor and safe height (with home added before the last point when the direct path is
/// too low), else one move to each point, stopping at each (and by way of home when the last
/// leg would be low): the moves made, in order. A point out of reach is refused before
/// anything moves.
pub fn move_through<L: ArmLink>(
    arm: &mut Arm<L>,
    passage: &Passage,
    home: &Vector3<f64>,
) -> Result<Vec<MoveReport>, ArmError> {
    move_through_watched(arm, passage, home, &mut |_| {})
}

/// [`move_through`], telling `watch` of every tick of the flowing move (see
/// [`Arm::follow_watched`]); moves made stop by stop are not watched.
pub fn move_through_watched<L: ArmLink>(
    arm: &mut Arm<L>,
    passage: &Passage,
    home: &Vector3<f64>,
    watch: &mut dyn FnMut(&TrackingSample),
) -> Result<Vec<MoveReport>, ArmError> {
    let Some((last, vias)) = passage.points.split_last() else {
        return Ok(Vec::new());
    };
    let from = arm.measured_jp()?;
    let mut seed = from;
    let mut qs = Vec::with_capacity(passage.points.len() + 1);
    for x in &passage.points {
        seed = solve_within_slack(arm, x, &seed)?;
        qs.push(seed);
    }
    let mut candidates = vec![qs.clone()];
    if passage.clear {
        let by_home = solve_within_slack(arm, home, &from)?;
        let mut q = qs.clone();
        q.insert(q.len() - 1, by_home);
        candidates.push(q);
    }
    let dt = 1.0 / arm.settings.rate_hz;
    for chain in candidates {
        let tool_flow = passage.via_velocities(arm.model(), arm.settings.kind, &from, &chain);
        for velocities in [tool_flow.as_deref(), None] {
            // A plan the limits refuse mid-blend is not an error: the stopping moves are the way.
            if let Ok(traj) = arm.plan_through(&chain, velocities)
                && passage.allows(arm.model(), &traj, dt)
            {
                return Ok(vec![arm.follow_through_watched(&traj, watch)?]);
            }
        }
    }
    let mut moves = Vec::new();
    for x in vias {
        moves.push(move_within_slack(arm, x)?);
    }
    if passage.clear {
        moves.extend(move_clear(arm, last, home)?);
    } else {
        moves.push(move_within_slack(arm, last)?);
    }
    Ok(moves)
}

/// [`move_within_slack`] to `x` straight in joint space when the tool stays above
/// [`SAFE_HEIGHT_MM`] all the way (the path a joint-space move follows), else by way of `home`:
/// the moves made, in order.
pub fn move_clear<L: ArmLink>(
    arm: &mut Arm<L>,
    x: &Vector3<f64>,
    home: &Vector3<f64>,
) -> Result<Vec<MoveReport>, ArmError> {
    let from = arm.measured_jp()?;
    // An unreachable `x` is refused by the move itself, as a plain move's would be.
    let low = solve_within_slack(arm, x, &from).is_ok_and(|q| {
        (0..=20).any(|k| {
            let q = from + (q - from) * (k as f64 / 20.0);
            arm.model().forward(&q).z < SAFE_HEIGHT_MM
        })
    });
    let mut moves = Vec::new();
    if low {
        moves.push(move_within_slack(arm, home)?);
    }
    moves.push(move_within_slack(arm, x)?);
    Ok(moves)
}
