//! Float image planes for the coarse stages: conversion, 2× downsampling, separable blur,
//! bilinear sampling, with their buffers reused across frames.

use image::GrayImage;

/// A float image.
pub(super) struct Plane {
    pub(super) w: usize,
    pub(super) h: usize,
    pub(super) data: Vec<f32>,
}

impl Drop for Plane {
    fn drop(&mut self) {
        scratch::give(std::mem::take(&mut self.data));
    }
}

/// Reused float buffers: the detector runs on every frame, and fresh multi-megabyte buffers
/// each time cost page faults worth a tenth of its time.
pub(super) mod scratch {
    use std::cell::RefCell;

    thread_local! {
        static POOL: RefCell<Vec<Vec<f32>>> = const { RefCell::new(Vec::new()) };
    }

    /// A zeroed buffer of `len` floats.
    pub fn take(len: usize) -> Vec<f32> {
        let mut v = POOL.with(|p| p.borrow_mut().pop()).unwrap_or_default();
        v.clear();
        v.resize(len, 0.0);
        v
    }

    /// A buffer of `len` floats for code that writes every one: whatever an earlier frame
    /// left in it stays until then (zeroing it is a pass over memory for nothing).
    pub fn take_for_overwrite(len: usize) -> Vec<f32> {
        let mut v = POOL.with(|p| p.borrow_mut().pop()).unwrap_or_default();
        v.truncate(len);
        v.resize(len, 0.0);
        v
    }

    pub fn give(v: Vec<f32>) {
        if v.capacity() > 0 {
            POOL.with(|p| {
                let mut pool = p.borrow_mut();
                if pool.len() < 8 {
                    pool.push(v);
                }
            });
        }
    }
}

impl Plane {
    pub(super) fn from_gray(img: &GrayImage) -> Plane {
        Plane {
            w: img.width() as usize,
            h: img.height() as usize,
            data: img.as_raw().iter().map(|&v| v as f32).collect(),
        }
    }

    #[inline]
    pub(super) fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.w + x]
    }

    /// Bilinear sample; `None` outside.
    pub(super) fn sample(&self, x: f32, y: f32) -> Option<f32> {
        if x < 0.0 || y < 0.0 || x >= (self.w - 1) as f32 || y >= (self.h - 1) as f32 {
            return None;
        }
        Some(self.sample_inside(x, y))
    }

    /// Bilinear sample of a point the caller has checked lies inside (0 ≤ x < w − 1,
    /// 0 ≤ y < h − 1).
    #[inline]
    pub(super) fn sample_inside(&self, x: f32, y: f32) -> f32 {
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let a = self.at(x0, y0) * (1.0 - fx) + self.at(x0 + 1, y0) * fx;
        let b = self.at(x0, y0 + 1) * (1.0 - fx) + self.at(x0 + 1, y0 + 1) * fx;
        a * (1.0 - fy) + b * fy
    }

    /// Separable Gaussian blur; rows are padded once with their edge values so the inner
    /// loops run without bounds clamping (and vectorise).
    #[inline(always)]
    pub(super) fn blur(&self, sigma: f32) -> Plane {
        let r = (3.0 * sigma).ceil() as usize;
        let k: Vec<f32> = (0..=2 * r)
            .map(|i| (-((i as f32 - r as f32).powi(2)) / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f32 = k.iter().sum();
        let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
        let (w, h) = (self.w, self.h);
        let mut tmp = scratch::take_for_overwrite(w * h);
        let mut padded = vec![0.0f32; w + 2 * r];
        for y in 0..h {
            let row = &self.data[y * w..(y + 1) * w];
            padded[..r].fill(row[0]);
            padded[r..r + w].copy_from_slice(row);
            padded[r + w..].fill(row[w - 1]);
            symmetric_taps(&mut tmp[y * w..(y + 1) * w], &k, |t| &padded[t..t + w]);
        }
        // Row by row, each output row summing its 2r + 1 source rows (clamped at the image's
        // edges) while they are in cache.
        let mut out = scratch::take_for_overwrite(w * h);
        for y in 0..h {
            symmetric_taps(&mut out[y * w..(y + 1) * w], &k, |t| {
                let yy = (y + t).saturating_sub(r).min(h - 1);
                &tmp[yy * w..(yy + 1) * w]
            });
        }
        scratch::give(tmp);
        Plane { w, h, data: out }
    }

    /// Half resolution straight from the 8-bit image, each pixel the mean of a 2×2 block.
    #[inline(always)]
    pub(super) fn downsample2(img: &GrayImage) -> Plane {
        let (sw, w, h) = (
            img.width() as usize,
            img.width() as usize / 2,
            img.height() as usize / 2,
        );
        let src = img.as_raw();
        let mut data = scratch::take_for_overwrite(w * h);
        for y in 0..h {
            let (r0, r1) = (
                src[2 * y * sw..(2 * y + 1) * sw].chunks_exact(2),
                src[(2 * y + 1) * sw..(2 * y + 2) * sw].chunks_exact(2),
            );
            // The four summed as integers (exact, as in floats), converted once.
            for ((d, a), b) in data[y * w..(y + 1) * w].iter_mut().zip(r0).zip(r1) {
                *d = 0.25 * f32::from(u16::from(a[0]) + u16::from(a[1]) + u16::from(b[0]) + u16::from(b[1]));
            }
        }
        Plane { w, h, data }
    }
}

/// `out = k[r]·tap(r) + Σ_{t<r} k[t]·(tap(t) + tap(2r − t))` for a symmetric kernel `k` of
/// 2r + 1 taps: each pair of taps costs one product, in r + 1 vectorised passes over the row.
#[inline(always)]
fn symmetric_taps<'a>(out: &mut [f32], k: &[f32], tap: impl Fn(usize) -> &'a [f32]) {
    let (r, n) = (k.len() / 2, out.len());
    let centre = &tap(r)[..n];
    for x in 0..n {
        out[x] = centre[x] * k[r];
    }
    for (t, &kv) in k.iter().enumerate().take(r) {
        let (a, b) = (&tap(t)[..n], &tap(2 * r - t)[..n]);
        for x in 0..n {
            out[x] += (a[x] + b[x]) * kv;
        }
    }
}

/// The smoothed image the coarse stages work on, at 1/`scale` of full resolution, addressed
/// in full-resolution pixel coordinates.
pub(super) struct Coarse {
    pub(super) plane: Plane,
    pub(super) scale: f64,
}

impl Coarse {
    /// Full-resolution pixel (x, y) in the coarse plane's own coordinates.
    pub(super) fn in_plane(&self, x: f64, y: f64) -> (f64, f64) {
        let s = self.scale;
        ((x + 0.5) / s - 0.5, (y + 0.5) / s - 0.5)
    }

    pub(super) fn sample(&self, x: f64, y: f64) -> Option<f32> {
        let (u, v) = self.in_plane(x, y);
        self.plane.sample(u as f32, v as f32)
    }
}
