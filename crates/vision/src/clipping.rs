//! What a clipped pixel's colour could truly be. A channel at the sensor's ceiling says only "at
//! least this bright": its true value lies somewhere above, up to a plausible over-exposure
//! ([`OVER_EXPOSURE`]). So a clipped pixel has no hue but a range of hues, and that range is what
//! its class can be judged by: more red light on a red ball only makes it redder (one class),
//! while a yellow ball clipped in red and green could truly be orange, yellow or green.

use crate::color::{ClassTable, HUE_BINS, hue_of};
use crate::white_balance::{CLIPPED, WhiteBalanceGains};

/// How far above the sensor's ceiling a clipped channel's true value may lie (×): a frame whose
/// brightest ball is more than twice over its ceiling shows clipped blobs, not balls.
pub const OVER_EXPOSURE: f64 = 2.0;

/// Samples along each edge of the range of true values (one clipped channel: a segment; two:
/// the square's four edges, where the hue takes its extremes, since it is monotonic in each
/// channel). Every hue bin between two neighbouring samples is taken too, so no band is skipped.
const SAMPLES: usize = 16;

/// A set of class indices (bit `k` for class index `k`; the first 128 classes, far more than a
/// table holds in practice — a class beyond them is never a candidate).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct ClassSet(pub u128);

impl ClassSet {
    fn insert(&mut self, class_label: u8) {
        if (1..=128).contains(&class_label) {
            self.0 |= 1 << (class_label - 1);
        }
    }

    /// The class indices in the set, in order.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..128).filter(move |k| self.0 >> k & 1 == 1)
    }
}

/// The classes (by hue band) that raw pixel `raw`'s true colour could have, given that each of
/// its clipped channels (`≥ CLIPPED`) truly lies between its value and [`OVER_EXPOSURE`] times
/// the ceiling, after white balance `wb`. `None` for a pixel with no clipped channel, or with all
/// three clipped (a white whose hue could be any).
pub(crate) fn possible_classes(table: &ClassTable, wb: &WhiteBalanceGains, raw: [u8; 3]) -> Option<ClassSet> {
    let clipped: Vec<usize> = (0..3).filter(|&c| raw[c] >= CLIPPED).collect();
    if clipped.is_empty() || clipped.len() == 3 {
        return None;
    }
    let low = std::array::from_fn::<f64, 3, _>(|c| f64::from(raw[c]) * wb.gains[c]);
    let high = std::array::from_fn::<f64, 3, _>(|c| OVER_EXPOSURE * 255.0 * wb.gains[c]);
    let at = |t: [f64; 2]| {
        let mut v = low;
        for (k, &c) in clipped.iter().enumerate() {
            v[c] = low[c] + t[k] * (high[c] - low[c]);
        }
        hue_deg(v)
    };
    // The range's boundary, as one closed walk of parameter pairs.
    let walk: Vec<[f64; 2]> = if clipped.len() == 1 {
        (0..=SAMPLES).map(|i| [i as f64 / SAMPLES as f64, 0.0]).collect()
    } else {
        let s = |i: usize| i as f64 / SAMPLES as f64;
        (0..SAMPLES)
            .map(|i| [s(i), 0.0])
            .chain((0..SAMPLES).map(|i| [1.0, s(i)]))
            .chain((0..SAMPLES).map(|i| [1.0 - s(i), 1.0]))
            .chain((0..=SAMPLES).map(|i| [0.0, 1.0 - s(i)]))
            .collect()
    };
    let mut set = ClassSet::default();
    let mut previous: Option<f64> = None;
    for t in walk {
        let Some(h) = at(t) else {
            // A gray on the way: its hue could be any.
            return Some(ClassSet(u128::MAX >> (128 - table.names().len().min(128))));
        };
        let from = previous.unwrap_or(h);
        // Every bin on the shorter arc from the last sample to this one (steps are small).
        let mut step = (h - from).rem_euclid(360.0);
        let mut start = from;
        if step > 180.0 {
            step = 360.0 - step;
            start = h;
        }
        let bins = (step * HUE_BINS as f64 / 360.0).ceil() as usize;
        for k in 0..=bins {
            let hue = (start + k as f64 * 360.0 / HUE_BINS as f64).min(start + step);
            set.insert(table.bands().hue_label(hue));
        }
        previous = Some(h);
    }
    Some(set)
}

/// Hue (degrees) of unbounded channel values; `None` for a gray.
fn hue_deg([r, g, b]: [f64; 3]) -> Option<f64> {
    let max = r.max(g).max(b);
    let chroma = max - r.min(g).min(b);
    (chroma > 1e-9).then(|| hue_of(r, g, b, max, chroma))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::VisionConfig;

    fn table() -> ClassTable {
        ClassTable::new(&VisionConfig::default().classes).unwrap()
    }

    fn names(table: &ClassTable, set: ClassSet) -> Vec<String> {
        set.iter().map(|k| table.names()[k].to_string()).collect()
    }

    #[test]
    fn more_of_its_own_channel_keeps_a_red_red() {
        let t = table();
        let set = possible_classes(&t, &WhiteBalanceGains::identity(), [255, 40, 35]).unwrap();
        assert_eq!(names(&t, set), ["red"]);
        // Blue clipped on a green: greener or bluer, never red or yellow.
        let set = possible_classes(&t, &WhiteBalanceGains::identity(), [20, 120, 255]);
        assert!(
            !names(&t, set.unwrap())
                .iter()
                .any(|n| n == "red" || n == "yellow")
        );
    }

    #[test]
    fn a_yellow_clipped_in_red_and_green_could_be_orange_yellow_or_green() {
        let t = table();
        let set = possible_classes(&t, &WhiteBalanceGains::identity(), [255, 255, 70]).unwrap();
        let n = names(&t, set);
        for want in ["orange", "yellow", "green"] {
            assert!(n.iter().any(|c| c == want), "{n:?}");
        }
        assert!(!n.iter().any(|c| c == "red"), "{n:?}");
    }

    #[test]
    fn an_orange_clipped_in_red_alone_may_be_red_but_not_yellow() {
        // Hue 26° at the ceiling; twice as much red would take it to 10°.
        let t = table();
        let set = possible_classes(&t, &WhiteBalanceGains::identity(), [255, 130, 30]).unwrap();
        let n = names(&t, set);
        assert!(n.iter().any(|c| c == "orange"), "{n:?}");
        assert!(!n.iter().any(|c| c == "yellow" || c == "green"), "{n:?}");
    }

    #[test]
    fn unclipped_and_white_pixels_have_no_range() {
        let t = table();
        let wb = WhiteBalanceGains::identity();
        assert_eq!(possible_classes(&t, &wb, [200, 40, 35]), None);
        assert_eq!(possible_classes(&t, &wb, [255, 255, 255]), None);
    }

    #[test]
    fn the_range_follows_the_white_balance() {
        // A cold light's gains (red ×1.3): the clipped red channel's range starts higher.
        let t = table();
        let wb = WhiteBalanceGains::from_gains([1.3, 1.0, 0.8]);
        let set = possible_classes(&t, &wb, [255, 150, 20]).unwrap();
        let n = names(&t, set);
        assert!(!n.iter().any(|c| c == "yellow"), "{n:?}");
    }
}
