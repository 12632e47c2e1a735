//! The detector's single pass over a frame: every pixel white-balanced and classified, blocks
//! of no class skipped by a prefilter, and the classes emitted as runs, the regions' material.

use crate::color::BlockPrefilter;
#[cfg(target_arch = "x86_64")]
use crate::color::Lanes;
use crate::detect::Detector;
use crate::regions::Run;
use crate::white_balance::WhiteBalanceGains;

impl Detector {
    /// The single pass over the frame. On CPUs with AVX2 (picked at run time, as `memchr` does)
    /// the same code is compiled a second time, with wider lanes and byte shuffles for the
    /// prefilter's deinterleave, and the exact test of the blocks it lets through eight pixels
    /// at a time ([`Lanes`]); results are identical.
    pub(crate) fn classify_runs(&self, rgb: &[u8], w: usize, h: usize, wb: &WhiteBalanceGains) -> Vec<Run> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has just been checked to support AVX2.
            return unsafe { self.classify_runs_avx2(rgb, w, h, wb) };
        }
        self.classify_runs_portable(rgb, w, h, wb)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn classify_runs_avx2(&self, rgb: &[u8], w: usize, h: usize, wb: &WhiteBalanceGains) -> Vec<Run> {
        let lanes = Lanes::new(&self.table, wb);
        self.emit_runs(rgb, w, h, wb, |block| match <&[u8; 48]>::try_from(block) {
            // A closure inherits the function's AVX2.
            Ok(full) => lanes.classify16(full),
            Err(_) => self.classify_pixels(wb, block),
        })
    }

    fn classify_runs_portable(&self, rgb: &[u8], w: usize, h: usize, wb: &WhiteBalanceGains) -> Vec<Run> {
        self.emit_runs(rgb, w, h, wb, |block| self.classify_pixels(wb, block))
    }

    /// The classes of a block's packed pixels, one at a time.
    #[inline(always)]
    fn classify_pixels(&self, wb: &WhiteBalanceGains, block: &[u8]) -> [u8; BlockPrefilter::PIXELS] {
        let mut classes = [0u8; BlockPrefilter::PIXELS];
        for (c, px) in classes.iter_mut().zip(block.chunks_exact(3)) {
            *c = self.table.classify_raw(wb, [px[0], px[1], px[2]]);
        }
        classes
    }

    /// Balance, classify (`classes_of` a block the prefilter lets through), and emit runs of
    /// equal class, skipping blocks the prefilter clears.
    #[inline(always)]
    fn emit_runs(
        &self,
        rgb: &[u8],
        w: usize,
        h: usize,
        wb: &WhiteBalanceGains,
        classes_of: impl Fn(&[u8]) -> [u8; BlockPrefilter::PIXELS],
    ) -> Vec<Run> {
        let mut runs = Vec::with_capacity(4096);
        let prefilter = BlockPrefilter::new(&self.table, wb);
        for y in 0..h {
            let row = &rgb[y * w * 3..(y + 1) * w * 3];
            let (mut current, mut start) = (0u8, 0usize);
            let block_bytes = BlockPrefilter::PIXELS * 3;
            for (k, block) in row.chunks(block_bytes).enumerate() {
                let x0 = k * BlockPrefilter::PIXELS;
                if !prefilter.any(block) {
                    // No pixel here has a class: close any open run at the block's start.
                    if current != 0 {
                        runs.push(Run {
                            y: y as u32,
                            x0: start as u32,
                            x1: x0 as u32,
                            class: current,
                        });
                        current = 0;
                    }
                    continue;
                }
                let classes = classes_of(block);
                // Where the class changes, as bits (a loop the compiler vectorises), then only
                // those pixels: most of a block goes on in one class.
                let n = block.len() / 3;
                let mut changes = 0u32;
                for i in 0..n {
                    let before = if i == 0 { current } else { classes[i - 1] };
                    changes |= ((classes[i] != before) as u32) << i;
                }
                while changes != 0 {
                    let i = changes.trailing_zeros() as usize;
                    changes &= changes - 1;
                    if current != 0 {
                        runs.push(Run {
                            y: y as u32,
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
                    y: y as u32,
                    x0: start as u32,
                    x1: w as u32,
                    class: current,
                });
            }
        }
        runs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VisionConfig;
    use crate::synthetic::{GREEN, ORANGE, PaintedBall, RED, Scene, YELLOW};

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
        let fast = d.classify_runs(img.as_raw(), w, h, &wb);
        let portable = d.classify_runs_portable(img.as_raw(), w, h, &wb);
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
