//! Each strategy alone: a painted region handed to it, its verdict read. Nothing is judged
//! here; what a strategy hands back is what the judge would judge next.

use crate::config::BallFilter;
use crate::detect::Detector;
use crate::detections::RejectReason;
use crate::judge::Pass;
use crate::region_color::Frame;
use crate::regions::{Component, Mask, components};
use crate::verdict::{Part, Verdict};
use crate::{VisionConfig, WhiteBalanceGains};

const GRAY: [u8; 3] = [90, 90, 90];

/// A painted frame of 320 × 240 and the detector's regions in it.
struct Painted {
    detector: Detector,
    rgb: Vec<u8>,
    wb: WhiteBalanceGains,
    filter: BallFilter,
}

const W: usize = 320;
const H: usize = 240;

impl Painted {
    fn new(paint: impl Fn(f64, f64) -> Option<[u8; 3]>) -> Painted {
        let detector = Detector::new(VisionConfig::default()).unwrap();
        let filter = detector.config().filter.at_width(W as u32);
        let rgb = (0..H)
            .flat_map(|y| (0..W).map(move |x| (x, y)))
            .flat_map(|(x, y)| paint(x as f64, y as f64).unwrap_or(GRAY))
            .collect();
        Painted {
            detector,
            rgb,
            wb: WhiteBalanceGains::identity(),
            filter,
        }
    }

    fn frame(&self) -> Frame<'_> {
        Frame {
            rgb: &self.rgb,
            width: W,
            height: H,
            wb: &self.wb,
            filter: &self.filter,
        }
    }

    /// The regions as the detector finds them, largest first.
    fn regions(&self) -> Vec<Component> {
        let runs = self.detector.table.bands().runs(&self.rgb, W, &self.wb);
        let noise = self.filter.noise_area_px.max(1);
        let mut regions = components(&runs, noise, |a, b| self.detector.table.joinable(a, b)).0;
        regions.sort_by(|a, b| b.moments.n.total_cmp(&a.moments.n));
        regions
    }

    /// The configured class named `name`.
    fn class(&self, name: &str) -> &crate::ColorClass {
        let classes = &self.detector.config().classes;
        classes.iter().find(|c| c.name.as_str() == name).unwrap()
    }

    /// A colour of `class`'s hue band's middle at saturation `s` and value `v` (0–1).
    fn of_class(&self, class: &str, s: f64, v: f64) -> [u8; 3] {
        let [h0, h1] = self.class(class).hue_deg;
        hsv((h0 + (h1 - h0).rem_euclid(360.0) / 2.0).rem_euclid(360.0), s, v)
    }

    fn floors(&self, class: &str) -> (f64, f64) {
        let c = self.class(class);
        (c.min_saturation, c.min_value)
    }
}

fn hsv(h: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0).rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [r, g, b].map(|u| ((u + v - c) * 255.0).round() as u8)
}

fn inside(x: f64, y: f64, (cx, cy): (f64, f64), r: f64) -> bool {
    (x - cx).powi(2) + (y - cy).powi(2) <= r * r
}

fn near(a: (f64, f64), b: (f64, f64), tolerance: f64) -> bool {
    (a.0 - b.0).hypot(a.1 - b.1) <= tolerance
}

fn judged(verdict: Verdict) -> Vec<(Component, Pass)> {
    let Verdict::Pieces(parts) = verdict else {
        panic!("no pieces");
    };
    parts
        .into_iter()
        .filter_map(|p| match p {
            Part::Judge(region, pass) => Some((region, pass)),
            _ => None,
        })
        .collect()
}

fn why() -> RejectReason {
    RejectReason::NotCircular {
        circularity: 0.5,
        min: 0.74,
    }
}

#[test]
fn growing_takes_a_lit_half_into_its_dark_one() {
    const CENTER: (f64, f64) = (120.0, 110.0);
    let probe = Painted::new(|_, _| None);
    let (_, min_value) = probe.floors("green");
    // The dark half misses the value floor and passes half of it.
    let (lit, dark) = (
        probe.of_class("green", 0.7, 0.6),
        probe.of_class("green", 0.7, 0.75 * min_value),
    );
    let painted =
        Painted::new(|x, y| inside(x, y, CENTER, 24.0).then_some(if x < CENTER.0 { lit } else { dark }));
    let regions = painted.regions();
    let [half] = regions.as_slice() else {
        panic!("{} regions", regions.len());
    };
    let grown = judged(painted.detector.grow(&painted.frame(), half, &why()));
    let [(region, Pass::Grown)] = grown.as_slice() else {
        panic!("grown: {}", grown.len());
    };
    assert!(
        region.moments.n > 1.8 * half.moments.n,
        "{} from {}",
        region.moments.n,
        half.moments.n
    );
    assert!(
        near(region.moments.centroid(), CENTER, 1.5),
        "{:?}",
        region.moments.centroid()
    );

    // A cable's piece is no lit half: the reason it came with is given back.
    let strip =
        Painted::new(|x, y| ((100.0..104.0).contains(&x) && (40.0..120.0).contains(&y)).then_some(lit));
    let regions = strip.regions();
    match strip.detector.grow(&strip.frame(), &regions[0], &why()) {
        Verdict::Rejected(back) => assert_eq!(back, why()),
        _ => panic!("a strip grown"),
    }
}

#[test]
fn carving_cuts_touching_balls_into_discs() {
    const CENTERS: [(f64, f64); 2] = [(100.0, 120.0), (138.0, 120.0)];
    let probe = Painted::new(|_, _| None);
    let red = probe.of_class("red", 0.85, 0.8);
    let painted = Painted::new(|x, y| CENTERS.iter().any(|&c| inside(x, y, c, 20.0)).then_some(red));
    let regions = painted.regions();
    let [pair] = regions.as_slice() else {
        panic!("{} regions", regions.len());
    };
    let smooth = Mask::of(pair).smoothed();
    let parts = painted.detector.pieces(&painted.filter, &smooth).expect("pieces");
    let Verdict::Pieces(carved) = painted.detector.carve(&painted.frame(), pair, parts, &why()) else {
        panic!("not carved");
    };
    let balls: Vec<(f64, f64)> = carved
        .iter()
        .filter_map(|p| match p {
            Part::Ball(candidate) => Some((candidate.ball.pixel[0], candidate.ball.pixel[1])),
            _ => None,
        })
        .collect();
    assert_eq!(balls.len(), 2, "{balls:?}");
    for center in CENTERS {
        assert!(
            balls.iter().any(|&b| near(b, center, 2.0)),
            "{center:?} not in {balls:?}"
        );
    }
}

#[test]
fn lifting_finds_the_ball_on_a_table_of_its_hue() {
    const BALL: (f64, f64) = (150.0, 120.0);
    let probe = Painted::new(|_, _| None);
    let (floor, _) = probe.floors("orange");
    let (table, ball) = (
        probe.of_class("orange", floor + 0.15, 0.7),
        probe.of_class("orange", 0.95, 0.8),
    );
    let on_table = |x: f64, y: f64| (40.0..280.0).contains(&x) && (30.0..210.0).contains(&y);
    let painted = Painted::new(|x, y| {
        if inside(x, y, BALL, 22.0) {
            Some(ball)
        } else {
            on_table(x, y).then_some(table)
        }
    });
    let regions = painted.regions();
    let too_large = RejectReason::TooLarge {
        area_px: regions[0].moments.n,
        max_px: 5000.0,
    };
    let lifted = judged(painted.detector.lift(&painted.frame(), &regions[0], &too_large));
    assert!(
        lifted
            .iter()
            .any(|(piece, pass)| *pass == Pass::Lifted && near(piece.moments.centroid(), BALL, 2.0)),
        "{:?}",
        lifted
            .iter()
            .map(|(p, _)| p.moments.centroid())
            .collect::<Vec<_>>()
    );

    // A bare table has no more saturated part: the reason is given back.
    let bare = Painted::new(|x, y| on_table(x, y).then_some(table));
    match bare.detector.lift(&bare.frame(), &bare.regions()[0], &too_large) {
        Verdict::Rejected(back) => assert_eq!(back, too_large),
        _ => panic!("a bare table lifted"),
    }
}

#[test]
fn joining_closes_a_ball_a_cable_parts() {
    const CENTER: (f64, f64) = (150.0, 120.0);
    let probe = Painted::new(|_, _| None);
    let yellow = probe.of_class("yellow", 0.85, 0.8);
    let cable = |x: f64| (147.0..153.0).contains(&x);
    let painted = Painted::new(|x, y| (inside(x, y, CENTER, 24.0) && !cable(x)).then_some(yellow));
    let regions = painted.regions();
    let [a, b] = regions.as_slice() else {
        panic!("{} regions", regions.len());
    };
    let whole = painted.detector.close(&painted.frame(), a, b).expect("closed");
    let disc = std::f64::consts::PI * 24.0 * 24.0;
    assert!(
        (0.9 * disc..1.1 * disc).contains(&whole.moments.n),
        "{}",
        whole.moments.n
    );
    assert!(
        near(whole.moments.centroid(), CENTER, 1.0),
        "{:?}",
        whole.moments.centroid()
    );

    // Two halves far apart close into nothing.
    let apart = Painted::new(|x, y| {
        ((inside(x, y, (60.0, 120.0), 24.0) && x < 57.0) || (inside(x, y, (240.0, 120.0), 24.0) && x > 243.0))
            .then_some(yellow)
    });
    let regions = apart.regions();
    assert_eq!(regions.len(), 2);
    assert!(
        apart
            .detector
            .close(&apart.frame(), &regions[0], &regions[1])
            .is_none()
    );
}
