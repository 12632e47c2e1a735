//! Sensor noise: how much a frame has, and a 3×3 mean that takes it down before classifying. A
//! dim frame's noise turns single pixels of a ball's rim and of the table beside it into the
//! bands between (a dark green ball on cork gets yellow specks) which join the ball to the table
//! and fray its outline.

/// Frames noisier than this (σ, 8-bit levels) are smoothed before classifying. The development
/// frames of the unseen benches have σ 1.0; the same frames with σ 4 of noise added lose half
/// their balls unsmoothed. The simulator's frames have σ 4.2.
pub const NOISY_SIGMA: f64 = 2.5;

/// Every this many rows, and every fourth pixel of it, is read for the noise estimate: at 1080p,
/// 34 rows and 49 000 differences, a small share of a detection (docs/BENCHMARKS.md).
const SAMPLE_ROWS: usize = 32;

/// The noise of a packed RGB frame (`w` × `h`), σ in 8-bit levels: the median absolute difference
/// between horizontal neighbours, scaled to a normal σ (× 1.4826 / √2). The median ignores edges
/// and texture, which are a minority of a frame's pairs; by a histogram, so a few rows cost
/// little.
pub fn noise_sigma(rgb: &[u8], w: usize, h: usize) -> f64 {
    let mut hist = [0u32; 256];
    let mut n = 0u32;
    for y in (SAMPLE_ROWS / 2..h).step_by(SAMPLE_ROWS) {
        let row = &rgb[y * w * 3..(y + 1) * w * 3];
        for x in (0..w.saturating_sub(1)).step_by(4) {
            for c in 0..3 {
                hist[row[x * 3 + c].abs_diff(row[x * 3 + 3 + c]) as usize] += 1;
                n += 1;
            }
        }
    }
    if n == 0 {
        return 0.0;
    }
    // The median, between the histogram's bins: the first level where half the pairs are reached,
    // less the share of that bin still to go.
    let half = f64::from(n) / 2.0;
    let mut below = 0.0;
    for (level, &count) in hist.iter().enumerate() {
        let count = f64::from(count);
        if below + count >= half && count > 0.0 {
            let median = level as f64 + (half - below) / count - 0.5;
            return median.max(0.0) * 1.4826 / std::f64::consts::SQRT_2;
        }
        below += count;
    }
    0.0
}

/// [`mean3_into`] into a new buffer.
#[cfg(test)]
fn mean3(rgb: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut out = Vec::new();
    mean3_into(rgb, w, h, &mut out);
    out
}

/// The frame's 3×3 mean, channel by channel, rounded (the border keeps its own pixels), into
/// `out` (resized to the frame; every byte written): noise of σ falls to σ/3. A separable box
/// filter: a row of column sums at a time, then each sum of three neighbouring column sums (the
/// `image` crate's filters convolve in `f32` through a generic kernel, several times slower). In
/// 16-bit lanes, compiled for AVX2 where the CPU has it (thirty-two bytes at a time) and for the
/// baseline otherwise. A detector keeps `out` from frame to frame, so that a frame's smoothing
/// neither allocates nor clears its 6 MB at 1080p.
pub fn mean3_into(rgb: &[u8], w: usize, h: usize, out: &mut Vec<u8>) {
    out.resize(rgb.len(), 0);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { mean3_avx2(rgb, w, h, out) };
    }
    mean3_rows(rgb, w, h, out)
}

/// [`mean3_into`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn mean3_avx2(rgb: &[u8], w: usize, h: usize, out: &mut [u8]) {
    mean3_rows(rgb, w, h, out)
}

/// [`mean3_into`]'s body, inlined into each of its compilations.
#[inline(always)]
fn mean3_rows(rgb: &[u8], w: usize, h: usize, out: &mut [u8]) {
    if w < 3 || h < 3 {
        out.copy_from_slice(rgb);
        return;
    }
    let stride = w * 3;
    out[..stride].copy_from_slice(&rgb[..stride]);
    out[(h - 1) * stride..].copy_from_slice(&rgb[(h - 1) * stride..]);
    // Each byte's sum over the rows above, at and below it. By zipped slices, which the
    // compiler vectorises (indexing three rows would check every index).
    let mut columns = vec![0u16; stride];
    for y in 1..h - 1 {
        let (above, at, below) = (
            &rgb[(y - 1) * stride..y * stride],
            &rgb[y * stride..(y + 1) * stride],
            &rgb[(y + 1) * stride..(y + 2) * stride],
        );
        for (((sum, &a), &b), &c) in columns.iter_mut().zip(above).zip(at).zip(below) {
            *sum = u16::from(a) + u16::from(b) + u16::from(c);
        }
        let row = &mut out[y * stride..(y + 1) * stride];
        row[..3].copy_from_slice(&at[..3]);
        row[stride - 3..].copy_from_slice(&at[stride - 3..]);
        let sums = columns.iter().zip(&columns[3..]).zip(&columns[6..]);
        for (d, ((&l, &m), &r)) in row[3..stride - 3].iter_mut().zip(sums) {
            // ⌊(sum + 4.5) / 9⌋ = ⌊(2·sum + 9) / 18⌋, by the high half of a 16-bit multiply:
            // 2·sum + 9 ≤ 4599 fits 16 bits, and ⌊x · 3641 / 2¹⁶⌋ = ⌊x / 18⌋ for every such x.
            let x = (l + m + r) * 2 + 9;
            *d = ((u32::from(x) * 3641) >> 16) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{RngExt, SeedableRng};

    /// A `w` × `h` frame: a flat gray with one bright square (an edge), and uniform noise of σ
    /// `sigma` in every channel.
    fn noisy(w: usize, h: usize, sigma: f64) -> Vec<u8> {
        let mut rng = SmallRng::seed_from_u64(7);
        let a = sigma * 3f64.sqrt();
        let mut rgb = vec![0u8; w * h * 3];
        for y in 0..h {
            for x in 0..w {
                let base = if (40..80).contains(&x) && (40..80).contains(&y) {
                    200.0
                } else {
                    100.0
                };
                for c in 0..3 {
                    rgb[(y * w + x) * 3 + c] = (base + rng.random_range(-a..=a)).round() as u8;
                }
            }
        }
        rgb
    }

    #[test]
    fn the_noise_is_measured_despite_edges() {
        for sigma in [0.0, 2.0, 4.0, 8.0] {
            let est = noise_sigma(&noisy(320, 240, sigma), 320, 240);
            assert!(
                (est - sigma).abs() <= 0.15 * sigma + 0.3,
                "σ {sigma}: estimated {est}"
            );
        }
    }

    #[test]
    fn the_mean_is_exact_and_takes_the_noise_down() {
        let (w, h) = (320, 240);
        let rgb = noisy(w, h, 6.0);
        let out = mean3(&rgb, w, h);
        // Against the plain sum, everywhere inside the border; the border as it was.
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    let i = (y * w + x) * 3 + c;
                    let want = if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
                        rgb[i]
                    } else {
                        let sum: u32 = (0..9)
                            .map(|k| u32::from(rgb[((y + k / 3 - 1) * w + x + k % 3 - 1) * 3 + c]))
                            .sum();
                        ((f64::from(sum) / 9.0) + 0.5).floor() as u8
                    };
                    assert_eq!(out[i], want, "({x}, {y}) channel {c}");
                }
            }
        }
        let est = noise_sigma(&out, w, h);
        assert!(est < 6.0 / 2.5, "σ 6 smoothed: {est}");
    }

    #[test]
    fn every_compilation_gives_the_same_mean_at_every_size() {
        // Widths whose rows end mid-lane, the smallest frames, and sums at the 16-bit bound.
        let mut rng = SmallRng::seed_from_u64(9);
        for (w, h) in [(3, 3), (4, 5), (17, 9), (33, 4), (101, 7)] {
            let mut rgb: Vec<u8> = (0..w * h * 3).map(|_| rng.random()).collect();
            rgb[..w * 3].fill(255);
            let mut plain = vec![0; rgb.len()];
            mean3_rows(&rgb, w, h, &mut plain);
            assert_eq!(mean3(&rgb, w, h), plain, "{w} × {h}");
            // Into a buffer of another frame's size and contents.
            let mut reused = vec![9; 5];
            mean3_into(&rgb, w, h, &mut reused);
            assert_eq!(reused, plain);
        }
        assert_eq!(mean3(&[7; 6], 2, 1), vec![7; 6]);
    }
}
