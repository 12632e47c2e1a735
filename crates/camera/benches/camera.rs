//! `cargo bench -p hephaestus-camera`: corners of a 1280×720 view and of a real 1080p photo,
//! calibrating 20 views, and undistorting an 800×600 image with a precomputed map.
// criterion's macros define public functions of their own.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hephaestus_camera::*;
use nalgebra::{Rotation3, Vector3};

#[path = "../tests/common/mod.rs"]
#[allow(dead_code)] // the bench uses the corner view and the fisheye camera only
mod common;

fn bench(c: &mut Criterion) {
    let (board, cam, pose) = common::benchmark_view();
    let img = board.render(&cam, &pose, 30, 220, 128);
    let truth = board.project_corners(&cam, &pose);
    let det = detect_corners(&img, &CornerParams::default()).expect("board found");
    let mean_err = det
        .corners
        .iter()
        .map(|c| {
            truth
                .iter()
                .find(|(i, _)| *i == c.index)
                .map_or(f64::NAN, |(_, p)| (c.pixel - p).norm())
        })
        .sum::<f64>()
        / det.corners.len() as f64;
    println!(
        "1280×720 view: {} corners, mean error {mean_err:.4} px",
        det.corners.len()
    );
    c.bench_function("corners_1280x720", |b| {
        b.iter(|| detect_corners(black_box(&img), &CornerParams::default()))
    });

    // Twenty views of exact corners through a fisheye camera.
    let fish = common::truth("fisheye");
    let views: Vec<View> = (0..20)
        .map(|k| {
            let a = k as f64 * 0.9;
            let r = Vector3::new(0.35 * a.sin(), 0.35 * (1.3 * a).cos(), 0.3 * (0.7 * a).sin());
            let t = Vector3::new(40.0 * (1.7 * a).sin(), 30.0 * (1.1 * a).cos(), 300.0)
                - Rotation3::new(r) * Vector3::new(100.0, 62.5, 0.0);
            let cs = board.project_corners(&fish, &pose_from(&r, &t));
            View {
                board: cs.iter().map(|(i, _)| board.corner(i.0, i.1)).collect(),
                image: cs.iter().map(|(_, p)| *p).collect(),
            }
        })
        .collect();
    let mut group = c.benchmark_group("calibrate");
    group.sample_size(20);
    group.bench_function("fisheye_20_views", |b| {
        b.iter(|| calibrate(black_box(&views), [800, 600], Distortion::none_fisheye()))
    });
    group.bench_function("pinhole_20_views", |b| {
        b.iter(|| calibrate(black_box(&views), [800, 600], Distortion::none_pinhole()))
    });
    group.finish();

    let map = UndistortMap::new(&fish);
    let frame = image::RgbImage::from_fn(800, 600, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, ((x + y) % 256) as u8])
    });
    let mut out = image::RgbImage::new(800, 600);
    c.bench_function("undistort_800x600", |b| {
        b.iter(|| map.apply_into(black_box(&frame), &mut out))
    });
}

/// A real 1080p photo of another bench (squares up to 120 px, blur, strong bending), searched at
/// its own resolution and at a half and a third of it.
fn real(c: &mut Criterion) {
    let Some(path) = hephaestus_realdata::path("benches/calib-brent-dev/Image7.png") else {
        return;
    };
    let img = image::open(&path).expect("the photo decodes");
    let img = img.to_luma8();
    c.bench_function("corners_real_1920x1080", |b| {
        b.iter(|| detect_corners(black_box(&img), &CornerParams::default()))
    });
}

criterion_group!(benches, bench, real);
criterion_main!(benches);
