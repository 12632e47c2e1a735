//! Detect and calibrate from a folder of board photos:
//! `cargo run --release -p hephaestus-camera --example calibrate_dir DIR [pinhole|fisheye]`.

use hephaestus_camera::{Distortion, PhotoOptions, View, calibrate_photos, find_board};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .ok_or("usage: calibrate_dir DIR [pinhole|fisheye]")?;
    let mut options = PhotoOptions::new(25.0);
    if std::env::args().nth(2).as_deref() == Some("pinhole") {
        options.model = Distortion::none_pinhole();
    }
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{dir}: {e}"))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .collect();
    paths.sort();
    let mut photos = Vec::new();
    for p in &paths {
        let Ok(img) = image::open(p).map(|i| i.to_luma8()) else {
            println!("{}: not an image, skipped", p.display());
            continue;
        };
        photos.push(find_board(p.display().to_string(), &img, &options));
    }
    // `DUMP=views.json` writes the detected correspondences, for comparing other calibrators.
    if let Ok(path) = std::env::var("DUMP") {
        let json: Vec<String> = photos
            .iter()
            .filter_map(|p| {
                Some((
                    &p.name,
                    View::from_detection(p.board.as_ref().ok()?, options.square_mm),
                ))
            })
            .map(|(n, v)| {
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
    let result = calibrate_photos(&photos, &options)?;
    let cal = &result.calibration;
    println!(
        "{} views detected, {} used, rms {:.4} px in {:?}",
        result.with_board.len(),
        result.used.len(),
        cal.rms,
        t0.elapsed()
    );
    println!("{:?}", cal.camera);
    println!("std errors {:?}", cal.std_errors);
    for p in result.photos.iter().filter(|p| p.board.is_some() && !p.used) {
        println!("rejected {}: {}", p.file, p.rejected.as_deref().unwrap_or(""));
    }
    let mut v: Vec<String> = cal.view_rms.iter().map(|e| format!("{e:.2}")).collect();
    v.sort();
    println!("per-view rms: {}", v.join(" "));
    Ok(())
}
