//! The classifying pass's AVX2 lanes: a block of 16 pixels white-balanced and labelled at
//! once, exactly as [`Bands::classify_raw`] labels each. Owns no table of its own: it compiles
//! one from the [`Bands`] and the frame's gains, and must agree with them on every pixel (the
//! tests check every colour).

use super::{Bands, HUE_BINS};
use crate::white_balance::{CLIPPED, WhiteBalanceGains};

/// The least bin of each sextant index of [`Lanes`] plus 120 (the bins are `base − 120 + q` for
/// `q` of 0 to 240): red with green at or above blue, green, blue, red with blue above green.
const SEXTANT_BASES: [i32; 4] = [0, 240, 480, 720];

/// The edges within a sextant's bins [`Lanes`] counts in a loop of fixed length (the course's
/// bands have at most three; more take a loop over them all).
const FEW_EDGES: usize = 3;

/// A threshold no quotient reaches (they are at most 240).
const NO_EDGE: u8 = u8::MAX;

/// The exact classification ([`Bands::classify_raw`]) of a block's 16 pixels in AVX2
/// lanes, for every block of the frame: a block too dark or gray for any class (most of a board)
/// is left after its brightness and chroma, and where clutter makes every pixel a candidate (a
/// cork table lies in the warm bands) one pixel at a time would cost several times as much.
/// Nothing is looked up in memory: the channels are deinterleaved by byte shuffles and balanced
/// by the gains' own `f32` arithmetic (the tables are built by it, see
/// [`balance`](crate::white_balance::balance)), eight pixels to a vector of 32-bit lanes; the
/// hue and the floors' tests then take all 16 in 16-bit lanes. No hue is computed: a pixel's segment of the hue table (the number of edges,
/// bins where the class changes, at or below its bin) is counted from its sextant and one
/// multiply-and-compare per edge within the sextant, exact in integers (a division, even in
/// `f32`, was the pass's longest wait on a table in the warm bands). The class and its floors are
/// then looked up by the segment in byte shuffles. Written with intrinsics because the compiler
/// does not vectorise the three-way hue.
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
    /// The lowest floors of all bands (see [`Bands`]).
    min_sat_q8: i32,
    min_value: i32,
    /// Per sextant index (see [`SEXTANT_BASES`]), the lowest floors of the bands that
    /// meet its bins; 255 (which all but the brightest, purest pixels miss) where none does.
    sextant_sat: [u8; 16],
    sextant_value: [u8; 16],
}

impl Lanes {
    /// The segments a byte shuffle looks up.
    const MAX_SEGMENTS: usize = 16;

    /// The lanes for `table` under `wb`; `None` for a hue table of more than
    /// [`Self::MAX_SEGMENTS`] runs of one class or a saturation floor of 1 (256/256, past a
    /// byte), which are classified one pixel at a time.
    pub fn new(table: &Bands, wb: &WhiteBalanceGains) -> Option<Self> {
        let edges: Vec<usize> = (1..HUE_BINS)
            .filter(|&bin| table.hue_label[bin] != table.hue_label[bin - 1])
            .collect();
        if edges.len() >= Self::MAX_SEGMENTS {
            return None;
        }
        let (mut labels, mut sat_floors, mut value_floors) = ([0; 16], [0; 16], [0; 16]);
        let starts = std::iter::once(0).chain(edges.iter().copied());
        for (segment, start) in starts.enumerate() {
            let label = table.hue_label[start];
            if label != 0 {
                labels[segment] = u8::try_from(label).ok()?;
                sat_floors[segment] = u8::try_from(table.sat_floor[label as usize]).ok()?;
                value_floors[segment] = u8::try_from(table.value_floor[label as usize]).ok()?;
            }
        }
        let (mut before, mut within) = ([0; 16], Vec::new());
        let (mut sextant_sat, mut sextant_value) = ([u8::MAX; 16], [u8::MAX; 16]);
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
            let bins = least.max(0) as usize..=(base + 120).min(HUE_BINS as i32 - 1) as usize;
            for &label in table.hue_label[bins].iter().filter(|&&label| label != 0) {
                let floor = |floors: &[i32; 256]| u8::try_from(floors[label as usize]).unwrap_or(u8::MAX);
                sextant_sat[k] = sextant_sat[k].min(floor(&table.sat_floor));
                sextant_value[k] = sextant_value[k].min(floor(&table.value_floor));
            }
        }
        // Never reached, as past the last edge: the usual tables take a loop of fixed length.
        within.resize(within.len().max(FEW_EDGES), [NO_EDGE; 16]);
        Some(Lanes {
            gains: wb.gains32(),
            before,
            within,
            labels,
            sat_floors,
            value_floors,
            min_sat_q8: table.min_sat_q8,
            min_value: table.min_value,
            sextant_sat,
            sextant_value,
        })
    }

    /// Classes of the 16 packed RGB pixels of `block`; `None` when none has a class (the run
    /// emitter then closes any open run at once, and a block of a table in the warm bands whose
    /// pixels all miss their floors costs it no more than a gray one).
    #[target_feature(enable = "avx2")]
    #[inline]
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
                // `Bands::classify`'s early exit, before the hue.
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
        // SAFETY: loads of 16-byte arrays; AVX2 is enabled here.
        let lookup = |table: &[u8; 16], index: __m256i| unsafe {
            _mm256_shuffle_epi8(
                _mm256_broadcastsi128_si256(_mm_loadu_si128(table.as_ptr().cast())),
                index,
            )
        };
        // Bright and saturated enough for some class whose band meets its sextant: most of a
        // warm table's candidates lie, after the white balance, in the blue sextant, where the
        // course's bands have none, and are left here, before the edges are counted.
        let saturated = |sat: __m256i| {
            _mm256_cmpeq_epi16(
                _mm256_subs_epu16(_mm256_mullo_epi16(sat, max), _mm256_slli_epi16::<8>(chroma)),
                _mm256_setzero_si256(),
            )
        };
        let possible = _mm256_andnot_si256(
            _mm256_cmpgt_epi16(lookup(&self.sextant_value, sextant), max),
            saturated(lookup(&self.sextant_sat, sextant)),
        );
        if _mm256_testz_si256(possible, possible) == 1 {
            return None;
        }
        // The bin is at or above an edge of quotient threshold `t` exactly when
        // 120·(num + chroma) ≥ t·chroma, both at most 65 025 and compared unsigned (a saturating
        // difference of zero); no quotient is computed. A gray pixel (chroma 0, its divisor 1)
        // is at no edge's threshold, bin 0.
        let scaled = _mm256_mullo_epi16(_mm256_add_epi16(num, chroma), set1(120));
        let divisor = _mm256_max_epi16(chroma, set1(1));
        let count = |n: __m256i, t: &[u8; 16]| {
            let at = _mm256_mullo_epi16(lookup(t, sextant), divisor);
            let reached = _mm256_cmpeq_epi16(_mm256_subs_epu16(at, scaled), _mm256_setzero_si256());
            _mm256_sub_epi16(n, reached)
        };
        let before = lookup(&self.before, sextant);
        // The usual few edges a sextant in a loop of fixed length, unrolled.
        let segment = match <&[[u8; 16]; FEW_EDGES]>::try_from(self.within.as_slice()) {
            Ok(few) => few.iter().fold(before, count),
            Err(_) => self.within.iter().fold(before, count),
        };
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
        let kept = _mm256_andnot_si256(_mm256_or_si256(dim, white), saturated(sat));
        let classes = _mm256_and_si256(kept, class);
        // Labels are below 256: to bytes (pixels 0–3, 8–11 from the low 128-bit lane, 4–7, 12–15
        // from the high one), then in order.
        let bytes = _mm_packus_epi16(
            _mm256_castsi256_si128(classes),
            _mm256_extracti128_si256::<1>(classes),
        );
        if _mm_testz_si128(bytes, bytes) == 1 {
            return None;
        }
        let order = _mm_setr_epi8(0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7, 12, 13, 14, 15);
        let mut out = [0u8; 16];
        // SAFETY: an unaligned 16-byte store into `out`; AVX2 is enabled here.
        unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), _mm_shuffle_epi8(bytes, order)) };
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bands::Band;
    use proptest::prelude::*;

    /// The course's bands: red, orange, yellow, green and (apart, brighter) pink.
    fn course() -> Vec<Band> {
        let band = |hue_deg, min_saturation, min_value| Band {
            hue_deg,
            min_saturation,
            min_value,
        };
        vec![
            band([347.0, 17.0], 0.3, 0.12),
            band([17.0, 37.5], 0.4, 0.12),
            band([37.5, 59.0], 0.4, 0.12),
            band([59.0, 170.0], 0.35, 0.12),
            band([300.0, 347.0], 0.35, 0.35),
        ]
    }

    /// Pixels near every decision: grays, clipped whites, band edges, dim and pale colours.
    fn pixel() -> impl Strategy<Value = [u8; 3]> {
        prop_oneof![
            any::<[u8; 3]>(),
            (200u8..=255, 200u8..=255, 100u8..=255).prop_map(|(a, b, c)| [a, b, c]),
            (0u8..=255, 0u8..=40).prop_map(|(v, d)| [v, v.saturating_sub(d), v.saturating_sub(d / 2)]),
        ]
    }

    proptest! {
        #[test]
        fn lanes_classify_as_the_scalar_pass(
            block in prop::collection::vec(pixel(), 16),
            gains in prop::array::uniform3(0.3f64..3.0),
        ) {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return Ok(());
            }
            let table = Bands::new(&course()).expect("the course's bands");
            let wb = WhiteBalanceGains::from_gains(gains);
            let lanes = Lanes::new(&table, &wb).expect("at most 15 edges, floors below 1");
            let (lanes, scalar) = both_passes(&lanes, &table, &wb, &block);
            prop_assert_eq!(lanes, scalar);
        }

        /// Tables of up to seven bands with gaps between them (up to 15 edges), their floors at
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
            let bands: Vec<Band> = cuts
                .chunks_exact(2)
                .zip(&floors)
                .map(|(band, &(min_saturation, min_value))| Band {
                    hue_deg: [band[0], band[1]],
                    min_saturation,
                    min_value,
                })
                .collect();
            let table = Bands::new(&bands).expect("disjoint bands");
            let wb = WhiteBalanceGains::identity();
            let lanes = Lanes::new(&table, &wb).expect("at most 15 edges, floors below 1");
            let (lanes, scalar) = both_passes(&lanes, &table, &wb, &block);
            prop_assert_eq!(lanes, scalar);
        }
    }

    /// Every colour of the course's table, and of one with 15 edges: the lanes' segment count
    /// meets each edge's threshold exactly where the bin does.
    #[test]
    fn lanes_classify_every_colour_as_the_scalar_pass() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let many: Vec<Band> = (0..7)
            .map(|i| Band {
                // Seven bands of 40° with gaps of 5°, the first wrapping through 0°, and one
                // touching the last: 15 edges.
                hue_deg: [
                    (i as f64 * 45.0 + 340.0) % 360.0,
                    (i as f64 * 45.0 + 20.0) % 360.0,
                ],
                min_saturation: 0.0,
                min_value: 0.0,
            })
            .chain(std::iter::once(Band {
                hue_deg: [290.0, 330.0],
                min_saturation: 0.2,
                min_value: 0.1,
            }))
            .collect();
        for bands in [&course(), &many] {
            let table = Bands::new(bands).expect("disjoint bands");
            let wb = WhiteBalanceGains::identity();
            let lanes = Lanes::new(&table, &wb).expect("at most 15 edges, floors below 1");
            let mut differ = 0;
            for r in 0..=255u8 {
                for g in 0..=255u8 {
                    for b0 in (0..=255u8).step_by(16) {
                        let block: Vec<[u8; 3]> = (b0..=b0 + 15).map(|b| [r, g, b]).collect();
                        let (fast, scalar) = both_passes(&lanes, &table, &wb, &block);
                        differ += fast.iter().zip(&scalar).filter(|(a, b)| a != b).count();
                    }
                }
            }
            assert_eq!(differ, 0, "{} bands", bands.len());
        }
    }

    /// A block's 16 classes by `lanes` (of `table` under `wb`) and one pixel at a time (the CPU
    /// has AVX2).
    fn both_passes(
        lanes: &Lanes,
        table: &Bands,
        wb: &WhiteBalanceGains,
        block: &[[u8; 3]],
    ) -> (Vec<u8>, Vec<u8>) {
        let bytes: Vec<u8> = block.iter().flatten().copied().collect();
        let bytes: &[u8; 48] = bytes.as_slice().try_into().expect("16 pixels");
        // SAFETY: the callers checked for AVX2.
        let lanes = unsafe { lanes.classify16(bytes) }.unwrap_or([0; 16]);
        let scalar = block.iter().map(|&p| table.classify_raw(wb, p)).collect();
        (lanes.to_vec(), scalar)
    }
}
