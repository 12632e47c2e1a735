//! `sort --record FILE.rrd` and `sort --serve`: a rerun recording of the sort
//! (`hephaestus-record`). rerun's SDK takes long to build, so it is behind the `rerun` cargo
//! feature (the web viewer behind `rerun-serve`); a build without it says how to get it.

use std::path::Path;

use hephaestus_camera::{BoardPose, Camera};
use hephaestus_config::Config;
use hephaestus_kinematics::ArmModel;
use hephaestus_record::{RecordError, Recorder, Sink, Workspace};
use hephaestus_workspace::Bin;
use serde_json::Value;

use crate::output::Failure;

/// A recording's failure: one this build cannot make says the cargo feature that brings it.
fn record_failure(e: RecordError) -> Failure {
    match e {
        RecordError::NotBuilt { feature } => {
            let (option, feature) = if feature == "serve" {
                ("--serve", "rerun-serve")
            } else {
                ("--record", "rerun")
            };
            Failure::BadInput(format!(
                "{option} needs a build with the `{feature}` feature: cargo run --release --features {feature} -- sort {option} …"
            ))
        }
        e => Failure::bad_input(e),
    }
}

/// Start the recording the options ask for, if any.
pub fn start(
    file: Option<&Path>,
    serve: bool,
    config: &Config,
    model: &ArmModel,
    bins: Vec<Bin>,
) -> Result<Option<Recorder>, Failure> {
    let sink = match (file, serve) {
        (None, false) => return Ok(None),
        (Some(_), true) => return Err(Failure::BadInput("--record and --serve: choose one".into())),
        (Some(path), false) => Sink::File(path.to_path_buf()),
        (None, true) => Sink::Serve,
    };
    let workspace = Workspace {
        model: model.clone(),
        board: hephaestus_camera::Board::printed(),
        board_to_robot: config.workspace.board_to_robot,
        bins,
        ball_radius_mm: config.workspace.ball_radius_mm,
    };
    let recorder = Recorder::start(sink, workspace).map_err(record_failure)?;
    if let Some(url) = recorder.viewer_url() {
        crate::output::note(&format!("watch the sort at {url}"));
    }
    Ok(Some(recorder))
}

/// Finish the recording: the camera the sort used, then wait for everything to be written. A
/// served recording stays up until the user stops the program.
pub fn finish(
    recording: Option<Recorder>,
    camera: Camera,
    pose: BoardPose,
    serving: bool,
) -> Result<Option<Value>, Failure> {
    let Some(mut recording) = recording else {
        return Ok(None);
    };
    recording.camera(camera, pose);
    let url = recording.viewer_url().map(str::to_owned);
    // Held to the end: while it lives the viewer keeps the recording.
    let (summary, _keep) = recording.finish().map_err(Failure::unmet)?;
    if let (true, Some(url)) = (serving, url) {
        crate::output::note(&format!(
            "the sort is done; the recording stays on offer at {url} (Ctrl-C to stop)"
        ));
        loop {
            std::thread::park();
        }
    }
    Ok(Some(
        serde_json::json!({ "entities": summary.entities, "events": summary.events }),
    ))
}
