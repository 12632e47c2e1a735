//! Distances to a mask's background, exact in whole pixels squared, and what follows from them:
//! openings and closings by a disc, the deepest any pixel can be. The split's peaks, the lift's
//! openings and the join's closings all ask these; no image crate at hand gives them exactly.

use crate::regions::Mask;

/// Exact squared Euclidean distance to the nearest background pixel (Felzenszwalb–Huttenlocher
/// lower envelope of parabolas, one pass per axis), in whole pixels squared. Written here because
/// the image crates at hand offer only chamfer approximations, whose peaks wander by a pixel on a
/// disc. A pixel with no background in its row or column stretch gets a value beyond any distance
/// in the mask. From the mask's [`column_distances`], which a caller may have wanted first.
fn distance_squared(mask: &Mask, columns: Vec<i16>) -> Vec<u32> {
    let (w, h) = (mask.width, mask.height);
    let inf = u32::try_from(w * w + h * h + 1).unwrap_or(u32::MAX);
    let mut d: Vec<u32> = columns
        .into_iter()
        .map(|v| {
            if v == NO_BACKGROUND {
                inf
            } else {
                (v as u32) * (v as u32)
            }
        })
        .collect();
    // Along the rows, the lower envelope of the columns' parabolas: for each stretch of
    // foreground alone, with the background pixel at either end. A parabola beyond that pixel
    // (of height 0 there) can never be lower inside the stretch, so the cost follows the region's
    // pixels, not its box.
    let mut scratch = Envelope::new(w);
    let mut out = vec![0; w];
    for y in 0..h {
        let (row, set) = (&mut d[y * w..(y + 1) * w], &mask.data[y * w..(y + 1) * w]);
        let mut x = 0;
        while x < w {
            if !set[x] {
                x += 1;
                continue;
            }
            let start = x;
            while x < w && set[x] {
                x += 1;
            }
            let span = start.saturating_sub(1)..(x + 1).min(w);
            let n = span.len();
            scratch.run(&row[span.clone()], &mut out[..n]);
            row[span].copy_from_slice(&out[..n]);
        }
    }
    d
}

/// The exact [`distance_squared`] of `mask` from its [`column_distances`], no pixel deeper than
/// `bound` (see [`deepest_bound`]), whichever way costs less: within the bound's disc (see
/// [`distance_squared_within`]), in 16-bit loops whose cost follows the box's pixels times the
/// bound, or by the lower envelope, whose walk follows the set pixels but branches at each.
pub fn exact_distances(mask: &Mask, columns: Vec<i16>, bound: i16) -> Vec<u32> {
    let limit = i32::from(bound).pow(2);
    let set = mask.data.iter().filter(|&&set| set).count();
    if limit > i32::from(WITHIN_MAX) || mask.data.len() * bound as usize > WITHIN_COST * set {
        return distance_squared(mask, columns);
    }
    within_columns(columns, mask.width, limit as u32)
        .into_iter()
        .map(|d| d as u32)
        .collect()
}

/// What a set pixel costs the lower envelope, in box pixels the bounded distance takes one
/// step of its reach: measured on the cork and light-wood frames' regions, 18 ns a set pixel
/// against 0.15 ns a box pixel and step in SSE2's lanes (a ball-wide box of hundreds of rows goes
/// within, the light-wood frame's 315 × 263 box with a bound of 95 px by the envelope). Twice
/// this gave the same times on both frames.
const WITHIN_COST: usize = 128;

/// The largest `limit` [`distance_squared_within`] takes (a disc of radius 127 px): its sums
/// stay inside 16 bits.
const WITHIN_MAX: i16 = 127 * 127;

/// Whether each pixel of `mask` lies within a disc of `radius` of its background (whole pixels
/// squared: at most ⌊r²⌋; every unset pixel does): what an opening or a closing asks.
pub fn near_background(mask: &Mask, radius: f64) -> Vec<bool> {
    let limit = ((radius * radius) as u32).min(WITHIN_MAX as u32);
    let r2 = limit as i16;
    distance_squared_within(mask, limit)
        .into_iter()
        .map(|d| d <= r2)
        .collect()
}

/// The squared distance to the nearest background pixel where it is at most `limit` (at most
/// [`WITHIN_MAX`], to which a larger one is lowered), exactly as [`distance_squared`] gives it,
/// and a value above `limit` elsewhere: all that a test against a disc of radius √`limit` (an
/// opening, a closing) needs; a mask with no background is beyond every limit. Along a row only
/// the columns within √`limit` can be that near, so each pixel takes the least of those few, in
/// 16-bit loops the compiler vectorises, where the lower envelope walks every stretch.
fn distance_squared_within(mask: &Mask, limit: u32) -> Vec<i16> {
    within_columns(column_distances(mask), mask.width, limit)
}

/// [`distance_squared_within`] from the mask's [`column_distances`] (a row `w` wide).
fn within_columns(mut columns: Vec<i16>, w: usize, limit: u32) -> Vec<i16> {
    let w = w.max(1);
    let limit = limit.min(WITHIN_MAX as u32) as i16;
    let beyond = limit + 1;
    // A column distance of 256 or more is beyond any limit: squared after that cap, in 16 bits.
    for v in &mut columns {
        let near = i32::from((*v).min(255));
        *v = (near * near).min(i32::from(beyond)) as i16;
    }
    let reach = (limit.isqrt() as usize).min(w - 1);
    let mut d = columns.clone();
    // Column x + dx seen from x, and x from x + dx.
    let lower_by = |out: &mut [i16], from: &[i16], dx: usize| {
        let (n, far) = (from.len(), (dx * dx) as i16);
        lower(&mut out[..n - dx], &from[dx..], far);
        lower(&mut out[dx..], &from[..n - dx], far);
    };
    // Framed by background (a region's mask is: its border is unset), the rows may be taken as
    // one, each shift a call over the whole mask, not one a row: a shift that reaches into the
    // next row (or the one before) is longer than the way to the frame, so it is never the
    // least (a mask as narrow as a ball's, hundreds of rows, spent its time in the calls).
    let framed = columns.chunks_exact(w).all(|row| row[0] == 0 && row[w - 1] == 0);
    if framed {
        for dx in 1..=reach.min(columns.len().saturating_sub(1)) {
            lower_by(&mut d, &columns, dx);
        }
    } else {
        for (row, out) in columns.chunks_exact(w).zip(d.chunks_exact_mut(w)) {
            for dx in 1..=reach {
                lower_by(out, row, dx);
            }
        }
    }
    d
}

/// `out` lowered to `from` + `far` where that is less (out of line, as [`nearer`], so that it is
/// always vectorised).
#[inline(never)]
fn lower(out: &mut [i16], from: &[i16], far: i16) {
    for (o, &f) in out.iter_mut().zip(from) {
        *o = (*o).min(f + far);
    }
}

/// A column distance: no background pixel in the column (or none nearer than 32 767 px).
const NO_BACKGROUND: i16 = i16::MAX;

/// Down the columns, a binary image needs no parabolas: each pixel's distance (in pixels) to the
/// nearest background pixel above or below it, by one scan each way (a row at a time, every
/// column's count carried along, so memory is read in order), in signed 16 bits, which the
/// compiler vectorises eight to a register even without SSE4.1's unsigned minimum;
/// [`NO_BACKGROUND`] where its column has none.
pub fn column_distances(mask: &Mask) -> Vec<i16> {
    let w = mask.width.max(1);
    let mut d = vec![NO_BACKGROUND; mask.data.len()];
    let mut run = vec![NO_BACKGROUND; w];
    for (row, out) in mask.data.chunks_exact(w).zip(d.chunks_exact_mut(w)) {
        nearer(&mut run, row, out);
    }
    run.fill(NO_BACKGROUND);
    for (row, out) in mask.data.chunks_exact(w).zip(d.chunks_exact_mut(w)).rev() {
        nearer(&mut run, row, out);
    }
    d
}

/// One row of a column scan: each column's count since its last background pixel (`run`)
/// carried into `row`, and `out` lowered to it. Without a branch (an unset pixel clears the
/// count by a multiply), and out of line: inlined into the upward scan's reversed row loop, the
/// compiler no longer vectorises it, which costs six times as much.
#[inline(never)]
fn nearer(run: &mut [i16], row: &[bool], out: &mut [i16]) {
    for ((r, o), &set) in run.iter_mut().zip(out.iter_mut()).zip(row) {
        *r = ((*r).min(NO_BACKGROUND - 1) + 1) * i16::from(set);
        *o = (*o).min(*r);
    }
}

/// An upper bound on any pixel's distance to the background, cheap to take: no pixel is farther
/// from it than along its column or its row, so none is farther than the most of either, the
/// lesser of the two (the column distances vectorise; a row's, which would be a chain through
/// the row, follow from its stretches' lengths).
pub fn deepest_bound(mask: &Mask, columns: &[i16]) -> i16 {
    let w = mask.width.max(1);
    let down = columns.iter().copied().max().unwrap_or(0);
    let mut along = 0;
    for row in mask.data.chunks_exact(w) {
        let mut x = 0;
        for stretch in row.split(|&set| !set) {
            let n = stretch.len();
            if n > 0 {
                // Background on both sides: the middle pixel is ⌈n/2⌉ from it; on one, n.
                let (left, right) = (x > 0, x + n < w);
                let deepest = match (left, right) {
                    (true, true) => n.div_ceil(2),
                    (true, false) | (false, true) => n,
                    (false, false) => NO_BACKGROUND as usize,
                };
                along = along.max(deepest);
            }
            x += n + 1;
        }
    }
    down.min(along.min(NO_BACKGROUND as usize) as i16)
}

/// `mask` opened by a disc of `radius`: eroded, then grown back. Anything thinner than the disc
/// (noise speckles fraying an edge, a thread-thin bridge) is gone; a ball keeps its outline.
pub fn opened(mask: &Mask, radius: f64) -> Mask {
    let eroded: Vec<bool> = near_background(mask, radius).iter().map(|&near| !near).collect();
    let outside = mask.with(eroded.iter().map(|&e| !e).collect());
    let reach = near_background(&outside, radius);
    mask.with(
        mask.data
            .iter()
            .zip(eroded.iter().zip(&reach))
            .map(|(&set, (&eroded, &reach))| set && (eroded || reach))
            .collect(),
    )
}

/// 1-D squared distance transform of sampled functions, its buffers kept from row to row. In
/// integers: where two parabolas meet is a fraction, compared by cross-multiplying (exact, and
/// no division in the inner loop).
struct Envelope {
    v: Vec<usize>,
    /// Parabola `v[k]` is the lowest from `z[k].0 / z[k].1` on (denominator positive).
    z: Vec<(i64, i64)>,
}

impl Envelope {
    fn new(n: usize) -> Envelope {
        Envelope {
            v: vec![0; n],
            z: vec![(0, 1); n],
        }
    }

    /// The transform of `f` into `out`.
    fn run(&mut self, f: &[u32], out: &mut [u32]) {
        let (v, z) = (&mut self.v, &mut self.z);
        let g = |q: usize| f[q] as i64 + (q * q) as i64;
        let mut k = 0usize;
        v[0] = 0;
        for q in 1..f.len() {
            loop {
                let p = v[k];
                let (num, den) = (g(q) - g(p), 2 * (q - p) as i64);
                // Parabola k is never lowest when q's meets k-1's no later than k's does (parabola
                // 0 is lowest from −∞ and never removed).
                if k > 0 && num * z[k].1 <= z[k].0 * den {
                    k -= 1;
                    continue;
                }
                k += 1;
                v[k] = q;
                z[k] = (num, den);
                break;
            }
        }
        let last = k;
        k = 0;
        for (q, o) in out.iter_mut().enumerate() {
            while k < last && z[k + 1].0 < q as i64 * z[k + 1].1 {
                k += 1;
            }
            let p = v[k];
            *o = ((q.abs_diff(p) * q.abs_diff(p)) as u32).saturating_add(f[p]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The exact squared distances of `mask`.
    fn exact(mask: &Mask) -> Vec<u32> {
        distance_squared(mask, column_distances(mask))
    }

    proptest! {
        #[test]
        fn distance_transform_is_exact(bits in prop::collection::vec(any::<bool>(), 10 * 8)) {
            let (w, h) = (12usize, 10usize);
            let mut data = vec![false; w * h];
            for y in 0..8 {
                for x in 0..10 {
                    data[(y + 1) * w + x + 1] = bits[y * 10 + x];
                }
            }
            let mask = Mask { width: w, height: h, origin: (0, 0), data: data.clone() };
            let d = exact(&mask);
            for i in 0..w * h {
                let brute = (0..w * h)
                    .filter(|&j| !data[j])
                    .map(|j| ((i % w) as f64 - (j % w) as f64).powi(2) + ((i / w) as f64 - (j / w) as f64).powi(2))
                    .fold(f64::INFINITY, f64::min);
                prop_assert_eq!(d[i] as f64, if data[i] { brute } else { 0.0 });
            }
        }

        /// No pixel lies farther from the background than the bound says (masks without a
        /// border included: there a pixel may have no background at all).
        #[test]
        fn no_pixel_is_deeper_than_the_bound(
            (w, data) in (1usize..24, 1usize..16).prop_flat_map(|(w, h)| {
                (Just(w), prop::collection::vec(prop::bool::weighted(0.9), w * h))
            }),
        ) {
            let mask = Mask { width: w, height: data.len() / w, origin: (0, 0), data };
            let bound = deepest_bound(&mask, &column_distances(&mask));
            let none = (w * w + mask.height * mask.height + 1) as u32;
            for d in exact(&mask) {
                if d == none {
                    prop_assert_eq!(bound, NO_BACKGROUND);
                } else {
                    prop_assert!(i64::from(bound).pow(2) >= i64::from(d), "{} deeper than {}", d, bound);
                }
            }
        }

        /// With the deepest bound, a mask's distances are exact everywhere, whichever way they
        /// are taken: masks with a border of background (as a region's) and without.
        #[test]
        fn the_exact_distances_are_the_envelopes(
            (w, data) in (1usize..24, 1usize..16).prop_flat_map(|(w, h)| {
                (Just(w), prop::collection::vec(prop::bool::weighted(0.9), w * h))
            }),
            framed in any::<bool>(),
        ) {
            let mut mask = Mask { width: w, height: data.len() / w, origin: (0, 0), data };
            if framed {
                let (fw, fh) = (w + 2, mask.height + 2);
                let data = (0..fw * fh)
                    .map(|k| {
                        let (x, y) = (k % fw, k / fw);
                        (1..fw - 1).contains(&x) && (1..fh - 1).contains(&y) && mask.data[(y - 1) * w + x - 1]
                    })
                    .collect();
                mask = Mask { width: fw, height: fh, origin: (0, 0), data };
            }
            let columns = column_distances(&mask);
            let bound = deepest_bound(&mask, &columns);
            prop_assert_eq!(exact_distances(&mask, columns, bound), exact(&mask));
        }

        /// Masks with and without background (no border), mostly set, any limit.
        #[test]
        fn the_distance_within_a_limit_is_the_distance_there(
            (w, data) in (1usize..20, 1usize..14).prop_flat_map(|(w, h)| {
                (Just(w), prop::collection::vec(prop::bool::weighted(0.85), w * h))
            }),
            limit in 0u32..60,
        ) {
            let mask = Mask { width: w, height: data.len() / w, origin: (0, 0), data };
            let (full, within) = (exact(&mask), distance_squared_within(&mask, limit));
            // No background at all: beyond any limit here, beyond the mask's distances there.
            let none = (w * w + mask.height * mask.height + 1) as u32;
            for (i, (&d, &near)) in full.iter().zip(&within).enumerate() {
                let near = near as u32;
                if d <= limit && d != none {
                    prop_assert_eq!(near, d, "pixel {}", i);
                } else {
                    prop_assert!(near > limit, "pixel {}: {} within {} where the distance is {}", i, near, limit, d);
                }
            }
        }
    }

    #[test]
    fn opening_drops_speckles_and_keeps_the_disc() {
        let (w, h) = (60usize, 60usize);
        let mut data = vec![false; w * h];
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let disc = (x as f64 - 25.0).hypot(y as f64 - 25.0) <= 15.0;
                // A one-pixel thread and a 2×2 speckle touching the disc.
                let thread = y == 25 && (40..55).contains(&x);
                let speckle = (24..26).contains(&x) && (41..43).contains(&y);
                data[y * w + x] = disc || thread || speckle;
            }
        }
        let mask = Mask {
            width: w,
            height: h,
            origin: (0, 0),
            data,
        };
        let open = opened(&mask, 2.0);
        let at = |x: usize, y: usize| open.data[y * w + x];
        assert!(
            at(25, 25) && at(25, 11) && at(39, 25),
            "the disc stays, to its edge"
        );
        assert!(!at(48, 25) && !at(25, 42), "thread and speckle go");
        let area = open.data.iter().filter(|&&b| b).count() as f64;
        let disc = std::f64::consts::PI * 15.0 * 15.0;
        assert!((area - disc).abs() < 0.05 * disc, "{area} vs {disc}");
    }
}
