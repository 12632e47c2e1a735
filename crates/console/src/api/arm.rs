//! The arm's paths: jog, move, gripper, teach, the sort, and the simulated bench's balls.

use std::sync::atomic::Ordering;
use std::sync::mpsc::RecvTimeoutError;
use std::time::Duration;

use hephaestus_bench::{Jog, Taught};
use hephaestus_kinematics::units::radians;
use hephaestus_serve::Request;
use hephaestus_vision::BallColor;
use nalgebra::Vector3;
use serde::Deserialize;
use serde_json::json;

use super::{Answer, body, client, json_reply, lock};
use crate::worker::{Job, Order};
use crate::{ApiError, Shared};

/// The longest a move is waited for before its request is answered anyway.
const MOVE_WAIT: Duration = Duration::from_secs(120);
/// The largest jog step (mm, °).
const MAX_STEP_MM: f64 = 50.0;
const MAX_STEP_DEG: f64 = 30.0;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JogBody {
    axis: Option<String>,
    step_mm: Option<f64>,
    joint: Option<usize>,
    step_deg: Option<f64>,
}

fn finite(v: f64, what: &str, max: f64) -> Result<f64, ApiError> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        Err(ApiError::new(
            400,
            &format!("{what} must be a number within ±{max}, got {v}"),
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
                .ok_or_else(|| ApiError::new(400, &format!("axis must be x, y or z, not `{axis}`")))?;
            let step_mm = finite(step, "step_mm", MAX_STEP_MM)?;
            Ok(Job::Jog(Jog::Tool { axis, step_mm }))
        }
        (None, None, Some(joint @ 1..=3), Some(step)) => Ok(Job::Jog(Jog::Joint {
            joint: joint - 1,
            step_rad: radians(finite(step, "step_deg", MAX_STEP_DEG)?),
        })),
        (None, None, Some(joint), Some(_)) => Err(ApiError::new(
            400,
            &format!("joint must be 1, 2 or 3, not {joint}"),
        )),
        _ => Err(ApiError::new(
            400,
            "a jog is {\"axis\": \"x\", \"step_mm\": 5} or {\"joint\": 1, \"step_deg\": 2}",
        )),
    }
}

pub(super) fn moved(request: &Request) -> Result<Job, ApiError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct MoveBody {
        tool_mm: [f64; 3],
    }
    let m: MoveBody = body(request)?;
    let [x, y, z] = m.tool_mm;
    for (v, name) in [(x, "x"), (y, "y"), (z, "z")] {
        finite(v, &format!("tool_mm {name}"), 10_000.0)?;
    }
    Ok(Job::Move(Vector3::new(x, y, z)))
}

pub(super) fn gripper(request: &Request) -> Result<Job, ApiError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct GripperBody {
        closed: bool,
    }
    let g: GripperBody = body(request)?;
    Ok(Job::Gripper(g.closed))
}

pub(super) fn teach(request: &Request) -> Result<Job, ApiError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct TeachBody {
        what: String,
        color: Option<String>,
    }
    let t: TeachBody = body(request)?;
    match (t.what.as_str(), t.color) {
        ("home", None) => Ok(Job::Teach(Taught::Home)),
        ("bin", Some(color)) if !color.trim().is_empty() => {
            Ok(Job::Teach(Taught::Bin(BallColor::from(color.trim()))))
        }
        _ => Err(ApiError::new(
            400,
            "teach {\"what\": \"home\"} or {\"what\": \"bin\", \"color\": \"red\"}",
        )),
    }
}

/// Hand `job` to the arm's thread (once the client has control and the arm is free) and wait
/// for its answer (a sort answers as it starts).
pub(super) fn order(shared: &Shared, request: &Request, job: Job) -> Answer {
    shared.control.claim(&client(request))?;
    if shared
        .working
        .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        let busy = shared.published.now().and_then(|s| s.busy).unwrap_or("command");
        return Err(ApiError::new(
            409,
            &format!("the arm is busy with a {busy}: wait for it, or STOP"),
        ));
    }
    let (answer, answered) = std::sync::mpsc::channel();
    let sent = lock(&shared.orders)?.send(Order { job, answer });
    if sent.is_err() {
        shared.working.store(false, Ordering::SeqCst);
        return Err(ApiError::new(503, "the arm's thread has ended"));
    }
    match answered.recv_timeout(MOVE_WAIT) {
        Ok(Ok(v)) => Ok(json_reply(&v)),
        Ok(Err(e)) => Err(e),
        Err(RecvTimeoutError::Timeout) => Err(ApiError::new(
            504,
            "no answer from the arm in 120 s; it may still be moving",
        )),
        Err(RecvTimeoutError::Disconnected) => Err(ApiError::new(503, "the arm's thread has ended")),
    }
}

pub(super) fn hands(shared: &Shared) -> Result<&dyn crate::Hands, ApiError> {
    shared.hands.as_deref().ok_or_else(|| {
        ApiError::new(
            409,
            "only the simulated bench has hands: put the balls down yourself",
        )
    })
}

pub(super) fn balls(shared: &Shared, request: &Request) -> Answer {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct BallsBody {
        n: usize,
        #[serde(default)]
        seed: u64,
    }
    shared.control.claim(&client(request))?;
    let b: BallsBody = body(request)?;
    if !(1..=12).contains(&b.n) {
        return Err(ApiError::new(400, "n must be 1–12"));
    }
    let put = hands(shared)?.put_balls(b.n, b.seed);
    Ok(json_reply(&json!({ "put": put })))
}
