//! The ball detector: white balance → one classifying pass emitting runs → regions of ball
//! material → cheap tests on their runs → region properties → filters (ROI, size, shape) →
//! carving touching balls → each ball's colour by its pixels' vote.

use std::sync::{Mutex, MutexGuard};

use crate::VisionError;
use crate::color::ClassTable;
use crate::config::VisionConfig;
use crate::denoise::{NOISY_SIGMA, mean3_into, noise_sigma};
use crate::detections::Detections;
use crate::findings::Findings;
use crate::judge::Pass;
use crate::order::{decide_by_order, recolor_by_order};
use crate::region_color::Frame;
use crate::regions::components;
use crate::shape::{BallSize, reject_wrong_size, score};
use crate::white_balance::WhiteBalanceGains;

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
        let runs = self.table.bands().runs(rgb, w, &wb);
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
