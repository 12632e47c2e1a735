//! Run the corner detector over images and report what it found:
//! `cargo run --release -p hephaestus-camera --example corners_file IMAGE... [--draw DIR]`.

use hephaestus_camera::{CornerParams, detect_corners};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let draw = match args.iter().position(|a| a == "--draw") {
        Some(i) if i + 1 < args.len() => Some(args.drain(i..i + 2).nth(1).unwrap_or_default()),
        Some(_) => return Err("usage: corners_file IMAGE... [--draw DIR]".into()),
        None => None,
    };
    let (mut found, mut total) = (0, 0);
    for path in &args {
        total += 1;
        let Ok(img) = image::open(path) else {
            println!("{path}: unreadable");
            continue;
        };
        let gray = img.to_luma8();
        let t0 = std::time::Instant::now();
        let r = detect_corners(&gray, &CornerParams::default());
        let dt = t0.elapsed();
        match &r {
            Ok(b) => {
                found += 1;
                println!(
                    "{path}: {}×{} grid, {} corners, ambiguous {} ({dt:?})",
                    b.cols,
                    b.rows,
                    b.corners.len(),
                    b.ambiguous_origin
                );
            }
            Err(e) => println!("{path}: {e} ({dt:?})"),
        }
        if let (Some(dir), Ok(b)) = (&draw, &r) {
            let mut rgb = img.to_rgb8();
            for c in &b.corners {
                let color = if c.index == (0, 0) {
                    image::Rgb([255, 0, 0])
                } else if c.index.1 == 0 {
                    image::Rgb([0, 200, 0])
                } else {
                    image::Rgb([0, 80, 255])
                };
                for d in -4i64..=4 {
                    for (x, y) in [
                        (c.pixel.x as i64 + d, c.pixel.y as i64),
                        (c.pixel.x as i64, c.pixel.y as i64 + d),
                    ] {
                        if x >= 0 && y >= 0 && (x as u32) < rgb.width() && (y as u32) < rgb.height() {
                            rgb.put_pixel(x as u32, y as u32, color);
                        }
                    }
                }
            }
            let name = std::path::Path::new(path)
                .file_name()
                .map_or_else(|| "image.png".into(), |n| n.to_string_lossy().to_string());
            rgb.save(format!("{dir}/{name}"))?;
        }
    }
    println!("board found in {found} of {total}");
    Ok(())
}
