//! `cargo bench -p hephaestus-vision`: the whole detection chain for four colours.
// criterion's macros define public functions of their own.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hephaestus_vision::synthetic::{GREEN, ORANGE, PaintedBall, RED, Scene, YELLOW, paint_clutter};
use hephaestus_vision::{Detector, VisionConfig};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// The four balls of a `width` × `height` frame.
fn balls(width: u32, height: u32) -> Vec<PaintedBall> {
    let (kx, ky) = (width as f64 / 800.0, height as f64 / 600.0);
    let k = kx.min(ky);
    [
        (150.0, 140.0, RED),
        (600.0, 150.0, ORANGE),
        (220.0, 430.0, YELLOW),
        (560.0, 470.0, GREEN),
    ]
    .map(|(x, y, color)| PaintedBall {
        center: (x * kx, y * ky),
        radius: 18.0 * k,
        color,
    })
    .to_vec()
}

fn frame(width: u32, height: u32) -> image::RgbImage {
    let mut s = Scene::new(width, height);
    s.square_px = 40.0 * (width as f64 / 800.0).min(height as f64 / 600.0);
    s.balls = balls(width, height);
    s.paint()
}

fn bench(c: &mut Criterion) {
    let detector = Detector::new(VisionConfig::default()).expect("default config is valid");
    for (w, h) in [(800, 600), (1920, 1080)] {
        let img = frame(w, h);
        assert_eq!(detector.detect(&img).balls.len(), 4);
        c.bench_function(&format!("detect_{w}x{h}"), |b| {
            b.iter(|| detector.detect(black_box(&img)))
        });
        // The same frame with a hand, a bottle, cables and a bin in it: hundreds of regions.
        let mut cluttered = img.clone();
        paint_clutter(&mut cluttered, &balls(w, h), 7);
        let found = detector.detect(&cluttered);
        assert_eq!(found.balls.len(), 4, "{:?}", found.balls);
        eprintln!(
            "{w}×{h} cluttered: {} regions rejected",
            found.rejected.len() + found.noise_regions
        );
        c.bench_function(&format!("detect_cluttered_{w}x{h}"), |b| {
            b.iter(|| detector.detect(black_box(&cluttered)))
        });
        // The floor: reading every byte of the frame once.
        c.bench_function(&format!("read_frame_{w}x{h}"), |b| {
            b.iter(|| {
                black_box(&img)
                    .as_raw()
                    .iter()
                    .fold(0u32, |a, &v| a.wrapping_add(v as u32))
            })
        });
    }
}

/// Real cluttered 1080p frames from two other benches (a cork table in the balls' hues, a
/// keyboard, a hand, cables; a light-wood one), beside the clean painted 1080p frame above: the
/// ratio the issue bounds.
fn real(c: &mut Criterion) {
    let Some(path) = hephaestus_realdata::path("benches/cork-dim-1080p.png") else {
        return;
    };
    let img = image::open(&path).expect("the cork frame decodes");
    let img = img.to_rgb8();
    let detector = Detector::new(VisionConfig::default()).expect("default config is valid");
    c.bench_function("detect_real_cork_1920x1080", |b| {
        b.iter(|| detector.detect(black_box(&img)))
    });
    // The same frame with σ 4 of noise in every channel: smoothed before it is classified.
    let mut rng = SmallRng::seed_from_u64(4);
    let mut noisy = img.clone();
    for v in noisy.iter_mut() {
        *v = (f64::from(*v) + rng.random_range(-6.9..6.9)).clamp(0.0, 255.0) as u8;
    }
    c.bench_function("detect_real_cork_noisy_1920x1080", |b| {
        b.iter(|| detector.detect(black_box(&noisy)))
    });
    // A second bench's 1080p frame, cluttered otherwise: a light-wood table (in the warm bands
    // too), the arm's red base, cables, a laptop; no ball.
    let Some(path) = hephaestus_realdata::path("benches/calib-brent-dev/Image13.png") else {
        return;
    };
    let wood = image::open(&path)
        .expect("the light-wood frame decodes")
        .to_rgb8();
    c.bench_function("detect_real_wood_1920x1080", |b| {
        b.iter(|| detector.detect(black_box(&wood)))
    });
}

criterion_group!(benches, bench, real);
criterion_main!(benches);
