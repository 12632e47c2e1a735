//! Splitting a region of touching balls: distance-transform peaks give one circle per ball,
//! pixels go to the nearest circle, and each ball's centre is refined by a circle fit to its
//! share of the region's outline (the part of a ball hidden by its neighbour does not bias it).

use crate::regions::{Mask, Moments};

/// One piece carved out of a region: a ball, or what is left beside one.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub center: (f64, f64),
    pub radius: f64,
    pub moments: Moments,
    /// Of a ball's size, its pixels fill a disc, and its share of the region's outline is mostly
    /// an arc of one circle: a ball among touching balls.
    pub disc: bool,
    /// A disc whose outline is nearly all on its circle, all round: a ball pressed against a
    /// bin keeps such an outline; no piece of a bin's straight sides has one.
    pub round: bool,
}

/// Share of a disc's outline within 8 % of the radius (or 1.5 px) of its fitted circle, and the
/// share of the circumference (10° sectors) it must cover: a segment of a bar has straight sides
/// on a circle's radius, but covers only a third of the way round.
const DISC_ON_CIRCLE: f64 = 0.75;
const DISC_COVER: f64 = 0.5;
/// A round part covers more of the way round (a ball has lost only where it touches or hides
/// part of something), and is 1.2 times the smallest ball radius (12 px with the default 10): a
/// bin's rim breaks into small pieces with round-looking outlines.
const ROUND_COVER: f64 = 0.6;
const ROUND_MIN_RADIUS: f64 = 1.2;
/// Two neighbouring pieces are one bar, not two balls, when their peaks are within 15 % of each
/// other and the region is still 0.8 of the narrower one's radius wide where they meet: touching
/// balls pinch to a few pixels there, a tool's handle or a cable does not narrow at all (its end
/// cap is as round as a ball pressed against something).
const BAR_PEAKS: f64 = 0.15;
const BAR_NECK: f64 = 0.8;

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
fn exact_distances(mask: &Mask, columns: Vec<i16>, bound: i16) -> Vec<u32> {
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
/// against 0.15 ns a box pixel and step (a ball-wide box of hundreds of rows goes within, the
/// light-wood frame's 315 × 263 box with a bound of 95 px by the envelope).
const WITHIN_COST: usize = 128;

/// The largest `limit` [`distance_squared_within`] takes (a disc of radius 127 px): its sums
/// stay inside 16 bits.
const WITHIN_MAX: i16 = 127 * 127;

/// Whether each pixel of `mask` lies within a disc of `radius` of its background (whole pixels
/// squared: at most ⌊r²⌋; every unset pixel does): what an opening or a closing asks.
pub(crate) fn near_background(mask: &Mask, radius: f64) -> Vec<bool> {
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
fn column_distances(mask: &Mask) -> Vec<i16> {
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
fn deepest_bound(mask: &Mask, columns: &[i16]) -> i16 {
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
    let outside = Mask {
        data: eroded.iter().map(|&e| !e).collect(),
        ..mask.clone()
    };
    let reach = near_background(&outside, radius);
    Mask {
        data: (0..mask.data.len())
            .map(|k| mask.data[k] && (eroded[k] || reach[k]))
            .collect(),
        ..mask.clone()
    }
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

/// What a part collects while pixels are handed out.
#[derive(Debug, Clone, Default)]
struct PartSums {
    moments: Moments,
    /// Region-outline pixels of this part, for its circle fit.
    outline: Vec<(f64, f64)>,
    count: usize,
    /// Pixels within its circle (plus slack): a disc has nearly all of them.
    inside: usize,
}

/// Carve `mask` into pieces around its distance peaks, each judged as a ball of radius within
/// `[r_min, r_max]` or not by a circle fit to its outline, or `None` when the peaks' sizes
/// already say no piece could be kept (or there are too many to be balls). One peak gives one piece: a single ball whose outline a highlight, a
/// shadow's edge or sensor noise made too ragged for the area-over-perimeter test.
pub fn split(mask: &Mask, r_min: f64, r_max: f64) -> Option<Vec<Part>> {
    // No piece is kept without a peak of at least `r_min` (see below), and no pixel is farther
    // from the background than along its row or its column: a cable or a strip thinner than a
    // ball is done with here, before the exact distances.
    let columns = column_distances(mask);
    let bound = deepest_bound(mask, &columns);
    if f64::from(bound) < r_min {
        return None;
    }
    let (w, h) = (mask.width, mask.height);
    let d2 = exact_distances(mask, columns, bound);
    // Local maxima of the distance, strongest first, each suppressing the others inside it
    // (compared squared: the root only for the maxima).
    let floor = (0.8 * r_min).powi(2).ceil() as u32;
    let mut peaks: Vec<(f64, usize, usize)> = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let v = d2[y * w + x];
            if v < floor {
                continue;
            }
            let is_max =
                (y - 1..=y + 1).all(|yy| d2[yy * w + x - 1..=yy * w + x + 1].iter().all(|&n| n <= v));
            if is_max {
                peaks.push((f64::from(v).sqrt(), x, y));
            }
        }
    }
    peaks.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut centers: Vec<(f64, f64, f64)> = Vec::new();
    for (v, x, y) in peaks {
        let (fx, fy) = (x as f64, y as f64);
        // Compared squared, as the peaks: the root only for the distance kept.
        if centers.iter().all(|&(cx, cy, r)| {
            let apart = 0.9 * r.max(v);
            (fx - cx).powi(2) + (fy - cy).powi(2) >= apart * apart
        }) {
            centers.push((fx, fy, v));
            if centers.len() > 8 {
                return None;
            }
        }
    }
    // Pieces are of use when all could be discs or one could be round (see `judge`), which
    // their peaks' sizes alone can rule out: a bottle, a hand.
    let all_ball_sized = centers.iter().all(|c| (r_min..=r_max).contains(&c.2));
    let one_round = centers
        .iter()
        .any(|c| (ROUND_MIN_RADIUS * r_min..=r_max).contains(&c.2));
    if centers.is_empty() || !(all_ball_sized || one_round) {
        return None;
    }
    // Nearest circle boundary wins each pixel; outline pixels feed each part's circle fit.
    let mut parts = vec![PartSums::default(); centers.len()];
    let mut owner = vec![u8::MAX; w * h];
    // As many distances a pixel as the next power of two above the centres' count: most
    // regions have one or two.
    match centers.len() {
        1 => assign::<1>(mask, &centers, &mut parts, &mut owner),
        2 => assign::<2>(mask, &centers, &mut parts, &mut owner),
        3 | 4 => assign::<4>(mask, &centers, &mut parts, &mut owner),
        _ => assign::<8>(mask, &centers, &mut parts, &mut owner),
    }
    let barred = bars(&owner, &d2, w, &centers);
    let (ox, oy) = (mask.origin.0 as f64 - 1.0, mask.origin.1 as f64 - 1.0);
    let out = parts
        .into_iter()
        .zip(&centers)
        .zip(barred)
        .map(|((sums, &(cx, cy, r)), bar)| {
            let mut part = judge(sums, (cx + ox, cy + oy), r, r_min, r_max);
            if bar {
                (part.disc, part.round) = (false, false);
            }
            part
        })
        .collect();
    Some(out)
}

/// Each pixel of `mask` to its nearest circle of `centers` (at most `N`): its `owner`, and the
/// sums of each of `parts`. The centres sit in arrays of a fixed `N`, the unused ones at no
/// distance that can win: every pixel's distances are one loop of a fixed length, unrolled, not
/// a walk over the centres kept (measured faster on the light-wood frame, 9.96 → 8.75 ms, though
/// the square roots stay one at a time).
fn assign<const N: usize>(
    mask: &Mask,
    centers: &[(f64, f64, f64)],
    parts: &mut [PartSums],
    owner: &mut [u8],
) {
    let w = mask.width;
    let (ox, oy) = (mask.origin.0 as f64 - 1.0, mask.origin.1 as f64 - 1.0);
    let (mut cx, mut cy, mut radius) = ([0.0; N], [0.0; N], [f64::NEG_INFINITY; N]);
    for (j, &(x, y, r)) in centers.iter().enumerate() {
        (cx[j], cy[j], radius[j]) = (x, y, r);
    }
    let mut dy2 = [0.0; N];
    for (y, row) in mask.data.chunks_exact(w).enumerate() {
        let fy = y as f64;
        for (d, &c) in dy2.iter_mut().zip(&cy) {
            *d = (fy - c) * (fy - c);
        }
        for (x, _) in row.iter().enumerate().filter(|(_, set)| **set) {
            let fx = x as f64;
            let near: [f64; N] =
                std::array::from_fn(|j| ((fx - cx[j]) * (fx - cx[j]) + dy2[j]).sqrt() - radius[j]);
            // The first of equally near circles, as `min_by` would pick.
            let (mut k, mut dist) = (0, f64::INFINITY);
            for (j, &dj) in near.iter().enumerate() {
                if dj < dist {
                    (k, dist) = (j, dj);
                }
            }
            owner[y * w + x] = k as u8;
            let part = &mut parts[k];
            part.moments.add_pixel(fx + ox, fy + oy);
            part.count += 1;
            if dist <= 0.15 * centers[k].2 + 1.0 {
                part.inside += 1;
            }
            if mask.on_outline(x, y) {
                part.outline.push((fx + ox, fy + oy));
            }
        }
    }
}

/// Which pieces are a piece of a bar (see [`BAR_NECK`]): for each pair of pieces that meet, the
/// widest point of the region where they meet (the distance `d2`, squared, over the pixels of one
/// piece beside the other) against their peaks.
fn bars(owner: &[u8], d2: &[u32], w: usize, centers: &[(f64, f64, f64)]) -> Vec<bool> {
    let n = centers.len();
    let mut neck = vec![0u32; n * n];
    for (k, &o) in owner.iter().enumerate() {
        if o == u8::MAX {
            continue;
        }
        for j in [k + 1, k + w] {
            if let Some(&p) = owner.get(j)
                && p != u8::MAX
                && p != o
            {
                let (a, b) = (usize::from(o), usize::from(p));
                let v = d2[k].max(d2[j]);
                neck[a * n + b] = neck[a * n + b].max(v);
                neck[b * n + a] = neck[b * n + a].max(v);
            }
        }
    }
    (0..n)
        .map(|a| {
            (0..n).any(|b| {
                let (ra, rb) = (centers[a].2, centers[b].2);
                let narrower = ra.min(rb);
                neck[a * n + b] > 0
                    && (ra - rb).abs() <= BAR_PEAKS * ra.max(rb)
                    && f64::from(neck[a * n + b]).sqrt() >= BAR_NECK * narrower
            })
        })
        .collect()
}

/// Decide what one piece is, and refine its centre by a circle fit to its outline.
fn judge(sums: PartSums, peak: (f64, f64), r: f64, r_min: f64, r_max: f64) -> Part {
    let PartSums {
        moments,
        outline,
        count,
        inside,
    } = sums;
    let disc_area = std::f64::consts::PI * r * r;
    let disc = (r_min..=r_max).contains(&r)
        && (count as f64) >= 0.55 * disc_area
        && (inside as f64) >= 0.9 * count as f64;
    let fit = outline_circle(&outline, peak, r);
    let (on_circle, cover) = fit.map_or((0.0, 0.0), |f| (f.on_circle, f.cover));
    let (center, radius) = fit.map_or((peak, r), |f| (f.center, f.radius));
    Part {
        center,
        radius,
        moments,
        disc: disc && on_circle >= DISC_ON_CIRCLE && cover >= DISC_COVER,
        round: disc && on_circle >= DISC_ON_CIRCLE && cover >= ROUND_COVER && r >= ROUND_MIN_RADIUS * r_min,
    }
}

/// The most fits of [`outline_circle`]'s circle to its inliers.
const REFITS: usize = 4;

/// The circle through an outline, and how well the outline keeps to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlineCircle {
    pub center: (f64, f64),
    pub radius: f64,
    /// Share of the outline's points within 8 % of the radius (or 1.5 px) of the circle.
    pub on_circle: f64,
    /// Share of the way round (10° sectors) those points cover.
    pub cover: f64,
}

/// The circle through `outline`: fitted, then fitted again to the points on the first circle
/// (an edge that is not the ball's, a neighbour's or whatever hides part of it, pulls the first
/// fit, not the second), and again to its own while that keeps as many (up to [`REFITS`] fits);
/// accepted only when it agrees with the expected `center` and radius `r` (within half of `r`: a
/// short arc can fit anything).
pub fn outline_circle(outline: &[(f64, f64)], center: (f64, f64), r: f64) -> Option<OutlineCircle> {
    let agrees = |&(c, fr): &((f64, f64), f64)| {
        (c.0 - center.0).hypot(c.1 - center.1) < 0.5 * r && (fr - r).abs() < 0.5 * r
    };
    // Within the band when the squared distance lies between the band's squared edges: no root
    // per point.
    let on = |(c, fr): ((f64, f64), f64)| {
        let tol = (0.08 * fr).max(1.5);
        let (inner, outer) = ((fr - tol).max(0.0).powi(2), (fr + tol).powi(2));
        outline.iter().filter(move |p| {
            let d2 = (p.0 - c.0).powi(2) + (p.1 - c.1).powi(2);
            (inner..=outer).contains(&d2)
        })
    };
    let first = fit_circle(outline).filter(agrees)?;
    let refit = |c| fit_circle(&on(c).copied().collect::<Vec<_>>()).filter(agrees);
    let mut circle = refit(first).unwrap_or(first);
    // Refitted to its own inliers again while that loses none (a ragged stretch, a hidden
    // part's edge pulls each fit less than the one before).
    let mut held = on(circle).count();
    for _ in 1..REFITS {
        let Some(next) = refit(circle) else { break };
        let now = on(next).count();
        if now < held || next == circle {
            break;
        }
        (circle, held) = (next, now);
    }
    let (c, fr) = circle;
    let mut sectors = [false; 36];
    let mut near = 0usize;
    for p in on((c, fr)) {
        near += 1;
        let a = (p.1 - c.1).atan2(p.0 - c.0).to_degrees().rem_euclid(360.0);
        sectors[(a / 10.0) as usize % 36] = true;
    }
    Some(OutlineCircle {
        center: c,
        radius: fr,
        on_circle: near as f64 / outline.len() as f64,
        cover: sectors.iter().filter(|&&s| s).count() as f64 / 36.0,
    })
}

/// Least-squares (Kåsa) circle through points: centre and radius.
pub fn fit_circle(points: &[(f64, f64)]) -> Option<((f64, f64), f64)> {
    if points.len() < 8 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (mx / n, my / n);
    let (mut suu, mut suv, mut svv, mut suuu, mut svvv, mut suvv, mut svuu) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y) in points {
        let (u, v) = (x - mx, y - my);
        suu += u * u;
        suv += u * v;
        svv += v * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    let det = suu * svv - suv * suv;
    if det.abs() < 1e-9 {
        return None;
    }
    let (bu, bv) = (0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let uc = (bu * svv - bv * suv) / det;
    let vc = (suu * bv - suv * bu) / det;
    let r = (uc * uc + vc * vc + (suu + svv) / n).sqrt();
    Some(((uc + mx, vc + my), r))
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

    /// A mask of discs (centre x, centre y, radius) on a `w` × `h` box.
    fn discs(w: usize, h: usize, discs: &[(f64, f64, f64)]) -> Mask {
        let data = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                discs.iter().any(|&(cx, cy, r)| (x - cx).hypot(y - cy) <= r)
            })
            .collect();
        Mask {
            width: w,
            height: h,
            origin: (0, 0),
            data,
        }
    }

    #[test]
    fn pieces_only_where_a_ball_could_be() {
        // Two touching balls of radius 15: two discs.
        let pair = split(
            &discs(80, 50, &[(22.0, 25.0, 15.0), (51.0, 25.0, 15.0)]),
            10.0,
            40.0,
        )
        .expect("two balls");
        assert_eq!(pair.len(), 2);
        assert!(pair.iter().all(|p| p.disc), "{pair:?}");
        // A blob wider than any ball (radius 60 > 40), a sliver thinner than the smallest, and
        // nothing at all: no pieces, without handing out a pixel.
        assert_eq!(split(&discs(130, 130, &[(65.0, 65.0, 60.0)]), 10.0, 40.0), None);
        assert_eq!(split(&discs(40, 40, &[(20.0, 20.0, 5.0)]), 10.0, 40.0), None);
        assert_eq!(split(&discs(20, 20, &[]), 10.0, 40.0), None);
    }

    #[test]
    fn a_bar_is_no_row_of_balls_and_its_round_end_no_ball() {
        // A capsule of radius 14, 110 px long (a screwdriver's handle): its end caps are as round
        // as balls pressed against something, but the bar never narrows between its pieces.
        let (w, h) = (160usize, 40usize);
        let data = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64, (k / w) as f64);
                let along = x.clamp(25.0, 135.0);
                (x - along).hypot(y - 20.0) <= 14.0
            })
            .collect();
        let bar = Mask {
            width: w,
            height: h,
            origin: (0, 0),
            data,
        };
        let parts = split(&bar, 10.0, 40.0).expect("pieces");
        assert!(parts.len() >= 2, "{parts:?}");
        assert!(parts.iter().all(|p| !p.disc && !p.round), "{parts:?}");
        // Three balls of that radius in a row, touching: three discs.
        let row = discs(
            100,
            40,
            &[(20.0, 20.0, 14.0), (48.0, 20.0, 14.0), (76.0, 20.0, 14.0)],
        );
        let parts = split(&row, 10.0, 40.0).expect("three balls");
        assert_eq!(parts.len(), 3);
        assert!(parts.iter().all(|p| p.disc), "{parts:?}");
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

    #[test]
    fn circle_fit_recovers_centre_and_radius() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.1; // a 4-radian arc only
                (10.0 + 7.0 * a.cos(), -3.0 + 7.0 * a.sin())
            })
            .collect();
        let ((x, y), r) = fit_circle(&pts).unwrap();
        assert!((x - 10.0).abs() < 1e-9 && (y + 3.0).abs() < 1e-9 && (r - 7.0).abs() < 1e-9);
    }

    #[test]
    fn the_outline_circle_keeps_to_the_arc_not_to_what_hides_the_rest() {
        // A ball r = 30 at (100, 100), its lower right hidden behind a ragged edge that cuts
        // 10 px into it (one point a pixel, as a traced outline has): 78 % of the outline is arc.
        let mut outline = Vec::new();
        for k in 0..360 {
            let a = f64::from(k).to_radians();
            let hidden = (20..110).contains(&k);
            let r = if hidden {
                20.0 + 3.0 * f64::from(k % 3)
            } else {
                30.0
            };
            let step = if hidden { 2 } else { 1 };
            if k % step == 0 {
                outline.push((100.0 + r * a.cos(), 100.0 + r * a.sin()));
            }
        }
        let arc = outline
            .iter()
            .filter(|p| ((p.0 - 100.0).hypot(p.1 - 100.0) - 30.0).abs() < 0.01)
            .count() as f64
            / outline.len() as f64;
        let fit = outline_circle(&outline, (98.0, 97.0), 27.0).unwrap();
        // Fitted once more to the first fit's inliers only (that fit pulled in towards the hidden
        // part), the circle stays 0.7 px off and 0.4 px small.
        assert!(
            (fit.center.0 - 100.0).hypot(fit.center.1 - 100.0) < 0.1,
            "{fit:?}"
        );
        assert!((fit.radius - 30.0).abs() < 0.1, "{fit:?}");
        assert!(fit.on_circle >= arc - 0.01, "{fit:?} vs {arc}");
    }
}
