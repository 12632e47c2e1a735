//! The printed checkerboard: its grid and squares, in board millimetres.

use nalgebra::Vector2;

/// A printed checkerboard: `cols × rows` inner corners, squares of `square_mm`, a white margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Board {
    /// Inner corners along x.
    pub cols: usize,
    /// Inner corners along y.
    pub rows: usize,
    /// A square's side (mm).
    pub square_mm: f64,
}

impl Board {
    /// The workspace's printed board: 9 × 6 inner corners of 25 mm (the real "Arm Calibration
    /// Pattern" leaves out the squares near the arm's base).
    pub fn printed() -> Board {
        Board {
            cols: 9,
            rows: 6,
            square_mm: 25.0,
        }
    }

    /// Board coordinates (mm) of inner corner (i, j), i along x (cols).
    pub fn corner(&self, i: usize, j: usize) -> Vector2<f64> {
        Vector2::new(i as f64 * self.square_mm, j as f64 * self.square_mm)
    }

    /// Whether board point (x, y) mm is on a dark square; the square at cell (0, 0) (between
    /// corners (0,0) and (1,1)) is dark. Outside the squares is white paper.
    pub fn is_dark(&self, x: f64, y: f64) -> bool {
        let (cx, cy) = (
            (x / self.square_mm).floor() as i64,
            (y / self.square_mm).floor() as i64,
        );
        // Squares run one beyond the inner corners on every side.
        let inside = cx >= -1 && cy >= -1 && cx < self.cols as i64 && cy < self.rows as i64;
        inside && (cx + cy).rem_euclid(2) == 0
    }
}
