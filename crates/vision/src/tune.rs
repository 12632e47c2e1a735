//! Threshold tuning from images that together show one ball of each colour: find the saturated,
//! ball-shaped blobs of each, measure each one's hue, saturation and value (under its own frame's
//! white balance), name them by their hue, and draw class bands between them. Replaces
//! hand-dialling thresholds in a GUI.

use serde::Serialize;

use crate::VisionError;
use crate::ball_color::BallColor;
use crate::color::rgb_to_hsv;
use crate::config::{ColorClass, VisionConfig};
use crate::detect::Detector;
use crate::white_balance::WhiteBalanceGains;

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

/// Whether `hue` lies in the band from `band[0]` counter-clockwise to `band[1]`.
fn in_band(hue: f64, band: [f64; 2]) -> bool {
    (hue - band[0]).rem_euclid(360.0) <= (band[1] - band[0]).rem_euclid(360.0)
}

/// The tuned classes made to widen `base`'s, never narrow them: a class whose ball was measured
/// inside its configured band keeps that band, grown towards the tuned one as far as no other
/// class's band is entered, and the lower of each floor (the scenes the configured classes
/// found are still found). A ball measured outside its configured band is the frame's evidence
/// that the band is wrong for this camera: that class takes the tuned band, and the others give
/// way to it. A class the configuration lacks is taken as tuned.
pub fn widened(tuned: Vec<TunedClass>, base: &VisionConfig) -> Vec<TunedClass> {
    let configured = |t: &TunedClass| base.classes.iter().find(|c| c.name == t.class.name);
    // Each class's band as it ends up, before growing: the configured one, or the tuned one.
    let keep: Vec<Option<&ColorClass>> = tuned
        .iter()
        .map(|t| configured(t).filter(|c| in_band(t.hue_deg, c.hue_deg)))
        .collect();
    let mut bands: Vec<[f64; 2]> = tuned
        .iter()
        .zip(&keep)
        .map(|(t, k)| k.map_or(t.class.hue_deg, |c| c.hue_deg))
        .collect();
    // A configured band a tuned one now covers gives way: it keeps only what is not the
    // tuned band's (from the side away from it).
    for k in 0..bands.len() {
        if keep[k].is_none() {
            continue;
        }
        for (o, t) in tuned.iter().enumerate() {
            if o == k || keep[o].is_some() {
                continue;
            }
            bands[k] = give_way(bands[k], tuned[k].hue_deg, t.class.hue_deg);
        }
    }
    let taken = |hue: f64, own: usize, bands: &[[f64; 2]]| {
        bands
            .iter()
            .enumerate()
            .any(|(o, b)| o != own && in_band(hue, *b))
    };
    let mut out = Vec::with_capacity(tuned.len());
    for (k, mut t) in tuned.into_iter().enumerate() {
        let Some(c) = keep[k] else {
            t.was_hue_deg = configured(&t)
                .map(|c| c.hue_deg)
                .filter(|b| *b != t.class.hue_deg);
            out.push(t);
            continue;
        };
        // Grow each end a tenth of a degree at a time (counted in whole tenths, so that no
        // drift lets two bands touch) towards the tuned band, stopping short of any other
        // class's.
        let tenths = |v: f64| (v * 10.0).round() as i64;
        let deg = |t: i64| t.rem_euclid(3600) as f64 / 10.0;
        let [mut a, mut b] = bands[k].map(tenths);
        let [ta, tb] = t.class.hue_deg;
        while !in_band(ta, [deg(a), deg(b)]) && !taken(deg(a - 1), k, &bands) {
            a -= 1;
        }
        while !in_band(tb, [deg(a), deg(b)]) && !taken(deg(b + 1), k, &bands) {
            b += 1;
        }
        bands[k] = [deg(a), deg(b)];
        t.class.hue_deg = bands[k];
        t.class.min_saturation = t.class.min_saturation.min(c.min_saturation);
        t.class.min_value = t.class.min_value.min(c.min_value);
        t.was_hue_deg = (bands[k] != c.hue_deg).then_some(c.hue_deg);
        out.push(t);
    }
    out
}

/// `band` cut back to leave `other` whole: it keeps what is not `other`'s, from the side away
/// from it; when `other` lies inside it altogether, the side `own_hue` is on.
fn give_way(mut band: [f64; 2], own_hue: f64, other: [f64; 2]) -> [f64; 2] {
    let [a, b] = band;
    let [ta, tb] = other;
    let own_first = in_band(own_hue, [a, ta]);
    match (in_band(ta, [a, b]), in_band(tb, [a, b])) {
        (true, false) => band[1] = (ta - 0.1).rem_euclid(360.0),
        (false, true) => band[0] = (tb + 0.1).rem_euclid(360.0),
        (true, true) if own_first => band[1] = (ta - 0.1).rem_euclid(360.0),
        (true, true) => band[0] = (tb + 0.1).rem_euclid(360.0),
        (false, false) => {}
    }
    band
}

/// The classes a tuning leaves: the `tuned` ones, then those of `base` that are no targets (a
/// pink ball recognised only to be rejected), each cut back where a tuned band now lies, and
/// left out when nothing of it is left.
pub fn with_non_targets(tuned: Vec<ColorClass>, base: &VisionConfig) -> Vec<ColorClass> {
    let bands: Vec<[f64; 2]> = tuned.iter().map(|c| c.hue_deg).collect();
    let mut out = tuned;
    for class in &base.classes {
        if class.target || out.iter().any(|c| c.name == class.name) {
            continue;
        }
        let [a, b] = class.hue_deg;
        let middle = (a + (b - a).rem_euclid(360.0) / 2.0).rem_euclid(360.0);
        let band = bands
            .iter()
            .fold(class.hue_deg, |band, &t| give_way(band, middle, t));
        let overlaps = bands
            .iter()
            .any(|&t| in_band(band[0], t) || in_band(band[1], t) || in_band(t[0], band));
        if band[0] != band[1] && in_band(middle, band) && !overlaps {
            out.push(ColorClass {
                hue_deg: band,
                ..class.clone()
            });
        }
    }
    out
}

/// Blobs measured at most per frame (the roundest), besides one per name.
const MAX_CANDIDATES: usize = 8;

/// One frame to tune from: packed RGB, width, height.
pub type TuneFrame<'a> = (&'a [u8], u32, u32);

/// Signed circular difference a − b in (−180°, 180°].
fn hue_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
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
    // Any saturated hue, with the usual ball filter, finds the ball-shaped blobs. Splitting
    // stays on: it is what judges a ball frayed by a highlight or a shadow by its circle.
    let mut any = base.clone();
    any.classes = vec![ColorClass {
        name: "saturated".into(),
        hue_deg: [0.0, 360.0],
        min_saturation: 0.3,
        min_value: 0.35,
        target: true,
    }];
    any.filter.min_circularity = 0.6;
    // The range searched, as it reads at the (first) frame's size.
    let radius_px = any.filter.at_width(frames.first().map_or(1, |f| f.1)).radius_px;
    let detector = Detector::new(any)?;
    // Every candidate is measured, so that the names go to the blobs whose hues fit them, not
    // to the roundest blobs whatever their colour.
    let (mut blobs, mut rejected, mut largest) = (Vec::new(), 0, None::<crate::Rejected>);
    for (frame, &(rgb, width, height)) in frames.iter().enumerate() {
        let found = detector.detect_rgb(rgb, width, height)?;
        let wb = WhiteBalanceGains::from_gains(found.white_balance);
        let candidates = found.balls.len().min(MAX_CANDIDATES.max(names.len()));
        blobs.extend(
            found.balls[..candidates]
                .iter()
                .map(|b| Blob::measure(rgb, width, height, &wb, b, frame)),
        );
        rejected += found.rejected.len();
        for r in found.rejected {
            if largest.as_ref().is_none_or(|l| r.area_px > l.area_px) {
                largest = Some(r);
            }
        }
    }
    if blobs.len() < names.len() {
        let taken: Vec<usize> = blobs
            .iter()
            .filter_map(|b| {
                (0..names.len()).min_by(|&i, &j| {
                    hue_diff(b.hue, nominal[i])
                        .abs()
                        .total_cmp(&hue_diff(b.hue, nominal[j]).abs())
                })
            })
            .collect();
        return Err(VisionError::TooFewBlobs {
            found: blobs.len(),
            need: names.len(),
            missing: (0..names.len())
                .filter(|k| !taken.contains(k))
                .map(|k| BallColor::from(names[k]))
                .collect(),
            radius_px,
            rejected,
            nearest: largest.map(|r| format!("at ({:.0}, {:.0}): {}", r.pixel[0], r.pixel[1], r.why)),
        });
    }
    let assignment = assign(&blobs, &nominal);
    let hues: Vec<f64> = assignment.iter().map(|&b| blobs[b].hue).collect();
    Ok(assignment
        .iter()
        .enumerate()
        .map(|(name, &b)| blobs[b].class(BallColor::from(names[name]), &hues, name))
        .collect())
}

/// What a blob's pixels say of its colour.
#[derive(Debug, Clone, Copy)]
struct Blob {
    /// Circular mean hue after white balance (degrees).
    hue: f64,
    /// 90th percentile of the pixels' distance from it (degrees).
    spread: f64,
    /// 5th percentiles of saturation and value.
    s5: f64,
    v5: f64,
    pixel: [f64; 2],
    frame: usize,
    samples: usize,
}

impl Blob {
    /// The saturated pixels of the inner 80 % of `ball`'s disc, white-balanced.
    fn measure(
        rgb: &[u8],
        width: u32,
        height: u32,
        wb: &WhiteBalanceGains,
        ball: &crate::Ball,
        frame: usize,
    ) -> Blob {
        let (cu, cv, r) = (ball.pixel[0], ball.pixel[1], 0.8 * ball.radius_px);
        let mut hsv = Vec::new();
        for y in (cv - r).floor().max(0.0) as u32..=((cv + r).ceil() as u32).min(height - 1) {
            for x in (cu - r).floor().max(0.0) as u32..=((cu + r).ceil() as u32).min(width - 1) {
                if (x as f64 - cu).hypot(y as f64 - cv) <= r {
                    let i = ((y * width + x) * 3) as usize;
                    let (r8, g8, b8) = wb.apply(rgb[i], rgb[i + 1], rgb[i + 2]);
                    let p = rgb_to_hsv([r8, g8, b8]);
                    if p.1 >= 0.2 {
                        hsv.push(p);
                    }
                }
            }
        }
        let (s, c) = hsv.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + p.0.to_radians().sin(), a.1 + p.0.to_radians().cos())
        });
        let hue = s.atan2(c).to_degrees().rem_euclid(360.0);
        let mut dev: Vec<f64> = hsv.iter().map(|p| hue_diff(p.0, hue).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let pct5 = |f: fn(&(f64, f64, f64)) -> f64| {
            let mut v: Vec<f64> = hsv.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 20).copied().unwrap_or(0.0)
        };
        Blob {
            hue,
            spread: dev.get(dev.len() * 9 / 10).copied().unwrap_or(0.0),
            s5: pct5(|p| p.1),
            v5: pct5(|p| p.2),
            pixel: ball.pixel,
            frame,
            samples: hsv.len(),
        }
    }

    /// The class of `name`: the blob's hue ± a margin, stopping halfway to the other named
    /// blobs' `hues` (its own is `hues[own]`); floors below its 5th percentiles.
    fn class(&self, name: BallColor, hues: &[f64], own: usize) -> TunedClass {
        let margin = (2.5 * self.spread).clamp(10.0, 60.0);
        let gap = |sign: f64| {
            hues.iter()
                .enumerate()
                .filter(|&(k, _)| k != own)
                .map(|(_, &h)| sign * hue_diff(h, self.hue))
                .filter(|&d| d > 0.0)
                .fold(360.0, f64::min)
                / 2.0
        };
        let lo = (self.hue - margin.min(gap(-1.0))).rem_euclid(360.0);
        let hi = (self.hue + margin.min(gap(1.0))).rem_euclid(360.0);
        TunedClass {
            class: ColorClass {
                name,
                hue_deg: [round1(lo), round1(hi)],
                min_saturation: round2((0.7 * self.s5).max(0.15)),
                min_value: round2((0.6 * self.v5).max(0.1)),
                target: true,
            },
            frame: self.frame,
            pixel: self.pixel,
            hue_deg: self.hue,
            hue_spread_deg: self.spread,
            samples: self.samples,
            was_hue_deg: None,
        }
    }
}

/// Which blob each name goes to: distinct blobs, the least total distance between their hues
/// and the names' `nominal` hues (a search over the names, cut off where it cannot beat the best).
fn assign(blobs: &[Blob], nominal: &[f64]) -> Vec<usize> {
    fn search(
        blobs: &[Blob],
        nominal: &[f64],
        chosen: &mut Vec<usize>,
        cost: f64,
        best: &mut Option<(f64, Vec<usize>)>,
    ) {
        if best.as_ref().is_some_and(|(c, _)| cost >= *c) {
            return;
        }
        let Some(&hue) = nominal.get(chosen.len()) else {
            *best = Some((cost, chosen.clone()));
            return;
        };
        for b in 0..blobs.len() {
            if !chosen.contains(&b) {
                chosen.push(b);
                search(
                    blobs,
                    nominal,
                    chosen,
                    cost + hue_diff(blobs[b].hue, hue).abs(),
                    best,
                );
                chosen.pop();
            }
        }
    }
    let mut best = None;
    search(blobs, nominal, &mut Vec::new(), 0.0, &mut best);
    best.map(|(_, p)| p).unwrap_or_default()
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tuned(name: &str, band: [f64; 2], hue: f64) -> TunedClass {
        TunedClass {
            class: ColorClass {
                name: name.into(),
                hue_deg: band,
                min_saturation: 0.5,
                min_value: 0.3,
                target: true,
            },
            frame: 0,
            pixel: [0.0, 0.0],
            hue_deg: hue,
            hue_spread_deg: 2.0,
            samples: 100,
            was_hue_deg: None,
        }
    }

    /// Four bands of the course's colours, written out: the tests below are about growing and
    /// giving way, not about where the built-in bands lie.
    fn four_bands() -> VisionConfig {
        let mut v = VisionConfig::default();
        v.classes.retain(|c| c.target);
        for c in &mut v.classes {
            c.hue_deg = match c.name.as_str() {
                "red" => [335.0, 17.0],
                "orange" => [17.0, 46.0],
                "yellow" => [46.0, 59.0],
                _ => [59.0, 170.0],
            };
        }
        v
    }

    #[test]
    fn a_ball_inside_its_band_widens_it_never_narrows_it() {
        let base = four_bands();
        let four = |yellow: [f64; 2]| {
            vec![
                tuned("red", [343.6, 5.5], 354.5),
                tuned("yellow", yellow, 54.0),
                tuned("orange", [18.0, 38.0], 28.0),
                tuned("green", [64.0, 84.0], 74.0),
            ]
        };
        let out = widened(four([44.0, 64.0]), &base);
        // Red's measured band lies inside its own: the configured one stays, floors lowered.
        assert_eq!(out[0].class.hue_deg, [335.0, 17.0]);
        assert_eq!(out[0].was_hue_deg, None);
        assert_eq!(out[0].class.min_saturation, 0.3);
        assert_eq!(out[0].class.min_value, 0.12);
        // Yellow's reaches into orange and green, which keep their bands.
        assert_eq!(out[1].class.hue_deg, [46.0, 59.0]);
        assert_eq!(out[2].class.hue_deg, [17.0, 46.0]);
        assert_eq!(out[3].class.hue_deg, [59.0, 170.0]);
        // Green's band starts at 59°: with green tuned to start above the yellow ball's band,
        // yellow grows up to its tuned end.
        let mut high_green = base.clone();
        for c in &mut high_green.classes {
            if c.name == "green" {
                c.hue_deg = [70.0, 170.0];
            }
        }
        let out = widened(four([44.0, 64.0]), &high_green);
        assert_eq!(out[1].class.hue_deg, [46.0, 64.0]);
        assert_eq!(out[1].was_hue_deg, Some([46.0, 59.0]));
        // Green widens down to yellow's new end, not into it.
        assert_eq!(out[3].class.hue_deg, [64.1, 170.0]);
    }

    #[test]
    fn a_non_target_band_gives_way_to_the_tuned_ones() {
        let base = VisionConfig::default();
        let pink = base.classes.iter().find(|c| !c.target).unwrap().clone();
        let mut tuned: Vec<ColorClass> = base.classes.iter().filter(|c| c.target).cloned().collect();
        // Red tuned down into pink's band: pink keeps what is below it.
        tuned[0].hue_deg = [330.0, 15.0];
        let out = with_non_targets(tuned.clone(), &base);
        let kept = out.iter().find(|c| c.name == pink.name).unwrap();
        assert_eq!(kept.hue_deg, [pink.hue_deg[0], 329.9]);
        assert!(!kept.target);
        let mut v = base.clone();
        v.classes = out;
        assert!(crate::Detector::new(v).is_ok());
        // A tuned band over all of it leaves it out.
        tuned[0].hue_deg = [290.0, 15.0];
        let out = with_non_targets(tuned, &base);
        assert!(out.iter().all(|c| c.name != pink.name), "{out:?}");
    }

    #[test]
    fn a_ball_outside_its_band_moves_it_and_the_others_give_way() {
        // A camera that turns every hue 20° down: orange reads 8° (red's band), yellow 38°.
        let base = four_bands();
        let out = widened(
            vec![
                tuned("red", [337.0, 2.0], 355.0),
                tuned("orange", [2.1, 22.0], 8.0),
                tuned("yellow", [22.1, 50.0], 38.0),
                tuned("green", [80.0, 170.0], 146.0),
            ],
            &base,
        );
        let bands: Vec<[f64; 2]> = out.iter().map(|t| t.class.hue_deg).collect();
        assert_eq!(bands[1], [2.1, 22.0]);
        assert_eq!(bands[2], [22.1, 50.0]);
        // Red keeps its side of orange; green keeps all of its own but what yellow took.
        assert_eq!(bands[0], [335.0, 2.0]);
        assert_eq!(bands[3], [59.0, 170.0]);
        assert_eq!(out[1].was_hue_deg, Some([17.0, 46.0]));
        // A configuration the detector takes: no two bands overlap.
        let mut v = base.clone();
        v.classes = out.into_iter().map(|t| t.class).collect();
        assert!(crate::Detector::new(v).is_ok());
    }
}
