//! Frames → balls in the robot frame: detector → pixel → board plane → height correction →
//! robot frame, with each ball's colour.

use hephaestus_camera::{BoardPose, Camera, WorkspaceGeometry, camera_in_board};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_vision::BallColor;
use hephaestus_vision::{Detector, RejectReason};
use image::RgbImage;
use nalgebra::{Vector2, Vector3};

/// A ball seen and located.
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    /// Its colour.
    pub color: BallColor,
    /// Its centre in the image (px).
    pub pixel: Vector2<f64>,
    /// Its radius in the image (px).
    pub radius_px: f64,
    /// Centre of the ball, robot frame (mm).
    pub robot: Vector3<f64>,
    /// Its colour was told from the frame's other balls (under a warm cast): it is sorted
    /// first, while they are still in view to tell it.
    pub color_from_frame: bool,
}

/// Something ball-shaped whose colour the detector would not state (over-exposed, or its
/// pixels split between two classes): not sorted, but said, so the user can fix the light.
#[derive(Debug, Clone, PartialEq)]
pub struct Unsure {
    /// Its centre in the image (px).
    pub pixel: Vector2<f64>,
    /// Why its colour is unknown, as the detector says it.
    pub why: String,
}

/// The calibrated eye: detector, camera model and board pose (estimated, never the truth).
pub struct Perception {
    /// Finds the balls in pixels.
    pub detector: Detector,
    /// The calibrated camera.
    pub camera: Camera,
    /// The board's pose seen from the camera.
    pub pose: BoardPose,
    /// Square size, ball radius, board → robot.
    pub geometry: WorkspaceGeometry,
}

impl Perception {
    /// The balls in `frame`, in the robot frame, height-corrected.
    pub fn locate(&self, frame: &RgbImage) -> Vec<Located> {
        self.look(frame).0
    }

    /// The balls in `frame` (see [`Perception::locate`]), and the ball-shaped regions whose
    /// colour is unknown.
    pub fn look(&self, frame: &RgbImage) -> (Vec<Located>, Vec<Unsure>) {
        let radius = self.geometry.ball_radius_mm;
        // A ball's size at each pixel follows from the calibration: anything far from it (an
        // LED's glow, a hole, a bin's face) is no ball, however few balls are in view.
        let found = self
            .detector
            .detect_expecting(frame, &self.geometry.ball_size(&self.camera, &self.pose));
        let unsure = found
            .rejected
            .iter()
            .filter(|r| {
                matches!(
                    r.why,
                    RejectReason::Clipped { .. } | RejectReason::AmbiguousColor { .. }
                )
            })
            .map(|r| Unsure {
                pixel: Vector2::new(r.pixel[0], r.pixel[1]),
                why: r.why.to_string(),
            })
            .collect();
        // A ball whose colour was told from the frame's other balls goes first: its reading
        // needs them in view, and they leave the table one by one.
        let mut balls: Vec<&hephaestus_vision::Ball> = found.balls.iter().collect();
        balls.sort_by_key(|b| !b.color_from_frame);
        let located = balls
            .into_iter()
            .filter_map(|b| {
                let px = Vector2::new(b.pixel[0], b.pixel[1]);
                let (_, robot) = self.geometry.locate(&self.camera, &self.pose, &px, radius)?;
                Some(Located {
                    color: b.color.clone(),
                    pixel: px,
                    radius_px: b.radius_px,
                    robot,
                    color_from_frame: b.color_from_frame,
                })
            })
            .collect();
        (located, unsure)
    }
}

/// Added to each link's radius when judging what the arm hides (mm): the servos' bodies, the
/// cables and the gripper's jaws stand out of the links' cylinders.
pub const SIGHT_MARGIN_MM: f64 = 15.0;

impl Perception {
    /// Whether the arm of `model` at `q` stands between the camera and any ball centred at
    /// `balls` (robot frame, mm): a line of sight from the camera to a point of the ball passes
    /// within [`SIGHT_MARGIN_MM`] of a link (the forearm taken to the tool point).
    pub fn hides(&self, model: &ArmModel, q: &JointVector, balls: &[Vector3<f64>]) -> bool {
        let eye = self.geometry.board_to_robot.apply(&camera_in_board(&self.pose));
        let mut links = model.link_shapes(q).to_vec();
        if let Some(forearm) = links.last_mut() {
            forearm.b = model.forward(q);
        }
        balls.iter().any(|ball| {
            links.iter().any(|l| {
                let reach = l.radius + SIGHT_MARGIN_MM + self.geometry.ball_radius_mm;
                segment_distance(&eye, ball, &l.a, &l.b) < reach
            })
        })
    }
}

/// How far apart in the image [`Perception::sortable_places`] are taken (px).
const PLACE_STEP_PX: u32 = 20;

impl Perception {
    /// Where on the table a ball could lie that the detector would take (inside its region of
    /// interest) and the arm of `model` reach: the table seen every [`PLACE_STEP_PX`] pixels,
    /// at a ball's height (robot frame, mm). The arm hiding none of them hides no ball it could
    /// sort.
    pub fn sortable_places(&self, model: &ArmModel) -> Vec<Vector3<f64>> {
        let [w, h] = self.camera.image_size;
        let filter = &self.detector.config().filter;
        let radius = self.geometry.ball_radius_mm;
        (0..h)
            .step_by(PLACE_STEP_PX as usize)
            .flat_map(|v| {
                (0..w)
                    .step_by(PLACE_STEP_PX as usize)
                    .map(move |u| (f64::from(u), f64::from(v)))
            })
            .filter(|&px| filter.in_roi(px))
            .filter_map(|(u, v)| {
                let (_, p) = self
                    .geometry
                    .locate(&self.camera, &self.pose, &Vector2::new(u, v), radius)?;
                let seed = JointVector::zeros();
                model
                    .solve_ik(&p, &seed, &hephaestus_kinematics::IkSolver::Analytic)
                    .ok()?;
                Some(p)
            })
            .collect()
    }
}

impl Perception {
    /// Whether the arm of `model` at `q` hides a ball held in its gripper (centred at the tool
    /// point) from the camera: the line of sight to the ball's near side passes through a link
    /// (the forearm up to the wrist). Where the jaws and the forearm's end meet the ball they
    /// hide a part of its outline whatever the view; the detector locates such a ball by the
    /// circle through the rest.
    pub fn hides_held(&self, model: &ArmModel, q: &JointVector) -> bool {
        let eye = self.geometry.board_to_robot.apply(&camera_in_board(&self.pose));
        let centre = model.forward(q);
        let near = centre + (eye - centre).normalize() * self.geometry.ball_radius_mm;
        model
            .link_shapes(q)
            .iter()
            .any(|l| segment_distance(&eye, &near, &l.a, &l.b) < l.radius + SIGHT_MARGIN_MM / 5.0)
    }
}

/// The least distance between the segments p0–p1 and q0–q1 (the closest points' parameters
/// clamped to the segments; degenerate segments handled as points). Written out because no
/// geometry crate this workspace uses offers it, and a collision library is far too much for
/// one function.
fn segment_distance(p0: &Vector3<f64>, p1: &Vector3<f64>, q0: &Vector3<f64>, q1: &Vector3<f64>) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    const EPS: f64 = 1e-12;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel segments: any s will do; take the start.
            let s = if denom > EPS {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distances_by_hand() {
        let v = |x, y, z| Vector3::new(x, y, z);
        // Crossing at right angles, 5 apart.
        assert!(
            (segment_distance(
                &v(-1.0, 0.0, 0.0),
                &v(1.0, 0.0, 0.0),
                &v(0.0, -1.0, 5.0),
                &v(0.0, 1.0, 5.0)
            ) - 5.0)
                .abs()
                < 1e-12
        );
        // Collinear, a gap of 2 between the ends.
        assert!(
            (segment_distance(
                &v(0.0, 0.0, 0.0),
                &v(1.0, 0.0, 0.0),
                &v(3.0, 0.0, 0.0),
                &v(4.0, 0.0, 0.0)
            ) - 2.0)
                .abs()
                < 1e-12
        );
        // Parallel, side by side 3 apart and overlapping.
        assert!(
            (segment_distance(
                &v(0.0, 0.0, 0.0),
                &v(4.0, 0.0, 0.0),
                &v(1.0, 3.0, 0.0),
                &v(2.0, 3.0, 0.0)
            ) - 3.0)
                .abs()
                < 1e-12
        );
        // A point against a segment: the end is nearest.
        assert!(
            (segment_distance(
                &v(5.0, 4.0, 0.0),
                &v(5.0, 4.0, 0.0),
                &v(0.0, 0.0, 0.0),
                &v(2.0, 0.0, 0.0)
            ) - 5.0)
                .abs()
                < 1e-12
        );
        // Skew: the closest points inside both, (0,0,0)–(0,0,1)·… by symmetry 1 apart.
        assert!(
            (segment_distance(
                &v(-1.0, -1.0, 0.0),
                &v(1.0, 1.0, 0.0),
                &v(-1.0, 1.0, 1.0),
                &v(1.0, -1.0, 1.0)
            ) - 1.0)
                .abs()
                < 1e-12
        );
    }
}
