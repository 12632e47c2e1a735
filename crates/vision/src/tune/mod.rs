//! Threshold tuning from images that together show one ball of each colour: find the balls the
//! detector's own regions find (grown into shade, lifted off a table, split, joined) with the
//! configured bands widened, and any other saturated ball-shaped blob; measure each one's hue,
//! saturation and value (under its own frame's white balance), name them by their hue, and draw
//! class bands between them. Replaces hand-dialling thresholds in a GUI.

mod bands;
mod blob;

pub use bands::{widened, with_untuned};

use serde::Serialize;

use crate::ball_color::BallColor;
use crate::config::{ColorClass, VisionConfig};
use crate::detect::Detector;
use crate::detections::{RejectReason, Rejected};
use crate::white_balance::WhiteBalanceGains;
use crate::{Detections, VisionError};
use blob::{Blob, assign, names_of};

/// A proposed class and the blob it was measured on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TunedClass {
    /// The proposed class.
    pub class: ColorClass,
    /// Which of the frames the ball was found in (0 for the first).
    pub frame: usize,
    /// Centre of the ball it was measured on (px).
    pub pixel: [f64; 2],
    /// The ball's mean hue after white balance (degrees).
    pub hue_deg: f64,
    /// 90th percentile of its pixels' distance from that hue (degrees).
    pub hue_spread_deg: f64,
    /// Pixels measured.
    pub samples: usize,
    /// The band the configuration had before, where tuning changed it.
    pub was_hue_deg: Option<[f64; 2]>,
    /// The configured classes found this ball and gave it this colour (by the detector's regions
    /// and the frame's hue order): its class serves it as it is, wherever its hue lies.
    pub detected: bool,
}

/// The class as a person checks it: its bands, and what they were measured on.
impl std::fmt::Display for TunedClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.class;
        write!(
            f,
            "{:<7} hue {:5.1}°–{:5.1}° (measured {:.1}° ± {:.1}°), saturation ≥ {:.2}, value ≥ {:.2}, ball at ({:.0}, {:.0})",
            c.name,
            c.hue_deg[0],
            c.hue_deg[1],
            self.hue_deg,
            self.hue_spread_deg,
            c.min_saturation,
            c.min_value,
            self.pixel[0],
            self.pixel[1]
        )?;
        match self.was_hue_deg {
            Some([a, b]) => write!(f, "; was {a:.1}°–{b:.1}°"),
            None => Ok(()),
        }
    }
}

/// Blobs of the any-hue search measured at most per frame (the roundest), besides one per name.
const MAX_CANDIDATES: usize = 8;

/// How far (degrees) tuning looks beyond each configured band's edges, short of its neighbours'.
const WIDEN_DEG: f64 = 20.0;

/// The share of each configured floor tuning looks down to.
const FLOOR_SHARE: f64 = 0.7;

/// What to do about an over-exposed frame, in the camera's terms (`[webcam]` keys).
pub const LOWER_EXPOSURE: &str = "lower the camera's exposure (`[webcam] exposure_absolute`, with \
    `exposure_auto` set to manual) or its `gain`";

/// One frame to tune from: packed RGB, width, height.
pub type TuneFrame<'a> = (&'a [u8], u32, u32);

/// What a tuning found: a class per colour, and each frame whose balls are clipped.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tuning {
    /// One class per colour asked for, in the order asked.
    pub classes: Vec<TunedClass>,
    /// The frames with balls too bright to have a colour.
    pub over_exposed: Vec<OverExposure>,
}

/// A frame whose balls clip: their colour cannot be measured, only bounded.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OverExposure {
    /// Which of the frames (0 for the first).
    pub frame: usize,
    /// Its ball-shaped regions said to be clipped.
    pub clipped_balls: usize,
}

impl std::fmt::Display for OverExposure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "frame {} is over-exposed: {} ball(s) clipped, their colour unknown; {LOWER_EXPOSURE}",
            self.frame, self.clipped_balls
        )
    }
}

/// Propose one class per name in `names` from `rgb` (packed, `width × height`), keeping the
/// white balance and ball filter of `base`.
pub fn propose_classes(
    rgb: &[u8],
    width: u32,
    height: u32,
    names: &[&str],
    base: &VisionConfig,
) -> Result<Vec<TunedClass>, VisionError> {
    propose_classes_from(&[(rgb, width, height)], names, base)
}

/// [`propose_classes`] from several frames that together show one ball of each colour (one
/// lamp may wash out a colour that another frame shows well): the blobs of every frame are
/// named together.
pub fn propose_classes_from(
    frames: &[TuneFrame],
    names: &[&str],
    base: &VisionConfig,
) -> Result<Vec<TunedClass>, VisionError> {
    tune(frames, names, base).map(|t| t.classes)
}

/// [`propose_classes_from`], with what the frames said besides the classes.
pub fn tune(frames: &[TuneFrame], names: &[&str], base: &VisionConfig) -> Result<Tuning, VisionError> {
    let nominal: Vec<f64> = names
        .iter()
        .map(|n| {
            BallColor::from(*n)
                .nominal_hue_deg()
                .ok_or_else(|| VisionError::UnknownColor(n.to_string()))
        })
        .collect::<Result<_, _>>()?;
    if let Some(k) = (0..names.len()).find(|&k| names[..k].contains(&names[k])) {
        return Err(VisionError::RepeatedColor(names[k].to_string()));
    }
    let configured = Detector::new(base.clone())?;
    // Widened as they are, the bands stay apart; should a hand-written table's rounding make
    // two touch, tuning looks with the configured ones.
    let looking = Detector::new(looking(base)).or_else(|_| Detector::new(base.clone()))?;
    let any = Detector::new(any_hue(base))?;
    // The range searched, as it reads at the (first) frame's size.
    let radius_px = base.filter.at_width(frames.first().map_or(1, |f| f.1)).radius_px;
    // Every candidate is measured, so that the names go to the blobs whose hues fit them, not
    // to the roundest blobs whatever their colour.
    let (mut blobs, mut looked, mut over_exposed) = (Vec::new(), Vec::new(), Vec::new());
    for (frame, &(rgb, width, height)) in frames.iter().enumerate() {
        let found = looking.detect_rgb(rgb, width, height)?;
        let wb = WhiteBalanceGains::from_gains(found.white_balance);
        let measure = |pixel: [f64; 2], radius: f64, named: Option<(BallColor, bool)>| {
            Blob::measure((rgb, width, height), &wb, (pixel, radius), frame, named)
        };
        // The balls the configured classes find, then those the widened ones find besides.
        let mut here: Vec<Blob> = configured
            .detect_rgb(rgb, width, height)?
            .balls
            .iter()
            .filter_map(|b| measure(b.pixel, b.radius_px, Some((b.color.clone(), true))))
            .collect();
        let widened: Vec<Blob> = found
            .balls
            .iter()
            .filter(|b| !here.iter().any(|h| h.near(b.pixel, b.radius_px)))
            .filter_map(|b| measure(b.pixel, b.radius_px, Some((b.color.clone(), false))))
            .collect();
        here.extend(widened);
        // Ball-shaped, but their votes could not part two colours: measured all the same.
        here.extend(
            found
                .rejected
                .iter()
                .filter(|r| matches!(r.why, RejectReason::AmbiguousColor { .. }))
                .filter_map(|r| measure(r.pixel, (r.area_px / std::f64::consts::PI).sqrt(), None)),
        );
        let clipped = found
            .rejected
            .iter()
            .filter(|r| matches!(r.why, RejectReason::Clipped { .. }))
            .count();
        if clipped > 0 {
            over_exposed.push(OverExposure {
                frame,
                clipped_balls: clipped,
            });
        }
        // Balls of hues no configured band is near: any saturated ball-shaped blob.
        let extra = any.detect_rgb(rgb, width, height)?;
        let fresh: Vec<_> = extra
            .balls
            .iter()
            .filter(|b| !here.iter().any(|h| h.near(b.pixel, b.radius_px)))
            .take(MAX_CANDIDATES.max(names.len()))
            .collect();
        here.extend(fresh.iter().filter_map(|b| measure(b.pixel, b.radius_px, None)));
        blobs.extend(here);
        looked.push(found);
    }
    if blobs.len() < names.len() {
        return Err(too_few(
            &blobs,
            names,
            &nominal,
            &looked,
            radius_px,
            &over_exposed,
        ));
    }
    let assignment = assign(&blobs, names, &nominal);
    let hues: Vec<f64> = assignment.iter().map(|&b| blobs[b].hue).collect();
    let classes = assignment
        .iter()
        .enumerate()
        .map(|(name, &b)| blobs[b].class(BallColor::from(names[name]), &hues, name))
        .collect();
    Ok(Tuning {
        classes,
        over_exposed,
    })
}

/// The configured classes as tuning looks with them: each target's band widened by up to
/// [`WIDEN_DEG`] each way, stopping short of every other band, and its floors lowered to
/// [`FLOOR_SHARE`]: every ball `detect` finds with its bands widened, tuning measures.
fn looking(base: &VisionConfig) -> VisionConfig {
    let mut out = base.clone();
    let bands: Vec<[f64; 2]> = base.classes.iter().map(|c| c.hue_deg).collect();
    let free = |hue: f64, own: usize| {
        !bands
            .iter()
            .enumerate()
            .any(|(o, b)| o != own && bands::in_band(hue, *b))
    };
    for (k, class) in out.classes.iter_mut().enumerate() {
        if !class.target {
            continue;
        }
        let [mut a, mut b] = class.hue_deg;
        // A tenth of a degree at a time, as `widened` grows a band.
        for _ in 0..(WIDEN_DEG * 10.0) as usize {
            let next = (a - 0.2).rem_euclid(360.0);
            if !free(next, k) || bands::in_band(next, [a, b]) {
                break;
            }
            a = (a - 0.1).rem_euclid(360.0);
        }
        for _ in 0..(WIDEN_DEG * 10.0) as usize {
            let next = (b + 0.2).rem_euclid(360.0);
            if !free(next, k) || bands::in_band(next, [a, b]) {
                break;
            }
            b = (b + 0.1).rem_euclid(360.0);
        }
        class.hue_deg = [(a * 10.0).round() / 10.0, (b * 10.0).round() / 10.0];
        class.min_saturation *= FLOOR_SHARE;
        class.min_value *= FLOOR_SHARE;
    }
    out
}

/// Any saturated hue, with the usual ball filter: the ball-shaped blobs of colours no configured
/// band is near. Splitting stays on: it is what judges a ball frayed by a highlight or a shadow
/// by its circle.
fn any_hue(base: &VisionConfig) -> VisionConfig {
    let mut any = base.clone();
    any.classes = vec![ColorClass {
        name: "saturated".into(),
        hue_deg: [0.0, 360.0],
        min_saturation: 0.3,
        min_value: 0.35,
        target: true,
    }];
    any.filter.min_circularity = 0.6;
    any
}

/// The error of a tuning short of blobs: which colours have none, and for each why the regions
/// of its hue were not taken.
fn too_few(
    blobs: &[Blob],
    names: &[&str],
    nominal: &[f64],
    found: &[Detections],
    radius_px: [f64; 2],
    over_exposed: &[OverExposure],
) -> VisionError {
    let taken = names_of(blobs, names, nominal);
    let missing: Vec<BallColor> = (0..names.len())
        .filter(|k| !taken.contains(k))
        .map(|k| BallColor::from(names[k]))
        .collect();
    // A ball's area at the middle of the range searched: the rejection nearest it in size (by
    // ratio) is the one a person would take for the ball.
    let ball_area = std::f64::consts::PI * (radius_px[0] * radius_px[1]);
    let why = missing
        .iter()
        .map(|color| {
            let nearest = found
                .iter()
                .flat_map(|d| &d.rejected)
                .filter(|r| r.color == *color)
                .min_by(|a, b| size_gap(a, ball_area).total_cmp(&size_gap(b, ball_area)));
            match nearest {
                Some(r) => format!(
                    "{color}: the region of its colour most like a ball, at ({:.0}, {:.0}), {}",
                    r.pixel[0], r.pixel[1], r.why
                ),
                None => format!("{color}: no region of its colour in any frame"),
            }
        })
        .collect();
    VisionError::TooFewBlobs {
        found: blobs.len(),
        need: names.len(),
        missing,
        radius_px,
        rejected: found.iter().map(|d| d.rejected.len()).sum(),
        why,
        over_exposed: over_exposed.iter().map(ToString::to_string).collect(),
    }
}

/// How far a rejected region's area is from a ball's, as a ratio (0 for the same).
fn size_gap(r: &Rejected, ball_area: f64) -> f64 {
    (r.area_px.max(1.0) / ball_area).ln().abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tuning_looks_with_each_band_widened_short_of_its_neighbours() {
        let base = VisionConfig::default();
        let wide = looking(&base);
        // A detector takes it: no two bands overlap.
        assert!(Detector::new(wide.clone()).is_ok());
        for (was, now) in base.classes.iter().zip(&wide.classes) {
            if !was.target {
                assert_eq!(was, now);
                continue;
            }
            // Never narrower, at most WIDEN_DEG wider at each end, floors lowered.
            let [a, b] = was.hue_deg;
            let [c, d] = now.hue_deg;
            assert!(
                bands::in_band(a, now.hue_deg) && bands::in_band(b, now.hue_deg),
                "{now:?}"
            );
            for gap in [(a - c).rem_euclid(360.0), (d - b).rem_euclid(360.0)] {
                assert!(gap <= WIDEN_DEG + 0.05, "{was:?} → {now:?}");
            }
            assert!((now.min_saturation - FLOOR_SHARE * was.min_saturation).abs() < 1e-12);
        }
        // Green's upper end has free hue beside it (cyan has no band): it widens the full 20°.
        let green = wide.classes.iter().find(|c| c.name == "green").unwrap();
        assert_eq!(green.hue_deg[1], 190.0);
    }
}
