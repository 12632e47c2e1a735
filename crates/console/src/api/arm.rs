//! The arm's paths: jog, move, gripper, teach, the sort, and the simulated bench's balls.

use std::sync::atomic::Ordering;
use std::sync::mpsc::RecvTimeoutError;
use std::time::Duration;

use hephaestus_bench::{Jog, Taught};
use hephaestus_kinematics::units::radians;
use hephaestus_serve::Request;
use hephaestus_vision::BallColor;
use nalgebra::Vector3;

use super::{Answer, body, json_reply};
use crate::Shared;
use crate::error::ApiError;
use crate::wire::{BallsBody, BallsPut, GripperBody, JogBody, MoveBody, SortStopping, TeachBody};
use crate::worker::{Job, Order};

/// The longest a move is waited for before its request is answered anyway (s).
const MOVE_WAIT_S: u64 = 120;
/// The largest jog step (mm, °).
const MAX_STEP_MM: f64 = 50.0;
const MAX_STEP_DEG: f64 = 30.0;
/// The farthest a move's target may be named (mm): past it, no arm of this kind reaches.
const MAX_TARGET_MM: f64 = 10_000.0;

fn finite(v: f64, field: &'static str, max: f64) -> Result<f64, ApiError> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        Err(ApiError::field(
            field,
            format!("must be a number within ±{max}, got {v}"),
        ))
    }
}

pub(super) fn jog(request: &Request) -> Result<Job, ApiError> {
    let j: JogBody = body(request)?;
    match (j.axis.as_deref(), j.step_mm, j.joint, j.step_deg) {
        (Some(axis), Some(step), None, None) => {
            let axis = ["x", "y", "z"]
                .iter()
                .position(|a| *a == axis)
                .ok_or_else(|| ApiError::field("axis", format!("must be x, y or z, not `{axis}`")))?;
            let step_mm = finite(step, "step_mm", MAX_STEP_MM)?;
            Ok(Job::Jog(Jog::Tool { axis, step_mm }))
        }
        (None, None, Some(joint @ 1..=3), Some(step)) => Ok(Job::Jog(Jog::Joint {
            joint: joint - 1,
            step_rad: radians(finite(step, "step_deg", MAX_STEP_DEG)?),
        })),
        (None, None, Some(joint), Some(_)) => Err(ApiError::field(
            "joint",
            format!("must be 1, 2 or 3, not {joint}"),
        )),
        _ => Err(ApiError::field(
            "jog",
            "is {\"axis\": \"x\", \"step_mm\": 5} or {\"joint\": 1, \"step_deg\": 2}",
        )),
    }
}

pub(super) fn moved(request: &Request) -> Result<Job, ApiError> {
    let m: MoveBody = body(request)?;
    let [x, y, z] = m.tool_mm;
    finite(x, "tool_mm[0]", MAX_TARGET_MM)?;
    finite(y, "tool_mm[1]", MAX_TARGET_MM)?;
    finite(z, "tool_mm[2]", MAX_TARGET_MM)?;
    Ok(Job::Move(Vector3::new(x, y, z)))
}

pub(super) fn gripper(request: &Request) -> Result<Job, ApiError> {
    let g: GripperBody = body(request)?;
    Ok(Job::Gripper(g.closed))
}

pub(super) fn teach(request: &Request) -> Result<Job, ApiError> {
    let t: TeachBody = body(request)?;
    match (t.what.as_str(), t.color) {
        ("home", None) => Ok(Job::Teach(Taught::Home)),
        ("bin", Some(color)) if !color.trim().is_empty() => {
            Ok(Job::Teach(Taught::Bin(BallColor::from(color.trim()))))
        }
        _ => Err(ApiError::field(
            "teach",
            "is {\"what\": \"home\"} or {\"what\": \"bin\", \"color\": \"red\"}",
        )),
    }
}

/// Hand `job` to the arm's thread (once the arm is free) and wait for its answer (a sort
/// answers as it starts). The route has checked the client holds control.
pub(crate) fn order(shared: &Shared, job: Job) -> Answer {
    if shared
        .working
        .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        let busy = shared.published.now().and_then(|s| s.busy).unwrap_or("command");
        return Err(ApiError::Busy(busy));
    }
    let (answer, answered) = std::sync::mpsc::channel();
    let sent = super::lock(&shared.orders)?.send(Order { job, answer });
    if sent.is_err() {
        shared.working.store(false, Ordering::SeqCst);
        return Err(ApiError::ArmGone);
    }
    match answered.recv_timeout(Duration::from_secs(MOVE_WAIT_S)) {
        Ok(answer) => answer,
        Err(RecvTimeoutError::Timeout) => Err(ApiError::Timeout(MOVE_WAIT_S)),
        Err(RecvTimeoutError::Disconnected) => Err(ApiError::ArmGone),
    }
}

/// Stop the sort (anyone may: it is a STOP that acts only while a sort runs).
pub(super) fn sort_stop(shared: &Shared) -> Answer {
    let running = shared.published.now().is_some_and(|s| s.sort.running);
    if running {
        shared.stop.store(true, Ordering::SeqCst);
    }
    Ok(json_reply(&SortStopping { stopping: running }))
}

pub(super) fn hands(shared: &Shared) -> Result<&dyn crate::Hands, ApiError> {
    shared.hands.as_deref().ok_or(ApiError::Unmet(
        "only the simulated bench has hands: put the balls down yourself",
    ))
}

pub(super) fn balls(shared: &Shared, request: &Request) -> Answer {
    let b: BallsBody = body(request)?;
    if !(1..=12).contains(&b.n) {
        return Err(ApiError::field("n", format!("must be 1–12, got {}", b.n)));
    }
    let put = hands(shared)?.put_balls(b.n, b.seed);
    Ok(json_reply(&BallsPut { put }))
}
