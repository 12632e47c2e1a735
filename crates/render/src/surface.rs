//! What the table is made of, and the flat and glowing things lying on it that are no balls:
//! mats, drilled holes, lit LEDs, a screwdriver. The course's benches differ in all of these,
//! and each has fooled a detector tuned on the lab's own.

use nalgebra::Vector3;

use crate::scene::Capsule;

/// What a table (or a mat lying on the board) is made of.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Surface {
    /// The lab's grey-brown bench: not saturated enough to pass for a ball's colour.
    #[default]
    Bench,
    /// Cork: warm orange-brown in flecks, in orange's and red's hues (measured on the cork
    /// bench's frame before white balance: hue 10–23°, saturation 0.43–0.45).
    Cork,
    /// Light wood: yellow-brown with grain along one axis (hue ≈ 36°, saturation 0.3–0.45 in the
    /// wood bench's frame).
    Wood,
    /// White laminate, brighter than the board's paper.
    White,
}

impl Surface {
    /// Every surface, in order.
    pub const ALL: [Surface; 4] = [Surface::Bench, Surface::Cork, Surface::Wood, Surface::White];

    /// Its name (`bench`, `cork`, `wood`, `white`).
    pub fn name(self) -> &'static str {
        match self {
            Surface::Bench => "bench",
            Surface::Cork => "cork",
            Surface::Wood => "wood",
            Surface::White => "white",
        }
    }

    /// Its brightest albedo in any channel, texture included.
    pub fn brightest(self) -> f64 {
        match self {
            Surface::Bench => 0.34,
            Surface::Cork => 0.56 * 1.22,
            Surface::Wood => 0.74 * 1.12,
            Surface::White => 0.93 * 1.015,
        }
    }

    /// Its albedo at table point (`x`, `y`) (mm): each has a texture of its own, fixed to the
    /// table so that it does not flicker from frame to frame.
    pub fn albedo(self, x: f64, y: f64) -> [f32; 3] {
        match self {
            Surface::Bench => [0.34, 0.31, 0.28],
            Surface::Cork => {
                // Granules of about a millimetre, a few of them dark (irregular blobs: the lows
                // of a finer noise).
                let grain = 1.0
                    + 0.30 * (value_noise(x, y, 1.3, 1) - 0.5)
                    + 0.14 * (value_noise(x, y, 0.45, 2) - 0.5);
                let fleck = if value_noise(x, y, 0.9, 3) < 0.22 {
                    0.62
                } else {
                    1.0
                };
                let k = (grain * fleck) as f32;
                [0.56 * k, 0.37 * k, 0.28 * k]
            }
            Surface::Wood => {
                // Growth rings: bands across y a few millimetres apart, wavering along x.
                let waver = 4.0 * value_noise(x, y, 30.0, 4);
                let rings = (((y + waver) / 6.0) * std::f64::consts::TAU).sin();
                let k = (1.0 + 0.09 * rings + 0.06 * (value_noise(x, y, 9.0, 5) - 0.5)) as f32;
                [0.74 * k, 0.60 * k, 0.43 * k]
            }
            Surface::White => {
                let k = (1.0 + 0.03 * (value_noise(x, y, 2.0, 6) - 0.5)) as f32;
                [0.93 * k, 0.93 * k, 0.91 * k]
            }
        }
    }
}

/// Something on the table that is no ball.
#[derive(Debug, Clone, PartialEq)]
pub enum Prop {
    /// A flat mat of `surface` from `min` to `max` (robot x, y; mm), lying on the board.
    Mat {
        /// What it is made of.
        surface: Surface,
        /// One corner (mm).
        min: [f64; 2],
        /// The opposite corner (mm).
        max: [f64; 2],
    },
    /// A hole drilled through the plate: what lies below shows through it, in shade.
    Hole {
        /// Centre on the table (robot x, y; mm).
        center: [f64; 2],
        /// Radius (mm).
        radius: f64,
        /// What shows through it (the cork bench's plate lies on cork).
        below: Surface,
    },
    /// A lit LED: a small dome that glows the same all over, brighter than anything it lights
    /// (its emission clips the sensor), with the lens's bloom around it.
    Led {
        /// Centre of the dome (robot frame, mm).
        center: Vector3<f64>,
        /// Radius (mm).
        radius: f64,
        /// Emitted light per channel (1 is as bright as a white surface under the lamp).
        emission: [f32; 3],
    },
    /// A rod lying on the table: a tool's handle or shaft.
    Rod(Capsule),
}

impl Prop {
    /// A cable's radius (mm): a bench's USB or servo lead.
    pub const CABLE_RADIUS_MM: f64 = 2.0;

    /// A screwdriver lying on the table with its handle's middle at `at` (mm), pointing along
    /// `angle` (rad): a red handle and a steel shaft.
    pub fn screwdriver(at: [f64; 2], angle: f64) -> [Prop; 2] {
        let dir = Vector3::new(angle.cos(), angle.sin(), 0.0);
        let handle = (7.0, 30.0);
        let centre = Vector3::new(at[0], at[1], handle.0);
        let shaft_r = 2.2;
        let shaft_start = centre + dir * (handle.1 + handle.0);
        let drop = Vector3::new(0.0, 0.0, shaft_r - handle.0);
        [
            Prop::Rod(Capsule {
                a: centre - dir * handle.1,
                b: centre + dir * handle.1,
                radius: handle.0,
                rgb: [175, 30, 28],
            }),
            Prop::Rod(Capsule {
                a: shaft_start + drop,
                b: shaft_start + drop + dir * 55.0,
                radius: shaft_r,
                rgb: [150, 152, 158],
            }),
        ]
    }

    /// A black cable draped over a ball lying at `ball` (table point, mm) of `ball_radius`:
    /// across its top `offset` mm from its centre, along `angle` (rad), and down to the table on
    /// either side, as a bench's USB or servo cable lies over whatever it crosses. The camera
    /// sees the ball parted in two by it.
    pub fn cable_over(ball: [f64; 2], ball_radius: f64, offset: f64, angle: f64) -> [Prop; 3] {
        let (dir, side) = (
            Vector3::new(angle.cos(), angle.sin(), 0.0),
            Vector3::new(-angle.sin(), angle.cos(), 0.0),
        );
        let top = Vector3::new(ball[0], ball[1], 0.0) + side * offset;
        // Resting on the ball where it is highest beneath the cable (the cable's axis a ball's
        // radius plus its own from the ball's centre), then down to the table.
        let height = ball_radius
            + ((ball_radius + Prop::CABLE_RADIUS_MM).powi(2) - offset * offset)
                .max(0.0)
                .sqrt();
        let over = |t: f64| top + dir * t + Vector3::new(0.0, 0.0, height);
        let down = |t: f64| top + dir * t + Vector3::new(0.0, 0.0, Prop::CABLE_RADIUS_MM);
        let cable = |a, b| {
            Prop::Rod(Capsule {
                a,
                b,
                radius: Prop::CABLE_RADIUS_MM,
                rgb: [26, 26, 29],
            })
        };
        let span = ball_radius * 0.8;
        let reach = ball_radius + 3.0 * height;
        [
            cable(down(-reach), over(-span)),
            cable(over(-span), over(span)),
            cable(over(span), down(reach)),
        ]
    }

    /// The box it covers on the table (robot x, y; mm) when it lies flat on it (a mat, a hole);
    /// `None` for what stands up from it.
    pub(crate) fn footprint(&self) -> Option<([f64; 2], [f64; 2])> {
        match self {
            Prop::Mat { min, max, .. } => Some((*min, *max)),
            Prop::Hole {
                center: c, radius: r, ..
            } => Some(([c[0] - r, c[1] - r], [c[0] + r, c[1] + r])),
            Prop::Led { .. } | Prop::Rod(_) => None,
        }
    }

    /// A flat prop's albedo at table point (`x`, `y`) (mm), `None` where it does not cover it.
    pub(crate) fn flat_albedo(&self, x: f64, y: f64) -> Option<[f32; 3]> {
        match self {
            Prop::Mat { surface, min, max } => ((min[0]..=max[0]).contains(&x)
                && (min[1]..=max[1]).contains(&y))
            .then(|| surface.albedo(x, y)),
            Prop::Hole {
                center,
                radius,
                below,
            } => {
                let off = (x - center[0]).hypot(y - center[1]) / radius;
                // What lies below, in the bore's shade, its wall darker still.
                let shade = if off > 0.8 { 0.25 } else { 0.55 };
                (off < 1.0).then(|| below.albedo(x, y).map(|c| c * shade))
            }
            Prop::Led { .. } | Prop::Rod(_) => None,
        }
    }

    /// Whether it stands clear of a disc at table point `p` of `radius` (mm), with 3 mm to spare.
    pub fn clear_of(&self, p: [f64; 2], radius: f64) -> bool {
        let gap = radius + 3.0;
        let far = |c: [f64; 2], r: f64| (c[0] - p[0]).hypot(c[1] - p[1]) >= r + gap;
        match self {
            Prop::Mat { .. } => true,
            Prop::Hole { center, radius, .. } => far(*center, *radius),
            Prop::Led { center, radius, .. } => far([center.x, center.y], *radius),
            Prop::Rod(c) => {
                let (a, b) = (c.a.xy(), c.b.xy());
                let ab = b - a;
                let t =
                    ((nalgebra::Vector2::from(p) - a).dot(&ab) / ab.norm_squared().max(1e-9)).clamp(0.0, 1.0);
                let q = a + ab * t;
                far([q.x, q.y], c.radius)
            }
        }
    }
}

fn hash(i: i64, j: i64, salt: u64) -> f64 {
    let mut h = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
        ^ salt.wrapping_mul(0x1656_67b1_9e37_79f9);
    h ^= h >> 31;
    h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h ^= h >> 29;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1) with features `cell` mm across: the cells' hashes blended.
fn value_noise(x: f64, y: f64, cell: f64, salt: u64) -> f64 {
    let (u, v) = (x / cell, y / cell);
    let (i, j) = (u.floor(), v.floor());
    let smooth = |t: f64| t * t * (3.0 - 2.0 * t);
    let (fu, fv) = (smooth(u - i), smooth(v - j));
    let (i, j) = (i as i64, j as i64);
    let top = hash(i, j, salt) * (1.0 - fu) + hash(i + 1, j, salt) * fu;
    let bottom = hash(i, j + 1, salt) * (1.0 - fu) + hash(i + 1, j + 1, salt) * fu;
    top * (1.0 - fv) + bottom * fv
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hue (degrees) and saturation of an albedo.
    fn hue_sat(c: [f32; 3]) -> (f64, f64) {
        let [r, g, b] = c.map(f64::from);
        let (max, min) = (r.max(g).max(b), r.min(g).min(b));
        let d = max - min;
        let h = if d == 0.0 {
            0.0
        } else if max == r {
            60.0 * ((g - b) / d).rem_euclid(6.0)
        } else if max == g {
            60.0 * ((b - r) / d + 2.0)
        } else {
            60.0 * ((r - g) / d + 4.0)
        };
        (h, d / max)
    }

    #[test]
    fn the_tables_have_the_hues_measured_on_the_benches() {
        let mean = |s: Surface| {
            let mut acc = [0.0f32; 3];
            for k in 0..400 {
                let c = s.albedo(k as f64 * 0.37, (k * 7 % 50) as f64 * 1.1);
                (0..3).for_each(|i| acc[i] += c[i] / 400.0);
            }
            acc
        };
        let (h, s) = hue_sat(mean(Surface::Cork));
        assert!(
            (15.0..25.0).contains(&h) && (0.4..0.55).contains(&s),
            "cork {h} {s}"
        );
        let (h, s) = hue_sat(mean(Surface::Wood));
        assert!(
            (28.0..40.0).contains(&h) && (0.3..0.5).contains(&s),
            "wood {h} {s}"
        );
        let (_, s) = hue_sat(mean(Surface::White));
        assert!(s < 0.05, "white {s}");
        for surface in Surface::ALL {
            let brightest = (0..4000)
                .flat_map(|k| surface.albedo(k as f64 * 0.13, (k * 31 % 997) as f64 * 0.21))
                .fold(0.0f32, f32::max);
            assert!(
                f64::from(brightest) <= surface.brightest() + 1e-6,
                "{surface:?} {brightest}"
            );
        }
    }

    #[test]
    fn cork_is_grainy_and_wood_has_rings_and_neither_flickers() {
        let spread = |s: Surface, along: fn(f64) -> [f64; 2]| {
            let v: Vec<f64> = (0..200)
                .map(|k| {
                    let [x, y] = along(k as f64 * 0.5);
                    f64::from(s.albedo(x, y)[0])
                })
                .collect();
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt() / m
        };
        assert!(spread(Surface::Cork, |t| [t, 3.0]) > 0.05);
        // Wood's rings run across y: along x its shade varies far less than across it.
        let (across, along) = (
            spread(Surface::Wood, |t| [3.0, t]),
            spread(Surface::Wood, |t| [t, 3.0]),
        );
        assert!(across > 1.5 * along, "{across} {along}");
        assert_eq!(Surface::Cork.albedo(12.3, -4.5), Surface::Cork.albedo(12.3, -4.5));
    }

    #[test]
    fn a_cable_lies_over_its_ball_and_down_to_the_table_on_both_sides() {
        // A ball of radius 12 at (100, 0), the cable 3 mm off its centre, along x.
        let (ball, r) = (Vector3::new(100.0, 0.0, 12.0), 12.0);
        let rods = Prop::cable_over([100.0, 0.0], r, 3.0, 0.0).map(|p| match p {
            Prop::Rod(c) => c,
            other => panic!("a cable is rods: {other:?}"),
        });
        // Joined end to end, both ends on the table.
        assert_eq!((rods[0].b, rods[1].b), (rods[1].a, rods[2].a));
        assert_eq!((rods[0].a.z, rods[2].b.z), (rods[0].radius, rods[2].radius));
        // Over the ball: every point of the middle rod clear of the ball's surface, and the rod
        // crossing the ball's top view (3 mm from its centre).
        let over = &rods[1];
        for k in 0..=10 {
            let p = over.a + (over.b - over.a) * (k as f64 / 10.0);
            assert!((p - ball).norm() >= r + over.radius - 1e-9, "{p:?}");
        }
        assert!((over.a.y - 3.0).abs() < 1e-9 && over.a.x < 100.0 && over.b.x > 100.0);
        assert!(!Prop::cable_over([100.0, 0.0], r, 3.0, 0.0)[1].clear_of([100.0, 0.0], r));
    }

    #[test]
    fn a_screwdrivers_shaft_runs_on_from_its_handle_and_props_keep_their_distance() {
        let [handle, shaft] = Prop::screwdriver([100.0, 0.0], 0.0);
        let (Prop::Rod(h), Prop::Rod(s)) = (&handle, &shaft) else {
            panic!("rods");
        };
        assert_eq!((h.a.x, h.b.x), (70.0, 130.0));
        assert!((s.a.x - 137.0).abs() < 1e-9 && (s.b.x - 192.0).abs() < 1e-9);
        assert_eq!(s.a.z, s.radius);
        assert!(!handle.clear_of([100.0, 10.0], 1.0));
        assert!(handle.clear_of([100.0, 11.5], 1.0));
        assert!(!handle.clear_of([60.0, 0.0], 1.0) && handle.clear_of([59.0, 0.0], 1.0));
        let hole = Prop::Hole {
            center: [0.0, 0.0],
            radius: 5.0,
            below: Surface::Cork,
        };
        assert!(!hole.clear_of([10.0, 0.0], 2.5) && hole.clear_of([10.5, 0.0], 2.5));
    }
}
