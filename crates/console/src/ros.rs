//! Commands from ROS 2 (`hephaestus/joint_trajectory`, taken only when the console's owner
//! asks for them): each followed through the same checks as every move — the joint limits at
//! every control tick, each joint's speed and acceleration, the table — on the arm's thread,
//! one at a time, and only while no client of the console holds control. Refused ones are
//! said, on the page and on `/hephaestus/state`.

use std::sync::Arc;
use std::sync::mpsc::Receiver;

use hephaestus_kinematics::JointVector;
use hephaestus_ros2::msgs::JointTrajectory;

use crate::error::ApiError;
use crate::worker::Job;
use crate::{Shared, api};

/// Say `line` on the page's narrative and on `/hephaestus/state` (as `{"said": line}`).
pub(crate) fn say(shared: &Shared, line: String) {
    shared.live.state(serde_json::json!({ "said": line }));
    shared.published.say(line);
}

/// The job `traj` asks for: its points in the joint vector's order (by the joints' names),
/// their times from now.
fn job(shared: &Shared, traj: &JointTrajectory) -> Result<Job, ApiError> {
    let names: [String; 3] = {
        let config = api::lock(&shared.config)?;
        let model = config.arm_model().map_err(|e| ApiError::Bench(e.into()))?;
        [0, 1, 2].map(|i| model.joints()[i].name.clone())
    };
    let index: Vec<usize> = names
        .iter()
        .map(|n| traj.joint_names.iter().position(|m| m == n))
        .collect::<Option<_>>()
        .filter(|_| traj.joint_names.len() == 3)
        .ok_or_else(|| {
            ApiError::field(
                "joint_names",
                format!(
                    "must be the arm's three joints {names:?}, got {:?}",
                    traj.joint_names
                ),
            )
        })?;
    let mut points = Vec::with_capacity(traj.points.len());
    let mut times = Vec::with_capacity(traj.points.len());
    for p in &traj.points {
        let at = |i: usize| p.positions.get(index[i]).copied().unwrap_or(f64::NAN);
        points.push(JointVector::new(at(0), at(1), at(2)));
        times.push(p.time_from_start.nanos() as f64 * 1e-9);
    }
    Ok(Job::Follow { points, times })
}

/// Follow `traj`, unless a client holds control or the arm is busy.
fn follow(shared: &Shared, traj: &JointTrajectory) -> Result<(), ApiError> {
    if let Some(holder) = shared.control.holder() {
        return Err(ApiError::NotInControl { holder: Some(holder) });
    }
    let job = job(shared, traj)?;
    api::order(shared, job).map(|_| ())
}

/// Take trajectory commands until their senders are gone or the console shuts down.
pub(crate) fn run(shared: &Arc<Shared>, trajectories: &Receiver<JointTrajectory>) {
    use std::sync::atomic::Ordering;
    while !shared.shutdown.load(Ordering::SeqCst) {
        match trajectories.recv_timeout(std::time::Duration::from_millis(100)) {
            Ok(traj) => {
                let n = traj.points.len();
                let s = if n == 1 { "" } else { "s" };
                say(shared, format!("a joint_trajectory from ROS: {n} point{s}"));
                let line = match follow(shared, &traj) {
                    Ok(()) => "the joint_trajectory from ROS is done".to_owned(),
                    Err(e) if matches!(&e, ApiError::Arm(arm) if !arm.is_refusal()) => {
                        format!("the joint_trajectory from ROS ended early: {e}")
                    }
                    Err(e) => format!("a joint_trajectory from ROS was refused: {e}"),
                };
                say(shared, line);
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return,
        }
    }
}
