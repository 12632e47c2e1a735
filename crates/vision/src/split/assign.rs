//! Handing a region's pixels to its nearest circle: each pixel's owner and each part's sums, the
//! centres in fixed-length arrays (unrolled), and eight at a time in AVX lanes.

use super::PartSums;
use crate::regions::Mask;

/// Each pixel of `mask` to its nearest circle of `centers` (at most `N`): its `owner`, and the
/// sums of each of `parts`. The centres sit in arrays of a fixed `N`, the unused ones at no
/// distance that can win: every pixel's distances are one loop of a fixed length, unrolled, not
/// a walk over the centres kept (faster, though the square roots stay one at a time).
pub(super) fn assign<const N: usize>(
    mask: &Mask,
    centers: &[(f64, f64, f64)],
    parts: &mut [PartSums],
    owner: &mut [u8],
) {
    let (cx, cy, radius) = padded::<N>(centers);
    let mut dy2 = [0.0; N];
    for (y, row) in mask.data.chunks_exact(mask.width).enumerate() {
        let fy = y as f64;
        for (d, &c) in dy2.iter_mut().zip(&cy) {
            *d = (fy - c) * (fy - c);
        }
        for (x, _) in row.iter().enumerate().filter(|(_, set)| **set) {
            let fx = x as f64;
            let near: [f64; N] =
                std::array::from_fn(|j| ((fx - cx[j]) * (fx - cx[j]) + dy2[j]).sqrt() - radius[j]);
            let (k, dist) = nearest(&near);
            record(mask, centers, parts, owner, (x, y), k, dist);
        }
    }
}

/// The centres' coordinates and radii in arrays of `N`, the unused ones of radius −∞ (at a
/// distance +∞, which no centre's exceeds).
fn padded<const N: usize>(centers: &[(f64, f64, f64)]) -> ([f64; N], [f64; N], [f64; N]) {
    let (mut cx, mut cy, mut radius) = ([0.0; N], [0.0; N], [f64::NEG_INFINITY; N]);
    for (j, &(x, y, r)) in centers.iter().enumerate() {
        (cx[j], cy[j], radius[j]) = (x, y, r);
    }
    (cx, cy, radius)
}

/// The first of the least of `near` (as `min_by` would pick), and its value.
#[inline(always)]
fn nearest(near: &[f64]) -> (usize, f64) {
    let (mut k, mut dist) = (0, f64::INFINITY);
    for (j, &dj) in near.iter().enumerate() {
        if dj < dist {
            (k, dist) = (j, dj);
        }
    }
    (k, dist)
}

/// Pixel (`x`, `y`) of `mask` goes to part `k`, `dist` beyond its circle.
#[inline(always)]
fn record(
    mask: &Mask,
    centers: &[(f64, f64, f64)],
    parts: &mut [PartSums],
    owner: &mut [u8],
    (x, y): (usize, usize),
    k: usize,
    dist: f64,
) {
    let (fx, fy) = (
        x as f64 + mask.origin.0 as f64 - 1.0,
        y as f64 + mask.origin.1 as f64 - 1.0,
    );
    owner[y * mask.width + x] = k as u8;
    let part = &mut parts[k];
    part.moments.add_pixel(fx, fy);
    part.count += 1;
    if dist <= 0.15 * centers[k].2 + 1.0 {
        part.inside += 1;
    }
    if mask.on_outline(x, y) {
        part.outline.push((fx, fy));
    }
}

/// Two of [`assign_lanes`]'s `f32` distances this close may be in either order in `f64`: each is
/// within 3 · 2⁻²⁴ · 4 096 ≈ 7.3 · 10⁻⁴ of its `f64` value (the square root of a whole number
/// below 2²⁴, correctly rounded; the radius rounded; their difference rounded; all below 4 096),
/// so two such errors are under half this.
#[cfg(target_arch = "x86_64")]
const TIE_F32: f32 = 4e-3;

/// [`assign`] of up to eight centres, the same owners and sums exactly, on a CPU with AVX: the
/// eight distances of a pixel in `f32` at once (one square root instruction, not eight), and in
/// `f64` only the nearest's, which the `f32` ones single out unless another is within
/// [`TIE_F32`] of it; then all eight in `f64`, as `assign` takes them (a region of several
/// centres otherwise spends its time on eight square roots a pixel).
///
/// # Safety
/// The CPU has AVX, and the mask's box is less than 4 096 pixels across its diagonal (the
/// squared distances are whole numbers below 2²⁴, exact in `f32`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
pub(super) unsafe fn assign_lanes(
    mask: &Mask,
    centers: &[(f64, f64, f64)],
    parts: &mut [PartSums],
    owner: &mut [u8],
) {
    use std::arch::x86_64::*;
    let (cx, cy, radius) = padded::<8>(centers);
    // SAFETY: a load of an eight-lane array; AVX is enabled here.
    let lanes = |v: [f64; 8]| unsafe { _mm256_loadu_ps(v.map(|v| v as f32).as_ptr()) };
    let (cx32, cy32, radius32) = (lanes(cx), lanes(cy), lanes(radius));
    for (y, row) in mask.data.chunks_exact(mask.width).enumerate() {
        let fy = y as f64;
        let dy2: [f64; 8] = std::array::from_fn(|j| (fy - cy[j]) * (fy - cy[j]));
        let dy = _mm256_sub_ps(_mm256_set1_ps(y as f32), cy32);
        let dy2_32 = _mm256_mul_ps(dy, dy);
        for (x, _) in row.iter().enumerate().filter(|(_, set)| **set) {
            let fx = x as f64;
            let dx = _mm256_sub_ps(_mm256_set1_ps(x as f32), cx32);
            let near = _mm256_sub_ps(
                _mm256_sqrt_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), dy2_32)),
                radius32,
            );
            // The least of the eight in every lane.
            let least = _mm256_min_ps(near, _mm256_permute2f128_ps::<1>(near, near));
            let least = _mm256_min_ps(least, _mm256_permute_ps::<0b01_00_11_10>(least));
            let least = _mm256_min_ps(least, _mm256_permute_ps::<0b10_11_00_01>(least));
            let close = _mm256_cmp_ps::<_CMP_LE_OQ>(near, _mm256_add_ps(least, _mm256_set1_ps(TIE_F32)));
            let close = _mm256_movemask_ps(close) as u32;
            let exact = |j: usize| ((fx - cx[j]) * (fx - cx[j]) + dy2[j]).sqrt() - radius[j];
            let (k, dist) = if close.count_ones() == 1 {
                let k = close.trailing_zeros() as usize;
                (k, exact(k))
            } else {
                nearest(&std::array::from_fn::<f64, 8, _>(exact))
            };
            record(mask, centers, parts, owner, (x, y), k, dist);
        }
    }
}
