//! Detect and calibrate from a folder of board photos:
//! `cargo run --release -p hephaestus-camera --example calibrate_dir DIR [pinhole|fisheye]`.

use hephaestus_camera::{CornerParams, Distortion, View, calibrate_robust, detect_corners};
use nalgebra::Vector2;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .ok_or("usage: calibrate_dir DIR [pinhole|fisheye]")?;
    let model = match std::env::args().nth(2).as_deref() {
        Some("pinhole") => Distortion::none_pinhole(),
        _ => Distortion::none_fisheye(),
    };
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{dir}: {e}"))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .collect();
    paths.sort();
    let mut views = Vec::new();
    let mut names = Vec::new();
    let mut size = [0, 0];
    for p in &paths {
        let Ok(img) = image::open(p).map(|i| i.to_luma8()) else {
            println!("{}: not an image, skipped", p.display());
            continue;
        };
        size = [img.width(), img.height()];
        if let Ok(b) = detect_corners(&img, &CornerParams::default()) {
            names.push(p.display().to_string());
            views.push(View {
                board: b
                    .corners
                    .iter()
                    .map(|c| Vector2::new(c.index.0 as f64 * 25.0, c.index.1 as f64 * 25.0))
                    .collect(),
                image: b.corners.iter().map(|c| c.pixel).collect(),
            });
        }
    }
    // `DUMP=views.json` writes the detected correspondences, for comparing other calibrators.
    if let Ok(path) = std::env::var("DUMP") {
        let json: Vec<String> = views
            .iter()
            .zip(&names)
            .map(|(v, n)| {
                let pts: Vec<String> = v
                    .board
                    .iter()
                    .zip(&v.image)
                    .map(|(b, i)| format!("[{},{},{},{}]", b.x, b.y, i.x, i.y))
                    .collect();
                format!("{{\"file\":\"{n}\",\"points\":[{}]}}", pts.join(","))
            })
            .collect();
        std::fs::write(path, format!("[{}]", json.join(",")))?;
    }
    let t0 = std::time::Instant::now();
    let (cal, used, rejected) = calibrate_robust(&views, size, model, 12)?;
    println!(
        "{} views detected, {} used, rms {:.3} px in {:?}",
        views.len(),
        used.len(),
        cal.rms,
        t0.elapsed()
    );
    println!("{:?}", cal.camera);
    println!("std errors {:?}", cal.std_errors);
    for r in rejected {
        println!("rejected {}: {}", names[r.view], r.reason);
    }
    let mut v: Vec<String> = cal.view_rms.iter().map(|e| format!("{e:.2}")).collect();
    v.sort();
    println!("per-view rms: {}", v.join(" "));
    Ok(())
}
