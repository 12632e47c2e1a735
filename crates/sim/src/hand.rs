//! A person's hand in the camera's view: what the arm's sorter must not take for a ball.

use nalgebra::Vector3;

use hephaestus_render::{Capsule, SimBall};
use hephaestus_vision::BallColor;

use crate::world::{World, ball_rgb};

/// A person's hand reaching into the camera's view from the side, perhaps holding a ball.
#[derive(Debug, Clone, PartialEq)]
pub struct Hand {
    /// The hand and forearm.
    pub arm: Capsule,
    /// The ball it holds, if any.
    pub ball: Option<SimBall>,
}

/// A hand's skin, as a webcam sees it under office light.
const SKIN_RGB: [u8; 3] = [196, 146, 118];

/// Where the hand that hides a point stands: this far along the line of sight from the point
/// towards the camera (mm).
const HAND_BEFORE_MM: f64 = 70.0;

impl World {
    /// A person's hand reaches into view in front of robot point `p`, between it and the camera
    /// (so `p` is hidden), from the side, holding a ball of `color` beside it if one is given.
    pub fn hand_in_front_of(&mut self, p: Vector3<f64>, color: Option<BallColor>) {
        let eye = self
            .renderer()
            .pose
            .inverse_transform_point(&nalgebra::Point3::origin())
            .coords;
        let hand = p + (eye - p).normalize() * HAND_BEFORE_MM;
        // From the side of the view the point is on, reaching in level with the table.
        let side = if hand.y >= 0.0 { 1.0 } else { -1.0 };
        let arm = Capsule {
            a: hand,
            b: hand + Vector3::new(0.0, side * 160.0, 20.0),
            radius: 24.0,
            rgb: SKIN_RGB,
        };
        let ball = color.map(|color| SimBall {
            rgb: ball_rgb(color.as_str()),
            color,
            center: hand + Vector3::new(0.0, -side * 36.0, 0.0),
            radius: 12.0,
        });
        self.hand = Some(Hand { arm, ball });
    }
}
