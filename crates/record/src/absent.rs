//! A build without rerun's SDK: no recording can be made, and starting one says why.

use hephaestus_camera::{BoardPose, Camera};
use hephaestus_sorter::{Observer, SortEvent};

use crate::{RecordError, RecordSummary, Sink, Workspace};

/// No value of this type exists in a build without the `sdk` feature.
#[derive(Debug)]
pub enum Recorder {}

/// No value of this type exists in a build without the `sdk` feature.
#[derive(Debug)]
pub enum Keepalive {}

impl Recorder {
    /// Refused: this build has no SDK (or, for [`Sink::Serve`], no web viewer).
    pub fn start(sink: Sink, _workspace: Workspace) -> Result<Recorder, RecordError> {
        Err(RecordError::NotBuilt {
            feature: match sink {
                Sink::File(_) => "sdk",
                Sink::Serve => "serve",
            },
        })
    }

    /// Never called: there is no recorder.
    pub fn viewer_url(&self) -> Option<&str> {
        match *self {}
    }

    /// Never called: there is no recorder.
    pub fn camera(&mut self, _camera: Camera, _pose: BoardPose) {
        match *self {}
    }

    /// Never called: there is no recorder.
    pub fn finish(self) -> Result<(RecordSummary, Keepalive), RecordError> {
        match self {}
    }
}

impl Observer for Recorder {
    fn observe(&mut self, _: SortEvent) {
        match *self {}
    }
}
