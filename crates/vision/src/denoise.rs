//! Sensor noise: how much a frame has, and a 3×3 mean that takes it down before classifying. A
//! dim frame's noise turns single pixels of a ball's rim and of the table beside it into the
//! bands between (a dark green ball on cork gets yellow specks) which join the ball to the table
//! and fray its outline.

/// Frames noisier than this (σ, 8-bit levels) are smoothed before classifying. The development
/// frames of the unseen benches have σ 1.0; the same frames with σ 4 of noise added lose half
/// their balls unsmoothed. The simulator's frames have σ 4.2.
pub(crate) const NOISY_SIGMA: f64 = 2.5;

/// Every this many rows, and every fourth pixel of it, is read for the noise estimate (at 1080p,
/// 34 rows, 49 000 differences: 32 µs at best, 69 µs the median, in the detection benchmark).
const SAMPLE_ROWS: usize = 32;

/// The noise of a packed RGB frame (`w` × `h`), σ in 8-bit levels: the median absolute difference
/// between horizontal neighbours, scaled to a normal σ (× 1.4826 / √2). The median ignores edges
/// and texture, which are a minority of a frame's pairs; by a histogram, so a few rows cost
/// little.
pub(crate) fn noise_sigma(rgb: &[u8], w: usize, h: usize) -> f64 {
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

/// The frame's 3×3 mean, channel by channel, rounded (the border keeps its own pixels): noise
/// of σ falls to σ/3. By running sums, a row of column sums at a time (a box filter; the `image`
/// crate's filters convolve in `f32` through a generic kernel, several times slower).
pub(crate) fn mean3(rgb: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut out = rgb.to_vec();
    if w < 3 || h < 3 {
        return out;
    }
    let stride = w * 3;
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
        let dst = &mut out[y * stride + 3..(y + 1) * stride - 3];
        let sums = columns.iter().zip(&columns[3..]).zip(&columns[6..]);
        for (d, ((&l, &m), &r)) in dst.iter_mut().zip(sums) {
            let sum = u32::from(l) + u32::from(m) + u32::from(r);
            // ⌊(sum + 4.5) / 9⌋ by a multiply and a shift: exact for sums up to 9 × 255.
            *d = (((sum * 2 + 9) * 3641) >> 16) as u8;
        }
    }
    out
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
}
