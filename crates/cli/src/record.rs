//! `sort --record FILE.rrd` and `sort --serve`: a rerun recording of the sort. rerun's SDK takes
//! long to build, so it is behind the `rerun` cargo feature (the web viewer behind
//! `rerun-serve`); without it these options say how to get it.

use std::path::Path;

use hephaestus_camera::{BoardPose, Camera};
use hephaestus_config::Config;
use hephaestus_kinematics::ArmModel;
use hephaestus_workspace::Bin;
use serde_json::Value;

use crate::output::Failure;

#[cfg(feature = "rerun")]
pub type Recording = hephaestus_record::Recorder;

/// This build records nothing: no value of this type exists.
#[cfg(not(feature = "rerun"))]
pub enum Recording {}

#[cfg(not(feature = "rerun"))]
impl hephaestus_sorter::Observer for Recording {
    fn observe(&mut self, _: hephaestus_sorter::SortEvent) {
        match *self {}
    }
}

/// Start the recording the options ask for, if any.
pub fn start(
    file: Option<&Path>,
    serve: bool,
    config: &Config,
    model: &ArmModel,
    bins: Vec<Bin>,
) -> Result<Option<Recording>, Failure> {
    if file.is_none() && !serve {
        return Ok(None);
    }
    if file.is_some() && serve {
        return Err(Failure::BadInput("--record and --serve: choose one".into()));
    }
    start_sink(file, serve, config, model, bins).map(Some)
}

#[cfg(feature = "rerun")]
fn start_sink(
    file: Option<&Path>,
    serve: bool,
    config: &Config,
    model: &ArmModel,
    bins: Vec<Bin>,
) -> Result<Recording, Failure> {
    use hephaestus_record::{Sink, Workspace};
    let sink = match (file, serve) {
        (Some(path), _) => Sink::File(path.to_path_buf()),
        #[cfg(feature = "rerun-serve")]
        (None, true) => Sink::Serve,
        _ => return Err(not_built("--serve", "rerun-serve")),
    };
    let workspace = Workspace {
        model: model.clone(),
        board: hephaestus_camera::Board::printed(),
        board_to_robot: config.camera.board_to_robot,
        bins,
        ball_radius_mm: config.camera.ball_radius_mm,
    };
    let recorder = hephaestus_record::Recorder::start(sink, workspace).map_err(Failure::bad_input)?;
    if let Some(url) = recorder.viewer_url() {
        crate::output::note(&format!("watch the sort at {url}"));
    }
    Ok(recorder)
}

#[cfg(not(feature = "rerun"))]
fn start_sink(
    file: Option<&Path>,
    _serve: bool,
    _config: &Config,
    _model: &ArmModel,
    _bins: Vec<Bin>,
) -> Result<Recording, Failure> {
    Err(match file {
        Some(_) => not_built("--record", "rerun"),
        None => not_built("--serve", "rerun-serve"),
    })
}

fn not_built(option: &str, feature: &str) -> Failure {
    Failure::BadInput(format!(
        "{option} needs a build with the `{feature}` feature: cargo run --release --features {feature} -- sort {option} …"
    ))
}

/// Finish the recording: the camera the sort used, then wait for everything to be written. A
/// served recording stays up until the user stops the program.
pub fn finish(
    recording: Option<Recording>,
    camera: Camera,
    pose: BoardPose,
    serving: bool,
) -> Result<Option<Value>, Failure> {
    let Some(recording) = recording else {
        return Ok(None);
    };
    finish_sink(recording, camera, pose, serving).map(Some)
}

#[cfg(feature = "rerun")]
fn finish_sink(
    mut recording: Recording,
    camera: Camera,
    pose: BoardPose,
    serving: bool,
) -> Result<Value, Failure> {
    recording.camera(camera, pose);
    let url = recording.viewer_url().map(str::to_owned);
    let (summary, keep) = recording.finish().map_err(Failure::unmet)?;
    if let (true, Some(url)) = (serving, url) {
        crate::output::note(&format!(
            "the sort is done; the recording stays on offer at {url} (Ctrl-C to stop)"
        ));
        loop {
            std::thread::park();
        }
    }
    drop(keep);
    Ok(serde_json::json!({ "entities": summary.entities, "events": summary.events }))
}

#[cfg(not(feature = "rerun"))]
fn finish_sink(
    recording: Recording,
    _camera: Camera,
    _pose: BoardPose,
    _serving: bool,
) -> Result<Value, Failure> {
    match recording {}
}
