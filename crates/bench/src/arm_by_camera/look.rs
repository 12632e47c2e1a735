//! Looking for the held ball at a pose.

use hephaestus_arm::Arm;
use hephaestus_camera::{ball_center, camera_in_board, pixel_to_board};
use hephaestus_kinematics::JointVector;
use hephaestus_link::ArmLink;
use hephaestus_sorter::Perception;
use hephaestus_vision::{BallColor, OutlineSeen, held_ball_circle};
use nalgebra::{Vector2, Vector3};

use super::plan::predicted_pixel;
use super::{LOOKS, PlannedPose, PoseLook, SEARCH_PX, SETTLE};
use crate::BenchError;
use crate::arm_fit::Sighting;

/// The held ball of `color` in `frame`: with `expected`, the ball of that colour nearest it
/// within [`SEARCH_PX`]; without, the only one in view, or of several (a bin's face, a ball the
/// forearm parts) the one far nearest `guess`, where the configuration says it is.
pub(super) fn find_held(
    perception: &Perception,
    frame: &image::RgbImage,
    color: &BallColor,
    height_mm: f64,
    expected: Option<Vector2<f64>>,
    guess: Option<Vector2<f64>>,
) -> Result<(Vector2<f64>, OutlineSeen), String> {
    // A ball's size at each pixel for a ball this high above the board: from the camera and
    // the board's pose alone (not where the board lies in the robot's frame, which is sought).
    let (camera, pose) = (&perception.camera, &perception.pose);
    let eye = camera_in_board(pose);
    let r = perception.geometry.ball_radius_mm;
    let size = move |[u, v]: [f64; 2]| {
        let on_board = pixel_to_board(camera, pose, &Vector2::new(u, v))?;
        let d = (ball_center(&on_board, &eye, height_mm) - eye).norm();
        (d > r).then(|| camera.fx * (r / d).asin())
    };
    let found = perception.detector.detect_expecting(frame, &size);
    // Each centre by the circle through the ball's own outline: the jaws and the forearm's end
    // hide a part of a held ball, which pulls its pixels' centroid.
    let balls: Vec<(Vector2<f64>, OutlineSeen)> = found
        .balls
        .iter()
        .filter(|b| &b.color == color)
        .map(|b| match held_ball_circle(frame, b.pixel, b.radius_px) {
            Some(held) => (Vector2::from(held.centre), held.seen),
            // The pixels' centroid: as if the whole outline were seen.
            None => (Vector2::from(b.pixel), OutlineSeen::ALL),
        })
        .collect();
    let Some(expected) = expected else {
        let mut by_guess: Vec<(f64, (Vector2<f64>, OutlineSeen))> = balls
            .iter()
            .map(|b| (guess.map_or(0.0, |g| (b.0 - g).norm()), *b))
            .collect();
        by_guess.sort_by(|a, b| a.0.total_cmp(&b.0));
        return match by_guess.as_slice() {
            [(_, one)] => Ok(*one),
            [] => Err(format!("no {color} ball in view")),
            [(near, one), (next, _), ..] if guess.is_some() && *near < 0.5 * next => Ok(*one),
            more => Err(format!("{} {color} balls in view: which is held?", more.len())),
        };
    };
    let near = balls
        .iter()
        .min_by(|a, b| (a.0 - expected).norm().total_cmp(&(b.0 - expected).norm()));
    match near {
        Some(&(px, seen)) if (px - expected).norm() <= SEARCH_PX => Ok((px, seen)),
        Some((px, _)) => Err(format!(
            "no {color} ball within {SEARCH_PX:.0} px of ({:.0}, {:.0}) (the nearest at ({:.0}, {:.0}))",
            expected.x, expected.y, px.x, px.y
        )),
        None => Err(format!("no {color} ball in view")),
    }
}

/// What the visits have seen so far.
pub(super) struct Watch<'a> {
    pub(super) perception: &'a Perception,
    /// The newest frame, taken after the call.
    pub(super) frames: &'a mut dyn FnMut() -> Result<image::RgbImage, BenchError>,
    pub(super) color: BallColor,
    pub(super) sightings: Vec<Sighting>,
    /// Which look each sighting is.
    pub(super) seen_at: Vec<usize>,
    pub(super) looks: Vec<PoseLook>,
    pub(super) misses: usize,
}

impl Watch<'_> {
    /// Visit `pose` and look for the held ball (where `estimate` says it is, if given).
    pub(super) fn visit<L: ArmLink>(
        &mut self,
        arm: &mut Arm<L>,
        pose: &PlannedPose,
        estimate: Option<&Perception>,
    ) -> Result<bool, BenchError> {
        let number = self.looks.len() + 1;
        let target = Vector3::from(pose.tool_mm);
        if let Err(e) = arm.move_cp(&target) {
            if !e.is_refusal() {
                return Err(e.into());
            }
            self.looks.push(PoseLook {
                pose: number,
                tool_mm: pose.tool_mm,
                pixel: None,
                residual_mm: None,
                left_out: Some(format!("the arm refused it: {e}")),
            });
            return Ok(false);
        }
        let clock = arm.clock().clone();
        clock.sleep_until(clock.now() + SETTLE);
        let q = measured_mean(arm)?;
        let tool = arm.model().forward(&q);
        let expected = estimate.and_then(|e| predicted_pixel(e, &tool));
        let guess = predicted_pixel(self.perception, &tool);
        // The ball's centre in a few frames, averaged: each frame's noise moves it a little.
        let mut found = Err(String::new());
        let mut centres = Vec::with_capacity(LOOKS);
        for _ in 0..LOOKS {
            let frame = (self.frames)()?;
            found = find_held(self.perception, &frame, &self.color, tool.z, expected, guess);
            centres.extend(found.as_ref().ok().copied());
        }
        // The part of the outline seen, the first frame's: the frames' differ by a bin at most
        // where the jaws meet the ball.
        if let Some(&(_, seen)) = centres.first()
            && centres.len() * 2 > LOOKS
        {
            found = Ok((
                centres.iter().map(|c| c.0).sum::<Vector2<f64>>() / centres.len() as f64,
                seen,
            ));
        }
        let (pixel, left_out) = match &found {
            Ok((px, seen)) => {
                self.seen_at.push(self.looks.len());
                self.sightings.push(Sighting {
                    q,
                    pixel: *px,
                    seen: *seen,
                });
                self.misses = 0;
                (Some([px.x, px.y]), None)
            }
            Err(why) => {
                self.misses += 1;
                (None, Some(why.clone()))
            }
        };
        self.looks.push(PoseLook {
            pose: number,
            tool_mm: tool.into(),
            pixel,
            residual_mm: None,
            left_out,
        });
        Ok(found.is_ok())
    }

    /// Back at `seen`, where the ball was last seen: whether it is still there (the looks
    /// since may only have missed it). Not a sighting of its own.
    pub(super) fn still_held<L: ArmLink>(
        &mut self,
        arm: &mut Arm<L>,
        seen: &PoseLook,
    ) -> Result<bool, BenchError> {
        arm.move_cp(&Vector3::from(seen.tool_mm))?;
        let clock = arm.clock().clone();
        clock.sleep_until(clock.now() + SETTLE);
        let frame = (self.frames)()?;
        let at = seen.pixel.map(Vector2::from);
        let held = find_held(self.perception, &frame, &self.color, seen.tool_mm[2], at, None).is_ok();
        self.misses = 0;
        Ok(held)
    }
}

/// The joints read five times, averaged: the servos' readings jitter by a tick.
fn measured_mean<L: ArmLink>(arm: &mut Arm<L>) -> Result<JointVector, BenchError> {
    let mut sum = JointVector::zeros();
    for _ in 0..5 {
        sum += arm.measured_jp()?;
    }
    Ok(sum / 5.0)
}
