//! A binary mask over a region's bounding box: built from its runs and back, smoothed by the
//! majority of each pixel's neighbours, its outline and perimeter traced.

use crate::regions::{Component, Run};

/// A binary mask over a component's bounding box with a one-pixel empty border.
#[derive(Debug, Clone)]
pub struct Mask {
    /// Its width, border included.
    pub width: usize,
    /// Its height, border included.
    pub height: usize,
    /// Image coordinates of mask pixel (1, 1).
    pub origin: (u32, u32),
    /// Row-major, `width × height`.
    pub data: Vec<bool>,
}

impl Mask {
    /// A mask of this one's size and place holding `data` (not a copy of this one's).
    pub fn with(&self, data: Vec<bool>) -> Mask {
        Mask {
            width: self.width,
            height: self.height,
            origin: self.origin,
            data,
        }
    }

    /// The mask of component `c`'s pixels.
    pub fn of(c: &Component) -> Mask {
        let [x0, y0, w, h] = c.bbox;
        let (width, height) = (w as usize + 2, h as usize + 2);
        let mut data = vec![false; width * height];
        for r in &c.runs {
            let row = (r.y - y0) as usize + 1;
            for x in r.x0..r.x1 {
                data[row * width + (x - x0) as usize + 1] = true;
            }
        }
        Mask {
            width,
            height,
            origin: (x0, y0),
            data,
        }
    }

    /// Set the pixels of `runs` (image coordinates, inside the mask's box).
    pub fn fill(&mut self, runs: &[Run]) {
        let (x0, y0) = self.origin;
        for r in runs {
            let row = (r.y - y0) as usize + 1;
            let start = row * self.width + (r.x0 - x0) as usize + 1;
            self.data[start..start + (r.x1 - r.x0) as usize].fill(true);
        }
    }

    /// Its set pixels as runs of `class`, in image coordinates, row by row.
    pub fn runs(&self, class: u8) -> Vec<Run> {
        let (ox, oy) = (self.origin.0 as usize, self.origin.1 as usize);
        let mut runs = Vec::new();
        for (y, row) in self.data.chunks_exact(self.width).enumerate() {
            let mut x = 0;
            while x < row.len() {
                if !row[x] {
                    x += 1;
                    continue;
                }
                let start = x;
                while x < row.len() && row[x] {
                    x += 1;
                }
                // Mask pixel (1, 1) is the image's origin: the border is never set.
                runs.push(Run {
                    y: (y + oy - 1) as u32,
                    x0: (start + ox - 1) as u32,
                    x1: (x + ox - 1) as u32,
                    class,
                });
            }
        }
        runs
    }

    /// Whether set pixel (`x`, `y`) has a 4-neighbour unset (outside the mask counts as unset).
    #[inline]
    pub fn on_outline(&self, x: usize, y: usize) -> bool {
        let w = self.width;
        if x > 0 && y > 0 && x + 1 < w && y + 1 < self.height {
            let k = y * w + x;
            !(self.data[k - 1] && self.data[k + 1] && self.data[k - w] && self.data[k + w])
        } else {
            true
        }
    }

    /// Its outline: the set pixels with a 4-neighbour unset, in image coordinates.
    pub fn outline(&self) -> Vec<(f64, f64)> {
        let (ox, oy) = (self.origin.0 as f64 - 1.0, self.origin.1 as f64 - 1.0);
        let mut points = Vec::new();
        for (y, row) in self.data.chunks_exact(self.width).enumerate() {
            for (x, _) in row.iter().enumerate().filter(|(_, set)| **set) {
                if self.on_outline(x, y) {
                    points.push((x as f64 + ox, y as f64 + oy));
                }
            }
        }
        points
    }

    /// The mask after one 3×3 majority vote (a pixel is set when 5 of its 9 are): each row's
    /// column sums of three first, then three of those per pixel.
    pub fn smoothed(&self) -> Mask {
        let (w, h) = (self.width, self.height);
        let mut data = self.data.clone();
        let mut column = vec![0u8; w];
        for y in 1..h - 1 {
            let rows = [y - 1, y, y + 1].map(|r| &self.data[r * w..(r + 1) * w]);
            for (x, sum) in column.iter_mut().enumerate() {
                *sum = rows[0][x] as u8 + rows[1][x] as u8 + rows[2][x] as u8;
            }
            for (x, out) in data[y * w + 1..(y + 1) * w - 1].iter_mut().enumerate() {
                *out = column[x] + column[x + 1] + column[x + 2] >= 5;
            }
        }
        self.with(data)
    }

    /// Perimeter of the region's outline traced by marching squares through the pixel centres
    /// (the iso-line at ½ between foreground and background): each 2×2 cell adds √2/2 per cut
    /// corner and 1 per straight crossing. Unlike a count of boundary steps, which overestimates
    /// a disc's perimeter by up to 4/π, this stays within a few per cent of 2πr, and it needs no
    /// tracing state that could lose its way on one-pixel spurs.
    pub fn perimeter(&self) -> f64 {
        // Counted in integers with byte arithmetic the compiler vectorises, then weighed once (a
        // running floating-point sum, or a table per cell, costs a dependent step per cell of
        // the box). Of a cell's corners a, b (top) and c, d (bottom): an odd number set cuts one
        // corner; two set diagonally (a ≠ b, c ≠ d, a ≠ c) cut two; the sides whose ends differ
        // number 2 for a cut corner or a straight crossing and 4 for a diagonal pair.
        let w = self.width;
        let (mut odd, mut diagonal, mut sides) = (0u64, 0u64, 0u64);
        for y in 0..self.height - 1 {
            let (top, bottom) = (
                &self.data[y * w..(y + 1) * w],
                &self.data[(y + 1) * w..(y + 2) * w],
            );
            // Per row in 32 bits (lanes the compiler can widen), into the totals after.
            let (mut row_odd, mut row_diagonal, mut row_sides) = (0u32, 0u32, 0u32);
            let cells = top.iter().zip(bottom).zip(top[1..].iter().zip(&bottom[1..]));
            for ((&tl, &bl), (&tr, &br)) in cells {
                let (a, b, c, d) = (tl as u8, tr as u8, bl as u8, br as u8);
                row_odd += (a ^ b ^ c ^ d) as u32;
                row_diagonal += ((a ^ b) & (c ^ d) & (a ^ c)) as u32;
                row_sides += ((a ^ b) + (c ^ d) + (a ^ c) + (b ^ d)) as u32;
            }
            odd += u64::from(row_odd);
            diagonal += u64::from(row_diagonal);
            sides += u64::from(row_sides);
        }
        let straight = (sides - 2 * odd - 4 * diagonal) / 2;
        let corners = odd + 2 * diagonal;
        corners as f64 * std::f64::consts::FRAC_1_SQRT_2 + straight as f64
    }
}
