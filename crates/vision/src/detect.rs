//! The ball detector: white balance → one classifying pass emitting runs → regions of ball
//! material → cheap tests on their runs → region properties → filters (ROI, size, shape) →
//! carving touching balls → each ball's colour by its pixels' vote.

use std::f64::consts::{PI, SQRT_2};
use std::sync::{Mutex, MutexGuard};

use crate::VisionError;
use crate::color::ClassTable;
use crate::config::{BallFilter, VisionConfig};
use crate::denoise::{NOISY_SIGMA, mean3_into, noise_sigma};
use crate::detections::{Ball, Detections, RejectReason, Rejected};
use crate::findings::Findings;
use crate::join::Piece;
use crate::order::{decide_by_order, recolor_by_order};
use crate::region_color::{Frame, vote};
use crate::regions::{Component, Mask, Moments, Run, components, holes};
use crate::shape::{
    BallSize, could_be_touching_balls, could_hold_a_ball, edge_cut_ball, located_by_outline, region_ball,
    reject_wrong_size, rows_across, score, shape_failure,
};
use crate::white_balance::WhiteBalanceGains;

/// Which pass judges a region: a connected region as found (its classes may be mixed), one
/// class's part of it, or a piece lifted off the table (see `Detector::lift_from_table`) or of
/// a table already searched whole: neither is lifted again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pass {
    Whole,
    Class,
    Lifted,
    /// A region grown into its class's dark side (see `Detector::grow`): not grown or lifted
    /// again.
    Grown,
    /// Two pieces of one ball parted by something thin across it, closed into one (see
    /// `Detector::join`): neither grown nor lifted.
    Joined,
}

/// A region this many times a largest ball's area is rejected from its box alone, never carved
/// (carving a table-sized region costs a distance transform of its box, a third of a frame's
/// pass at 1080p): three of the largest balls touching, a dozen balls of the usual size (the
/// radius range's top is about twice a ball's), more than a sort ever has side by side.
const CHEAP_TOO_LARGE: f64 = 3.0;

/// The rows a region must have, as a share of the smallest ball's radius (see
/// `Detector::cheap_rejection`): at least this many spanning this far.
const ROWS_ACROSS: f64 = 1.6;

/// Whether a region rejected for `why` is searched for balls lifted off it by saturation: a
/// ball joined to a table of its hue makes a region too large or of no ball's shape (a strip
/// of table beside it). A lifted piece is not lifted again.
fn lifts(pass: Pass, why: &RejectReason) -> bool {
    !matches!(pass, Pass::Lifted | Pass::Grown | Pass::Joined)
        && matches!(
            why,
            RejectReason::TooLarge { .. }
                | RejectReason::Elongated { .. }
                | RejectReason::NotCircular { .. }
                | RejectReason::Sparse { .. }
        )
}

/// Whether a region of `pass` rejected for `why` is grown into its class's dark side (see
/// `Detector::grow`): one too small, too thin or of no ball's shape, neither a grown region nor a
/// piece lifted off a table (the table around it is of its hue). One too large for a ball grown
/// larger is no ball either.
fn grows(pass: Pass, why: &RejectReason) -> bool {
    matches!(pass, Pass::Whole | Pass::Class) && !matches!(why, RejectReason::TooLarge { .. })
}

/// A configured detector; build once, run on every frame.
///
/// ```
/// use hephaestus_vision::{Detector, VisionConfig};
/// let detector = Detector::new(VisionConfig::default()).unwrap();
/// // A light gray frame (a lit board) with one orange disc of radius 15 px at (40, 30).
/// let (w, h) = (80u32, 60u32);
/// let mut rgb = vec![200u8; (w * h * 3) as usize];
/// for y in 0..h { for x in 0..w {
///     if (x as f64 - 40.0).hypot(y as f64 - 30.0) <= 15.0 {
///         let i = ((y * w + x) * 3) as usize;
///         rgb[i..i + 3].copy_from_slice(&[200, 110, 40]);
///     }
/// }}
/// let found = detector.detect_rgb(&rgb, w, h).unwrap();
/// assert_eq!(found.balls.len(), 1);
/// assert_eq!(found.balls[0].color, "orange");
/// assert!((found.balls[0].pixel[0] - 40.0).abs() < 0.5);
/// ```
#[derive(Debug)]
pub struct Detector {
    config: VisionConfig,
    pub(crate) table: ClassTable,
    /// The last smoothed frame's buffer, used again for the next ([`mean3_into`]); a detection
    /// that finds it taken (another thread's) smooths into a buffer of its own.
    smoothed: Mutex<Vec<u8>>,
}

impl Clone for Detector {
    fn clone(&self) -> Self {
        Detector {
            config: self.config.clone(),
            table: self.table.clone(),
            smoothed: Mutex::default(),
        }
    }
}

/// A frame as the detector classifies it: as given, or smoothed into the detector's buffer or a
/// buffer of its own.
enum Prepared<'a> {
    Given(&'a [u8]),
    Kept(MutexGuard<'a, Vec<u8>>),
    Own(Vec<u8>),
}

impl std::ops::Deref for Prepared<'_> {
    type Target = [u8];

    fn deref(&self) -> &[u8] {
        match self {
            Prepared::Given(rgb) => rgb,
            Prepared::Kept(buffer) => buffer,
            Prepared::Own(buffer) => buffer,
        }
    }
}

impl Detector {
    /// A detector of `config`; errors name the bad key.
    pub fn new(config: VisionConfig) -> Result<Detector, VisionError> {
        let table = ClassTable::new(&config.classes)?;
        config.filter.check()?;
        Ok(Detector {
            config,
            table,
            smoothed: Mutex::default(),
        })
    }

    /// The frame as the detector classifies it: a noisy one ([`NOISY_SIGMA`]) smoothed by its
    /// 3×3 mean; and its white balance.
    fn prepared<'a>(&'a self, rgb: &'a [u8], w: usize, h: usize) -> (Prepared<'a>, WhiteBalanceGains) {
        let rgb = if noise_sigma(rgb, w, h) <= NOISY_SIGMA {
            Prepared::Given(rgb)
        } else if let Ok(mut buffer) = self.smoothed.try_lock() {
            mean3_into(rgb, w, h, &mut buffer);
            Prepared::Kept(buffer)
        } else {
            let mut own = Vec::new();
            mean3_into(rgb, w, h, &mut own);
            Prepared::Own(own)
        };
        let wb = WhiteBalanceGains::estimate(&rgb, w, h, self.config.white_balance);
        (rgb, wb)
    }

    /// The configuration it detects with.
    pub fn config(&self) -> &VisionConfig {
        &self.config
    }

    /// Detect balls in a packed 8-bit RGB frame (`width × height × 3` bytes, row-major).
    pub fn detect_rgb(&self, rgb: &[u8], width: u32, height: u32) -> Result<Detections, VisionError> {
        self.detect_sized(rgb, width, height, None)
    }

    /// Detect balls in `image` knowing the radius a ball has at each pixel (`expected`: from the
    /// camera's calibration and the board's pose): a ball-shaped region far from it is no ball
    /// ([`RejectReason::WrongSize`]), however few balls the frame holds.
    ///
    /// ```
    /// use hephaestus_vision::{Detector, RejectReason, VisionConfig};
    /// let detector = Detector::new(VisionConfig::default()).unwrap();
    /// // One orange disc of radius 15 px on a light gray frame.
    /// let mut img = image::RgbImage::from_pixel(80, 60, image::Rgb([200, 200, 200]));
    /// for (x, y, p) in img.enumerate_pixels_mut() {
    ///     if (x as f64 - 40.0).hypot(y as f64 - 30.0) <= 15.0 {
    ///         *p = image::Rgb([230, 120, 30]);
    ///     }
    /// }
    /// assert_eq!(detector.detect_expecting(&img, &|_| Some(16.0)).balls.len(), 1);
    /// // Where a ball would be 30 px across, it is something else: an LED's glow, a hole.
    /// let found = detector.detect_expecting(&img, &|_| Some(30.0));
    /// assert!(found.balls.is_empty());
    /// assert!(matches!(found.rejected[0].why, RejectReason::WrongSize { .. }));
    /// ```
    pub fn detect_expecting(&self, image: &image::RgbImage, expected: BallSize) -> Detections {
        self.detect_sized(image.as_raw(), image.width(), image.height(), Some(expected))
            .expect("an RgbImage's buffer always matches its size")
    }

    fn detect_sized(
        &self,
        rgb: &[u8],
        width: u32,
        height: u32,
        expected: Option<BallSize>,
    ) -> Result<Detections, VisionError> {
        let (w, h) = (width as usize, height as usize);
        if rgb.len() != w * h * 3 {
            return Err(VisionError::BadFrame {
                expected: w * h * 3,
                got: rgb.len(),
            });
        }
        let (rgb, wb) = self.prepared(rgb, w, h);
        let rgb = &*rgb;
        let filter = self.config.filter.at_width(width);
        let runs = self.classify_runs(rgb, w, &wb);
        let (comps, noise_regions) = components(&runs, filter.noise_area_px.max(1), |a, b| {
            self.table.joinable(a, b)
        });
        let frame = Frame {
            rgb,
            width: w,
            height: h,
            wb: &wb,
            filter: &filter,
        };
        let mut found = Findings::default();
        for c in &comps {
            self.evaluate(&frame, c, &mut found, Pass::Whole);
        }
        self.join(&frame, &mut found);
        let Findings {
            mut balls,
            mut rejected,
            undecided,
            ..
        } = found;
        reject_wrong_size(&mut balls, &mut rejected, expected);
        recolor_by_order(&self.table, &mut balls);
        if decide_by_order(&self.table, &mut balls, &mut rejected, undecided) {
            reject_wrong_size(&mut balls, &mut rejected, expected);
        }
        balls.sort_by(|a, b| {
            score(b)
                .total_cmp(&score(a))
                .then(b.area_px.total_cmp(&a.area_px))
        });
        Ok(Detections {
            width,
            height,
            balls,
            rejected,
            noise_regions,
            white_balance: wb.gains,
        })
    }

    /// Every pixel's class as the detector sees it, after the frame's white balance: 0 for
    /// none, `k` for `config().classes[k - 1]` (the masks a person tunes the bands by).
    pub fn labels(&self, image: &image::RgbImage) -> Vec<u8> {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let (rgb, wb) = self.prepared(image.as_raw(), w, h);
        rgb.chunks_exact(3)
            .map(|px| self.table.classify_raw(&wb, [px[0], px[1], px[2]]))
            .collect()
    }

    /// Detect balls in an image.
    pub fn detect(&self, image: &image::RgbImage) -> Detections {
        self.detect_rgb(image.as_raw(), image.width(), image.height())
            .expect("an RgbImage's buffer always matches its size")
    }

    /// Judge region `c`: a ball (or several touching), or rejected with why. A region of several
    /// classes that is no ball as a whole is judged again class by class (`by_class`): a ball
    /// that touches a bin of the neighbouring colour is one region with it, and apart from it a
    /// ball again.
    pub(crate) fn evaluate(&self, frame: &Frame, c: &Component, found: &mut Findings, pass: Pass) {
        let f = frame.filter;
        let color = &self.table.names()[c.class as usize - 1];
        let [r_min, r_max] = f.radius_px;
        let (min_area, max_area) = (PI * r_min * r_min, PI * r_max * r_max);
        let reject = |why: RejectReason, m: &Moments, found: &mut Findings| {
            // Perhaps a ball's piece: kept to be joined. A grown or joined region's rejections
            // are its caller's to keep or drop.
            if matches!(pass, Pass::Whole | Pass::Class | Pass::Lifted)
                && Piece::may_be(c, Some(&why), f.radius_px)
            {
                found.pieces.push(Piece {
                    region: c.clone(),
                    reason: Some(found.rejected.len()),
                    ball: None,
                });
            }
            found.rejected.push(Rejected::of(color, c, m, why));
        };
        if !self.config.filter.in_roi(c.moments.centroid()) {
            return reject(RejectReason::OutsideRoi, &c.moments, found);
        }
        let mixed = pass == Pass::Whole && c.runs.iter().any(|r| r.class != c.class);
        // The parts of its runs of one class each judged apart, those `judged`.
        let apart = |runs: &[Run], found: &mut Findings, pass: Pass, judged: &dyn Fn(&Component) -> bool| {
            let noise = f.noise_area_px.max(1);
            for part in components(runs, noise, |a, b| a == b)
                .0
                .iter()
                .filter(|p| judged(p))
            {
                self.evaluate(frame, part, found, pass);
            }
        };
        // No ball as a whole: the balls lifted off it when it is a table of their hue, else
        // (of several classes) its classes judged apart, else rejected for `why`.
        let no_ball = |why: RejectReason, m: &Moments, found: &mut Findings| {
            let (tried, before) = (lifts(pass, &why), found.balls.len());
            let lifted = tried && self.lift_from_table(frame, c, found);
            if mixed && !lifted {
                // A table searched whole is not searched again class by class.
                let pass = if tried { Pass::Lifted } else { Pass::Class };
                return apart(&c.runs, found, pass, &|_| true);
            }
            if mixed {
                // What the lift took is the more saturated part of the table and of what
                // lies on it. A ball of a class that no shade of the table's reaches (a
                // green ball on cork, joined to it by the yellow fringe where the two blur
                // together) may be no more saturated than the table: its class's part is
                // judged alone (grown, lifted) where no lifted ball lies.
                let lifted_at: Vec<[f64; 2]> = found.balls[before..].iter().map(|b| b.pixel).collect();
                let far = |p: &Component| {
                    let [x, y, w, h] = p.bbox.map(f64::from);
                    !lifted_at
                        .iter()
                        .any(|&[u, v]| (x..x + w).contains(&u) && (y..y + h).contains(&v))
                };
                // Only its runs of such a class (a part's runs are of one class): the
                // table's own are most of its hundreds of thousands of pixels.
                let runs: Vec<Run> = c
                    .runs
                    .iter()
                    .filter(|r| !self.table.joinable(r.class, c.class))
                    .copied()
                    .collect();
                apart(&runs, found, Pass::Class, &far);
            }
            if lifted || !grows(pass, &why) || !self.grow(frame, c, found) {
                reject(why, m, found);
            }
        };
        if let Some(why) = self.cheap_rejection(f, c, pass) {
            if matches!(why, RejectReason::TooLarge { .. }) {
                return no_ball(why, &c.moments, found);
            }
            if grows(pass, &why) && self.grow(frame, c, found) {
                return;
            }
            return reject(why, &c.moments, found);
        }
        // Holes (a highlight, a label) belong to the ball: fill them before measuring. Not a
        // stretch of a non-target's pixels: the region rings another kit's ball (its limb, where
        // it blurs with the table, of the region's hue: a pink ball's red rim on cork).
        let foreign = |x: u32, y: u32| {
            let k = frame.class_at(&self.table, x, y);
            k != 0 && !self.table.is_target(k as usize - 1)
        };
        let holes: Vec<Run> = holes(&c.runs)
            .into_iter()
            .filter(|r| 2 * (r.x0..r.x1).filter(|&x| foreign(x, r.y)).count() <= (r.x1 - r.x0) as usize)
            .collect();
        let mut mask = Mask::of(c);
        mask.fill(&holes);
        // By runs: the sums are whole numbers, exact in any order.
        let mut moments = c.moments;
        for r in &holes {
            moments.add_run(r.y as f64, r.x0 as f64, r.x1 as f64);
        }
        if moments.n < min_area {
            let why = RejectReason::TooSmall {
                area_px: moments.n,
                min_px: min_area,
            };
            return reject(why, &moments, found);
        }
        // Too large or too long, and no touching balls: the reason needs no outline, so a cable's
        // piece is not smoothed and traced for nothing.
        let may_split =
            f.split_touching && moments.n >= 1.5 * min_area && could_be_touching_balls(&c.runs, 1.6 * r_min);
        let size = (frame.width as u32, frame.height as u32);
        // A ball cut by the frame's edge fails the shape tests for being cut, not for its shape.
        let cut_by_edge = |why: &RejectReason, ball: &Ball, smooth: &Mask| match why {
            RejectReason::Elongated { .. }
            | RejectReason::NotCircular { .. }
            | RejectReason::Sparse { .. } => edge_cut_ball(ball, smooth, size, f.radius_px),
            _ => None,
        };
        if !may_split
            && let Some(why @ (RejectReason::TooLarge { .. } | RejectReason::Elongated { .. })) =
                shape_failure(f, max_area, &region_ball(c, &moments, f64::NAN))
        {
            if mixed {
                return no_ball(why, &moments, found);
            }
            let smooth = mask.smoothed();
            if let Some(ball) = cut_by_edge(&why, &region_ball(c, &moments, smooth.perimeter()), &smooth) {
                let vote = vote(frame, &self.table, frame.runs_pixels(&c.runs));
                return self.colored(ball, vote, (c, &moments), found);
            }
            return no_ball(why, &moments, found);
        }
        // Measured on a majority-smoothed outline: sensor noise at a dim limb makes the raw outline
        // ragged and its perimeter long, which would make a ball look less round than it is.
        let smooth = mask.smoothed();
        let ball = region_ball(c, &moments, smooth.perimeter());
        let Some(why) = shape_failure(f, max_area, &ball) else {
            // Round enough even though the frame's edge cuts it: its circle, not its centroid.
            let ball = edge_cut_ball(&ball, &smooth, size, f.radius_px)
                .unwrap_or_else(|| located_by_outline(ball, &smooth));
            let vote = vote(frame, &self.table, frame.runs_pixels(&c.runs));
            let (before, cut) = (found.balls.len(), Piece::cut(&ball, pass));
            self.colored(ball, vote, (c, &moments), found);
            // A ball round enough, but less round than a whole one: perhaps a cable cuts a
            // sliver off it, which it is joined with if that makes it rounder.
            if cut && found.balls.len() > before {
                found.pieces.push(Piece {
                    region: c.clone(),
                    reason: None,
                    ball: Some(before),
                });
            }
            return;
        };
        // A lone ball's outline frayed by a dark frame's noise is not round either: its piece is
        // judged on the opened outline (see `pieces`).
        let frayed = matches!(why, RejectReason::NotCircular { .. }) && ball.fill_ratio >= f.min_fill_ratio;
        if (may_split || frayed)
            && let Some(parts) = self.pieces(f, &smooth)
            && self.carve(frame, c, parts, &why, found)
        {
            return;
        }
        if mixed {
            return no_ball(why, &moments, found);
        }
        if let Some(ball) = cut_by_edge(&why, &ball, &smooth) {
            let vote = vote(frame, &self.table, frame.runs_pixels(&c.runs));
            return self.colored(ball, vote, (c, &moments), found);
        }
        no_ball(why, &moments, found);
    }

    /// What rejects region `c` (judged in `pass`) from its box and runs alone, before any mask is
    /// built: so that a frame's clutter (cable pieces, a hand's speckles) costs a few comparisons
    /// per region. Far beyond any group of touching balls; smaller than a ball even with its holes
    /// filled (they cannot grow it beyond its box); too thin to hold the smallest ball.
    pub(crate) fn cheap_rejection(&self, f: &BallFilter, c: &Component, pass: Pass) -> Option<RejectReason> {
        let [r_min, r_max] = f.radius_px;
        let (min_area, max_area) = (PI * r_min * r_min, PI * r_max * r_max);
        let [bw, bh] = [c.bbox[2] as f64, c.bbox[3] as f64];
        // The rows a ball's region has: 1.6·r of them spanning 1.6·r, which a disc a little above
        // the floor has (from 1.13 of it) and a bracket's corner or a cable's bend at the floor
        // does not. A region grown into its dark side beside a lit half is asked only for what a
        // disc at the floor has: the square inscribed in it, √2·r rows spanning √2·r (the cork
        // bench's small green ball, r 20 px at 1920, where the floor is 19.2).
        let across = if pass == Pass::Grown { SQRT_2 } else { ROWS_ACROSS } * r_min;
        if c.moments.n > CHEAP_TOO_LARGE * max_area {
            Some(RejectReason::TooLarge {
                area_px: c.moments.n,
                max_px: max_area,
            })
        } else if bw * bh < min_area {
            Some(RejectReason::TooSmall {
                area_px: c.moments.n,
                min_px: min_area,
            })
        } else if bw.min(bh) < 2.0 * r_min - 2.0 {
            Some(RejectReason::TooThin {
                width_px: bw.min(bh),
                min_px: 2.0 * r_min,
            })
        } else if !could_hold_a_ball(&c.runs, across) {
            // Its box is wide enough, its rows are not (a cable's bend, a hand's speckles).
            Some(RejectReason::TooThin {
                width_px: rows_across(&c.runs, across),
                min_px: across,
            })
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Scene;

    #[test]
    fn a_rejection_is_serialised_with_its_reason_in_words() {
        // An orange bar: one region, too elongated to be a ball.
        let mut img = Scene::new(200, 120).paint();
        for y in 50..70 {
            for x in 20..180 {
                img.put_pixel(x, y, image::Rgb([200, 110, 40]));
            }
        }
        let found = Detector::new(VisionConfig::default()).unwrap().detect(&img);
        let [r] = found.rejected.as_slice() else {
            panic!("{:?}", found.rejected)
        };
        let v = serde_json::to_value(r).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys, ["area_px", "bbox", "color", "pixel", "reason", "why"]);
        assert_eq!(v["reason"], r.why.to_string());
        assert!(r.reason().starts_with("elongated"), "{}", r.reason());
        assert_eq!(v["why"], serde_json::to_value(&r.why).unwrap());
    }

    #[test]
    fn a_ball_at_the_smallest_radius_lit_from_one_side_is_found() {
        // 20 px at 1920 wide, where the radius range's floor is 19.2, its right half dark (below
        // the value floor, of green's hue). Grown into that half, 27 of its rows span 31 px, too
        // few for 1.6·r_min; 29 span the square inscribed in a disc at the floor.
        let mut img = Scene::new(1920, 1080).paint();
        let (cx, cy) = (900.0, 500.0);
        for (x, y, p) in img.enumerate_pixels_mut() {
            if (x as f64 - cx).hypot(y as f64 - cy) <= 20.0 {
                *p = image::Rgb(if (x as f64) < cx {
                    [40, 120, 70]
                } else {
                    [10, 23, 15]
                });
            }
        }
        let found = Detector::new(VisionConfig::default()).unwrap().detect(&img);
        assert_eq!(found.balls.len(), 1, "{:#?}", found.rejected);
        assert_eq!(found.balls[0].color, "green");
        assert!((found.balls[0].pixel[0] - cx).hypot(found.balls[0].pixel[1] - cy) < 2.0);
    }

    #[test]
    fn labels_mark_each_class_where_detection_would() {
        let mut img = Scene::new(200, 120).paint();
        for y in 50..70 {
            for x in 20..60 {
                img.put_pixel(x, y, image::Rgb([200, 110, 40]));
            }
        }
        let detector = Detector::new(VisionConfig::default()).unwrap();
        let labels = detector.labels(&img);
        assert_eq!(labels.len(), 200 * 120);
        let orange = 1 + detector
            .config()
            .classes
            .iter()
            .position(|c| c.name == "orange")
            .unwrap() as u8;
        assert_eq!(labels[60 * 200 + 40], orange);
        assert_eq!(labels[10 * 200 + 150], 0);
        assert_eq!(labels.iter().filter(|&&l| l == orange).count(), 40 * 20);
    }
}
