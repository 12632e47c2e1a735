//! The recording itself, with rerun's SDK (the `sdk` feature).

use hephaestus_kinematics::units::degrees;
use std::collections::BTreeSet;
use std::sync::mpsc;
use std::thread::JoinHandle;

use hephaestus_camera::{BoardPose, Camera};
use hephaestus_kinematics::JointVector;
use hephaestus_sorter::{Observer, SortEvent};
use hephaestus_vision::BallColor;
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::{RecordError, RecordSummary, Sink, TIMELINE, Workspace};

enum Msg {
    Event(Box<SortEvent>),
    Camera { camera: Camera, pose: BoardPose },
}

/// A recording in progress: hand it events (it is an [`Observer`]), then [`Recorder::finish`].
pub struct Recorder {
    /// Where the web viewer is, when serving.
    viewer_url: Option<String>,
    tx: Option<mpsc::Sender<Msg>>,
    thread: Option<JoinHandle<Result<(RecordSummary, Keepalive), RecordError>>>,
}

/// The recording stream after [`Recorder::finish`]: a served recording stays on offer until
/// this is dropped.
pub struct Keepalive {
    _stream: rerun::RecordingStream,
}

impl Recorder {
    /// Start recording to `sink` on a thread of its own.
    pub fn start(sink: Sink, workspace: Workspace) -> Result<Recorder, RecordError> {
        let builder = rerun::RecordingStreamBuilder::new("hephaestus");
        let (rec, viewer_url) = match &sink {
            Sink::File(path) => (
                builder
                    .save(path)
                    .map_err(|e| RecordError::start(format!("start the recording {}", path.display()), e))?,
                None,
            ),
            #[cfg(feature = "serve")]
            Sink::Serve => {
                let (rec, url) = serve(builder)?;
                (rec, Some(url))
            }
            #[cfg(not(feature = "serve"))]
            Sink::Serve => return Err(RecordError::NotBuilt { feature: "serve" }),
        };
        let (tx, rx) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                let mut w = Writer {
                    rec,
                    workspace,
                    entities: BTreeSet::new(),
                    tool_path: Vec::new(),
                    events: 0,
                };
                w.statics()?;
                for msg in rx {
                    match msg {
                        Msg::Event(e) => {
                            w.events += 1;
                            w.event(*e)?;
                        }
                        Msg::Camera { camera, pose } => w.camera(&camera, &pose)?,
                    }
                }
                w.rec
                    .flush_blocking()
                    .map_err(|e| RecordError::start("flush the recording", e))?;
                let summary = RecordSummary {
                    entities: w.entities,
                    events: w.events,
                };
                Ok((summary, Keepalive { _stream: w.rec }))
            })
            .map_err(|e| RecordError::start("start the recording thread", e))?;
        Ok(Recorder {
            viewer_url,
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    /// The web viewer's address, when the recording is served.
    pub fn viewer_url(&self) -> Option<&str> {
        self.viewer_url.as_deref()
    }

    /// The camera the sort saw with (its estimated calibration): the frustum in the 3-D view.
    pub fn camera(&mut self, camera: Camera, pose: BoardPose) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Msg::Camera { camera, pose });
        }
    }

    /// Wait for everything to be written.
    pub fn finish(mut self) -> Result<(RecordSummary, Keepalive), RecordError> {
        self.tx.take();
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            _ => Err(RecordError::Panicked),
        }
    }
}

impl Observer for Recorder {
    fn observe(&mut self, event: SortEvent) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Msg::Event(Box::new(event)));
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A gRPC server holding the recording, and the web viewer connected to it (on a free port);
/// with the viewer's address.
#[cfg(feature = "serve")]
fn serve(builder: rerun::RecordingStreamBuilder) -> Result<(rerun::RecordingStream, String), RecordError> {
    let rec = builder
        .serve_grpc()
        .map_err(|e| RecordError::start("serve the recording", e))?;
    let grpc = format!("rerun+http://127.0.0.1:{}/proxy", rerun::DEFAULT_SERVER_PORT);
    let viewer = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
        connect_to: vec![grpc],
        open_browser: false,
        ..Default::default()
    })
    .map_err(|e| RecordError::start("serve the web viewer", e))?;
    let url = viewer.server_url();
    viewer.detach();
    Ok((rec, url))
}

fn f32s(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// A ball's colour as the plots draw it, translucent by `alpha`.
fn rgb_of(color: &BallColor, alpha: u8) -> rerun::Color {
    let [r, g, b] = color.display_rgb();
    rerun::Color::from_unmultiplied_rgba(r, g, b, alpha)
}

fn transform(t: &IsometryMatrix3<f64>) -> rerun::Transform3D {
    let q = UnitQuaternion::from_rotation_matrix(&t.rotation);
    let c = q.coords;
    rerun::Transform3D::from_translation_rotation(
        f32s(&t.translation.vector),
        rerun::Quaternion::from_xyzw([c.x as f32, c.y as f32, c.z as f32, c.w as f32]),
    )
}

struct Writer {
    rec: rerun::RecordingStream,
    workspace: Workspace,
    entities: BTreeSet<String>,
    tool_path: Vec<[f32; 3]>,
    events: usize,
}

impl Writer {
    fn log(&mut self, entity: &str, what: &impl rerun::AsComponents) -> Result<(), RecordError> {
        self.entities.insert(entity.to_owned());
        self.rec.log(entity, what).map_err(|e| RecordError::Log {
            entity: entity.to_owned(),
            source: e.into(),
        })
    }

    fn log_static(&mut self, entity: &str, what: &impl rerun::AsComponents) -> Result<(), RecordError> {
        self.entities.insert(entity.to_owned());
        self.rec.log_static(entity, what).map_err(|e| RecordError::Log {
            entity: entity.to_owned(),
            source: e.into(),
        })
    }

    /// The world frame, the board's squares and the bins.
    fn statics(&mut self) -> Result<(), RecordError> {
        self.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let ws = self.workspace.clone();
        let s = ws.board.square_mm;
        let (mut centres, mut halves, mut colors) = (Vec::new(), Vec::new(), Vec::new());
        for j in -1..ws.board.rows as i64 {
            for i in -1..ws.board.cols as i64 {
                let c =
                    ws.board_to_robot
                        .apply(&Vector3::new((i as f64 + 0.5) * s, (j as f64 + 0.5) * s, 0.0));
                centres.push(f32s(&c));
                halves.push([s as f32 / 2.0, s as f32 / 2.0, 0.5]);
                let dark = (i + j).rem_euclid(2) == 0;
                colors.push(if dark {
                    rerun::Color::from_rgb(30, 30, 30)
                } else {
                    rerun::Color::from_rgb(235, 235, 235)
                });
            }
        }
        self.log_static(
            "world/board",
            &rerun::Boxes3D::from_centers_and_half_sizes(centres, halves)
                .with_colors(colors)
                .with_fill_mode(rerun::FillMode::Solid),
        )?;
        if !ws.bins.is_empty() {
            let bins = rerun::Boxes3D::from_centers_and_half_sizes(
                ws.bins.iter().map(|b| {
                    [
                        b.center_mm[0] as f32,
                        b.center_mm[1] as f32,
                        (b.height_mm / 2.0) as f32,
                    ]
                }),
                ws.bins.iter().map(|b| {
                    [
                        b.half_size_mm as f32,
                        b.half_size_mm as f32,
                        (b.height_mm / 2.0) as f32,
                    ]
                }),
            )
            .with_colors(
                ws.bins
                    .iter()
                    .map(|b| rerun::Color::from_rgb(b.rgb[0], b.rgb[1], b.rgb[2])),
            )
            .with_labels(ws.bins.iter().map(|b| format!("{} bin", b.color)))
            .with_fill_mode(rerun::FillMode::Solid);
            self.log_static("world/bins", &bins)?;
        }
        // Each DH frame drawn as its axes; where it is changes with every setpoint.
        for i in 0..4 {
            self.log_static(&format!("world/arm/frame{i}"), &rerun::TransformAxes3D::new(20.0))?;
        }
        // The arm at its homing pose until the first move.
        self.rec.set_duration_secs(TIMELINE, 0.0);
        self.arm(&ws.model.homing_pose())
    }

    /// The links as capsules and every DH frame, at `q`.
    fn arm(&mut self, q: &JointVector) -> Result<(), RecordError> {
        let model = &self.workspace.model;
        let shapes = model.link_shapes(q);
        let frames = model.frames(q);
        let capsules = rerun::Capsules3D::from_endpoints_and_radii(
            shapes.iter().map(|s| f32s(&s.a)),
            shapes.iter().map(|s| f32s(&s.b)),
            shapes.iter().map(|s| s.radius as f32),
        )
        .with_colors([rerun::Color::from_rgb(45, 48, 58); 3])
        .with_labels(shapes.iter().map(|s| s.name));
        self.log("world/arm/links", &capsules)?;
        for (i, f) in frames.0.iter().enumerate() {
            self.log(&format!("world/arm/frame{i}"), &transform(f))?;
        }
        Ok(())
    }

    /// The camera: where it is (from the board's pose and the board's place) and its frustum.
    fn camera(&mut self, camera: &Camera, pose: &BoardPose) -> Result<(), RecordError> {
        let b = self.workspace.board_to_robot.to_matrix();
        let board_to_robot = IsometryMatrix3::from_parts(
            nalgebra::Translation3::new(b[(0, 3)], b[(1, 3)], b[(2, 3)]),
            Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| b[(i, j)])),
        );
        let camera_in_robot = board_to_robot * pose.inverse();
        self.log_static("world/camera", &transform(&camera_in_robot))?;
        let [w, h] = camera.image_size;
        // The frustum of a pinhole with the same focal length: the fisheye's rim is wider.
        let pinhole = rerun::Pinhole::from_focal_length_and_resolution(
            [camera.fx as f32, camera.fy as f32],
            [w as f32, h as f32],
        )
        .with_principal_point([camera.cx as f32, camera.cy as f32])
        .with_image_plane_distance(60.0);
        self.log_static("world/camera/image", &pinhole)
    }

    fn event(&mut self, event: SortEvent) -> Result<(), RecordError> {
        match event {
            SortEvent::Transition(t) => {
                self.rec.set_duration_secs(TIMELINE, t.t);
                let text = format!("{} → {}: {}", t.from, t.to, t.why);
                self.log("log/state", &rerun::TextLog::new(text))
            }
            SortEvent::Gripper { t, closed } => {
                self.rec.set_duration_secs(TIMELINE, t);
                self.log(
                    "gripper/closed",
                    &rerun::Scalars::single(f64::from(u8::from(closed))),
                )
            }
            SortEvent::Moved { t, report } => {
                let model = self.workspace.model.clone();
                let start = self.tool_path.len();
                for s in &report.samples {
                    self.rec.set_duration_secs(TIMELINE, t + s.t);
                    let planned = JointVector::from(s.planned.q);
                    let q = s.measured.unwrap_or(planned);
                    self.arm(&q)?;
                    for j in 0..3 {
                        let name = format!("joints/q{}/planned", j + 1);
                        self.log(&name, &rerun::Scalars::single(degrees(planned[j])))?;
                        if let Some(m) = s.measured {
                            let name = format!("joints/q{}/measured", j + 1);
                            self.log(&name, &rerun::Scalars::single(degrees(m[j])))?;
                        }
                    }
                    if let Some(m) = s.measured {
                        let error = degrees((m - planned).abs().max());
                        self.log("tracking/error_deg", &rerun::Scalars::single(error))?;
                    }
                    self.tool_path.push(f32s(&model.forward(&q)));
                }
                if self.tool_path.len() > start {
                    let path = rerun::LineStrips3D::new([self.tool_path.clone()])
                        .with_colors([rerun::Color::from_rgb(31, 119, 180)])
                        .with_radii([rerun::Radius::new_ui_points(1.5)]);
                    self.log("world/tool_path", &path)?;
                    self.log("timings/move_s", &rerun::Scalars::single(report.elapsed_s))?;
                }
                Ok(())
            }
            SortEvent::Looked {
                t,
                frame,
                seen,
                perception_ms,
                truth,
            } => {
                self.rec.set_duration_secs(TIMELINE, t);
                let mut jpeg = Vec::new();
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85)
                    .encode_image(&frame)
                    .map_err(|e| RecordError::Log {
                        entity: "world/camera/image".into(),
                        source: e.into(),
                    })?;
                self.log(
                    "world/camera/image",
                    &rerun::EncodedImage::from_file_contents(jpeg),
                )?;
                let boxes = rerun::Boxes2D::from_centers_and_half_sizes(
                    seen.iter().map(|l| [l.pixel.x as f32, l.pixel.y as f32]),
                    seen.iter().map(|l| [l.radius_px as f32, l.radius_px as f32]),
                )
                .with_colors(seen.iter().map(|l| rgb_of(&l.color, 255)))
                .with_labels(seen.iter().map(|l| l.color.to_string()));
                self.log("world/camera/image/detections", &boxes)?;
                let r = self.workspace.ball_radius_mm as f32;
                let located = rerun::Points3D::new(seen.iter().map(|l| f32s(&l.robot)))
                    .with_radii(seen.iter().map(|_| r))
                    .with_colors(seen.iter().map(|l| rgb_of(&l.color, 255)))
                    .with_labels(seen.iter().map(|l| format!("{} (located)", l.color)));
                self.log("world/balls/located", &located)?;
                if !truth.is_empty() {
                    let truth_points = rerun::Points3D::new(truth.iter().map(|(_, p)| f32s(p)))
                        .with_radii(truth.iter().map(|_| r))
                        .with_colors(truth.iter().map(|(c, _)| rgb_of(c, 110)));
                    self.log("world/balls/true", &truth_points)?;
                }
                self.log("timings/perception_ms", &rerun::Scalars::single(perception_ms))
            }
        }
    }
}
