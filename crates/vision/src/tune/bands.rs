//! Tuned bands put beside the configured ones: widened, never narrowed, where a ball was measured
//! inside its band; moved where it was measured outside; the non-targets cut back around them.

use super::TunedClass;
use crate::config::{ColorClass, VisionConfig};

/// Whether `hue` lies in the band from `band[0]` counter-clockwise to `band[1]`.
pub(super) fn in_band(hue: f64, band: [f64; 2]) -> bool {
    (hue - band[0]).rem_euclid(360.0) <= (band[1] - band[0]).rem_euclid(360.0)
}

/// The tuned classes made to widen `base`'s, never narrow them: a class whose ball was measured
/// inside its configured band, or that the detector found in its colour, keeps that band, grown towards the tuned one as far as no other
/// class's band is entered, and the lower of each floor (the scenes the configured classes
/// found are still found). A ball measured outside its configured band is the frame's evidence
/// that the band is wrong for this camera: that class takes the tuned band, and the others give
/// way to it. A class the configuration lacks is taken as tuned.
pub fn widened(tuned: Vec<TunedClass>, base: &VisionConfig) -> Vec<TunedClass> {
    let configured = |t: &TunedClass| base.classes.iter().find(|c| c.name == t.class.name);
    // Each class's band as it ends up, before growing: the configured one, or the tuned one.
    let keep: Vec<Option<&ColorClass>> = tuned
        .iter()
        .map(|t| configured(t).filter(|c| t.detected || in_band(t.hue_deg, c.hue_deg)))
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
        if let (Some(c), true) = (keep[k], t.detected) {
            // Found as it is: nothing to tune (bar what a moved band took from it).
            t.class = ColorClass {
                hue_deg: bands[k],
                ..c.clone()
            };
            t.was_hue_deg = (bands[k] != c.hue_deg).then_some(c.hue_deg);
            out.push(t);
            continue;
        }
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
pub(super) fn give_way(mut band: [f64; 2], own_hue: f64, other: [f64; 2]) -> [f64; 2] {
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

/// The classes a tuning leaves: the `tuned` ones, then those of `base` it did not tune (colours
/// not asked for, a pink ball recognised only to be rejected), each cut back where a tuned band
/// now lies, and left out when nothing of it is left.
pub fn with_untuned(tuned: Vec<ColorClass>, base: &VisionConfig) -> Vec<ColorClass> {
    let bands: Vec<[f64; 2]> = tuned.iter().map(|c| c.hue_deg).collect();
    let mut out = tuned;
    for class in &base.classes {
        if out.iter().any(|c| c.name == class.name) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ColorClass;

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
            detected: false,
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
        let out = with_untuned(tuned.clone(), &base);
        let kept = out.iter().find(|c| c.name == pink.name).unwrap();
        assert_eq!(kept.hue_deg, [pink.hue_deg[0], 329.9]);
        assert!(!kept.target);
        let mut v = base.clone();
        v.classes = out;
        assert!(crate::Detector::new(v).is_ok());
        // A tuned band over all of it leaves it out.
        tuned[0].hue_deg = [290.0, 15.0];
        let out = with_untuned(tuned, &base);
        assert!(out.iter().all(|c| c.name != pink.name), "{out:?}");
    }

    #[test]
    fn colours_not_tuned_keep_their_classes_around_the_tuned_ones() {
        // Yellow alone tuned, down into orange's band: red, orange and green stay, orange cut
        // back below yellow's new start.
        let base = VisionConfig::default();
        let mut yellow = base.classes.iter().find(|c| c.name == "yellow").unwrap().clone();
        yellow.hue_deg = [33.0, 59.0];
        let out = with_untuned(vec![yellow], &base);
        let names: Vec<&str> = out.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["yellow", "red", "orange", "green", "pink"]);
        assert_eq!(out[2].hue_deg, [17.0, 32.9]);
        let mut v = base.clone();
        v.classes = out;
        assert!(crate::Detector::new(v).is_ok());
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
