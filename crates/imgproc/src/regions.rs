//! Connected components of a class-labelled frame and their region properties.
//!
//! Labelling works on runs (horizontal stretches of one class), not pixels: the per-pixel pass
//! emits runs as it classifies, and union–find joins touching runs (8-connected) of one class or
//! of joinable classes (neighbouring hue bands): a region is "ball material" first, and its
//! colour is decided afterwards from all its pixels, so a ball whose shading straddles two hue
//! bands stays whole. Area, centroid and second moments come from closed-form sums
//! over each run, and so do a region's holes (from the gaps between its runs); the perimeter,
//! which needs the outline, is computed only for regions that survive the size filter, on a mask
//! of their bounding box.

pub use crate::mask::Mask;

/// A horizontal stretch of one class: row `y`, columns `x0..x1` (exclusive end).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Its row.
    pub y: u32,
    /// Its first column.
    pub x0: u32,
    /// One past its last column.
    pub x1: u32,
    /// Its class label (0 for none).
    pub class: u8,
}

/// Sums over a region's pixels from which area, centroid and second moments follow.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Moments {
    /// Pixels (area).
    pub n: f64,
    /// Σx.
    pub sx: f64,
    /// Σy.
    pub sy: f64,
    /// Σx².
    pub sxx: f64,
    /// Σy².
    pub syy: f64,
    /// Σxy.
    pub sxy: f64,
}

impl Moments {
    /// Add the pixels of row `y`, columns `x0 .. x1`.
    pub fn add_run(&mut self, y: f64, x0: f64, x1: f64) {
        // Columns x0 ..= x1 − 1.
        let n = x1 - x0;
        let sum_x = n * (x0 + x1 - 1.0) / 2.0;
        let s2 = |k: f64| k * (k + 1.0) * (2.0 * k + 1.0) / 6.0;
        self.n += n;
        self.sx += sum_x;
        self.sy += n * y;
        self.sxx += s2(x1 - 1.0) - s2(x0 - 1.0);
        self.syy += n * y * y;
        self.sxy += y * sum_x;
    }

    /// [`Moments::add_run`] of the one pixel (`x`, `y`) (whole numbers), without its divisions:
    /// its closed forms are then whole numbers, these same sums exactly.
    pub fn add_pixel(&mut self, x: f64, y: f64) {
        self.n += 1.0;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.syy += y * y;
        self.sxy += y * x;
    }

    /// The sums of two disjoint regions together.
    pub fn merge(&mut self, other: &Moments) {
        self.n += other.n;
        self.sx += other.sx;
        self.sy += other.sy;
        self.sxx += other.sxx;
        self.syy += other.syy;
        self.sxy += other.sxy;
    }

    /// The centroid (x, y).
    pub fn centroid(&self) -> (f64, f64) {
        (self.sx / self.n, self.sy / self.n)
    }

    /// Major and minor axis lengths and orientation (radians, from +x towards +y) of the ellipse
    /// with the same normalised second central moments (MATLAB's definition, including its
    /// 1/12 per-pixel term).
    pub fn ellipse(&self) -> (f64, f64, f64) {
        let (cx, cy) = self.centroid();
        let uxx = self.sxx / self.n - cx * cx + 1.0 / 12.0;
        let uyy = self.syy / self.n - cy * cy + 1.0 / 12.0;
        let uxy = self.sxy / self.n - cx * cy;
        let common = ((uxx - uyy).powi(2) + 4.0 * uxy * uxy).sqrt();
        let major = 2.0 * 2f64.sqrt() * (uxx + uyy + common).max(0.0).sqrt();
        let minor = 2.0 * 2f64.sqrt() * (uxx + uyy - common).max(0.0).sqrt();
        let orientation = 0.5 * (2.0 * uxy).atan2(uxx - uyy);
        (major, minor, orientation)
    }
}

/// One connected component: the class most of its pixels have, its runs, sums and bounding box.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// The class most of its pixels have.
    pub class: u8,
    /// Its runs, row by row.
    pub runs: Vec<Run>,
    /// The sums over its pixels.
    pub moments: Moments,
    /// x, y, width, height.
    pub bbox: [u32; 4],
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize]; // path halving
        i = p;
    }
    i
}

/// Group runs (sorted by row, then column) into 8-connected components of ball material: runs
/// that touch are joined when `joinable` says their classes may be one region. Components
/// smaller than `min_area` are counted but not returned.
pub fn components(runs: &[Run], min_area: u32, joinable: impl Fn(u8, u8) -> bool) -> (Vec<Component>, usize) {
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    // Runs of the previous row, as an index range into `runs`.
    let (mut prev_start, mut prev_end) = (0usize, 0usize);
    let mut i = 0;
    while i < runs.len() {
        let y = runs[i].y;
        let row_start = i;
        while i < runs.len() && runs[i].y == y {
            // Runs of two classes side by side in a row are one region.
            if i > row_start && runs[i - 1].x1 == runs[i].x0 && joinable(runs[i - 1].class, runs[i].class) {
                let (a, b) = (find(&mut parent, i as u32 - 1), find(&mut parent, i as u32));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
            i += 1;
        }
        if row_start > 0 && runs[prev_start].y + 1 == y {
            let mut p = prev_start;
            for k in row_start..i {
                let r = runs[k];
                // Skip previous-row runs that end before this one begins (diagonal contact counts).
                while p < prev_end && runs[p].x1 < r.x0 {
                    p += 1;
                }
                // This run's root, kept while it is joined to the runs above (a root is its
                // set's least run, whichever way two are joined).
                let mut own = find(&mut parent, k as u32);
                let mut q = p;
                while q < prev_end && runs[q].x0 <= r.x1 {
                    if joinable(runs[q].class, r.class) {
                        let above = find(&mut parent, q as u32);
                        if above != own {
                            parent[above.max(own) as usize] = above.min(own);
                            own = above.min(own);
                        }
                    }
                    q += 1;
                }
            }
        }
        (prev_start, prev_end) = (row_start, i);
    }
    // Areas by root first: a frame's speckles (hundreds of regions below `min_area`) get no
    // component built for them, only counted.
    let mut roots = Vec::with_capacity(runs.len());
    let (mut area, mut count) = (vec![0u32; runs.len()], vec![0u32; runs.len()]);
    for (k, r) in runs.iter().enumerate() {
        let root = find(&mut parent, k as u32) as usize;
        roots.push(root);
        area[root] += r.x1 - r.x0;
        count[root] += 1;
    }
    let total = (0..runs.len()).filter(|&k| roots[k] == k).count();
    // Gather the runs of the regions kept, by root.
    let mut slot = vec![u32::MAX; runs.len()];
    let mut comps: Vec<Component> = Vec::new();
    for (r, &root) in runs.iter().zip(&roots) {
        if area[root] < min_area {
            continue;
        }
        if slot[root] == u32::MAX {
            slot[root] = comps.len() as u32;
            comps.push(Component {
                class: r.class,
                // Its runs' number known: no growing (a table's are thousands).
                runs: Vec::with_capacity(count[root] as usize),
                moments: Moments::default(),
                bbox: [r.x0, r.y, 0, 0],
            });
        }
        let c = &mut comps[slot[root] as usize];
        c.runs.push(*r);
        c.moments.add_run(r.y as f64, r.x0 as f64, r.x1 as f64);
        // bbox as min/max for now: [x_min, y_min, x_max, y_max]
        c.bbox = [
            c.bbox[0].min(r.x0),
            c.bbox[1].min(r.y),
            c.bbox[2].max(r.x1),
            c.bbox[3].max(r.y + 1),
        ];
    }
    let mut kept = comps;
    for c in &mut kept {
        c.bbox = [c.bbox[0], c.bbox[1], c.bbox[2] - c.bbox[0], c.bbox[3] - c.bbox[1]];
    }
    let mut area = [0u32; 256];
    for c in &mut kept {
        for r in &c.runs {
            area[r.class as usize] += r.x1 - r.x0;
        }
        // The largest share, ties to the lower class; only the classes present are looked at.
        let mut best = (0u32, u8::MAX);
        for r in &c.runs {
            let share = area[r.class as usize];
            if share > best.0 || (share == best.0 && r.class < best.1) {
                best = (share, r.class);
            }
        }
        c.class = best.1;
        for r in &c.runs {
            area[r.class as usize] = 0;
        }
    }
    let noise = total - kept.len();
    (kept, noise)
}

/// The pixels of `runs` where `keep` holds, as runs (each keeps its row and class): `keep(run)`
/// answers for the run's pixels in order.
pub fn runs_where<I: Iterator<Item = bool>>(runs: &[Run], keep: impl Fn(Run) -> I) -> Vec<Run> {
    let mut out = Vec::new();
    for r in runs {
        // The answers are gathered 64 to a word and only its changes visited: on a noisy table
        // they flip from pixel to pixel, where a branch on each would often be mispredicted.
        let mut answers = keep(*r);
        let mut open: Option<u32> = None;
        let mut x = r.x0;
        while x < r.x1 {
            let n = (r.x1 - x).min(64);
            let mut bits = 0u64;
            for (i, k) in answers.by_ref().take(n as usize).enumerate() {
                bits |= u64::from(k) << i;
            }
            let within = u64::MAX >> (64 - n);
            let mut change = (bits ^ ((bits << 1) | u64::from(open.is_some()))) & within;
            while change != 0 {
                let at = x + change.trailing_zeros();
                change &= change - 1;
                match open.take() {
                    None => open = Some(at),
                    Some(x0) => out.push(Run { x0, x1: at, ..*r }),
                }
            }
            x += n;
        }
        if let Some(x0) = open {
            out.push(Run { x0, x1: r.x1, ..*r });
        }
    }
    out
}

/// The holes of a region (`imfill`): the stretches of background between its `runs` (sorted by
/// row, then column) that no 4-connected path of background joins to the outside. Found on the
/// gaps between runs, not on a pixel mask: the cost follows the number of runs, not the
/// region's box, which for a hand or a bottle in the frame is tens of thousands of pixels.
pub fn holes(runs: &[Run]) -> Vec<Run> {
    const OUTSIDE: u32 = 0;
    let rows: Vec<&[Run]> = runs.chunk_by(|a, b| a.y == b.y).collect();
    // Each row's gaps, as runs of class 0; node k + 1 of the union–find is gap k.
    let mut gaps: Vec<Run> = Vec::new();
    let mut row_gaps: Vec<std::ops::Range<usize>> = Vec::with_capacity(rows.len());
    for row in &rows {
        let start = gaps.len();
        for pair in row.windows(2) {
            if pair[0].x1 < pair[1].x0 {
                gaps.push(Run {
                    y: pair[0].y,
                    x0: pair[0].x1,
                    x1: pair[1].x0,
                    class: 0,
                });
            }
        }
        row_gaps.push(start..gaps.len());
    }
    if gaps.is_empty() {
        return gaps;
    }
    let mut parent: Vec<u32> = (0..=gaps.len() as u32).collect();
    let mut join = |a: u32, b: u32| {
        let (a, b) = (find(&mut parent, a), find(&mut parent, b));
        parent[a.max(b) as usize] = a.min(b);
    };
    let adjacent = |k: usize| k > 0 && rows[k - 1][0].y + 1 == rows[k][0].y;
    for (k, range) in row_gaps.iter().enumerate() {
        if !(adjacent(k) && k + 1 < rows.len() && adjacent(k + 1)) {
            // Beside a row with no region pixels lies only outside.
            for g in range.clone() {
                join(OUTSIDE, g as u32 + 1);
            }
        }
        if !adjacent(k) {
            continue;
        }
        // With the row above (the row below is done as its own "row above"): a gap reaching past
        // the other row's first or last run meets the outside; gaps of the two rows that share a
        // column meet each other.
        let span = |row: &[Run]| (row[0].x0, row[row.len() - 1].x1);
        let (above, span_above, span_here) = (&row_gaps[k - 1], span(rows[k - 1]), span(rows[k]));
        for (gs, (left, right)) in [(range, span_above), (above, span_here)] {
            for g in gs.clone() {
                if gaps[g].x0 < left || gaps[g].x1 > right {
                    join(OUTSIDE, g as u32 + 1);
                }
            }
        }
        let mut a = above.start;
        for g in range.clone() {
            while a < above.end && gaps[a].x1 <= gaps[g].x0 {
                a += 1;
            }
            let mut b = a;
            while b < above.end && gaps[b].x0 < gaps[g].x1 {
                join(b as u32 + 1, g as u32 + 1);
                b += 1;
            }
        }
    }
    let outside = find(&mut parent, OUTSIDE);
    (0..gaps.len())
        .filter(|&g| find(&mut parent, g as u32 + 1) != outside)
        .map(|g| gaps[g])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Runs of a class image (row-major, 0 = none).
    fn runs_of(img: &[u8], w: usize) -> Vec<Run> {
        let mut runs = Vec::new();
        for (y, row) in img.chunks(w).enumerate() {
            let mut x = 0;
            while x < w {
                let c = row[x];
                let start = x;
                while x < w && row[x] == c {
                    x += 1;
                }
                if c != 0 {
                    runs.push(Run {
                        y: y as u32,
                        x0: start as u32,
                        x1: x as u32,
                        class: c,
                    });
                }
            }
        }
        runs
    }

    /// Pixel flood fill, 8-connected over every labelled pixel whatever its class: the
    /// reference. Also each region's most common class (ties to the lower).
    fn flood_areas(img: &[u8], w: usize) -> Vec<(u32, u8)> {
        let h = img.len() / w;
        let mut seen = vec![false; img.len()];
        let mut areas = Vec::new();
        for start in 0..img.len() {
            if img[start] == 0 || seen[start] {
                continue;
            }
            let (mut stack, mut area, mut votes) = (vec![start], 0, [0u32; 3]);
            seen[start] = true;
            while let Some(i) = stack.pop() {
                area += 1;
                votes[img[i] as usize] += 1;
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                            let j = ny as usize * w + nx as usize;
                            if !seen[j] && img[j] != 0 {
                                seen[j] = true;
                                stack.push(j);
                            }
                        }
                    }
                }
            }
            areas.push((area, if votes[2] > votes[1] { 2 } else { 1 }));
        }
        areas.sort();
        areas
    }

    proptest! {
        /// A run's pixels one at a time give its sums exactly (whole-pixel coordinates, the
        /// frame's border's −1 included).
        #[test]
        fn a_runs_pixels_sum_to_its_moments(y in -1i32..1200, x0 in -1i32..1900, n in 1i32..300) {
            let (mut run, mut pixels) = (Moments::default(), Moments::default());
            run.add_run(f64::from(y), f64::from(x0), f64::from(x0 + n));
            for x in x0..x0 + n {
                pixels.add_pixel(f64::from(x), f64::from(y));
            }
            prop_assert_eq!(run, pixels);
        }

        /// Runs up to 200 wide (past a word of answers), answers at random.
        #[test]
        fn runs_where_keeps_exactly_the_pixels_kept(
            spans in prop::collection::vec((0u32..9, 1u32..200), 1..6),
            seed in any::<u64>(),
        ) {
            let runs: Vec<Run> = spans
                .iter()
                .enumerate()
                .map(|(y, &(x0, n))| Run { y: y as u32, x0, x1: x0 + n, class: 2 })
                .collect();
            // A fixed pseudo-random answer per pixel.
            let keep = |x: u32, y: u32| (seed ^ u64::from(x * 31 + y * 977)).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 62 != 0;
            let kept = runs_where(&runs, |r| (r.x0..r.x1).map(move |x| keep(x, r.y)));
            let pixels: Vec<(u32, u32)> = kept.iter().flat_map(|r| (r.x0..r.x1).map(move |x| (x, r.y))).collect();
            let expected: Vec<(u32, u32)> =
                runs.iter().flat_map(|r| (r.x0..r.x1).map(move |x| (x, r.y))).filter(|&(x, y)| keep(x, y)).collect();
            prop_assert_eq!(pixels, expected);
            // Maximal: no two kept runs of a row touch.
            prop_assert!(kept.windows(2).all(|p| p[0].y != p[1].y || p[0].x1 < p[1].x0));
            prop_assert!(kept.iter().all(|r| r.class == 2 && r.x0 < r.x1));
        }

        #[test]
        fn components_match_flood_fill(img in prop::collection::vec(0u8..3, 12 * 9)) {
            let (comps, noise) = components(&runs_of(&img, 12), 1, |_, _| true);
            prop_assert_eq!(noise, 0);
            let mut areas: Vec<(u32, u8)> = comps.iter().map(|c| (c.moments.n as u32, c.class)).collect();
            areas.sort();
            prop_assert_eq!(areas, flood_areas(&img, 12));
        }
    }

    #[test]
    fn classes_that_may_not_join_stay_apart() {
        // Classes 1 | 2 side by side, and 1 over 3 diagonally: 1–2 join, 1–3 do not.
        #[rustfmt::skip]
        let img = [
            1, 1, 2, 2, 0,
            1, 1, 2, 2, 0,
            0, 0, 0, 0, 3,
        ];
        let joinable = |a: u8, b: u8| a == b || (a.min(b), a.max(b)) == (1, 2);
        let (comps, _) = components(&runs_of(&img, 5), 1, joinable);
        let mut areas: Vec<(u32, u8)> = comps.iter().map(|c| (c.moments.n as u32, c.class)).collect();
        areas.sort();
        assert_eq!(areas, [(1, 3), (8, 1)]);
    }

    fn disc(r: f64) -> Component {
        let n = (2.0 * r) as usize + 5;
        let c = n as f64 / 2.0;
        let img: Vec<u8> = (0..n * n)
            .map(|i| ((((i % n) as f64 - c).hypot((i / n) as f64 - c)) <= r) as u8)
            .collect();
        components(&runs_of(&img, n), 1, |_, _| true).0.remove(0)
    }

    #[test]
    fn disc_properties() {
        for r in [8.0, 15.0, 30.0] {
            let c = disc(r);
            let (major, minor, _) = c.moments.ellipse();
            assert!(
                (major - 2.0 * r).abs() < 1.0 && (minor - 2.0 * r).abs() < 1.0,
                "{major} {minor}"
            );
            let p = Mask::of(&c).perimeter();
            let true_p = 2.0 * std::f64::consts::PI * r;
            // Digitisation makes small discs look a little rougher; the error shrinks with r.
            assert!(
                (p - true_p).abs() / true_p < 0.07,
                "r {r}: perimeter {p} vs {true_p}"
            );
            let circularity = 4.0 * std::f64::consts::PI * c.moments.n / (p * p);
            assert!(
                (0.85..1.05).contains(&circularity),
                "r {r}: circularity {circularity}"
            );
        }
    }

    proptest! {
        /// The counted perimeter against the marching-squares sum cell by cell.
        #[test]
        fn perimeter_counts_every_cell(bits in prop::collection::vec(any::<bool>(), 9 * 7)) {
            let (w, h) = (9usize, 7usize);
            let mask = Mask { width: w, height: h, origin: (0, 0), data: bits };
            let diag = std::f64::consts::FRAC_1_SQRT_2;
            let mut by_cell = 0.0;
            for y in 0..h - 1 {
                for x in 0..w - 1 {
                    let at = |dx: usize, dy: usize| mask.data[(y + dy) * w + x + dx];
                    let set = [at(0, 0), at(1, 0), at(0, 1), at(1, 1)];
                    by_cell += match set.iter().filter(|&&s| s).count() {
                        1 | 3 => diag,
                        2 if set[0] == set[3] => 2.0 * diag,
                        2 => 1.0,
                        _ => 0.0,
                    };
                }
            }
            prop_assert!((mask.perimeter() - by_cell).abs() < 1e-9, "{} vs {by_cell}", mask.perimeter());
        }
    }

    #[test]
    fn ellipse_axes_and_orientation() {
        // A 40 × 10 bar: axes √12 · σ, orientation 0.
        let img: Vec<u8> = (0..50 * 20)
            .map(|i| (i % 50 >= 5 && i % 50 < 45 && i / 50 >= 5 && i / 50 < 15) as u8)
            .collect();
        let c = components(&runs_of(&img, 50), 1, |_, _| true).0.remove(0);
        let (major, minor, angle) = c.moments.ellipse();
        // A uniform bar of length L has σ² = L²/12 and axis length 4σ = L·2/√3 ≈ 46.19.
        assert!((major - 80.0 / 3f64.sqrt()).abs() < 0.05, "{major}");
        assert!(minor < major / 3.0 && angle.abs() < 1e-9);
        assert_eq!(c.bbox, [5, 5, 40, 10]);
    }

    #[test]
    fn holes_are_filled() {
        // A ring: 7×7 square with a 3×3 hole.
        let img: Vec<u8> = (0..81)
            .map(|i| {
                let (x, y) = (i % 9, i / 9);
                let ring = (1..8).contains(&x) && (1..8).contains(&y);
                let hole = (3..6).contains(&x) && (3..6).contains(&y);
                (ring && !hole) as u8
            })
            .collect();
        let c = components(&runs_of(&img, 9), 1, |_, _| true).0.remove(0);
        assert_eq!(c.moments.n, 40.0);
        let holes = holes(&c.runs);
        let filled: Vec<(u32, u32)> = holes
            .iter()
            .flat_map(|r| (r.x0..r.x1).map(move |x| (x, r.y)))
            .collect();
        assert_eq!(filled.len(), 9);
        assert!(filled.contains(&(4, 4)));
        let mut mask = Mask::of(&c);
        mask.fill(&holes);
        assert!(mask.data.iter().filter(|&&v| v).count() == 49 && mask.data[5 * mask.width + 5]);
    }

    /// Background pixels of `img` that no 4-connected path of background joins to the border:
    /// the pixel reference for [`holes`].
    fn flood_holes(img: &[u8], w: usize) -> Vec<(u32, u32)> {
        let h = img.len() / w;
        let mut outside = vec![false; img.len()];
        let mut stack: Vec<usize> = (0..img.len())
            .filter(|&i| img[i] == 0 && (i % w == 0 || i % w == w - 1 || i / w == 0 || i / w == h - 1))
            .collect();
        for &i in &stack {
            outside[i] = true;
        }
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let near = [
                (x.wrapping_sub(1), y),
                (x + 1, y),
                (x, y.wrapping_sub(1)),
                (x, y + 1),
            ];
            for (nx, ny) in near {
                if nx < w && ny < h && img[ny * w + nx] == 0 && !outside[ny * w + nx] {
                    outside[ny * w + nx] = true;
                    stack.push(ny * w + nx);
                }
            }
        }
        (0..img.len())
            .filter(|&i| img[i] == 0 && !outside[i])
            .map(|i| ((i % w) as u32, (i / w) as u32))
            .collect()
    }

    proptest! {
        #[test]
        fn holes_match_flood_fill(img in prop::collection::vec(prop::bool::weighted(0.6), 10 * 9)) {
            let img: Vec<u8> = img.into_iter().map(u8::from).collect();
            let runs = runs_of(&img, 10);
            let mut found: Vec<(u32, u32)> = holes(&runs)
                .iter()
                .flat_map(|r| (r.x0..r.x1).map(move |x| (x, r.y)))
                .collect();
            found.sort_by_key(|&(x, y)| (y, x));
            prop_assert_eq!(found, flood_holes(&img, 10));
        }
    }

    #[test]
    fn noise_is_counted_not_returned() {
        let mut img = vec![0u8; 100];
        img[11] = 1;
        img[55] = 2;
        img[56] = 2;
        let (comps, noise) = components(&runs_of(&img, 10), 2, |_, _| true);
        assert_eq!((comps.len(), noise), (1, 1));
    }
}
