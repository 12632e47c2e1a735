//! Whether a grid of corners found in a photo fits one board: on a board, each corner's row and
//! column neighbours lie on a smooth lattice, so the second difference of three neighbours along a
//! row or a column is small beside their spacing, however the lens bends it. A row of corners
//! that is not the board's (the edge of the plate an arm stands on, a strip of tape beside the
//! squares) or a row matched one square off breaks that. Such a border row or column is left
//! out, an inner row matched one square off is given its right indices, and what was done is
//! said.

use std::collections::HashMap;

use nalgebra::Vector2;

use crate::corners::{BoardCorner, BoardDetection};

/// A second difference this large beside its neighbours' spacing does not fit one lattice: a
/// wide lens bends the rows at the frame's edge by up to a fifth of a square over three corners;
/// a corner that is not the board's lies a third of a square off or more.
pub const OFF_LATTICE: f64 = 0.25;

/// The fewest corners a repaired grid keeps (a view with fewer tells a calibration little).
const MIN_CORNERS: usize = 12;

/// How a grid was repaired, in words ("the last column left out: …").
pub type Repair = Vec<String>;

/// `d` made to fit one lattice: border rows and columns that do not fit left out, inner rows and
/// columns matched one square off moved back; with what was done (empty when nothing was).
/// `None` when what is left is too small to use.
pub fn repaired(d: &BoardDetection) -> Option<(BoardDetection, Repair)> {
    let mut grid = Grid::of(d);
    let mut said = Repair::new();
    // One line at a time, until every line fits: of the lines that do not, the one whose mending
    // leaves the fewest that do not (a line beside a bad one fits no stencil either when the
    // grid ends there), the worst of those first.
    for _ in 0..d.cols + d.rows {
        let mut options: Vec<(usize, f64, Grid, String)> = grid
            .misfits()
            .into_iter()
            .map(|(axis, line, off)| {
                let (mended, what) = grid.mended(axis, line, off);
                (mended.misfits().len(), off, mended, what)
            })
            .collect();
        options.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
        let Some((_, _, mended, what)) = options.into_iter().next() else {
            break;
        };
        grid = mended;
        said.push(what);
    }
    // Then single corners: one from the plate's edge or a square's outer corner lies off every
    // row and column through it.
    while let Some((key, off)) = grid.worst_corner() {
        grid.corners.remove(&key);
        said.push(format!(
            "corner ({}, {}) left out: {off:.2} of a square off its row and column",
            key.0, key.1
        ));
    }
    (grid.corners.len() >= MIN_CORNERS).then(|| (grid.detection(d), said))
}

/// Corners by their grid index.
struct Grid {
    corners: HashMap<(i64, i64), Vector2<f64>>,
}

impl Grid {
    fn of(d: &BoardDetection) -> Grid {
        let corners = d
            .corners
            .iter()
            .map(|c| ((c.index.0 as i64, c.index.1 as i64), c.pixel))
            .collect();
        Grid { corners }
    }

    fn at(&self, axis: usize, along: i64, line: i64) -> Option<Vector2<f64>> {
        let key = if axis == 0 { (line, along) } else { (along, line) };
        self.corners.get(&key).copied()
    }

    /// The least and greatest index of `axis` (0: columns, 1: rows).
    fn extent(&self, axis: usize) -> (i64, i64) {
        let index = |k: &(i64, i64)| if axis == 0 { k.0 } else { k.1 };
        let lo = self.corners.keys().map(index).min().unwrap_or(0);
        let hi = self.corners.keys().map(index).max().unwrap_or(0);
        (lo, hi)
    }

    /// The median second difference across line `line` of `axis` (each of its corners with the
    /// corners of the two lines on one side, or one on each side), as a share of their spacing,
    /// over the stencils that include it; `None` when too few stencils do.
    fn misfit(&self, axis: usize, line: i64) -> Option<f64> {
        let (lo, hi) = self.extent(1 - axis);
        let mut best: Option<f64> = None;
        // Each stencil of three consecutive lines that holds `line`: the line's fit is that of
        // the best-fitting stencil it takes part in (a line that fits one of them is the board's).
        for centre in [line - 1, line, line + 1] {
            let mut shares: Vec<f64> = (lo..=hi)
                .filter_map(|along| {
                    let a = self.at(axis, along, centre - 1)?;
                    let b = self.at(axis, along, centre)?;
                    let c = self.at(axis, along, centre + 1)?;
                    let spacing = 0.5 * ((b - a).norm() + (c - b).norm());
                    (spacing > 0.0).then(|| (a - 2.0 * b + c).norm() / spacing)
                })
                .collect();
            if shares.len() < 2 {
                continue;
            }
            shares.sort_by(f64::total_cmp);
            let median = shares[shares.len() / 2];
            best = Some(best.map_or(median, |b: f64| b.min(median)));
        }
        best
    }

    /// Every line (axis, index, misfit) that does not fit.
    fn misfits(&self) -> Vec<(usize, i64, f64)> {
        let mut out = Vec::new();
        for axis in 0..2 {
            let (lo, hi) = self.extent(axis);
            for line in lo..=hi {
                if let Some(off) = self.misfit(axis, line).filter(|&off| off > OFF_LATTICE) {
                    out.push((axis, line, off));
                }
            }
        }
        out
    }

    /// The grid with line `line` of `axis` (which lies `off` the lattice) mended: an inner line
    /// moved back a square if that makes it fit, else left out; and what was done, in words.
    fn mended(&self, axis: usize, line: i64, off: f64) -> (Grid, String) {
        let name = if axis == 0 { "column" } else { "row" };
        let (lo, hi) = self.extent(axis);
        let mut out = Grid {
            corners: self.corners.clone(),
        };
        if let Some(shift) = (line != lo && line != hi)
            .then(|| self.fitting_shift(axis, line))
            .flatten()
        {
            out.shift(axis, line, shift);
            let what = format!(
                "{name} {line} matched {} square off ({off:.2} of a square off the lattice): moved back",
                shift.abs()
            );
            return (out, what);
        }
        out.remove(axis, line);
        (
            out,
            format!("{name} {line} left out: its corners lie {off:.2} of a square off the others' lattice"),
        )
    }

    /// The second differences, as shares of their spacing, of every three neighbours in a row or
    /// a column that corner `key` is one of.
    fn stencils(&self, key: (i64, i64)) -> Vec<f64> {
        let (i, j) = key;
        let mut out = Vec::new();
        for (di, dj) in [(1, 0), (0, 1)] {
            for centre in -1..=1i64 {
                let at = |k: i64| self.corners.get(&(i + (centre + k) * di, j + (centre + k) * dj));
                if let (Some(a), Some(b), Some(c)) = (at(-1), at(0), at(1)) {
                    let spacing = 0.5 * ((b - a).norm() + (c - b).norm());
                    if spacing > 0.0 {
                        out.push((a - 2.0 * b + c).norm() / spacing);
                    }
                }
            }
        }
        out
    }

    /// The corner that fits worst, when one lies off every row and column through it.
    fn worst_corner(&self) -> Option<((i64, i64), f64)> {
        let mut keys: Vec<&(i64, i64)> = self.corners.keys().collect();
        // In index order, so that ties go the same way every time.
        keys.sort();
        keys.into_iter()
            .filter_map(|&k| {
                let fit = self.stencils(k).into_iter().fold(f64::INFINITY, f64::min);
                (fit.is_finite() && fit > OFF_LATTICE).then_some((k, fit))
            })
            .fold(None, |worst: Option<((i64, i64), f64)>, c| match worst {
                Some(w) if w.1 >= c.1 => Some(w),
                _ => Some(c),
            })
    }

    /// The shift along the line (±1) that makes inner line `line` of `axis` fit, if one does.
    fn fitting_shift(&self, axis: usize, line: i64) -> Option<i64> {
        [-1, 1].into_iter().find(|&shift| {
            let mut moved = Grid {
                corners: self.corners.clone(),
            };
            moved.shift(axis, line, shift);
            moved.misfit(axis, line).is_some_and(|off| off <= OFF_LATTICE)
        })
    }

    /// Line `line` of `axis`, its corners' indices along it moved by `shift`.
    fn shift(&mut self, axis: usize, line: i64, shift: i64) {
        let keys: Vec<(i64, i64)> = self
            .corners
            .keys()
            .filter(|k| (if axis == 0 { k.0 } else { k.1 }) == line)
            .copied()
            .collect();
        let moved: Vec<((i64, i64), Vector2<f64>)> = keys
            .iter()
            .filter_map(|k| self.corners.remove(k).map(|p| (*k, p)))
            .collect();
        for ((i, j), p) in moved {
            let key = if axis == 0 { (i, j + shift) } else { (i + shift, j) };
            self.corners.insert(key, p);
        }
    }

    fn remove(&mut self, axis: usize, line: i64) {
        self.corners
            .retain(|k, _| (if axis == 0 { k.0 } else { k.1 }) != line);
    }

    /// The grid as a detection, its indices from (0, 0), row by row.
    fn detection(&self, d: &BoardDetection) -> BoardDetection {
        let (c0, c1) = self.extent(0);
        let (r0, r1) = self.extent(1);
        let mut corners: Vec<BoardCorner> = self
            .corners
            .iter()
            .map(|(&(i, j), &pixel)| BoardCorner {
                index: ((i - c0) as usize, (j - r0) as usize),
                pixel,
            })
            .collect();
        corners.sort_by_key(|c| (c.index.1, c.index.0));
        BoardDetection {
            cols: (c1 - c0 + 1) as usize,
            rows: (r1 - r0 + 1) as usize,
            corners,
            ambiguous_origin: d.ambiguous_origin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `cols` × `rows` grid through a barrel lens (three neighbours bent by up to 0.15 of a
    /// square at its corners), 40 px squares, indices from (0, 0).
    fn lens(i: f64, j: f64) -> Vector2<f64> {
        let p = Vector2::new(i - 4.0, j - 2.5) * 40.0;
        Vector2::new(400.0, 300.0) + p * (1.0 - 4e-6 * p.norm_squared())
    }

    fn grid(cols: usize, rows: usize) -> BoardDetection {
        let corners = (0..rows)
            .flat_map(|j| (0..cols).map(move |i| (i, j)))
            .map(|(i, j)| BoardCorner {
                index: (i, j),
                pixel: lens(i as f64, j as f64),
            })
            .collect();
        BoardDetection {
            cols,
            rows,
            corners,
            ambiguous_origin: false,
        }
    }

    /// `d` mended, which must take exactly one mending, said starting with `said`.
    fn mended_once(d: &BoardDetection, said: &str) -> BoardDetection {
        let (out, what) = repaired(d).unwrap();
        assert!(what.len() == 1 && what[0].starts_with(said), "{what:?}");
        out
    }

    fn pixel_of(d: &BoardDetection, index: (usize, usize)) -> Option<Vector2<f64>> {
        d.corners.iter().find(|c| c.index == index).map(|c| c.pixel)
    }

    #[test]
    fn a_board_through_a_wide_lens_fits_as_it_is() {
        let d = grid(9, 6);
        let (out, said) = repaired(&d).unwrap();
        assert!(said.is_empty(), "{said:?}");
        assert_eq!(out, d);
    }

    #[test]
    fn a_corner_of_the_plate_s_edge_is_left_out() {
        // The board's outer corner, half a square beyond its first inner corner on the
        // diagonal, taken for corner (0, 0) of a grid whose real corners start at (1, 1).
        let mut d = grid(9, 6);
        for c in &mut d.corners {
            c.index = (c.index.0 + 1, c.index.1 + 1);
        }
        d.corners.push(BoardCorner {
            index: (0, 1),
            pixel: lens(-0.5, -0.5),
        });
        let out = mended_once(&d, "corner (0, 1) left out");
        assert_eq!((out.cols, out.rows, out.corners.len()), (9, 6, 54));
        assert_eq!(pixel_of(&out, (0, 0)), Some(lens(0.0, 0.0)));
    }

    #[test]
    fn a_row_beyond_the_board_is_left_out() {
        // A strip of tape's edge half a square below the last row, found as a seventh row.
        let mut d = grid(9, 6);
        d.rows = 7;
        d.corners.extend((0..9).map(|i| BoardCorner {
            index: (i, 6),
            pixel: lens(i as f64, 5.5),
        }));
        assert_eq!(mended_once(&d, "row 6 left out"), grid(9, 6));
    }

    #[test]
    fn an_inner_row_matched_a_square_off_is_moved_back() {
        // Row 3's corners numbered one column too high (its first corner taken for column 1).
        let mut d = grid(9, 6);
        d.cols = 10;
        for c in d.corners.iter_mut().filter(|c| c.index.1 == 3) {
            c.index.0 += 1;
        }
        assert_eq!(mended_once(&d, "row 3 matched 1 square off"), grid(9, 6));
    }

    #[test]
    fn a_grid_with_too_few_corners_on_one_lattice_is_no_board() {
        let mut d = grid(4, 3);
        d.corners.truncate(10);
        assert!(repaired(&d).is_none());
    }
}
