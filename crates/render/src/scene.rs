//! What the camera can see: the printed board on the table, balls, bins and the arm's links.

use hephaestus_camera::{Board, BoardToRobot};
use hephaestus_vision::BallColor;
use hephaestus_workspace::Bin;
use nalgebra::Vector3;

use crate::light::Lighting;
use crate::surface::{Prop, Surface};

/// A ball in the world (robot frame, mm).
#[derive(Debug, Clone, PartialEq)]
pub struct SimBall {
    /// Its colour.
    pub color: BallColor,
    /// Albedo under neutral light.
    pub rgb: [u8; 3],
    /// Centre (robot frame, mm).
    pub center: Vector3<f64>,
    /// Radius (mm).
    pub radius: f64,
}

/// A capsule (segment with a radius), the shape of the arm's links.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end (robot frame, mm).
    pub a: Vector3<f64>,
    /// The other end (robot frame, mm).
    pub b: Vector3<f64>,
    /// Radius (mm).
    pub radius: f64,
    /// Colour as rendered.
    pub rgb: [u8; 3],
}

/// Everything the camera can see.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The printed board.
    pub board: Board,
    /// Where it lies in the robot frame.
    pub board_to_robot: BoardToRobot,
    /// The balls.
    pub balls: Vec<SimBall>,
    /// The bins.
    pub bins: Vec<Bin>,
    /// The arm's links as capsules.
    pub links: Vec<Capsule>,
    /// Other round objects on the table (distractors), as spheres of a colour.
    pub clutter: Vec<SimBall>,
    /// What the table around the board is made of.
    pub table: Surface,
    /// Things on the table that are no balls and no spheres: mats, holes, LEDs, tools.
    pub props: Vec<Prop>,
    /// The light.
    pub lighting: Lighting,
}

/// The printed pattern in board coordinates, looked up without any transform per pixel.
pub(crate) struct PrintedBoard {
    square: f64,
    cols: i64,
    rows: i64,
    /// Per square from (−1, −1): printed or left out (near the base).
    printed: Vec<bool>,
}

impl PrintedBoard {
    pub(crate) fn new(scene: &Scene) -> Self {
        let b = &scene.board;
        let (cols, rows) = (b.cols as i64, b.rows as i64);
        let mut printed = Vec::new();
        for cy in -1..rows {
            for cx in -1..cols {
                let centre = scene.board_to_robot.apply(&Vector3::new(
                    (cx as f64 + 0.5) * b.square_mm,
                    (cy as f64 + 0.5) * b.square_mm,
                    0.0,
                ));
                // Squares whose centre is within 60 mm of the base are not printed.
                printed.push(centre.xy().norm() >= 60.0);
            }
        }
        PrintedBoard {
            square: b.square_mm,
            cols,
            rows,
            printed,
        }
    }

    /// Dark square, white paper, or off the paper (`None`).
    #[inline]
    pub(crate) fn dark(&self, xb: f64, yb: f64) -> Option<bool> {
        let s = self.square;
        let margin = 12.0;
        if xb < -s - margin
            || yb < -s - margin
            || xb > self.cols as f64 * s + margin
            || yb > self.rows as f64 * s + margin
        {
            return None;
        }
        let (cx, cy) = ((xb / s).floor() as i64, (yb / s).floor() as i64);
        if cx < -1 || cy < -1 || cx >= self.cols || cy >= self.rows {
            return Some(false);
        }
        let printed = self.printed[((cy + 1) * (self.cols + 1) + cx + 1) as usize];
        Some(printed && (cx + cy).rem_euclid(2) == 0)
    }
}
