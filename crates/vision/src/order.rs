//! A ball's colour read against the frame's other balls. Cameras render the warm hues
//! differently: one reads an orange ball at 10°, where the course's webcam reads a red one, and
//! a yellow ball at 40°, where another reads orange. No fixed band edges hold for both. Within one
//! frame, though, the balls keep their order round the hue circle (red < orange < yellow <
//! green), and balls of different colours stand well apart. So when the bands give two balls far
//! apart in hue one colour, the frame's balls are given, in hue order, the classes whose bands
//! lie nearest their hues, a class apart wherever their hues are.

use crate::color::ClassTable;
use crate::detections::{Ball, Rejected};
use crate::shape::UNDERSIZED;

/// Two balls of one frame whose hues are this far apart are of different colours: balls of one
/// colour under one frame's light read within a few degrees of each other (the two dark greens
/// of one real frame: 9°), the nearest different colours of the real frames 14° apart (a red
/// and an orange ball on a dim cork table).
pub const DISTINCT_DEG: f64 = 12.0;

/// The farthest (degrees) a ball's hue may lie outside the band of the class the order gives it:
/// the order moves a colour across its neighbour's edge, not round the circle.
pub const MOVE_DEG: f64 = 15.0;

/// Give `balls` (all of target classes, as coloured by their votes) the classes of their hue
/// order when the votes put two balls [`DISTINCT_DEG`] apart in one class and an order exists
/// that parts them; each ball so recoloured is marked `color_from_frame`.
pub(crate) fn recolor_by_order(table: &ClassTable, balls: &mut [Ball]) {
    let Some(chain) = Chain::of(table) else { return };
    let mut order: Vec<usize> = (0..balls.len())
        .filter(|&i| balls[i].hue_deg.is_finite())
        .collect();
    order.sort_by(|&a, &b| {
        chain
            .unwrap(balls[a].hue_deg)
            .total_cmp(&chain.unwrap(balls[b].hue_deg))
    });
    let hues: Vec<f64> = order.iter().map(|&i| chain.unwrap(balls[i].hue_deg)).collect();
    let apart = |k: usize| hues[k] - hues[k - 1] >= DISTINCT_DEG;
    // Only a conflict is resolved: the votes stand wherever they already part such balls.
    let conflict = (0..order.len()).any(|a| {
        (a + 1..order.len())
            .any(|b| balls[order[a]].class == balls[order[b]].class && hues[b] - hues[a] >= DISTINCT_DEG)
    });
    if !conflict {
        return;
    }
    // Least total distance of the hues from their classes' bands, classes non-decreasing along
    // the order and increasing across each step of DISTINCT_DEG (a few balls, a few classes:
    // the table is tiny).
    let m = chain.classes.len();
    let cost = |k: usize, c: usize| {
        let d = chain.distance(hues[k], c);
        // A ball keeps its own class when the order allows it.
        let own = if chain.classes[c] == balls[order[k]].class {
            0.0
        } else {
            1e-6
        };
        if d <= MOVE_DEG { d + own } else { f64::INFINITY }
    };
    let mut best = vec![vec![f64::INFINITY; m]; hues.len()];
    let mut from = vec![vec![0usize; m]; hues.len()];
    for c in 0..m {
        best[0][c] = cost(0, c);
    }
    for k in 1..hues.len() {
        let (mut low, mut at) = (f64::INFINITY, 0);
        for c in 0..m {
            // The best predecessor among classes below c (and c itself when not apart).
            if !apart(k) && best[k - 1][c] < low {
                (low, at) = (best[k - 1][c], c);
            }
            best[k][c] = low + cost(k, c);
            from[k][c] = at;
            if apart(k) && best[k - 1][c] < low {
                (low, at) = (best[k - 1][c], c);
            }
        }
    }
    // A conflict needs two balls: the table has a last row.
    let last = &best[hues.len() - 1];
    let (mut c, total) = (0..m).fold(
        (0, f64::INFINITY),
        |b, c| if last[c] < b.1 { (c, last[c]) } else { b },
    );
    if !total.is_finite() {
        return;
    }
    for k in (0..hues.len()).rev() {
        let ball = &mut balls[order[k]];
        let class = chain.classes[c];
        if ball.class != class {
            ball.class = class;
            ball.color = table.names()[class].clone();
            ball.color_from_frame = true;
        }
        c = from[k][c];
    }
}

/// A ball whose votes could not decide between two classes (rejected as
/// [`RejectReason::AmbiguousColor`](crate::RejectReason)), kept for the frame's other balls to
/// decide.
pub(crate) struct Undecided {
    pub ball: Ball,
    pub rejected: Rejected,
    /// Its two leading classes.
    pub candidates: [usize; 2],
}

/// Decide each of `undecided` where the frame's other balls force it: balls of different colours
/// stand [`DISTINCT_DEG`] apart and keep their hue order, so a ball of the lower of its two
/// neighbouring candidates that far below its hue makes it the upper one, and a ball of the upper
/// that far above it, the lower (the cork bench's yellow ball, 56 % yellow and 37 % orange once
/// blurred, about 30° above its orange one). The balls that decide are the frame's as coloured
/// (by their votes, or by [`recolor_by_order`]: the cork's orange ball votes red at 10°, 14°
/// above its red one), and of a size with it ([`UNDERSIZED`] of each other at least). Each so
/// decided leaves `rejected` for `balls`, marked `color_from_frame`; where nothing forces it, or
/// both do, it stays rejected. Whether any was decided.
pub(crate) fn decide_by_order(
    table: &ClassTable,
    balls: &mut Vec<Ball>,
    rejected: &mut Vec<Rejected>,
    undecided: Vec<Undecided>,
) -> bool {
    let Some(chain) = Chain::of(table) else {
        return false;
    };
    let coloured: Vec<(usize, f64, f64)> = balls
        .iter()
        .filter(|b| b.hue_deg.is_finite())
        .map(|b| (b.class, chain.unwrap(b.hue_deg), b.radius_px))
        .collect();
    let before = balls.len();
    for Undecided {
        mut ball,
        rejected: rejection,
        candidates,
    } in undecided
    {
        let at = candidates.map(|k| chain.classes.iter().position(|&c| c == k));
        let ([Some(a), Some(b)], true) = (at, ball.hue_deg.is_finite()) else {
            continue;
        };
        if a.abs_diff(b) != 1 {
            continue;
        }
        let (low, high) = (chain.classes[a.min(b)], chain.classes[a.max(b)]);
        let hue = chain.unwrap(ball.hue_deg);
        // Only a ball of the kit's size tells (a drilled hole showing the cork is half one).
        let r = ball.radius_px;
        let kin = |b: f64| b * UNDERSIZED <= r && r * UNDERSIZED <= b;
        let below = coloured
            .iter()
            .any(|&(k, h, b)| k == low && h <= hue - DISTINCT_DEG && kin(b));
        let above = coloured
            .iter()
            .any(|&(k, h, b)| k == high && h >= hue + DISTINCT_DEG && kin(b));
        let class = match (below, above) {
            (true, false) => high,
            (false, true) => low,
            _ => continue,
        };
        // Its rejection is gone when it was judged apart and dropped (a grown region's).
        let Some(k) = rejected.iter().position(|r| *r == rejection) else {
            continue;
        };
        rejected.remove(k);
        ball.class = class;
        ball.color = table.names()[class].clone();
        ball.color_from_frame = true;
        balls.push(ball);
    }
    balls.len() > before
}

/// The target classes in hue order, the circle cut in the widest stretch no target band covers
/// (between green and red for the course's four).
struct Chain {
    /// Class indices, in order.
    classes: Vec<usize>,
    /// Each class's band, unwrapped from the cut: [from, to] with to ≥ from.
    bands: Vec<[f64; 2]>,
    cut: f64,
}

impl Chain {
    fn of(table: &ClassTable) -> Option<Chain> {
        let mut targets: Vec<(usize, [f64; 2])> = (0..table.names().len())
            .filter(|&k| table.is_target(k))
            .map(|k| (k, table.band(k)))
            .collect();
        if targets.len() < 2 {
            return None;
        }
        targets.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
        // The gap after each band, to the start of the next.
        let n = targets.len();
        let cut = (0..n)
            .map(|k| {
                let end = targets[k].1[1];
                let next = targets[(k + 1) % n].1[0];
                (end, (next - end).rem_euclid(360.0))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(end, gap)| end + gap / 2.0)?;
        let mut chain = Chain {
            classes: Vec::new(),
            bands: Vec::new(),
            cut,
        };
        let mut unwrapped: Vec<(usize, [f64; 2])> = targets
            .iter()
            .map(|&(k, [a, b])| {
                let from = chain.unwrap(a);
                (k, [from, from + (b - a).rem_euclid(360.0)])
            })
            .collect();
        unwrapped.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
        (chain.classes, chain.bands) = unwrapped.into_iter().unzip();
        Some(chain)
    }

    /// A hue as degrees past the cut.
    fn unwrap(&self, hue: f64) -> f64 {
        (hue - self.cut).rem_euclid(360.0)
    }

    /// How far unwrapped hue `u` lies outside the band of chain position `c` (0 inside).
    fn distance(&self, u: f64, c: usize) -> f64 {
        let [a, b] = self.bands[c];
        (a - u).max(u - b).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VisionConfig;

    fn ball(class: usize, hue_deg: f64, table: &ClassTable) -> Ball {
        Ball {
            color: table.names()[class].clone(),
            class,
            pixel: [0.0; 2],
            radius_px: 10.0,
            area_px: 314.0,
            circularity: 1.0,
            bbox: [0; 4],
            major_axis_px: 20.0,
            minor_axis_px: 20.0,
            orientation: 0.0,
            eccentricity: 0.0,
            fill_ratio: 0.78,
            split: false,
            partial: false,
            hue_deg,
            color_scores: Vec::new(),
            color_from_frame: false,
        }
    }

    fn colors(balls: &[Ball]) -> Vec<&str> {
        balls.iter().map(|b| b.color.as_str()).collect()
    }

    #[test]
    fn balls_far_apart_in_one_band_are_parted_in_hue_order() {
        let table = ClassTable::new(&VisionConfig::default().classes).unwrap();
        let class = |name: &str| table.names().iter().position(|n| n == name).unwrap();
        // The dim cork bench: red 356°, orange 10° (in red's band), yellow 40°, two dark greens.
        let mut balls = vec![
            ball(class("red"), 356.5, &table),
            ball(class("red"), 10.5, &table),
            ball(class("yellow"), 40.0, &table),
            ball(class("green"), 145.5, &table),
            ball(class("green"), 154.5, &table),
        ];
        recolor_by_order(&table, &mut balls);
        assert_eq!(colors(&balls), ["red", "orange", "yellow", "green", "green"]);
        assert!(balls[1].color_from_frame && !balls[0].color_from_frame);
        // A camera reading everything warm: red 5°, orange 36° and yellow 53° voted red,
        // yellow, yellow: parted the other way.
        let mut balls = vec![
            ball(class("red"), 5.0, &table),
            ball(class("yellow"), 39.0, &table),
            ball(class("yellow"), 53.0, &table),
        ];
        recolor_by_order(&table, &mut balls);
        assert_eq!(colors(&balls), ["red", "orange", "yellow"]);
    }

    #[test]
    fn an_undecided_ball_is_decided_where_the_frames_balls_force_it() {
        let table = ClassTable::new(&VisionConfig::default().classes).unwrap();
        let class = |name: &str| table.names().iter().position(|n| n == name).unwrap();
        let (orange, yellow) = (class("orange"), class("yellow"));
        let undecided = |hue: f64, candidates: [usize; 2]| {
            let mut ball = ball(yellow, hue, &table);
            ball.pixel = [50.0, 60.0];
            let rejected = Rejected {
                color: table.names()[candidates[0]].clone(),
                pixel: ball.pixel,
                area_px: ball.area_px,
                bbox: ball.bbox,
                why: crate::RejectReason::AmbiguousColor {
                    candidates: Vec::new(),
                },
            };
            (
                Undecided {
                    ball,
                    rejected: rejected.clone(),
                    candidates,
                },
                rejected,
            )
        };
        let decide = |others: Vec<Ball>, hue: f64, candidates: [usize; 2]| {
            let (u, r) = undecided(hue, candidates);
            let (mut balls, mut rejected) = (others, vec![r]);
            let decided = decide_by_order(&table, &mut balls, &mut rejected, vec![u]);
            assert_eq!(decided, rejected.is_empty());
            decided.then(|| balls.pop().unwrap())
        };
        // Between yellow and orange at 40°, an orange ball 30° below: it is yellow.
        let b = decide(vec![ball(orange, 10.0, &table)], 40.0, [yellow, orange]).unwrap();
        assert_eq!((b.color.as_str(), b.color_from_frame), ("yellow", true));
        // A yellow ball 14° above it instead: it is orange.
        let b = decide(vec![ball(yellow, 54.0, &table)], 40.0, [yellow, orange]).unwrap();
        assert_eq!(b.color, "orange");
        // Nothing far enough to tell, both sides at once, or candidates that are not neighbours:
        // it stays rejected.
        assert!(decide(vec![ball(orange, 31.0, &table)], 40.0, [yellow, orange]).is_none());
        assert!(decide(Vec::new(), 40.0, [yellow, orange]).is_none());
        let both = vec![ball(orange, 10.0, &table), ball(yellow, 55.0, &table)];
        assert!(decide(both, 40.0, [yellow, orange]).is_none());
        assert!(decide(vec![ball(orange, 10.0, &table)], 40.0, [yellow, class("red")]).is_none());
        // Nor by a ball of another size: the test balls are r 10, as if a drilled hole beside a
        // ball r 20.
        let mut large = ball(orange, 10.0, &table);
        large.radius_px = 20.0;
        assert!(decide(vec![large], 40.0, [yellow, orange]).is_none());
    }

    #[test]
    fn votes_that_part_the_balls_stand() {
        let table = ClassTable::new(&VisionConfig::default().classes).unwrap();
        let class = |name: &str| table.names().iter().position(|n| n == name).unwrap();
        // Close hues in one class, and classes that already part far hues: nothing moves.
        let mut balls = vec![
            ball(class("red"), 2.0, &table),
            ball(class("red"), 9.0, &table),
            ball(class("orange"), 30.0, &table),
        ];
        recolor_by_order(&table, &mut balls);
        assert_eq!(colors(&balls), ["red", "red", "orange"]);
        assert!(balls.iter().all(|b| !b.color_from_frame));
        // A conflict no order within MOVE_DEG can part (two greens 60° apart) stays as voted.
        let mut balls = vec![
            ball(class("green"), 80.0, &table),
            ball(class("green"), 140.0, &table),
        ];
        recolor_by_order(&table, &mut balls);
        assert_eq!(colors(&balls), ["green", "green"]);
    }
}
