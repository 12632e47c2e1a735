//! Threshold tuning from one image with one ball of each colour: find the saturated,
//! ball-shaped blobs, measure each one's hue, saturation and value, name them by their hue, and
//! draw class bands between them. Replaces hand-dialling thresholds in a GUI.

use serde::Serialize;

use crate::VisionError;
use crate::ball_color::BallColor;
use crate::color::{WhiteBalanceGains, rgb_to_hsv};
use crate::config::{ColorClass, VisionConfig};
use crate::detect::Detector;

/// A proposed class and the blob it was measured on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TunedClass {
    /// The proposed class.
    pub class: ColorClass,
    /// Centre of the ball it was measured on (px).
    pub pixel: [f64; 2],
    /// The ball's mean hue after white balance (degrees).
    pub hue_deg: f64,
    /// 90th percentile of its pixels' distance from that hue (degrees).
    pub hue_spread_deg: f64,
    /// Pixels measured.
    pub samples: usize,
}

/// Blobs measured at most (the roundest), besides one per name: every ordering of them is tried.
const MAX_CANDIDATES: usize = 8;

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
    let nominal: Vec<f64> = names
        .iter()
        .map(|n| {
            BallColor::from(*n).nominal_hue_deg().ok_or_else(|| {
                VisionError::Config(format!(
                    "unknown colour name `{n}` (known: {})",
                    BallColor::known_names()
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    if let Some(k) = (0..names.len()).find(|&k| names[..k].contains(&names[k])) {
        return Err(VisionError::Config(format!(
            "colour `{}` is listed twice",
            names[k]
        )));
    }
    // Any saturated hue, with the usual ball filter, finds the ball-shaped blobs.
    let mut any = base.clone();
    any.classes = vec![ColorClass {
        name: "saturated".into(),
        hue_deg: [0.0, 360.0],
        min_saturation: 0.3,
        min_value: 0.35,
    }];
    // Splitting stays on: it is what judges a ball frayed by a highlight or a shadow by the circle
    // its outline fits.
    any.filter.min_circularity = 0.6;
    let radius_px = any.filter.radius_px;
    let found = Detector::new(any)?.detect_rgb(rgb, width, height)?;
    let wb = WhiteBalanceGains::from_gains(found.white_balance);
    if found.balls.len() < names.len() {
        let blobs: Vec<Blob> = found
            .balls
            .iter()
            .map(|b| Blob::measure(rgb, width, height, &wb, b))
            .collect();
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
        let largest = found
            .rejected
            .iter()
            .max_by(|a, b| a.area_px.total_cmp(&b.area_px));
        return Err(VisionError::TooFewBlobs {
            found: found.balls.len(),
            need: names.len(),
            missing: (0..names.len())
                .filter(|k| !taken.contains(k))
                .map(|k| BallColor::from(names[k]))
                .collect(),
            radius_px,
            rejected: found.rejected.len(),
            nearest: largest.map(|r| format!("at ({:.0}, {:.0}): {}", r.pixel[0], r.pixel[1], r.reason)),
        });
    }
    // Every candidate is measured, so that the names go to the blobs whose hues fit them, not
    // to the roundest blobs whatever their colour.
    let candidates = found.balls.len().min(MAX_CANDIDATES.max(names.len()));
    let blobs: Vec<Blob> = found.balls[..candidates]
        .iter()
        .map(|b| Blob::measure(rgb, width, height, &wb, b))
        .collect();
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
    samples: usize,
}

impl Blob {
    /// The saturated pixels of the inner 80 % of `ball`'s disc, white-balanced.
    fn measure(rgb: &[u8], width: u32, height: u32, wb: &WhiteBalanceGains, ball: &crate::Ball) -> Blob {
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
            },
            pixel: self.pixel,
            hue_deg: self.hue,
            hue_spread_deg: self.spread,
            samples: self.samples,
        }
    }
}

/// Which blob each name goes to: distinct blobs, the least total distance between their hues
/// and the names' `nominal` hues (the first `nominal.len()` of each ordering of the blobs).
fn assign(blobs: &[Blob], nominal: &[f64]) -> Vec<usize> {
    let mut best: Option<(f64, Vec<usize>)> = None;
    permute(&mut (0..blobs.len()).collect::<Vec<_>>(), 0, &mut |perm| {
        let perm = &perm[..nominal.len()];
        let cost: f64 = perm
            .iter()
            .zip(nominal)
            .map(|(&blob, &hue)| hue_diff(blobs[blob].hue, hue).abs())
            .sum();
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, perm.to_vec()));
        }
    });
    best.map(|(_, p)| p).unwrap_or_default()
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// Heap's-style recursive enumeration of the permutations of `v[k..]`.
fn permute(v: &mut Vec<usize>, k: usize, visit: &mut dyn FnMut(&[usize])) {
    if k == v.len() {
        visit(v);
        return;
    }
    for i in k..v.len() {
        v.swap(k, i);
        permute(v, k + 1, visit);
        v.swap(k, i);
    }
}
