//! A ball measured for tuning: its pixels' hue, spread and floors, and which ball each name goes to.

use super::TunedClass;
use crate::ball_color::BallColor;
use crate::color::rgb_to_hsv;
use crate::config::ColorClass;
use crate::white_balance::{CLIPPED, WhiteBalanceGains};

/// The least share of a blob's inner disc that must be saturated and unclipped for its colour to
/// be measured.
const MEASURED_SHARE: f64 = 0.25;

/// What a blob's pixels say of its colour.
#[derive(Debug, Clone)]
pub(super) struct Blob {
    /// Median hue after white balance (degrees, round the circular mean).
    pub hue: f64,
    /// 90th percentile of the pixels' distance from it (degrees).
    spread: f64,
    /// 5th percentiles of saturation and value.
    s5: f64,
    v5: f64,
    pixel: [f64; 2],
    radius: f64,
    frame: usize,
    samples: usize,
    /// The colour the detector gave it, when it found it a ball, and whether with the configured
    /// classes (not only with their bands widened).
    named: Option<(BallColor, bool)>,
}

impl Blob {
    /// The saturated pixels of the inner 80 % of the disc at `pixel` of `radius` in frame `frame`
    /// (packed RGB, width, height), white-balanced, but for those with a clipped channel (their
    /// hue is the sensor's ceiling, not the ball's); `named` the colour the detector gave it, and
    /// whether with the configured classes. `None` when too few of its pixels have a colour to
    /// measure ([`MEASURED_SHARE`]).
    pub fn measure(
        (rgb, width, height): (&[u8], u32, u32),
        wb: &WhiteBalanceGains,
        (pixel, radius): ([f64; 2], f64),
        frame: usize,
        named: Option<(BallColor, bool)>,
    ) -> Option<Blob> {
        let (cu, cv, r) = (pixel[0], pixel[1], 0.8 * radius);
        let (mut hsv, mut inside) = (Vec::new(), 0usize);
        for y in (cv - r).floor().max(0.0) as u32..=((cv + r).ceil() as u32).min(height - 1) {
            for x in (cu - r).floor().max(0.0) as u32..=((cu + r).ceil() as u32).min(width - 1) {
                if (x as f64 - cu).hypot(y as f64 - cv) <= r {
                    inside += 1;
                    let i = ((y * width + x) * 3) as usize;
                    if rgb[i..i + 3].iter().any(|&v| v >= CLIPPED) {
                        continue;
                    }
                    let (r8, g8, b8) = wb.apply(rgb[i], rgb[i + 1], rgb[i + 2]);
                    let p = rgb_to_hsv([r8, g8, b8]);
                    if p.1 >= 0.2 {
                        hsv.push(p);
                    }
                }
            }
        }
        if (hsv.len() as f64) < MEASURED_SHARE * inside as f64 {
            return None;
        }
        let (s, c) = hsv.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + p.0.to_radians().sin(), a.1 + p.0.to_radians().cos())
        });
        let mean = s.atan2(c).to_degrees();
        // The median round the mean: a shaded rim or a highlight pulls a mean, not a median.
        let mut around: Vec<f64> = hsv.iter().map(|p| hue_diff(p.0, mean)).collect();
        around.sort_by(f64::total_cmp);
        let hue = (mean + around.get(around.len() / 2).copied().unwrap_or(0.0)).rem_euclid(360.0);
        let mut dev: Vec<f64> = hsv.iter().map(|p| hue_diff(p.0, hue).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let pct5 = |f: fn(&(f64, f64, f64)) -> f64| {
            let mut v: Vec<f64> = hsv.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 20).copied().unwrap_or(0.0)
        };
        Some(Blob {
            hue,
            spread: dev.get(dev.len() * 9 / 10).copied().unwrap_or(0.0),
            s5: pct5(|p| p.1),
            v5: pct5(|p| p.2),
            pixel,
            radius,
            frame,
            samples: hsv.len(),
            named,
        })
    }

    /// Whether a blob of `radius` at `pixel` (of the same frame) is this one.
    pub fn near(&self, pixel: [f64; 2], radius: f64) -> bool {
        (self.pixel[0] - pixel[0]).hypot(self.pixel[1] - pixel[1]) < self.radius.max(radius)
    }

    /// The class of `name`: the blob's hue ± a margin, stopping halfway to the other named
    /// blobs' `hues` (its own is `hues[own]`); floors below its 5th percentiles.
    pub fn class(&self, name: BallColor, hues: &[f64], own: usize) -> TunedClass {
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
        let detected = self
            .named
            .as_ref()
            .is_some_and(|(n, configured)| *configured && *n == name);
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
            detected,
        }
    }
}

/// What taking a ball the detector gave another colour for a name costs, in degrees of hue: a
/// camera far off the configured bands may need it, one ball's hue alone does not.
const OTHER_NAME_DEG: f64 = 30.0;

/// What naming blob `b` `names[name]` costs: the distance of its hue from the name's `nominal`
/// hue, half of it when the detector gave it that name (its regions and the frame's hue order
/// know more than one blob's hue), [`OTHER_NAME_DEG`] more when it gave it another.
fn cost(b: &Blob, name: usize, names: &[&str], nominal: &[f64]) -> f64 {
    let d = hue_diff(b.hue, nominal[name]).abs();
    match &b.named {
        Some((n, _)) if n.as_str() == names[name] => d / 2.0,
        Some(_) => d + OTHER_NAME_DEG,
        None => d,
    }
}

/// Which blob each name goes to: distinct blobs, the least total [`cost`].
pub(super) fn assign(blobs: &[Blob], names: &[&str], nominal: &[f64]) -> Vec<usize> {
    matching(names.len(), blobs.len(), &|name, b| {
        cost(&blobs[b], name, names, nominal)
    })
}

/// Which name each blob goes to, when there are fewer blobs than names: distinct names, the
/// least total [`cost`].
pub(super) fn names_of(blobs: &[Blob], names: &[&str], nominal: &[f64]) -> Vec<usize> {
    matching(blobs.len(), names.len(), &|b, name| {
        cost(&blobs[b], name, names, nominal)
    })
}

/// One distinct option for each of `slots` at the least total `cost(slot, option)`: a search
/// over the slots, cut off where it cannot beat the best (a few names, a few blobs).
fn matching(slots: usize, options: usize, cost: &dyn Fn(usize, usize) -> f64) -> Vec<usize> {
    fn search(
        slots: usize,
        options: usize,
        cost: &dyn Fn(usize, usize) -> f64,
        chosen: &mut Vec<usize>,
        total: f64,
        best: &mut Option<(f64, Vec<usize>)>,
    ) {
        if best.as_ref().is_some_and(|(c, _)| total >= *c) {
            return;
        }
        let slot = chosen.len();
        if slot == slots {
            *best = Some((total, chosen.clone()));
            return;
        }
        for o in 0..options {
            if !chosen.contains(&o) {
                chosen.push(o);
                search(slots, options, cost, chosen, total + cost(slot, o), best);
                chosen.pop();
            }
        }
    }
    let mut best = None;
    search(slots, options, cost, &mut Vec::new(), 0.0, &mut best);
    best.map(|(_, p)| p).unwrap_or_default()
}

/// Signed circular difference a − b in (−180°, 180°].
pub(super) fn hue_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}
