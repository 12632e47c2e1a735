//! Detect balls in an image file and print what was found and rejected:
//! `cargo run --release -p hephaestus-vision --example detect_file IMAGE` (the picture of the
//! detections: `hephaestus detect IMAGE --overlay OUT.png`).

use hephaestus_vision::{Detector, VisionConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: detect_file IMAGE")?;
    let image = image::open(&path)?.to_rgb8();
    let config = VisionConfig::default();
    let detector = Detector::new(config)?;
    let t0 = std::time::Instant::now();
    let found = detector.detect(&image);
    println!(
        "{} × {} in {:?}, white balance {:?}",
        found.width,
        found.height,
        t0.elapsed(),
        found.white_balance
    );
    for b in &found.balls {
        println!(
            "ball {:7} at ({:7.1}, {:7.1}) r {:5.1} circ {:.2} fill {:.2} split {}",
            b.color, b.pixel[0], b.pixel[1], b.radius_px, b.circularity, b.fill_ratio, b.split
        );
    }
    for r in &found.rejected {
        println!(
            "rejected {:7} at ({:7.1}, {:7.1}) area {:6.0}: {}",
            r.color, r.pixel[0], r.pixel[1], r.area_px, r.why
        );
    }
    Ok(())
}
