//! Stage 2: the ring test that keeps true X-corners and gives their two edge directions.

use nalgebra::Vector2;

use super::CornerParams;
use super::planes::Coarse;

/// The ring test: four crossings in two opposite pairs; returns the two edge directions.
pub(super) fn ring(img: &Coarse, p: Vector2<f64>, params: &CornerParams) -> Option<[Vector2<f64>; 2]> {
    const N: usize = 48;
    // Unit circle directions, computed once: trigonometry per sample would dominate the test.
    static CIRCLE: std::sync::OnceLock<[(f64, f64); N]> = std::sync::OnceLock::new();
    let circle = CIRCLE.get_or_init(|| {
        std::array::from_fn(|k| {
            let a = k as f64 * std::f64::consts::TAU / N as f64;
            (a.cos(), a.sin())
        })
    });
    // The circle in the coarse plane's own coordinates, tested against its bounds once.
    let plane = &img.plane;
    let (bx, by) = img.in_plane(p.x, p.y);
    let r = params.ring_radius as f64 / img.scale;
    if bx - r < 0.0 || by - r < 0.0 || bx + r >= (plane.w - 1) as f64 || by + r >= (plane.h - 1) as f64 {
        return None;
    }
    let v: [f32; N] = std::array::from_fn(|k| {
        let (c, sn) = circle[k];
        plane.sample_inside((bx + r * c) as f32, (by + r * sn) as f32)
    });
    let (min, max) = v
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    if max - min < params.min_contrast {
        return None;
    }
    let mid = (min + max) / 2.0;
    let mut crossings = [0.0f32; 4];
    let mut found = 0;
    for k in 0..N {
        let (a, b) = (v[k] - mid, v[(k + 1) % N] - mid);
        if (a < 0.0) != (b < 0.0) {
            if found == 4 {
                return None;
            }
            let frac = a / (a - b);
            crossings[found] = (k as f32 + frac) * std::f32::consts::TAU / N as f32;
            found += 1;
        }
    }
    if found != 4 {
        return None;
    }
    // Both sectors of each colour must be substantial (an X, not a T or a blob edge).
    let widths: [f32; 4] =
        std::array::from_fn(|k| (crossings[(k + 1) % 4] - crossings[k]).rem_euclid(std::f32::consts::TAU));
    if widths.iter().any(|&w| w < 0.35) {
        return None;
    }
    let pi = std::f32::consts::PI;
    let opposite = |a: f32, b: f32| ((b - a).rem_euclid(std::f32::consts::TAU) - pi).abs();
    if opposite(crossings[0], crossings[2]) > 0.6 || opposite(crossings[1], crossings[3]) > 0.6 {
        return None;
    }
    let dir = |a: f32, b: f32| {
        // Average of direction a and the reverse of direction b.
        let (x, y) = (a.cos() - b.cos(), a.sin() - b.sin());
        Vector2::new(x as f64, y as f64).normalize()
    };
    Some([dir(crossings[0], crossings[2]), dir(crossings[1], crossings[3])])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corners::fixture::view;
    use crate::corners::saddles::coarse_stage;

    #[test]
    fn the_ring_test_passes_x_corners_with_their_edges_and_fails_elsewhere() {
        let (img, truth) = view();
        let params = CornerParams::default();
        let (coarse, _) = coarse_stage(&img, &params);
        // The board is turned 0.1 rad: its edges run along (cos, sin) and (−sin, cos) of it.
        let axes = [
            Vector2::new(0.1f64.cos(), 0.1f64.sin()),
            Vector2::new(-0.1f64.sin(), 0.1f64.cos()),
        ];
        for (index, p) in &truth {
            let edges = ring(&coarse, *p, &params).unwrap_or_else(|| panic!("corner {index:?} fails"));
            for e in edges {
                let best = axes.iter().map(|a| e.dot(a).abs()).fold(0.0, f64::max);
                assert!(best > 0.98, "corner {index:?}: edge {e:?} off the board's axes");
            }
        }
        // The middle of a square, and the middle of an edge between two squares.
        let at = |i, j| truth.iter().find(|(k, _)| *k == (i, j)).unwrap().1;
        let square = (at(2, 1) + at(3, 1) + at(2, 2) + at(3, 2)) / 4.0;
        for p in [square, (at(2, 1) + at(3, 1)) / 2.0] {
            assert!(ring(&coarse, p, &params).is_none(), "{p:?} is no corner");
        }
    }
}
