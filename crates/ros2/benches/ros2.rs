//! What a recording costs (issue #38): a control tick's joint state and frames encoded and
//! written, a camera frame encoded as JPEG and written, and the CDR of the largest messages.

#![allow(clippy::unwrap_used, missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_ros2::McapFile;
use hephaestus_ros2::msgs::{CompressedImage, Header, Message, Time};
use hephaestus_ros2::topics::{self, ArmFrames};

fn bench(c: &mut Criterion) {
    let model = ArmModel::hephaestus();
    let frames = ArmFrames::of(&model);
    let board = hephaestus_camera::BoardToRobot::default();
    let scene = topics::scene_transforms(Time::default(), &board, None);
    let q = JointVector::new(0.3, 0.4, -0.2);
    let dir = tempfile::tempdir().unwrap();
    let mut file = McapFile::create(&dir.path().join("bench.mcap")).unwrap();
    let js_channel = file
        .channel("/joint_states", topics::JOINT_STATES.ty, topics::JOINT_STATES.qos)
        .unwrap();
    let tf_channel = file.channel("/tf", topics::TF.ty, topics::TF.qos).unwrap();
    let image_channel = file
        .channel("/image", topics::IMAGE.ty, topics::IMAGE.qos)
        .unwrap();
    let mut ns = 0u64;
    c.bench_function("record_control_tick", |b| {
        b.iter(|| {
            ns += 10_000_000;
            let stamp = Time::from_nanos(ns);
            let js = topics::joint_state(&frames, stamp, &q, &JointVector::zeros(), Some(0.0));
            file.write(js_channel, ns, &js.to_cdr()).unwrap();
            let tf = topics::tf(&frames, stamp, &q, &scene);
            file.write(tf_channel, ns, &tf.to_cdr()).unwrap();
        })
    });
    let frame = image::RgbImage::from_fn(800, 600, |x, y| {
        image::Rgb([(x % 251) as u8, (y % 241) as u8, ((x + y) % 239) as u8])
    });
    c.bench_function("record_camera_frame_800x600", |b| {
        b.iter(|| {
            ns += 200_000_000;
            let mut jpeg = Vec::new();
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85)
                .encode_image(black_box(&frame))
                .unwrap();
            let image = CompressedImage {
                header: Header::new(Time::from_nanos(ns), "camera_optical"),
                format: "jpeg".into(),
                data: &jpeg,
            };
            file.write(image_channel, ns, &image.to_cdr()).unwrap();
        })
    });
    file.finish().unwrap();
}

criterion_group!(benches, bench);
criterion_main!(benches);
