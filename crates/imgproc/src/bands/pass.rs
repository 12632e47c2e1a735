//! The single pass over a frame: every pixel white-balanced and labelled, blocks of no label
//! skipped by a prefilter, and the labels emitted as runs, the regions' material.

use super::Bands;
#[cfg(target_arch = "x86_64")]
use super::lanes::Lanes;
use crate::regions::Run;
use crate::white_balance::WhiteBalanceGains;

impl Bands {
    /// The runs of equal label of packed RGB frame `rgb`, `w` pixels wide, under white balance
    /// `wb`: the single pass over the frame. On CPUs with AVX2 (picked at run time, as `memchr` does)
    /// every block is classified eight pixels at a time ([`Lanes`]), which clears a block of no
    /// class after its brightness and chroma alone; elsewhere a conservative prefilter clears
    /// such blocks and the rest are classified one pixel at a time. Results are identical.
    pub fn runs(&self, rgb: &[u8], w: usize, wb: &WhiteBalanceGains) -> Vec<Run> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2")
            && let Some(lanes) = Lanes::new(self, wb)
        {
            // SAFETY: the CPU has just been checked to support AVX2.
            return unsafe { self.runs_avx2(rgb, w, wb, &lanes) };
        }
        self.runs_portable(rgb, w, wb)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn runs_avx2(&self, rgb: &[u8], w: usize, wb: &WhiteBalanceGains, lanes: &Lanes) -> Vec<Run> {
        emit_runs(rgb, w, |block| match <&[u8; 48]>::try_from(block) {
            // A closure inherits the function's AVX2.
            Ok(full) => lanes.classify16(full),
            Err(_) => Some(self.classify_pixels(wb, block)),
        })
    }

    fn runs_portable(&self, rgb: &[u8], w: usize, wb: &WhiteBalanceGains) -> Vec<Run> {
        let prefilter = BlockPrefilter::new(self, wb);
        emit_runs(rgb, w, |block| {
            prefilter.any(block).then(|| self.classify_pixels(wb, block))
        })
    }

    /// The classes of a block's packed pixels, one at a time.
    #[inline(always)]
    fn classify_pixels(&self, wb: &WhiteBalanceGains, block: &[u8]) -> [u8; BLOCK] {
        let mut classes = [0u8; BLOCK];
        for (c, px) in classes.iter_mut().zip(block.chunks_exact(3)) {
            *c = self.classify_raw(wb, [px[0], px[1], px[2]]);
        }
        classes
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

    pub fn new(table: &Bands, wb: &WhiteBalanceGains) -> Self {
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

/// Pixels a block holds: the prefilter's and the lanes' width.
const BLOCK: usize = BlockPrefilter::PIXELS;

/// The runs of equal class of a packed RGB frame `w` pixels wide, row by row, from the classes
/// of each block of [`BLOCK`] pixels (`classes_of`: `None` when no pixel of it has a class).
#[inline(always)]
fn emit_runs(rgb: &[u8], w: usize, classes_of: impl Fn(&[u8]) -> Option<[u8; BLOCK]>) -> Vec<Run> {
    let mut runs = Vec::with_capacity(4096);
    for (y, row) in rgb.chunks_exact(w.max(1) * 3).enumerate() {
        let y = y as u32;
        let (mut current, mut start) = (0u8, 0usize);
        for (k, block) in row.chunks(BLOCK * 3).enumerate() {
            let x0 = k * BLOCK;
            let Some(classes) = classes_of(block) else {
                // No pixel here has a class: close any open run at the block's start.
                if current != 0 {
                    runs.push(Run {
                        y,
                        x0: start as u32,
                        x1: x0 as u32,
                        class: current,
                    });
                    current = 0;
                }
                continue;
            };
            let mut changes = changes(&classes, current) & ((1u32 << (block.len() / 3)) - 1);
            while changes != 0 {
                let i = changes.trailing_zeros() as usize;
                changes &= changes - 1;
                if current != 0 {
                    runs.push(Run {
                        y,
                        x0: start as u32,
                        x1: (x0 + i) as u32,
                        class: current,
                    });
                }
                (current, start) = (classes[i], x0 + i);
            }
        }
        if current != 0 {
            runs.push(Run {
                y,
                x0: start as u32,
                x1: w as u32,
                class: current,
            });
        }
    }
    runs
}

/// Bit `i` set where `classes[i]` differs from the class before it (`before` for the first):
/// the bytes compared with themselves one byte on, in one SSE2 word (every x86-64 CPU has it).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn changes(classes: &[u8; BLOCK], before: u8) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: an unaligned 16-byte load of a 16-byte array; SSE2 is part of x86-64.
    let same = unsafe {
        let now = _mm_loadu_si128(classes.as_ptr().cast());
        let shifted = _mm_or_si128(_mm_slli_si128::<1>(now), _mm_cvtsi32_si128(i32::from(before)));
        _mm_movemask_epi8(_mm_cmpeq_epi8(now, shifted)) as u32
    };
    !same & 0xffff
}

/// Bit `i` set where `classes[i]` differs from the class before it (`before` for the first):
/// the bytes compared in one 128-bit word, each differing byte's bits folded into its lowest,
/// and those gathered by a multiply (most of a block goes on in one class, so only the set bits
/// are visited).
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn changes(classes: &[u8; BLOCK], before: u8) -> u32 {
    let now = u128::from_le_bytes(*classes);
    let mut x = now ^ ((now << 8) | u128::from(before));
    x |= x >> 4;
    x |= x >> 2;
    x |= x >> 1;
    let x = x & 0x0101_0101_0101_0101_0101_0101_0101_0101;
    // Eight bytes' low bits, one per byte, into the top byte of the product.
    let gather = |half: u64| ((half.wrapping_mul(0x0102_0408_1020_4080)) >> 56) as u32;
    gather(x as u64) | (gather((x >> 64) as u64) << 8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bands::Band;
    use rand::rngs::SmallRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn changes_mark_where_the_class_differs_from_the_one_before() {
        let mut classes = [0u8; BLOCK];
        classes[..6].copy_from_slice(&[1, 1, 2, 2, 0, 0]);
        classes[15] = 7;
        assert_eq!(changes(&classes, 0), 1 << 0 | 1 << 2 | 1 << 4 | 1 << 15);
        // A run open from the block before goes on, or ends at the block's first pixel.
        assert_eq!(changes(&classes, 1), 1 << 2 | 1 << 4 | 1 << 15);
        assert_eq!(changes(&[3; BLOCK], 3), 0);
        assert_eq!(changes(&[3; BLOCK], 0), 1);
        let alternating: [u8; BLOCK] = std::array::from_fn(|i| (i % 2) as u8 * 200);
        assert_eq!(changes(&alternating, 0), 0xfffe);
    }

    #[test]
    fn dispatched_and_portable_passes_agree() {
        let band = |hue_deg, min_saturation| Band {
            hue_deg,
            min_saturation,
            min_value: 0.12,
        };
        let bands = Bands::new(&[
            band([347.0, 17.0], 0.3),
            band([17.0, 37.5], 0.4),
            band([37.5, 59.0], 0.4),
            band([59.0, 170.0], 0.35),
        ])
        .unwrap();
        // An odd width (a short tail block on every row), a gray board with noise, discs of
        // the four bands' colours and a warm cast.
        let (w, h) = (803usize, 397usize);
        let discs: [(f64, f64, [f64; 3]); 4] = [
            (100.5, 100.5, [150.0, 28.0, 36.0]),
            (300.2, 200.7, [155.0, 78.0, 28.0]),
            (500.9, 300.1, [145.0, 135.0, 26.0]),
            (795.0, 50.0, [62.0, 135.0, 48.0]),
        ];
        let mut rng = SmallRng::seed_from_u64(7);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f64, y as f64);
                let base = discs
                    .iter()
                    .find(|(cx, cy, _)| (fx - cx).powi(2) + (fy - cy).powi(2) <= 256.0)
                    .map_or([120.0; 3], |d| d.2);
                for (v, cast) in base.iter().zip([1.1, 1.0, 0.8]) {
                    rgb.push((v * cast + rng.random_range(-12.0f64..12.0)).clamp(0.0, 255.0) as u8);
                }
            }
        }
        let wb = WhiteBalanceGains::from_gains([0.95, 1.0, 1.2]);
        let fast = bands.runs(&rgb, w, &wb);
        let portable = bands.runs_portable(&rgb, w, &wb);
        // And both equal the plain per-pixel labelling without any prefilter.
        let mut plain = Vec::new();
        for y in 0..h {
            let mut current = (0u8, 0usize);
            for x in 0..=w {
                let label = if x < w {
                    let i = (y * w + x) * 3;
                    bands.classify_raw(&wb, [rgb[i], rgb[i + 1], rgb[i + 2]])
                } else {
                    0
                };
                if label != current.0 {
                    if current.0 != 0 {
                        plain.push(Run {
                            y: y as u32,
                            x0: current.1 as u32,
                            x1: x as u32,
                            class: current.0,
                        });
                    }
                    current = (label, x);
                }
            }
        }
        assert!(plain.len() > 4 * 16, "{} runs", plain.len());
        assert_eq!(fast, portable);
        assert_eq!(portable, plain);
    }
}
