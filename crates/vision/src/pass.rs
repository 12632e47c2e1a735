//! The detector's single pass over a frame: every pixel white-balanced and classified, blocks
//! of no class skipped by a prefilter, and the classes emitted as runs, the regions' material.

use crate::color::BlockPrefilter;
use crate::detect::Detector;
#[cfg(target_arch = "x86_64")]
use crate::lanes::Lanes;
use crate::regions::Run;
use crate::white_balance::WhiteBalanceGains;

impl Detector {
    /// The single pass over the frame. On CPUs with AVX2 (picked at run time, as `memchr` does)
    /// every block is classified eight pixels at a time ([`Lanes`]), which clears a block of no
    /// class after its brightness and chroma alone; elsewhere a conservative prefilter clears
    /// such blocks and the rest are classified one pixel at a time. Results are identical.
    pub(crate) fn classify_runs(&self, rgb: &[u8], w: usize, wb: &WhiteBalanceGains) -> Vec<Run> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2")
            && let Some(lanes) = Lanes::new(&self.table, wb)
        {
            // SAFETY: the CPU has just been checked to support AVX2.
            return unsafe { self.classify_runs_avx2(rgb, w, wb, &lanes) };
        }
        self.classify_runs_portable(rgb, w, wb)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn classify_runs_avx2(&self, rgb: &[u8], w: usize, wb: &WhiteBalanceGains, lanes: &Lanes) -> Vec<Run> {
        emit_runs(rgb, w, |block| match <&[u8; 48]>::try_from(block) {
            // A closure inherits the function's AVX2.
            Ok(full) => lanes.classify16(full),
            Err(_) => Some(self.classify_pixels(wb, block)),
        })
    }

    fn classify_runs_portable(&self, rgb: &[u8], w: usize, wb: &WhiteBalanceGains) -> Vec<Run> {
        let prefilter = BlockPrefilter::new(&self.table, wb);
        emit_runs(rgb, w, |block| {
            prefilter.any(block).then(|| self.classify_pixels(wb, block))
        })
    }

    /// The classes of a block's packed pixels, one at a time.
    #[inline(always)]
    fn classify_pixels(&self, wb: &WhiteBalanceGains, block: &[u8]) -> [u8; BLOCK] {
        let mut classes = [0u8; BLOCK];
        for (c, px) in classes.iter_mut().zip(block.chunks_exact(3)) {
            *c = self.table.classify_raw(wb, [px[0], px[1], px[2]]);
        }
        classes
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
    use crate::VisionConfig;
    use crate::synthetic::{GREEN, ORANGE, PaintedBall, RED, Scene, YELLOW};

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
        let d = Detector::new(VisionConfig::default()).unwrap();
        let mut s = Scene::new(803, 397); // odd width: a short tail block on every row
        s.noise = 5.0;
        s.light = [1.1, 1.0, 0.8];
        s.balls = [
            (100.5, 100.5, RED),
            (300.2, 200.7, ORANGE),
            (500.9, 300.1, YELLOW),
            (795.0, 50.0, GREEN),
        ]
        .map(|(x, y, color)| PaintedBall {
            center: (x, y),
            radius: 16.0,
            color,
        })
        .to_vec();
        let img = s.paint();
        let (w, h) = (img.width() as usize, img.height() as usize);
        let wb = WhiteBalanceGains::estimate(img.as_raw(), w, h, d.config().white_balance);
        let fast = d.classify_runs(img.as_raw(), w, &wb);
        let portable = d.classify_runs_portable(img.as_raw(), w, &wb);
        // And both equal the plain per-pixel classification without any prefilter.
        let mut plain = Vec::new();
        for y in 0..h {
            let mut current = (0u8, 0usize);
            for x in 0..=w {
                let class = if x < w {
                    let i = (y * w + x) * 3;
                    let raw = img.as_raw();
                    d.table.classify_raw(&wb, [raw[i], raw[i + 1], raw[i + 2]])
                } else {
                    0
                };
                if class != current.0 {
                    if current.0 != 0 {
                        plain.push(Run {
                            y: y as u32,
                            x0: current.1 as u32,
                            x1: x as u32,
                            class: current.0,
                        });
                    }
                    current = (class, x);
                }
            }
        }
        assert!(!plain.is_empty());
        assert_eq!(fast, portable);
        assert_eq!(portable, plain);
    }
}
