//! Colour: HSV, the per-pixel class table, and white balance from the scene.
//!
//! HSV convention (MATLAB's `rgb2hsv`, hue in degrees): V = max(R, G, B) / 255,
//! S = (max − min) / max (0 for black), H ∈ [0°, 360°) with red at 0°, green at 120°, blue at 240°.

use crate::VisionError;
use crate::ball_color::BallColor;
use crate::config::ColorClass;
use crate::white_balance::{CLIPPED, WhiteBalanceGains, over_exposed_white};

/// HSV of an 8-bit RGB pixel: (hue degrees, saturation 0–1, value 0–1).
///
/// ```
/// let (h, s, v) = hephaestus_vision::rgb_to_hsv([255, 128, 0]);
/// assert!((h - 30.1).abs() < 0.1 && s == 1.0 && v == 1.0);
/// ```
pub fn rgb_to_hsv([r, g, b]: [u8; 3]) -> (f64, f64, f64) {
    let (r, g, b) = (r as f64, g as f64, b as f64);
    let max = r.max(g).max(b);
    let chroma = max - r.min(g).min(b);
    let s = if max > 0.0 { chroma / max } else { 0.0 };
    (hue_of(r, g, b, max, chroma), s, max / 255.0)
}

/// Hue in degrees from channel values, their max and chroma (0 for grays).
#[inline(always)]
fn hue_of<T: Into<f64>>(r: T, g: T, b: T, max: T, chroma: T) -> f64 {
    let (r, g, b, max, c) = (r.into(), g.into(), b.into(), max.into(), chroma.into());
    if c <= 0.0 {
        return 0.0;
    }
    let h = if max == r {
        (g - b) / c
    } else if max == g {
        2.0 + (b - r) / c
    } else {
        4.0 + (r - g) / c
    };
    // h lies in (−1, 5]: only a negative one wraps (cheaper than `rem_euclid`'s fmod per pixel).
    let deg = h * 60.0;
    if deg < 0.0 { deg + 360.0 } else { deg }
}

/// Hue resolution of the class table: 0.5° bins.
const HUE_BINS: usize = 720;

/// How far (degrees) beyond its band's edge a ball's dark side may drift in hue, where no other
/// band lies. The shaded side is lit by the room rather than the lamp, and it takes the room's
/// colour: the cork bench's small dark green ball is 150° lit and 169–173° on its shaded rim,
/// beyond green's 170°. Its neighbours' bands bound red, orange and yellow; only green's upper
/// edge (towards cyan) and a non-target's lower edge have free hue beside them.
const SHADE_DEG: f64 = 30.0;

/// Colour classes compiled for the per-pixel pass: a hue → class table and integer floors.
#[derive(Debug, Clone)]
pub struct ClassTable {
    names: Vec<BallColor>,
    /// Per class index, whether it is a ball to sort, and its hue band.
    targets: Vec<bool>,
    bands: Vec<[f64; 2]>,
    /// Class index + 1 for each hue bin, 0 for none.
    hue_class: Box<[i32; HUE_BINS]>,
    /// The class of each hue bin for a ball's dark side ([`ClassTable::weakly`]): its own
    /// band's, and beyond a band's edges the nearest band's within [`SHADE_DEG`] where no other
    /// band lies.
    shade_class: Box<[i32; HUE_BINS]>,
    /// Per class label: saturation floor ×256 and value floor in 0–255. Label 0 (and every
    /// unused one) has a value floor no pixel reaches.
    sat_floor: Box<[i32; 256]>,
    value_floor: Box<[i32; 256]>,
    /// The lowest floors over all classes, for the early exit on gray pixels.
    min_sat_q8: i32,
    min_value: i32,
    /// Per class label, the labels whose regions join it (bit `b` of word `b / 64`): its own and
    /// those of the bands it shares an edge with.
    joins: Vec<[u64; 4]>,
}

impl ClassTable {
    /// Compile classes; hue bands may not overlap, so every pixel has at most one class.
    pub fn new(classes: &[ColorClass]) -> Result<ClassTable, VisionError> {
        if classes.is_empty() || classes.len() > 254 {
            return Err(VisionError::Config(format!(
                "vision.classes: need 1 to 254 classes, got {}",
                classes.len()
            )));
        }
        let mut hue_class = Box::new([0i32; HUE_BINS]);
        let (mut sat_floor, mut value_floor) = (Box::new([0i32; 256]), Box::new([256i32; 256]));
        for (i, c) in classes.iter().enumerate() {
            let key = |k: &str| format!("vision.classes[{i}].{k}");
            if c.name.trim().is_empty() {
                return Err(VisionError::Config(format!(
                    "{}: must name a colour",
                    key("name")
                )));
            }
            if classes[..i].iter().any(|o| o.name == c.name) {
                return Err(VisionError::Config(format!(
                    "{}: `{}` is named twice",
                    key("name"),
                    c.name
                )));
            }
            let [h0, h1] = c.hue_deg;
            if !(0.0..=360.0).contains(&h0) || !(0.0..=360.0).contains(&h1) || h0 == h1 {
                return Err(VisionError::Config(format!(
                    "{}: hues must be distinct, in 0–360°, got {h0}–{h1}",
                    key("hue_deg")
                )));
            }
            for (k, v) in [("min_saturation", c.min_saturation), ("min_value", c.min_value)] {
                if !(0.0..=1.0).contains(&v) {
                    return Err(VisionError::Config(format!(
                        "{}: must be in 0–1, got {v}",
                        key(k)
                    )));
                }
            }
            for bin in 0..HUE_BINS {
                let hue = (bin as f64 + 0.5) * 360.0 / HUE_BINS as f64;
                if hue_in(hue, h0, h1) {
                    if hue_class[bin] != 0 {
                        let other = &classes[hue_class[bin] as usize - 1].name;
                        return Err(VisionError::Config(format!(
                            "{}: the hue band of `{}` overlaps `{other}` at {hue:.1}°",
                            key("hue_deg"),
                            c.name
                        )));
                    }
                    hue_class[bin] = i as i32 + 1;
                }
            }
            sat_floor[i + 1] = (c.min_saturation * 256.0).round() as i32;
            value_floor[i + 1] = (c.min_value * 255.0).round() as i32;
        }
        let min_sat_q8 = sat_floor[1..=classes.len()].iter().copied().min().unwrap_or(0);
        let mut joins = vec![[0u64; 4]; classes.len() + 1];
        let touching = |a: f64, b: f64| (a - b).rem_euclid(360.0).min((b - a).rem_euclid(360.0)) <= 1.0;
        for (i, a) in classes.iter().enumerate() {
            for (j, b) in classes.iter().enumerate() {
                if i == j || touching(a.hue_deg[1], b.hue_deg[0]) || touching(b.hue_deg[1], a.hue_deg[0]) {
                    joins[i + 1][(j + 1) / 64] |= 1 << ((j + 1) % 64);
                }
            }
        }
        let min_value = value_floor[1..=classes.len()].iter().copied().min().unwrap_or(0);
        let reach = (SHADE_DEG * HUE_BINS as f64 / 360.0).round() as usize;
        let mut shade_class = hue_class.clone();
        for (bin, shade) in shade_class.iter_mut().enumerate() {
            if *shade == 0 {
                *shade = (1..=reach)
                    .flat_map(|d| {
                        [
                            hue_class[(bin + d) % HUE_BINS],
                            hue_class[(bin + HUE_BINS - d) % HUE_BINS],
                        ]
                    })
                    .find(|&c| c != 0)
                    .unwrap_or(0);
            }
        }
        Ok(ClassTable {
            shade_class,
            names: classes.iter().map(|c| c.name.clone()).collect(),
            targets: classes.iter().map(|c| c.target).collect(),
            bands: classes.iter().map(|c| c.hue_deg).collect(),
            hue_class,
            sat_floor,
            value_floor,
            min_sat_q8,
            min_value,
            joins,
        })
    }

    /// Whether regions of class labels `a` and `b` that touch are one region: the same class, or
    /// neighbouring bands (shading moves a ball's pixels into the next band, never two bands
    /// on; a yellow ball against a red bin stays apart from it).
    #[inline]
    pub fn joinable(&self, a: u8, b: u8) -> bool {
        self.joins
            .get(a as usize)
            .is_some_and(|w| w[b as usize / 64] >> (b % 64) & 1 == 1)
    }

    /// The class of a frame's pixel (`raw`, before white balance `wb`): [`ClassTable::classify`]
    /// of the balanced pixel, but 0 for an [`over_exposed_white`].
    #[inline(always)]
    pub fn classify_raw(&self, wb: &WhiteBalanceGains, raw: [u8; 3]) -> u8 {
        let (r, g, b) = wb.apply(raw[0], raw[1], raw[2]);
        self.classify_balanced(raw, (r, g, b))
    }

    /// [`ClassTable::classify_raw`] of a pixel whose balanced value `(r, g, b)` is at hand.
    #[inline(always)]
    pub(crate) fn classify_balanced(&self, raw: [u8; 3], (r, g, b): (u8, u8, u8)) -> u8 {
        match self.classify(r, g, b) {
            0 => 0,
            _ if over_exposed_white(raw) => 0,
            class => class,
        }
    }

    /// The saturation floor (0–1) of class label `class` (index + 1).
    pub fn saturation_floor(&self, class: u8) -> f64 {
        f64::from(self.sat_floor[class as usize]) / 256.0
    }

    /// Whether class index `class` is a ball to sort (not one recognised to be rejected).
    pub fn is_target(&self, class: usize) -> bool {
        self.targets.get(class).copied().unwrap_or(false)
    }

    /// The hue band (from–to, degrees) of class index `class`.
    pub fn band(&self, class: usize) -> [f64; 2] {
        self.bands[class]
    }

    /// The classes' colours, in class order.
    pub fn names(&self) -> &[BallColor] {
        &self.names
    }

    /// Whether a (white-balanced) pixel is class label `class`'s by hue (or within [`SHADE_DEG`]
    /// beyond its band, where no other band lies) with half its floors: the dark side of a ball
    /// lit from one side, which joins the ball's region but starts none.
    pub(crate) fn weakly(&self, class: u8, r: u8, g: u8, b: u8) -> bool {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        let c = class as usize;
        chroma > 0
            && self.shade_class[hue_bin(r, g, b, max, chroma)] == class as i32
            && 2 * max >= self.value_floor[c]
            && 2 * chroma * 256 >= self.sat_floor[c] * max
    }

    /// Class of a (white-balanced) pixel: index + 1, or 0 for none.
    #[inline(always)]
    pub fn classify(&self, r: u8, g: u8, b: u8) -> u8 {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        // Most of the board is black or white: out before the hue.
        if max < self.min_value || chroma * 256 < self.min_sat_q8 * max {
            return 0;
        }
        let class = self.hue_class[hue_bin(r, g, b, max, chroma)] as usize;
        if max < self.value_floor[class] || chroma * 256 < self.sat_floor[class] * max {
            0
        } else {
            class as u8
        }
    }
}

/// The [`HUE_BINS`] bin of a pixel's hue: exactly `⌊120·h⌋` for its sextant position `h`, by one
/// integer numerator times the chroma's reciprocal from [`RECIPROCALS`]. Exact, so the scalar
/// pass and the lanes (which compare with each edge's threshold, see `Lanes`) agree on every pixel.
/// Gray (chroma 0) is bin 0.
#[inline(always)]
fn hue_bin(r: i32, g: i32, b: i32, max: i32, chroma: i32) -> usize {
    let (num, sextant) = if max == r {
        (g - b, if g < b { 720 } else { 0 })
    } else if max == g {
        (b - r, 240)
    } else {
        (r - g, 480)
    };
    // 0 ≤ numerator ≤ 720 · 255.
    let numerator = (120 * num + sextant * chroma) as u32;
    (quotient(numerator, chroma as u8) as usize).min(HUE_BINS - 1)
}

/// `⌊a / c⌋` for `a · c < 2³¹` by [`RECIPROCALS`], without a division (0 for `c` = 0): the
/// classifying and the table's per-pixel work divides by a channel's value or chroma.
#[inline(always)]
pub(crate) fn quotient(a: u32, c: u8) -> u32 {
    ((u64::from(a) * u64::from(RECIPROCALS[c as usize])) >> 31) as u32
}

/// `⌈2³¹ / c⌉` for each chroma `c` (0 for 0): `⌊a · ⌈2³¹/c⌉ / 2³¹⌋ = ⌊a / c⌋` exactly whenever
/// `a · c < 2³¹`, far beyond any hue numerator (the excess `a·(⌈2³¹/c⌉·c − 2³¹)/(c·2³¹)` stays
/// under `1/c`, the least distance of `a/c` below the next integer).
const RECIPROCALS: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut c = 1;
    while c < 256 {
        t[c] = (1u32 << 31).div_ceil(c as u32);
        c += 1;
    }
    t
};

/// The least bin of each sextant index of [`Lanes`] plus 120 (the bins are `base − 120 + q` for
/// `q` of 0 to 240): red with green at or above blue, green, blue, red with blue above green.
#[cfg(target_arch = "x86_64")]
const SEXTANT_BASES: [i32; 4] = [0, 240, 480, 720];

/// A threshold no quotient reaches (they are at most 240).
#[cfg(target_arch = "x86_64")]
const NO_EDGE: u8 = u8::MAX;

/// The exact classification ([`ClassTable::classify_raw`]) of a block's 16 pixels in AVX2
/// lanes, for every block of the frame: half a block too dark or gray for any class (most of a
/// board) is left after its brightness and chroma, and where clutter makes every pixel a
/// candidate (a cork table lies in the warm bands) one pixel at a time would cost several times
/// as much. Nothing is looked up in memory: the channels are deinterleaved by byte shuffles and
/// balanced by the gains' own `f32` arithmetic (the tables are built by it, see [`balance`]),
/// eight pixels to a vector of 32-bit lanes; the hue and the floors' tests then take all 16 in
/// 16-bit lanes. No hue is computed: a pixel's segment of the hue table (the number of edges,
/// bins where the class changes, at or below its bin) is counted from its sextant and one
/// multiply-and-compare per edge within the sextant, exact in integers (a division, even in
/// `f32`, was the pass's longest wait on a table in the warm bands). The class and its floors are
/// then looked up by the segment in byte shuffles. Written with intrinsics because the compiler
/// does not vectorise the three-way hue.
#[cfg(target_arch = "x86_64")]
pub(crate) struct Lanes {
    gains: [f32; 3],
    /// A bin's segment is the number of edges (bins where the hue table's class changes) at or
    /// below it, counted per sextant (see [`SEXTANT_BASES`]): `before[k]` those below all of
    /// sextant `k`'s bins, and one table per edge within its bins, `within[j][k]` the `j`-th's
    /// least quotient `⌊120·(num + chroma) / chroma⌋` (1–240; [`NO_EDGE`] past the last).
    before: [u8; 16],
    within: Vec<[u8; 16]>,
    /// Per segment: its class label, and that class's saturation (×256) and value floors.
    labels: [u8; 16],
    sat_floors: [u8; 16],
    value_floors: [u8; 16],
    /// The lowest floors of all classes (see [`ClassTable`]).
    min_sat_q8: i32,
    min_value: i32,
}

#[cfg(target_arch = "x86_64")]
impl Lanes {
    /// The segments a byte shuffle looks up.
    const MAX_SEGMENTS: usize = 16;

    /// The lanes for `table` under `wb`; `None` for a hue table of more than
    /// [`Self::MAX_SEGMENTS`] runs of one class or a saturation floor of 1 (256/256, past a
    /// byte), which are classified one pixel at a time.
    pub fn new(table: &ClassTable, wb: &WhiteBalanceGains) -> Option<Self> {
        let edges: Vec<usize> = (1..HUE_BINS)
            .filter(|&bin| table.hue_class[bin] != table.hue_class[bin - 1])
            .collect();
        if edges.len() >= Self::MAX_SEGMENTS {
            return None;
        }
        let (mut labels, mut sat_floors, mut value_floors) = ([0; 16], [0; 16], [0; 16]);
        let starts = std::iter::once(0).chain(edges.iter().copied());
        for (segment, start) in starts.enumerate() {
            let label = table.hue_class[start];
            if label != 0 {
                labels[segment] = u8::try_from(label).ok()?;
                sat_floors[segment] = u8::try_from(table.sat_floor[label as usize]).ok()?;
                value_floors[segment] = u8::try_from(table.value_floor[label as usize]).ok()?;
            }
        }
        let (mut before, mut within) = ([0; 16], Vec::new());
        for (k, &base) in SEXTANT_BASES.iter().enumerate() {
            // Sextant `k`'s bins are `base − 120 + q` for quotients `q` of 0 to 240.
            let least = base - 120;
            before[k] = edges.iter().filter(|&&e| e as i32 <= least).count() as u8;
            let thresholds = edges
                .iter()
                .map(|&e| e as i32 - least)
                .filter(|t| (1..=240).contains(t));
            for (j, t) in thresholds.enumerate() {
                if within.len() == j {
                    within.push([NO_EDGE; 16]);
                }
                within[j][k] = t as u8;
            }
        }
        Some(Lanes {
            gains: wb.gains32(),
            before,
            within,
            labels,
            sat_floors,
            value_floors,
            min_sat_q8: table.min_sat_q8,
            min_value: table.min_value,
        })
    }

    /// Classes of the 16 packed RGB pixels of `block`; `None` when none has a class.
    #[target_feature(enable = "avx2")]
    pub fn classify16(&self, block: &[u8; 48]) -> Option<[u8; 16]> {
        use std::arch::x86_64::*;
        // Pixels 8·half to 8·half + 7 balanced, in 32-bit lanes: [r, g, b, max, chroma, white
        // (an over-exposed white's mask), candidate (the mask of those some class may take)].
        let half = |half: usize| -> [__m256i; 7] {
            // SAFETY: two unaligned 16-byte loads inside the block's 48 bytes (at 24·half and
            // 24·half + 8, ending by 48), loads of 16-byte arrays; AVX2 is enabled here.
            unsafe {
                let at = block.as_ptr().add(24 * half);
                let (a, b) = (_mm_loadu_si128(at.cast()), _mm_loadu_si128(at.add(8).cast()));
                // Channel `c` of pixels 0–4 from `a`, of pixels 5–7 from `b` (8 bytes on): byte
                // 3·i + c of the block, its lane −1 (zero) where the other load holds the pixel.
                let channel = |c: i8| {
                    let pick = |pixels: std::ops::Range<i8>, start: i8| {
                        let lanes: [i8; 16] = std::array::from_fn(|i| {
                            if pixels.contains(&(i as i8)) {
                                3 * i as i8 + c - start
                            } else {
                                -1
                            }
                        });
                        _mm_loadu_si128(lanes.as_ptr().cast())
                    };
                    _mm256_cvtepu8_epi32(_mm_or_si128(
                        _mm_shuffle_epi8(a, pick(0..5, 0)),
                        _mm_shuffle_epi8(b, pick(5..8, 8)),
                    ))
                };
                let [raw_r, raw_g, raw_b] = [channel(0), channel(1), channel(2)];
                // As `balance`: ⌊v·g + ½⌋, at most 255.
                let balance = |v: __m256i, gain: f32| {
                    let scaled = _mm256_add_ps(
                        _mm256_mul_ps(_mm256_cvtepi32_ps(v), _mm256_set1_ps(gain)),
                        _mm256_set1_ps(0.5),
                    );
                    _mm256_min_epi32(_mm256_cvttps_epi32(scaled), _mm256_set1_epi32(255))
                };
                let (r, g, b) = (
                    balance(raw_r, self.gains[0]),
                    balance(raw_g, self.gains[1]),
                    balance(raw_b, self.gains[2]),
                );
                // An over-exposed white: two channels clipped (each clipped one adds −1), all
                // three above half scale.
                let clip = _mm256_set1_epi32(CLIPPED as i32 - 1);
                let n_clipped = _mm256_add_epi32(
                    _mm256_add_epi32(_mm256_cmpgt_epi32(raw_r, clip), _mm256_cmpgt_epi32(raw_g, clip)),
                    _mm256_cmpgt_epi32(raw_b, clip),
                );
                let low = _mm256_min_epi32(_mm256_min_epi32(raw_r, raw_g), raw_b);
                let white = _mm256_and_si256(
                    _mm256_cmpgt_epi32(_mm256_set1_epi32(-1), n_clipped),
                    _mm256_cmpgt_epi32(low, _mm256_set1_epi32(127)),
                );
                let max = _mm256_max_epi32(_mm256_max_epi32(r, g), b);
                let chroma = _mm256_sub_epi32(max, _mm256_min_epi32(_mm256_min_epi32(r, g), b));
                // Too dark or too gray for every class (most of a board, a clean table): as
                // `ClassTable::classify`'s early exit, before the hue.
                let candidate = _mm256_andnot_si256(
                    _mm256_cmpgt_epi32(_mm256_set1_epi32(self.min_value), max),
                    _mm256_cmpgt_epi32(
                        _mm256_slli_epi32::<8>(chroma),
                        _mm256_sub_epi32(
                            _mm256_mullo_epi32(_mm256_set1_epi32(self.min_sat_q8), max),
                            _mm256_set1_epi32(1),
                        ),
                    ),
                );
                [r, g, b, max, chroma, white, candidate]
            }
        };
        // One test for the block, not one a half: on a table where candidates come and go the
        // branch would be mispredicted, and a non-candidate fails every class's floors below.
        let (low, high) = (half(0), half(1));
        let any = _mm256_or_si256(low[6], high[6]);
        if _mm256_testz_si256(any, any) == 1 {
            return None;
        }
        // All 16 in 16-bit lanes. The packing interleaves the halves by 128-bit lane: the lanes
        // hold pixels 0–3, 8–11, 4–7, 12–15, put back in order only as bytes at the end.
        let [r, g, b, max, chroma, white] = std::array::from_fn(|k| _mm256_packs_epi32(low[k], high[k]));
        let set1 = |v: i16| _mm256_set1_epi16(v);
        let is_r = _mm256_cmpeq_epi16(max, r);
        let is_g = _mm256_andnot_si256(is_r, _mm256_cmpeq_epi16(max, g));
        let num = _mm256_blendv_epi8(
            _mm256_blendv_epi8(_mm256_sub_epi16(r, g), _mm256_sub_epi16(b, r), is_g),
            _mm256_sub_epi16(g, b),
            is_r,
        );
        // The sextant's index into `SEXTANT_BASES`, each lane's high byte 0x80 for the shuffles.
        let sextant = _mm256_blendv_epi8(
            _mm256_blendv_epi8(set1(i16::MIN | 2), set1(i16::MIN | 1), is_g),
            _mm256_or_si256(
                _mm256_and_si256(_mm256_cmpgt_epi16(b, g), set1(3)),
                set1(i16::MIN),
            ),
            is_r,
        );
        // The bin is at or above an edge of quotient threshold `t` exactly when
        // 120·(num + chroma) ≥ t·chroma, both at most 65 025 and compared unsigned (a saturating
        // difference of zero); no quotient is computed. A gray pixel (chroma 0, its divisor 1)
        // is at no edge's threshold, bin 0.
        let scaled = _mm256_mullo_epi16(_mm256_add_epi16(num, chroma), set1(120));
        let divisor = _mm256_max_epi16(chroma, set1(1));
        // SAFETY: loads of 16-byte arrays; AVX2 is enabled here.
        let lookup = |table: &[u8; 16], index: __m256i| unsafe {
            _mm256_shuffle_epi8(
                _mm256_broadcastsi128_si256(_mm_loadu_si128(table.as_ptr().cast())),
                index,
            )
        };
        let segment = self.within.iter().fold(lookup(&self.before, sextant), |n, t| {
            let at = _mm256_mullo_epi16(lookup(t, sextant), divisor);
            let reached = _mm256_cmpeq_epi16(_mm256_subs_epu16(at, scaled), _mm256_setzero_si256());
            _mm256_sub_epi16(n, reached)
        });
        // Its label and floors by byte shuffles of the segment tables.
        let index = _mm256_or_si256(segment, set1(i16::MIN));
        let (class, sat, value) = (
            lookup(&self.labels, index),
            lookup(&self.sat_floors, index),
            lookup(&self.value_floors, index),
        );
        // Kept: bright enough (value ≤ max) and saturated enough (sat·max ≤ 256·chroma, both up
        // to 65 280: compared unsigned, as a saturating difference of zero), and no white.
        let dim = _mm256_cmpgt_epi16(value, max);
        let saturated = _mm256_cmpeq_epi16(
            _mm256_subs_epu16(_mm256_mullo_epi16(sat, max), _mm256_slli_epi16::<8>(chroma)),
            _mm256_setzero_si256(),
        );
        let kept = _mm256_andnot_si256(_mm256_or_si256(dim, white), saturated);
        let classes = _mm256_and_si256(kept, class);
        // Labels are below 256: to bytes (pixels 0–3, 8–11 from the low 128-bit lane, 4–7, 12–15
        // from the high one), then in order.
        let bytes = _mm_packus_epi16(
            _mm256_castsi256_si128(classes),
            _mm256_extracti128_si256::<1>(classes),
        );
        let order = _mm_setr_epi8(0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7, 12, 13, 14, 15);
        let mut out = [0u8; 16];
        // SAFETY: an unaligned 16-byte store into `out`; AVX2 is enabled here.
        unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), _mm_shuffle_epi8(bytes, order)) };
        Some(out)
    }
}

/// A conservative, vectorisable test over 16 pixels at a time: false only when no pixel of the
/// block can belong to any class, so the exact per-pixel test runs only on the few blocks with
/// saturated, bright pixels. Fixed-point gains (rounded up) and one level of slack on value and
/// two on chroma cover the rounding of the exact 8-bit white-balance tables.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BlockPrefilter {
    /// Gains in Q9, rounded up (gains are at most 12, so they fit an i16).
    gain_q9: [i16; 3],
    value_floor: i16,
    sat_q6: i16,
}

impl BlockPrefilter {
    pub const PIXELS: usize = 16;

    pub fn new(table: &ClassTable, wb: &WhiteBalanceGains) -> Self {
        BlockPrefilter {
            gain_q9: wb.gains.map(|g| (g * 512.0).ceil().min(i16::MAX as f64) as i16),
            value_floor: table.min_value as i16,
            // q8 → q6, rounded down.
            sat_q6: (table.min_sat_q8 / 4) as i16,
        }
    }

    /// `block` holds up to [`Self::PIXELS`] packed RGB pixels; a short tail block is always
    /// passed to the exact test.
    #[inline(always)]
    pub fn any(&self, block: &[u8]) -> bool {
        let Ok(block) = <&[u8; 48]>::try_from(block) else {
            return true;
        };
        // Deinterleave, then 16-bit signed lanes throughout (SSE2 has signed min/max and the
        // high-half multiply): v·g = ((v << 7) · g_q9) >> 16.
        let (mut r, mut g, mut b) = ([0i16; 16], [0i16; 16], [0i16; 16]);
        for i in 0..16 {
            r[i] = (block[3 * i] as i16) << 7;
            g[i] = (block[3 * i + 1] as i16) << 7;
            b[i] = (block[3 * i + 2] as i16) << 7;
        }
        let scale = |v: i16, gain: i16| (((v as i32 * gain as i32) >> 16) as i16).min(255);
        let mut hit = 0i16;
        for i in 0..16 {
            let (r, g, b) = (
                scale(r[i], self.gain_q9[0]),
                scale(g[i], self.gain_q9[1]),
                scale(b[i], self.gain_q9[2]),
            );
            let max = r.max(g).max(b);
            let chroma = max - r.min(g).min(b);
            let bright = (max + 1 >= self.value_floor) as i16;
            let saturated = ((chroma + 2) * 64 >= self.sat_q6 * (max - 1)) as i16;
            hit |= bright & saturated;
        }
        hit != 0
    }
}

/// Whether `hue` lies in the band from `h0` counter-clockwise to `h1`.
pub(crate) fn hue_in(hue: f64, h0: f64, h1: f64) -> bool {
    if h0 <= h1 {
        hue >= h0 && hue < h1
    } else {
        hue >= h0 || hue < h1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `⌊120·h⌋` by integer division alone: the reference for both bin computations.
    fn exact_bin(r: i32, g: i32, b: i32) -> usize {
        let max = r.max(g).max(b);
        let c = max - r.min(g).min(b);
        if c == 0 {
            return 0;
        }
        let (num, sextant) = if max == r {
            (g - b, 0)
        } else if max == g {
            (b - r, 2)
        } else {
            (r - g, 4)
        };
        (120 * (num + sextant * c)).div_euclid(c).rem_euclid(720) as usize
    }

    #[test]
    fn hue_bins_are_exact() {
        for r in (0..=255).step_by(5) {
            for g in (0..=255).step_by(3) {
                for b in 0..=255 {
                    let max = r.max(g).max(b);
                    let chroma = max - r.min(g).min(b);
                    assert_eq!(hue_bin(r, g, b, max, chroma), exact_bin(r, g, b), "{r} {g} {b}");
                }
            }
        }
        // Where a hue in floating degrees lands a bin low: 2 + 1/20 sextants is bin 246 exactly.
        assert_eq!(hue_bin(0, 20, 1, 20, 20), 246);
        assert_eq!(hue_bin(255, 0, 255, 255, 255), 600);
    }

    /// Pixels near every decision: grays, clipped whites, band edges, dim and pale colours.
    fn pixel() -> impl Strategy<Value = [u8; 3]> {
        prop_oneof![
            any::<[u8; 3]>(),
            (200u8..=255, 200u8..=255, 100u8..=255).prop_map(|(a, b, c)| [a, b, c]),
            (0u8..=255, 0u8..=40).prop_map(|(v, d)| [v, v.saturating_sub(d), v.saturating_sub(d / 2)]),
        ]
    }

    #[cfg(target_arch = "x86_64")]
    proptest! {
        #[test]
        fn lanes_classify_as_the_scalar_pass(
            block in prop::collection::vec(pixel(), 16),
            gains in prop::array::uniform3(0.3f64..3.0),
        ) {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return Ok(());
            }
            let table = ClassTable::new(&crate::VisionConfig::default().classes).expect("default classes");
            let (lanes, scalar) = both_passes(&table, &WhiteBalanceGains::from_gains(gains), &block);
            prop_assert_eq!(lanes, scalar);
        }

        /// Tables of up to seven classes with gaps between them (up to 15 edges), their floors at
        /// random.
        #[test]
        fn lanes_classify_any_table_as_the_scalar_pass(
            block in prop::collection::vec(pixel(), 16),
            cuts in prop::collection::btree_set(1u32..719, 2..15),
            turn in 0u32..720,
            floors in prop::collection::vec((0.0f64..0.6, 0.0f64..0.5), 7),
        ) {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return Ok(());
            }
            // Consecutive cuts bound a class's band (from `turn` on, so one band may wrap).
            let cuts: Vec<f64> = cuts.iter().map(|&c| f64::from((c + turn) % 720) / 2.0).collect();
            let classes: Vec<ColorClass> = cuts
                .chunks_exact(2)
                .zip(&floors)
                .enumerate()
                .map(|(i, (band, &(min_saturation, min_value)))| ColorClass {
                    name: format!("class{i}").into(),
                    hue_deg: [band[0], band[1]],
                    min_saturation,
                    min_value,
                    target: true,
                })
                .collect();
            let table = ClassTable::new(&classes).expect("disjoint bands");
            let (lanes, scalar) = both_passes(&table, &WhiteBalanceGains::from_gains([1.0; 3]), &block);
            prop_assert_eq!(lanes, scalar);
        }
    }

    /// Every colour of the default table, and of one with 15 edges: the lanes' segment count
    /// meets each edge's threshold exactly where the bin does.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn lanes_classify_every_colour_as_the_scalar_pass() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let many: Vec<ColorClass> = (0..8)
            .map(|i| ColorClass {
                name: format!("class{i}").into(),
                // Seven bands of 40° with gaps of 5°, the first wrapping through 0°, and one
                // touching the last: 15 edges.
                hue_deg: [
                    (i as f64 * 45.0 + 340.0) % 360.0,
                    (i as f64 * 45.0 + 20.0) % 360.0,
                ],
                min_saturation: 0.0,
                min_value: 0.0,
                target: true,
            })
            .take(7)
            .chain(std::iter::once(ColorClass {
                name: "last".into(),
                hue_deg: [290.0, 330.0],
                min_saturation: 0.2,
                min_value: 0.1,
                target: false,
            }))
            .collect();
        let default = crate::VisionConfig::default().classes;
        for classes in [&default, &many] {
            let table = ClassTable::new(classes).expect("disjoint bands");
            let wb = WhiteBalanceGains::identity();
            let mut differ = 0;
            for r in 0..=255u8 {
                for g in 0..=255u8 {
                    for b0 in (0..=255u8).step_by(16) {
                        let block: Vec<[u8; 3]> = (b0..=b0 + 15).map(|b| [r, g, b]).collect();
                        let (lanes, scalar) = both_passes(&table, &wb, &block);
                        differ += lanes.iter().zip(&scalar).filter(|(a, b)| a != b).count();
                    }
                }
            }
            assert_eq!(differ, 0, "{} classes", classes.len());
        }
    }

    /// A block's 16 classes by the lanes and one pixel at a time (the CPU has AVX2).
    #[cfg(target_arch = "x86_64")]
    fn both_passes(table: &ClassTable, wb: &WhiteBalanceGains, block: &[[u8; 3]]) -> (Vec<u8>, Vec<u8>) {
        let bytes: Vec<u8> = block.iter().flatten().copied().collect();
        let bytes: &[u8; 48] = bytes.as_slice().try_into().expect("16 pixels");
        let lanes = Lanes::new(table, wb).expect("at most 15 edges, floors below 1");
        // SAFETY: the callers checked for AVX2.
        let lanes = unsafe { lanes.classify16(bytes) }.unwrap_or([0; 16]);
        let scalar = block.iter().map(|&p| table.classify_raw(wb, p)).collect();
        (lanes.to_vec(), scalar)
    }
}
