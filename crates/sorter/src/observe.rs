//! What the driver tells the world as a sort happens ([`SortEvent`]s to an [`Observer`]), and
//! where its frames come from ([`FrameSource`]).

use std::time::Duration;

use hephaestus_arm::MoveReport;
use hephaestus_vision::BallColor;
use image::RgbImage;
use nalgebra::Vector3;

use crate::perception::Located;
use crate::report::Transition;

/// Where frames come from: a webcam, or the simulator's camera.
pub trait FrameSource {
    /// Why a frame could not be had (the source's own error, its kind kept).
    type Error: std::error::Error + Send + Sync + 'static;

    /// The newest frame, taken after this call.
    fn frame(&mut self) -> Result<RgbImage, Self::Error>;

    /// The newest frame the source already holds, and how long ago it was taken, without
    /// waiting for one: a look taken while the arm moves must not hold up its setpoints.
    /// `None` when none is ready, or the source cannot say when it was taken: then no look is
    /// taken on the move, and the sorter stops to look as it otherwise would.
    fn ready_frame(&mut self) -> Option<(RgbImage, Duration)> {
        None
    }

    /// What the scene really holds as of the last frame (colour, centre in the robot frame),
    /// where that is known: the simulator knows; a webcam does not.
    fn truth(&self) -> Vec<(BallColor, Vector3<f64>)> {
        Vec::new()
    }
}

/// What a sort does, as it happens, for a recording or plots. Times are arm time (s) from the
/// start of the sort.
#[derive(Debug, Clone)]
pub enum SortEvent {
    /// The state machine moved on.
    Transition(Transition),
    /// A move that started at `t`; its samples' times count from there.
    Moved {
        /// Arm time it started (s).
        t: f64,
        /// What it did.
        report: MoveReport,
    },
    /// The gripper was commanded.
    Gripper {
        /// Arm time (s).
        t: f64,
        /// Closed (or opened).
        closed: bool,
    },
    /// A frame, what perception made of it (and how long that took), and the truth if known.
    Looked {
        /// Arm time (s).
        t: f64,
        /// The frame.
        frame: RgbImage,
        /// The balls located in it.
        seen: Vec<Located>,
        /// How long perception took (ms, wall clock).
        perception_ms: f64,
        /// Where the balls really are, where known.
        truth: Vec<(BallColor, Vector3<f64>)>,
    },
}

/// Receives [`SortEvent`]s. Implementations must be cheap: they run in the control loop, so a
/// recorder hands events to a thread of its own (as the `Sender` implementation does).
pub trait Observer {
    /// Take one event.
    fn observe(&mut self, event: SortEvent);
}

/// No observer.
impl Observer for () {
    fn observe(&mut self, _: SortEvent) {}
}

/// Keep every event (for plots after the sort).
impl Observer for Vec<SortEvent> {
    fn observe(&mut self, event: SortEvent) {
        self.push(event);
    }
}

/// An observer lent out.
impl<O: Observer + ?Sized> Observer for &mut O {
    fn observe(&mut self, event: SortEvent) {
        (**self).observe(event);
    }
}

/// Two observers, each told everything.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe(&mut self, event: SortEvent) {
        self.0.observe(event.clone());
        self.1.observe(event);
    }
}

/// An observer that may be absent.
impl<O: Observer> Observer for Option<O> {
    fn observe(&mut self, event: SortEvent) {
        if let Some(o) = self {
            o.observe(event);
        }
    }
}

/// Hand every event to another thread; a receiver that has gone away is ignored.
impl Observer for std::sync::mpsc::Sender<SortEvent> {
    fn observe(&mut self, event: SortEvent) {
        let _ = self.send(event);
    }
}
